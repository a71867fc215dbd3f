"""Cost model: the peak memory and the run time of a command, estimated before any work.

Every command describes what it was asked for as a :class:`Workload` (the sizes its cost
depends on: map texels, render pixels, samples per pixel, SH orders, Monte Carlo samples;
:mod:`shref.cli._budget` builds it from the arguments and the map headers, before any map
is decoded) and calls :func:`check`: a workload whose estimated peak resident memory is
above :func:`shref.limits.limit` ``("memory_bytes")`` (``SHREF_MAX_MEMORY``, default
8 GiB) is refused with one line naming the largest term, the estimate and the limit; a long
one (:func:`is_long`) prints its estimated time and memory on stderr first.

The model is a sum of terms, each measured on the shared 2-core machine (peak RSS from
``/usr/bin/time -v``, wall times; docs/hardening.md, "Memory and time estimates", has the
measurements and how far the model is from each):

memory
    a command's fixed floor (interpreter, Mitsuba, Dr.Jit; the report's plotting; 150 MiB
    per worker process of a local sweep, each holding one measurement at a time), plus per
    texel of the map: 24 bytes when it is only decoded and projected, 91 bytes when it is
    rendered (shref's float32 copy, the bitmap handed to Mitsuba, and Mitsuba's ``envmap``
    emitter, which converts it, pads it by a column, uploads it as a tensor and builds a
    luminance image and its sampling warp: 5.5x the map at its peak); per (row x SH
    coefficient) of the quadrature's θ tables 105 bytes; per film value (pixels x channels,
    20 + (L+1)² channels with the basis moments) 6 float32 copies; per basis channel 0.25
    MiB of LLVM compilation of the integrator; per SH coefficient of a Monte Carlo
    projection 4 MiB (its batches of samples); per (ray x coefficient) of ``shref
    transfer``'s batches of 2^21 rays 5 bytes.
time
    a fixed start (20 s more for a sweep's Dask cluster, 6 s for transfer's tracing of a
    built-in mesh) and 4-7 s per measurement for its fits, metrics, images and pages,
    0.2 µs per decoded texel, the quadrature (1.6 µs per row x coefficient
    and 9 ns per texel x order), the integrator's compilation (45 µs x channels², which
    dominates beyond order 16: about 10 minutes at order 60), 0.3 µs + 3 ns x channels
    per camera sample, and 2 µs x (L+1)²/9 per Monte Carlo sample.

Estimates are meant to be within a factor of 1.5 of the measured peak memory (measured:
0.82-1.24 on 29 runs of every command but bench) and of 3 of the time on this machine
(measured: 0.62-1.81; a faster or busier machine shifts the time, not the memory).
"""

from __future__ import annotations

import dataclasses
import sys

from . import limits
from .errors import ShrefInputError

__all__ = ["Workload", "Estimate", "estimate", "check", "is_long", "LONG_RUN_SECONDS",
           "LONG_ORDER", "FLOOR_MIB", "FIXED_CHANNELS"]

_MIB = 2**20

#: a command's fixed peak (MiB) with a tiny map: interpreter, numpy, Mitsuba, Dr.Jit
#: (measured: project 100-113, render 110-160, report 230-270 with plotting)
FLOOR_MIB = {"project": 100, "fit": 110, "export": 100, "import": 100, "diagnose": 110,
             "render": 110, "transfer": 130, "report": 180, "recommend": 180, "gate": 180,
             "sweep": 250, "bench": 200}
#: per worker process of a local Dask cluster (Python, Dask, Mitsuba, Dr.Jit): the summed
#: RSS of a sweep's process tree, 563 MiB with 1 worker and 813 MiB with 2
_WORKER_MIB = 150
_DECODE_BYTES = 24        # per decoded texel (float32 RGB twice: decode, checks)
_RENDER_BYTES = 91        # per rendered lat-long texel (shref + bitmap + Mitsuba envmap)
_TABLE_BYTES = 105        # per (row x SH coefficient) of the quadrature's theta tables
_FILM_COPIES = 6          # float32 copies of the film (Mitsuba film, develop, numpy, runs)
#: film channels besides the (L+1)² basis moments: R, G, B, A and the 16 fixed AOVs of the
#: reference integrator (len(shref.reference.integrator.channel_layout(-1)), tested)
FIXED_CHANNELS = 20
_COMPILE_BYTES = _MIB // 4  # per basis channel: LLVM compilation of the integrator
_MC_BYTES = 4 * _MIB      # per SH coefficient of a Monte Carlo projection (its batches)
_RAY_BYTES = 5            # per (traced ray x SH coefficient) of a per-vertex batch

