"""Regression gates: declared accuracy checks, exit codes, JUnit, a baseline comparison.

``run(gate_file)`` measures every :class:`~shref.decide.gate_file.GateCheck` against a
reference render (from the render cache when it exists, so CI pays one render per scene,
map and coefficient set) and returns a :class:`GateOutcome` whose ``exit_code`` is 0 when
all checks pass and 1 when any fails. Bad input raises :class:`~shref.errors.ShrefInputError`
(exit 2 in the CLI) before anything is rendered.

A check passes when ``value <= threshold`` and, with a baseline, also
``value <= baseline value + baseline_margin``. Baselines are a previous gate run's results
JSON (``shref gate ... --json results.json``) matched by check name, or a report's
``metrics.json`` matched by order (or model spec), reference and metric.

A check of a lighting model (``model = "zh3"``) fits it to the map (or reads a third
party's bake from ``coefficients``, a model file) and images it over the same render as
the orders (:func:`shref.measure.run.model_images`).

A library check (``sweep = "DIR"``, or ``envmap`` naming a folder; see
:mod:`shref.decide.gate_file`) is judged map by map (:func:`judge_library`): a map
offends when its value exceeds the threshold (or its baseline value from a previous
results JSON plus ``baseline_margin``), or when it has no value (its sweep task failed,
the prediction was not measured, the map could not be read); the check passes when no
map offends, or, with ``max_fraction``, when at most that share of the maps does. Its
``value`` is the worst map's value; ``details`` lists every map's value and the
offending maps, worst first, and the message names them.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from os import PathLike
from typing import TYPE_CHECKING

from .._atomic import atomic_write_text
from ..envmap.rendered import RenderedMap
from ..errors import ShrefInputError
from ..io import read_json_file
from ..measure.catalogue import PredictionName, parse_prediction, settings_fields, sh_key
from ..measure.names import metric_value
from ..measure.run import (
    add_treatments,
    measure,
    model_images,
    model_prediction,
    sh_prediction,
)
from ..measure.settings import RunSettings
from .gate_file import GateCheck, read_gate_file

if TYPE_CHECKING:
    from ..sh.coefficients import SHCoefficients

__all__ = ["CheckResult", "GateOutcome", "run", "measure_check", "diagnose_bake",
           "RESULTS_FORMAT", "judge_library", "library_values_of"]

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
                "model": c.model, "prediction": None if c.is_library and c.prediction is None
                else check_prediction(c).key if (c.order is not None or c.model is not None
                                                  or c.prediction is not None) else None,
                "metric": c.metric, "reference": c.reference,
                "judged_reference": ((self.details.get("metrics") or {}).get("measured") or {})
                .get("reference", c.reference) if isinstance(self.details.get("metrics"), dict)
                else c.reference,
                "window": c.window,
                "occlusion": c.occlusion,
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
    _check_baseline_shape(doc, p)  # before any check runs, not after its render
    doc["_path"] = str(p)
    return doc


def _check_baseline_shape(doc: dict, path) -> None:
    """ShrefInputError naming the first malformed part of a baseline (values: numbers,
    not NaN, or null; +inf is what a library check with missing maps records; checks: a
    list of objects with a string name and metric)."""
    def number(v) -> bool:
        return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)
                             and not math.isnan(v))

    if doc["format"] != RESULTS_FORMAT:
        for key in ("per_order", "per_model", "treatments"):
            if key in doc and not isinstance(doc[key], dict):
                raise ShrefInputError(f"baseline {key!r} must be an object", path)
        return
    checks = doc.get("checks")
    if not isinstance(checks, list):
        raise ShrefInputError("baseline 'checks' must be a list of check results", path)
    for i, entry in enumerate(checks):
        if not isinstance(entry, dict):
            raise ShrefInputError(f"baseline checks[{i}] must be an object", path)
        for key in ("name", "metric"):
            if not isinstance(entry.get(key), str):
                raise ShrefInputError(f"baseline checks[{i}] has no string {key!r}", path)
        if "value" not in entry or not number(entry["value"]):
            raise ShrefInputError(f"baseline checks[{i}] ({entry['name']!r}) needs a 'value': "
                                  "a number (not NaN) or null", path)
        details = entry.get("details")
        if details is not None and not isinstance(details, dict):
            raise ShrefInputError(f"baseline checks[{i}] 'details' must be an object", path)
        per_map = (details or {}).get("per_map")
        if per_map is not None and not (isinstance(per_map, dict)
                                        and all(number(v) for v in per_map.values())):
            raise ShrefInputError(f"baseline checks[{i}] 'per_map' must map maps to numbers "
                                  "or null", path)


def _baseline_value(baseline: dict, check: GateCheck,
                    reference: str | None = None) -> float | None:
    """The baseline's value for ``check`` against ``reference`` (the check's judged
    reference; default the check's own, which may be ``auto`` only for gate results)."""
    reference = reference or check.reference
    if reference == "auto" and baseline["format"] != RESULTS_FORMAT:  # a report's choice
        reference = (baseline.get("answer") or baseline.get("recommendation") or {}).get(
            "reference", "unshadowed")
    if baseline["format"] == RESULTS_FORMAT:
        for entry in baseline.get("checks", []):
            if entry.get("name") == check.name and entry.get("metric") == check.metric:
                return None if entry["value"] is None else float(entry["value"])
        return None
    listed = baseline.get("predictions")
    if isinstance(listed, list):  # every prediction of the report by its one name
        key = check_prediction(check).key
        entry = next((e.get("metrics") for e in listed
                      if isinstance(e, dict) and e.get("key") == key), None)
    elif check.model is not None:  # a metrics.json of an earlier shref
        per_model = baseline.get("per_model")
        entry = per_model.get(check.model) if isinstance(per_model, dict) else None
        entry = entry.get("metrics") if isinstance(entry, dict) else None
    else:
        per_order = baseline.get("per_order")
        if check.occlusion != "none":  # a report's treated orders
            per_order = (baseline.get("treatments") or {}).get(check.occlusion)
        entry = per_order.get(str(check.order)) if isinstance(per_order, dict) else None
    if not isinstance(entry, dict) or reference not in entry:
        return None
    try:
        return metric_value(check.metric, entry[reference])
    except (KeyError, TypeError, ValueError):  # a metrics.json of another shape
        raise ShrefInputError(f"baseline entry for {_what(check)} "
                              f"({reference}) lacks the values of metric "
                              f"{check.metric!r}", baseline["_path"]) from None


