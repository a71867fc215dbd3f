"""The size of a map from its header alone: what the cost model needs before any decoding.

:func:`map_size` reads only a file's header (OpenEXR attributes, the Radiance resolution
line, the PFM header; the checks of :mod:`shref.envmap.headers` apply) and returns the
texels decoded and the lat-long grid Mitsuba renders for the map, by the same layout
rules as :func:`shref.envmap.load.load_envmap` (aspect ratio for ``auto``): a lat-long
file renders its own nodes (``rows="centres"``: 2H + 1 rows), a cube of face N a
4N x (2N + 1) resample, a probe of N x N a 2N x (N + 1) one, a built-in map its
``width`` (its own default, else :data:`BUILTIN_WIDTH`) x (width/2 + 1).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from .headers import EXR_MAGIC, HEADER_BYTES, _radiance_resolution, check_header
from .imageio import IMAGE_SUFFIXES
from .read_cube import FACE_NAMINGS

__all__ = ["MapSize", "map_size", "BUILTIN_WIDTH"]

#: lat-long width of the built-in maps without a ``width`` parameter (constant, polynomial:
#: 2048 x 1025)
BUILTIN_WIDTH = 2048


@dataclasses.dataclass(frozen=True)
class MapSize:
    """``decoded`` texels (all faces) and the ``width`` x ``height`` lat-long Mitsuba renders."""

    decoded: int
    width: int
    height: int

    @property
    def rendered(self) -> int:
        return self.width * self.height


def _header(path: Path) -> tuple[int, int, int] | None:
    """(width, height, layers) from the header, or None (missing, unknown format: the
    loader reports it)."""
    try:
        with open(path, "rb") as fh:
            magic = fh.read(16)
        size = path.stat().st_size
    except OSError:
        return None
    if magic.startswith((b"#?RADIANCE", b"#?RGBE")):
        with open(path, "rb") as fh:  # the resolution line only (no run-length walk)
            w, h, _ = _radiance_resolution(fh.read(HEADER_BYTES), path)
        return w, h, 1
    if not (magic.startswith(EXR_MAGIC) or magic[:2] in (b"PF", b"Pf")):
        return None
    header = check_header(path, magic, size)
    return None if header is None else (header.width, header.height, max(1, header.layers))


def _cube(n: int) -> tuple[int, int]:
    return 4 * n, 2 * n + 1


def _file_size(path: Path, layout: str, rows: str | None) -> MapSize | None:
    dims = _header(path)
    if dims is None:
        return None
    w, h, layers = dims
    decoded = w * h * min(layers, 2)  # RGB(A) is one or two groups; more is refused later
    if layout == "auto":
        layout = ("cube-stacked" if h == 6 * w else "cross-horizontal" if 3 * w == 4 * h
                  else "cross-vertical" if 4 * w == 3 * h else "probe" if w == h
                  else "latlong")
    if layout == "cube-stacked":
        width, height = _cube(w)
    elif layout == "cross-horizontal":
        width, height = _cube(w // 4)
    elif layout == "cross-vertical":
        width, height = _cube(w // 3)
    elif layout == "probe":
        width, height = 2 * w, w + 1
    elif layout == "cube-faces":
        width, height = _cube(w)
        decoded *= 6
    else:
        width, height = w, 2 * h + 1 if rows == "centres" else h
    return MapSize(decoded, width, height)


def _builtin_width(name: str) -> int:
    """A built-in map's default lat-long width: its ``width`` parameter's default, else
    :data:`BUILTIN_WIDTH` (the analytic ``constant`` and ``polynomial``)."""
    import inspect

    from .builtin import BUILTIN_MAPS

    try:
        param = inspect.signature(BUILTIN_MAPS[name]).parameters.get("width")
    except Exception:  # noqa: BLE001  (an unknown name: the loader reports it)
        return BUILTIN_WIDTH
    default = None if param is None else param.default
    return default if isinstance(default, int) else BUILTIN_WIDTH


def map_size(spec: str, *, layout: str = "auto", rows: str | None = None) -> MapSize | None:
    """The :class:`MapSize` of a map spec (file, ``{face}`` pattern, cube folder, built-in),
    from headers only; None when it cannot be told without loading (the loader then reports
    what is wrong)."""
    from .load import BUILTIN_PREFIX

    text = str(spec)
    if text.startswith(BUILTIN_PREFIX):
        name, _, query = text[len(BUILTIN_PREFIX):].partition("?")
        width = _builtin_width(name.strip())
        for item in query.split("&"):
            key, _, value = item.partition("=")
            if key.strip() == "width":
                try:
                    width = max(4, int(float(value)))
                except ValueError:
                    return None
        return MapSize(width * (width // 2 + 1), width, width // 2 + 1)
    if "{face}" in text:
        for face in (names[0] for names in FACE_NAMINGS.values()):
            p = Path(text.replace("{face}", face))
            if p.is_file():
                return _file_size(p, "cube-faces", None)
        return None
    path = Path(text)
    if path.is_dir():
        faces = sorted(f for f in path.iterdir()  # regular files only: a FIFO would block
                       if f.suffix.lower() in IMAGE_SUFFIXES and f.is_file())
        return _file_size(faces[0], "cube-faces", None) if faces else None
    if not path.is_file():
        return None
    return _file_size(path, layout, rows)