_START_S = 2.5            # interpreter, imports, first kernels
#: per measurement: fits, the normal pass, metrics (and a report's images and pages)
_MEASURE_S = {"report": 7.0, "recommend": 7.0, "gate": 7.0, "sweep": 4.0}
#: fixed extra start: the sweep's Dask cluster (its time is not divided by the workers:
#: on 2 shared cores 2 workers measured 40 s against 33 s for 1 on 2 maps); transfer's
#: mesh load and tracing of the built-in meshes (its time grows with a mesh's vertices,
#: unknown before loading)
_EXTRA_START_S = {"sweep": 20.0, "transfer": 6.0}
_DECODE_S = 0.2e-6        # per decoded texel
_TABLE_S = 1.6e-6         # per (row x coefficient)
_FOURIER_S = 9e-9         # per (texel x order) of the row Fourier sums
_COMPILE_S = 4.5e-5       # x channels^2: LLVM compilation of the integrator
_SAMPLE_S = 0.3e-6        # per camera sample
_CHANNEL_S = 3e-9         # per camera sample and film channel
_MC_S = 2e-6              # per Monte Carlo sample at order 2 (9 coefficients)

#: estimated seconds from which a run announces itself on stderr
LONG_RUN_SECONDS = 60.0
#: SH orders above this announce themselves whatever the estimate (issue 21: orders > 16)
LONG_ORDER = 16
#: Monte Carlo sample counts from which a run announces itself
LONG_SAMPLES = 2**26


@dataclasses.dataclass(frozen=True)
class Workload:
    """What a command will do, in the sizes its cost depends on (all >= 0; -1: none).

    ``map_texels``: texels decoded from the largest map (all faces); ``rendered_texels``
    and ``rendered_rows``: the lat-long Mitsuba renders for it (a cube's or probe's
    resample); ``project_order``: the quadrature's order; ``render_pixels``, ``spp``
    (per render), ``renders`` (2: the reference's two seeds, 4 with the GI reference) and
    ``basis_order`` (SH basis moments per pixel; for ``transfer`` the order of the
    per-vertex transfer vectors, summed over batches of ``ray_batch`` rays);
    ``mc_samples`` at ``mc_order``;
    ``runs``: measurements (maps x scenes), ``parallel`` of them at a time on this machine
    (a local sweep's workers: each holds one run's memory),
    ``worker_processes`` the local cluster's worker processes (each its own floor);
    ``map``: the largest map's name, for the message.
    """

    command: str
    map: str | None = None
    map_texels: int = 0
    rendered_texels: int = 0
    rendered_rows: int = 0
    project_order: int = -1
    render_pixels: int = 0
    spp: int = 0
    renders: int = 0
    basis_order: int = -1
    mc_samples: int = 0
    mc_order: int = -1
    ray_batch: int = 0
    runs: int = 1
    parallel: int = 1
    worker_processes: int = 0


@dataclasses.dataclass(frozen=True)
class Estimate:
    """Peak bytes and seconds of a :class:`Workload`, with the memory terms by name."""

    bytes: int
    seconds: float
    terms: dict[str, int]

    def largest(self) -> tuple[str, int]:
        """(description, bytes) of the largest memory term that comes from the request
        (the command's own floor only when there is no other)."""
        asked = list(self.terms.items())[1:] or list(self.terms.items())
        return max(asked, key=lambda kv: kv[1])


def _channels(w: Workload) -> int:
    return FIXED_CHANNELS + (w.basis_order + 1) ** 2 if w.renders else 0


