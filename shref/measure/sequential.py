"""Sequential sampling (``spp = "auto"``): add reference samples until the run has decided.

A run's decisions are statements about its predictions' errors against the reference,
each certified at z = :data:`~shref.measure.metrics.Z_SCORE` by the noise-corrected
metrics' confidence intervals (:mod:`shref.measure.decision`). A decision is **open**
while more samples could still change it: a tolerance row that needs more samples, or
one whose answer a cheaper candidate, still straddling the tolerance, could take
(:attr:`~shref.measure.decision.Row.open`). ``shref gate`` passes its own checks instead
(:func:`shref.decide.gate`), each open while its tolerance lies inside the interval.

The loop (:func:`shref.measure.run.measure`):

1. render both seeds at :data:`START_SPP` and measure every prediction;
2. stop when nothing is open (``decided``); else choose the next total spp
   (:func:`next_round`): the largest spp any open decision needs, estimated as the
   decision module's advice does (the interval's half-width shrinking as 1/sqrt(spp)),
   kept within [2x, 8x] the current total (doubling at least so that the number of rounds
   stays logarithmic; at most 8x so that one optimistic estimate does not overshoot) and
   within ``max_spp``;
3. stop instead when ``max_spp`` is reached (``max-spp``) or when the next round, at this
   run's measured speed, would end past ``time_budget`` (``time-budget``);
4. render the extra samples (:func:`~shref.reference.render.extend_reference`: both
   seeds' streams continue, so the two renders stay independent and the noise
   correction and its bounds hold) and measure again.

Every round's render is cached under its schedule, so a rerun replays the same rounds from
the cache. The record (:func:`sampling_record`) says what was spent and why it stopped,
and lists the decisions still open when it stopped on a budget.

Optional stopping and confidence: the intervals are recomputed after each round, so a run
that stops at the first round where everything is certified looks at its data more than
once. With rounds growing geometrically (at least 2x) there are few looks (6 from 16 to
1024 spp), and z = 3 is kept per look: a union bound over 6 looks keeps the chance of
any wrong certification below 6 x 0.13 % = 0.8 % per decision (one-sided 0.13 % at z = 3).
"""

from __future__ import annotations

from .decision import decide_measurement, spp_to_decide

__all__ = ["START_SPP", "FALLBACK_SPP", "GROWTH", "STOPPED", "pending_decisions", "next_round",
           "sampling_record"]

#: spp per render of the first round: enough for per-pixel variance estimates (15 degrees
#: of freedom) and, with the ``cv`` estimator, enough to decide a convex scene outright.
START_SPP = 16
#: spp per render when ``spp = "auto"`` meets a metric with no confidence interval (nothing
#: can be certified, so nothing stops a sequence): the fixed default of earlier releases.
FALLBACK_SPP = 256
#: Bounds of the growth of the total spp from one round to the next.
GROWTH = (2, 8)
#: Why a sequential run stopped.
STOPPED = {
    "decided": "every decision of the run is resolved at the stated z",
    "max-spp": "the next round would pass max_spp with decisions still open",
    "time-budget": "the next round would end past the time budget with decisions open",
}


def pending_decisions(measurement) -> list[dict]:
    """The open decisions of ``measurement``'s answer (its ladder, its reference): per
    open (tolerance, candidate), what it is and the spp that would decide it (None when
    the estimate is unavailable)."""
    answer = decide_measurement(measurement)
    spp = int(measurement.render.metadata["spp"])
    out = []
    for row in answer.rows:
        candidates = list(row.open)
        if row.status == "needs_more_samples" and not candidates:
            candidates = [None]
        for c in candidates:
            out.append({"decision": f"<= {row.tolerance:g} {answer.metric}"
                        + ("" if c is None else f": {c.label}"),
                        "spp": None if c is None else spp_to_decide(c, row.tolerance, spp)})
    return out


def next_round(measurement, pending: list[dict], *, rounds: list[dict],
               elapsed: float) -> tuple[int | None, str]:
    """(extra spp of the next round, or None; why) for a sequential run at
    ``measurement`` with ``pending`` open decisions after ``elapsed`` seconds."""
    settings = measurement.settings
    if not pending:
        return None, "decided"
    spp = int(measurement.render.metadata["spp"])
    wanted = [p["spp"] for p in pending if p["spp"]]
    target = max(wanted) if wanted else GROWTH[1] * spp
    target = min(max(target, GROWTH[0] * spp), GROWTH[1] * spp, settings.max_spp)
    if target <= spp:
        return None, "max-spp"
    if settings.time_budget is not None:
        # this run's speed, from its last round: the seconds that grow with the samples
        # (the render and the occlusion pass of the new samples) per spp, and the rest
        # (measuring every prediction) once per round
        # (the warm renders' rate when known: a first round's sampling time is mostly
        # compiling kernels and loading the scene, which the next round does not repeat)
        last = rounds[-1]
        per_spp = last.get("warm_s_per_spp") or last["sampling_s"] / max(1, last["added_spp"])
        fixed = max(0.0, last["round_s"] - last["sampling_s"])
        if elapsed + per_spp * (target - spp) + fixed > settings.time_budget:
            return None, "time-budget"
    return target - spp, "more samples"


def sampling_record(settings, render, *, rounds: list[dict] | None = None,
                    stopped: str | None = None, pending: list[dict] | None = None) -> dict:
    """What a run records of its sampling: the estimator, the spp spent per render and,
    for ``spp = "auto"``, the stopping rule, the rounds, why it stopped and what was left
    open (JSON)."""
    from .names import INTERVAL_METRICS

    meta = render.metadata
    out = {"estimator": meta.get("estimator", "plain"),
           "spp": int(meta.get("spp", settings.spp)),
           "renders": 2, "rule": "auto" if rounds is not None else "fixed"}
    if meta.get("control_order") is not None:
        out["control_order"] = meta["control_order"]
    if settings.sequential and rounds is None:
        out["why"] = (f"--spp auto stops on certified decisions, and {settings.metric} has no "
                      f"confidence interval (only {', '.join(INTERVAL_METRICS)}): a fixed "
                      f"{out['spp']} spp")
    if rounds is not None:
        out.update({
            "start_spp": START_SPP, "max_spp": settings.max_spp,
            "time_budget_s": settings.time_budget, "growth": list(GROWTH),
            "rounds": rounds or [], "stopped": stopped, "why": STOPPED.get(stopped, stopped),
            "open": list(pending or []) if stopped != "decided" else []})
    return out


def spent_words(sampling: dict) -> str:
    """One line: what a run spent on its reference and why it stopped."""
    base = (f"reference: {sampling['estimator']} estimator, {sampling['spp']} spp x 2"
            f" renders")
    if sampling.get("rule") != "auto":
        return base + (f" ({sampling['why']})" if "why" in sampling else " (fixed --spp)")
    rounds = " -> ".join(str(r["spp"]) for r in sampling["rounds"])
    stopped, left = sampling["stopped"], len(sampling["open"])
    if stopped == "decided":
        why = "every decision resolved"
    elif stopped == "max-spp":
        why = f"--max-spp {sampling['max_spp']} reached with {left} decision(s) open"
    else:
        why = (f"--time-budget {sampling['time_budget_s']:g} s reached with {left} "
               f"decision(s) open")
    return f"{base}, --spp auto: rounds {rounds} spp; stopped: {why}"
