"""Fuzz worker: loads files with a registered reader, one request per line, in its own process.

Run by :class:`fuzz_runner.FuzzRunner`, never by hand. Protocol: the runner writes
``{"case": NAME, "path": PATH}`` lines on stdin; the worker answers one JSON line per
request on the file descriptor that was its stdout (native code's own prints go to the
stderr log, which is also how allocation failures inside decoders are seen). Address space
is capped (``SHREF_FUZZ_WORKER_MEMORY`` bytes above what the imports use, default 2 GiB) so
a decoder that tries to allocate an absurd image fails here, and is reported, instead of
exhausting the machine.
"""

from __future__ import annotations

import json
import os
import resource
import sys
from pathlib import Path

#: Messages that mean a decoder tried to allocate far more than the capped header allows.
ALLOCATION_FAILURES = ("bad_alloc", "MemoryError", "Unable to allocate", "out of memory")


def _vm_size() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    return 0


def main() -> int:
    log = open(sys.argv[1], "w+b", buffering=0)  # noqa: SIM115  (lives as long as the process)
    reply = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(log.fileno(), 1)
    os.dup2(log.fileno(), 2)
    sys.stdout = sys.stderr = open(log.fileno(), "w", buffering=1, closefd=False)  # noqa: SIM115

    import mitsuba  # noqa: F401  (load the native decoders before the memory cap)
    import OpenEXR  # noqa: F401
    from fuzz_cases import CASES, SELFTEST_CASES, classify

    budget = int(os.environ.get("SHREF_FUZZ_WORKER_MEMORY", str(2 << 30)))
    cap = _vm_size() + budget
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))
    reply.write(json.dumps({"ready": True}) + "\n")
    for line in sys.stdin:
        request = json.loads(line)
        case = CASES.get(request["case"]) or SELFTEST_CASES[request["case"]]
        result = classify(case.read, Path(request["path"]))
        log.seek(0)
        err = log.read().decode(errors="replace")
        log.seek(0)
        log.truncate()
        text = err + result.get("detail", "")
        if result["outcome"] != "bug" and any(m in text for m in ALLOCATION_FAILURES):
            result = {"outcome": "bug",
                      "detail": "a decoder failed to allocate (its header was not capped): "
                                + result.get("detail", "")}
        result["stderr"] = err[-2000:]
        reply.write(json.dumps(result) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
