"""Exact SH projection of the bilinear lat-long function Mitsuba renders.

For a Mitsuba lat-long map (nodes θ_i = π i/(H-1), φ_j = 2π (j + 0.5)/W, bilinear in
(θ, φ) between them, see :mod:`shref.envmap.latlong`) the radiance is
L(θ, φ) = Σ_ij L_ij Λ_i(θ) Φ_j(φ) with hat functions Λ_i, Φ_j. The projection separates:

    c_lm = Σ_i w_i(l, m) · [Δ σ_m Σ_j L_ij trig_m(φ_j)] · (√2 if m ≠ 0)

* φ part, exactly: ∫ Φ_j(φ) e^{imφ} dφ = e^{imφ_j} Δ sinc²(mΔ/2), Δ = 2π/W, so the row
  integrals are row Fourier sums times σ_m = sinc²(mΔ/2). The row sums are the O(HW) part
  and run in a Dr.Jit kernel (LLVM or CUDA, the same code).
* θ part: w_i(l, m) = ∫ Λ_i(θ) p_lm(cos θ) sin θ dθ, integrated per cell by Gauss–Legendre
  with enough nodes that the error is below float64 rounding (the integrand is analytic;
  the node count is chosen from its bandwidth, see :func:`_gauss_nodes_per_cell`). These
  weights depend on (H, L) only and are cached.

The result is in the polar frame of the map (θ from the local +Y axis, see
:data:`~shref.envmap.base.MITSUBA_TO_POLAR`) and is then moved to shref's world frame with
the exact band rotation of :mod:`shref.sh.rotation`.

References
----------
.. [1] J. R. Driscoll and D. M. Healy, "Computing Fourier transforms and convolutions on
       the 2-sphere", Adv. Appl. Math. 15 (1994): the separable (Fourier then Legendre) route.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..envmap.base import MITSUBA_TO_POLAR
from ..envmap.latlong import LatLongEnvMap
from .basis import coefficient_count, legendre_table, sh_index
from .rotation import change_frame

__all__ = [
    "project_latlong",
    "theta_weights",
    "row_fourier_sums",
    "row_fourier_sums_numpy",
    "FOURIER_BACKENDS",
]


def _gauss_nodes_per_cell(height: int, order: int) -> int:
    """Gauss–Legendre nodes per θ cell so that the bound (ωh/2)^{2n}/(2n)! < 1e-18.

    ω = L + 2 bounds the θ-frequency of p_lm(cos θ) sin θ, h = π/(H-1) the cell width;
    the bound is the classical remainder of n-point Gauss quadrature for an analytic
    integrand of that bandwidth (the hat factor is linear and adds nothing).
    """
    x = (order + 2) * math.pi / (height - 1) / 2.0
    n = 2
    while (2 * n) * math.log(max(x, 1e-300)) - math.lgamma(2 * n + 1) > math.log(1e-18):
        n += 1
    return n


@functools.lru_cache(maxsize=32)
def theta_weights(height: int, order: int) -> np.ndarray:
    """w[i, l, m] = ∫ Λ_i(θ) p_lm(cos θ) sin θ dθ for rows on the poles; (H, L+1, L+1)."""
    n = _gauss_nodes_per_cell(height, order)
    t, g = np.polynomial.legendre.leggauss(n)
    t = 0.5 * (t + 1.0)
    g = 0.5 * g
    h = math.pi / (height - 1)
    out = np.zeros((height, order + 1, order + 1))
    cells = np.arange(height - 1)
    for k in range(n):
        theta = (cells + t[k]) * h
        p = legendre_table(theta, order) * (np.sin(theta) * g[k] * h)[:, None, None]
        out[:-1] += p * (1.0 - t[k])
        out[1:] += p * t[k]
    out.setflags(write=False)
    return out


def row_fourier_sums_numpy(data: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Reference row sums C[i, m, c] = Σ_j L_ijc cos(mφ_j), S likewise with sin; float64."""
    h, w, _ = data.shape
    phi = 2.0 * np.pi * (np.arange(w) + 0.5) / w
    m = np.arange(order + 1)
    cos_t = np.cos(np.outer(phi, m))
    sin_t = np.sin(np.outer(phi, m))
    d = data.astype(np.float64)
    return np.einsum("ijc,jm->imc", d, cos_t), np.einsum("ijc,jm->imc", d, sin_t)


