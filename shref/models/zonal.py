"""Zonal basis functions f(a·n): their SH coefficients and inner products, exactly.

Ambient cubes, ambient dice and spherical Gaussians are sums of functions of one
direction's cosine, f(a·n). For these the Funk–Hecke theorem gives everything a least
squares fit needs:

* SH coefficients: f(a·n) = Σ_lm f̂_l Y_lm(a) Y_lm(n), f̂_l = 2π ∫₋₁¹ f(t) P_l(t) dt;
* inner products: ∫ f(a·n) g(b·n) dn = Σ_l f̂_l ĝ_l (2l + 1)/(4π) P_l(a·b) (the addition
  theorem), a series in l.

Profiles here are polynomials on a half line, f(t) = H(t) Σ_k c_k t^k (a hemisphere):
f̂_l is then 2π Σ_k c_k ∫₀¹ t^k P_l(t) dt, from an exact recurrence
(:func:`half_moments`). The even part of such an f is the plain
polynomial / 2 (bands <= its degree only) and its odd part decays like l^-(k+1) for the
lowest power k with a kink, so the inner-product series is summed to
:data:`GRAM_BANDS`, where tail and rounding stay below 1e-13 relative (checked against
the ambient cube's closed forms 2π/5, π/15 and 0 by the tests). Spherical Gaussians
exp(λ(t - 1)) have f̂_l = 4π e^-λ i_l(λ) (modified spherical Bessel function) and the
closed-form product integral.

References
----------
.. [1] R. Ramamoorthi and P. Hanrahan, "On the relationship between radiance and
       irradiance", JOSA A 18(10), 2001 (Funk–Hecke).
.. [2] J. Wang et al., "All-frequency rendering of dynamic, spatially-varying
       reflectance", SIGGRAPH Asia 2009 (spherical Gaussian product integral).
"""

from __future__ import annotations

import functools
import math

import numpy as np

__all__ = ["hemisphere_transform", "half_moments", "legendre_series", "zonal_gram", "zonal_sh",
           "sg_transform", "sg_gram", "sg_integral", "GRAM_BANDS"]

#: Bands of the inner-product series of hemisphere profiles (see the module docstring).
GRAM_BANDS = 1000


def legendre_series(t: np.ndarray, order: int) -> np.ndarray:
    """P_0..P_order at ``t`` (Bonnet's recurrence); shape (order + 1, *t.shape)."""
    t = np.asarray(t, dtype=np.float64)
    out = np.empty((order + 1, *t.shape))
    out[0] = 1.0
    if order >= 1:
        out[1] = t
    for l in range(1, order):
        out[l + 1] = ((2 * l + 1) * t * out[l] - l * out[l - 1]) / (l + 1)
    return out


def half_moments(order: int, max_power: int) -> np.ndarray:
    """I[k, l] = ∫₀¹ t^k P_l(t) dt for k <= ``max_power``, l <= ``order``, exactly.

    I[0, 0] = 1 and I[0, l] = (P_{l-1}(0) - P_{l+1}(0))/(2l + 1) (from
    (2l + 1) P_l = P'_{l+1} - P'_{l-1}); then t P_l = ((l+1) P_{l+1} + l P_{l-1})/(2l+1)
    raises the power one step at a time. P_l(0) = 0 for odd l and
    P_{l+1}(0) = -l/(l+1) P_{l-1}(0).
    """
    size = order + max_power + 2
    p0 = np.zeros(size + 1)
    p0[0] = 1.0
    for l in range(1, size):
        p0[l + 1] = -l / (l + 1) * p0[l - 1]
    ls = np.arange(size)
    row = np.empty(size)
    row[0] = 1.0
    row[1:] = (p0[: size - 1] - p0[2: size + 1]) / (2 * ls[1:] + 1)
    rows = [row]
    for _ in range(max_power):
        prev = rows[-1]
        n = prev.size - 1
        l = np.arange(n)
        below = np.concatenate([[0.0], prev[: n - 1]])
        rows.append(((l + 1) * prev[1: n + 1] + l * below) / (2 * l + 1))
    return np.stack([r[: order + 1] for r in rows])


@functools.lru_cache(maxsize=16)
def hemisphere_transform(powers: tuple[tuple[int, float], ...], order: int) -> np.ndarray:
    """f̂_0..f̂_order of f(t) = H(t) Σ c_k t^k, ``powers`` = ((k, c_k), ...), exactly
    (:func:`half_moments`)."""
    moments = half_moments(order, max(k for k, _ in powers))
    out = 2.0 * math.pi * sum(c * moments[k] for k, c in powers)
    out.setflags(write=False)
    return out


def zonal_sh(f_hat: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """SH coefficients (N, (L+1)²) of f(a_i·n) for unit axes (N, 3); L = len(f_hat) - 1."""
    from ..sh.basis import band_of, real_sh

    order = len(f_hat) - 1
    return real_sh(np.asarray(axes, dtype=np.float64), order) * f_hat[band_of(order)]


def zonal_gram(f_hat: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """G_ij = ∫ f(a_i·n) f(a_j·n) dn = Σ_l f̂_l² (2l+1)/(4π) P_l(a_i·a_j)."""
    axes = np.asarray(axes, dtype=np.float64)
    cos = np.clip(axes @ axes.T, -1.0, 1.0)
    order = len(f_hat) - 1
    weights = f_hat ** 2 * (2 * np.arange(order + 1) + 1) / (4.0 * math.pi)
    p = legendre_series(cos, order)
    return np.tensordot(weights, p, axes=1)


def sg_integral(sharpness: float) -> float:
    """∫ exp(λ(μ·ω - 1)) dω = 2π (1 - e^-2λ)/λ (4π at λ = 0)."""
    lam = float(sharpness)
    return 4.0 * math.pi if lam == 0.0 else 2.0 * math.pi * -math.expm1(-2.0 * lam) / lam


def sg_transform(sharpness: float, order: int) -> np.ndarray:
    """f̂_l = 4π e^-λ i_l(λ) of the spherical Gaussian exp(λ(t - 1)), l = 0..order."""
    from scipy.special import spherical_in

    lam = float(sharpness)
    ls = np.arange(order + 1)
    if lam == 0.0:
        out = np.where(ls == 0, 4.0 * math.pi, 0.0)
    else:
        out = 4.0 * math.pi * np.exp(-lam) * spherical_in(ls, lam)
    return np.asarray(out, dtype=np.float64)


def sg_gram(axes: np.ndarray, sharpness: float) -> np.ndarray:
    """∫ G_i G_j dω = 4π e^-2λ sinh(d)/d, d = λ |μ_i + μ_j|, for lobes of one sharpness."""
    axes = np.asarray(axes, dtype=np.float64)
    lam = float(sharpness)
    d = lam * np.linalg.norm(axes[:, None, :] + axes[None, :, :], axis=-1)
    # sinh(d)/d e^{-2λ} without overflow: (e^{d-2λ} - e^{-d-2λ}) / (2d); 1 at d = 0
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(d > 1e-8, (np.exp(d - 2 * lam) - np.exp(-d - 2 * lam)) / (2 * d),
                         np.exp(-2 * lam) * (1.0 + d * d / 6.0))
    return 4.0 * math.pi * ratio
