"""PLY files (ASCII and binary, through plyfile): the vertices, and the faces as triangles.

One reader for both uses of ``.ply``: a file with faces is a mesh, one without is a point cloud.
The header is checked first, so a file that declares more rows than its bytes could hold is
refused before plyfile allocates them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavnav.errors import MapError, error_detail
from uavnav.maps.extras import require
from uavnav.maps.files import describe_bytes, read_bytes

#: Longest header read (bytes): real headers are a few hundred.
MAX_HEADER_BYTES = 65536
FORMATS = ("ascii", "binary_little_endian", "binary_big_endian")
#: Names of a face element's list of vertex indices, as writers spell it.
FACE_LISTS = ("vertex_indices", "vertex_index")


def check_header(path: Path) -> dict[str, int]:
    """Element name → declared row count, after checking that the file could hold them."""
    where = f"PLY file {path}"
    head = read_bytes(path, where, MAX_HEADER_BYTES)
    if not head.startswith(b"ply"):
        raise MapError(
            f"{where} is not a PLY file (it must start with 'ply'): {describe_bytes(head)}"
        )
    end = head.find(b"end_header")
    if end < 0:
        raise MapError(f"{where} has no 'end_header' line in its first {MAX_HEADER_BYTES} bytes")
    lines = head[:end].decode("ascii", errors="replace").splitlines()
    counts: dict[str, int] = {}
    fmt = None
    for line in lines:
        words = line.split()
        if len(words) >= 2 and words[0] == "format":
            fmt = words[1]
        if len(words) == 3 and words[0] == "element":
            try:
                counts[words[1]] = int(words[2])
            except ValueError:
                raise MapError(f"{where}: element {words[1]!r} has count {words[2]!r}") from None
    if fmt not in FORMATS:
        raise MapError(f"{where}: format must be one of {list(FORMATS)}, got {fmt!r}")
    data_bytes = path.stat().st_size - end
    rows = sum(counts.values())
    if any(n < 0 for n in counts.values()) or rows > data_bytes:
        raise MapError(
            f"{where} declares {rows:,} rows ({counts}) but only {data_bytes:,} bytes follow its "
            "header (truncated, or a corrupt count)"
        )
    return counts


def read_ply(path: str | Path) -> tuple[np.ndarray, np.ndarray | None]:
    """(vertices (N, 3) float64, triangles (M, 3) int64 or None when there is no face).

    Polygons are split into triangle fans; vertices with a non-finite coordinate are kept (the
    caller drops them from a cloud; a mesh needs every index)."""
    path = Path(path)
    where = f"PLY file {path}"
    counts = check_header(path)
    plyfile = require("plyfile", ".ply")
    try:
        data = plyfile.PlyData.read(str(path), mmap="c")  # rows without lists: one array read
    except Exception as exc:  # PlyParseError, ValueError, struct errors for corrupt data
        raise MapError(
            f"{where} cannot be read (truncated or corrupt?): {error_detail(exc)}"
        ) from None
    names = [element.name for element in data.elements]
    if "vertex" not in names:
        raise MapError(f"{where} has no 'vertex' element (it has {names})")
    vertex = data["vertex"]
    props = [p.name for p in vertex.properties]
    missing = [axis for axis in "xyz" if axis not in props]
    if missing:
        raise MapError(f"{where}: the vertex element lacks properties {missing} (it has {props})")
    try:
        vertices = np.column_stack([np.asarray(vertex[a], dtype=np.float64) for a in "xyz"])
    except (TypeError, ValueError) as exc:
        raise MapError(f"{where}: vertex x, y, z must be numbers: {error_detail(exc)}") from None
    if "face" not in names or counts.get("face", 0) == 0:
        return vertices, None
    face = data["face"]
    lists = [p.name for p in face.properties if p.name in FACE_LISTS]
    if not lists:
        raise MapError(
            f"{where}: the face element has no list {list(FACE_LISTS)} "
            f"(it has {[p.name for p in face.properties]})"
        )
    return vertices, triangulate(face[lists[0]], len(vertices), where)


def triangulate(polygons: object, n_vertices: int, where: str) -> np.ndarray:
    """Faces (a list of index lists) as triangle fans (M, 3), indices checked against
    ``n_vertices``."""
    try:
        polys = [np.asarray(p, dtype=np.int64).ravel() for p in polygons]  # type: ignore[attr-defined]
    except (TypeError, ValueError, OverflowError) as exc:
        raise MapError(f"{where}: face indices must be integers: {error_detail(exc)}") from None
    lengths = np.array([len(p) for p in polys], dtype=np.int64)
    short = np.flatnonzero(lengths < 3)
    if len(short):
        raise MapError(
            f"{where}: face {int(short[0])} has {int(lengths[short[0]])} vertices; a face needs "
            "at least 3"
        )
    if len(polys) and np.all(lengths == 3):
        triangles = np.stack(polys)
    else:
        fans = [np.column_stack([np.full(len(p) - 2, p[0]), p[1:-1], p[2:]]) for p in polys]
        triangles = np.concatenate(fans) if fans else np.zeros((0, 3), dtype=np.int64)
    bad = np.flatnonzero(np.any((triangles < 0) | (triangles >= n_vertices), axis=1))
    if len(bad):
        value = triangles[bad[0]]
        raise MapError(
            f"{where}: a face refers to vertices {value.tolist()}, but the file has "
            f"{n_vertices} vertices (indices 0..{n_vertices - 1})"
        )
    return triangles