#: Basis order of the reference renders gates use: checks of orders up to this share one
#: cached render per scene, map, spp and resolution (their SH images are exact sums over
#: the render's basis moments, whatever the coefficients).
GATE_BASIS_ORDER = 8


def _what(check: GateCheck) -> str:
    if check.prediction is not None:
        return f"prediction {check.prediction}"
    return f"order {check.order}" if check.model is None else f"model {check.model}"


def check_prediction(check: GateCheck) -> PredictionName:
    """The prediction a check judges, by its one name (:mod:`shref.measure.catalogue`):
    the check's ``prediction``, or its order (and window) or model, with its occlusion
    treatment."""
    if check.prediction is not None:
        return parse_prediction(check.prediction)
    base = check.model if check.model is not None else sh_key(check.order, check.window)
    return parse_prediction(base + ("" if check.occlusion == "none" else f"|{check.occlusion}"))


def check_settings(check: GateCheck) -> RunSettings:
    """The :class:`~shref.measure.RunSettings` of a check: its reference render, and for a
    check of shref's own prediction the fields that make :func:`~shref.measure.measure`
    measure exactly it (:func:`~shref.measure.catalogue.settings_fields`)."""
    name = check_prediction(check)
    fields = settings_fields(name)
    if check.coefficients is not None:  # a bake: the window is applied to the file's SH
        fields["window"] = None
    top = fields["orders"][-1]
    return RunSettings(scene=check.scene, envmap=check.envmap, spp=check.spp,
                       resolution=check.resolution, reference=check.reference,
                       metric=check.metric, basis_order=max(GATE_BASIS_ORDER, top), **fields)


def check_model(check: GateCheck, m):
    """The lighting model a check judges: the bake in ``coefficients`` (a model file of
    the check's model) or the model fitted to the map Mitsuba renders."""
    from ..models import FitSource, fit, load_model, parse_model

    wanted = parse_model(check.model)
    if check.coefficients is None:
        return fit(FitSource.of(m.rendered, projection=m.projection), check.model)
    model = load_model(check.coefficients)
    if model.spec != wanted.spec:
        raise ShrefInputError(f"the file holds lighting model {model.spec!r}, the check asks "
                              f"for {wanted.spec!r}", check.coefficients)
    return model


