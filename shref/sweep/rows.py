"""What a sweep stores of one :class:`~shref.measure.run.Measurement`: rows and noise floors.

One **row** per :class:`~shref.measure.run.Prediction` × reference (every reference of
:data:`~shref.reference.result.REFERENCES` the measurement judged against), built only
from what every prediction carries (``Prediction.describe()``: key, label, model, family,
order, window, treatment, floats), so lighting models and occlusion treatments added to
:func:`shref.measure.measure` appear in sweeps without a change here. A row holds

* the prediction's facts (:data:`PREDICTION_COLUMNS`; ``floats`` per probe and
  ``vertex_floats`` per vertex, what an occlusion treatment stores besides the probe);
* every metric of :data:`shref.measure.names.METRICS` by its short name (``rel_rmse``,
  ``rel_rmse_upper``, ``p99_rel``, ...), plus ``rel_rmse_lower`` and
  ``below_noise_floor`` of the noise-corrected estimate;
* ``metrics_json``: the whole :func:`~shref.measure.metrics.error_metrics` dict (every
  value, the recommender's input), and ``prediction_json``: ``describe()`` as JSON.

One **floor** per reference: the reference's noise floor
(:func:`~shref.measure.metrics.noise_floor`) and the metrics of a perfect prediction's
stand-in (``Measurement.floor_metrics``), which :func:`shref.measure.recommend_cheapest`
needs to tell "not met" from "needs more samples".

All images are E/π (the radiance of a white Lambertian surface), linear Rec.709, Mitsuba
world frame (+Y up); metrics are "lower is better".
"""

from __future__ import annotations

import json
import math

from ..measure.names import METRICS, metric_value

__all__ = ["PREDICTION_COLUMNS", "EXTRA_METRIC_COLUMNS", "metric_columns", "measurement_rows",
           "floor_rows", "to_json_text"]

#: prediction facts stored in every row (from ``Prediction.describe()``)
PREDICTION_COLUMNS = ("prediction", "label", "model", "family", "treatment", "order", "window",
                      "floats", "vertex_floats")

#: noise-corrected values beside the short-named metrics
EXTRA_METRIC_COLUMNS = ("rel_rmse_lower", "below_noise_floor")


def metric_columns() -> tuple[str, ...]:
    """The metric columns of a row: every name of ``METRICS``, then the extras."""
    return tuple(METRICS) + EXTRA_METRIC_COLUMNS


def _number(value):
    """A float for the database; NaN and infinities as None (SQL NULL)."""
    value = float(value)
    return value if math.isfinite(value) else None


def to_json_text(doc) -> str:
    """Compact JSON; floats written with ``repr`` so that they read back bit for bit."""
    return json.dumps(doc, separators=(",", ":"), allow_nan=True, default=_default)


def _default(value):
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def measurement_rows(m) -> list[dict]:
    """The rows of measurement ``m`` (module docstring), predictions in the order added."""
    rows = []
    for key, prediction in m.predictions.items():
        facts = prediction.describe()
        for reference, metrics in m.metrics[key].items():
            row = {"prediction": key, "label": facts.get("label", key),
                   "model": facts.get("model"), "family": facts.get("family"),
                   "treatment": facts.get("treatment", "none"), "order": facts.get("order"),
                   "window": facts.get("window"), "floats": facts.get("floats"),
                   "vertex_floats": facts.get("vertex_floats") or 0,
                   "reference": reference}
            for name in METRICS:
                row[name] = _number(metric_value(name, metrics))
            nc = metrics["noise_corrected"]
            row["rel_rmse_lower"] = _number(nc["relative_rmse_lower_bound"])
            row["below_noise_floor"] = int(bool(nc["below_noise_floor"]))
            row["metrics_json"] = to_json_text(metrics)
            row["prediction_json"] = to_json_text(facts)
            rows.append(row)
    return rows


def floor_rows(m) -> list[dict]:
    """One entry per reference: noise floor and perfect-prediction metrics of ``m``."""
    out = []
    for reference, floor in m.noise_floor.items():
        out.append({"reference": reference,
                    "noise_floor": _number(floor["relative_rmse_mean"]),
                    "corrected_resolution": _number(floor["corrected_resolution"]),
                    "noise_floor_json": to_json_text(floor),
                    "floor_metrics_json": to_json_text(m.floor_metrics[reference])})
    return out
