"""Image files: PNG for 8-bit pictures, OpenEXR and Radiance .hdr for float pictures, FITS for
the absolute luminance.

:func:`save` picks the format from the file's extension:

- ``.png``: 8-bit RGB or RGBA (Pillow); the scene's parameters go into text chunks.
- ``.exr``: float32 RGB, ZIP-compressed (the ``openexr`` package, the reference library's own
  binding); the parameters go into header attributes.
- ``.hdr``: Radiance RGBE (8-bit mantissas with a shared exponent: about 1 % precision),
  encoded by ``imagecodecs``; the parameters go into ``#`` comment lines of the header.
- ``.fits``: the absolute luminance Y = 1e4·W3·F of each channel in cd/m²
  (:func:`evkat.sky.absolute_luminance`), float32, shape (3, height, width) with the R, G, B
  planes along the third FITS axis, written by ``astropy.io.fits``. The rows are stored bottom
  up, so that FITS viewers (whose first row is at the bottom) show the zenith at the top. The
  header holds the scene's parameters.

Float pictures (EXR, HDR) hold the model's indicatrix F, the quantity the tone maps take; the
header records W3 so that 1e4·W3·F gives cd/m². Nothing that is not finite is ever written.

Every format is encoded in memory first and then written through :mod:`evkat.files`: a
temporary name in the same folder, fsynced and renamed, so a full disk or an interrupt leaves
no truncated or empty picture behind, and the error is one line ("no space left on device").
"""

from __future__ import annotations

import io
import math
from pathlib import Path

import numpy as np

from .. import files
from ..errors import EvkatError

#: File formats by extension.
FORMATS = {".png": "PNG", ".exr": "OpenEXR", ".hdr": "Radiance HDR", ".fits": "FITS", ".fit": "FITS"}

#: FITS keywords for the scene parameters (others become HIERARCH cards).
FITS_KEYS = {"model": "SKYMODEL", "sun_zenith": "SUNZEN", "sun_azimuth": "SUNAZ", "altitude_km": "ALTKM",
             "turbidity": "TURBID", "ozone_du": "OZONEDU", "atmosphere": "ATMOS",
             "albedo": "ALBEDO", "projection": "PROJ", "zoom": "ZOOM",
             "center_azimuth": "CENTAZ", "W3": "W3", "time": "DATE-OBS", "site": "SITE",
             "latitude": "LAT", "longitude": "LON"}


def _format(path):
    ext = Path(path).suffix.lower()
    if ext not in FORMATS:
        raise EvkatError(f"file {str(path)!r} has an unknown extension; allowed: {', '.join(FORMATS)}")
    return ext


def _finite(image, what):
    if not np.isfinite(image).all():
        raise EvkatError(f"{what} holds values that are not finite; nothing was written")


def _bytes_image(image):
    a = np.asarray(image)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
        raise EvkatError(f"a PNG needs 8-bit RGB(A) of shape (height, width, 3 or 4); got "
                         f"{a.dtype} {a.shape} (render with a tone map)")
    return a


def _float_image(image, ext):
    a = np.asarray(image)
    if a.dtype.kind != "f" or a.ndim != 3 or a.shape[2] != 3:
        raise EvkatError(f"a {FORMATS[ext]} file needs float RGB of shape (height, width, 3); got "
                         f"{a.dtype} {a.shape} (render with tone=None)")
    _finite(a, "the picture")
    return np.ascontiguousarray(a, dtype=np.float32)


def metadata_text(metadata) -> dict:
    """``metadata`` as the strings a file records: str → str, floats to 10 significant digits
    (PNG text chunks, HDR comment lines, a video's description)."""
    return {str(k): (f"{v:.10g}" if isinstance(v, float) else str(v)) for k, v in (metadata or {}).items()}


def png_bytes(image, metadata=None, *, compress_level=1) -> bytes:
    """A PNG file's bytes for an 8-bit RGB or RGBA picture (Pillow); ``metadata`` goes into
    text chunks.

    ``compress_level`` 0…9 is zlib's: the default 1 is for serving (an 800×200 sky encodes in
    about 20 ms, against 60 ms at 6, for files 45 % larger); :func:`save` uses 6.
    """
    from PIL import Image, PngImagePlugin

    a = _bytes_image(image)
    info = PngImagePlugin.PngInfo()
    for k, v in metadata_text(metadata).items():
        info.add_text(k, v)
    buf = io.BytesIO()
    Image.fromarray(a, "RGBA" if a.shape[2] == 4 else "RGB").save(
        buf, format="PNG", pnginfo=info, compress_level=compress_level)
    return buf.getvalue()


