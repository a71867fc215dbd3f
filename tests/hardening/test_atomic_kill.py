"""Atomic outputs under SIGKILL: a real ``python -m shref project`` process (and a process
swapping directories with ``atomic_directory``) is killed at random moments; the target
must always hold a complete previous or complete new result, never a partial one.

Half of the file trials are aimed at the write window: the test watches the output
directory for the writer's temporary sibling and kills as soon as it appears, or a random
0..0.5 window-lengths later (observation only, no hook in shref; the window, mostly the
fsync, is measured by a first uninterrupted run). The other half kill at a uniform
random time over the whole run. ``SHREF_KILL_TRIALS`` (default 8) sets the number of
trials of each test; the figures of a long run are in docs/hardening.md.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from shref._atomic import _exchange, atomic_directory, atomic_write_bytes
from shref.errors import ShrefInputError
from shref.sh.coefficients import load_coefficients

REPO = Path(__file__).resolve().parents[2]
TRIALS = int(os.environ.get("SHREF_KILL_TRIALS", "8"))
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
#: order 128 writes a 0.5 MB JSON, the largest output `project` allows (MAX_ORDER)
NEW_ORDER = 128


def _project(out: Path, radiance: float, order: int) -> list[str]:
    return [sys.executable, "-m", "shref", "project", f"builtin:constant?radiance={radiance}",
            "--order", str(order), "-o", str(out)]


def _temps(directory: Path, name: str) -> list[Path]:
    return [directory / n for n in os.listdir(directory) if n.startswith(f".{name}.")]


def _run_and_watch(cmd, directory: Path, name: str) -> tuple[float, float, float]:
    """Run to completion; return (total, temp-file appearance, temp-file lifetime) seconds."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.DEVNULL)
    seen = gone = None
    while proc.poll() is None:
        now = time.perf_counter()
        present = bool(_temps(directory, name))
        if present and seen is None:
            seen = now
        if not present and seen is not None and gone is None:
            gone = now
    total = time.perf_counter() - t0
    assert proc.returncode == 0
    seen = seen or t0 + total
    return total, seen - t0, max((gone or t0 + total) - seen, 1e-4)


