"""The night floor and the whole sky: natural glow, artificial light, and the sum of the parts.

The sky's luminance in a direction is the sum of four named components, each counted once
(:func:`night_sky`):

- ``sun``: the paper's scattered sunlight without W3's nightglow constant 10⁻⁵
  (:func:`evkat.sky.moonlight.scattered_channels`). The paper's own night floor is
  1e4·10⁻⁵·F, F ≥ CTG·Ψ ≈ 0.002 at night: ≈ 2·10⁻⁴ cd/m², 21.8 mag/arcsec² at sea level and
  fainter from a mountain (CTG = 0.002·e^(−H/8.4)), whereas the real night glow does not depend
  on the observer's altitude (paper, Section 3.13). That constant is what :func:`natural_glow`
  replaces; the paper mode (:mod:`evkat.sky.paper`) keeps it, untouched.
- ``moon``: scattered moonlight (:mod:`evkat.sky.moonlight`, the paper's model with the Moon as
  the source, or Krisciunas & Schaefer 1991).
- ``natural``: airglow, zodiacal light and integrated starlight (:func:`natural_glow`).
- ``artificial``: light pollution from the observer's measure, an SQM reading or a Bortle class
  (:func:`artificial_glow`).

All luminances are cd/m² (photometric, ≈ V); surface brightness m = −2.5·log₁₀(L/108 000)
mag/arcsec² (:func:`evkat.sky.photometry.luminance_to_mag`). Angles in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import EvkatError, check_range
from .floor import NATURAL_ZENITH_MAG, artificial_glow, natural_glow, site_sqm
from .paper import EARTH, LUMA_WEIGHTS
from .photometry import luminance_to_mag
from .moonlight import (ks_moonlight, paper_extinction, paper_moonlight_channels,
                        scattered_channels, separation)

# ---------------------------------------------------------------------------------------------
# The whole sky


@dataclass(frozen=True)
class NightSky:
    """The sky's luminance in cd/m² by component (arrays shaped like the broadcast inputs)."""

    sun: np.ndarray
    moon: np.ndarray
    natural: np.ndarray
    artificial: np.ndarray
    moon_model: str = "paper"
    model: str = "paper"

    @property
    def total(self):
        return self.sun + self.moon + self.natural + self.artificial

    @property
    def mag(self):
        """The total as a surface brightness, mag/arcsec²."""
        return luminance_to_mag(self.total)

    def components(self):
        """{'sun', 'moon', 'natural', 'artificial', 'total'} → cd/m²."""
        return {"sun": self.sun, "moon": self.moon, "natural": self.natural,
                "artificial": self.artificial, "total": self.total}


#: The moonlight models :func:`night_sky` offers.
MOON_MODELS = ("paper", "ks")


def night_sky(view_zenith, view_azimuth, sun_zenith, sun_azimuth, moon_zenith=None,
              moon_azimuth=None, moon_magnitude=None, *, model="paper", moon_model="paper",
              altitude_km=0.0, turbidity=3.0, ozone_du=300.0, atmosphere=EARTH, sqm=None,
              bortle=None, natural_zenith_mag=None, extinction=None, params=None):
    """The sky's luminance per direction as the sum of its named components (:class:`NightSky`).

    Parameters
    ----------
    view_zenith, view_azimuth : the direction, degrees (zenith angle 0…90°+dip; azimuth from
        north through east).
    sun_zenith, sun_azimuth : the Sun's geometric zenith angle (0…180) and azimuth, degrees.
    moon_zenith, moon_azimuth, moon_magnitude : the Moon's (:func:`evkat.astro.moon.moon_position`);
        None: no moonlight.
    model : the sky model, "paper" (the paper's scattered light, :mod:`evkat.sky.moonlight`) or
        "measured" (:mod:`evkat.sky.measured`: its sunlight, and its moonlight with the air's
        corrections).
    moon_model : "paper" (the paper's model, or in measured mode the measured mode's, with the
        Moon as the source) or "ks" (Krisciunas & Schaefer 1991, in either mode).
    altitude_km, turbidity, ozone_du, atmosphere : the air, as :func:`evkat.sky.paper.scene_terms`.
    sqm, bortle : the site's darkest moonless zenith (one of them, or neither: no artificial
        light).
    natural_zenith_mag : the natural zenith floor, mag/arcsec²; default
        :data:`~evkat.sky.floor.NATURAL_ZENITH_MAG`, in measured mode its ``floor_zenith_mag``.
    extinction : the V extinction (mag per air mass) used by the floor and by K&S; default the
        paper's atmosphere's (:func:`evkat.sky.moonlight.paper_extinction`).
    params : the measured mode's coefficients (:class:`evkat.sky.measured.MeasuredSky`; default
        :data:`evkat.sky.measured.MEASURED`). The natural floor is always counted here, once:
        the sunlight is the mode's without W3's nightglow constant, whatever ``params.floor``.
    """
    from . import measured

    measured.check_model(model)
    if moon_model not in MOON_MODELS:
        raise EvkatError(f"moon model {moon_model!r} is not known: allowed 'paper' or 'ks'")
    k = (paper_extinction(altitude_km, turbidity, ozone_du) if extinction is None
         else check_range("extinction", extinction, 0.0, 5.0, "0…5 mag per air mass"))
    air = dict(altitude_km=altitude_km, turbidity=turbidity, ozone_du=ozone_du,
               atmosphere=atmosphere)
    vz = np.asarray(view_zenith, float)
    va = np.asarray(view_azimuth, float)
    if model == "measured":
        params = measured.MEASURED if params is None else measured.check_params(params)
        params = params.replace(floor=True)
        if natural_zenith_mag is None:
            natural_zenith_mag = params.floor_zenith_mag
        sun = measured.sunlight_channels(sun_zenith, vz, va - np.asarray(sun_azimuth, float),
                                         params=params, **air) @ LUMA_WEIGHTS
    else:
        sun = scattered_channels(sun_zenith, vz, va - np.asarray(sun_azimuth, float),
                                 **air) @ LUMA_WEIGHTS
    if natural_zenith_mag is None:
        natural_zenith_mag = NATURAL_ZENITH_MAG
    if moon_zenith is None:
        moon = np.zeros_like(sun)
    elif moon_model == "paper" and model == "measured":
        moon = measured.moonlight_channels(moon_zenith, vz, va - np.asarray(moon_azimuth, float),
                                           moon_magnitude, params=params, **air) @ LUMA_WEIGHTS
    elif moon_model == "paper":
        moon = paper_moonlight_channels(moon_zenith, vz, va - np.asarray(moon_azimuth, float),
                                        moon_magnitude, **air) @ LUMA_WEIGHTS
    else:
        rho = separation(vz, va, moon_zenith, moon_azimuth)
        moon = ks_moonlight(np.minimum(vz, 90.0), moon_zenith, rho, moon_magnitude, k)
    natural = natural_glow(vz, zenith_mag=natural_zenith_mag, extinction=k, altitude_km=altitude_km)
    artificial = artificial_glow(vz, site_sqm(sqm, bortle), natural_zenith_mag=natural_zenith_mag,
                                 extinction=k)
    shape = np.broadcast_shapes(np.shape(sun), np.shape(moon), np.shape(natural))
    b = lambda a: np.broadcast_to(a, shape)  # noqa: E731 - one shape for every component
    return NightSky(sun=b(sun), moon=b(moon), natural=b(natural), artificial=b(artificial),
                    moon_model=moon_model, model=model)
