"""One entry point for environment maps: files of every layout and built-in maps.

Layouts (:data:`LAYOUTS`): ``latlong``, ``cube-faces``, ``cube-stacked``,
``cross-horizontal``, ``cross-vertical``, ``probe``. ``layout="auto"`` decides, in order:

1. a path containing ``{face}``: ``cube-faces``; a directory is refused: a folder of maps
   is a library everywhere (:func:`shref.envmap.library.expand_maps`), and one cube is
   given explicitly, as a ``{face}`` pattern or with ``layout="cube-faces"``;
2. the OpenEXR ``envmap`` attribute (``LATLONG`` -> ``latlong`` with the OpenEXR column
   convention, ``CUBE`` -> ``cube-stacked``);
3. the aspect ratio W:H: 2:1 (also 2H-1 and 2(H-1) wide) ``latlong``, 1:6
   ``cube-stacked``, 4:3 ``cross-horizontal``, 3:4 ``cross-vertical``; 1:1 ``probe`` only
   for a file named as one (``probe`` in its name): a square image is as likely one face
   of a cube, so any other square file needs ``layout="probe"`` (``--layout probe``);

anything else is a :class:`~shref.errors.ShrefInputError` listing the ``layout=`` choices.

An explicit ``layout=`` that contradicts the file's OpenEXR ``envmap`` attribute (a cube
read as ``latlong``, a lat-long read as a cube or probe) is refused unless
``force_layout=True`` (``--force-layout``): the header is the file's own statement of
what it holds.
"""

from __future__ import annotations

import math
from functools import partial
from os import PathLike
from pathlib import Path

import numpy as np

from ..errors import ShrefInputError
from ..registry import Registry, parse_spec
from .base import EnvMap
from .builtin import builtin_envmap
from .frames import stored_frame, user_frame
from .imageio import read_image
from .probe import read_probe
from .read_cube import read_cross, read_cube_faces, read_cube_stacked
from .read_latlong import latlong_from_pixels

__all__ = ["load_envmap", "LAYOUTS", "LAYOUT_DEFAULT_FRAMES", "BUILTIN_PREFIX"]

BUILTIN_PREFIX = "builtin:"


def _latlong(path: Path, image=None, *, rows: str | None = None, to_world=None,
             **options) -> EnvMap:
    image = image or read_image(path)
    if rows is None:
        rows = "openexr" if image.envmap == "latlong" else "poles"
    stored = image.attributes.get("shref_to_world")
    if stored is not None:  # written by LatLongEnvMap.save: the map's own frame
        frame = stored_frame(stored, path)
        to_world = frame if to_world is None else np.asarray(to_world) @ frame
    env = latlong_from_pixels(image.pixels, path=path, name=path.stem, rows=rows,
                              chromaticities=image.chromaticities, to_world=to_world,
                              **options)
    if "radiance_exposure" in image.attributes:  # applied by read_image
        env.options = {**env.options, "radiance_exposure": image.attributes["radiance_exposure"]}
    return env


#: layout name -> reader(path, image=None, *, to_world, nonfinite, negative, colour_space,
#: ...) -> EnvMap
LAYOUTS = Registry("layout", {
    "latlong": _latlong,
    "cube-faces": read_cube_faces,
    "cube-stacked": read_cube_stacked,
    "cross-horizontal": partial(read_cross, layout="cross-horizontal"),
    "cross-vertical": partial(read_cross, layout="cross-vertical"),
    "probe": read_probe,
}, hint="(or 'auto')")
#: layout -> frame used when ``frame=`` is not given (others: the identity)
LAYOUT_DEFAULT_FRAMES = {"probe": "probe"}
_COMMON_OPTIONS = {"nonfinite", "negative", "colour_space"}
_LAYOUT_OPTIONS = {"latlong": {"rows"}}


def _detect_layout(path: Path, image) -> str:
    if image.envmap == "latlong":
        return "latlong"
    if image.envmap == "cube":
        return "cube-stacked"
    h, w = image.pixels.shape[:2]
    if w == 2 * h or w == 2 * h - 1 or w == 2 * (h - 1):
        return "latlong"
    if h == 6 * w:
        return "cube-stacked"
    if 3 * w == 4 * h and w % 4 == 0:
        return "cross-horizontal"
    if 4 * w == 3 * h and w % 3 == 0:
        return "cross-vertical"
    if w == h:
        if "probe" in path.name.lower():
            return "probe"
        raise ShrefInputError(
            f"a square {w}x{h} image is an angular light probe or one face of a cube, and "
            "nothing in the file says which; pass --layout probe (layout='probe') to read it "
            "as a probe, or give the six faces of a cube as a pattern such as "
            "'sky_{face}.hdr'", path)
    raise ShrefInputError(
        f"cannot tell the layout of a {w}x{h} image (not 2:1, 1:6, 4:3, 3:4 or 1:1, and no "
        f"OpenEXR envmap attribute); pass layout= one of {', '.join(LAYOUTS)}",
        path,
    )


def _refuse_folder(path: Path) -> None:
    """A folder without ``layout="cube-faces"`` is a library, never one map."""
    raise ShrefInputError(
        "is a folder: a folder of maps is a library (shref sweep, shref recommend take "
        "one); give one cube map as a pattern such as 'sky_{face}.hdr', or the folder of "
        "its six faces with --layout cube-faces", path)


