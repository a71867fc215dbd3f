"""Short metric names for gate files, ``shref recommend --metric`` and sweeps.

Every metric is "lower is better", a non-negative number, and defined once in
:mod:`shref.measure.metrics`; this module only names them (:data:`METRICS`):

=================  ==========================================================================
``rel_rmse``       noise-corrected relative RMSE (point estimate, reference noise removed)
``rel_rmse_upper`` its upper confidence bound (z = 2): what can be *guaranteed*
``rel_rmse_plain`` relative RMSE against the mean of the two renders (noise included)
``mean_rel``       mean per-pixel relative error
``p95_rel``        95th percentile of the per-pixel relative error
``p99_rel``        99th percentile of the per-pixel relative error
``max_rel``        maximum per-pixel relative error
``max_abs_peak``   maximum absolute error as a fraction of the reference's peak
``beyond_tol``     fraction of pixels whose relative error exceeds 5 %
``delta_e``        mean CIEDE2000 ΔE (after the report's exposure normalisation)
``delta_e_p95``    95th percentile of CIEDE2000 ΔE
``ringing``        max(0, -min reconstructed value / peak): negative irradiance
=================  ==========================================================================
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..errors import ShrefInputError
from ..registry import Registry

__all__ = ["METRICS", "metric_value", "JUDGED_BY", "UNITS", "check_tolerance"]

#: short name -> function of one ``error_metrics`` result dict
METRICS: Registry[Callable[[dict], float]] = Registry("metric", {
    "rel_rmse": lambda m: m["noise_corrected"]["relative_rmse"],
    "rel_rmse_upper": lambda m: m["noise_corrected"]["relative_rmse_upper_bound"],
    "rel_rmse_plain": lambda m: m["plain"]["relative_rmse"],
    "mean_rel": lambda m: m["plain"]["mean_abs_relative_error"],
    "p95_rel": lambda m: m["plain"]["p95_relative_error"],
    "p99_rel": lambda m: m["plain"]["p99_relative_error"],
    "max_rel": lambda m: m["plain"]["max_relative_error"],
    "max_abs_peak": lambda m: m["plain"]["max_abs_error_over_peak"],
    "beyond_tol": lambda m: m["plain"]["fraction_beyond_tolerance"],
    "delta_e": lambda m: m["plain"]["delta_e_mean"],
    "delta_e_p95": lambda m: m["plain"]["delta_e_p95"],
    "ringing": lambda m: max(0.0, -m["plain"]["min_value_over_peak"]),
})

#: A metric -> the one decisions compare with a tolerance: the noise-corrected RMSE is
#: judged by its upper confidence bound, so reference noise never makes an error look
#: small enough (:mod:`shref.measure.recommend`); every other metric by itself.
JUDGED_BY = {"rel_rmse": "rel_rmse_upper"}

#: Metrics with a confidence interval (the noise-corrected relative RMSE's bounds at z):
#: the only ones a decision can be certified on, and so stop sequential sampling.
INTERVAL_METRICS = ("rel_rmse", "rel_rmse_upper")


def metric_value(name: str, metrics: dict) -> float:
    """Value of metric ``name`` from an ``error_metrics`` dict (UnknownNameError if unknown)."""
    return float(METRICS[name](metrics))


#: Metrics that are not a fraction, -> their unit; every other metric is a fraction of the
#: reference (0.05 = 5 %), so its tolerance is at most 1.
UNITS = {"delta_e": "CIEDE2000 ΔE", "delta_e_p95": "CIEDE2000 ΔE"}


def check_tolerance(value, metric: str = "rel_rmse", *, what: str = "tolerance",
                    zero: bool = False) -> float:
    """``value`` as the largest accepted value of ``metric``, or ``ShrefInputError``.

    A tolerance is a finite number > 0 (>= 0 with ``zero``, e.g. a gate on ``ringing``),
    in the metric's unit: a fraction for every metric but those of :data:`UNITS`, so a
    value above 1 is refused ("5 % is 0.05") rather than read as 500 %.
    """
    METRICS.validate(metric)
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (value >= 0 if zero else value > 0):  # NaN included
        raise ShrefInputError(f"{what} must be {'non-negative' if zero else 'positive'}, "
                              f"got {value!r}")
    if metric not in UNITS and value > 1:
        raise ShrefInputError(f"{what} {value:g} is above 1: {metric} is a fraction of the "
                              "reference, so 5 % is 0.05")
    if not math.isfinite(value):
        raise ShrefInputError(f"{what} must be finite, got {value!r}")
    return float(value)