def check_coefficients(check: GateCheck, rendered: RenderedMap,
                       projection: SHCoefficients | None = None) -> SHCoefficients:
    """The coefficients a check judges: the user's file (in its convention) or shref's
    projection of the map Mitsuba renders, truncated to the check's order and windowed."""
    from ..sh import load_coefficients, project
    from ..sh.windows import apply_window

    if check.coefficients is None:
        sh = projection if projection is not None else project(rendered, check.order)
    elif check.convention == "shref":
        sh = load_coefficients(check.coefficients)
    else:
        from ..export import import_coefficients

        sh = import_coefficients(check.coefficients, check.convention)
    if sh.order < check.order:
        raise ShrefInputError(
            f"coefficients are of order {sh.order}, the check asks for order {check.order}",
            check.coefficients)
    return apply_window(sh.truncated(check.order), check.window)


def diagnose_bake(check: GateCheck, rendered: RenderedMap, projection: SHCoefficients) -> str:
    """``shref diagnose`` of a check's coefficients file against the map, in words relative
    to the check's convention (engine quirks such as texel clamps included)."""
    from ..export.raw import diagnose_file

    return diagnose_file(check.coefficients, check.convention, rendered,
                         reference=projection).message


def _judged_prediction(check: GateCheck, m):
    """The prediction ``check`` judges in measurement ``m``: shref's own (measured by
    :func:`~shref.measure.measure`) or the check's bake, added to ``m`` here."""
    if check.coefficients is None:  # shref's own prediction, measured as a report does
        prediction = m.predictions.get(check_prediction(check).key)
        if prediction is None:
            raise ShrefInputError(f"check {check.name!r}: occlusion {check.occlusion!r} does "
                                  f"not apply to {check_prediction(check).base!r} (cone and "
                                  "PRT need radiance SH)", check.envmap)
        return prediction
    # someone's bake: SH coefficients in a convention, or a lighting model file
    if check.model is not None:
        model = check_model(check, m)
        image = model_images(m.render, {"check": model})["check"]
        prediction = m.add(dataclasses.replace(model_prediction(model, image),
                                               key="check", label=check.name))
    else:
        sh = check_coefficients(check, m.rendered, m.projection)
        prediction = m.add(sh_prediction(m.render, sh, key="check", label=check.name))
    if check.occlusion != "none":  # the check judges the treated bake
        treated = add_treatments(m, [check.occlusion], predictions=[prediction])
        if not treated:
            raise ShrefInputError(f"check {check.name!r}: occlusion {check.occlusion!r} "
                                  "needs radiance SH coefficients (import the bake as "
                                  "radiance) or, for ao and bent-normal, a lighting "
                                  "model", check.coefficients)
        prediction = treated[0]
    return prediction


def open_check(check: GateCheck, m, prediction) -> list[dict]:
    """The check's verdict as an open decision of ``spp = "auto"`` (a one-item list) while
    its threshold lies inside the metric's confidence interval at z (more samples could
    flip it), else ``[]``. Metrics without an interval are never open (a sequential run
    on them renders a fixed count, :func:`shref.measure.run.measure`)."""
    from ..measure.decision import Candidate, spp_to_decide, straddles

    p = prediction
    c = Candidate(key=p.key, label=p.label, model=p.model, family=p.family, order=p.order,
                  window=p.window, treatment=p.treatment, floats=p.floats,
                  vertex_floats=p.vertex_floats, metrics=m.metrics[p.key][m.decision_reference])
    if not straddles(c, check.metric, check.threshold):
        return []
    spp = int(m.render.metadata["spp"])
    return [{"decision": f"{check.name}: {check.metric} <= {check.threshold:g}",
             "spp": spp_to_decide(c, check.threshold, spp)}]


def measure_check(check: GateCheck, *, progress: bool = False) -> tuple[float, dict]:
    """Measure one check: its metric value and the full metric dict of its prediction.

    For a check of someone's coefficients file the dict also holds ``"diagnosis"``: what
    ``shref diagnose`` says of the file relative to the check's convention.
    """
    settings = check_settings(check)
    judged: dict = {}

    def pending(m) -> list[dict]:  # the check's verdict, open while noise could flip it
        judged["m"], judged["prediction"] = m, _judged_prediction(check, m)
        return open_check(check, m, judged["prediction"])

    m = measure(settings, progress=progress, predict=check.coefficients is None,
                decisions=pending)
    prediction = judged["prediction"] if judged.get("m") is m else _judged_prediction(check, m)
    ref = m.decision_reference  # "auto" resolved as shref report resolves it
    metrics = {**m.metrics[prediction.key][ref], "measured": measured_context(m)}
    if check.coefficients is not None and check.model is None:  # SH coefficients only
        metrics["diagnosis"] = diagnose_bake(check, m.rendered, m.projection)
    return metric_value(check.metric, metrics), metrics


