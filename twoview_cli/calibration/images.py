"""Reading images: verified completely before use, refused when too large or too small.

Pillow reads the header (size, mode) first, so an image declaring more pixels than the limit
(a decompression bomb) is refused before any decoding; then it decodes the whole file with
``LOAD_TRUNCATED_IMAGES`` off, so a truncated or corrupt file is an ImageError, never a
partial decode.  Pillow's libjpeg-turbo decode is bit-identical to OpenCV's.
"""

import os
import sys
import threading
import warnings
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ImageError

if TYPE_CHECKING:  # numpy is imported where it is used
    import numpy as np

DEFAULT_MAX_PIXELS = 100_000_000
MIN_SIDE = 64            # DIS flow fails (or crashes) on images with a side below ~32 px
FORMATS = ("JPEG", "PNG", "TIFF", "BMP", "PPM", "WEBP")    # what Pillow may open
_GREY16 = ("I;16", "I;16L", "I;16B", "I;16N")
_LOCK = threading.Lock()


@contextmanager
def _c_stderr(active):
    """Collect what C code writes on file descriptor 2 (libtiff reports decoding errors there
    instead of to Pillow) -> a list that receives the text when the block ends."""
    import tempfile
    text = []
    if not active:
        yield text
        return
    try:
        sys.stderr.flush()
    except (OSError, ValueError):
        pass
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield text
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text.append(tmp.read(4096).decode(errors="replace"))


def _open(path, max_pixels):
    """Header, then a full decode -> PIL image (loaded).  Raises ImageError."""
    with _LOCK:
        im = _header(path, max_pixels)
        _decode(im, path)
    return im


def _header(path, max_pixels):
    """The header alone -> PIL image, not decoded yet (size and mode known).  Refuses more
    than max_pixels or a side below MIN_SIDE.  Raises ImageError.  Call under _LOCK."""
    from PIL import Image, UnidentifiedImageError
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # Pillow warns on odd EXIF or huge images
        limit, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None   # our limit applies
        try:
            im = Image.open(path, formats=FORMATS)
        except UnidentifiedImageError as e:
            raise ImageError(f"image {path} cannot be decoded: not a JPEG, PNG, TIFF, BMP, "
                             "PNM or WebP file, or its header is corrupt") from e
        except Exception as e:      # a plugin parsing random bytes may raise anything
            raise ImageError(f"image {path} cannot be decoded ({_one_line(e)})") from e
        finally:
            Image.MAX_IMAGE_PIXELS = limit
    w, h = im.size
    if w * h > max_pixels:
        im.close()
        raise ImageError(f"image {path} declares {w}x{h} = {w * h / 1e6:.1f} MP, more than "
                         f"the limit of {max_pixels / 1e6:.1f} MP (raise it with --max-pixels)")
    if min(w, h) < MIN_SIDE:
        im.close()
        raise ImageError(f"image {path} is {w}x{h}; the optical flow needs at least "
                         f"{MIN_SIDE} px per side")
    return im


def _decode(im, path):
    """Decode the whole file (at the draft size, when one was asked) with truncation an error.
    Raises ImageError.  Call under _LOCK."""
    from PIL import ImageFile
    ImageFile.LOAD_TRUNCATED_IMAGES = False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            with _c_stderr(im.format == "TIFF") as said:
                im.load()
        except Exception as e:     # truncated or corrupt data; any decoder error
            im.close()
            raise ImageError(f"image {path} is truncated or corrupt ({_one_line(e)})") from e
    errors = [ln for ln in "".join(said).splitlines() if ln.strip() and "Warning" not in ln]
    if errors:
        im.close()
        raise ImageError(f"image {path} is corrupt ({_one_line(errors[0])})")


def _one_line(e):
    return " ".join(str(e).split())[:200] or type(e).__name__


def _arrays(im, path, want_colour=True):
    """PIL image -> (grey uint8 (H, W), colour RGB uint8 (H, W, 3), or None unless
    want_colour)."""
    import cv2
    import numpy as np
    mode = im.mode
    if mode in _GREY16 or mode == "I":
        a = np.asarray(im)
        if mode == "I" and (a.min() < 0 or a.max() > 65535):
            raise ImageError(f"image {path} has 32-bit pixels outside the 16-bit range")
        grey = np.round(a.astype(np.float64) / 257.0).astype(np.uint8)
    elif mode in ("L", "1", "LA", "La"):
        grey = np.asarray(im.convert("L"))
    elif mode in ("F", "I;16S"):
        raise ImageError(f"image {path} has unsupported pixel type {mode} (floating point "
                         "or signed); give an 8- or 16-bit image")
    else:
        colour = np.ascontiguousarray(np.asarray(im.convert("RGB")))
        return cv2.cvtColor(colour, cv2.COLOR_RGB2GRAY), colour
    grey = np.ascontiguousarray(grey)
    return grey, np.repeat(grey[:, :, None], 3, axis=2) if want_colour else None


