"""The one decision: for a ladder of tolerances, the cheapest prediction that provably meets
each, against the reference users see, with advice that is true of the run.

Every command that answers "what do I ship?" calls :func:`decide` (``shref report``,
``shref recommend``, ``shref gate``'s default reference, the pytest helper, the sweep
summary): the same candidates, the same reference, the same rule, the same words.

Candidates (:class:`Candidate`) are the measured predictions (SH orders plain and
windowed, lighting models, occlusion treatments on either; never third-party bakes,
which are judged beside them). Their cost is the storage an engine adds: floats per probe
plus floats per vertex (``Prediction.vertex_floats``).

Rule per tolerance T (:class:`Row`), with the judged metric of
:data:`~shref.measure.names.JUDGED_BY` (the upper confidence bound at z =
:data:`~shref.measure.metrics.Z_SCORE` for the noise-corrected RMSE), by
:func:`~shref.measure.recommend.recommend_cheapest`:

``met``
    the cheapest candidate whose judged metric is <= T (ties: the smaller error);
``not_met``
    every candidate's error is provably above T (every lower bound above it);
``needs_more_samples``
    none is certified, but T lies inside some candidate's confidence interval: the
    reference's noise, not the prediction, leaves the row open.

Odd orders that add nothing: the clamped cosine has Â_l = 0 for odd l >= 3
(:mod:`shref.sh.irradiance`), so plain SH of odd order L >= 3 predicts exactly the
irradiance of order L - 1 with more floats, and so do its ``ao`` and ``bent-normal``
treatments (both scale or re-point the same irradiance). They are marked
(:attr:`Candidate.adds_nothing`) and never recommended. With ``cone`` and PRT
treatments, and with a window (designed for its order), the odd bands do count and the
odd order competes like any other.

Advice (:func:`advice`) is only what the measurement supports:

* *more samples*, with the spp that would decide an open row (the confidence interval's
  half-width shrinking as 1/sqrt(spp), the slowest of its terms: an upper estimate) and
  the render time at this run's speed;
* *higher orders*, only when the measured trend of the last two even orders (geometric
  decay) puts order L + 2 within the tolerance;
* *a window*, only when the best plain SH reconstruction rings (goes negative);
* *an occlusion treatment*, when the plain error is occlusion: plain SH meets the
  tolerance against the unshadowed reference but not against the shadowed/GI one users
  see (naming the treatment that does, when one was measured);
* otherwise the best candidate and how far it is from the tolerance.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Sequence

from ..errors import ShrefInputError
from .metrics import Z_SCORE
from .names import JUDGED_BY, METRICS, check_tolerance, metric_value
from .recommend import recommend_cheapest

__all__ = ["DEFAULT_LADDER", "Candidate", "Row", "Answer", "DecisionContext", "decide",
           "decide_measurement", "candidates_of", "adds_nothing", "spp_to_decide",
           "straddles",
           "ladder", "answer_lines"]

#: The tolerances every answer states when none is given (fractions: 0.05 = 5 %).
DEFAULT_LADDER = (0.01, 0.02, 0.05, 0.10)


def ladder(tolerances: Iterable[float] | None = None, *,
           metric: str = "rel_rmse") -> tuple[float, ...]:
    """The tolerances of an answer: ``tolerances`` checked and sorted, or the default."""
    values = DEFAULT_LADDER if tolerances is None else tuple(tolerances)
    if not values:
        raise ShrefInputError("at least one tolerance is needed")
    return tuple(sorted({check_tolerance(t, metric=metric) for t in values}))


def adds_nothing(*, model: str, order: int | None, window: str | None,
                 treatment: str) -> str | None:
    """Why a prediction can never be the answer (module docstring), or None."""
    if model == "sh" and window is None and order is not None and order >= 3 \
            and order % 2 == 1 and treatment in ("none", "ao", "bent-normal"):
        return (f"odd band {order} has Â_l = 0: same irradiance as order {order - 1} "
                f"with more floats")
    return None


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One prediction competing for an answer: its identity, its storage, its metrics
    (an :func:`~shref.measure.metrics.error_metrics` dict against the decision reference)."""

    key: str
    label: str
    model: str
    family: str
    order: int | None
    window: str | None
    treatment: str
    floats: int
    vertex_floats: int
    metrics: dict = dataclasses.field(repr=False)

    @property
    def cost(self) -> int:
        """Floats per probe plus floats per vertex."""
        return self.floats + self.vertex_floats

    @property
    def adds_nothing(self) -> str | None:
        """Why this prediction is never recommended (:func:`adds_nothing`), or None."""
        return adds_nothing(model=self.model, order=self.order, window=self.window,
                            treatment=self.treatment)

    def values(self, metric: str) -> dict:
        """value, and for the noise-corrected RMSE its lower and upper bounds."""
        out = {"value": metric_value(metric, self.metrics)}
        if metric in ("rel_rmse", "rel_rmse_upper"):
            nc = self.metrics["noise_corrected"]
            out["lower"] = float(nc["relative_rmse_lower_bound"])
            out["upper"] = float(nc["relative_rmse_upper_bound"])
        return out

    def to_json(self, metric: str) -> dict:
        return {"key": self.key, "label": self.label, "model": self.model,
                "family": self.family, "order": self.order, "window": self.window,
                "treatment": self.treatment, "floats": self.floats,
                "vertex_floats": self.vertex_floats, **self.values(metric)}