def measured_context(m) -> dict:
    """What a check's value depends on besides the prediction: the reference judged
    (``auto`` resolved), the map's content hash, the scene and the render settings. A
    baseline must agree on all of it (:func:`check_baseline_context`)."""
    s = m.settings
    return {"reference": m.decision_reference, "map_sha256": m.rendered.content_hash,
            "scene": s.scene, "spp": s.spp, "resolution": list(m.render.resolution),
            "seed": s.seed, "sampling": m.sampling}


def _baseline_context(baseline: dict, check: GateCheck) -> dict | None:
    """The measured context a baseline recorded for ``check``, or None when it has none
    (results of an older shref)."""
    if baseline["format"] == RESULTS_FORMAT:
        for entry in baseline.get("checks", []):
            if entry.get("name") == check.name and entry.get("metric") == check.metric:
                ctx = (entry.get("details") or {}).get("metrics", {})
                return ctx.get("measured") if isinstance(ctx, dict) else None
        return None
    settings, env = baseline.get("settings"), baseline.get("envmap")
    answer = baseline.get("answer") or {}
    if not isinstance(settings, dict) or not isinstance(env, dict):
        return None
    return {"reference": answer.get("reference"), "map_sha256": env.get("content_sha256"),
            "scene": settings.get("scene"), "spp": settings.get("spp"),
            "resolution": baseline.get("resolution"), "seed": settings.get("seed")}


def check_baseline_context(baseline: dict, check: GateCheck, measured: dict | None) -> None:
    """``ShrefInputError`` (exit 2) naming what differs when the baseline was measured on
    another map, scene, reference or render settings than this check (a comparison of
    their values would mean nothing)."""
    if not isinstance(measured, dict):
        return
    theirs = _baseline_context(baseline, check)
    if theirs is None:
        raise ShrefInputError(
            f"baseline does not record the map, scene and settings of check {check.name!r} "
            "(made by an older shref?): re-create it with this version", baseline["_path"])
    differ = [f"{k}: baseline {theirs.get(k)!r}, check {measured[k]!r}"
              for k in ("map_sha256", "scene", "reference", "spp", "resolution", "seed")
              if theirs.get(k) is not None and theirs.get(k) != measured[k]]
    missing = [k for k in ("map_sha256", "scene") if theirs.get(k) is None]
    if differ or missing:
        what = "; ".join(differ + [f"{k}: not recorded by the baseline" for k in missing])
        raise ShrefInputError(f"baseline is not comparable with check {check.name!r} ({what})",
                              baseline["_path"])


def library_values_of(check: GateCheck, *, progress: bool = False):
    """Per map the value of a library check: read from its sweep database, or measured for
    every map of its folder (:class:`~shref.sweep.library.LibraryValues`)."""
    from ..envmap.library import expand_maps
    from ..sweep.library import LibraryValues, library_values
    from ..sweep.maps import display_names

    if check.library == "sweep":
        prediction = check.prediction
        if prediction is None and check.model is not None:  # a model's key is its spec
            prediction = check.model + ("" if check.occlusion == "none"
                                        else f"|{check.occlusion}")
        return library_values(
            check.sweep, scene=check.scene, metric=check.metric, reference=check.reference,
            order=check.order, window=check.window, treatment=check.occlusion,
            prediction=prediction, spp=check.spp if "spp" in check.given else None,
            resolution=check.resolution if "resolution" in check.given else None)
    from tqdm import tqdm

    maps = expand_maps([check.envmap])
    values, missing = {}, {}
    for spec in tqdm(maps, desc=check.name, unit="map", disable=not progress, leave=False):
        try:
            values[spec] = measure_check(dataclasses.replace(check, envmap=spec, library=None))[0]
        except ShrefInputError as exc:
            missing[spec] = exc.problem
    settings = check_settings(dataclasses.replace(check, envmap=maps[0])).to_json()
    settings.pop("envmap")
    return LibraryValues(values=values, missing=missing, names=display_names(maps),
                         settings_key="", settings=settings)


def _baseline_per_map(baseline: dict, check: GateCheck) -> dict[str, float]:
    if baseline["format"] != RESULTS_FORMAT:
        raise ShrefInputError(f"the baseline of library check {check.name!r} must be a gate "
                              f"results JSON ({RESULTS_FORMAT}) with per-map values",
                              baseline["_path"])
    for entry in baseline.get("checks", []):
        per_map = (entry.get("details") or {}).get("per_map")
        if entry.get("name") == check.name and isinstance(per_map, dict):
            return {str(k): float(v) for k, v in per_map.items() if v is not None}
    raise ShrefInputError(f"baseline has no per-map values for library check {check.name!r}",
                          baseline["_path"])


