"""Readers for cube-map files: six face files, OpenEXR stacked cubes, horizontal/vertical crosses.

All produce a :class:`~shref.envmap.cube.CubeEnvMap` in the canonical (OpenGL) face
orientation of :mod:`shref.envmap.cube`.

* ``cube-faces``: six files, given as a directory or a pattern containing ``{face}``.
  Face names (:data:`FACE_NAMINGS`): ``px nx py ny pz nz``, ``posx negx ...`` or glTF's
  ``right left top bottom front back`` (= px nx py ny pz nz, MANIFEST 'footprint_court',
  chosen there by a seam test). In a directory a file belongs to a face when its name,
  split at non-alphanumerics, contains the face's word. Faces are read as OpenGL faces,
  texel-centred grid.
* ``cube-stacked``: OpenEXR ``envmap=CUBE``: an s × 6s image, faces top to bottom
  +X, -X, +Y, -Y, +Z, -Z; inside face f (local row y' = y - f·s, column x, m = s - 1) the
  face coordinates (p_x, p_y) are +X: (m-y', x), -X: (m-y', m-x), +Y: (x, m-y'),
  -Y: (x, y'), +Z: (m-x, m-y'), -Z: (x, m-y'), a = 2p_x/m - 1, b = 2p_y/m - 1 and the
  direction is (±1, a, b), (a, ±1, b) or (a, b, ±1) (MANIFEST 'OpenEXR CUBE', measured).
  Texel nodes lie on the face edges (``grid="corners"``). The reader computes each
  pixel's direction from this formula and moves the pixel to the canonical texel with
  that direction (:func:`openexr_cube_to_canonical`), checking that this is a bijection.
* ``cross-horizontal`` (4N × 3N) and ``cross-vertical`` (3N × 4N): the cube unfolded with
  the canonical faces at these cells (row, column in face units)::

      horizontal:           vertical:
          . py .  .             . py .
          nx pz px nz           nx pz px
          . ny .  .             . ny .
                                . nz .   (nz turned by 180 degrees)

  With canonical faces every shared edge in the cross joins texels of the same cube
  edge (px's left column continues pz's right column, py's bottom row pz's top row, ...);
  in the vertical cross nz must be turned by 180° for its top edge to meet ny's bottom
  edge. This is the common layout of cmft and HDRShop crosses; other tools' crosses may
  differ by a mirror, which ``frame=`` corrects. Cells outside the cross are ignored.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ..errors import ShrefInputError
from .cube import FACE_NAMES, CubeEnvMap, direction_to_face, texel_nodes
from .imageio import IMAGE_SUFFIXES, read_image
from .validate import prepare_texels

__all__ = [
    "FACE_NAMINGS",
    "CROSS_LAYOUTS",
    "read_cube_faces",
    "read_cube_stacked",
    "read_cross",
    "cross_from_faces",
    "openexr_cube_to_canonical",
]

#: naming scheme -> file words of px, nx, py, ny, pz, nz
FACE_NAMINGS = {
    "px": ("px", "nx", "py", "ny", "pz", "nz"),
    "posx": ("posx", "negx", "posy", "negy", "posz", "negz"),
    "gltf": ("right", "left", "top", "bottom", "front", "back"),
}
#: cross name -> (rows, cols in face units, {face: (row, col, quarter turns)})
CROSS_LAYOUTS = {
    "cross-horizontal": (3, 4, {"py": (0, 1, 0), "nx": (1, 0, 0), "pz": (1, 1, 0),
                                "px": (1, 2, 0), "nz": (1, 3, 0), "ny": (2, 1, 0)}),
    "cross-vertical": (4, 3, {"py": (0, 1, 0), "nx": (1, 0, 0), "pz": (1, 1, 0),
                              "px": (1, 2, 0), "ny": (2, 1, 0), "nz": (3, 1, 2)}),
}


def _face_paths(path: Path) -> list[Path]:
    spec = str(path)
    if "{face}" in spec:
        for words in FACE_NAMINGS.values():
            paths = [Path(spec.replace("{face}", w)) for w in words]
            if all(p.is_file() for p in paths):
                return paths
        missing = [spec.replace("{face}", w) for w in FACE_NAMINGS["px"]
                   if not Path(spec.replace("{face}", w)).is_file()]
        raise ShrefInputError(
            "cube-face pattern matches no complete set of six files (tried the namings "
            f"{', '.join('/'.join(w) for w in FACE_NAMINGS.values())}); missing for "
            f"px..nz: {', '.join(missing)}", spec)
    if not path.is_dir():
        raise ShrefInputError("cube-faces needs a directory or a pattern with {face}", path)
    files = [f for f in sorted(path.iterdir()) if f.suffix.lower() in IMAGE_SUFFIXES]
    words_of = {f: set(re.split(r"[^a-z0-9]+", f.stem.lower())) for f in files}
    for scheme, words in FACE_NAMINGS.items():
        found = [[f for f in files if w in words_of[f]] for w in words]
        if all(len(m) == 1 for m in found):
            return [m[0] for m in found]
        if all(found) and any(len(m) > 1 for m in found):
            clash = next(m for m in found if len(m) > 1)
            raise ShrefInputError(
                f"directory holds several files for one face ({', '.join(f.name for f in clash)}"
                f", naming {scheme!r}); give a pattern with {{face}} instead", path)
    raise ShrefInputError(
        "directory holds no complete set of six cube faces named "
        f"{' / '.join(' '.join(w) for w in FACE_NAMINGS.values())}", path)


def _prepare(image, options: dict) -> tuple[np.ndarray, dict]:
    return prepare_texels(image.pixels, image.path, chromaticities=image.chromaticities,
                          **options)


def _cube(faces, *, path, to_world, grid, name, info) -> CubeEnvMap:
    env = CubeEnvMap(np.stack(faces), to_world=np.eye(3) if to_world is None else to_world,
                     grid=grid, name=name, source=str(path))
    env.options = info
    return env


def read_cube_faces(path, image=None, *, to_world=None, nonfinite="error", negative="error",
                    colour_space=None) -> CubeEnvMap:
    """Six face files (directory or ``{face}`` pattern) -> :class:`CubeEnvMap`."""
    paths = _face_paths(Path(path))
    options = {"nonfinite": nonfinite, "negative": negative, "colour_space": colour_space}
    faces, info = [], {}
    size = None
    for name, p in zip(FACE_NAMES, paths, strict=True):
        img = read_image(p)
        h, w = img.pixels.shape[:2]
        if h != w:
            raise ShrefInputError(f"cube face {name} is {w}x{h}, not square", p)
        if size is None:
            size = (h, paths[0])
        elif h != size[0]:
            raise ShrefInputError(f"cube face {name} is {w}x{h} but face px ({size[1]}) is "
                                  f"{size[0]}x{size[0]}; all six faces must have one size", p)
        px, face_info = _prepare(img, options)
        faces.append(px)
        for key, value in face_info.items():  # counts add up over the faces
            info[key] = info.get(key, 0) + value if key.endswith(("_replaced", "_clamped")) \
                else value
    info["faces"] = {n: str(p) for n, p in zip(FACE_NAMES, paths, strict=True)}
    stem = Path(str(path).replace("{face}", "")).stem.strip("_-.") or "cube"
    return _cube(faces, path=path, to_world=to_world, grid="centres", name=stem, info=info)


def _openexr_face_coordinates(face: int, x: np.ndarray, y: np.ndarray, m: int):
    """MANIFEST's (p_x, p_y) of OpenEXR CUBE face ``face`` at column x, local row y."""
    return {
        0: (m - y, x), 1: (m - y, m - x), 2: (x, m - y),
        3: (x, y), 4: (m - x, m - y), 5: (x, m - y),
    }[face]


