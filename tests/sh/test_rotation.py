"""Exact band rotation: consistency with evaluating the basis at rotated directions."""

from __future__ import annotations

import numpy as np
import pytest

from shref.sh.basis import real_sh
from shref.sh.rotation import change_frame, rotation_blocks


def _random_orthogonal(seed: int, proper: bool) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    if (np.linalg.det(q) > 0) != proper:
        q[:, 0] *= -1
    return q


@pytest.mark.parametrize("proper", [True, False])
@pytest.mark.parametrize("order", [1, 4, 17])
def test_rotation_blocks_reproduce_rotated_basis(order, proper):
    q = _random_orthogonal(order, proper)
    d = np.random.default_rng(5).normal(size=(64, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    lhs = real_sh(d @ q.T, order)  # Y(Q d)
    rhs = real_sh(d, order) @ rotation_blocks(q, order).T  # D Y(d)
    # Exact quadrature: float64 rounding grows mildly with the order.
    np.testing.assert_allclose(lhs, rhs, atol=1e-11)


def test_change_frame_moves_the_function():
    q = _random_orthogonal(3, True)
    c = np.random.default_rng(0).normal(size=(25, 3))
    d = np.random.default_rng(1).normal(size=(30, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    f_in_frame = real_sh(d @ q.T, 4) @ c
    f_world = real_sh(d, 4) @ change_frame(c, q)
    # exact band rotation at order 4: float64 rounding of 25-term sums of O(1) values
    np.testing.assert_allclose(f_world, f_in_frame, atol=1e-12)


def test_rejects_non_orthogonal():
    with pytest.raises(ValueError, match="orthogonal"):
        rotation_blocks(np.diag([1.0, 2.0, 1.0]), 2)
