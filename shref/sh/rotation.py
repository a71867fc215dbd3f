"""Exact action of an orthogonal 3x3 map on real SH coefficients, any order.

For an orthogonal Q (a rotation or a reflection), each band transforms by itself:
Y_l(Q d) = D_l(Q) Y_l(d). The matrix D_l is computed as the integral
D_l = ∫ Y_l(Q d) Y_l(d)ᵀ dΩ by a Gauss–Legendre (in cos θ) × uniform (in φ) product rule
with L+1 by 2L+1 nodes, exact for the product of two band-≤L functions (degree ≤ 2L), so
D_l is exact to rounding; no Euler angles, no special cases for reflections.

If f(d) = cᵀ Y(Q d) then f(d) = (D(Q)ᵀ c)ᵀ Y(d): :func:`change_frame` uses this to move
coefficients between frames.
"""

from __future__ import annotations

import functools

import numpy as np

from .basis import coefficient_count, real_sh

__all__ = ["sphere_quadrature", "rotation_blocks", "change_frame"]


@functools.lru_cache(maxsize=16)
def sphere_quadrature(degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes (N, 3) and weights (N,) integrating polynomials of ``degree`` on S² exactly."""
    n_theta = degree // 2 + 1
    n_phi = degree + 1
    z, wz = np.polynomial.legendre.leggauss(n_theta)
    phi = 2.0 * np.pi * (np.arange(n_phi) + 0.5) / n_phi
    s = np.sqrt(1.0 - z * z)
    d = np.stack(
        [np.outer(s, np.cos(phi)), np.outer(s, np.sin(phi)), np.outer(z, np.ones(n_phi))], -1
    ).reshape(-1, 3)
    w = np.outer(wz, np.full(n_phi, 2.0 * np.pi / n_phi)).ravel()
    d.setflags(write=False)
    w.setflags(write=False)
    return d, w


def rotation_blocks(q: np.ndarray, order: int) -> np.ndarray:
    """Block-diagonal matrix D(Q) of shape (K, K), K = (order+1)², with Y(Qd) = D Y(d)."""
    q = np.asarray(q, dtype=np.float64)
    if q.shape != (3, 3) or not np.allclose(q @ q.T, np.eye(3), atol=1e-9):
        raise ValueError(f"frame matrix must be orthogonal 3x3, got\n{q}")
    d, w = sphere_quadrature(2 * order)
    b = real_sh(d, order)
    bq = real_sh(d @ q.T, order)
    k = coefficient_count(order)
    out = np.zeros((k, k))
    for l in range(order + 1):
        sl = slice(l * l, (l + 1) ** 2)
        out[sl, sl] = (bq[:, sl] * w[:, None]).T @ b[:, sl]
    return out


def change_frame(coefficients: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Coefficients of f(d) = cᵀ Y(Q d) in the basis Y(d): returns D(Q)ᵀ c.

    ``coefficients`` has shape (K, C); if Q is the identity it is returned unchanged.
    """
    c = np.asarray(coefficients, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    if np.array_equal(q, np.eye(3)):
        return c.copy()
    from .basis import order_from_count

    return rotation_blocks(q, order_from_count(c.shape[0])).T @ c
