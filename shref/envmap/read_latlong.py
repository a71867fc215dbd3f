"""Reading lat-long files into Mitsuba-convention :class:`~shref.envmap.latlong.LatLongEnvMap`.

Row placement (``rows=``):

* ``"poles"`` (default, what Mitsuba assumes for any bitmap): row i at θ = π i/(H-1);
* ``"centres"``: row i at θ = π (i + 0.5)/H, as most tools write them (the ICT probes).
  shref takes the function bilinear between row centres and constant from the first
  (last) row to the pole, and represents it *exactly* on Mitsuba's grid of 2H+1 rows:
  odd rows are the file's rows, even rows their midpoints, rows 0 and 2H copies of the
  polar rows. Projection and reference render then see the same function.

Frames (``to_world=``): a 3x3 orthogonal matrix mapping the file's Mitsuba-convention
local directions to Mitsuba's world, e.g. a rotation about +Y or a mirror.
"""

from __future__ import annotations

import numpy as np

from .. import limits
from ..errors import ShrefInputError
from .latlong import LatLongEnvMap
from .validate import check_texels

__all__ = ["latlong_from_pixels", "ROW_PLACEMENTS"]

ROW_PLACEMENTS = ("poles", "centres")


def centred_rows_to_poles(data: np.ndarray) -> np.ndarray:
    """Exact pole-node representation (2H+1 rows) of a map with pixel-centred rows."""
    h = data.shape[0]
    out = np.empty((2 * h + 1,) + data.shape[1:], dtype=np.float32)
    out[1::2] = data
    out[2:-1:2] = 0.5 * (data[:-1].astype(np.float64) + data[1:])
    out[0] = data[0]
    out[-1] = data[-1]
    return out


def latlong_from_pixels(pixels: np.ndarray, *, path=None, rows: str = "poles",
                        to_world=None, nonfinite: str = "error", negative: str = "error",
                        name: str | None = None) -> LatLongEnvMap:
    """Build a lat-long map from decoded RGB pixels (H, W, >=3) with the given options."""
    if rows not in ROW_PLACEMENTS:
        raise ShrefInputError(f"rows must be one of {ROW_PLACEMENTS}, got {rows!r}", path)
    px = np.asarray(pixels, dtype=np.float32)[..., :3]
    if px.shape[0] < 2:
        raise ShrefInputError(f"a lat-long map needs at least 2 rows, got {px.shape[0]}", path)
    limits.check_texels(px.shape[1], 2 * px.shape[0] + 1 if rows == "centres" else px.shape[0],
                        path=path, what="the lat-long map (as Mitsuba renders it)")
    px, changed = check_texels(px, path, nonfinite=nonfinite, negative=negative)
    if rows == "centres":
        px = centred_rows_to_poles(px)
    frame = np.eye(3) if to_world is None else to_world
    try:
        env = LatLongEnvMap(px, to_world=frame, name=name or "latlong",
                            source=str(path) if path else "array")
    except ValueError as exc:
        raise ShrefInputError(str(exc), path) from None
    env.options = {"rows": rows, **changed}
    return env