@dataclasses.dataclass(frozen=True)
class Row:
    """The answer for one tolerance: its status and the chosen candidate (or None)."""

    tolerance: float
    status: str
    choice: Candidate | None
    #: candidates cheaper than the choice (all, when none is met) whose confidence interval
    #: contains the tolerance: more samples could make one of them the answer
    open: tuple[Candidate, ...] = ()


@dataclasses.dataclass(frozen=True)
class DecisionContext:
    """What advice may draw on besides the candidates (all optional)."""

    spp: int | None = None
    render_s: float | None = None
    window: str | None = None
    #: key -> metrics against the unshadowed reference (to tell occlusion from band limit)
    unshadowed: dict = dataclasses.field(default_factory=dict, repr=False)


@dataclasses.dataclass
class Answer:
    """The decision for one map and scene (module docstring)."""

    envmap: str
    scene: str
    reference: str
    metric: str
    rows: list[Row]
    best: Candidate | None
    noise_floor: float
    ignored: dict[str, str]
    advice: list[str] = dataclasses.field(default_factory=list)
    #: third-party bakes judged beside the candidates (never among them)
    beside: list[Candidate] = dataclasses.field(default_factory=list)

    @property
    def judged_by(self) -> str:
        return JUDGED_BY.get(self.metric, self.metric)

    def row(self, tolerance: float) -> Row:
        """The row of ``tolerance`` (KeyError if the ladder lacks it)."""
        for r in self.rows:
            if math.isclose(r.tolerance, tolerance, rel_tol=1e-12):
                return r
        raise KeyError(tolerance)

    def to_json(self) -> dict:
        m = self.metric
        return {
            "envmap": self.envmap, "scene": self.scene, "reference": self.reference,
            "metric": m, "judged_by": self.judged_by, "z_score": Z_SCORE,
            "noise_floor": self.noise_floor,
            "cost": "floats per probe + floats per vertex",
            "rows": [{"tolerance": r.tolerance, "status": r.status,
                      "choice": None if r.choice is None else r.choice.to_json(m),
                      "open": [c.key for c in r.open]} for r in self.rows],
            "best": None if self.best is None else self.best.to_json(m),
            "ignored": dict(self.ignored), "advice": list(self.advice),
            "beside": [{**c.to_json(m), "meets": [
                metric_value(self.judged_by, c.metrics) <= r.tolerance for r in self.rows]}
                for c in self.beside]}

    def lines(self) -> list[str]:
        """The headline: one line per tolerance, then the advice (:func:`answer_lines`)."""
        return answer_lines(self.to_json())