@pytest.mark.slow
def test_sigkill_during_project_keeps_output_complete(tmp_path):
    out = tmp_path / "c.json"
    ref = tmp_path / "ref"
    ref.mkdir()
    subprocess.run(_project(out, 1.0, 2), env=ENV, check=True, stdout=subprocess.DEVNULL)
    old = out.read_bytes()
    total, _, window = _run_and_watch(_project(ref / "c.json", 2.0, NEW_ORDER), ref, "c.json")
    new = (ref / "c.json").read_bytes()
    assert load_coefficients(ref / "c.json").order == NEW_ORDER

    print(f"calibration: run {total:.3f} s, write window {window * 1e3:.1f} ms")
    rng = np.random.default_rng(20261213)
    stats = {"trials": 0, "killed_while_writing": 0, "old_kept": 0, "new_complete": 0,
             "partial_temps_refused": 0, "complete_temps_left": 0, "finished_first": 0}
    trial = -1
    # keep going (aimed trials only, at most 3x) until at least one kill hit the window
    while (trial := trial + 1) < TRIALS or (not stats["killed_while_writing"]
                                            and trial < 3 * TRIALS):
        aimed = trial % 2 == 0 or trial >= TRIALS
        atomic_write_bytes(out, old)
        proc = subprocess.Popen(_project(out, 2.0, NEW_ORDER), env=ENV,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if aimed:  # at the write window
            while proc.poll() is None and not _temps(tmp_path, "c.json"):
                pass
            if trial % 4 == 2:
                time.sleep(rng.uniform(0.0, 0.5 * window))
        else:
            time.sleep(rng.uniform(0.0, 1.1 * total))
        writing = proc.poll() is None and bool(_temps(tmp_path, "c.json"))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
        else:
            stats["finished_first"] += 1
        proc.wait()
        stats["trials"] += 1
        stats["killed_while_writing"] += writing
        after = out.read_bytes()
        assert after in (old, new), f"trial {trial}: {len(after)} bytes, neither old nor new"
        stats["old_kept" if after == old else "new_complete"] += 1
        assert load_coefficients(out).order in (2, NEW_ORDER)
        for temp in _temps(tmp_path, "c.json"):  # a killed writer's hidden sibling
            if temp.read_bytes() == new:
                stats["complete_temps_left"] += 1
            else:
                with pytest.raises(ShrefInputError, match=str(temp)):
                    load_coefficients(temp)
                stats["partial_temps_refused"] += 1
            temp.unlink()
    print("kill trials (project):", stats)
    assert stats["killed_while_writing"] >= 1, f"the write window was never hit: {stats}"


_SWAPPER = """
import itertools, sys
from pathlib import Path
from shref._atomic import atomic_directory
target = Path(sys.argv[1])
for i in itertools.count(int(sys.argv[2])):
    with atomic_directory(target) as d:
        for k in range(20):
            (d / f"part{k}.txt").write_text(f"{i}\\n" * 2000)
        (d / "MANIFEST").write_text(f"{i} 20")
"""


def _generation(target: Path) -> int:
    try:
        return int((target / "MANIFEST").read_text().split()[0])
    except (FileNotFoundError, IndexError, ValueError):
        return -1


def _check_tree(target: Path) -> int:
    """The generation of a quiescent tree, after checking that it is complete and unmixed."""
    names = sorted(os.listdir(target))
    assert "MANIFEST" in names, f"incomplete tree {names}"
    i, n = (target / "MANIFEST").read_text().split()
    assert names == sorted(["MANIFEST"] + [f"part{k}.txt" for k in range(int(n))])
    for k in range(int(n)):
        assert (target / f"part{k}.txt").read_text() == f"{i}\n" * 2000
    return int(i)


@pytest.mark.slow
def test_sigkill_during_directory_swaps_keeps_a_complete_tree(tmp_path):
    target = tmp_path / "report"
    rng = np.random.default_rng(7)
    swaps = []
    for trial in range(TRIALS):
        base = trial * 10**6  # this process's generations: base, base + 1, ...
        proc = subprocess.Popen([sys.executable, "-c", _SWAPPER, str(target), str(base)],
                                env=ENV)
        try:
            while _generation(target) < base:  # one file read: safe while swaps go on
                assert proc.poll() is None, "swapper died"
            time.sleep(rng.uniform(0.0, 0.3))
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
        swaps.append(_check_tree(target) - base)
    print("kill trials (atomic_directory): swaps completed before each kill", swaps)
    assert sum(swaps) > 0  # the kills landed among swaps


def test_directory_swap_is_an_exchange_here(tmp_path):
    """On Linux/glibc the swap is renameat2(RENAME_EXCHANGE), atomic as a whole."""
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    (a / "x").write_text("a")
    (b / "x").write_text("b")
    if not _exchange(a, b):
        pytest.skip("renameat2(RENAME_EXCHANGE) unavailable: two-rename fallback in use")
    assert (a / "x").read_text() == "b" and (b / "x").read_text() == "a"


def test_directory_fallback_without_exchange(tmp_path, monkeypatch):
    import shref._atomic as atomic

    monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    target = tmp_path / "t"
    for value in ("1", "2"):
        with atomic_directory(target) as d:
            (d / "v").write_text(value)
    assert (target / "v").read_text() == "2"
    assert sorted(os.listdir(tmp_path)) == ["t"]  # no staging or old tree left


def test_failed_body_leaves_target_untouched(tmp_path):
    target = tmp_path / "t"
    with atomic_directory(target) as d:
        (d / "v").write_text("1")
    with pytest.raises(RuntimeError), atomic_directory(target) as d:
        (d / "v").write_text("2")
        raise RuntimeError("boom")
    assert (target / "v").read_text() == "1"
    assert sorted(os.listdir(tmp_path)) == ["t"]


def test_outputs_have_ordinary_permissions(tmp_path):
    """Not mkstemp's 0600: 0666 less the umask for new files, the old mode when replacing."""
    umask = os.umask(0o022)
    try:
        atomic_write_bytes(tmp_path / "f", b"1")
        assert (tmp_path / "f").stat().st_mode & 0o777 == 0o644
        os.chmod(tmp_path / "f", 0o640)
        atomic_write_bytes(tmp_path / "f", b"2")
        assert (tmp_path / "f").stat().st_mode & 0o777 == 0o640
        with atomic_directory(tmp_path / "d") as d:
            (d / "x").write_text("1")
        assert (tmp_path / "d").stat().st_mode & 0o777 == 0o755
    finally:
        os.umask(umask)
