"""Small image writers shared by the map tests."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np
from PIL import Image


def write_png(path: Path, pixels) -> Path:
    Image.fromarray(np.asarray(pixels)).save(path)
    return path


def write_pgm(path: Path, pixels) -> Path:
    """A binary (P5) 8-bit PGM written by hand, as map_server's saver does."""
    arr = np.asarray(pixels, dtype=np.uint8)
    header = f"P5\n{arr.shape[1]} {arr.shape[0]}\n255\n".encode()
    path.write_bytes(header + arr.tobytes())
    return path


def write_png_header(path: Path, width: int, height: int) -> Path:
    """A PNG that only declares its size (no pixel data): enough for a size check."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IEND", b""))
    return path
