"""L1 SH with the Geomerics non-linear irradiance reconstruction (Hazel 2017).

Stored: the four radiance SH coefficients of bands 0 and 1 per channel (12 floats), the
exact projection of the map in shref's convention. Hazel's definitions are the mean and
first moment of the radiance,

    R0 = (1/4π) ∫ L dω = L_00 Y_00,     R1 = (1/4π) ∫ L ω dω = (-L_11, -L_1,-1, L_10)/√(12π)

(shref's basis carries the Condon–Shortley phase: Y_11 = -√(3/4π) x, Y_1,-1 = -√(3/4π) y,
Y_10 = √(3/4π) z), so that 0 <= |R1| <= R0 for non-negative radiance. With
r = |R1|/R0, q = (1 + n·R1/|R1|)/2, p = 1 + 2r and a = (1 - r)/(1 + r):

    E(n)/π = R0 (a + (1 - a)(p + 1) q^p).

Exactly (for every map; re-derived by the tests): the mean of E over the sphere is π R0
(the energy of the linear model), E(d) - E(-d) = 4π|R1| along d = R1/|R1| (the antipodal
difference, which L1 captures exactly for *any* lighting: Hazel's "odd terms" note), E is
non-negative, ambient light (R1 = 0) gives E = πR0 everywhere and a single directional
light (|R1| = R0) gives the true irradiance at n = ±d (4πR0 and 0).

A channel with R0 <= 0 (only possible with negative texels kept) reconstructs E = 0;
|R1| > R0 (likewise) is clamped to r = 1.

Peer implementations feed the raw orthonormal coefficients into the formula
(``R0 = L_00``, ``R1 = ½ (L_11, L_1-1, L_10)`` without the phase: SHforHLSL's
``CalculateIrradianceGeomerics``, Probulator's SHL1G mode). That is off by 2/√π ≈ 1.128
in the mean and uses r' = (√3/2) r; ``tests/models`` measures both effects.

References
----------
.. [1] G. Hazel, "Converting SH Radiance to Irradiance", 2017,
       grahamhazel.com/blog/2017/12/22/converting-sh-radiance-to-irradiance/ (from the
       Geomerics CEDEC 2015 talk on L1 irradiance reconstruction), and "Odd terms in the
       SH irradiance expansion", 2017.
"""

from __future__ import annotations

import math

import numpy as np

from ..sh.coefficients import SHCoefficients
from .base import LightingModel, unit_normals

__all__ = ["GeomericsL1"]

_Y00 = 0.5 / math.sqrt(math.pi)
_R1 = 1.0 / math.sqrt(12.0 * math.pi)


def hazel_moments(linear: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R0 (3,), R1 (3 channels, 3 axes)) of L1 radiance coefficients (4, 3)."""
    c = np.asarray(linear, dtype=np.float64)
    r0 = c[0] * _Y00
    r1 = np.stack([-c[3], -c[1], c[2]], axis=1) * _R1  # per channel (x, y, z)
    return r0, r1


class GeomericsL1(LightingModel):
    """12 floats; E from Hazel's non-linear L1 reconstruction (module docstring)."""

    name = "sh-l1-geomerics"
    title = "L1 SH, Geomerics non-linear reconstruction (Hazel 2017)"
    citation = ("G. Hazel, Converting SH Radiance to Irradiance, 2017 (Geomerics, CEDEC "
                "2015: reconstructing diffuse lighting from L1 SH)")
    DATA = ("linear",)
    STORED = ("radiance SH coefficients of bands 0 and 1 (shref convention: orthonormal, "
              "Condon-Shortley phase, index l(l+1)+m), rows L00, L1-1, L10, L11; "
              "irradiance by Hazel's non-linear L1 model")

    @property
    def label(self) -> str:
        return "L1 SH, Geomerics"

    @classmethod
    def required_order(cls, params) -> int:
        return 1

    @classmethod
    def fit(cls, source, params) -> GeomericsL1:
        return cls(params, {"linear": source.radiance_sh(1)},
                   {"fit": "exact projection of the map to band 1"})

    def _check(self) -> None:
        if self.data["linear"].shape != (4, 3):
            raise ValueError(f"linear must have shape (4, 3), got {self.data['linear'].shape}")

    def irradiance(self, normals, *, divide_by_pi: bool = False) -> np.ndarray:
        n = unit_normals(normals)
        r0, r1 = hazel_moments(self.data["linear"])
        out = np.zeros((n.shape[0], 3))
        for c in range(3):
            if r0[c] <= 0:
                continue
            length = float(np.linalg.norm(r1[c]))
            if length == 0.0:
                out[:, c] = r0[c]
                continue
            r = min(length / r0[c], 1.0)
            q = 0.5 * (1.0 + n @ (r1[c] / length))
            p = 1.0 + 2.0 * r
            a = (1.0 - r) / (1.0 + r)
            out[:, c] = r0[c] * (a + (1.0 - a) * (p + 1.0) * q ** p)
        return out if divide_by_pi else math.pi * out

    def linear_sh(self) -> SHCoefficients:
        """The stored L1 radiance coefficients (their *linear* irradiance is plain L1 SH)."""
        return SHCoefficients(self.data["linear"])

    def kernel_parameters(self) -> np.ndarray:
        return self.data["linear"].T.reshape(-1)  # per channel: L00, L1-1, L10, L11

    def trace(self, ops, x, y, z, p):
        rgb = []
        for c in range(3):
            l00, l1m1, l10, l11 = p[4 * c: 4 * c + 4]
            r0 = l00 * _Y00
            dx, dy, dz = -l11 * _R1, -l1m1 * _R1, l10 * _R1
            length = ops.sqrt(dx * dx + dy * dy + dz * dz)
            inverse = ops.select(length > 0.0, 1.0 / ops.maximum(length, 1e-30), 0.0)
            positive = r0 > 0.0
            r = ops.select(positive, ops.minimum(length / ops.maximum(r0, 1e-30), 1.0), 0.0)
            q = 0.5 + 0.5 * (x * dx + y * dy + z * dz) * inverse
            power = 1.0 + 2.0 * r
            a = (1.0 - r) / (1.0 + r)
            value = r0 * (a + (1.0 - a) * (power + 1.0) * ops.pow(ops.maximum(q, 0.0), power))
            rgb.append(ops.select(positive, value, 0.0))
        return rgb