#: OpenEXR envmap attribute -> the layouts that agree with it
_HEADER_LAYOUTS = {"latlong": ("latlong",), "cube": ("cube-stacked",)}


def _check_layout_against_header(path: Path, layout: str) -> None:
    """An explicit ``layout`` must agree with the OpenEXR ``envmap`` attribute, if any."""
    from .headers import EXR_MAGIC

    try:
        with open(path, "rb") as fh:
            if fh.read(4) != EXR_MAGIC:
                return
    except OSError:
        return  # the reader reports it
    import OpenEXR

    try:
        attr = OpenEXR.File(str(path), header_only=True).header().get("envmap")
    except Exception:  # noqa: BLE001  (the reader reports a bad file with its message)
        return
    said = None if attr is None else {"ENVMAP_LATLONG": "latlong", "ENVMAP_CUBE": "cube"}.get(
        str(attr).split(".")[-1])
    if said is not None and layout not in _HEADER_LAYOUTS[said]:
        raise ShrefInputError(f"the OpenEXR envmap attribute says {said.upper()}, but layout "
                              f"{layout!r} was asked for; pass --force-layout (force_layout="
                              "True) to read it that way anyway", path)


def _parse_builtin(spec: str) -> tuple[str, dict]:
    """``builtin:name`` or ``builtin:name?key=value&key=value`` (numbers parsed as floats,
    comma-separated numbers as lists; anything else kept as text)."""
    name, raw = parse_spec(spec[len(BUILTIN_PREFIX):], path=spec)
    params: dict = {}
    for key, value in raw.items():
        parts = value.split(",")
        try:
            nums = [float(p) for p in parts]
        except ValueError:
            params[key] = value
            continue
        if not all(math.isfinite(x) for x in nums):
            raise ShrefInputError(f"built-in parameter {key}={value!r} must be finite", spec)
        params[key] = nums[0] if len(nums) == 1 else nums
    return name, params


def load_envmap(path: str | PathLike, layout: str = "auto", *, frame=None,
                rotate: float | None = None, to_world=None, force_layout: bool = False,
                **options) -> EnvMap:
    """Load an environment map as radiance over Mitsuba world directions.

    Parameters
    ----------
    path
        An image file (EXR, Radiance .hdr, PFM), a directory or ``{face}`` pattern of six
        cube faces, or ``"builtin:NAME[?k=v&...]"`` (see
        :data:`shref.envmap.builtin.BUILTIN_MAPS`).
    layout
        ``"auto"`` (see the module docstring) or one of :data:`LAYOUTS`.
    frame
        The file's native frame -> Mitsuba world: a name of
        :data:`shref.envmap.frames.FRAMES`, a 3x3 orthogonal matrix, or a signed axis
        permutation such as ``"x,-z,y"``. Default: the identity (``"probe"`` for probes).
    rotate
        Degrees about world +Y, applied after ``frame``.
    to_world
        A 3x3 matrix, the same as ``frame=`` given as a matrix (do not pass both).
    force_layout
        Read the file in ``layout`` even where its OpenEXR ``envmap`` attribute says
        otherwise (module docstring).
    **options
        ``colour_space`` (see :mod:`shref.envmap.colourspace`), ``nonfinite``, ``negative``
        (see :mod:`shref.envmap.validate`), and for lat-long files ``rows``.

    Raises
    ------
    ShrefInputError
        With the file and the problem.
    """
    spec = str(path)
    if spec.startswith(BUILTIN_PREFIX):
        name, params = _parse_builtin(spec)
        if frame is not None or rotate or to_world is not None:
            raise ShrefInputError("frame/rotate/to_world apply to files, not built-in maps", spec)
        file_only = sorted(k for k in ("rows", "nonfinite", "negative", "colour_space")
                           if k in options)
        if file_only or layout != "auto":
            names = ", ".join(["layout"] * (layout != "auto") + file_only)
            raise ShrefInputError(f"{names} apply to image files, not built-in maps", spec)
        try:
            return builtin_envmap(name, **{**params, **options})
        except ShrefInputError as exc:  # name the spec as the file at fault
            raise ShrefInputError(exc.problem, exc.path or spec) from None
    if layout != "auto":
        LAYOUTS.lookup(layout, path=spec)
    if to_world is not None:
        if frame is not None:
            raise ShrefInputError("give frame= or to_world=, not both", spec)
        frame = to_world
    p = Path(spec)
    image = None
    if layout != "auto" and not force_layout and p.is_file():
        _check_layout_against_header(p, layout)
    if layout == "auto":
        if p.is_dir():
            _refuse_folder(p)
        if "{face}" in spec:
            layout = "cube-faces"
        else:
            image = read_image(p)
            layout = _detect_layout(p, image)
    if frame is None:
        frame = LAYOUT_DEFAULT_FRAMES.get(layout)
    matrix = user_frame(frame, rotate)
    allowed = _COMMON_OPTIONS | _LAYOUT_OPTIONS.get(layout, set())
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise ShrefInputError(f"option(s) {', '.join(unknown)} do not apply to layout "
                              f"{layout!r} (it takes {', '.join(sorted(allowed))})", spec)
    return LAYOUTS[layout](p, image=image, to_world=matrix, **options)
