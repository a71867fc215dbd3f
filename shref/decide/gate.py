"""Regression gates: declared accuracy checks, exit codes, JUnit, a baseline comparison.

``run(gate_file)`` measures every :class:`~shref.decide.gate_file.GateCheck` against a
reference render (from the render cache when it exists, so CI pays one render per scene,
map and coefficient set) and returns a :class:`GateOutcome` whose ``exit_code`` is 0 when
all checks pass and 1 when any fails. Bad input raises :class:`~shref.errors.ShrefInputError`
(exit 2 in the CLI) before anything is rendered.

A check passes when ``value <= threshold`` and, with a baseline, also
``value <= baseline value + baseline_margin``. Baselines are a previous gate run's results
JSON (``shref gate ... --json results.json``) matched by check name, or a report's
``metrics.json`` matched by order, reference and metric.
"""

from __future__ import annotations

import dataclasses
import json
import time
from os import PathLike
from typing import TYPE_CHECKING

from .._atomic import atomic_write_text
from ..errors import ShrefInputError, read_json_file
from .gate_file import GateCheck, read_gate_file
from .measure import METRICS, metric_value

if TYPE_CHECKING:
    from ..envmap.base import EnvMap
    from ..sh.coefficients import SHCoefficients

__all__ = ["CheckResult", "GateOutcome", "run", "measure_check", "RESULTS_FORMAT"]

RESULTS_FORMAT = "shref.gate-results/1"


@dataclasses.dataclass
class CheckResult:
    """The measured value of one check and its verdict."""

    check: GateCheck
    value: float
    passed: bool
    message: str
    baseline: float | None = None
    seconds: float = 0.0
    details: dict = dataclasses.field(default_factory=dict)

    def to_json(self) -> dict:
        """This check's entry of the results JSON (plain JSON types)."""
        c = self.check
        return {"name": c.name, "scene": c.scene, "envmap": c.envmap, "order": c.order,
                "metric": c.metric, "reference": c.reference, "window": c.window,
                "coefficients": c.coefficients, "convention": c.convention,
                "threshold": c.threshold, "baseline_margin": c.baseline_margin,
                "value": self.value, "baseline": self.baseline, "passed": self.passed,
                "message": self.message, "seconds": self.seconds, "details": self.details}


@dataclasses.dataclass
class GateOutcome:
    """All results of a gate file; ``exit_code`` 0 (all pass) or 1 (any fails)."""

    results: list[CheckResult]
    seconds: float

    @property
    def passed(self) -> bool:
        return all(r.passed for r in self.results)

    @property
    def exit_code(self) -> int:
        return 0 if self.passed else 1

    def to_json(self) -> dict:
        """The results JSON: checks, with the quantity, frame and SH convention stated."""
        from ..sh.coefficients import SHREF_CONVENTION

        return {"format": RESULTS_FORMAT,
                "quantity": "E/pi (radiance of a white Lambertian surface), linear Rec.709",
                "frame": SHREF_CONVENTION["world_frame"],
                "sh_convention": SHREF_CONVENTION,
                "passed": self.passed, "seconds": self.seconds,
                "checks": [r.to_json() for r in self.results]}


def _load_baseline(path: str | PathLike) -> dict:
    p, doc = read_json_file(path, what="baseline file")
    if not isinstance(doc, dict) or doc.get("format") not in (RESULTS_FORMAT, "shref.metrics/1"):
        raise ShrefInputError(
            f"baseline must be a gate results JSON ({RESULTS_FORMAT}) or a report's "
            "metrics.json (shref.metrics/1)", p)
    doc["_path"] = str(p)
    return doc


def _baseline_value(baseline: dict, check: GateCheck) -> float | None:
    if baseline["format"] == RESULTS_FORMAT:
        for entry in baseline.get("checks", []):
            if entry.get("name") == check.name and entry.get("metric") == check.metric:
                return float(entry["value"])
        return None
    per_order = baseline.get("orders", {}).get(str(check.order))
    if per_order is None or check.reference not in per_order:
        return None
    return metric_value(check.metric, per_order[check.reference])


