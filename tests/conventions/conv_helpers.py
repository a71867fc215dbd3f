"""Helpers for the convention tests: generic random coefficients and normals."""

from __future__ import annotations

import numpy as np

from shref.sh import SHCoefficients
from shref.sh.basis import band_of


def random_radiance(order: int, seed: int) -> SHCoefficients:
    """Generic radiance coefficients: no symmetry, bands of decreasing size."""
    rng = np.random.default_rng(seed)
    c = rng.normal(size=((order + 1) ** 2, 3)) / (1.0 + band_of(order))[:, None]
    c[0] += 2.0
    return SHCoefficients(c, provenance={"test": "random", "seed": seed})


def random_normals(n: int, seed: int) -> np.ndarray:
    """n unit vectors, uniform on the sphere."""
    v = np.random.default_rng(seed).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)
