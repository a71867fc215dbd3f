"""ZH3: linear SH plus one zonal quadratic coefficient along an axis (Roughton et al. 2024).

Stored per probe: the L1 radiance SH (bands 0 and 1, 12 floats, shref's convention) and,
for ``zh3``, one zonal band-2 coefficient z per channel (15 floats); ``zh3-hallucinated``
stores only the L1 SH (12 floats) and derives z from them.

The axis a comes from the L1 band, which points towards the light: with
d_c = (-L_11, -L_1,-1, L_10) per channel (the direction of ∫ L ω dω; shref's basis has
the Condon–Shortley phase),

* ``axis=luminance`` (default): a = normalised Σ_c w_c d_c, one axis for all channels,
  weights ``luma`` (Rec.709 luminance 0.2126, 0.7152, 0.0722, or equal thirds);
* ``axis=per-channel``: a_c = d_c/|d_c| for each channel.

The radiance reconstruction is L ≈ L_00 Y_00 + Σ_m L_1m Y_1m + z Y_20(a·ω) with
Y_20(t) = √(5/16π) (3t² - 1), so the irradiance is an SH expansion of order 2,

    E(n) = π L_00 Y_00 + (2π/3) Σ_m L_1m Y_1m(n) + (π/4) z Y_20(a·n),

imaged exactly from a render's basis moments. The zonal coefficient:

* ``zh3`` (the paper's "solved" ZH3): z = ∫ L Y_20(a·ω) dω = √(4π/5) Σ_m L_2m Y_2m(a), the
  least-squares zonal fit of the map's band 2 along a (exact from the projection);
* ``zh3-hallucinated``: z = L_00 (0.08 r + 0.6 r²) with r = |d_c·a|/L_00, the published
  ratio rule fitted to production lighting (as SHforHLSL's
  ``CalculateIrradianceL1ZH3Hallucinate``, orthonormal coefficients).

``l1=solved`` replaces the projected L1 band by the one that minimises, for the ZH3
reconstruction (with z recomputed from it as above),

    Σ_c w_c ∫ (E_c - E_model,c)² dn    over bands 0-2 (band 0 kept exact),

i.e. Σ_c w_c [Â_1² |d_c - D_c|² + Â_2² |L_2,c - z_c s(a)|²] with s(a) = √(4π/5) Y_2(a) the
unit band-2 vector of the zonal harmonic (the objective of the Activision ZH3 solver,
2025, as used by Probulator's "ZH3 [Solve]" and "hallucinate from solved L1" modes);
minimised by L-BFGS-B from the projected L1 and four tetrahedral starts, the best kept
(a local optimum; the objective before and after is recorded in the provenance).

References
----------
.. [1] T. Roughton, P.-P. Sloan, A. Silvennoinen, M. Iwanicki, P. Shirley, "ZH3:
       Quadratic Zonal Harmonics", i3D 2024 (Proc. ACM CGIT 7(1)).
.. [2] M. Pettineo, SHforHLSL (MIT), ``CalculateIrradianceL1ZH3Hallucinate``.
"""

from __future__ import annotations

import math

import numpy as np

from ..sh.coefficients import SHCoefficients
from .base import LightingModel, unit_normals
from .params import Parameter

__all__ = ["ZH3", "ZH3Hallucinated", "LUMA_WEIGHTS"]

#: luma -> channel weights of the shared axis (and of the l1=solved objective)
LUMA_WEIGHTS = {"rec709": (0.2126, 0.7152, 0.0722), "equal": (1 / 3, 1 / 3, 1 / 3)}

_Y00 = 0.5 / math.sqrt(math.pi)
_Y1 = math.sqrt(3.0 / (4.0 * math.pi))
_Y20 = math.sqrt(5.0 / (16.0 * math.pi))
_A1, _A2 = 2.0 * math.pi / 3.0, math.pi / 4.0
#: fallback axis when the L1 band vanishes (no preferred direction): world +Y (up)
_UP = np.array([0.0, 1.0, 0.0])


