"""How right is Evkat? Its sky model against measured skies, twilight photometry and peer models.

- :mod:`~evkat.validation.kider`: the Kider et al. 2014 measured skies, the Sun's position per
  sample and its azimuth from each scan's symmetry.
- :mod:`~evkat.validation.peers`: CIE standard clear sky, Preetham 1999, LBL zenith luminance.
- :mod:`~evkat.validation.comparison`: the models against the scans (zenith, distribution, colour).
- :mod:`~evkat.validation.chromaticity`: CIE xy from Evkat's three channels.
- :mod:`~evkat.validation.photometry`: twilight (the paper's Table 1, the Patat et al. 2006
  Paranal V-band fit) and daylight zenith formulas.

``python -m evkat.validation [--data DIR] [--out DIR]`` regenerates the numbers and figures of
``docs/validation.md``; the data folder may also be given as $EVKAT_CLEAR_SKY.
"""
