"""Clamped-cosine convolution: from radiance SH to irradiance E(n) and to E/π.

E(n) = ∫ L(ω) max(0, n·ω) dω = Σ_lm Â_l L_lm Y_lm(n), with the closed form
(Ramamoorthi & Hanrahan 2001, eq. 8–9)

* Â_0 = π, Â_1 = 2π/3, Â_l = 0 for odd l > 1,
* Â_l = 2π (-1)^(l/2 - 1) / ((l + 2)(l - 1)) · C(l, l/2) / 2^l for even l >= 2,

giving π, 2π/3, π/4, 0, -π/24, 0, π/64, 0, -5π/640, ...

E is irradiance (W m⁻² per unit radiance, *not* divided by π); E/π is the radiance leaving
a white Lambertian surface (what a renderer's pixel shows), called ``"exitant"`` here.

References
----------
.. [1] R. Ramamoorthi and P. Hanrahan, "An Efficient Representation for Irradiance
       Environment Maps", SIGGRAPH 2001.
"""

from __future__ import annotations

import math

import numpy as np

from .basis import band_of, real_sh

__all__ = ["cosine_lobe_coefficients", "convolve_cosine", "evaluate", "QUANTITIES"]

#: What a set of coefficients reconstructs when evaluated with the basis.
QUANTITIES = ("radiance", "irradiance", "exitant")


def cosine_lobe_coefficients(order: int) -> np.ndarray:
    """Â_l for l = 0..order (the clamped-cosine kernel's zonal factors incl. 4π/(2l+1))."""
    out = np.zeros(order + 1)
    for l in range(order + 1):
        if l == 0:
            out[l] = math.pi
        elif l == 1:
            out[l] = 2.0 * math.pi / 3.0
        elif l % 2 == 0:
            sign = -1.0 if (l // 2 - 1) % 2 else 1.0
            out[l] = (
                2.0 * math.pi * sign / ((l + 2) * (l - 1)) * math.comb(l, l // 2) / 2.0**l
            )
    return out


def convolve_cosine(coefficients: np.ndarray, *, divide_by_pi: bool = False) -> np.ndarray:
    """Multiply radiance coefficients (K, C) by Â_l (or Â_l/π for E/π) per band."""
    c = np.asarray(coefficients, dtype=np.float64)
    from .basis import order_from_count

    order = order_from_count(c.shape[0])
    a = cosine_lobe_coefficients(order)[band_of(order)]
    if divide_by_pi:
        a = a / math.pi
    return c * a[:, None]


def evaluate(coefficients: np.ndarray, directions: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """Σ_k c_k Y_k(frame @ d) at directions (N, 3); returns (N, C) float64.

    The directions are normalised first (the basis is defined on the unit sphere; a
    non-unit normal would silently give wrong values); a zero or non-finite one is a
    ``ValueError``.
    """
    from .basis import order_from_count

    c = np.asarray(coefficients, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    length = np.linalg.norm(d, axis=1, keepdims=True)
    if not np.all(np.isfinite(length) & (length > 0)):
        raise ValueError("directions must be finite and non-zero (they are normalised)")
    d = d / length
    d = d @ np.asarray(frame, dtype=np.float64).T
    out = np.empty((d.shape[0], c.shape[1]))
    order = order_from_count(c.shape[0])
    chunk = max(1, 2_000_000 // c.shape[0])
    for start in range(0, d.shape[0], chunk):
        out[start : start + chunk] = real_sh(d[start : start + chunk], order) @ c
    return out