def l1_directions(linear: np.ndarray) -> np.ndarray:
    """d_c = (-L_11, -L_1,-1, L_10) per channel: (3 channels, 3 world axes)."""
    c = np.asarray(linear, dtype=np.float64)
    return np.stack([-c[3], -c[1], c[2]], axis=1)


def _linear_from_directions(l00: np.ndarray, d: np.ndarray) -> np.ndarray:
    return np.stack([l00, -d[:, 1], d[:, 2], -d[:, 0]])


def zh3_axes(d: np.ndarray, axis: str, luma: str) -> np.ndarray:
    """Unit axis per channel (3, 3) from the L1 directions ``d`` (module docstring)."""
    if axis == "luminance":
        shared = np.asarray(LUMA_WEIGHTS[luma]) @ d
        vectors = np.repeat(shared[None, :], 3, axis=0)
    else:
        vectors = np.asarray(d, dtype=np.float64)
    length = np.linalg.norm(vectors, axis=1, keepdims=True)
    return np.where(length > 0, vectors / np.where(length > 0, length, 1.0), _UP)


def zonal_unit(axes: np.ndarray) -> np.ndarray:
    """s(a) = √(4π/5) Y_2m(a): band-2 coefficients of Y_20(a·ω), unit norm; (N, 5).

    Written out (shref's band 2 with the Condon–Shortley phase, times √(4π/5)):
    (√3 xy, -√3 yz, (3z² - 1)/2, -√3 xz, √3 (x² - y²)/2); the tests compare it with
    :func:`shref.sh.basis.real_sh`.
    """
    a = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
    x, y, z = a[:, 0], a[:, 1], a[:, 2]
    r3 = math.sqrt(3.0)
    return np.stack([r3 * x * y, -r3 * y * z, 1.5 * z * z - 0.5, -r3 * x * z,
                     0.5 * r3 * (x * x - y * y)], axis=1)