def estimate(w: Workload) -> Estimate:
    """The estimated peak resident memory and wall time of ``w`` (module docstring)."""
    terms: dict[str, int] = {f"shref {w.command} itself": FLOOR_MIB.get(w.command, 250) * _MIB}
    # a file is named at the head of the message (the error's path); a built-in here
    name = f"the map {w.map}" if w.map and w.map.startswith("builtin:") else "the map"
    coefficients = (w.project_order + 1) ** 2
    seconds = (_START_S + _EXTRA_START_S.get(w.command, 0.0) + _DECODE_S * w.map_texels
               + w.runs * _MEASURE_S.get(w.command, 0.0))
    if w.renders and w.rendered_texels:
        terms[f"{name}, rendered by Mitsuba ({w.rendered_texels:,} texels)"] = \
            _RENDER_BYTES * w.rendered_texels
    elif w.map_texels:
        terms[f"{name} ({w.map_texels:,} texels)"] = _DECODE_BYTES * w.map_texels
    if w.project_order >= 0 and w.rendered_rows:
        terms[f"the order-{w.project_order} projection's tables ({w.rendered_rows:,} rows x "
              f"{coefficients:,} coefficients)"] = _TABLE_BYTES * w.rendered_rows * coefficients
        seconds += (_TABLE_S * w.rendered_rows * coefficients
                    + _FOURIER_S * w.rendered_texels * (w.project_order + 1))
    basis = (w.basis_order + 1) ** 2 if w.basis_order >= 0 else 0
    channels = _channels(w) or basis
    if basis:
        terms[f"compiling the SH order-{w.basis_order} kernels ({basis:,} basis channels)"] = \
            _COMPILE_BYTES * basis
        seconds += _COMPILE_S * channels**2
    if w.renders:
        terms[f"the render film ({w.render_pixels:,} pixels x {channels:,} channels)"] = \
            _FILM_COPIES * 4 * w.render_pixels * channels
        seconds += w.runs * w.renders * w.render_pixels * w.spp * (
            _SAMPLE_S + _CHANNEL_S * channels)
    if w.ray_batch and basis:
        terms[f"the per-vertex ray batches ({w.ray_batch:,} rays x {basis:,} coefficients)"] = \
            _RAY_BYTES * w.ray_batch * basis
    if w.mc_samples:
        mc = max(1, (w.mc_order + 1) ** 2)
        terms[f"the Monte Carlo batches ({mc:,} coefficients)"] = _MC_BYTES * mc
        seconds += _MC_S * w.mc_samples * max(1, (w.mc_order + 1) ** 2) / 9
    seconds += (w.runs - 1) * (_DECODE_S * w.map_texels)
    if w.worker_processes:
        terms[f"{w.worker_processes} worker processes"] = \
            _WORKER_MIB * _MIB * w.worker_processes
    if w.parallel > 1:  # every worker holds one run (time: not divided, see _EXTRA_START_S)
        keys = [k for k in list(terms)[1:] if "worker processes" not in k]
        terms.update({k: terms[k] * w.parallel for k in keys})
        terms = {(f"{k}, in each of {w.parallel} workers" if k in keys else k): v
                 for k, v in terms.items()}
    return Estimate(int(sum(terms.values())), float(seconds), terms)


def is_long(w: Workload, e: Estimate) -> bool:
    """Whether ``w`` announces itself: an estimate of a minute or more, an SH order above
    :data:`LONG_ORDER`, or :data:`LONG_SAMPLES` Monte Carlo samples or more."""
    return (e.seconds >= LONG_RUN_SECONDS
            or max(w.basis_order, w.project_order, w.mc_order) > LONG_ORDER
            or w.mc_samples >= LONG_SAMPLES)


def _gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / _MIB:.0f} MiB"


def _duration(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"


def check(w: Workload, *, stream=None) -> Estimate:
    """Refuse ``w`` if its estimated peak memory is above the ``memory_bytes`` limit
    (``ShrefInputError``: the largest term, the estimate, the limit and the variable);
    print one line with its estimated time and memory on ``stream`` (stderr) when it is
    long (:func:`is_long`). Returns the estimate."""
    e = estimate(w)
    var = limits.LIMITS["memory_bytes"][0]
    cap = limits.limit("memory_bytes")
    if e.bytes > cap:
        what, size = e.largest()
        raise ShrefInputError(
            f"{w.command} would need an estimated {_gib(e.bytes)} of memory ({_gib(size)} "
            f"of it for {what}), more than shref's limit of {_gib(cap)}; raise it with the "
            f"environment variable {var} (bytes, e.g. 2**35) if you have the memory",
            w.map if w.map and not w.map.startswith("builtin:") else None)
    if is_long(w, e):
        print(f"shref: {w.command}: estimated {_duration(e.seconds)} and {_gib(e.bytes)} of "
              "memory on a 2-core machine (cost model: shref._cost, docs/hardening.md; time "
              "within a factor of 3)", file=stream or sys.stderr)
    return e
