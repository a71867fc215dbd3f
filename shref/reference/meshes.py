"""Procedural meshes for the built-in scenes, written as PLY with Mitsuba's ``mi.Mesh``.

:func:`torus_mesh` tessellates a torus finely and stores its **exact** analytic normals
as vertex normals: the shading normal is the torus' own, only the geometry is faceted
(facets tilt by at most π/segments from the shading normal, so the self-occlusion of
directions below the facet that GROUNDWORK warns about stays within that angle). A torus
has every kind of curvature: positive outside, negative inside (a concave, self-occluding
saddle region), zero on the top and bottom circles.

Regenerate the committed mesh with ``python -m shref.reference.meshes``.
"""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

import numpy as np

from .._atomic import atomic_path

__all__ = ["torus_arrays", "torus_mesh", "write_torus_ply", "TORUS_DEFAULTS"]

#: Parameters of the committed ``scenes/meshes/torus.ply``.
TORUS_DEFAULTS = {"major_radius": 1.0, "minor_radius": 0.4, "segments": 256, "rings": 128}


def torus_arrays(*, major_radius: float, minor_radius: float, segments: int, rings: int):
    """Vertices (N, 3), unit normals (N, 3) and faces (F, 3) of a torus about the +Y axis.

    Point (u, v) is ((R + r cos v) cos u, r sin v, (R + r cos v) sin u) with outward
    normal (cos v cos u, sin v, cos v sin u); ``segments`` steps in u, ``rings`` in v.
    Triangles are wound counter-clockwise seen from outside (face normals agree with the
    vertex normals).
    """
    if not (0 < minor_radius < major_radius) or segments < 3 or rings < 3:
        raise ValueError("need 0 < minor_radius < major_radius, segments >= 3, rings >= 3")
    u = 2.0 * math.pi * np.arange(segments) / segments
    v = 2.0 * math.pi * np.arange(rings) / rings
    cu, su = np.cos(u)[:, None], np.sin(u)[:, None]
    cv, sv = np.cos(v)[None, :], np.sin(v)[None, :]
    ring = major_radius + minor_radius * cv
    pos = np.stack(np.broadcast_arrays(ring * cu, minor_radius * sv, ring * su), -1)
    nrm = np.stack(np.broadcast_arrays(cv * cu, sv, cv * su), -1)
    i = np.arange(segments)[:, None]
    j = np.arange(rings)[None, :]

    def idx(a, b):
        return ((a % segments) * rings + (b % rings)).ravel()

    a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
    faces = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)])
    pos = pos.reshape(-1, 3)
    nrm = nrm.reshape(-1, 3)
    e1 = pos[faces[:, 1]] - pos[faces[:, 0]]
    e2 = pos[faces[:, 2]] - pos[faces[:, 0]]
    if np.sum(np.cross(e1, e2) * nrm[faces[:, 0]]) < 0:
        faces = faces[:, ::-1]
    return pos, nrm, np.ascontiguousarray(faces, dtype=np.uint32)


def torus_mesh(**params):
    """A ``mi.Mesh`` of :func:`torus_arrays` (active variant) with exact vertex normals."""
    import mitsuba as mi

    p = {**TORUS_DEFAULTS, **params}
    pos, nrm, faces = torus_arrays(**p)
    mesh = mi.Mesh("torus", vertex_count=pos.shape[0], face_count=faces.shape[0],
                   has_vertex_normals=True, has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(pos.astype(np.float32).ravel())
    params["vertex_normals"] = mi.Float(nrm.astype(np.float32).ravel())
    params["faces"] = mi.UInt32(faces.ravel())
    params.update()
    return mesh


def write_torus_ply(path: str | PathLike, **params) -> Path:
    """Write :func:`torus_mesh` as binary PLY to ``path`` atomically."""
    mesh = torus_mesh(**params)
    with atomic_path(path, suffix=".ply") as tmp:
        mesh.write_ply(str(tmp))
    return Path(path)


if __name__ == "__main__":  # pragma: no cover - regeneration helper
    from .._backend import select_variant
    from .scenes import SCENE_DIR

    select_variant()
    print(write_torus_ply(SCENE_DIR / "meshes" / "torus.ply"))
