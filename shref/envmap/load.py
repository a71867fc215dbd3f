"""One entry point for environment maps: files of every layout and built-in maps."""

from __future__ import annotations

import math
from os import PathLike
from pathlib import Path

from ..errors import ShrefInputError
from .base import EnvMap
from .builtin import builtin_envmap
from .imageio import read_image
from .read_latlong import latlong_from_pixels

__all__ = ["load_envmap", "LAYOUTS", "BUILTIN_PREFIX"]

BUILTIN_PREFIX = "builtin:"


def _latlong(path: Path, image=None, **options) -> EnvMap:
    image = image or read_image(path)
    return latlong_from_pixels(image.pixels, path=path, name=path.stem, **options)


#: layout name -> reader(path, image=None, **options) -> EnvMap
LAYOUTS = {"latlong": _latlong}


def _detect_layout(path: Path, image) -> str:
    if image.envmap == "latlong":
        return "latlong"
    if image.envmap == "cube" and "cube-stacked" in LAYOUTS:
        return "cube-stacked"
    h, w = image.pixels.shape[:2]
    if w == 2 * h or w == 2 * h - 1 or w == 2 * (h - 1):
        return "latlong"
    raise ShrefInputError(
        f"cannot tell the layout of a {w}x{h} image; pass layout= one of {', '.join(LAYOUTS)}",
        path,
    )


def _parse_builtin(spec: str) -> tuple[str, dict]:
    """``builtin:name`` or ``builtin:name?key=value&key=value`` (values parsed as floats)."""
    body = spec[len(BUILTIN_PREFIX):]
    name, _, query = body.partition("?")
    params: dict = {}
    for item in filter(None, query.split("&")):
        key, eq, value = item.partition("=")
        if not eq:
            raise ShrefInputError(f"built-in parameter {item!r} must be key=value", spec)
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


def load_envmap(path: str | PathLike, layout: str = "auto", **options) -> EnvMap:
    """Load an environment map as radiance over Mitsuba world directions.

    Parameters
    ----------
    path
        An image file (EXR, Radiance .hdr, PFM), or ``"builtin:NAME[?k=v&...]"``
        (see :data:`shref.envmap.builtin.BUILTIN_MAPS`).
    layout
        ``"auto"`` (OpenEXR ``envmap`` attribute, then the aspect ratio) or one of
        :data:`LAYOUTS`.
    **options
        Passed to the layout's reader: ``rows``, ``to_world``, ``nonfinite``, ``negative``...

    Raises
    ------
    ShrefInputError
        With the file and the problem.
    """
    spec = str(path)
    if spec.startswith(BUILTIN_PREFIX):
        name, params = _parse_builtin(spec)
        try:
            return builtin_envmap(name, **{**params, **options})
        except ShrefInputError as exc:  # name the spec as the file at fault
            raise ShrefInputError(exc.problem, exc.path or spec) from None
    if layout != "auto" and layout not in LAYOUTS:
        raise ShrefInputError(
            f"unknown layout {layout!r}; choose 'auto' or one of {', '.join(LAYOUTS)}", spec
        )
    p = Path(spec)
    if layout == "auto":
        image = read_image(p)
        layout = _detect_layout(p, image)
        return LAYOUTS[layout](p, image=image, **options)
    return LAYOUTS[layout](p, **options)
