"""``recommend``: the cheapest SH order or lighting model meeting a tolerance, per map.

A thin layer over :mod:`shref.measure`: the settings become a
:class:`~shref.measure.Measurement` (one reference render serves every order, the
windowed comparison and every lighting model: SH images are exact sums over the
render's basis moments, the other models come from one normal pass), and
:mod:`shref.measure.recommend` decides (statuses ``met``, ``not_met``,
``needs_more_samples``):

* by order (:func:`~shref.measure.recommend.recommend`): the smallest SH order, with the
  windowed verdict beside it;
* by storage (:func:`cheapest`): the prediction with the fewest floats per probe among
  all of them (SH orders, windowed orders, lighting models, occlusion treatments: then
  floats per probe + floats per vertex), optionally within a budget of floats
  (:func:`~shref.measure.recommend.recommend_cheapest`).

Decisions judge against the measurement's decision reference: ``reference="auto"`` (the
default) is the shadowed reference when the scene shows occlusion (what users see) and
the unshadowed one on a convex view; with occlusion treatments (``occlusion=``) the
answer is a (model, order, treatment).
"""

from __future__ import annotations

from ..measure.recommend import Recommendation, recommend_treated
from ..measure.recommend import recommend as recommend_measurement
from ..measure.run import Measurement, measure
from ..measure.settings import RunSettings
from ..sh.orders import check_order

__all__ = ["recommend", "recommend_table", "Recommendation", "cheapest", "map_settings",
           "answers_table"]


def map_settings(envmap_spec: str, *, scene: str = "sphere", tolerance: float,
                 metric: str = "rel_rmse", window: str | None = "hann", max_order: int = 8,
                 spp: int | str = "auto", resolution=(96, 96), reference: str = "auto",
                 envmap_options=None, models=(), occlusion=(),
                 gi_max_depth: int | None = None, gi_albedo: float | None = None,
                 bakes=()) -> RunSettings:
    """The :class:`~shref.measure.RunSettings` of a recommendation for one map."""
    max_order = check_order(max_order, what="--max-order")
    extra = {k: v for k, v in (("gi_max_depth", gi_max_depth), ("gi_albedo", gi_albedo))
             if v is not None}
    return RunSettings(scene=scene, envmap=str(envmap_spec),
                       envmap_options=envmap_options or {},
                       orders=tuple(range(max_order + 1)), spp=spp,
                       resolution=tuple(resolution), window=window, reference=reference,
                       metric=metric, tolerance=tolerance, models=tuple(models),
                       occlusion=occlusion, bakes=tuple(bakes), **extra)


def cheapest(m: Measurement, *, budget: int | None = None) -> Recommendation:
    """The fewest-floats prediction of ``m`` (every SH order, windowed order, model and
    occlusion treatment; not third-party bakes, ``bake:...``, which are judged beside
    them) within its settings' tolerance against its decision reference, among those of
    at most ``budget`` floats (:func:`~shref.measure.recommend.recommend_treated`)."""
    return recommend_treated(m, budget=budget)


def recommend(envmap_spec: str, *, scene: str = "sphere", tolerance: float,
              metric: str = "rel_rmse", window: str | None = "hann", max_order: int = 8,
              spp: int | str = "auto", resolution=(96, 96), reference: str = "auto",
              progress: bool = False, envmap_options=None, models=(),
              budget: int | None = None, occlusion=(), gi_max_depth: int | None = None,
              gi_albedo: float | None = None) -> Recommendation:
    """Recommend for one map on one scene.

    With no ``models``, no ``budget`` and no occlusion treatment measured: the smallest SH
    order, and whether ``window`` changes it. Otherwise the cheapest prediction (by floats
    per probe, plus floats per vertex for a treatment) of the SH orders, the windowed
    orders, the lighting models ``models`` (specs of :mod:`shref.models`) and the
    occlusion treatments ``occlusion`` (names, ``all``, ``auto``), within ``budget``.
    """
    settings = map_settings(envmap_spec, scene=scene, tolerance=tolerance, metric=metric,
                            window=window, max_order=max_order, spp=spp,
                            resolution=resolution, reference=reference,
                            envmap_options=envmap_options, models=models,
                            occlusion=occlusion, gi_max_depth=gi_max_depth,
                            gi_albedo=gi_albedo)
    m = measure(settings, progress=progress)
    if not settings.models and budget is None:
        return recommend_measurement(m)  # the cheapest treated prediction if any
    return cheapest(m, budget=budget)


def recommend_table(recs: list, errors: dict, cheapest: list | None = None) -> str:
    """Markdown table of recommendations (and of maps that could not be read); with
    ``cheapest`` (one per rec), the cheapest prediction within tolerance beside them."""
    head = ["map", "scene", "reference", "status", "model", "order", "treatment",
            "value at order", "value at order 2", "noise floor", "windowed order",
            "window changes answer"]
    if cheapest is not None:
        head += ["cheapest within tolerance", "floats", "its value", "cheapest status"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]

    def fmt(v):
        return "—" if v is None else f"{v:.4g}"

    for i, r in enumerate(recs):
        w = r.windowed
        treatment = r.treatment or "—"
        if r.window and r.windowed is None and r.choice is not None:
            treatment += f" ({r.window})" if treatment == "—" else f", {r.window}"
        row = [r.envmap, r.scene, r.reference, r.status, r.model or "—", fmt(r.order),
               treatment, fmt(r.value_at_order), fmt(r.value_at_order_2), fmt(r.noise_floor),
               "—" if w is None else fmt(w.order),
               "—" if w is None else ("yes" if r.window_changes_answer else "no")]
        if cheapest is not None:
            c = cheapest[i]
            row += [c.choice or "—", fmt(c.floats), fmt(c.value_at_order), c.status]
        lines.append("| " + " | ".join(row) + " |")
    for name, message in errors.items():
        lines.append("| " + " | ".join([name, "—", "—", f"error: {message}"]
                                       + ["—"] * (len(head) - 4)) + " |")
    return "\n".join(lines) + "\n"


def answers_table(answers: list, errors: dict) -> str:
    """Markdown table of :class:`~shref.measure.decision.Answer` s, one row per map: per
    tolerance the cheapest prediction within it (its cost in floats per probe + per
    vertex), ``none`` (provably not met) or ``undecided`` (within the reference's noise);
    maps that could not be read as ``error`` rows."""
    tols = sorted({r.tolerance for a in answers for r in a.rows})
    head = ["map", "scene", "reference", *[f"<= {100 * t:.3g} %" for t in tols], "best"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    words = {"not_met": "none", "needs_more_samples": "undecided"}
    for a in answers:
        cells = []
        for t in tols:
            try:
                row = a.row(t)
            except KeyError:
                cells.append("—")
                continue
            c = row.choice
            cells.append(words[row.status] if c is None else f"{c.label} ({c.cost})")
        best = "—" if a.best is None else f"{a.best.label}: {a.best.values(a.metric)['value']:.4g}"
        lines.append("| " + " | ".join([a.envmap, a.scene, a.reference, *cells, best]) + " |")
    for name, message in errors.items():
        lines.append("| " + " | ".join([name, "—", "—", *(["—"] * len(tols)),
                                        f"error: {message}"]) + " |")
    return "\n".join(lines) + "\n"