def answer_lines(answer: dict) -> list[str]:
    """The headline of an answer document (:meth:`Answer.to_json`, the ``answer`` block
    of ``metrics.json``): one line per tolerance, then the advice."""
    judged = "its upper confidence bound" if answer["judged_by"] != answer["metric"] \
        else "its value"
    out = [f"Answer against the {answer['reference']} reference ({_metric_words(answer['metric'])}"
           f", judged by {judged}; cost = floats per probe + per vertex):"]
    for row in answer["rows"]:
        c, best = row["choice"], answer["best"]
        if c is not None:
            what = f"{c['label']}, {_cost_json(c)} ({_value_json(c)})"
        else:
            what = ("undecided: within the reference's noise" if row["status"] ==
                    "needs_more_samples" else "none")
            if best is not None:
                what += f"; best is {best['label']} at {_value_json(best)}"
        out.append(f"  <= {_pct(row['tolerance'])}: {what}")
    for b in answer.get("beside", []):
        meets = [f"{'meets' if ok else 'misses'} {_pct(r['tolerance'])}"
                 for ok, r in zip(b["meets"], answer["rows"], strict=True)]
        out.append(f"  {b['label']}: {_value_json(b)} ({', '.join(meets)})")
    out += [f"  - {tip}" for tip in answer["advice"]]
    return out


def _value_json(c: dict) -> str:
    if "upper" in c:
        return f"{_pct(c['value'])} [{100 * c['lower']:.3g}, {100 * c['upper']:.3g}]"
    return f"{c['value']:.4g}"


def _cost_json(c: dict) -> str:
    return f"{c['floats']} floats" + (f" + {c['vertex_floats']} per vertex"
                                       if c["vertex_floats"] else "")


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _metric_words(metric: str) -> str:
    return "noise-corrected relative RMSE" if metric == "rel_rmse" else metric


def _value_words(c: Candidate, metric: str) -> str:
    v = c.values(metric)
    if "upper" in v:
        return f"{_pct(v['value'])} [{100 * v['lower']:.3g}, {100 * v['upper']:.3g}]"
    return f"{v['value']:.4g}"


def _cost_words(c: Candidate) -> str:
    return f"{c.floats} floats" + (f" + {c.vertex_floats} per vertex" if c.vertex_floats else "")


def candidates_of(measurement, reference: str | None = None, *,
                  bakes: bool = False) -> list[Candidate]:
    """The candidates of a :class:`~shref.measure.run.Measurement` against ``reference``
    (default: its decision reference): every prediction except third-party bakes (or,
    with ``bakes``, only those)."""
    ref = reference or measurement.decision_reference
    out = []
    for key, p in measurement.predictions.items():
        if key.startswith("bake:") != bakes:
            continue
        out.append(Candidate(key=key, label=p.label, model=p.model, family=p.family,
                             order=p.order, window=p.window, treatment=p.treatment,
                             floats=p.floats, vertex_floats=p.vertex_floats,
                             metrics=measurement.metrics[key][ref]))
    return out


def decide(candidates: Sequence[Candidate], floor_metrics: dict, *, metric: str,
           tolerances: Iterable[float] | None = None, reference: str, envmap: str = "",
           scene: str = "", budget: int | None = None,
           context: DecisionContext | None = None) -> Answer:
    """The :class:`Answer` for ``candidates`` (module docstring).

    ``floor_metrics``: the decision reference's floor metrics (one seed against the pair,
    with ``corrected_resolution``; :attr:`~shref.measure.run.Measurement.floor_metrics`).
    ``budget`` bounds the cost of the competing candidates.
    """
    METRICS.validate(metric)
    tols = ladder(tolerances, metric=metric)
    ignored = {c.key: c.adds_nothing for c in candidates if c.adds_nothing}
    pool = [c for c in candidates if not c.adds_nothing
            and (budget is None or c.cost <= budget)]
    by_key = {c.key: c for c in pool}
    judged = JUDGED_BY.get(metric, metric)
    rows, floor = [], math.nan
    for t in tols:
        rec = recommend_cheapest([(c.key, c.cost, c.order, c.metrics) for c in pool],
                                 floor_metrics, metric=metric, tolerance=t, envmap=envmap,
                                 scene=scene, reference=reference)
        floor = rec.noise_floor
        choice = by_key.get(rec.choice) if rec.choice else None
        limit = choice.cost if choice is not None else math.inf
        open_ = tuple(sorted(
            (c for c in pool if c.cost < limit and straddles(c, metric, t)),
            key=lambda c: (c.cost, c.key)))
        rows.append(Row(tolerance=t, status=rec.status, choice=choice, open=open_))
    best = min(pool, key=lambda c: (metric_value(judged, c.metrics), c.cost, c.key),
               default=None)
    answer = Answer(envmap=envmap, scene=scene, reference=reference, metric=metric,
                    rows=rows, best=best, noise_floor=floor, ignored=ignored)
    answer.advice = advice(answer, pool, context or DecisionContext(),
                           [c for c in candidates if c.adds_nothing])
    return answer


