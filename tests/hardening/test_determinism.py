"""Determinism: the same inputs (and seed) give bit-identical coefficients across runs,
across Dr.Jit thread counts and across processes.

The quadrature is deterministic by construction (see shref.sh.quadrature): each Dr.Jit
lane sums a fixed chunk of one row in a fixed order and the chunk partials are added by
numpy in a fixed order; no atomics (``scatter_add``) are involved. What is *not*
bit-identical: the ``numpy`` and ``drjit`` backends (different summation order; they
agree to 9e-16 of the largest coefficient at order 64, see test_scale.py), and, untested
here, CPUs whose libm/SIMD kernels differ or the CUDA backend (different ``sincos``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from shref.envmap.imageio import write_exr
from shref.envmap.latlong import LatLongEnvMap
from shref.sh.project import PROJECTION_METHODS, project

REPO = Path(__file__).resolve().parents[2]
RNG = np.random.default_rng(99)
#: rough texels (uniform noise plus a bright 2x3-texel "sun"): no symmetry to hide behind
MAP = RNG.uniform(0.0, 5.0, (64, 128, 3)).astype(np.float32)
MAP[10:12, 40:43] = 5000.0
THREADS = (1, 2, 3, 8)


@pytest.mark.filterwarnings("ignore::UserWarning")  # Monte Carlo: few samples on purpose
@pytest.mark.parametrize("method", sorted(PROJECTION_METHODS))
def test_bit_identical_across_runs_and_thread_counts(method):
    import drjit as dr

    env = LatLongEnvMap(MAP)
    saved = dr.thread_count()
    results = {}
    try:
        for n in THREADS:
            dr.set_thread_count(n)
            for run in range(2):
                sh = project(env, 12, method=method, samples=1 << 14, seed=5)
                results[(n, run)] = sh.coefficients.tobytes()
    finally:
        dr.set_thread_count(saved)
    assert len(set(results.values())) == 1, f"{method}: results differ across {list(results)}"


def test_bit_identical_json_across_processes(tmp_path):
    path = write_exr(tmp_path / "m.exr", MAP)
    outputs = []
    for k in range(2):
        out = tmp_path / f"c{k}.json"
        subprocess.run([sys.executable, "-m", "shref", "project", str(path), "--order", "10",
                        "-o", str(out)], check=True, cwd=REPO, stdout=subprocess.DEVNULL,
                       env={**os.environ, "PYTHONPATH": str(REPO)})
        outputs.append(out.read_bytes())
    assert outputs[0] == outputs[1]
