"""Runs fuzz inputs through the registered readers, detecting crashes and hangs.

Native cases go to a long-lived worker subprocess (``fuzz_worker.py``): a reply is an
outcome; no reply within ``timeout`` seconds is a hang (the worker is killed); end of
file is a crash (the signal is reported). In both cases the worker is restarted and the
input is saved under ``failures_dir`` with a note, so it can be added to
``tests/hardening/corpus/``. Pure-Python cases run in-process.

Outcomes: ``ok``, ``input_error`` (a ShrefInputError naming the file) are accepted;
``bug`` (any other exception, a ShrefInputError not naming the file, a decoder allocation
failure), ``crash`` and ``hang`` are failures.
"""

from __future__ import annotations

import collections
import hashlib
import json
import os
import select
import subprocess
import sys
import tempfile
from pathlib import Path

from fuzz_cases import CASES, SELFTEST_CASES, ReaderCase, classify

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
ACCEPTED = ("ok", "input_error")

#: Texel cap inside the worker: any header the fuzzers write stays far below it unless it
#: is hostile, and a capped decode allocates at most 2**22 * 12 bytes = 48 MiB.
WORKER_MAX_TEXELS = 2**22
#: Render-pixel cap inside the worker: user scenes keep their own film size, and a fuzzed
#: film up to 128 x 128 renders at 1 spp in well under a second.
WORKER_MAX_RENDER_PIXELS = 2**14


class FuzzRunner:
    """Feed inputs to readers; count executions and outcomes; keep failing inputs."""

    def __init__(self, *, timeout: float = 20.0, failures_dir: str | os.PathLike | None = None):
        self.timeout = timeout
        self.failures_dir = Path(failures_dir or os.environ.get(
            "SHREF_FUZZ_FAILURES", Path(tempfile.gettempdir()) / "shref-fuzz-failures"))
        self._tmp = tempfile.TemporaryDirectory(prefix="shref-fuzz-")
        self.workdir = Path(self._tmp.name)
        self.counts: collections.Counter = collections.Counter()
        self.failures: list[dict] = []
        self._proc: subprocess.Popen | None = None

    # -- worker -------------------------------------------------------------------------
    def _start(self) -> None:
        env = {**os.environ, "SHREF_MAX_TEXELS": str(WORKER_MAX_TEXELS),
               "SHREF_MAX_RENDER_PIXELS": str(WORKER_MAX_RENDER_PIXELS),
               "PYTHONPATH": os.pathsep.join([str(REPO), str(HERE),
                                              os.environ.get("PYTHONPATH", "")])}
        self._log = self.workdir / "worker-stderr.log"
        self._proc = subprocess.Popen(
            [sys.executable, str(HERE / "fuzz_worker.py"), str(self._log)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env, cwd=self.workdir)
        self.counts["worker_starts"] += 1
        if self._read_line(120.0) is None:
            raise RuntimeError(f"fuzz worker did not start: {self._stderr_tail()}")

    def _read_line(self, timeout: float) -> str | None:
        ready, _, _ = select.select([self._proc.stdout], [], [], timeout)
        if not ready:
            return None
        line = self._proc.stdout.readline()
        return line.decode() if line else ""

    def _stderr_tail(self) -> str:
        try:
            return self._log.read_text(errors="replace")[-2000:]
        except OSError:
            return ""

    def _stop(self) -> None:
        if self._proc is not None:
            self._proc.kill()
            self._proc.wait()
            self._proc = None

    def close(self) -> None:
        """Stop the worker and remove the scratch directory."""
        if self._proc is not None:
            self._proc.stdin.close()
            try:
                self._proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
            self._stop()
        self._tmp.cleanup()

    def _run_native(self, case: ReaderCase, path: Path) -> dict:
        if self._proc is None or self._proc.poll() is not None:
            self._start()
        self._proc.stdin.write((json.dumps({"case": case.name, "path": str(path)}) + "\n")
                               .encode())
        self._proc.stdin.flush()
        line = self._read_line(self.timeout)
        if line:
            return json.loads(line)
        if line is None:
            self._stop()
            return {"outcome": "hang", "detail": f"no answer within {self.timeout} s"}
        code = self._proc.wait()
        self._proc = None
        what = f"signal {-code}" if code < 0 else f"exit status {code}"
        return {"outcome": "crash", "detail": f"worker died ({what}): {self._stderr_tail()}"}

    # -- public -------------------------------------------------------------------------
    def run(self, case: ReaderCase | str, data: bytes) -> dict:
        """Load ``data`` as a file of ``case``; return the outcome dict (see module doc)."""
        if isinstance(case, str):
            case = CASES.get(case) or SELFTEST_CASES[case]
        path = self.workdir / f"input{case.suffix}"
        path.write_bytes(data)
        result = self._run_native(case, path) if case.native else classify(case.read, path)
        self.counts["executions"] += 1
        self.counts[f"{case.name}:{result['outcome']}"] += 1
        if result["outcome"] not in ACCEPTED:
            result["saved"] = str(self.save_failure(case, data, result))
        return result

    def save_failure(self, case: ReaderCase, data: bytes, result: dict) -> Path:
        """Keep a failing input (and a note of the outcome) for the corpus."""
        self.failures_dir.mkdir(parents=True, exist_ok=True)
        name = f"{case.name}--{hashlib.sha256(data).hexdigest()[:12]}{case.suffix}"
        target = self.failures_dir / name
        target.write_bytes(data)
        target.with_suffix(target.suffix + ".txt").write_text(
            f"{result['outcome']}: {result.get('detail', '')}\n")
        self.failures.append({"case": case.name, "outcome": result["outcome"],
                              "saved": str(target)})
        return target

    def stats(self) -> dict:
        """Executions and outcome counts so far."""
        return {**self.counts, "failures": len(self.failures)}
