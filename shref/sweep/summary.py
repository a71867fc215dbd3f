"""The library summary of a sweep database: per map the recommendation, across maps the plots.

:func:`library_summary` reads the current tasks of a database and, for every group of
tasks sharing one settings key (one scene at one spp, resolution, order range, ...),

* per map: the answer of the one decision, :func:`shref.measure.decision.decide`, over
  *every* prediction the task measured (SH orders, windows, lighting models, occlusion
  treatments), as ``shref report`` and ``shref recommend`` make it for one map (odd
  orders that add nothing excluded): the lowest cost (floats per probe + per vertex)
  whose judged metric provably meets the tolerance, with its status (``met``,
  ``not_met``, ``needs_more_samples``), its value, the value of classic SH order 2,
  and the noise floor. The metric and tolerance are each task's own settings, the
  reference its decision reference (the settings' one, ``auto`` resolved by its render),
  unless given here (a summary can ask "what about 2 %?" without measuring again: every
  metric is stored);
* maps sorted **worst first**: ``not_met``, then ``needs_more_samples``, then ``met``;
  within a status by the floats the recommendation needs (most first), then by the best
  judged value any prediction reaches (highest first);
* per prediction (model, order, window, treatment): the judged metric of every map, for
  the plots (:mod:`shref.sweep.summary_plots`): the share of the library each prediction
  handles, and the distribution of its error across the library;
* failed tasks with their errors.

:func:`write_summary` writes ``summary.html`` (self-contained: inline CSS, plots as
base64 PNG), ``summary.md`` (plots as PNG files in ``summary_files/``) and
``summary.json`` into the sweep folder, atomically; ``shref sweep --summary DIR`` runs it
at any time, also while a sweep is writing the database.
"""

from __future__ import annotations

import dataclasses
import json
from os import PathLike
from pathlib import Path

from ..errors import UnknownNameError
from ..measure.decision import DEFAULT_LADDER, Candidate, decide, ladder
from ..measure.names import JUDGED_BY, METRICS, UNITS, metric_value
from ..reference.result import REFERENCES
from .database import SweepDatabase
from .maps import display_names

__all__ = ["library_summary", "LibrarySummary", "SettingsGroup", "MapVerdict", "write_summary",
           "SUMMARY_FORMAT"]

SUMMARY_FORMAT = "shref.sweep-summary/1"
_STATUS_RANK = {"not_met": 0, "needs_more_samples": 1, "met": 2}


@dataclasses.dataclass
class MapVerdict:
    """The recommendation for one map under one settings group."""

    map: str
    name: str
    map_hash: str
    status: str
    choice: str | None
    label: str | None
    model: str | None
    order: int | None
    treatment: str | None
    floats: int | None
    reference: str
    value: float | None
    value_sh2: float | None
    best_value: float
    noise_floor: float

    def sort_key(self) -> tuple:
        return (_STATUS_RANK[self.status], -(self.floats or 0), -self.best_value, self.name)


@dataclasses.dataclass
class SettingsGroup:
    """Tasks of one settings key: their verdicts and every prediction's values."""

    settings_key: str
    scene: str
    settings: dict
    metric: str
    tolerance: float
    #: the reference most of its maps are judged against (each verdict has its own)
    reference: str
    judged_by: str
    verdicts: list[MapVerdict]
    #: prediction key -> facts (label, model, family, order, window, treatment, floats,
    #: vertex_floats, cost = floats + vertex_floats)
    predictions: dict[str, dict]
    #: prediction key -> {map: judged value}
    values: dict[str, dict[str, float]]
    failures: list[dict]
    #: the answer across the library, per tolerance of the ladder (the one decision's
    #: ladder with the group's tolerance in it): how many maps have an answer and which
    #: answers, most frequent first (``{"tolerance", "answered", "undecided", "choices"}``)
    ladder: list[dict] = dataclasses.field(default_factory=list)

    @property
    def title(self) -> str:
        s = self.settings
        res = s.get("resolution")
        res = "film" if res is None else f"{res[0]}×{res[1]}"
        spp = "spp auto" if s.get("spp") == "auto" else f"{s.get('spp')} spp"
        return (f"{self.scene} · {spp} × 2 seeds · {res} · orders "
                f"{min(s['orders'])}–{max(s['orders'])}"
                + (f" · window {s['window']}" if s.get("window") else ""))

    def handled(self) -> dict[str, float]:
        """prediction key -> share of the group's maps whose judged value meets the tolerance."""
        n = len(self.verdicts)
        return {k: sum(1 for v in vals.values() if v <= self.tolerance) / n if n else 0.0
                for k, vals in self.values.items()}


