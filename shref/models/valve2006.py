"""The ambient cube of Valve's Source engine (McTaggart 2004; Mitchell et al. 2006).

Six RGB values F (18 floats), one per face of the world-axis cube, in the order
+X, -X, +Y, -Y, +Z, -Z of Mitsuba's world frame (the basis is symmetric under axis
permutations, so Source's Z-up frame changes only the order). The irradiance is

    E(n) = n_x² F[±X] + n_y² F[±Y] + n_z² F[±Z],

the sign of each component choosing the face. F holds irradiance E (not divided by π).
Two fits:

* ``fit=ls`` (default): the least-squares fit to the map's irradiance over the sphere,
  min ∫ (E - E_cube)² dn. Each basis function is zonal, f(±e·n) with f(t) = t² for
  t > 0: its even part t²/2 has bands 0 and 2 only and the irradiance has no odd band
  above 1, so ∫ f E dn needs the radiance SH to band 2 and no more: exact. The Gram
  matrix is 2π/5 on the diagonal, π/15 between perpendicular faces, 0 between opposite
  ones (the closed forms the tests check).
* ``fit=projection`` (the classic bake, Valve's and Probulator's ACPROJ): F = E(±axis),
  the irradiance at the six face normals, integrated exactly over Mitsuba's bilinear map
  (:meth:`~shref.models.source.FitSource.axis_irradiance`; not from SH, whose series
  converges slowly at a point).

Packed: Source's ``CompressedLightCube``, six 32-bit RGBE colours (a shared exponent, as
Radiance's RGBE: 8-bit mantissas), 24 bytes; negative values (possible from ``fit=ls``)
are clamped to 0 there.

References
----------
.. [1] J. Mitchell, G. McTaggart, C. Green, "Shading in Valve's Source Engine", SIGGRAPH
       2006 course "Advanced Real-Time Rendering in 3D Graphics and Games".
.. [2] G. McTaggart, "Half-Life 2 / Valve Source Shading", GDC 2004.
"""

from __future__ import annotations

import math

import numpy as np

from .base import LightingModel, unit_normals
from .params import Parameter

__all__ = ["AmbientCube", "FACE_AXES", "rgbe_bytes"]

#: Face normals in stored order: +X, -X, +Y, -Y, +Z, -Z (Mitsuba world).
FACE_AXES = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0],
                      [0, 0, -1.0]])

#: profile of a face's basis function f(t) = t² H(t)
_PROFILE = ((2, 1.0),)


def rgbe_bytes(rgb: np.ndarray) -> bytes:
    """Ward's RGBE: per colour, 8-bit mantissas sharing one exponent byte (4 bytes)."""
    out = bytearray()
    for r, g, b in np.maximum(np.asarray(rgb, dtype=np.float64), 0.0):
        top = max(r, g, b)
        if top < 1e-32:
            out += bytes(4)
            continue
        mantissa, exponent = math.frexp(top)
        scale = mantissa * 256.0 / top
        out += bytes([min(255, int(r * scale)), min(255, int(g * scale)),
                      min(255, int(b * scale)), exponent + 128])
    return bytes(out)


class AmbientCube(LightingModel):
    """Six RGB faces (module docstring)."""

    name = "ambient-cube"
    title = "Ambient cube (Valve Source engine, 2006)"
    citation = ("J. Mitchell, G. McTaggart, C. Green, Shading in Valve's Source Engine, "
                "SIGGRAPH 2006 course notes")
    PARAMETERS = {
        "fit": Parameter("choice", "ls", "least squares to the irradiance, or the classic "
                         "projection E(face normal)", choices=("ls", "projection")),
    }
    DATA = ("faces",)
    STORED = ("faces: irradiance E (not divided by pi) of the faces +X, -X, +Y, -Y, +Z, -Z "
              "(Mitsuba world axes); E(n) = sum_i n_i^2 F[sign of n_i]")
    packing = ("Source CompressedLightCube: 6 x 32-bit RGBE (8-bit mantissas, shared "
               "exponent), negative values clamped to 0")

    @property
    def label(self) -> str:
        return "ambient cube" + (" (projection)" if self.params["fit"] == "projection" else "")

    @classmethod
    def required_order(cls, params) -> int:
        return 2 if params["fit"] == "ls" else 0

    @classmethod
    def fit(cls, source, params) -> AmbientCube:
        if params["fit"] == "projection":
            faces, rule = source.axis_irradiance(FACE_AXES)
            return cls(params, {"faces": faces}, {"fit": "E at the face normals", "rule": rule})
        from .fitting import irradiance_least_squares

        faces = irradiance_least_squares(source, _PROFILE, FACE_AXES, order=2)
        return cls(params, {"faces": faces},
                   {"fit": "least squares to the irradiance over the sphere (exact from "
                           "the radiance SH to band 2)"})

    def _check(self) -> None:
        if self.data["faces"].shape != (6, 3):
            raise ValueError(f"faces must have shape (6, 3), got {self.data['faces'].shape}")

    def pack(self) -> bytes:
        return rgbe_bytes(self.data["faces"])

    def irradiance(self, normals, *, divide_by_pi: bool = False) -> np.ndarray:
        n = unit_normals(normals)
        f = self.data["faces"]
        e = np.zeros((n.shape[0], 3))
        for axis in range(3):
            face = np.where(n[:, axis:axis + 1] >= 0, f[2 * axis], f[2 * axis + 1])
            e += n[:, axis:axis + 1] ** 2 * face
        return e / math.pi if divide_by_pi else e

    def kernel_parameters(self) -> np.ndarray:
        return (self.data["faces"] / math.pi).reshape(-1)

    def trace(self, ops, x, y, z, p):
        rgb = []
        for c in range(3):
            total = 0.0
            for axis, v in enumerate((x, y, z)):
                face = ops.select(v >= 0.0, p[3 * (2 * axis) + c], p[3 * (2 * axis + 1) + c])
                total = total + v * v * face
            rgb.append(total)
        return rgb

