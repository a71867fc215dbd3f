"""Accuracy reports: per-order error of SH diffuse lighting against a Mitsuba reference.

``build_report(scene, envmap, orders=..., spp=..., resolution=..., output_dir=...)``
projects, renders, measures (:mod:`.metrics`) and writes HTML, Markdown, JSON and EXR.
"""

from .build import Report, build_report, load_schema, validate_metrics, write_report
from .metrics import DEFAULT_METRIC, DEFAULT_TOLERANCE, error_metrics, noise_floor, order_metrics

__all__ = [
    "Report",
    "build_report",
    "write_report",
    "load_schema",
    "validate_metrics",
    "error_metrics",
    "noise_floor",
    "order_metrics",
    "DEFAULT_TOLERANCE",
    "DEFAULT_METRIC",
]
