"""Order recommendation: the smallest SH order whose error meets a tolerance.

For each map (and scene) shref projects to ``max_order``, renders the reference once, and
measures every order 0..max_order (lower orders are truncations of the same projection).
The answer is the smallest order whose metric is within the tolerance, judged so that
reference noise cannot make an order look good enough:

* for ``rel_rmse`` (noise-corrected) the *upper confidence bound* must be <= tolerance;
* for the plain metrics (percentiles, max, ΔE) the value itself, which includes noise.

If no order is certified, the answer is ``"not_met"`` when the error is provably above
the tolerance at every order (for ``rel_rmse``: every lower confidence bound is above
it) and ``"needs_more_samples"`` when the tolerance lies within the reference's noise
(for ``rel_rmse``: some order's confidence interval contains it; for plain metrics: the
tolerance is below the value a *perfect* reconstruction would get, measured as one seed
against the mean of both) — shref then says to render more rather than guess.
"""

from __future__ import annotations

import dataclasses

__all__ = ["Recommendation", "recommend_from_metrics", "STATUSES"]

STATUSES = ("met", "not_met", "needs_more_samples")


@dataclasses.dataclass
class Recommendation:
    """The verdict for one map and scene."""

    envmap: str
    scene: str
    metric: str
    tolerance: float
    status: str
    order: int | None
    value_at_order: float | None
    value_at_order_2: float | None
    noise_floor: float
    values: dict  # order -> value
    windowed: Recommendation | None = None
    window: str | None = None

    def to_json(self) -> dict:
        """This recommendation as plain JSON types (the windowed one nested)."""
        out = {k: v for k, v in dataclasses.asdict(self).items() if k != "windowed"}
        out["values"] = {str(k): v for k, v in self.values.items()}
        if self.windowed is not None:
            out["windowed"] = self.windowed.to_json()
        return out

    @property
    def window_changes_answer(self) -> bool | None:
        """True/False when a windowed run was compared, None otherwise."""
        if self.windowed is None:
            return None
        return (self.windowed.status, self.windowed.order) != (self.status, self.order)


def recommend_from_metrics(per_order: dict, floor_metrics: dict, *, metric: str,
                           tolerance: float, envmap: str, scene: str) -> Recommendation:
    """Decide from per-order ``error_metrics`` dicts (keys: int order).

    ``floor_metrics`` is the ``error_metrics`` of a perfect reconstruction's stand-in (one
    reference seed against the mean of both), giving the plain metrics' noise floor; the
    noise-corrected metric's floor is its ``corrected_resolution`` passed in as
    ``floor_metrics["corrected_resolution"]``.
    """
    from .measure import METRICS, metric_value

    if metric not in METRICS:
        raise ValueError(f"unknown metric {metric!r}; choose one of {', '.join(METRICS)}")
    if not tolerance > 0:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    judged = "rel_rmse_upper" if metric == "rel_rmse" else metric
    values = {o: metric_value(metric, m) for o, m in sorted(per_order.items())}
    judged_values = {o: metric_value(judged, m) for o, m in sorted(per_order.items())}
    if metric in ("rel_rmse", "rel_rmse_upper"):
        floor = float(floor_metrics["corrected_resolution"])
    else:
        floor = metric_value(metric, floor_metrics)
    order = next((o for o, v in judged_values.items() if v <= tolerance), None)
    if metric in ("rel_rmse", "rel_rmse_upper"):
        # Not met for sure when every order's lower confidence bound is above tolerance;
        # otherwise the tolerance lies inside the noise band and more samples decide.
        lower = min(m["noise_corrected"]["relative_rmse_lower_bound"]
                    for m in per_order.values())
        unresolved = lower <= tolerance
    else:
        unresolved = tolerance <= floor
    if order is not None:
        status = "met"
    elif unresolved:
        status = "needs_more_samples"
    else:
        status = "not_met"
    return Recommendation(envmap=envmap, scene=scene, metric=metric, tolerance=tolerance,
                          status=status, order=order,
                          value_at_order=None if order is None else values[order],
                          value_at_order_2=values.get(2), noise_floor=floor, values=values)


def _render(scene, envmap, max_order, *, spp, resolution, progress):
    from ..reference.render import render_reference

    return render_reference(scene, envmap, None, basis_order=max_order, spp=spp,
                            resolution=resolution, seed=0, cache=True, progress=progress)


def _measure_orders(render, coefficients_by_order: dict, reference: str):
    """Per-order ``error_metrics`` and the noise-floor stand-in (see recommend_from_metrics)."""
    from ..report.metrics import error_metrics, noise_floor

    ref = render.unshadowed if reference == "unshadowed" else render.shadowed
    per_order = {o: error_metrics(render.sh_image(sh), ref[0], ref[1], render.mask)
                 for o, sh in coefficients_by_order.items()}
    floor = error_metrics(ref[0], ref[0], ref[1], render.mask)
    floor["corrected_resolution"] = noise_floor(ref[0], ref[1], render.mask)[
        "corrected_resolution"]
    return per_order, floor


def recommend(envmap_spec: str, *, scene: str = "sphere", tolerance: float,
              metric: str = "rel_rmse", window: str | None = "hann", max_order: int = 8,
              spp: int = 64, resolution=(96, 96), reference: str = "unshadowed",
              progress: bool = False) -> Recommendation:
    """Recommend an order for one map on one scene, and say whether ``window`` changes it.

    One reference render serves every order and the windowed comparison: SH images are
    exact sums over the render's basis moments. With a window, each order gets its own
    windowed projection (windows depend on the order).
    """
    from ..envmap import load_envmap
    from ..sh import project
    from ..sh.project import check_order

    max_order = check_order(max_order)
    envmap = load_envmap(envmap_spec)
    full = project(envmap.to_latlong(), max_order)
    render = _render(scene, envmap, max_order, spp=spp, resolution=resolution,
                     progress=progress)
    from ..report.metrics import check_measurable

    check_measurable(render, source=str(envmap_spec), references=(reference,))
    plain = {o: full.truncated(o) for o in range(max_order + 1)}
    per_order, floor = _measure_orders(render, plain, reference)
    rec = recommend_from_metrics(per_order, floor, metric=metric, tolerance=tolerance,
                                 envmap=str(envmap_spec), scene=str(scene))
    if window is not None:
        from ..sh.windows import apply_window

        windowed = {o: apply_window(sh, window) for o, sh in plain.items()}
        per_w, _ = _measure_orders(render, windowed, reference)
        rec.windowed = recommend_from_metrics(per_w, floor, metric=metric,
                                              tolerance=tolerance, envmap=str(envmap_spec),
                                              scene=str(scene))
        rec.window = window
    return rec


def recommend_table(recs: list, errors: dict) -> str:
    """Markdown table of recommendations (and of maps that could not be read)."""
    lines = ["| map | scene | status | order | value at order | value at order 2 | noise floor "
             "| windowed order | window changes answer |",
             "|---|---|---|---|---|---|---|---|---|"]

    def fmt(v):
        return "—" if v is None else f"{v:.4g}"

    for r in recs:
        w = r.windowed
        lines.append(
            f"| {r.envmap} | {r.scene} | {r.status} | {fmt(r.order)} | {fmt(r.value_at_order)} "
            f"| {fmt(r.value_at_order_2)} | {fmt(r.noise_floor)} | "
            f"{'—' if w is None else fmt(w.order)} | "
            f"{'—' if w is None else ('yes' if r.window_changes_answer else 'no')} |")
    for name, message in errors.items():
        lines.append(f"| {name} | — | error: {message} | — | — | — | — | — | — |")
    return "\n".join(lines) + "\n"
