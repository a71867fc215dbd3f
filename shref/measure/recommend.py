"""The one recommender: the cheapest candidate whose error provably meets a tolerance.

Candidates are predictions in order of cost (SH orders 0, 1, 2, ...). The answer is the
first whose judged metric is within the tolerance, judged so that reference noise cannot
make a candidate look good enough:

* for ``rel_rmse`` (noise-corrected) the *upper confidence bound* must be <= tolerance
  (:data:`~shref.measure.names.JUDGED_BY`);
* for the plain metrics (percentiles, max, ΔE) the value itself, which includes noise.

If none is certified, the status says why:

``not_met``
    the error is provably above the tolerance for every candidate (for ``rel_rmse``:
    every lower confidence bound is above it; for plain metrics: the tolerance is above
    the value a perfect prediction would get);
``needs_more_samples``
    the tolerance lies within the reference's noise (for ``rel_rmse``: some candidate's
    confidence interval contains it; for plain metrics: the tolerance is at or below what
    a *perfect* prediction scores, measured as one seed against the mean of both): shref
    then says to render more rather than guess.

``shref report``, ``shref recommend`` and sweeps all decide with :func:`recommend_orders`
(SH orders of one family) or :func:`recommend_cheapest` (any predictions, by storage:
the fewest floats per probe meeting the tolerance, optionally within a budget).
"""

from __future__ import annotations

import dataclasses

from .metrics import Z_SCORE
from .names import JUDGED_BY, METRICS, metric_value

__all__ = ["Recommendation", "recommend_orders", "recommend_cheapest", "recommend",
           "recommend_treated", "STATUSES"]

#: What a recommendation can conclude (module docstring).
STATUSES = ("met", "not_met", "needs_more_samples")


@dataclasses.dataclass
class Recommendation:
    """The verdict for one map and scene.

    Attributes
    ----------
    status
        One of :data:`STATUSES`.
    order
        The smallest order meeting the tolerance, or None.
    value_at_order, value_at_order_2
        The metric at ``order`` and at order 2 (the classic 9 coefficients), if measured.
    noise_floor
        What a perfect prediction scores on this metric (its resolution for ``rel_rmse``).
    values
        order -> metric value.
    judged_by
        The metric compared with the tolerance (``rel_rmse_upper`` for ``rel_rmse``).
    windowed, window
        The same decision for the windowed predictions, when a window was measured.
    choice, floats
        The chosen prediction's key and storage (floats per probe), or None.
    model, treatment, vertex_floats
        The chosen prediction's lighting model, occlusion treatment (``none``: plain) and
        per-vertex storage, when chosen among predictions (:func:`recommend_cheapest`).
    """

    envmap: str
    scene: str
    metric: str
    tolerance: float
    reference: str
    status: str
    order: int | None
    value_at_order: float | None
    value_at_order_2: float | None
    noise_floor: float
    values: dict
    judged_by: str
    windowed: Recommendation | None = None
    window: str | None = None
    choice: str | None = None
    floats: int | None = None
    model: str | None = None
    treatment: str | None = None
    vertex_floats: int | None = None

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")

    def to_json(self) -> dict:
        """This recommendation as plain JSON types (the windowed one nested)."""
        out = {k: v for k, v in dataclasses.asdict(self).items() if k != "windowed"}
        out["values"] = {str(k): v for k, v in self.values.items()}
        out["z_score"] = Z_SCORE
        if self.windowed is not None:
            out["windowed"] = self.windowed.to_json()
        return out

    @property
    def window_changes_answer(self) -> bool | None:
        """True/False when a windowed run was compared, None otherwise."""
        if self.windowed is None:
            return None
        return (self.windowed.status, self.windowed.order) != (self.status, self.order)


def recommend_orders(per_order: dict[int, dict], floor_metrics: dict, *, metric: str,
                     tolerance: float, envmap: str, scene: str,
                     reference: str = "unshadowed") -> Recommendation:
    """Decide from per-order metrics (order -> :func:`~shref.measure.metrics.error_metrics`).

    ``floor_metrics`` are the metrics of a perfect prediction's stand-in (one reference
    seed against the mean of both, :attr:`shref.measure.run.Measurement.floor_metrics`),
    with ``corrected_resolution`` for the noise-corrected metric.
    """
    METRICS.validate(metric)
    if not tolerance > 0:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    judged = JUDGED_BY.get(metric, metric)
    ordered = sorted(per_order.items())
    values = {o: metric_value(metric, m) for o, m in ordered}
    order = next((o for o, m in ordered if metric_value(judged, m) <= tolerance), None)
    noise_corrected = metric in ("rel_rmse", "rel_rmse_upper")
    if noise_corrected:
        floor = float(floor_metrics["corrected_resolution"])
        # not met for sure when every lower confidence bound is above the tolerance;
        # otherwise the tolerance lies inside the noise band and more samples decide
        lowest = min(m["noise_corrected"]["relative_rmse_lower_bound"] for _, m in ordered)
        unresolved = lowest <= tolerance
    else:
        floor = metric_value(metric, floor_metrics)
        unresolved = tolerance <= floor
    status = "met" if order is not None else (
        "needs_more_samples" if unresolved else "not_met")
    return Recommendation(envmap=envmap, scene=scene, metric=metric, tolerance=tolerance,
                          reference=reference, status=status, order=order,
                          value_at_order=None if order is None else values[order],
                          value_at_order_2=values.get(2), noise_floor=floor, values=values,
                          judged_by=judged,
                          choice=None if order is None else f"sh:{order}",
                          floats=None if order is None else 3 * (order + 1) ** 2)


