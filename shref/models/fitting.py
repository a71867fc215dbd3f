"""Least-squares fits of zonal bases to the irradiance, exact from a few SH bands.

For basis functions B_k(n) = f(a_k·n) with a hemisphere profile f(t) = H(t) Σ c_j t^j
(ambient cubes, ambient dice), the least-squares fit to the irradiance,
min ∫ (E - Σ_k x_k B_k)² dn, solves G x = b with G_kj = ∫ B_k B_j dn and
b_k = ∫ B_k E dn = Σ_lm f̂_l Y_lm(a_k) E_lm (Funk–Hecke, :mod:`shref.models.zonal`).

Write f(t) = (p(t) + sgn(t) p(t))/2 with p = Σ c_j t^j. When every power is even,
p/2 is an even polynomial of degree deg p (bands 0, 2, ..., deg p only) and sgn(t) p(t)/2
is odd (odd bands only). The irradiance has no odd band above 1 (Â_l = 0 for odd l > 1),
so b meets bands <= deg p of E and nothing else: it is **exact** from the radiance SH to
band deg p (the condition is checked when a fit is set up). G is summed by the
Funk–Hecke series of :func:`shref.models.zonal.zonal_gram`.
"""

from __future__ import annotations

import functools

import numpy as np

from ..sh.basis import band_of
from ..sh.irradiance import cosine_lobe_coefficients
from .zonal import GRAM_BANDS, hemisphere_transform, zonal_gram, zonal_sh

__all__ = ["irradiance_least_squares", "zonal_basis_gram"]


@functools.lru_cache(maxsize=8)
def _gram(profile: tuple, axes: bytes) -> np.ndarray:
    a = np.frombuffer(axes, dtype=np.float64).reshape(-1, 3)
    out = zonal_gram(hemisphere_transform(profile, GRAM_BANDS), a)
    out.setflags(write=False)
    return out


def zonal_basis_gram(profile: tuple, axes: np.ndarray) -> np.ndarray:
    """G_kj = ∫ f(a_k·n) f(a_j·n) dn for the hemisphere profile (cached)."""
    return _gram(tuple(profile), np.ascontiguousarray(axes, dtype=np.float64).tobytes())


def irradiance_least_squares(source, profile: tuple, axes: np.ndarray, *,
                             order: int) -> np.ndarray:
    """x (K, 3) minimising ∫ (E - Σ_k x_k f(a_k·n))² dn, exact (module docstring).

    ``profile`` = ((power, coefficient), ...) with even powers of degree <= ``order``.
    """
    powers = [k for k, _ in profile]
    if any(k % 2 for k in powers) or max(powers) > order:
        raise ValueError("the exact rule needs even powers of degree <= order")
    c = source.radiance_sh(order)
    e = c * cosine_lobe_coefficients(order)[band_of(order)][:, None]
    b = zonal_sh(hemisphere_transform(tuple(profile), order), axes) @ e
    return np.linalg.solve(zonal_basis_gram(profile, axes), b)
