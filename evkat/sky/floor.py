"""The night floor: the natural night-sky glow and artificial light, per direction.

- ``natural``: airglow, zodiacal light and integrated starlight (:func:`natural_glow`), the same
  from every altitude (paper, Section 3.13), brightening toward the horizon as van Rhijn's thin
  layer (:func:`van_rhijn`).
- ``artificial``: light pollution from the observer's measure, an SQM reading or a Bortle class
  (:func:`site_sqm`, :func:`artificial_glow`).

Both are components of the whole sky (:func:`evkat.sky.glow.night_sky`) and the measured-sky
mode's floor (:mod:`evkat.sky.measured`). Luminances in cd/m² (≈ V); surface brightness in
mag/arcsec² (:func:`evkat.sky.photometry.luminance_to_mag`). Angles in degrees.
"""

from __future__ import annotations

import numpy as np

from ..errors import EvkatError, check_range
from ..limits import LIMITS
from .paper import EARTH_RADIUS_KM
from .photometry import mag_to_luminance

_RAD = np.pi / 180.0

#: Default natural zenith sky brightness, V mag/arcsec²: the median moonless La Palma sky at
#: high galactic and ecliptic latitude, sunspot minimum (Benn & Ellison 1998, La Palma
#: Technical Note 115: U 22.0, B 22.7, V 21.9, R 21.0, I 20.0).
NATURAL_ZENITH_MAG = 21.9
#: Shares of the natural zenith V brightness (Roach & Gordon 1973, *The Light of the Night
#: Sky*: airglow 145, zodiacal light 60, scattered starlight ≈ 15 S10 units, ≈ 220 S10 in all =
#: 21.9 mag/arcsec²; Benn & Ellison 1998 find airglow : zodiacal light ≈ 2.5 : 1 at La Palma).
NATURAL_SHARES = {"airglow": 145.0 / 220.0, "zodiacal": 60.0 / 220.0, "starlight": 15.0 / 220.0}
#: Height of the airglow emitting layer, km: the OI 557.7 nm and Na layers at 90–100 km
#: (Roach & Gordon 1973); the van Rhijn factor uses 90 km.
AIRGLOW_HEIGHT_KM = 90.0

#: Bortle classes (Bortle 2001, Sky & Telescope 101(2), 126) with zenith SQM ranges
#: (mag/arcsec²) as tabulated by nightskyspots.com/learn/bortle-scale (Wikipedia's "Bortle
#: scale" table gives the same for classes 2–3 and 21.76–22.0 for class 1). The
#: correspondence is approximate: Bortle defined the classes by eye, not by SQM. A class means
#: the middle of its range; class 9 (< 17.5, open) is taken as 17.0–17.5.
BORTLE_SQM_RANGES = {1: (21.8, 22.0), 2: (21.6, 21.8), 3: (21.3, 21.6), 4: (20.4, 21.3),
                     5: (19.3, 20.4), 6: (18.5, 19.3), 7: (18.0, 18.5), 8: (17.5, 18.0),
                     9: (17.0, 17.5)}
#: The SQM value a Bortle class stands for (the middle of its range).
BORTLE_SQM = {c: round(0.5 * (a + b), 3) for c, (a, b) in BORTLE_SQM_RANGES.items()}
#: SQM readings accepted, mag/arcsec² (the one table of limits, :mod:`evkat.limits`).
SQM_RANGE = (LIMITS["sqm"].low, LIMITS["sqm"].high)
#: Bortle classes accepted.
BORTLE_RANGE = (LIMITS["bortle"].low, LIMITS["bortle"].high)


# ---------------------------------------------------------------------------------------------
# Checks and conversions


def check_sqm(sqm):
    """An SQM reading (mag/arcsec²) as a float, or EvkatError (16…22.5 allowed)."""
    return float(check_range("SQM reading", sqm, *SQM_RANGE,
                             f"{SQM_RANGE[0]:g}…{SQM_RANGE[1]:g} mag/arcsec² (the darkest "
                             "moonless zenith your meter reads)"))


def bortle_to_sqm(bortle):
    """The zenith SQM value (mag/arcsec²) of a Bortle class 1…9 (:data:`BORTLE_SQM`)."""
    lo, hi = BORTLE_RANGE
    b = float(check_range("Bortle class", bortle, lo, hi, f"a whole number {lo:g}…{hi:g}"))
    if b != round(b):
        raise EvkatError(f"Bortle class {b:g} is not a whole number: allowed {lo:g}…{hi:g}")
    return BORTLE_SQM[int(round(b))]


