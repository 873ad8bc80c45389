"""Evkat: what will the sky look like, and how bright will it be, from here, tonight?

The package is layered (lower layers never import higher ones):

- ``evkat.sky``: the paper's semi-analytical sky model (scene, row and pixel terms).
- ``evkat.pictures.render`` / ``evkat.pictures.output``: panoramas, fisheye views, tone maps and image files.
- ``evkat.astro.position`` / ``evkat.astro.ephemeris`` / ``evkat.astro.sites``: the Sun from time and place,
  ozone, and the night's twilight events.
- ``evkat.devices.gps``: NMEA 0183 from a serial GPS receiver.
- ``evkat.night.twilight``, ``evkat.night.report``, ``evkat.night.plots``, ``evkat.night.timelapse``: tonight's products.
- ``evkat.cli`` and ``evkat.web``: the faces.

Importing ``evkat`` itself is cheap and changes nothing global (no import hook, no warning
filter, no matplotlib backend); each submodule imports what it needs. astropy is configured
offline where Evkat uses it; a program using astropy itself calls
``evkat.astro.offline.configure()`` (docs/position.md).
"""

__version__ = "0.1.0"
#: How files, pages and logs name the program that made them.
SOFTWARE = f"evkat {__version__}"
