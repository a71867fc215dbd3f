"""Real orthonormal spherical harmonics of any order.

Convention (shref's own, identical to ``drjit.sh_eval`` where that exists, orders 0..9):

* real basis, orthonormal on the unit sphere: ∫ Y_lm Y_l'm' dΩ = δ;
* index ``k = l (l + 1) + m``, ``m = -l..l``;
* Condon–Shortley phase included: Y_1,-1 = -0.4886 y, Y_1,1 = -0.4886 x;
* polar axis +z *of the vector the basis is evaluated at*; which world vector that is, is
  the coefficients' frame (see :mod:`shref.sh.coefficients`);
* Y_l0 = p_l0(z), Y_lm = √2 p_lm(z) cos(mφ), Y_l,-m = √2 p_lm(z) sin(mφ) for m > 0, where
  p_lm are the fully normalised associated Legendre functions with the (-1)^m phase.

Cos/sin of mφ times sin^m θ are taken as Re/Im of (x + i y)^m, which needs no division by
sin θ and stays accurate at the poles. The p_lm use the standard stable three-term
recurrence in l.

References
----------
.. [1] P.-P. Sloan, "Stupid Spherical Harmonics (SH) Tricks", GDC 2008, appendix
       (recurrences for real SH).
.. [2] NIST DLMF §14.10 (recurrences of associated Legendre functions).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "coefficient_count",
    "order_from_count",
    "sh_index",
    "band_of",
    "legendre_table",
    "legendre_scaled",
    "real_sh",
    "real_sh_drjit",
]


def coefficient_count(order: int) -> int:
    """Number of coefficients (order + 1)² of an SH expansion of ``order``."""
    return (order + 1) ** 2


def order_from_count(count: int) -> int:
    """Inverse of :func:`coefficient_count`; ``ValueError`` if ``count`` is not a square."""
    order = math.isqrt(count) - 1
    if count <= 0 or (order + 1) ** 2 != count:
        raise ValueError(f"{count} coefficients is not (order+1)² for any order >= 0")
    return order


def sh_index(l: int, m: int) -> int:
    """Index ``l (l + 1) + m`` of coefficient (l, m)."""
    return l * (l + 1) + m


def band_of(order: int) -> np.ndarray:
    """Band l of each of the (order+1)² coefficients."""
    return np.repeat(np.arange(order + 1), 2 * np.arange(order + 1) + 1)


def _recurrence_constants(order: int):
    """a_lm, b_lm of p_lm = a_lm (z p_l-1,m - b_lm p_l-2,m), for l >= m + 2."""
    a = np.zeros((order + 1, order + 1))
    b = np.zeros((order + 1, order + 1))
    for m in range(order + 1):
        for l in range(m + 2, order + 1):
            a[l, m] = math.sqrt((4 * l * l - 1) / (l * l - m * m))
            b[l, m] = math.sqrt(((l - 1) ** 2 - m * m) / (4 * (l - 1) ** 2 - 1))
    return a, b


def legendre_scaled(z: np.ndarray, order: int) -> np.ndarray:
    """q_lm(z) = p_lm(z) / sin^m θ for 0 <= m <= l <= order; shape z.shape + (L+1, L+1).

    ``out[..., l, m]`` holds q_lm; entries with m > l are zero. Multiplying by
    sin^m θ gives the normalised associated Legendre function p_lm (CS phase included).
    """
    z = np.asarray(z, dtype=np.float64)
    out = np.zeros(z.shape + (order + 1, order + 1))
    a, b = _recurrence_constants(order)
    diag = 1.0 / math.sqrt(4.0 * math.pi)
    for m in range(order + 1):
        if m > 0:
            diag *= -math.sqrt((2 * m + 1) / (2 * m))
        out[..., m, m] = diag
        if m + 1 <= order:
            out[..., m + 1, m] = math.sqrt(2 * m + 3) * z * diag
        for l in range(m + 2, order + 1):
            out[..., l, m] = a[l, m] * (z * out[..., l - 1, m] - b[l, m] * out[..., l - 2, m])
    return out


def legendre_table(theta: np.ndarray, order: int) -> np.ndarray:
    """p_lm(cos θ) (normalised, CS phase) for m >= 0; shape theta.shape + (L+1, L+1)."""
    theta = np.asarray(theta, dtype=np.float64)
    q = legendre_scaled(np.cos(theta), order)
    s = np.sin(theta)[..., None] ** np.arange(order + 1)
    return q * s[..., None, :]


def real_sh(directions: np.ndarray, order: int) -> np.ndarray:
    """Evaluate all (order+1)² real SH at unit vectors; float64 array (..., (L+1)²).

    This is the numpy reference of the basis; :func:`real_sh_drjit` is the same function
    traced into Dr.Jit kernels.

    Parameters
    ----------
    directions
        Array (..., 3) of unit vectors (x, y, z); z is the polar axis.
    order
        Highest band L >= 0.
    """
    if order < 0:
        raise ValueError(f"SH order must be >= 0, got {order}")
    d = np.asarray(directions, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    q = legendre_scaled(z, order)
    out = np.empty(d.shape[:-1] + (coefficient_count(order),))
    c = np.ones_like(x)  # Re (x + iy)^m
    s = np.zeros_like(x)  # Im (x + iy)^m
    sqrt2 = math.sqrt(2.0)
    for m in range(order + 1):
        if m > 0:
            c, s = c * x - s * y, c * y + s * x
        for l in range(m, order + 1):
            if m == 0:
                out[..., sh_index(l, 0)] = q[..., l, 0]
            else:
                out[..., sh_index(l, m)] = sqrt2 * q[..., l, m] * c
                out[..., sh_index(l, -m)] = sqrt2 * q[..., l, m] * s
    return out


def real_sh_drjit(x, y, z, order: int) -> list:
    """Trace the real SH basis into Dr.Jit arrays: a list of (order+1)² arrays.

    ``x, y, z`` are Dr.Jit float arrays of one backend and precision; the result has the
    same type. The recurrence constants are Python floats and become kernel literals, which
    is fine: they depend on ``order`` only, so a kernel is compiled once per order.
    """
    if order < 0:
        raise ValueError(f"SH order must be >= 0, got {order}")
    # Python floats, not numpy scalars: numpy's operators would pull the Dr.Jit arrays
    # to the host (one kernel launch per operation) instead of tracing them.
    a, b = (t.tolist() for t in _recurrence_constants(order))
    out: list = [None] * coefficient_count(order)
    sqrt2 = math.sqrt(2.0)
    diag = 1.0 / math.sqrt(4.0 * math.pi)
    c = x * 0.0 + 1.0
    s = x * 0.0
    for m in range(order + 1):
        if m > 0:
            diag *= -math.sqrt((2 * m + 1) / (2 * m))
            c, s = c * x - s * y, c * y + s * x
        q_prev2 = None
        q_prev = z * 0.0 + diag
        for l in range(m, order + 1):
            if l == m:
                q = q_prev
            elif l == m + 1:
                q = math.sqrt(2 * m + 3) * z * diag
            else:
                q = a[l][m] * (z * q_prev - b[l][m] * q_prev2)
            if l > m:
                q_prev2, q_prev = q_prev, q
            if m == 0:
                out[sh_index(l, 0)] = q
            else:
                out[sh_index(l, m)] = sqrt2 * q * c
                out[sh_index(l, -m)] = sqrt2 * q * s
    return out
