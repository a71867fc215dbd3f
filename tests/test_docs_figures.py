"""The figures in README.md and docs/ are what the committed runs give (tools/fill_docs.py).

The first test is the gate: it fails when a generated block differs from what
``reports/bench/bench.json``, ``reports/sphere-sunsky/metrics.json`` and the other
committed sources give, or when a marker is malformed. The others prove the checker can
fail: on a copy of the sources, a changed figure makes its blocks stale and a broken
marker is refused.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "tools" / "fill_docs.py"
#: everything the script reads, relative to the root
SOURCES = ["README.md", "docs", "reports/bench/bench.json",
           "reports/sphere-sunsky/metrics.json", "reports/sphere-sunsky/index.html",
           "tests/hardening/corpus", "shref/limits.py", "reports/bench-sweep/bench.json",
           "reports/sweep-task-cost", "reports/sweep-client-cost",
           "reports/bench-estimators/bench.json"]


def _run(root: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "--root", str(root), *args],
                          capture_output=True, text=True, timeout=60, check=False)


def test_committed_docs_match_the_committed_runs():
    proc = _run(REPO, "--check")
    assert proc.returncode == 0, proc.stderr + "\nrun `make docs` and commit the result"


@pytest.fixture
def tree(tmp_path) -> Path:
    """A copy of every source of the script (no docs outside README.md and docs/)."""
    for rel in SOURCES:
        src, dst = REPO / rel, tmp_path / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst)
        else:
            shutil.copy2(src, dst)
    assert _run(tmp_path, "--check").returncode == 0
    return tmp_path


def _docs(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): p.read_text(encoding="utf-8")
            for p in [root / "README.md", *sorted((root / "docs").glob("*.md"))]}


def _edit_json(path: Path, edit) -> None:
    doc = json.loads(path.read_text(encoding="utf-8"))
    edit(doc)
    path.write_text(json.dumps(doc), encoding="utf-8")


def _stale(proc: subprocess.CompletedProcess) -> set[str]:
    return {line.rsplit("figures:", 1)[1] for line in proc.stderr.splitlines()
            if line.startswith("  ") and "figures:" in line}


def test_a_changed_bench_figure_makes_the_bench_blocks_stale(tree):
    def slower(doc):
        doc["cases"]["latlong_exact"]["rows"][0]["shref_ms"]["median"] *= 2.0

    before = _docs(tree)
    _edit_json(tree / "reports/bench/bench.json", slower)
    proc = _run(tree, "--check")
    assert proc.returncode == 1
    assert _stale(proc) == {"bench-readme", "bench-full"}
    assert _docs(tree) == before  # --check writes nothing
    assert _run(tree).returncode == 0  # rewrite ...
    assert _docs(tree) != before
    assert _run(tree, "--check").returncode == 0  # ... and it is now up to date


def test_a_changed_report_figure_makes_the_report_blocks_stale(tree):
    def worse(doc):
        doc["per_order"]["2"]["unshadowed"]["noise_corrected"]["relative_rmse"] = 0.5

    _edit_json(tree / "reports/sphere-sunsky/metrics.json", worse)
    proc = _run(tree, "--check")
    assert proc.returncode == 1
    assert _stale(proc) == {"report-findings"}  # only that table quotes order 2


def test_a_removed_corpus_input_makes_its_count_stale(tree):
    victim = next(p for p in sorted((tree / "tests/hardening/corpus").iterdir())
                  if "--" in p.name)
    victim.unlink()
    proc = _run(tree, "--check")
    assert proc.returncode == 1 and _stale(proc) == {"hardening-corpus"}


def test_a_changed_limit_makes_the_limits_table_stale(tree):
    path = tree / "shref/limits.py"
    text = path.read_text(encoding="utf-8")
    assert text.count('"SHREF_MAX_SPP", 2**16') == 1
    path.write_text(text.replace('"SHREF_MAX_SPP", 2**16', '"SHREF_MAX_SPP", 2**17'),
                    encoding="utf-8")
    proc = _run(tree, "--check")
    assert proc.returncode == 1 and _stale(proc) == {"limits-table"}
    assert _run(tree).returncode == 0
    assert "| `spp` | `SHREF_MAX_SPP` | 2^17 |" in (tree / "docs/hardening.md").read_text()


def test_a_case_that_did_not_run_is_quoted_as_such(tree):
    def skipped(doc):
        doc["cases"]["montecarlo"] = {"status": "skipped", "reason": "a stated reason",
                                      "title": "t", "seconds": 0.0}

    _edit_json(tree / "reports/bench/bench.json", skipped)
    assert _run(tree).returncode == 0
    for rel in ("README.md", "docs/performance.md"):
        text = (tree / rel).read_text(encoding="utf-8")
        assert "`montecarlo`: skipped (a stated reason)" in text, rel
        assert "Monte Carlo (order" not in text and "Monte Carlo (10" not in text
        assert "Cube map" in text  # the cases that ran are still quoted


def test_metrics_without_the_later_fields_give_the_same_figures(tree):
    """A metrics.json from before ``settings`` and the recommendation's status: same text."""
    def old_format(doc):
        doc.pop("settings", None)
        for key in ("status", "judged_by"):
            doc["recommendation"].pop(key, None)

    _edit_json(tree / "reports/sphere-sunsky/metrics.json", old_format)
    proc = _run(tree, "--check")
    assert proc.returncode == 0, proc.stderr