@dataclasses.dataclass
class LibrarySummary:
    """Everything the summary shows (module docstring)."""

    database: Path
    groups: list[SettingsGroup]
    failures: list[dict]
    runs: list[dict]
    tasks_done: int
    tasks_failed: int
    #: :meth:`~shref.sweep.database.SweepDatabase.results_version` read: a sweep that
    #: measured nothing keeps a summary of the same version (:func:`summary_is_current`)
    results_version: int = 0

    def to_json(self) -> dict:
        """``summary.json``: per group the verdicts, shares handled and failures."""
        return {
            "format": SUMMARY_FORMAT, "database": str(self.database),
            "tasks": {"done": self.tasks_done, "failed": self.tasks_failed},
            "results_version": self.results_version,
            "groups": [{
                "settings_key": g.settings_key, "scene": g.scene, "settings": g.settings,
                "metric": g.metric, "judged_by": g.judged_by, "tolerance": g.tolerance,
                "reference": g.reference, "maps": [dataclasses.asdict(v) for v in g.verdicts],
                "share_handled": g.handled(), "predictions": g.predictions,
                "ladder": g.ladder,
                "failures": g.failures} for g in self.groups],
            "failures": self.failures,
        }


def library_summary(location: str | PathLike, *, metric: str | None = None,
                    tolerance: float | None = None,
                    reference: str | None = None) -> LibrarySummary:
    """Read a sweep database (folder or file) and decide per map (module docstring).

    ``reference`` overrides every task's decision reference; None or ``"auto"`` keeps
    each task's own (what ``auto`` resolved to on that map's render).
    """
    if reference == "auto":
        reference = None
    if reference is not None and reference not in REFERENCES:
        raise UnknownNameError("reference", reference, [*REFERENCES, "auto"])
    if metric is not None:
        METRICS.validate(metric)
    if tolerance is not None and not tolerance > 0:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    with SweepDatabase(location, readonly=True) as db:
        tasks = db.tasks()
        runs = db.runs()
        results_version = db.results_version()
        names = display_names(t["map"] for t in tasks)
        by_key: dict[str, list[dict]] = {}
        for t in tasks:
            by_key.setdefault(t["settings_key"], []).append(t)
        groups = [_group(db, key, ts, names, metric, tolerance, reference)
                  for key, ts in by_key.items()]
    failures = [f for g in groups for f in g.failures]
    groups.sort(key=lambda g: (g.scene, g.title))
    return LibrarySummary(database=Path(db.path), groups=groups, failures=failures, runs=runs,
                          results_version=results_version,
                          tasks_done=sum(t["status"] == "done" for t in tasks),
                          tasks_failed=sum(t["status"] == "failed" for t in tasks))


def _group(db: SweepDatabase, key: str, tasks: list[dict], names: dict, metric, tolerance,
           reference) -> SettingsGroup:
    settings = json.loads(tasks[0]["settings_json"])
    settings.pop("envmap", None)
    metric = metric or settings["metric"]
    tolerance = float(tolerance or settings["tolerance"])
    judged = JUDGED_BY.get(metric, metric)

    # the answer's ladder, with the group's tolerance in it (a ΔE tolerance: that alone)
    tolerances = (ladder({*DEFAULT_LADDER, tolerance}, metric=metric)
                  if metric not in UNITS else (tolerance,))
    rungs = {t: {"tolerance": t, "answered": 0, "undecided": 0, "choices": {}}
             for t in tolerances}

    def decided(t) -> str:  # the override, else the task's own decision reference
        own = t.get("decision_reference") or settings.get("reference")
        # tasks store the reference their render resolved ``auto`` to
        # (shref.measure.run.resolve_reference); a database written before that column
        # existed only knows the setting, and judged convex views, where both are the same
        return reference or (own if own != "auto" else "unshadowed")
    verdicts, failures = [], []
    refs: dict[str, int] = {}
    predictions: dict[str, dict] = {}
    values: dict[str, dict[str, float]] = {}
    for t in tasks:
        if t["status"] != "done":
            failures.append({"map": t["map"], "name": names[t["map"]], "scene": t["scene"],
                             "error": t["error"], "attempts": t["attempts"]})
            continue
        ref = decided(t)
        refs[ref] = refs.get(ref, 0) + 1
        floor = db.floors(t["task_key"]).get(ref)
        rows = [r for r in db.results(where="task_key = ? AND reference = ?",
                                      args=(t["task_key"], ref))
                if not r["prediction"].startswith("bake:")]
        if floor is None or not rows:
            failures.append({"map": t["map"], "name": names[t["map"]], "scene": t["scene"],
                             "error": f"no rows against reference {ref!r}",
                             "attempts": t["attempts"]})
            continue
        candidates = []
        for r in rows:
            metrics = json.loads(r["metrics_json"])
            candidates.append(Candidate(
                key=r["prediction"], label=r["label"], model=r["model"], family=r["family"],
                order=r["order"], window=r["window"], treatment=r["treatment"] or "none",
                floats=r["floats"] or 0, vertex_floats=r["vertex_floats"] or 0,
                metrics=metrics))
            predictions.setdefault(r["prediction"], {
                **{c: r[c] for c in ("label", "model", "family", "order", "window",
                                     "treatment", "floats", "vertex_floats")},
                "cost": candidates[-1].cost})
            values.setdefault(r["prediction"], {})[t["map"]] = metric_value(judged, metrics)
        # the one decision (shref.measure.decision), as shref report and recommend make it
        answer = decide(candidates, floor["floor_metrics"], metric=metric,
                        tolerances=tolerances, reference=ref, envmap=t["map"],
                        scene=t["scene"])
        for r in answer.rows:
            rung = rungs[r.tolerance]
            if r.choice is not None:
                rung["answered"] += 1
                rung["choices"][r.choice.label] = rung["choices"].get(r.choice.label, 0) + 1
            elif r.status == "needs_more_samples":
                rung["undecided"] += 1
        row = answer.row(tolerance)
        chosen = row.choice
        two = next((c for c in candidates if c.key == "sh:2"), None)
        best = min(metric_value(judged, c.metrics) for c in candidates)
        verdicts.append(MapVerdict(
            map=t["map"], name=names[t["map"]], map_hash=t["map_hash"], status=row.status,
            choice=None if chosen is None else chosen.key,
            label=None if chosen is None else chosen.label,
            model=None if chosen is None else chosen.model,
            order=None if chosen is None else chosen.order,
            treatment=None if chosen is None else chosen.treatment,
            floats=None if chosen is None else chosen.cost,
            reference=ref,
            value=None if chosen is None else metric_value(metric, chosen.metrics),
            value_sh2=None if two is None else metric_value(metric, two.metrics),
            best_value=best, noise_floor=answer.noise_floor))
    verdicts.sort(key=MapVerdict.sort_key)
    order = sorted(predictions, key=lambda k: (predictions[k]["family"] or "",
                                               predictions[k]["cost"], k))
    common = max(refs, key=refs.get) if refs else (reference or "unshadowed")
    return SettingsGroup(settings_key=key, scene=tasks[0]["scene"], settings=settings,
                         metric=metric, tolerance=tolerance, reference=common,
                         judged_by=judged, verdicts=verdicts,
                         predictions={k: predictions[k] for k in order},
                         values={k: values[k] for k in order}, failures=failures,
                         ladder=[{**r, "maps": len(verdicts), "choices": dict(sorted(
                             r["choices"].items(), key=lambda kv: (-kv[1], kv[0])))}
                             for r in rungs.values()])