def judge_library(check: GateCheck, *, baseline: dict | None = None, progress: bool = False,
                  values=None) -> CheckResult:
    """Judge a library check map by map (module docstring). ``values`` (a
    :class:`~shref.sweep.library.LibraryValues`) replaces :func:`library_values_of`."""
    t0 = time.perf_counter()
    lv = values if values is not None else library_values_of(check, progress=progress)
    if lv.maps == 0:
        raise ShrefInputError(f"library check {check.name!r} found no maps")
    base = None
    if baseline is not None and check.baseline_margin is not None:
        base = _baseline_per_map(baseline, check)
    offending = []
    for m, v in lv.values.items():
        reasons = []
        if v > check.threshold:
            reasons.append(f"{v:.4g} > {check.threshold:.4g}")
        if base is not None and m in base and v > base[m] + check.baseline_margin:
            reasons.append(f"{v:.4g} > baseline {base[m]:.4g} + {check.baseline_margin:.3g}")
        if reasons:
            offending.append({"map": m, "name": lv.names.get(m, m), "value": v,
                              "reason": "; ".join(reasons)})
    for m, why in lv.missing.items():
        offending.append({"map": m, "name": lv.names.get(m, m), "value": None, "reason": why})
    offending.sort(key=lambda o: (o["value"] is not None, -(o["value"] or 0.0), o["name"]))
    n = lv.maps
    fraction = len(offending) / n
    allowed = 0.0 if check.max_fraction is None else check.max_fraction
    passed = not offending if check.max_fraction is None else fraction <= allowed
    worst = max(lv.values.values()) if len(lv.values) == n else float("inf")
    message = (f"{check.metric} <= {check.threshold:.4g} on {n - len(offending)} of {n} maps"
               f"; {len(offending)} offending ({100 * fraction:.3g} % "
               f"{'<=' if passed else '>'} allowed {100 * allowed:.3g} %)")
    incomplete, deleted = getattr(lv, "incomplete", None), getattr(lv, "deleted", ())
    if incomplete:  # a sweep killed after 4 of 12 tasks is not "4 of 4 maps"
        passed = False
        message = f"{incomplete}; {message}"
    if deleted:
        message += f" ({len(deleted)} map(s) deleted since the sweep not judged)"
    if offending:
        named = ", ".join(f"{o['name']} ({o['reason']})" for o in offending[:10])
        message += ": " + named + (f" and {len(offending) - 10} more" if len(offending) > 10
                                   else "")
    details = {"library": check.library, "maps": n, "offending": offending,
               "fraction_offending": fraction, "max_fraction": check.max_fraction,
               "per_map": {m: lv.values.get(m) for m in [*lv.values, *lv.missing]},
               "settings_key": lv.settings_key, "incomplete": incomplete,
               "deleted": list(deleted)}
    return CheckResult(check, worst, passed, message, None, time.perf_counter() - t0, details)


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
    checks = read_gate_file(gate_file)
    base = _load_baseline(baseline) if baseline is not None else None
    results: list[CheckResult] = []
    from tqdm import tqdm

    for check in tqdm(checks, desc="gate", unit="check", disable=not progress, leave=False):
        if check.is_library:
            results.append(judge_library(check, baseline=base, progress=progress))
            continue
        t = time.perf_counter()
        value, metrics = measure(check)
        ok = value <= check.threshold
        margin = check.threshold - value
        message = (f"{check.metric} = {value:.4g} {'<=' if ok else '>'} threshold "
                   f"{check.threshold:.4g} (margin {margin:+.3g})")
        judged = (metrics.get("measured") or {}).get("reference") \
            if isinstance(metrics, dict) else None
        if judged:
            message += f" against the {judged} reference"
        if not ok and isinstance(metrics, dict) and metrics.get("diagnosis"):
            message += f"; shref diagnose ({check.convention}): {metrics['diagnosis']}"
        bval = None
        if base is not None and check.baseline_margin is not None:
            check_baseline_context(base, check, metrics.get("measured")
                                   if isinstance(metrics, dict) else None)
            bval = _baseline_value(base, check, metrics.get("measured", {}).get("reference")
                                   if isinstance(metrics, dict) else None)
            if bval is None:
                raise ShrefInputError(
                    f"baseline has no value for check {check.name!r} ({check.metric}, "
                    f"{_what(check)}, {check.reference})", base["_path"])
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
