"""Lat-long environment maps exactly as Mitsuba 3's ``envmap`` emitter renders them.

The function (measured against ``emitter.eval``; see ``shared/docs/GROUNDWORK.md``):

* local direction of lat-long coordinates (u, v) ∈ [0, 1]²: φ = 2πu, θ = πv,
  d = (sin φ sin θ, cos θ, -cos φ sin θ): +Y up, u = 0 looks along -Z, u = 1/4 along +X;
* pixel (row i, column j) of a W×H bitmap sits at u = (j + 0.5)/W and **v = i/(H - 1)**:
  rows on the poles, row 0 on +Y;
* radiance is **bilinear** in (u, v) between these nodes, periodic in u, clamped in v;
* world radiance L_world(ω) = L_local(to_worldᵀ ω).
"""

from __future__ import annotations

import dataclasses
from os import PathLike
from pathlib import Path

import numpy as np

from .base import EnvMap, as_frame

__all__ = ["LatLongEnvMap", "latlong_directions", "latlong_uv"]


def latlong_uv(local: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mitsuba's (u, v) of local directions (N, 3), normalised first (Mitsuba's ``wi`` is
    unit; the θ of a non-unit vector would otherwise be wrong)."""
    d = np.asarray(local, dtype=np.float64)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    u = np.mod(np.arctan2(d[..., 0], -d[..., 2]) / (2.0 * np.pi), 1.0)
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return u, v


def latlong_directions(width: int, height: int) -> np.ndarray:
    """Local unit directions (H, W, 3) of the nodes of a W×H Mitsuba lat-long bitmap."""
    u = (np.arange(width) + 0.5) / width
    v = np.arange(height) / (height - 1)
    phi = 2.0 * np.pi * u[None, :]
    theta = np.pi * v[:, None]
    st = np.sin(theta)
    return np.stack(
        [np.sin(phi) * st, np.cos(theta) * np.ones_like(phi), -np.cos(phi) * st], axis=-1
    )


@dataclasses.dataclass(eq=False)
class LatLongEnvMap(EnvMap):
    """A Mitsuba-convention lat-long map: nodes, bilinear interpolation, a world frame.

    Parameters
    ----------
    data
        float32 array (H, W, 3), H >= 2, W >= 1, linear Rec.709 radiance at the nodes.
    to_world
        3x3 orthogonal matrix (a rotation or a reflection) from the map's local frame to
        Mitsuba's world frame.
    name, source
        Labels recorded in outputs.
    """

    data: np.ndarray
    to_world: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    name: str = "latlong"
    source: str = "array"

    def __post_init__(self):
        data = np.ascontiguousarray(self.data, dtype=np.float32)
        if data.ndim != 3 or data.shape[2] != 3 or data.shape[0] < 2 or data.shape[1] < 1:
            raise ValueError(f"lat-long data must have shape (H>=2, W>=1, 3), got {data.shape}")
        data.setflags(write=False)
        self.data = data
        self.to_world = as_frame(self.to_world, what="to_world")

    @property
    def height(self) -> int:
        return self.data.shape[0]

    @property
    def width(self) -> int:
        return self.data.shape[1]

    def to_latlong(self) -> LatLongEnvMap:
        return self

    def radiance(self, directions: np.ndarray) -> np.ndarray:
        """Bilinear radiance at world directions, exactly Mitsuba's ``envmap.eval``."""
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        local = d @ self.to_world  # = (to_worldᵀ d) row-wise
        u, v = latlong_uv(local)
        h, w = self.height, self.width
        x = u * w - 0.5
        j0 = np.floor(x)
        tx = (x - j0)[:, None]
        j0 = j0.astype(np.int64) % w
        j1 = (j0 + 1) % w
        y = v * (h - 1)
        i0 = np.clip(np.floor(y).astype(np.int64), 0, h - 2)
        ty = (y - i0)[:, None]
        data = self.data  # texels gathered first, then widened: memory O(directions)

        def at(i, j):
            return data[i, j].astype(np.float64)

        top = at(i0, j0) * (1 - tx) + at(i0, j1) * tx
        bottom = at(i0 + 1, j0) * (1 - tx) + at(i0 + 1, j1) * tx
        return top * (1 - ty) + bottom * ty

    def to_mitsuba(self, *, scale: float = 1.0) -> dict:
        """``envmap`` emitter dictionary rendering exactly :meth:`radiance`.

        An improper ``to_world`` (det = -1) is realised exactly by mirroring the columns
        (u -> 1 - u is x -> -x in the local frame) and handing Mitsuba the proper rotation
        ``to_world · diag(-1, 1, 1)``.
        """
        import mitsuba as mi

        data, frame = self.data, self.to_world
        if np.linalg.det(frame) < 0:
            data = np.ascontiguousarray(data[:, ::-1])
            frame = frame @ np.diag([-1.0, 1.0, 1.0])
        m4 = np.eye(4)
        m4[:3, :3] = frame
        return {
            "type": "envmap",
            "bitmap": mi.Bitmap(np.array(data, dtype=np.float32, order="C")),  # writable copy
            "to_world": mi.ScalarTransform4f(m4.tolist()),
            "scale": float(scale),
        }

    def describe(self) -> dict:
        return {
            **super().describe(),
            "layout": "latlong (Mitsuba: rows on poles, bilinear)",
            "resolution": [self.width, self.height],
            "to_world": self.to_world.tolist(),
        }

    def save(self, path: str | PathLike) -> Path:
        """Write the node grid as an EXR that Mitsuba's ``envmap`` renders as this map.

        The frame is baked in only when ``to_world`` is the identity; otherwise it is
        stored in the header attribute ``shref_to_world`` (9 floats, row-major) and must
        be passed to Mitsuba as ``to_world``. Written atomically.
        """
        from .imageio import write_exr

        return write_exr(path, self.data, to_world=self.to_world)
