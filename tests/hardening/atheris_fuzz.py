"""Coverage-guided fuzzing of one registered reader with atheris (libFuzzer), long runs only.

Usage (``pip install atheris``, the ``fuzz`` extra)::

    PYTHONPATH=. python tests/hardening/atheris_fuzz.py CASE WORKDIR RUNS SECONDS [libFuzzer flags]
    # e.g. hdr-latlong /tmp/ath 20000 300 -rss_limit_mb=4096

The run stops itself after RUNS inputs or SECONDS (with ``os._exit``: letting libFuzzer
call ``exit()`` makes Mitsuba's static destructors abort the process with "terminate
called without an active exception", after the fuzzing, on an empty input: a false crash).

CASE is a key of ``fuzz_cases.CASES``. WORKDIR/seeds gets the case's valid seed (and the
regression corpus files of that case) and WORKDIR/corpus the inputs libFuzzer finds
interesting. shref is instrumented for coverage (the native decoders are not, but they are
exercised through it). An input passes if it loads or raises a ShrefInputError naming the
file; anything else, including a native crash (libFuzzer's signal handler) or an RSS above
``-rss_limit_mb``, stops the run and leaves ``crash-*``/``oom-*`` files in the current
directory: add small ones to tests/hardening/corpus/.
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
os.environ.setdefault("SHREF_MAX_TEXELS", str(2**22))  # as in the worker: allocations small


def main() -> int:
    import atheris

    with atheris.instrument_imports():
        from fuzz_cases import CASES

        import shref  # noqa: F401
        from shref.errors import ShrefInputError

    if len(sys.argv) < 5 or sys.argv[1] not in CASES:
        print(__doc__)
        print("cases:", ", ".join(CASES))
        return 2
    case, work = CASES[sys.argv[1]], Path(sys.argv[2])
    seeds, corpus = work / "seeds", work / "corpus"
    seeds.mkdir(parents=True, exist_ok=True)
    corpus.mkdir(parents=True, exist_ok=True)
    values = np.random.default_rng(7).uniform(0.01, 4.0, (8, 16, 3)).astype(np.float32)
    case.write_valid(seeds / f"seed{case.suffix}", values)
    for old in (HERE / "corpus").glob(f"{case.name}--*"):
        (seeds / old.name).write_bytes(old.read_bytes())
    target = Path(tempfile.mkdtemp(prefix="shref-atheris-")) / f"input{case.suffix}"
    runs, seconds = int(sys.argv[3]), float(sys.argv[4])
    counts = {"executions": 0, "input_error": 0, "ok": 0}
    start = time.monotonic()

    def one_input(data: bytes) -> None:
        if counts["executions"] >= runs or time.monotonic() - start > seconds:
            print(f"atheris {case.name}: {counts} in {time.monotonic() - start:.0f} s, "
                  "no failure", flush=True)
            os._exit(0)
        counts["executions"] += 1
        target.write_bytes(data)
        try:
            case.read(target)
            counts["ok"] += 1
        except ShrefInputError as exc:
            if str(target) not in str(exc):
                raise AssertionError(f"ShrefInputError not naming the file: {exc}") from None
            counts["input_error"] += 1

    atheris.Setup([sys.argv[0], *sys.argv[5:], str(corpus), str(seeds)], one_input)
    atheris.Fuzz()
    return 0


if __name__ == "__main__":
    sys.exit(main())