def recommend_cheapest(candidates, floor_metrics: dict, *, metric: str, tolerance: float,
                       envmap: str, scene: str, reference: str = "unshadowed",
                       budget: int | None = None) -> Recommendation:
    """The fewest-floats candidate whose judged metric is within ``tolerance``.

    ``candidates`` are ``(key, floats, order or None, metrics)`` tuples (metrics against
    ``reference``); with ``budget``, only those of at most ``budget`` floats compete.
    Ties in storage go to the smaller error. The status follows the module docstring
    over the competing candidates; ``values`` maps each key to its metric value.
    """
    METRICS.validate(metric)
    if not tolerance > 0:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    judged = JUDGED_BY.get(metric, metric)
    pool = [c for c in candidates if budget is None or c[1] <= budget]
    values = {c[0]: metric_value(metric, c[3]) for c in pool}
    meeting = sorted((c for c in pool if metric_value(judged, c[3]) <= tolerance),
                     key=lambda c: (c[1], metric_value(judged, c[3])))
    best = meeting[0] if meeting else None
    if metric in ("rel_rmse", "rel_rmse_upper"):
        floor = float(floor_metrics["corrected_resolution"])
        unresolved = bool(pool) and min(
            c[3]["noise_corrected"]["relative_rmse_lower_bound"] for c in pool) <= tolerance
    else:
        floor = metric_value(metric, floor_metrics)
        unresolved = tolerance <= floor
    status = "met" if best else ("needs_more_samples" if unresolved else "not_met")
    two = next((values[c[0]] for c in pool if c[2] == 2 and c[0].startswith("sh:")), None)
    return Recommendation(envmap=envmap, scene=scene, metric=metric, tolerance=tolerance,
                          reference=reference, status=status,
                          order=None if best is None else best[2],
                          value_at_order=None if best is None else values[best[0]],
                          value_at_order_2=two, noise_floor=floor, values=values,
                          judged_by=judged, choice=None if best is None else best[0],
                          floats=None if best is None else best[1])


def recommend(measurement) -> Recommendation:
    """The recommendation of a :class:`~shref.measure.run.Measurement` under its settings.

    Judged against the measurement's ``decision_reference`` (``settings.reference``, or
    for ``auto`` the shadowed reference when the scene shows occlusion) with
    ``settings.metric`` and ``settings.tolerance``; with a window, the windowed orders get
    their own verdict in ``windowed``. With occlusion treatments measured, the answer is
    the cheapest (model, order, treatment) of every prediction (:func:`recommend_treated`).
    """
    s = measurement.settings
    ref = getattr(measurement, "decision_reference", s.reference)
    if getattr(measurement, "treatments", ()):
        return recommend_treated(measurement)
    floor = measurement.floor_metrics[ref]

    def decide(window):
        rec = recommend_orders(measurement.order_metrics(ref, window), floor,
                               metric=s.metric, tolerance=s.tolerance, envmap=s.envmap,
                               scene=s.scene, reference=ref)
        if rec.choice is not None:
            rec.model, rec.treatment, rec.vertex_floats = "sh", "none", 0
        return rec

    rec = decide(None)
    if s.window is not None:
        rec.windowed = decide(s.window)
        rec.window = s.window
    return rec


def recommend_treated(measurement, *, reference: str | None = None,
                      budget: int | None = None) -> Recommendation:
    """The cheapest prediction of ``measurement`` (any model, order, window or occlusion
    treatment) meeting the tolerance against ``reference`` (default: its decision
    reference), by :func:`recommend_cheapest`.

    Cost = probe floats + per-vertex floats (``Prediction.vertex_floats``: 1 for AO, 4 for
    a bent normal or cone, (L+1)² for a transfer vector): the storage an engine adds per
    probe and per vertex, so a plain order beats the same order with AO, AO beats PRT of
    the same order, and a treatment wins only where it meets a tolerance its plain order
    does not (or meets it at a lower order). ``budget`` bounds that cost. Third-party
    bakes (``bake:...``) are judged beside the candidates, not among them.
    """
    s = measurement.settings
    ref = reference or measurement.decision_reference
    preds = measurement.predictions
    candidates = [(key, p.floats + p.vertex_floats, p.order, measurement.metrics[key][ref])
                  for key, p in preds.items() if not key.startswith("bake:")]
    rec = recommend_cheapest(candidates, measurement.floor_metrics[ref], metric=s.metric,
                             tolerance=s.tolerance, envmap=s.envmap, scene=s.scene,
                             reference=ref, budget=budget)
    if rec.choice is not None:
        chosen = preds[rec.choice]
        rec.model, rec.treatment = chosen.model, chosen.treatment
        rec.floats, rec.vertex_floats = chosen.floats, chosen.vertex_floats
        rec.window = chosen.window
    return rec
