"""Determinism: the same inputs (and seed) give bit-identical coefficients across runs,
across Dr.Jit thread counts and across processes.

The quadrature is deterministic by construction (see shref.sh.quadrature_latlong): each Dr.Jit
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
from shref.sh.projection import PROJECTION_METHODS, project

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


#: metrics.json keys that record when and how long, not what was measured
_CLOCK_KEYS = ("created", "timing", "render_seconds", "run_seconds", "elapsed_s", "sampling_s",
               "round_s", "warm_s_per_spp")


def _without_clocks(doc):
    if isinstance(doc, dict):
        return {k: _without_clocks(v) for k, v in doc.items() if k not in _CLOCK_KEYS}
    if isinstance(doc, list):
        return [_without_clocks(v) for v in doc]
    return doc


def _report_numbers(out: Path) -> dict:
    import json

    return _without_clocks(json.loads((out / "metrics.json").read_text()))


@pytest.mark.slow
def test_report_metrics_bit_identical(tmp_path):
    """Two ``shref report --no-cache`` processes, same inputs and seed: every number of
    metrics.json is bit-identical (JSON floats are written with repr, so equal text means
    equal float64), and so are the reference renders' EXR channels."""
    import json

    # the two processes run side by side: equal numbers also under the other's load
    outs = [tmp_path / f"r{run}" for run in range(2)]
    procs = [subprocess.Popen([sys.executable, "-m", "shref", "report", "occlusion", "--envmap",
                               "builtin:sun_sky", "--orders", "0-3", "--spp", "4",
                               "--resolution", "24x16", "--seed", "7", "--no-cache",
                               "--no-progress", "-o", str(out)],
                              env={**os.environ, "PYTHONPATH": str(REPO),
                                   "SHREF_CACHE_DIR": str(tmp_path / "cache")},
                              stdout=subprocess.DEVNULL)
             for out in outs]
    assert [p.wait(timeout=600) for p in procs] == [0, 0]
    a, b = (_report_numbers(o) for o in outs)
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert a["per_order"], "no per-order metrics to compare"
    exrs = sorted(p.relative_to(outs[0]) for p in outs[0].rglob("*.exr"))
    assert exrs
    for rel in exrs:
        assert (outs[0] / rel).read_bytes() == (outs[1] / rel).read_bytes(), rel

