"""Mesh files checked before Mitsuba loads them.

Mitsuba's PLY loader trusts the face indices: an index beyond the vertex count reads
past the vertex buffer (the process dies with SIGSEGV), and a negative one renders
garbage. :func:`check_mesh_file` reads a PLY file with ``plyfile`` (pure Python) and
refuses, naming the file: a file that does not parse, a face element without vertex
indices, faces with an index outside ``0 .. vertices - 1``, and vertex positions that are
not finite (NaN or infinite positions poison ray tracing and every per-vertex bake).

OBJ files are read the same way (a streaming pure-Python pass over the ``v``, ``vt``,
``vn`` and ``f`` statements): Mitsuba's OBJ loader refuses bad indices itself, but in its
own words, naming the scene rather than the mesh, and it reads a relative (negative)
index, which the OBJ format allows, as index 2^32 - 1; a file without faces ends in an
unrelated "Storing new normals" error. shref refuses, naming the mesh file: a statement
that does not parse (the line number, never its text), an index of 0, a negative index,
an index beyond the vertices (texture coordinates, normals) the file holds, a face of
fewer than three vertices, positions that are not finite, and a file with no faces.
Mitsuba serialized meshes are left to Mitsuba (it checks their format itself).
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

import numpy as np

from ..errors import ShrefInputError

__all__ = ["check_mesh_file", "check_obj_file"]


def _faces(face) -> np.ndarray:
    for name in ("vertex_indices", "vertex_index"):
        if name in face.data.dtype.names:
            column = face.data[name]
            if column.dtype == object:  # lists of varying length
                return np.concatenate([np.asarray(f, np.int64) for f in column]) if len(
                    column) else np.zeros(0, np.int64)
            return np.asarray(column, np.int64).ravel()
    raise ShrefInputError("PLY face element has no vertex_indices property", None)


def _obj_number(token: bytes) -> float:
    return float(token)  # ValueError for text: reported by line number


def check_obj_file(path: Path) -> None:
    """Refuse an OBJ mesh with bad statements, indices or positions (module docstring)."""
    counts = {b"v": 0, b"vt": 0, b"vn": 0}
    used = [[0, 0], [0, 0], [0, 0]]  # (min, max) index per slot: v, vt, vn
    kinds = (b"v", b"vt", b"vn")
    faces = bad_positions = 0
    with open(path, "rb") as fh:
        for number, raw in enumerate(fh, 1):
            words = raw.split(b"#", 1)[0].split()
            if not words or words[0] not in (b"v", b"vt", b"vn", b"f"):
                continue  # o, g, s, usemtl, mtllib, l, p, ... (Mitsuba ignores them)
            head, rest = words[0], words[1:]
            if head == b"f" and len(rest) < 3:
                raise ShrefInputError(f"line {number} of the OBJ mesh: a face needs at least "
                                      f"3 vertices, it has {len(rest)}", path)
            try:
                if head == b"f":
                    for corner in rest:
                        for slot, part in enumerate(corner.split(b"/")[:3]):
                            if part:
                                k = int(part)
                                lo, hi = used[slot]
                                used[slot] = [min(lo, k) if lo else k, max(hi, k)]
                    faces += 1
                else:
                    values = [_obj_number(t) for t in rest[:3]]
                    if head == b"v" and len(values) < 3:
                        raise ValueError
                    if head == b"v" and not all(math.isfinite(x) for x in values):
                        bad_positions += 1
                    counts[head] += 1
            except ValueError:
                raise ShrefInputError(  # the line itself is not quoted (file content)
                    f"line {number} of the OBJ mesh is not a valid "
                    f"{head.decode()!s} statement", path) from None
    if bad_positions:
        raise ShrefInputError(f"{bad_positions} of {counts[b'v']} OBJ vertex positions are "
                              "NaN or infinite", path)
    if not faces:
        raise ShrefInputError("OBJ mesh has no faces (f statements)", path)
    for (lo, hi), kind in zip(used, kinds, strict=True):
        n = counts[kind]
        if lo == 0 and hi == 0:
            continue  # not used
        if lo < 0:
            raise ShrefInputError(f"OBJ face {kind.decode()} index {lo} is relative "
                                  "(negative): Mitsuba's OBJ loader reads only absolute "
                                  f"indices 1 .. {n}", path)
        if n == 0:
            raise ShrefInputError(f"OBJ faces use {kind.decode()} indices but the file has no "
                                  f"{kind.decode()} statements", path)
        if lo < 1 or hi > n:
            raise ShrefInputError(f"OBJ face {kind.decode()} indices must be 1 .. {n} (the "
                                  f"file has {n} {kind.decode()} statements); found "
                                  f"{lo} .. {hi}", path)


def check_mesh_file(path: str | PathLike) -> None:
    """Refuse a PLY or OBJ mesh Mitsuba would crash on, misread or render as garbage
    (module docstring)."""
    path = Path(path)
    if not path.is_file():
        return
    if path.suffix.lower() == ".obj":
        check_obj_file(path)
        return
    if path.suffix.lower() != ".ply":
        return
    from plyfile import PlyData

    try:
        ply = PlyData.read(str(path))
    except Exception as exc:  # noqa: BLE001  (plyfile raises many kinds on bad files)
        # the exception text can quote the file; only its kind is shown
        raise ShrefInputError(f"cannot parse the PLY mesh ({type(exc).__name__})",
                              path) from None
    names = [e.name for e in ply.elements]
    if "vertex" not in names:
        raise ShrefInputError("PLY mesh has no vertex element", path)
    vertex = ply["vertex"]
    n = len(vertex.data)
    try:
        xyz = np.stack([np.asarray(vertex.data[c], np.float64) for c in "xyz"], -1)
    except (ValueError, KeyError):
        raise ShrefInputError("PLY vertex element lacks x, y, z", path) from None
    if not np.all(np.isfinite(xyz)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(xyz), axis=1)))
        raise ShrefInputError(f"{bad} of {n} PLY vertex positions are NaN or infinite", path)
    if "face" in names:
        try:
            idx = _faces(ply["face"])
        except ShrefInputError as exc:
            raise ShrefInputError(exc.problem, path) from None
        if idx.size and (idx.min() < 0 or idx.max() >= n):
            raise ShrefInputError(f"PLY face indices must be 0 .. {n - 1} (the vertex count "
                                  f"is {n}); found {int(idx.min())} .. {int(idx.max())}", path)