def hallucinated_zonal(l00: np.ndarray, d: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """z_c = L_00 (0.08 r + 0.6 r²), r = |d_c·a_c|/L_00 (0 where L_00 <= 0)."""
    l00 = np.asarray(l00, dtype=np.float64)
    safe = np.where(l00 > 0, l00, 1.0)
    r = np.where(l00 > 0, np.abs(np.sum(d * axes, axis=1)) / safe, 0.0)
    return np.where(l00 > 0, l00 * (0.08 * r + 0.6 * r * r), 0.0)


class _ZH3Base(LightingModel):
    hallucinated = False
    PARAMETERS = {
        "axis": Parameter("choice", "luminance", "zonal axis: one luminance axis, or one per "
                          "channel", choices=("luminance", "per-channel")),
        "l1": Parameter("choice", "projected", "L1 band: the exact projection, or solved "
                        "for the lowest band 0-2 irradiance error", choices=("projected",
                                                                             "solved")),
        "luma": Parameter("choice", "rec709", "channel weights of the luminance axis and of "
                          "the solve: Rec.709 luminance or equal", choices=tuple(LUMA_WEIGHTS)),
    }

    @classmethod
    def normalise(cls, params):
        if params["axis"] == "per-channel":
            # independent channels: the weights change neither the axes nor the solve's
            # optimum, so one spec names the model
            params["luma"] = cls.PARAMETERS["luma"].default
        return params

    @property
    def label(self) -> str:
        parts = ["ZH3 hallucinated" if self.hallucinated else "ZH3"]
        if self.params["axis"] == "per-channel":
            parts.append("per-channel axes")
        if self.params["l1"] == "solved":
            parts.append("solved L1")
        if self.params["luma"] != "rec709":
            parts.append(f"{self.params['luma']} weights")
        return parts[0] + (f" ({', '.join(parts[1:])})" if len(parts) > 1 else "")

    @classmethod
    def required_order(cls, params) -> int:
        return 2

    # -- fitting ---------------------------------------------------------------------
    @classmethod
    def _zonal(cls, l00, d, l2, axes):
        if cls.hallucinated:
            return hallucinated_zonal(l00, d, axes)
        return np.einsum("cm,cm->c", l2, zonal_unit(axes))

    @classmethod
    def _objective(cls, d, target, l00, l2, params) -> float:
        """Σ_c w_c ∫ (E_c - E_model,c)² over bands 1 and 2 (module docstring)."""
        axes = zh3_axes(d, params["axis"], params["luma"])
        z = cls._zonal(l00, d, l2, axes)
        band1 = np.sum((d - target) ** 2, axis=1)
        band2 = np.sum((l2 - z[:, None] * zonal_unit(axes)) ** 2, axis=1)
        weights = np.asarray(LUMA_WEIGHTS[params["luma"]])
        return float(weights @ (_A1 ** 2 * band1 + _A2 ** 2 * band2))

    @classmethod
    def fit(cls, source, params):
        c = source.radiance_sh(2)
        l00, l2 = c[0], c[4:9].T  # l2: (channel, m)
        target = l1_directions(c[:4])
        d = target
        provenance = {"fit": "exact projection of the map to band 2"}
        if params["l1"] == "solved":
            d, provenance["solve"] = cls._solve(target, l00, l2, params)
        axes = zh3_axes(d, params["axis"], params["luma"])
        data = {"linear": _linear_from_directions(l00, d)}
        if not cls.hallucinated:
            data["zonal"] = cls._zonal(l00, d, l2, axes)
        return cls(params, data, provenance)

    @classmethod
    def _solve(cls, target, l00, l2, params):
        from scipy.optimize import minimize
        from threadpoolctl import threadpool_limits

        scale = max(float(np.max(np.abs(l00))), 1e-300)
        t, z2 = target / scale, l2 / scale

        def objective(flat):
            return cls._objective(flat.reshape(3, 3), t, l00 / scale, z2, params)

        tetrahedron = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / math.sqrt(3)
        starts = [t] + [np.outer(t @ v, v) for v in tetrahedron]
        best = None
        for start in starts:
            with threadpool_limits(limits=1, user_api="blas"):
                # a 9-variable problem: BLAS threads only contend (measured 5x slower
                # with OpenBLAS's default threads on a busy 2-core machine)
                result = minimize(objective, start.reshape(-1), method="L-BFGS-B",
                                  options={"ftol": 1e-13, "gtol": 1e-10, "maxiter": 200})
            if best is None or result.fun < best.fun:
                best = result
        before, after = objective(t.reshape(-1)), float(best.fun)
        if after > before:  # never worse than the projection
            return target, {"objective_projected": before * scale ** 2,
                            "objective_solved": before * scale ** 2, "kept": "projected"}
        return best.x.reshape(3, 3) * scale, {
            "method": "L-BFGS-B from the projected L1 and 4 tetrahedral starts",
            "objective": "sum_c w_c integral over the sphere of (E_c - E_model,c)^2, bands 1-2",
            "objective_projected": before * scale ** 2, "objective_solved": after * scale ** 2}

    # -- evaluation ------------------------------------------------------------------
    def _check(self) -> None:
        if self.data["linear"].shape != (4, 3):
            raise ValueError(f"linear must have shape (4, 3), got {self.data['linear'].shape}")
        if not self.hallucinated and self.data["zonal"].shape != (3,):
            raise ValueError(f"zonal must have shape (3,), got {self.data['zonal'].shape}")

    def axes(self) -> np.ndarray:
        """The zonal axis of each channel (3, 3), unit world vectors."""
        d = l1_directions(self.data["linear"])
        return zh3_axes(d, self.params["axis"], self.params["luma"])

    def zonal(self) -> np.ndarray:
        """z per channel (stored, or hallucinated from the L1 band)."""
        if not self.hallucinated:
            return self.data["zonal"]
        return hallucinated_zonal(self.data["linear"][0], l1_directions(self.data["linear"]),
                                  self.axes())

    def irradiance(self, normals, *, divide_by_pi: bool = False) -> np.ndarray:
        n = unit_normals(normals)
        lin = self.data["linear"]
        d = l1_directions(lin)
        axes, z = self.axes(), self.zonal()
        t = n @ axes.T  # (N, channel)
        e = (math.pi * _Y00 * lin[0] + _A1 * _Y1 * (n @ d.T)
             + _A2 * z * _Y20 * (3.0 * t * t - 1.0))
        return e / math.pi if divide_by_pi else e

    def sh_irradiance(self) -> SHCoefficients:
        lin = self.data["linear"]
        c = np.zeros((9, 3))
        c[0] = math.pi * lin[0]
        c[1:4] = _A1 * lin[1:4]
        c[4:9] = (_A2 * self.zonal()[:, None] * zonal_unit(self.axes())).T
        return SHCoefficients(c, quantity="irradiance")

    def kernel_parameters(self) -> np.ndarray:
        p = self.data["linear"].T.reshape(-1)  # per channel: L00, L1-1, L10, L11
        return p if self.hallucinated else np.concatenate([p, self.data["zonal"]])

    def trace(self, ops, x, y, z, p):
        d = [(-p[4 * c + 3], -p[4 * c + 1], p[4 * c + 2]) for c in range(3)]
        if self.params["axis"] == "luminance":
            w = LUMA_WEIGHTS[self.params["luma"]]
            shared = tuple(sum(w[c] * d[c][k] for c in range(3)) for k in range(3))
            vectors = [shared] * 3
        else:
            vectors = d
        rgb = []
        for c in range(3):
            vx, vy, vz = vectors[c]
            length = ops.sqrt(vx * vx + vy * vy + vz * vz)
            has_axis = length > 0.0
            inverse = 1.0 / ops.maximum(length, 1e-30)
            ax = ops.select(has_axis, vx * inverse, 0.0)
            ay = ops.select(has_axis, vy * inverse, 1.0)
            az = ops.select(has_axis, vz * inverse, 0.0)
            l00 = p[4 * c]
            if self.hallucinated:
                positive = l00 > 0.0
                r = ops.abs(d[c][0] * ax + d[c][1] * ay + d[c][2] * az) / \
                    ops.maximum(l00, 1e-30)
                zonal = ops.select(positive, l00 * (0.08 * r + 0.6 * r * r), 0.0)
            else:
                zonal = p[12 + c]
            t = x * ax + y * ay + z * az
            lin = x * d[c][0] + y * d[c][1] + z * d[c][2]
            rgb.append(l00 * _Y00 + (2.0 / 3.0) * _Y1 * lin
                       + 0.25 * _Y20 * zonal * (3.0 * t * t - 1.0))
        return rgb


class ZH3(_ZH3Base):
    """ZH3 with the zonal coefficient solved from the map (15 floats)."""

    name = "zh3"
    title = "ZH3: L1 SH + zonal L2 (Roughton et al. 2024)"
    citation = ("T. Roughton, P.-P. Sloan, A. Silvennoinen, M. Iwanicki, P. Shirley, ZH3: "
                "Quadratic Zonal Harmonics, i3D 2024")
    DATA = ("linear", "zonal")
    STORED = ("linear: radiance SH of bands 0-1 per channel (shref convention, rows L00, "
              "L1-1, L10, L11); zonal: coefficient z of Y20(a.w) per channel, a the axis "
              "derived from the L1 band (see parameters)")


class ZH3Hallucinated(_ZH3Base):
    """ZH3 with z hallucinated from the L1 band (12 floats)."""

    hallucinated = True
    name = "zh3-hallucinated"
    title = "ZH3 hallucinated from L1 (Roughton et al. 2024)"
    citation = ZH3.citation + "; ratio rule as in SHforHLSL (M. Pettineo)"
    DATA = ("linear",)
    STORED = ("linear: radiance SH of bands 0-1 per channel (shref convention, rows L00, "
              "L1-1, L10, L11); z = L00 (0.08 r + 0.6 r^2), r = |d.a|/L00, is derived")