#: Basis order of the reference renders gates use: checks of orders up to this share one
#: cached render per scene, map, spp and resolution (their SH images are exact sums over
#: the render's basis moments, whatever the coefficients).
GATE_BASIS_ORDER = 8


def check_coefficients(check: GateCheck, envmap: EnvMap) -> SHCoefficients:
    """The coefficients a check judges: the user's file (in its convention) or shref's."""
    from ..sh import load_coefficients, project

    if check.coefficients is None:
        return project(envmap.to_latlong(), check.order, window=check.window)
    if check.convention == "shref":
        sh = load_coefficients(check.coefficients)
    else:
        from ..export import import_coefficients

        sh = import_coefficients(check.coefficients, check.convention)
    if sh.order < check.order:
        raise ShrefInputError(
            f"coefficients are of order {sh.order}, the check asks for order {check.order}",
            check.coefficients)
    sh = sh.truncated(check.order)
    if check.window is not None:
        from ..sh.windows import apply_window

        sh = apply_window(sh, check.window)
    return sh


def measure_check(check: GateCheck, *, progress: bool = False) -> tuple[float, dict]:
    """Measure one check: its metric value and the full metric dict of its order."""
    from ..envmap import load_envmap
    from ..reference.render import render_reference
    from ..report.metrics import check_measurable, error_metrics

    envmap = load_envmap(check.envmap)
    sh = check_coefficients(check, envmap)
    render = render_reference(check.scene, envmap, None,
                              basis_order=max(GATE_BASIS_ORDER, check.order), spp=check.spp,
                              resolution=check.resolution, seed=0, cache=True,
                              progress=progress)
    check_measurable(render, source=check.envmap, references=(check.reference,))
    ref = render.unshadowed if check.reference == "unshadowed" else render.shadowed
    metrics = error_metrics(render.sh_image(sh), ref[0], ref[1], render.mask)
    return metric_value(check.metric, metrics), metrics


def run(gate_file: str | PathLike, *, baseline: str | PathLike | None = None,
        junit: str | PathLike | None = None, results_json: str | PathLike | None = None,
        progress: bool = True, measure=measure_check) -> GateOutcome:
    """Run every check of ``gate_file``; write JUnit XML and/or results JSON if asked.

    Parameters
    ----------
    gate_file
        TOML file (:mod:`shref.decide.gate_file`).
    baseline
        Optional previous results (see the module docstring).
    junit, results_json
        Optional output paths (written atomically).
    measure
        ``check -> (value, metrics)``; the default renders with Mitsuba. Tests and users
        may pass their own.
    """
    t0 = time.perf_counter()
    checks = read_gate_file(gate_file, metrics=tuple(METRICS))
    base = _load_baseline(baseline) if baseline is not None else None
    results: list[CheckResult] = []
    from tqdm import tqdm

    for check in tqdm(checks, desc="gate", unit="check", disable=not progress, leave=False):
        t = time.perf_counter()
        value, metrics = measure(check)
        ok = value <= check.threshold
        margin = check.threshold - value
        message = (f"{check.metric} = {value:.4g} {'<=' if ok else '>'} threshold "
                   f"{check.threshold:.4g} (margin {margin:+.3g})")
        bval = None
        if base is not None and check.baseline_margin is not None:
            bval = _baseline_value(base, check)
            if bval is None:
                raise ShrefInputError(
                    f"baseline has no value for check {check.name!r} ({check.metric}, order "
                    f"{check.order}, {check.reference})", base["_path"])
            limit = bval + check.baseline_margin
            ok_base = value <= limit
            message += (f"; baseline {bval:.4g} + {check.baseline_margin:.3g} = {limit:.4g}: "
                        f"{'ok' if ok_base else 'WORSE than baseline'}")
            ok = ok and ok_base
        results.append(CheckResult(check, value, ok, message, bval,
                                   time.perf_counter() - t, {"metrics": metrics}))
    outcome = GateOutcome(results, time.perf_counter() - t0)
    if junit is not None:
        from .junit import write_junit

        write_junit(junit, results, seconds=outcome.seconds)
    if results_json is not None:
        atomic_write_text(results_json, json.dumps(outcome.to_json(), indent=1) + "\n")
    return outcome