def site_sqm(sqm=None, bortle=None):
    """The site's darkest moonless zenith in mag/arcsec² from an SQM reading or a Bortle class
    (not both), or None when neither is given."""
    if sqm is not None and bortle is not None:
        raise EvkatError("give an SQM reading or a Bortle class, not both")
    if sqm is not None:
        return check_sqm(sqm)
    if bortle is not None:
        return bortle_to_sqm(bortle)
    return None


def van_rhijn(view_zenith, layer_height_km=AIRGLOW_HEIGHT_KM, altitude_km=0.0):
    """van Rhijn's (1921) factor: the brightening of a thin emitting layer at height h seen at
    zenith angle Z, relative to the zenith,

    V(Z) = [1 − (R/(R + h))²·sin²Z]^(−1/2),

    R = 6371 km + the observer's altitude, h the layer's height above the observer (the path
    length through a thin spherical shell). Z up to 90° + dip; ≈ 6 at the horizon for 90 km.
    """
    z = check_range("view_zenith", view_zenith, 0.0, 180.0, "0…180 degrees")
    H = check_range("altitude_km", altitude_km, 0.0, layer_height_km,
                    f"0…{layer_height_km:g} km (below the layer)")
    r = (EARTH_RADIUS_KM + H) / (EARTH_RADIUS_KM + layer_height_km)
    return 1.0 / np.sqrt(1.0 - (r * np.sin(z * _RAD)) ** 2)


def _extinction_gain(view_zenith, extinction):
    """10^(−0.4·k·(X − 1)) with K&S's X(Z) (eq. 3), Z clipped to 90°: light from beyond the air
    dimmed by the extra air mass relative to the zenith, where the floor is measured."""
    z = np.minimum(np.asarray(view_zenith, float), 90.0)
    x = 1.0 / np.sqrt(1.0 - 0.96 * np.sin(z * _RAD) ** 2)
    return x, 10.0 ** (-0.4 * np.asarray(extinction, float) * (x - 1.0))


# ---------------------------------------------------------------------------------------------
# The floor


def natural_glow(view_zenith, *, zenith_mag=NATURAL_ZENITH_MAG, extinction=0.2,
                 altitude_km=0.0):
    """Natural night-sky luminance (cd/m²) in a direction: airglow, zodiacal light, starlight.

    L(Z) = L₀·[a·V(Z) + z + s]·10^(−0.4·k·(X(Z) − 1))

    L₀ the zenith value (``zenith_mag``, default :data:`NATURAL_ZENITH_MAG`, independent of the
    observer's altitude: paper Section 3.13), a, z, s the shares of :data:`NATURAL_SHARES`,
    V(Z) the van Rhijn factor of the airglow layer (:func:`van_rhijn`), X(Z) K&S's air mass and
    k the V extinction (the zenith value already includes the zenith's). The zodiacal light and
    starlight are taken uniform (their real patterns follow the ecliptic and the Milky Way).
    """
    m = check_range("natural zenith brightness", zenith_mag, 16.0, 25.0, "16…25 mag/arcsec²")
    vr = van_rhijn(view_zenith, altitude_km=np.minimum(altitude_km, AIRGLOW_HEIGHT_KM - 1.0))
    _, gain = _extinction_gain(view_zenith, extinction)
    a = NATURAL_SHARES["airglow"]
    return mag_to_luminance(m) * (a * vr + (1.0 - a)) * gain


def artificial_glow(view_zenith, site_sqm_mag, *, natural_zenith_mag=NATURAL_ZENITH_MAG,
                    extinction=0.2):
    """Artificial sky luminance (cd/m²) of a site whose darkest moonless zenith reads
    ``site_sqm_mag`` (mag/arcsec²; :func:`site_sqm` from an SQM reading or Bortle class).

    At the zenith: L_a = L(SQM) − L(natural zenith), ≥ 0 (an SQM reading darker than the
    natural default means no artificial light). Toward the horizon it brightens as light
    scattered in a uniformly lit layer, K&S 1991 eq. 2 (after Garstang 1989, PASP 101, 306):
    L_a(Z) = L_a·X(Z)·10^(−0.4·k·(X(Z) − 1)). Real light domes are directional (Walker's law
    for distance, Garstang's models for direction); this is their sky average.
    """
    if site_sqm_mag is None:
        return np.zeros(np.shape(view_zenith))
    la = np.maximum(mag_to_luminance(check_sqm(site_sqm_mag))
                    - mag_to_luminance(natural_zenith_mag), 0.0)
    x, gain = _extinction_gain(view_zenith, extinction)
    return la * x * gain
