"""Reading texture images safely: colour textures sRGB-decoded, data textures kept linear."""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

# Decompression-bomb limit: refuse images above this many pixels (64 Mpx, e.g. 8192 x 8192).
MAX_PIXELS = 64 * 1024 * 1024


def read_image(path, where: str = "", colour: bool = True) -> np.ndarray:
    """Image file -> float32 (H,W,C) in [0,1], C in {1,3,4}; colour=True sRGB-decodes RGB (not alpha).

    Handles 8 and 16 bit, grey, grey+alpha, RGB, RGBA and palette PNGs. Raises UnreadableImage
    "<where>: file not found: <path>" (or "not a file"), else "<where>: <path>: <reason>" for files
    that are unreadable, not images, truncated, empty or too large (without `where`: "<path>: ...").
    """
    from PIL import Image

    from .colour import srgb_to_linear

    path = Path(path)
    if not path.is_file():
        what = "not a file" if path.exists() else "file not found"
        raise UnreadableImage(f"{where}: {what}: {path}" if where else f"{path}: {what}")
    label = f"{where}: {path}" if where else str(path)
    Image.MAX_IMAGE_PIXELS = MAX_PIXELS
    too_large = f"{label}: image is above the safety limit of {MAX_PIXELS} pixels"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)   # PIL warns above the limit
            with Image.open(path) as im:
                w, h = im.size
                if w * h > MAX_PIXELS:
                    raise _Refused(f"image is {w}x{h}, above the safety limit of {MAX_PIXELS} pixels")
                im.load()
                arr = _to_array(im)
                if im.format == "PNG" and _png_colour_16(path):
                    arr = _png_colour_16_bit(path)
    except _Refused as exc:
        raise UnreadableImage(f"{label}: {exc}") from None
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise UnreadableImage(too_large) from None
    except Exception as exc:  # PIL raises many types for garbage/truncated data
        raise UnreadableImage(f"{label}: {_problem(exc)}") from None
    if arr.size == 0 or arr.shape[0] == 0 or arr.shape[1] == 0:
        raise UnreadableImage(f"{label}: image has zero size")
    if colour:
        n = 1 if arr.shape[2] in (1, 2) else 3
        arr[..., :n] = srgb_to_linear(arr[..., :n])
    return arr.astype(np.float32)


class UnreadableImage(ValueError):
    """An image file read_image does not take (missing, not an image, damaged, too large); the
    message names `where` and the file."""


def _problem(exc: Exception) -> str:
    """What a PIL exception says about the file, in words."""
    from PIL import UnidentifiedImageError

    if isinstance(exc, UnidentifiedImageError):
        return "cannot read image: not an image file (or not a format Pillow reads)"
    if isinstance(exc, OSError) and exc.strerror:
        return f"cannot read ({exc.strerror})"
    return f"cannot read image: truncated or corrupt ({' '.join(str(exc).split()) or type(exc).__name__})"


class _Refused(ValueError):
    """An image PIL can read that read_image will not take (too large, unsupported mode)."""


def _png_colour_16(path: Path) -> bool:
    """True for a 16-bit PNG in colour or with alpha (IHDR bit depth 16, colour type 2, 4 or 6):
    the ones Pillow reads at 8-bit precision (it keeps the high byte)."""
    with open(path, "rb") as fh:
        head = fh.read(26)
    return len(head) == 26 and head[24] == 16 and head[25] in (2, 4, 6)


def _png_colour_16_bit(path: Path) -> np.ndarray:
    """A 16-bit colour PNG at its full precision, float (H,W,3|4) in [0,1], via OpenCV (which reads
    it as BGR(A) uint16; grey+alpha comes back as BGRA with the grey repeated)."""
    import cv2

    a = cv2.imdecode(np.fromfile(path, np.uint8), cv2.IMREAD_UNCHANGED)
    if a is None or a.dtype != np.uint16 or a.ndim != 3:
        raise _Refused("cannot read the 16-bit PNG at full precision")
    order = [2, 1, 0, 3][:a.shape[2]]
    return a[..., order].astype(np.float64) / 65535.0


def _to_array(im) -> np.ndarray:
    """PIL image -> float (H,W,C) in [0,1], keeping alpha; palette expanded; 16-bit scaled by 65535."""
    if im.mode == "P":
        im = im.convert("RGBA" if "transparency" in im.info else "RGB")
    if im.mode == "1":
        im = im.convert("L")
    if im.mode == "F":
        raise _Refused(f"expected an 8 or 16 bit image (grey, grey+alpha, RGB, RGBA or palette), found mode {im.mode}")
    if im.mode in ("I;16", "I;16B", "I;16L", "I"):
        a = np.asarray(im, dtype=np.float64)
        scale = 65535.0 if a.max(initial=0) > 255 or im.mode.startswith("I;16") else 255.0
        return (a / scale)[..., None]
    if im.mode not in ("L", "LA", "RGB", "RGBA"):
        im = im.convert("RGBA" if "A" in im.getbands() or "transparency" in im.info else "RGB")
    a = np.asarray(im)
    scale = 65535.0 if a.dtype == np.uint16 else 255.0
    a = a.astype(np.float64) / scale
    return a[..., None] if a.ndim == 2 else a
