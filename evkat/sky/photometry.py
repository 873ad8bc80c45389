"""Surface brightness and luminance: the paper's conversion (Section 3.13: Yz = 108·10^(−0.4·Iz)
kcd/m²), mag/arcsec² (V) ↔ cd/m².

Its own module, importing numpy only, so that what reads or draws brightness without
computing a sky (the report's figure, drawn in a second process by
:mod:`evkat.night.figure_process`; a curve read back) does not import numba with the model.
"""

from __future__ import annotations

import numpy as np

from ..errors import check_range

#: Luminance of a surface brightness of 0 mag/arcsec², cd/m² (Section 3.13: Yz = 108·10^(−0.4·Iz)
#: kcd/m²).
MAG0_LUMINANCE = 108000.0


def luminance_to_mag(luminance_cd_m2):
    """Surface brightness in mag/arcsec² of a luminance in cd/m² (L = 108000·10^(−0.4·m))."""
    L = check_range("luminance_cd_m2", luminance_cd_m2, 0.0, np.inf, "a luminance in cd/m² >= 0")
    with np.errstate(divide="ignore"):  # 0 cd/m² is +inf mag/arcsec²
        return -2.5 * np.log10(L / MAG0_LUMINANCE)


def mag_to_luminance(mag_arcsec2):
    """Luminance in cd/m² of a surface brightness in mag/arcsec²."""
    m = check_range("mag_arcsec2", mag_arcsec2, -np.inf, np.inf, "a surface brightness in mag/arcsec²")
    return MAG0_LUMINANCE * 10.0 ** (-0.4 * m)
