"""The real SH basis against Dr.Jit's sh_eval (orders 0..9) and SciPy (any order)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import sph_harm_y

from shref.sh.basis import coefficient_count, order_from_count, real_sh, real_sh_drjit
from shref.sh.rotation import sphere_quadrature


def _random_directions(n: int, seed: int) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def _scipy_real_sh(d: np.ndarray, order: int) -> np.ndarray:
    """Real SH from SciPy's complex Y_l^m (which includes the Condon–Shortley phase).

    SciPy's Y_l^m already carries (-1)^m, so Y_lm = √2 Re Y_l^m for m > 0 and
    √2 Im Y_l^|m| for m < 0 give the real basis with the CS phase kept (drjit.sh_eval's).
    """
    theta = np.arccos(np.clip(d[:, 2], -1, 1))
    phi = np.arctan2(d[:, 1], d[:, 0])
    out = np.empty((d.shape[0], coefficient_count(order)))
    for l in range(order + 1):
        for m in range(-l, l + 1):
            y = sph_harm_y(l, abs(m), theta, phi)
            if m == 0:
                v = y.real
            elif m > 0:
                v = np.sqrt(2) * y.real
            else:
                v = np.sqrt(2) * y.imag
            out[:, l * (l + 1) + m] = v
    return out


@pytest.mark.parametrize("order", [0, 1, 2, 5, 9])
def test_matches_drjit_sh_eval(order, llvm_variant):
    import drjit as dr
    from drjit.llvm import Array3f

    d = _random_directions(200, order)
    out = dr.sh_eval(Array3f(*(d.T.astype(np.float32))), order)
    # Constant terms (Y_00) come back as size-1 literals: broadcast them.
    ref = np.stack([np.broadcast_to(np.asarray(v), (len(d),)) for v in out], axis=1)
    # float32 evaluation in Dr.Jit: 2e-6 is the float32 level of these O(1) values.
    np.testing.assert_allclose(real_sh(d, order), ref, atol=2e-6)


@pytest.mark.parametrize("order", [3, 12, 32])
def test_matches_scipy_any_order(order):
    d = _random_directions(300, 10 + order)
    # Both in float64; the normalised recurrence loses ~1e-13 by band 32.
    np.testing.assert_allclose(real_sh(d, order), _scipy_real_sh(d, order), atol=1e-11)


def test_poles_have_only_zonal_terms():
    d = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    y = real_sh(d, 16)
    zonal = [l * (l + 1) for l in range(17)]
    off = np.delete(y, zonal, axis=1)
    assert np.abs(off).max() == 0.0
    # Y_l0(±z) = ±^l sqrt((2l+1)/4π) exactly (closed form of P_l(±1)).
    l = np.arange(17)
    # 1e-13: ~100 float64 operations of the recurrence to band 16 (1.1e-16 each), 10x margin
    np.testing.assert_allclose(y[0, zonal], np.sqrt((2 * l + 1) / (4 * np.pi)), rtol=1e-13)
    np.testing.assert_allclose(y[1, zonal], (-1.0) ** l * np.sqrt((2 * l + 1) / (4 * np.pi)),
                               rtol=1e-13)


@pytest.mark.parametrize("order", [4, 40])
def test_orthonormal(order):
    d, w = sphere_quadrature(2 * order)
    y = real_sh(d, order)
    gram = (y * w[:, None]).T @ y
    # Exact product rule: deviation from identity is accumulated float64 rounding.
    np.testing.assert_allclose(gram, np.eye(coefficient_count(order)), atol=1e-12)


def test_drjit_recurrence_beyond_sh_eval(llvm_variant):
    """real_sh_drjit goes past order 9 (where dr.sh_eval stops) and matches numpy."""
    from drjit.llvm import Float64

    d = _random_directions(100, 3)
    order = 20
    out = real_sh_drjit(*(Float64(c) for c in d.T), order)
    got = np.stack([np.asarray(v) for v in out], axis=1)
    # both float64, same recurrence to band 20 on O(1) values: rounding ~1e-14, 1e-12 margin
    np.testing.assert_allclose(got, real_sh(d, order), atol=1e-12)


def test_order_from_count():
    assert order_from_count(9) == 2
    with pytest.raises(ValueError, match="not \\(order\\+1\\)"):
        order_from_count(10)