#: what :func:`write_summary` writes into the sweep folder (none may be a symlink)
SUMMARY_NAMES = ("summary.html", "summary.md", "summary.json", "summary_files")


def summary_is_current(location: str | PathLike) -> bool:
    """True when the folder's summary files all exist and its ``summary.json`` was written
    from the database's current :meth:`~shref.sweep.database.SweepDatabase.results_version`
    (nothing stored since; the summary's list of runs lacks only runs that changed
    nothing)."""
    folder = Path(location)
    if not all((folder / n).exists() for n in SUMMARY_NAMES[:3]):
        return False
    try:
        written = json.loads((folder / "summary.json").read_text()).get("results_version")
    except (OSError, ValueError, AttributeError):
        return False
    with SweepDatabase(folder, readonly=True) as db:
        return written is not None and written == db.results_version()


def write_summary(location: str | PathLike, *, metric: str | None = None,
                  tolerance: float | None = None, reference: str | None = None,
                  progress: bool = False) -> dict:
    """Write ``summary.html``, ``summary.md``, ``summary.json`` (+ ``summary_files/``) into
    the sweep folder; returns their paths by name. ``progress``: a bar over the settings
    groups' plots on stderr (shown only on a terminal)."""
    import sys

    from tqdm import tqdm

    from .._atomic import atomic_write_bytes, atomic_write_text
    from ..outputs import check_inside
    from .summary_plots import group_plots
    from .summary_render import render_html, render_markdown

    summary = library_summary(location, metric=metric, tolerance=tolerance,
                              reference=reference)
    folder = summary.database.parent
    for name in SUMMARY_NAMES:  # no write may follow a link out of the folder
        check_inside(folder, name)
    plots = {g.settings_key: group_plots(g)
             for g in tqdm(summary.groups, desc="summary plots", unit="group",
                           file=sys.stderr, leave=False,
                           disable=not progress or not sys.stderr.isatty())}
    files = {}
    for key, pngs in plots.items():
        for name, png in pngs.items():
            path = check_inside(folder / "summary_files", f"{key[:12]}-{name}.png")
            atomic_write_bytes(path, png)
            files[(key, name)] = path.relative_to(folder).as_posix()
    out = {"html": folder / "summary.html", "markdown": folder / "summary.md",
           "json": folder / "summary.json"}
    atomic_write_text(out["html"], render_html(summary, plots))
    atomic_write_text(out["markdown"], render_markdown(summary, files))
    atomic_write_text(out["json"], json.dumps(summary.to_json(), indent=1) + "\n")
    return out
