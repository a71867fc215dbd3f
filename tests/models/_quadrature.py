"""Independent sphere quadratures for the model tests (not shref's own rules).

``octant_grid(n)``: Gauss–Legendre in θ on [0, π/2] and [π/2, π] (weight sin θ) times
Gauss–Legendre in φ on each quarter turn, so the planes x = 0, y = 0 and z = 0 are cell
boundaries: integrands that are trigonometric polynomials inside every octant (the
ambient cube's basis times polynomial maps: x = sin θ cos φ, ...) are integrated to
rounding. ``fine_grid(n)`` is the plain product rule (Gauss in z,
uniform in φ) for smooth integrands.
"""

from __future__ import annotations

import math

import numpy as np


def _gauss(a: float, b: float, n: int):
    from scipy.special import roots_legendre  # O(n²); numpy's leggauss is O(n³)

    x, w = roots_legendre(n)
    return a + (b - a) * (x + 1) / 2, w * (b - a) / 2


def octant_grid(n: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """(directions (N, 3), weights (N,)) summing to 4π (module docstring)."""
    thetas, wts = zip(_gauss(0.0, math.pi / 2, n), _gauss(math.pi / 2, math.pi, n),
                      strict=True)
    theta, wt = np.concatenate(thetas), np.concatenate(wts)
    phis, wps = zip(*(_gauss(q * math.pi / 2, (q + 1) * math.pi / 2, n) for q in range(4)),
                    strict=True)
    phi, wp = np.concatenate(phis), np.concatenate(wps)
    tt, pp = np.meshgrid(theta, phi, indexing="ij")
    d = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1)
    return d.reshape(-1, 3), np.outer(wt * np.sin(theta), wp).reshape(-1)


def fine_grid(n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre in z (n nodes) times 2n uniform azimuths: exact for polynomials of
    degree < 2n on the sphere, spectrally accurate for smooth integrands."""
    z, wz = _gauss(-1.0, 1.0, n)
    phi = 2 * math.pi * (np.arange(2 * n) + 0.5) / (2 * n)
    zz, pp = np.meshgrid(z, phi, indexing="ij")
    r = np.sqrt(1 - zz ** 2)
    d = np.stack([r * np.cos(pp), r * np.sin(pp), zz], -1).reshape(-1, 3)
    return d, np.outer(wz, np.full(2 * n, 2 * math.pi / (2 * n))).reshape(-1)


def random_normals(count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = rng.normal(size=(count, 3))
    return n / np.linalg.norm(n, axis=1, keepdims=True)
