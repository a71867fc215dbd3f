"""Convert the Stanford bunny of the npm package ``bunny`` into shref's scene mesh.

Usage::

    npm pack bunny && tar xzf bunny-1.0.1.tgz      # the package, from the npm registry
    python tools/make_bunny_mesh.py package/index.js

writes ``shref/reference/scenes/meshes/bunny.ply`` (binary PLY via Mitsuba's ``mi.Mesh``):
the package's vertex positions and triangles unchanged but for a similarity transform
(centred on the vertical axis, resting on y = -1, 1.6 units tall, +Y up as the scan), with
area-weighted vertex normals (the scan has none) and triangles wound outwards.

Source: the Stanford 3D Scanning Repository (Stanford University Computer Graphics
Laboratory, http://graphics.stanford.edu/data/3Dscanrep/), "Bunny" (G. Turk and
M. Levoy, 1994), as packaged for npm by M. Lysenko (package ``bunny`` 1.0.1, licence
"Public Domain"; the repository asks that the Stanford Computer Graphics Laboratory be
credited when the model is used). The npm package is its low-resolution reconstruction
(1839 vertices, 3674 triangles).
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
OUTPUT = REPO / "shref" / "reference" / "scenes" / "meshes" / "bunny.ply"


def read_package(index_js: Path) -> tuple[np.ndarray, np.ndarray]:
    """(positions (N, 3), triangles (F, 3)) from the package's ``index.js``."""
    text = index_js.read_text(encoding="utf-8")
    arrays = {}
    for name in ("positions", "cells"):
        match = re.search(rf"exports\.{name}\s*=\s*(\[\[.*?\]\])", text, re.S)
        if match is None:
            raise SystemExit(f"{index_js}: no exports.{name} array")
        arrays[name] = np.asarray(json.loads(match.group(1)))
    return arrays["positions"].astype(np.float64), arrays["cells"].astype(np.int64)


def vertex_normals(pos: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(unit area-weighted vertex normals, faces wound so face normals point outwards)."""
    cross = np.cross(pos[faces[:, 1]] - pos[faces[:, 0]], pos[faces[:, 2]] - pos[faces[:, 0]])
    centre = pos.mean(axis=0)
    outward = np.sum(cross * (pos[faces].mean(axis=1) - centre))
    if outward < 0:
        faces, cross = faces[:, ::-1], -cross
    normals = np.zeros_like(pos)
    for k in range(3):
        np.add.at(normals, faces[:, k], cross)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return normals, np.ascontiguousarray(faces)


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__)
        return 2
    pos, faces = read_package(Path(argv[0]))
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    scale = 1.6 / (hi[1] - lo[1])
    pos = (pos - [(lo[0] + hi[0]) / 2, lo[1], (lo[2] + hi[2]) / 2]) * scale + [0.0, -1.0, 0.0]
    normals, faces = vertex_normals(pos, faces)

    sys.path.insert(0, str(REPO))
    from shref._backend import select_variant

    select_variant()
    import mitsuba as mi

    mesh = mi.Mesh("bunny", vertex_count=len(pos), face_count=len(faces),
                   has_vertex_normals=True, has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(pos.astype(np.float32).ravel())
    params["vertex_normals"] = mi.Float(normals.astype(np.float32).ravel())
    params["faces"] = mi.UInt32(faces.astype(np.uint32).ravel())
    params.update()
    mesh.write_ply(str(OUTPUT))
    print(f"wrote {OUTPUT} ({len(pos)} vertices, {len(faces)} triangles)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
