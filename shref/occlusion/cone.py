"""``cone``: SH lighting through a visibility cone about the bent normal.

Visibility is modelled as a cone (spherical cap) of half-angle α about the bent normal b,
with α from the ambient occlusion: the cosine-weighted solid angle of a cap about the
normal is (1/π) ∫_cap cos dω = sin²α, so sin²α = AO (α = 90°: the open hemisphere). The
light is then integrated against the clamped cosine restricted to the cap, taken about
the cone's axis:

    E/π ≈ Σ_lm (k_l(cos α)/π) L_lm Y_lm(b),   k_l(c) = 2π ∫_c^1 t P_l(t) dt

(Funk–Hecke: the kernel is zonal about b). k_l(0) = Â_l, the clamped-cosine factors of
plain SH irradiance, so an open hemisphere (AO = 1, b = n) is plain SH; k_0(c)/π = sin²α
= AO, so constant light gives AO exactly. For quadratic SH: k_0 = π (1 - c²),
k_1 = (2π/3)(1 - c³), k_2 = π (3/4 (1 - c⁴) - 1/2 (1 - c²)).

Roughton et al., "Hemispherical Lighting Insights" (2024), treat cone and hemisphere
occlusion of quadratic SH; their text could not be consulted for this implementation, so
the cap kernel above is derived here from the definitions (the construction of
Klehm et al. 2011 for SH) and checked against direct quadrature of the cap integral
(``tests/occlusion``). :func:`cap_factors` is the kernel, :func:`cap_factors_numeric`
its slow numerical reference.

The image is plain image + coverage · (cone(b, AO) - cone(n̂, 1)) (n̂ the pixel's mean
normal), so the plain footprint filtering is kept and a pixel with nothing blocked gets
the plain prediction exactly. Needs radiance SH coefficients.

References
----------
.. [1] O. Klehm, T. Ritschel, E. Eisemann and H.-P. Seidel, "Bent Normals and Cones in
       Screen-space", VMV 2011.
.. [2] R. Ramamoorthi and P. Hanrahan, "An Efficient Representation for Irradiance
       Environment Maps", SIGGRAPH 2001 (the clamped-cosine factors Â_l).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..sh.basis import band_of, real_sh
from ..sh.rotation import change_frame
from .base import Treatment, with_correction

__all__ = ["CONE", "cap_factors", "cap_factors_numeric", "cone_exitant"]


@lru_cache(maxsize=32)
def _antiderivatives(order: int) -> tuple[np.polynomial.Polynomial, ...]:
    from numpy.polynomial import Legendre, Polynomial

    t = Polynomial([0.0, 1.0])
    return tuple((t * Legendre.basis(l).convert(kind=Polynomial)).integ()
                 for l in range(order + 1))


def cap_factors(cos_alpha: np.ndarray, order: int) -> np.ndarray:
    """k_l(c) = 2π ∫_c^1 t P_l(t) dt for l = 0..order: (..., order+1) (exact polynomials)."""
    c = np.asarray(cos_alpha, dtype=np.float64)
    return np.stack([2.0 * math.pi * (p(1.0) - p(c)) for p in _antiderivatives(order)], -1)


def cap_factors_numeric(cos_alpha: float, order: int, *, nodes: int = 64) -> np.ndarray:
    """Slow reference of :func:`cap_factors`: Gauss–Legendre quadrature on [c, 1] of
    t P_l(t) with P_l from scipy's Legendre (independent of numpy.polynomial)."""
    from scipy.special import eval_legendre

    x, w = np.polynomial.legendre.leggauss(nodes)
    t = 0.5 * (1.0 - cos_alpha) * x + 0.5 * (1.0 + cos_alpha)
    scale = 0.5 * (1.0 - cos_alpha)
    return np.array([2.0 * math.pi * scale * np.sum(w * t * eval_legendre(l, t))
                     for l in range(order + 1)])


def cone_exitant(sh, axes: np.ndarray, ao: np.ndarray) -> np.ndarray:
    """E/π (N, 3) of radiance coefficients ``sh`` through cones about unit ``axes`` (N, 3)
    with apertures sin²α = ``ao`` (N,) (module docstring)."""
    order = sh.order
    c = change_frame(np.asarray(sh.coefficients, np.float64), sh.world_to_basis)
    cos_alpha = np.sqrt(np.clip(1.0 - np.asarray(ao, np.float64), 0.0, 1.0))
    k = cap_factors(cos_alpha, order)[:, band_of(order)] / math.pi  # (N, K)
    return (real_sh(axes, order) * k) @ c


def _apply(data, run: int, prediction) -> np.ndarray:
    sh = prediction.sh
    ao = data.ambient_occlusion(run)
    bent, mean = data.bent_normal(run), data.mean_normal(run)
    return with_correction(data, run, prediction.image,
                           lambda sel: cone_exitant(sh, bent[sel], ao[sel]),
                           lambda sel: cone_exitant(sh, mean[sel], np.ones(int(sel.sum()))))


CONE = Treatment(name="cone", label="cone occlusion",
                 summary="SH through a visibility cone about the bent normal (aperture from AO)",
                 needs_sh=True, transfer=None, vertex_floats=lambda order: 4, apply=_apply)