def exr_bytes(image, metadata=None) -> bytes:
    """An OpenEXR file's bytes for a float RGB picture: float32, ZIP-compressed; the metadata
    goes into ``evkat_*`` header attributes (numbers as floats, the rest as strings)."""
    try:
        import OpenEXR
    except ImportError:  # pragma: no cover - a listed dependency
        raise EvkatError("writing .exr needs the 'openexr' package (pip install openexr)") from None
    a = _float_image(image, ".exr")
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    for k, v in (metadata or {}).items():
        number = isinstance(v, (int, float)) and not isinstance(v, bool)
        header[f"evkat_{k}"] = float(v) if number else str(v)
    # To a stream (openexr >= 3.5): written to a file by name, the library reports a full
    # disk as a RuntimeError with no errno.
    buf = io.BytesIO()
    OpenEXR.File(header, {"RGB": a}).write(buf)
    return buf.getvalue()


def hdr_bytes(image, metadata=None) -> bytes:
    """A Radiance RGBE (.hdr) file's bytes for a float RGB picture (run-length encoded)."""
    import imagecodecs

    a = _float_image(image, ".hdr")
    if (a < 0).any():
        raise EvkatError("a Radiance .hdr file cannot hold negative values; nothing was written")
    head = ["#?RADIANCE", "# written by evkat"]
    head += [f"# evkat {k}={v}" for k, v in metadata_text(metadata).items()]
    head += ["FORMAT=32-bit_rle_rgbe", "", f"-Y {a.shape[0]} +X {a.shape[1]}", ""]
    body = imagecodecs.rgbe_encode(a, header=False, rle=True)
    return "\n".join(head).encode("ascii", "replace") + body


def fits_hdul(luminance, metadata=None):
    """An astropy HDUList of an absolute luminance picture (cd/m², shape (height, width, 3))."""
    from astropy.io import fits

    Y = np.asarray(luminance, dtype=np.float64)
    if Y.ndim != 3 or Y.shape[2] != 3:
        raise EvkatError(f"a FITS luminance picture needs shape (height, width, 3); got {Y.shape}")
    _finite(Y, "the luminance")
    data = np.ascontiguousarray(np.moveaxis(Y[::-1], 2, 0), dtype=np.float32)
    hdu = fits.PrimaryHDU(data)
    h = hdu.header
    h["BUNIT"] = ("cd/m2", "absolute luminance Y = 1e4*W3*F of each channel")
    h["CHANNELS"] = ("R,G,B", "planes along NAXIS3: 680, 550, 440 nm")
    h["ROWORDER"] = ("bottom-up", "first row is the bottom of the picture")
    h["ORIGIN"] = "evkat"
    for k, v in (metadata or {}).items():
        value = v if isinstance(v, (int, float, str, bool)) else str(v)
        if isinstance(value, float) and not math.isfinite(value):
            value = str(value)
        h[FITS_KEYS.get(k, "HIERARCH " + k)] = value
    return fits.HDUList([hdu])


def save(path, image, *, scene=None, metadata=None, compress_level=6):
    """Write ``image`` to ``path`` in the format its extension names (see the module).

    Parameters
    ----------
    path : str or Path
        ``.png``, ``.exr``, ``.hdr`` or ``.fits``/``.fit``.
    image : ndarray (height, width, 3)
        uint8 (RGB or RGBA) for PNG; the float indicatrix F for EXR, HDR and FITS.
    scene : evkat.sky.Scene, optional
        Needed for FITS: its W3 turns F into cd/m². For the other formats its W3 is recorded.
    metadata : dict, optional
        The scene's parameters (Sun zenith, turbidity, ...), written as text chunks, header
        attributes or FITS cards.
    compress_level : int
        zlib's level 0…9 for PNG (see :func:`png_bytes`): 6 by default; 1 writes 3–5× faster
        for files about 1.5× larger.

    Returns
    -------
    Path
    """
    path = Path(path)
    ext = _format(path)
    meta = dict(metadata or {})
    if scene is not None and np.ndim(scene.W3) == 0:
        meta.setdefault("W3", float(scene.W3))
    if ext == ".png":
        data = png_bytes(image, meta, compress_level=compress_level)
    elif ext == ".exr":
        data = exr_bytes(image, meta)
    elif ext == ".hdr":
        data = hdr_bytes(image, meta)
    else:
        if scene is None:
            raise EvkatError("a FITS file holds cd/m² and needs the scene (save(..., scene=...))")
        from .. import sky

        F = _float_image(image, ext).astype(np.float64)
        buf = io.BytesIO()
        fits_hdul(sky.absolute_luminance(scene, F), meta).writeto(buf)
        data = buf.getvalue()
    return files.write_bytes(path, data)