def _check_file(path):
    if not path.is_file():
        raise ImageError(f"image {path} does not exist" if not path.exists()
                         else f"image {path} is not a regular file")
    if path.stat().st_size == 0:
        raise ImageError(f"image {path} cannot be decoded: the file is empty")


def _convert(im, path, want_colour=True):
    """_arrays with conversion errors as ImageError; closes im."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return _arrays(im, path, want_colour)
    except (ValueError, OSError) as e:
        if isinstance(e, ImageError):
            raise
        raise ImageError(f"image {path} cannot be converted ({_one_line(e)})") from e
    finally:
        im.close()


def load_image(path: str | Path,
               max_pixels: int = DEFAULT_MAX_PIXELS) -> "tuple[np.ndarray, np.ndarray]":
    """Read an image (8/16-bit; grey, grey+alpha, palette, RGB, RGBA, CMYK; JPEG, PNG, TIFF,
    BMP, PNM, WebP).  -> (grey uint8 (H, W), colour RGB uint8 (H, W, 3)); 16-bit values are
    scaled by 1/257, alpha is dropped, the first frame of a multi-frame file is used.

    Raises ImageError when the file is missing, not an image, truncated or corrupt, declares
    more than ``max_pixels`` pixels (checked on the header, before decoding) or has a side
    shorter than MIN_SIDE.
    """
    path = Path(path)
    _check_file(path)
    return _convert(_open(path, max_pixels), path)


def image_size(path: str | Path, max_pixels: int = DEFAULT_MAX_PIXELS) -> tuple[int, int]:
    """(width, height) from the header alone, with load_image's checks of the header.
    Raises ImageError."""
    path = Path(path)
    _check_file(path)
    with _LOCK:
        im = _header(path, max_pixels)
    size = im.size
    im.close()
    return size


def load_image_reduced(path: str | Path, size: tuple[int, int], colour: bool = True,
                       max_pixels: int = DEFAULT_MAX_PIXELS, colour_side: int = 0
                       ) -> "tuple[np.ndarray, np.ndarray | None, tuple[int, int]]":
    """Read an image for a flow at ``size`` = (w, h) <= its own size: a JPEG is decoded in
    Pillow's draft mode at the smallest of 1, 1/2, 1/4, 1/8 of its size that is still at least
    ``size`` (libjpeg scales in the DCT: the file is still read and verified whole), then
    reduced to exactly ``size`` by area averaging (exact 2x2 halvings, then INTER_AREA); other
    formats are decoded whole.  Without ``colour`` a colour JPEG is decoded as its luma alone;
with it, the decoded copy keeps at least ``colour_side`` px on its longest side (pictures).

    -> (grey uint8 (h, w), colour RGB uint8 at the decoded size (H', W', 3) or None, full
    (width, height) of the file).  Raises ImageError as load_image does.
    """
    path = Path(path)
    _check_file(path)
    with _LOCK:
        im = _header(path, max_pixels)
        full = im.size
        k = min(1.0, colour_side / max(full)) if colour else 0.0
        ask = (max(size[0], round(k * full[0])), max(size[1], round(k * full[1])))
        if im.format == "JPEG" and ask != full:
            im.draft("RGB" if colour else "L", ask)
        _decode(im, path)
    grey, rgb = _convert(im, path, colour)
    return reduce_to(grey, size), rgb, full


def reduce_to(grey: "np.ndarray", size: tuple[int, int]) -> "np.ndarray":
    """grey (H, W) reduced to size = (w, h) by area averaging: exact 2x2 halvings while both
    sides stay at least twice the target and even (OpenCV's fast integer path), then one
    INTER_AREA step (the reduction correspondences.flow applies to full-size images)."""
    import cv2
    out = grey
    while (out.shape[1] >= 2 * size[0] and out.shape[0] >= 2 * size[1]
           and out.shape[0] % 2 == 0 and out.shape[1] % 2 == 0):
        out = cv2.resize(out, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
    return out if out.shape[::-1] == tuple(size) else cv2.resize(out, tuple(size),
                                                                   interpolation=cv2.INTER_AREA)
