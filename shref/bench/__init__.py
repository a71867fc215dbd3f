"""Benchmarks of shref's projections against ducc0, numpy and the memory floor.

Modules:

* :mod:`~shref.bench.harness`: :class:`BenchContext`, :class:`CaseResult`,
  :class:`BenchSkipped`, :func:`timing`, :func:`interleaved_timings` and the case
  registry :data:`BENCH_CASES` (``@register_case(name, title)``);
* :mod:`~shref.bench.cases`: one module per case (lat-long, JIT first call, memory,
  cube map, Monte Carlo, reference render, library sweep throughput, CUDA); a case
  skips only for a stated reason it cannot help (no CUDA device);
* :mod:`~shref.bench.probes`: the first-call and memory measurements, each in a fresh
  process (``python -m shref.bench probe KIND JSON``; the JIT probe gets a temporary
  ``HOME`` so that Dr.Jit's disk cache starts cold and the user's is not touched);
* :mod:`~shref.bench.machine`: :func:`machine_info`;
* :mod:`~shref.bench.run`: :func:`run_bench`, the ``shref-bench/1`` document;
* :mod:`~shref.bench.output`: :func:`write_bench_results` (``bench.json`` and
  ``bench.md``, layout in ``docs/performance.md``).

Benchmarks measure, they never assert: targets are reported as met or not.
"""

from . import cases  # noqa: F401 - registers every case in BENCH_CASES
from .harness import (
    BENCH_CASES,
    BenchContext,
    BenchSkipped,
    CaseResult,
    interleaved_timings,
    register_case,
    timing,
)
from .machine import machine_info
from .output import SCHEMA, format_markdown, write_bench_results
from .run import run_bench

__all__ = [
    "BENCH_CASES",
    "BenchContext",
    "BenchSkipped",
    "CaseResult",
    "SCHEMA",
    "register_case",
    "timing",
    "interleaved_timings",
    "machine_info",
    "run_bench",
    "format_markdown",
    "write_bench_results",
]
