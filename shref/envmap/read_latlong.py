"""Reading lat-long files into Mitsuba-convention :class:`~shref.envmap.latlong.LatLongEnvMap`.

Row placement (``rows=``):

* ``"poles"`` (default, what Mitsuba assumes for any bitmap): row i at θ = π i/(H-1);
* ``"centres"``: row i at θ = π (i + 0.5)/H, as most tools write them (the ICT probes).
  shref takes the function bilinear between row centres and constant from the first
  (last) row to the pole, and represents it *exactly* on Mitsuba's grid of 2H+1 rows:
  odd rows are the file's rows, even rows their midpoints, rows 0 and 2H copies of the
  polar rows. Projection and reference render then see the same function.
* ``"openexr"``: OpenEXR ``envmap=LATLONG`` (ImfEnvmap), chosen automatically from the
  header. Pixel (x, y) of a W×H image is the direction (sin λ cos β, sin β, cos λ cos β)
  with λ = -2π(x/(W-1) - 1/2), β = -π(y/(H-1) - 1/2) (MANIFEST, measured). Rows are on
  the poles, as in Mitsuba; columns are *nodes* at φ = 2π x/(W-1) (φ being Mitsuba's
  azimuth 2πu: x = 0 is -Z like Mitsuba's u = 0), so column W-1 repeats column 0.
  shref drops that column (after checking it repeats column 0 to half-float rounding;
  if it does not, the two are averaged into column 0 and the largest difference is
  recorded) and keeps W' = W-1 columns, which Mitsuba places at φ = 2π(j + 1/2)/W'. The
  exact correction is then a rotation: ``to_world = rotation_about_up(180/W')``, a turn
  by π/W' about +Y, which takes Mitsuba's node φ_j + π/W' back to φ_j (see
  :func:`~shref.envmap.frames.rotation_about_up`). Bilinear interpolation on the OpenEXR
  grid and on Mitsuba's grid then coincide everywhere.

Frames (``to_world=``): the user's 3x3 orthogonal map (see :mod:`shref.envmap.frames`);
it is applied after the layout's own correction: ``to_world = user @ native``.
"""

from __future__ import annotations

import numpy as np

from ..errors import ShrefInputError
from .frames import rotation_about_up
from .latlong import LatLongEnvMap
from .validate import prepare_texels

__all__ = ["latlong_from_pixels", "openexr_latlong_columns", "ROW_PLACEMENTS"]

ROW_PLACEMENTS = ("poles", "centres", "openexr")
#: The repeated OpenEXR column agrees with column 0 to this relative level: 2 ulps of
#: half-float (2 · 2^-10), since the two columns were rounded to half independently.
_SEAM_RTOL = 2.0 * 2.0**-10
#: ... plus this absolute level for values near zero (2 ulps of the smallest normal half).
_SEAM_ATOL = 2.0 * 2.0**-14


def centred_rows_to_poles(data: np.ndarray) -> np.ndarray:
    """Exact pole-node representation (2H+1 rows) of a map with pixel-centred rows."""
    h = data.shape[0]
    out = np.empty((2 * h + 1,) + data.shape[1:], dtype=np.float32)
    out[1::2] = data
    out[2:-1:2] = 0.5 * (data[:-1].astype(np.float64) + data[1:])
    out[0] = data[0]
    out[-1] = data[-1]
    return out


def openexr_latlong_columns(data: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
    """OpenEXR LATLONG pixels -> (Mitsuba node data with W-1 columns, native to_world, info)."""
    w = data.shape[1]
    if w < 3:
        raise ValueError(f"an OpenEXR lat-long map needs at least 3 columns, got {w}")
    first = data[:, 0].astype(np.float64)
    last = data[:, -1].astype(np.float64)
    diff = np.abs(first - last)
    repeats = bool(np.all(diff <= _SEAM_ATOL + _SEAM_RTOL * np.maximum(abs(first), abs(last))))
    out = np.ascontiguousarray(data[:, :-1])
    info = {"openexr_seam_max_difference": float(diff.max())}
    if not repeats:
        out = out.copy()
        out[:, 0] = (0.5 * (first + last)).astype(np.float32)
        info["openexr_seam_averaged"] = True
    return out, rotation_about_up(180.0 / (w - 1)), info


def latlong_from_pixels(pixels: np.ndarray, *, path=None, rows: str = "poles",
                        to_world=None, nonfinite: str = "error", negative: str = "error",
                        colour_space: str | None = None, chromaticities=None,
                        name: str | None = None) -> LatLongEnvMap:
    """Build a lat-long map from decoded RGB pixels (H, W, >=3) with the given options."""
    if rows not in ROW_PLACEMENTS:
        raise ShrefInputError(f"rows must be one of {ROW_PLACEMENTS}, got {rows!r}", path)
    px = np.asarray(pixels, dtype=np.float32)[..., :3]
    if px.shape[0] < 2:
        raise ShrefInputError(f"a lat-long map needs at least 2 rows, got {px.shape[0]}", path)
    px, changed = prepare_texels(px, path, nonfinite=nonfinite, negative=negative,
                                 colour_space=colour_space, chromaticities=chromaticities)
    native = np.eye(3)
    if rows == "centres":
        px = centred_rows_to_poles(px)
    elif rows == "openexr":
        try:
            px, native, seam = openexr_latlong_columns(px)
        except ValueError as exc:
            raise ShrefInputError(str(exc), path) from None
        changed.update(seam)
    frame = native if to_world is None else np.asarray(to_world, dtype=np.float64) @ native
    try:
        env = LatLongEnvMap(px, to_world=frame, name=name or "latlong",
                            source=str(path) if path else "array")
    except ValueError as exc:
        raise ShrefInputError(str(exc), path) from None
    env.options = {"rows": rows, **changed}
    return env
