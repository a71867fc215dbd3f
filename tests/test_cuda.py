"""The CUDA path runs the same kernels: results match the LLVM backend.

Skipped with the reason on machines without a CUDA device (CI, the development
machines of this release); run on a GPU machine to check the CUDA path.
"""

from __future__ import annotations

import numpy as np
import pytest

import shref
from shref._backend import select_variant


@pytest.fixture
def cuda_then_llvm(cuda_variant):
    yield cuda_variant
    select_variant("llvm_ad_rgb")


def _projections(env, order):
    out = {}
    for variant in ("llvm_ad_rgb", "cuda_ad_rgb"):
        select_variant(variant)
        out[variant] = shref.project(env, order).coefficients
    return out


def test_quadrature_matches_llvm(cuda_then_llvm):
    env = shref.load_envmap("builtin:sun_sky").to_latlong()
    c = _projections(env, 8)
    # Both accumulate in float64 from the same float32 texels; only the summation order
    # of the kernel's lanes may differ: 1e-12 of the largest coefficient.
    scale = np.abs(c["llvm_ad_rgb"]).max()
    assert np.abs(c["cuda_ad_rgb"] - c["llvm_ad_rgb"]).max() <= 1e-12 * scale


def test_reference_render_runs_on_cuda(cuda_then_llvm):
    from shref.reference.render import render_reference

    env = shref.load_envmap("builtin:constant")
    r = render_reference("sphere", env, None, spp=16, resolution=(32, 32), cache=False,
                         progress=False)
    covered = r.mask >= 1.0 - 1e-4
    # A white sphere under constant radiance 1 renders 1 (E/π = L); 16 spp per pixel of
    # two seeds: per-pixel relative noise ≈ 0.25/√16, the mean over ~500 pixels ~3e-3.
    assert abs(float(r.unshadowed[:, covered].mean()) - 1.0) < 0.02