def openexr_cube_to_canonical(pixels: np.ndarray, path=None) -> np.ndarray:
    """OpenEXR CUBE pixels (6s, s, C) -> canonical faces (6, s, s, C) on the 'corners' grid."""
    s = pixels.shape[1]
    m = s - 1
    out = np.full((6, s, s) + pixels.shape[2:], np.nan, dtype=np.float32)
    filled = np.zeros((6, s, s), dtype=np.int64)
    y, x = np.mgrid[0:s, 0:s]
    nodes = texel_nodes(s, "corners")
    for f in range(6):
        pxc, pyc = _openexr_face_coordinates(f, x, y, m)
        a = 2.0 * pxc / m - 1.0
        b = 2.0 * pyc / m - 1.0
        major = np.full_like(a, 1.0 if f % 2 == 0 else -1.0)
        comps = [a, b]
        comps.insert(f // 2, major)
        d = np.stack(comps, axis=-1).reshape(-1, 3)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        # Ties on cube edges: keep this face (the major axis of the source face).
        cf, ca, cb = direction_to_face(d * np.where(np.arange(3) == f // 2, 1.0 + 1e-9, 1.0))
        col = np.rint((ca + 1.0) * m / 2.0).astype(np.int64)
        row = np.rint((cb + 1.0) * m / 2.0).astype(np.int64)
        if not (np.all(cf == f) and np.allclose(nodes[col], ca, atol=1e-6)
                and np.allclose(nodes[row], cb, atol=1e-6)):
            raise AssertionError("OpenEXR cube face mapping is not onto the canonical nodes")
        out[cf, row, col] = pixels[f * s:(f + 1) * s].reshape(s * s, -1)
        np.add.at(filled, (cf, row, col), 1)
    if not np.all(filled == 1):
        raise AssertionError("OpenEXR cube face mapping is not a bijection")
    return out


def read_cube_stacked(path, image=None, *, to_world=None, nonfinite="error", negative="error",
                      colour_space=None) -> CubeEnvMap:
    """OpenEXR ``envmap=CUBE`` (or any s × 6s image in that layout) -> :class:`CubeEnvMap`."""
    p = Path(path)
    image = image or read_image(p)
    h, w = image.pixels.shape[:2]
    if h != 6 * w or w < 2:
        raise ShrefInputError(f"a stacked cube map is s wide and 6s high; this image is {w}x{h}",
                              p)
    px, info = _prepare(image, {"nonfinite": nonfinite, "negative": negative,
                                "colour_space": colour_space})
    faces = openexr_cube_to_canonical(px, p)
    return _cube(list(faces), path=p, to_world=to_world, grid="corners", name=p.stem, info=info)


def _turn(face: np.ndarray, quarter_turns: int) -> np.ndarray:
    return np.rot90(face, k=quarter_turns, axes=(0, 1))


def cross_from_faces(faces: np.ndarray, layout: str) -> np.ndarray:
    """Canonical faces (6, N, N, C) -> cross image of :data:`CROSS_LAYOUTS`; empty cells 0."""
    rows, cols, cells = CROSS_LAYOUTS[layout]
    n = faces.shape[1]
    out = np.zeros((rows * n, cols * n) + faces.shape[3:], dtype=faces.dtype)
    for name, (r, c, k) in cells.items():
        out[r * n:(r + 1) * n, c * n:(c + 1) * n] = _turn(faces[FACE_NAMES.index(name)], k)
    return out


def read_cross(path, image=None, *, layout: str, to_world=None, nonfinite="error",
               negative="error", colour_space=None) -> CubeEnvMap:
    """A horizontal (4:3) or vertical (3:4) cross image -> :class:`CubeEnvMap`."""
    p = Path(path)
    image = image or read_image(p)
    rows, cols, cells = CROSS_LAYOUTS[layout]
    h, w = image.pixels.shape[:2]
    if w * rows != h * cols or w % cols:
        raise ShrefInputError(f"a {layout} image is {cols}N x {rows}N pixels; this one is "
                              f"{w}x{h}", p)
    n = w // cols
    used = np.zeros((h, w), dtype=bool)
    for r, c, _ in cells.values():
        used[r * n:(r + 1) * n, c * n:(c + 1) * n] = True
    pixels = np.where(used[..., None], image.pixels[..., :3], 0.0).astype(np.float32)
    px, info = prepare_texels(pixels, p, chromaticities=image.chromaticities,
                              nonfinite=nonfinite, negative=negative, colour_space=colour_space)
    faces = [None] * 6
    for name, (r, c, k) in cells.items():
        faces[FACE_NAMES.index(name)] = _turn(px[r * n:(r + 1) * n, c * n:(c + 1) * n], -k)
    return _cube(faces, path=p, to_world=to_world, grid="centres", name=p.stem,
                 info={**info, "cross": layout})
