"""Clamped-cosine convolution: closed forms and brute-force quadrature."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import eval_legendre

import shref
from shref.sh.irradiance import cosine_lobe_coefficients


def test_known_values():
    expected = [math.pi, 2 * math.pi / 3, math.pi / 4, 0, -math.pi / 24, 0, math.pi / 64, 0,
                -5 * math.pi / 640]
    # closed forms of a few float64 factors: rtol 1e-15 is ~5 ulp; atol 1e-16 for the zeros
    np.testing.assert_allclose(cosine_lobe_coefficients(8), expected, rtol=1e-15, atol=1e-16)


@pytest.mark.parametrize("l", range(0, 21))
def test_against_numerical_quadrature(l):
    """Â_l = 2π ∫_0^1 x P_l(x) dx (Funk–Hecke with the clamped cosine max(0, x))."""
    value, err = quad(lambda x: x * eval_legendre(l, x), 0.0, 1.0, epsabs=1e-14, limit=200)
    # quad's own error estimate plus float64 rounding of O(1) values.
    assert abs(cosine_lobe_coefficients(20)[l] - 2 * math.pi * value) < 1e-12 + err


def test_constant_map_gives_pi_l():
    env = shref.load_envmap("builtin:constant?radiance=0.5,1,2")
    n = np.random.default_rng(1).normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    for order in (0, 2, 7):
        sh = shref.project(env, order)
        e = shref.irradiance(sh, n)
        # E = π L exactly; float64 rounding only.
        np.testing.assert_allclose(e, np.pi * np.array([0.5, 1, 2])[None].repeat(50, 0),
                                   rtol=1e-13)


@pytest.mark.parametrize("order", [2, 3, 6])
def test_polynomial_map_closed_form(order):
    """L = a + b·ω + ωᵀCω gives E(n) = πa + (2π/3) b·n + (π/4)(tr C + nᵀCn) at order ≥ 2."""
    env = shref.load_envmap("builtin:polynomial")
    a, b, c = (np.array(env.parameters[k]) for k in "abc")
    n = np.random.default_rng(2).normal(size=(40, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    expected = (np.pi * a + (2 * np.pi / 3) * n @ b
                + (np.pi / 4) * (np.einsum("iic->c", c) + np.einsum("ni,ijc,nj->nc", n, c, n)))
    got = shref.irradiance(shref.project(env, order), n)
    # exact at order >= 2 (quadrature exact for the degree-2 map): float64 rounding of O(5)
    # values over <= 49-term sums, ~1e-14
    np.testing.assert_allclose(got, expected, atol=1e-13)


def test_polynomial_map_orders_below_two_are_wrong():
    """Orders 0 and 1 miss the quadratic part: a closed-form check that can fail."""
    env = shref.load_envmap("builtin:polynomial")
    n = np.array([[0.0, 1.0, 0.0]])
    e2 = shref.irradiance(shref.project(env, 2), n)
    e1 = shref.irradiance(shref.project(env, 1), n)
    # band 2 adds (π/4)·(quadratic part) at +y: measured π/24 = 0.131 in the worst channel;
    # 0.05 is far below that and far above rounding
    assert np.abs(e2 - e1).max() > 0.05


def test_irradiance_matches_brute_force_on_latlong():
    """E from order-16 SH vs a direct quadrature of ∫ L max(0, n·ω) dω on the same map."""
    env = shref.load_envmap("builtin:polynomial").to_latlong()
    from shref.sh.rotation import sphere_quadrature

    d, w = sphere_quadrature(400)
    radiance = env.radiance(d)
    n = np.array([[0.0, 1.0, 0.0], [0.6, 0.0, 0.8], [0.0, -1.0, 0.0]])
    brute = (np.maximum(0, n @ d.T) * w) @ radiance
    sh = shref.irradiance(shref.project(env, 16), n)
    # The map is smooth (quadratic + bilinear-interpolation residue ~1e-6): the order-16
    # truncation and the product rule's error on the cosine kink are both below 1e-4·E.
    np.testing.assert_allclose(sh, brute, rtol=1e-4)


def test_evaluation_normalises_directions():
    """The basis lives on the unit sphere: E at 3n (or at an unnormalised mean normal) is
    E at n; before the fix real_sh's polynomials were evaluated at |n| = 3 (wrong by ~9x
    in band 2)."""
    sh = shref.project(shref.load_envmap("builtin:polynomial"), 4)
    n = np.random.default_rng(7).normal(size=(20, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    # one extra division per direction: float64 rounding only, so 1e-14
    np.testing.assert_allclose(sh.irradiance(3.0 * n), sh.irradiance(n), rtol=1e-14)
    with pytest.raises(ValueError, match="non-zero"):
        sh.irradiance(np.zeros((1, 3)))