def row_fourier_sums_drjit(
    data: np.ndarray, order: int, *, chunk: int = 256
) -> tuple[np.ndarray, np.ndarray]:
    """Row Fourier sums in one Dr.Jit kernel (float32 texels, float64 accumulation).

    Each kernel lane sums ``chunk`` consecutive columns of one row and channel with the
    angle-addition recurrence for cos/sin(mφ); the partial sums are added in float64 in a
    fixed order, so the result is deterministic. The width, chunk and order are opaque or
    structural: changing only the pixel values reuses the compiled kernel.
    """
    import drjit as dr

    from .._backend import array_namespace

    ns = array_namespace()
    h, w, nc = data.shape
    n_chunks = -(-w // chunk)
    lanes = h * nc * n_chunks
    texels = ns.Float32(np.ascontiguousarray(data, dtype=np.float32).ravel())
    idx = dr.arange(ns.UInt32, lanes)
    chunk_id = idx % n_chunks
    rest = idx // n_chunks
    channel = rest % nc
    row = rest // nc
    width = dr.opaque(ns.UInt32, w)
    step = dr.opaque(ns.Float64, 2.0 * math.pi / w)
    j = chunk_id * chunk
    j_end = dr.minimum(j + chunk, width)
    acc_c = [ns.Float64(0.0) for _ in range(order + 1)]
    acc_s = [ns.Float64(0.0) for _ in range(order)]

    def cond(j, *_):
        return j < j_end

    def body(j, *acc):
        val = ns.Float64(dr.gather(ns.Float32, texels, (row * width + j) * nc + channel))
        phi = (ns.Float64(j) + 0.5) * step
        s1, c1 = dr.sincos(phi)
        cs = list(acc[: order + 1])
        ss = list(acc[order + 1 :])
        cm, sm = ns.Float64(1.0), ns.Float64(0.0)
        cs[0] = cs[0] + val
        for m in range(1, order + 1):
            cm, sm = cm * c1 - sm * s1, sm * c1 + cm * s1
            cs[m] = dr.fma(val, cm, cs[m])
            ss[m - 1] = dr.fma(val, sm, ss[m - 1])
        return (j + 1, *cs, *ss)

    state = dr.while_loop((j, *acc_c, *acc_s), cond, body, label="shref_row_fourier")
    results = state[1:]
    dr.eval(*results)
    stacked = np.stack([np.asarray(r, dtype=np.float64) for r in results], axis=-1)
    stacked = stacked.reshape(h, nc, n_chunks, 2 * order + 1).sum(axis=2)
    cos_part = np.moveaxis(stacked[..., : order + 1], 1, 2)
    sin_part = np.zeros_like(cos_part)
    sin_part[:, 1:, :] = np.moveaxis(stacked[..., order + 1 :], 1, 2)
    return cos_part, sin_part


#: Implementations of the row Fourier sums, selected by ``backend=``.
FOURIER_BACKENDS = {"drjit": row_fourier_sums_drjit, "numpy": row_fourier_sums_numpy}


def row_fourier_sums(data, order, *, backend="drjit"):
    """Dispatch to :data:`FOURIER_BACKENDS`."""
    try:
        fn = FOURIER_BACKENDS[backend]
    except KeyError:
        raise ValueError(
            f"unknown backend {backend!r}; choose one of {sorted(FOURIER_BACKENDS)}"
        ) from None
    return fn(data, order)


def project_latlong_polar(data: np.ndarray, order: int, *, backend: str = "drjit") -> np.ndarray:
    """Exact coefficients ((L+1)², 3) of the bilinear map in its polar frame."""
    h, w, _ = data.shape
    cos_s, sin_s = row_fourier_sums(data, order, backend=backend)
    delta = 2.0 * math.pi / w
    m = np.arange(order + 1)
    half = m * delta / 2.0
    sigma = np.ones(order + 1)
    sigma[1:] = (np.sin(half[1:]) / half[1:]) ** 2
    factor = delta * sigma * np.where(m == 0, 1.0, math.sqrt(2.0))
    wt = theta_weights(h, order)  # (H, l, m)
    cos_int = np.einsum("ilm,imc->lmc", wt, cos_s) * factor[None, :, None]
    sin_int = np.einsum("ilm,imc->lmc", wt, sin_s) * factor[None, :, None]
    out = np.zeros((coefficient_count(order), data.shape[2]))
    for l in range(order + 1):
        out[sh_index(l, 0)] = cos_int[l, 0]
        for mm in range(1, l + 1):
            out[sh_index(l, mm)] = cos_int[l, mm]
            out[sh_index(l, -mm)] = sin_int[l, mm]
    return out


def project_latlong(envmap: LatLongEnvMap, order: int, *, backend: str = "drjit") -> np.ndarray:
    """Exact radiance coefficients of a lat-long map in shref's world frame (identity).

    f(d) = Σ c^polar_k Y_k(P M^T d) with M = to_world and P the Mitsuba-to-polar map, so
    the world coefficients are D(P M^T)^T c^polar (see :func:`~shref.sh.rotation.change_frame`).
    """
    polar = project_latlong_polar(envmap.data, order, backend=backend)
    return change_frame(polar, MITSUBA_TO_POLAR @ envmap.to_world.T)
