"""Image files decoded to intensities: the one place Pillow is called, for every image reader.

Every failure names the file: a folder, a missing or empty file, bytes that are no image, a cut
or corrupt one. The size and page count are read from the header alone (:func:`image_frames`),
so that a reader can refuse a grid too large for memory before any pixel is decoded.

Intensities (:func:`read_gray`) are fractions of white in [0, 1]: 8-bit images are divided by
255, 16-bit by 65535, 1-bit are 0/1, float images must already lie in [0, 1]; colour images are
converted to luma first.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from uavnav.errors import MapError, error_detail
from uavnav.maps.files import check_file, describe_bytes

#: File suffixes read as images (a folder of slices keeps only these).
IMAGE_SUFFIXES = (".png", ".pgm", ".ppm", ".pbm", ".bmp", ".gif", ".jpg", ".jpeg", ".tif", ".tiff")


def _open(path: Path) -> Image.Image:
    """Open lazily (header only); every failure names the file."""
    check_file(path, f"image file {path}", "an image file")
    try:
        with warnings.catch_warnings():
            # A huge image is refused by its reader's check_size, with a clearer message.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            warnings.simplefilter("ignore", UserWarning)  # "Corrupt EXIF data": errors follow
            return Image.open(path)
    except Image.DecompressionBombError as exc:
        raise MapError(f"image file {path} is too large to read as a map: {exc}") from None
    except UnidentifiedImageError:
        with open(path, "rb") as handle:
            head = handle.read(64)
        raise MapError(
            f"image file {path} is not a readable image ({', '.join(IMAGE_SUFFIXES)}): "
            f"{describe_bytes(head)}"
        ) from None
    except Exception as exc:  # Pillow's plugins raise many types for a corrupt header
        raise MapError(f"image file {path} is not a readable image: {error_detail(exc)}") from None


def image_frames(path: str | Path) -> tuple[int, int, int]:
    """(height, width, pages) of an image file, read from its header only."""
    path = Path(path)
    with _open(path) as im:
        width, height = im.size
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                pages = int(getattr(im, "n_frames", 1))
        except Exception as exc:  # counting pages walks the file: a cut one fails here
            detail = error_detail(exc)
            raise MapError(
                f"image file {path} is truncated or corrupt (counting its pages): {detail}"
            ) from None
    if width < 1 or height < 1:
        raise MapError(f"image file {path} is empty ({width}×{height} pixels)")
    return height, width, pages


def _frame_to_gray(im: Image.Image, path: Path) -> np.ndarray:
    """The current frame as float intensities in [0, 1], shape (height, width)."""
    mode = im.mode
    if mode == "1":
        return np.asarray(im, dtype=bool).astype(float)
    if mode.startswith("I;16"):
        return np.asarray(im).astype(float) / 65535.0
    if mode == "I":
        return np.asarray(im).astype(float) / 65535.0
    if mode == "F":
        arr = np.asarray(im, dtype=float)
        if not np.all(np.isfinite(arr)) or arr.min() < 0 or arr.max() > 1:
            raise MapError(f"image file {path}: float pixels must lie in [0, 1]")
        return arr
    if mode != "L":
        im = im.convert("LA" if "A" in mode else "L").convert("L")
    return np.asarray(im, dtype=float) / 255.0


def read_gray(path: str | Path, page: int = 0) -> np.ndarray:
    """One page of an image as intensities in [0, 1], shape (height, width)."""
    path = Path(path)
    with _open(path) as im:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                warnings.simplefilter("ignore", UserWarning)
                im.seek(page)
                im.load()
                gray = _frame_to_gray(im, path)
        except MapError:
            raise
        except Exception as exc:  # Pillow raises OSError, EOFError, ValueError, SyntaxError...
            raise MapError(
                f"image file {path} cannot be decoded (page {page}; truncated or corrupt?): "
                f"{error_detail(exc)}"
            ) from None
    if gray.size == 0:
        raise MapError(f"image file {path} is empty (no pixels)")
    return gray