def straddles(c: Candidate, metric: str, t: float) -> bool:
    """Whether ``t`` lies inside ``c``'s confidence interval of ``metric`` (more samples
    could move its verdict either way); False for metrics without an interval."""
    v = c.values(metric)
    return "upper" in v and v["lower"] <= t < v["upper"]


def decide_measurement(measurement, *, tolerances: Iterable[float] | None = None,
                       metric: str | None = None, reference: str | None = None,
                       budget: int | None = None) -> Answer:
    """:func:`decide` on a :class:`~shref.measure.run.Measurement`: its decision reference
    (``auto`` resolved by its render) unless ``reference`` is given, its settings' metric,
    and the default ladder with its settings' tolerance in it unless ``tolerances`` is
    given."""
    s = measurement.settings
    ref = measurement.decision_reference if reference in (None, "auto") else reference
    if ref not in measurement.references:
        raise ShrefInputError(f"reference {ref!r} was not rendered (have: "
                              f"{', '.join(measurement.references)})")
    if tolerances is None:
        tolerances = {*DEFAULT_LADDER, s.tolerance}
    unshadowed = ({k: measurement.metrics[k]["unshadowed"] for k in measurement.predictions}
                  if "unshadowed" in measurement.references else {})
    ctx = DecisionContext(spp=measurement.spent_spp,
                          render_s=measurement.timing.get("render_s"),
                          window=s.window, unshadowed=unshadowed)
    answer = decide(candidates_of(measurement, ref), measurement.floor_metrics[ref],
                    metric=metric or s.metric, tolerances=tolerances, reference=ref,
                    envmap=s.envmap, scene=s.scene, budget=budget, context=ctx)
    answer.beside = candidates_of(measurement, ref, bakes=True)
    return answer


# ---------------------------------------------------------------------------- advice

def advice(answer: Answer, pool: Sequence[Candidate], ctx: DecisionContext,
           ignored: Sequence[Candidate] = ()) -> list[str]:
    """Sentences a user can act on, each true of this run (module docstring); ``pool`` the
    competing candidates, ``ignored`` those that add nothing."""
    out: list[str] = []
    metric = answer.metric
    unmet = [r for r in answer.rows if r.choice is None]
    odd = sorted({c.order for c in ignored})
    if odd:
        which = (f"SH order {odd[0]} adds" if len(odd) == 1 else
                 f"SH orders {', '.join(map(str, odd))} add")
        out.append(f"{which} nothing over the even order below (Â_l = 0 for odd l >= 3; "
                   f"the same with ao and bent-normal): never recommended")
    out += _samples_advice(answer, ctx)
    plain = sorted((c for c in pool if c.model == "sh" and c.window is None
                    and c.treatment == "none" and c.order is not None),
                   key=lambda c: c.order)
    if unmet and plain:
        out += _occlusion_advice(answer, unmet, plain, pool, ctx)
        out += _order_advice(unmet, plain, metric, ctx)
        out += _window_advice(plain, ctx)
    if unmet and not any(r.status == "needs_more_samples" for r in unmet) and answer.best:
        tight = unmet[-1].tolerance
        out.append(f"nothing measured reaches <= {_pct(tight)}: the best is "
                   f"{answer.best.label} at {_value_words(answer.best, metric)}; accept "
                   f"<= {_pct(_next_met(answer) or tight)} or measure other predictions")
    return out


def _next_met(answer: Answer) -> float | None:
    met = [r.tolerance for r in answer.rows if r.choice is not None]
    return min(met) if met else None


