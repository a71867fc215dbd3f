#!/usr/bin/env python3
"""Mutation check: break one core constant or rule at a time and show which tests fail.

Every mutation below is a deliberate defect of the kind shref exists to catch in other
people's code (a flipped Condon–Shortley phase, the textbook pixel-centred row rule, a
clamped-cosine constant 2 % off, ...). For each, the script copies ``shref/`` and
``tests/`` into a temporary directory, applies the edit, and runs the tests named for it
with that copy first on ``PYTHONPATH``. A mutation is *killed* when at least one test
fails; *survived* is a hole in the suite. ``Â_3 × 1.02`` is listed on purpose: Â_3 = 0,
so the "mutation" changes nothing and must survive (an equivalent mutant).

    python tools/mutate.py                 # every mutation, its own tests (~10 min)
    python tools/mutate.py a2 z-score      # some of them
    python tools/mutate.py --all-tests cs-phase   # the whole suite for one mutation
    python tools/mutate.py --list

The unmutated copy is run first on the union of the selected tests: they must pass, or
the results would mean nothing. Exit code 0 when every mutation but the equivalent ones
is killed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


@dataclasses.dataclass(frozen=True)
class Mutation:
    name: str
    description: str
    path: str  # relative to the repository
    old: str
    new: str
    tests: tuple[str, ...]
    count: int = 1  # occurrences of ``old`` the edit replaces (all of them)
    equivalent: bool = False  # expected to survive: the edit changes nothing observable


def _a_l(band: int) -> Mutation:
    return Mutation(
        name=f"a{band}", description=f"clamped-cosine constant Â_{band} × 1.02",
        path="shref/sh/irradiance.py",
        old="            )\n    return out\n",
        new=f"            )\n    if order >= {band}:\n        out[{band}] *= 1.02  # MUTATION\n"
            "    return out\n",
        tests=("tests/reference/test_closure.py", "tests/sh/test_irradiance.py",
               "tests/decide/test_self_gate.py"),
        equivalent=band == 3)


MUTATIONS = [
    Mutation(
        name="cs-phase", description="Condon–Shortley phase flipped (numpy and Dr.Jit basis)",
        path="shref/sh/basis.py",
        old="diag *= -math.sqrt((2 * m + 1) / (2 * m))",
        new="diag *= math.sqrt((2 * m + 1) / (2 * m))  # MUTATION", count=2,
        tests=("tests/sh/test_basis.py", "tests/conventions/test_published.py")),
    Mutation(
        name="pixel-centred",
        description="θ weights of the textbook pixel-centred rule (rows at π(i + ½)/H)",
        path="shref/sh/quadrature_latlong.py",
        old="    n = _gauss_nodes_per_cell(height, order)\n",
        new="    theta = math.pi * (np.arange(height) + 0.5) / height  # MUTATION\n"
            "    out = legendre_table(theta, order) * (np.sin(theta) * math.pi / height)"
            "[:, None, None]\n    out.setflags(write=False)\n    return out\n"
            "    n = _gauss_nodes_per_cell(height, order)\n",
        tests=("tests/sh/test_quadrature_exact.py", "tests/decide/test_self_gate.py",
               "tests/reference/test_closure.py")),
    *[_a_l(band) for band in range(5)],
    Mutation(
        name="unequal-passes",
        description="render passes averaged as total / (passes × largest pass)",
        path="shref/reference/render.py",
        old="mean = total / sum(passes)", new="mean = total / (len(passes) * max(passes))",
        tests=("tests/reference/test_render.py",)),
    Mutation(
        name="gate-exit-0", description="shref gate always exits 0",
        path="shref/decide/gate.py",
        old="return 0 if self.passed else 1", new="return 0  # MUTATION",
        tests=("tests/decide/test_self_gate.py", "tests/decide/test_gate_file.py",
               "tests/test_regressions.py")),
    Mutation(
        name="no-noise-correction",
        description="noise correction removed: Q = mean((s - r)²) instead of mean((s-a)(s-b))",
        path="shref/measure/metrics.py",
        old="q_pixel = ((s - a) * (s - b)).sum(axis=1)",
        new="q_pixel = ((s - 0.5 * (a + b)) ** 2).sum(axis=1)  # MUTATION",
        tests=("tests/measure", "tests/report/test_metrics.py",
               "tests/decide/test_recommend.py")),
    Mutation(
        name="z-score", description="recommendation z-score 2 -> 1.5",
        path="shref/measure/metrics.py", old="Z_SCORE = 2.0", new="Z_SCORE = 1.5",
        tests=("tests/measure/test_bounds.py", "tests/decide/test_recommend.py")),
    # the one decision (shref.measure.decision, issue 19)
    Mutation(
        name="odd-orders-compete",
        description="odd SH orders >= 3 (Â_l = 0) compete like any other",
        path="shref/measure/decision.py",
        old='and order % 2 == 1 and treatment in ("none", "ao", "bent-normal"):',
        new='and order % 2 == 1 and treatment in ():  # MUTATION',
        tests=("tests/decide/test_one_decision.py",)),
    Mutation(
        name="auto-unshadowed",
        description="reference auto judges the unshadowed image on an occluded scene",
        path="shref/measure/run.py",
        old='return "shadowed" if occluded else "unshadowed"',
        new='return "unshadowed"  # MUTATION',
        tests=("tests/decide/test_one_decision.py",)),
    Mutation(
        name="tolerance-percent", description="a tolerance of 5 accepted as 500 %",
        path="shref/measure/names.py",
        old="if metric not in UNITS and value > 1:",
        new="if False:  # MUTATION",
        tests=("tests/decide/test_one_decision.py", "tests/test_cli_flags.py")),
    Mutation(
        name="spp-advice-sqrt",
        description="the spp advice scales with the half-width, not its square",
        path="shref/measure/decision.py",
        old="n = int(math.ceil(spp * (Z_SCORE * se / gap) ** 2))",
        new="n = int(math.ceil(spp * (Z_SCORE * se / gap)))  # MUTATION",
        tests=("tests/decide/test_one_decision.py",)),
    Mutation(
        name="window-always", description="a window advised although nothing rings",
        path="shref/measure/decision.py",
        old="    if low >= 0:\n        return []",
        new="    if False:  # MUTATION\n        return []",
        tests=("tests/decide/test_one_decision.py",)),
    # the cv estimator and sequential sampling (issue 20)
    Mutation(
        name="cv-kernel-weight",
        description="the control kernel's Legendre weights 2 % off its exact integral's",
        path="shref/reference/control.py",
        old="return [float(a[l] * (2 * l + 1) / (4.0 * math.pi ** 2)) for l in range(order + 1)]",
        new="return [float(1.02 * a[l] * (2 * l + 1) / (4.0 * math.pi ** 2))  # MUTATION\n"
            "            for l in range(order + 1)]",
        tests=("tests/reference/test_control.py",)),
    Mutation(
        name="cv-beta-one",
        description="the shadowed control applied where the sun is blocked (beta = 1)",
        path="shref/reference/control.py",
        old="return dr.select(up & blocked, 0.0, 1.0)",
        new="return dr.select(up & blocked, 1.0, 1.0)  # MUTATION",
        tests=("tests/reference/test_control.py",)),
    Mutation(
        name="merge-drops-between-rounds",
        description="pooled variance of merged rounds without the between-round term",
        path="shref/reference/render.py",
        old="pooled = pooled + (n / total) * (within + delta * delta)",
        new="pooled = pooled + (n / total) * within  # MUTATION",
        tests=("tests/measure/test_sequential.py",)),
    Mutation(
        name="auto-stops-at-once",
        description="--spp auto stops after the first round whatever is open",
        path="shref/measure/sequential.py",
        old='    if not pending:\n        return None, "decided"',
        new='    if True:  # MUTATION\n        return None, "decided"',
        tests=("tests/measure/test_sequential.py",)),
]


def _copy(target: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")
    for name in ("shref", "tests"):
        shutil.copytree(REPO / name, target / name, ignore=ignore, symlinks=True)
    for name in ("pyproject.toml",):
        shutil.copy2(REPO / name, target / name)


def _apply(root: Path, m: Mutation) -> None:
    path = root / m.path
    text = path.read_text(encoding="utf-8")
    found = text.count(m.old)
    if found != m.count:
        raise SystemExit(f"mutation {m.name}: expected {m.count} occurrence(s) of its text in "
                         f"{m.path}, found {found}: update tools/mutate.py")
    path.write_text(text.replace(m.old, m.new), encoding="utf-8")


def _run_tests(root: Path, tests: list[str]) -> tuple[int, list[str], float]:
    env = {**os.environ, "PYTHONPATH": str(root),
           "SHREF_SHARED_DATA": os.environ.get("SHREF_SHARED_DATA",
                                               str(REPO.parent / "shared" / "data"))}
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "-rfE", *tests], cwd=root, env=env, capture_output=True, text=True)
    failed = sorted(set(re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, flags=re.M)))
    return proc.returncode, failed, time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="mutations to run (default: all)")
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--all-tests", action="store_true", help="run the whole suite")
    args = parser.parse_args(argv)
    by_name = {m.name: m for m in MUTATIONS}
    if args.list:
        for m in MUTATIONS:
            print(f"{m.name:22s} {m.description}  [{', '.join(m.tests)}]")
        return 0
    unknown = [n for n in args.names if n not in by_name]
    if unknown:
        parser.error(f"unknown mutation(s) {unknown}; choose from {', '.join(by_name)}")
    chosen = [by_name[n] for n in args.names] if args.names else MUTATIONS
    with tempfile.TemporaryDirectory(prefix="shref-mutate-") as tmp:
        base = Path(tmp) / "base"
        _copy(base)
        union = ["tests"] if args.all_tests else sorted({t for m in chosen for t in m.tests})
        code, failed, seconds = _run_tests(base, union)
        if code != 0:
            print(f"unmutated tests fail ({failed}); fix them first", file=sys.stderr)
            return 1
        print(f"unmutated: {len(union)} test paths pass ({seconds:.0f} s)\n")
        print("| mutation | what | result | failing tests |")
        print("|---|---|---|---|")
        bad = 0
        for m in chosen:
            root = Path(tmp) / m.name
            _copy(root)
            _apply(root, m)
            code, failed, seconds = _run_tests(root, ["tests"] if args.all_tests
                                               else list(m.tests))
            killed = code != 0
            verdict = ("killed" if killed else "survived") + (" (equivalent)" if m.equivalent
                                                              else "")
            if killed == m.equivalent:
                bad += 1
            shown = ", ".join(f.replace("tests/", "") for f in failed[:4])
            more = f" (+{len(failed) - 4} more)" if len(failed) > 4 else ""
            print(f"| {m.name} | {m.description} | {verdict} | {shown}{more} |", flush=True)
            shutil.rmtree(root, ignore_errors=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
