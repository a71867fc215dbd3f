"""Ambient Dice (Iwanicki & Sloan 2017), the cosine spherical-radial-basis variant.

Twelve lobes on the vertices of an icosahedron: the six axes

    v ∝ (1, τ, 0), (-1, τ, 0), (0, 1, τ), (0, -1, τ), (τ, 0, 1), (τ, 0, -1),  τ = 1/φ,

(world frame; the other six vertices are their antipodes) carry one RGB value for the
hemisphere facing +v and one for -v (36 floats): with t = n·v_i,

    E(n) = Σ_i w(|t|) C[i, sign t],   w(t) = 0.7 (t²/2) + 0.3 (5/6) t⁴ = 0.35 t² + 0.25 t⁴.

The weights sum to one at every normal (the icosahedron's vertices form a spherical
5-design: Σ_i t_i² = 2 and Σ_i t_i⁴ = 6/5), so a constant irradiance is reproduced
exactly. C holds irradiance E (not divided by π), fitted by least squares over the
sphere, min ∫ (E - E_dice)² dn: each lobe is zonal with the even profile
H(t)(0.35 t² + 0.25 t⁴), so the fit is exact from the radiance SH to band 4
(:mod:`shref.models.fitting`). This is Probulator's "Ambient Dice [Cosine SRBF]" mode,
fitted to the exact irradiance instead of a Monte Carlo image.

References
----------
.. [1] M. Iwanicki and P.-P. Sloan, "Ambient Dice", Eurographics Symposium on Rendering
       2017 (Experimental Ideas & Implementations).
.. [2] Probulator (github.com/kayru/Probulator, MIT), ``ExperimentAmbientDice``: the
       SRBF weights and vertex order.
"""

from __future__ import annotations

import math

import numpy as np

from .base import LightingModel, unit_normals

__all__ = ["AmbientDice", "DICE_AXES"]

_TAU = (math.sqrt(5.0) - 1.0) / 2.0  # 1/φ
#: The six icosahedral axes v_i, unit world vectors (module docstring).
DICE_AXES = np.array([[1.0, _TAU, 0.0], [-1.0, _TAU, 0.0], [0.0, 1.0, _TAU],
                      [0.0, -1.0, _TAU], [_TAU, 0.0, 1.0], [_TAU, 0.0, -1.0]])
DICE_AXES = DICE_AXES / np.linalg.norm(DICE_AXES, axis=1, keepdims=True)
#: the twelve lobe axes in stored order: +v_0, -v_0, +v_1, -v_1, ...
_LOBES = np.repeat(DICE_AXES, 2, axis=0) * np.tile([[1.0], [-1.0]], (6, 1))
_PROFILE = ((2, 0.35), (4, 0.25))


class AmbientDice(LightingModel):
    """Twelve icosahedral hemisphere lobes (module docstring)."""

    name = "ambient-dice"
    title = "Ambient Dice, cosine SRBF (Iwanicki & Sloan 2017)"
    citation = "M. Iwanicki and P.-P. Sloan, Ambient Dice, EGSR 2017"
    DATA = ("lobes",)
    STORED = ("lobes: irradiance E (not divided by pi) of the hemispheres +v_0, -v_0, +v_1, "
              "-v_1, ... of the six icosahedral axes v_i (see docs/models.md); "
              "E(n) = sum_i (0.35 t^2 + 0.25 t^4) C[i, sign t], t = n.v_i")

    @property
    def label(self) -> str:
        return "ambient dice (SRBF)"

    @classmethod
    def required_order(cls, params) -> int:
        return 4

    @classmethod
    def fit(cls, source, params) -> AmbientDice:
        from .fitting import irradiance_least_squares

        lobes = irradiance_least_squares(source, _PROFILE, _LOBES, order=4)
        return cls(params, {"lobes": lobes},
                   {"fit": "least squares to the irradiance over the sphere (exact from "
                           "the radiance SH to band 4)"})

    def _check(self) -> None:
        if self.data["lobes"].shape != (12, 3):
            raise ValueError(f"lobes must have shape (12, 3), got {self.data['lobes'].shape}")

    def irradiance(self, normals, *, divide_by_pi: bool = False) -> np.ndarray:
        n = unit_normals(normals)
        c = self.data["lobes"]
        e = np.zeros((n.shape[0], 3))
        for i, v in enumerate(DICE_AXES):
            t = n @ v
            weight = (0.35 * t * t + 0.25 * t ** 4)[:, None]
            e += weight * np.where(t[:, None] > 0, c[2 * i], c[2 * i + 1])
        return e / math.pi if divide_by_pi else e

    def kernel_parameters(self) -> np.ndarray:
        return (self.data["lobes"] / math.pi).reshape(-1)

    def trace(self, ops, x, y, z, p):
        rgb = [0.0, 0.0, 0.0]
        for i, (vx, vy, vz) in enumerate(DICE_AXES.tolist()):
            t = x * vx + y * vy + z * vz
            t2 = t * t
            weight = 0.35 * t2 + 0.25 * t2 * t2
            positive = t > 0.0
            rgb = [rgb[c] + weight * ops.select(positive, p[3 * (2 * i) + c],
                                                p[3 * (2 * i + 1) + c]) for c in range(3)]
        return rgb