def _samples_advice(answer: Answer, ctx: DecisionContext) -> list[str]:
    """Per open row: the spp that would decide its cheapest open candidate, the one that
    would be the answer if it is within (the half-width taken to shrink as 1/sqrt(spp): an
    upper estimate)."""
    out = []
    for r in answer.rows:
        needs = [(c, n) for c in r.open if (n := spp_to_decide(c, r.tolerance, ctx.spp))]
        if not needs:
            continue
        cheapest, spp = needs[0]
        when = ""
        if ctx.render_s and ctx.render_s >= 0.5:  # not a render-cache hit
            when = (f" (about {ctx.render_s * spp / ctx.spp:.0f} s of rendering at this "
                    f"run's speed)")
        others = f" (and {len(r.open) - 1} more)" if len(r.open) > 1 else ""
        what = ("" if r.choice is None else f", cheaper than {r.choice.label},")
        out.append(f"<= {_pct(r.tolerance)} is within the reference's noise for "
                   f"{cheapest.label}{what} at {_value_words(cheapest, answer.metric)}"
                   f"{others}: about --spp {spp} would decide whether it meets it{when}")
    return out


def spp_to_decide(c: Candidate, tolerance: float, spp: int | None) -> int | None:
    """The spp per render at which ``c``'s interval would exclude ``tolerance`` (the
    half-width taken to shrink as 1/sqrt(spp): an upper estimate), or None."""
    nc = c.metrics.get("noise_corrected", {})
    se, q = nc.get("relative_mse_standard_error"), nc.get("relative_mse")
    if se is None or q is None or not spp:
        return None
    # the relative MSE's interval is q ± z·se; it excludes T² once z·se' < |q − T²|
    gap = abs(q - tolerance ** 2)
    if gap <= 0:
        return None
    n = int(math.ceil(spp * (Z_SCORE * se / gap) ** 2))
    return n if n > spp else None


def _occlusion_advice(answer, unmet, plain, pool, ctx) -> list[str]:
    if answer.reference == "unshadowed" or not ctx.unshadowed:
        return []
    out = []
    for r in unmet:
        t = r.tolerance
        fine = [c for c in plain if c.key in ctx.unshadowed and metric_value(
            JUDGED_BY.get(answer.metric, answer.metric), ctx.unshadowed[c.key]) <= t]
        if not fine:
            continue
        c = fine[0]
        treated = sorted((x for x in pool if x.treatment != "none"),
                         key=lambda x: metric_value(answer.judged_by, x.metrics))
        where = (f"the best treated prediction is {treated[0].label} at "
                 f"{_value_words(treated[0], answer.metric)}" if treated else
                 "measure the treatments with --occlusion all")
        out.append(f"the error is occlusion, not band limit: {c.label} is within "
                   f"{_pct(t)} of the unshadowed light but not of the {answer.reference} "
                   f"image users see; {where}")
        break
    return out


def _order_advice(unmet, plain, metric, ctx) -> list[str]:
    """Only for rows provably not met, from errors the reference resolves (a trend of
    point estimates inside the noise says nothing)."""
    unmet = [r for r in unmet if r.status == "not_met"]
    even = [c for c in plain if c.order % 2 == 0 and c.order >= 2
            and c.metrics.get("noise_corrected", {}).get("status", "resolved") == "resolved"]
    if len(even) < 2:
        return []
    a, b = even[-2], even[-1]
    va, vb = metric_value(metric, a.metrics), metric_value(metric, b.metrics)
    if not (0 < vb < va):
        return []
    predicted = vb * vb / va
    reach = [r.tolerance for r in unmet if predicted <= r.tolerance]
    if not reach:
        return []
    return [f"orders {a.order} -> {b.order} fell from {_pct(va)} to {_pct(vb)}: the trend "
            f"puts order {b.order + 2} near {_pct(predicted)}, within <= {_pct(min(reach))}: "
            f"measure --orders 0-{b.order + 2}"]


def _window_advice(plain, ctx) -> list[str]:
    """Only when the plain SH order with the smallest error rings (negative irradiance)."""
    worst = min(plain, key=lambda c: (c.metrics["noise_corrected"]["relative_rmse"]
                                      if "noise_corrected" in c.metrics else 0.0, c.cost))
    low = worst.metrics["plain"]["min_value_over_peak"]
    if low >= 0:
        return []
    if ctx.window:
        return [f"{worst.label} rings (min {_pct(low)} of the peak): compare the "
                f"{ctx.window}-windowed orders"]
    return [f"{worst.label} rings (min {_pct(low)} of the peak): try --window hann"]