_GOOD = "<!-- figures:hardening-corpus -->"
_END = "<!-- /figures:hardening-corpus -->"


@pytest.mark.parametrize("broken, message", [
    # the last block of the file: an unclosed earlier one reads as nesting (next case)
    (lambda t: t.replace("<!-- /figures:bench-memory -->\n", "", 1), "is never closed"),
    (lambda t: t.replace(_END + "\n", "", 1), "opens inside"),
    (lambda t: t.replace(_GOOD + "\n", "", 1), "closes no open block"),
    (lambda t: t.replace(_END, "<!-- /figures:limits-table -->", 1), "closes figures:"),
    (lambda t: t.replace(_GOOD, _GOOD + "\n<!-- figures:bench-full -->", 1), "opens inside"),
    (lambda t: t.replace(_GOOD, "<!-- figures:no-such-block -->", 1), "unknown figures block"),
    (lambda t: t.replace(_GOOD, "* " + _GOOD, 1), "malformed figures marker"),
    (lambda t: t.replace(_GOOD, "<!--figures:hardening-corpus-->", 1), "malformed"),
])
def test_malformed_markers_are_refused(tree, broken, message):
    path = tree / "docs" / "hardening.md"
    text = path.read_text(encoding="utf-8")
    assert _GOOD in text and _END in text
    path.write_text(broken(text), encoding="utf-8")
    before = _docs(tree)
    for args in (("--check",), ()):
        proc = _run(tree, *args)
        assert proc.returncode == 2, proc.stderr
        assert message in proc.stderr and "docs/hardening.md:" in proc.stderr
    assert _docs(tree) == before


def test_a_generator_no_document_uses_is_refused(tree):
    path = tree / "docs" / "hardening.md"
    text = path.read_text(encoding="utf-8")
    start, end = text.index("<!-- figures:limits-table -->"), text.index(
        "<!-- /figures:limits-table -->") + len("<!-- /figures:limits-table -->")
    path.write_text(text[:start] + text[end:], encoding="utf-8")
    proc = _run(tree, "--check")
    assert proc.returncode == 2 and "limits-table" in proc.stderr


def test_a_missing_source_is_refused(tree):
    (tree / "reports/bench/bench.json").unlink()
    proc = _run(tree, "--check")
    assert proc.returncode == 2 and "reports/bench/bench.json" in proc.stderr
