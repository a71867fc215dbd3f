"""``build_report``: measure a run and write its report directory atomically.

:func:`build_report` runs :func:`shref.measure.measure` on the
:class:`~shref.measure.RunSettings` (project exactly the lat-long Mitsuba renders, render
the two-seed reference with basis moments, measure every order) and
:func:`write_report` turns the :class:`~shref.measure.Measurement` into files, built in a
staging directory (:func:`shref._atomic.atomic_directory`) that replaces ``output_dir``
only when complete, so a failed run leaves no half-written report and keeps the previous
one.

Files of a report directory::

    index.html        self-contained HTML (images embedded)
    report.md         Markdown for terminals and PR comments
    metrics.json      all numbers (schema: shref/schemas/metrics.schema.json)
    coefficients.json the projected radiance SH (shref convention)
    png/              previews: envmap, references, per shown prediction its image and
                      error maps (``--images``), colour bars, plots
    exr/              linear float images: references (both seeds), normal, coverage,
                      SH per order, signed and relative error per order
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

from .._version import __version__
from ..envmap.base import EnvMap
from ..envmap.builtin import DEFAULT_ENVMAP
from ..envmap.imageio import write_exr
from ..errors import ShrefInputError
from ..measure import metrics as M
from ..measure.decision import decide_measurement
from ..measure.recommend import recommend, recommend_treated
from ..measure.run import Measurement, images_from_moments, measure
from ..measure.sequential import sampling_record
from ..measure.settings import RunSettings
from ..outputs import output_directory
from ..sh.coefficients import SHREF_CONVENTION
from . import images as I
from .html import render_html
from .markdown import render_markdown, summarise
from .plots import error_vs_order_png, error_vs_storage_png

__all__ = ["Report", "build_report", "write_report", "load_schema", "validate_metrics",
           "METRICS_FORMAT", "model_recommendation"]

METRICS_FORMAT = "shref.metrics/1"


@dataclasses.dataclass(frozen=True)
class Report:
    """A written report: its directory, files by role, and the ``metrics.json`` document."""

    output_dir: Path
    files: dict
    metrics: dict

    @property
    def recommended_order(self) -> int | None:
        """Smallest order within the tolerance, or None."""
        return self.metrics["recommendation"]["order"]

    @property
    def summary(self) -> str:
        """The one-paragraph summary (as in ``report.md``)."""
        return summarise(self.metrics)


def load_schema() -> dict:
    """The JSON Schema (draft 2020-12) of ``metrics.json``."""
    from importlib.resources import files

    text = files("shref").joinpath("schemas", "metrics.schema.json").read_text("utf-8")
    return json.loads(text)


def validate_metrics(doc: dict) -> None:
    """Raise ``jsonschema.ValidationError`` if ``doc`` does not follow the schema."""
    import jsonschema

    jsonschema.Draft202012Validator(load_schema()).validate(doc)


def build_report(settings: RunSettings | str, envmap: EnvMap | str | None = None, *,
                 output_dir, progress: bool = True, images: str = "key",
                 **fields) -> Report:
    """Measure ``settings`` and write the accuracy report to ``output_dir``.

    Parameters
    ----------
    settings
        The :class:`~shref.measure.RunSettings` of the run. The short form
        ``build_report(scene, envmap, orders=..., spp=..., resolution=..., ...)`` builds
        them from a scene, a map and any RunSettings fields as keywords.
    envmap
        A loaded :class:`~shref.envmap.base.EnvMap` to use instead of
        ``settings.envmap`` (e.g. one loaded with a frame), or a map spec (short form).
    output_dir
        Report directory; replaced whole on success, untouched on failure.
    progress
        Progress bars on stderr (silent when not a TTY).
    images
        Which predictions get images (:func:`write_report`): ``all``, ``key`` or ``none``.

    Returns
    -------
    Report
    """
    loaded = envmap if isinstance(envmap, EnvMap) else None
    if isinstance(settings, RunSettings):
        if fields or isinstance(envmap, str):
            raise TypeError("give RunSettings or scene/envmap/fields, not both")
    else:
        spec = envmap if isinstance(envmap, str) else (
            loaded.source if loaded is not None else DEFAULT_ENVMAP)
        if "orders" in fields:
            fields["orders"] = tuple(fields["orders"])
        settings = RunSettings(scene=str(settings), envmap=spec, **fields)
    if images not in I.IMAGES:  # before any work
        raise ShrefInputError(f"--images must be one of {', '.join(I.IMAGES)}, got {images!r}")
    started = time.perf_counter()
    measurement = measure(settings, envmap=loaded, progress=progress)
    return write_report(measurement, output_dir, started=started, images=images,
                        progress=progress)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _jsonable(value):
    """Metadata of the renderer made JSON-safe (arrays as lists, others as strings)."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist() if value.size <= 64 else f"array{list(value.shape)}"
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return str(value)
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return str(value)


def _recommendation_json(rec, reason: str) -> dict:
    return {"order": rec.order, "choice": rec.choice, "floats": rec.floats,
            "status": rec.status, "tolerance": rec.tolerance, "metric": rec.metric,
            "judged_by": rec.judged_by, "reference": rec.reference, "model": rec.model,
            "treatment": rec.treatment, "vertex_floats": rec.vertex_floats,
            "window": rec.window, "reason": reason}


def decision_reason(m: Measurement) -> str:
    """Why decisions judge against ``m.decision_reference`` (stated in every report)."""
    ref, asked = m.decision_reference, m.settings.reference
    if asked != "auto":
        return f"the {ref} reference, as asked (--reference {asked})"
    if m.render.occluded:
        return ("the shadowed reference: the scene shows occlusion (AO < 1 where the camera "
                "looks), so what users see is the shadowed image, not the unshadowed one SH "
                "represents")
    return ("the unshadowed reference: no sampled direction of the render was blocked (AO = 1 "
            "exactly: a convex view), so shadowed and unshadowed are the same light")


def occlusion_summary(m: Measurement) -> dict:
    """The ``occlusion`` block of metrics.json: AO statistics, treatments, pass and GI."""
    r = m.render
    sel = M.covered(r.mask)
    ao = None if r.ao is None else (r.ao[sel] / r.mask[sel]).astype(np.float64)
    return {"occluded": r.occluded, "decision_reference": m.decision_reference,
            "ao_mean": None if ao is None else float(ao.mean()),
            "ao_min": None if ao is None else float(ao.min()),
            "occluded_pixels": None if ao is None else float((ao < 1.0).mean()),
            "treatments": list(m.treatments),
            "transfer": None if m.transfer is None else _jsonable(
                {k: v for k, v in m.transfer.metadata.items() if k != "seeds"}),
            "gi": None if r.gi is None else _jsonable(
                {k: v for k, v in r.metadata.get("gi", {}).items() if k != "seeds"})}


def model_recommendation(m: Measurement):
    """The cheapest prediction of all (SH orders, lighting models and occlusion treatments,
    by floats per probe plus floats per vertex) within the settings' tolerance against the
    decision reference (:func:`~shref.measure.recommend.recommend_treated`); third-party
    bakes (``bake:...``) are judged, not candidates."""
    return recommend_treated(m)


def _per_model(m: Measurement) -> dict:
    out = {}
    for key, p in m.model_predictions().items():
        model = p.coefficients
        imaging = "basis moments" if images_from_moments(m.render, model) else "normal pass"
        out[key] = {"spec": key, "model": model.name, "label": model.label,
                    "title": model.title, "reference": model.citation,
                    "parameters": _jsonable(model.params), "floats": model.floats,
                    "packed_bytes": model.packed_bytes, "packing": model.packing,
                    "stored": model.STORED, "imaging": imaging,
                    "fit": _jsonable(model.provenance), "metrics": m.metrics[key]}
    return out


def metrics_document(m: Measurement) -> dict:
    """The ``metrics.json`` document of a measurement (without ``files`` and write times)."""
    s = m.settings
    family = m.sh_orders(s.window)  # the orders the report shows: windowed with --window
    rec = recommend(m)
    shown = rec.windowed if s.window is not None and rec.windowed is not None else rec
    w, h = m.render.resolution
    sampling = m.sampling or sampling_record(s, m.render)
    return {
        "format": METRICS_FORMAT,
        "shref_version": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "conventions": {
            "quantity": "E/pi",
            "quantity_meaning": "irradiance divided by pi: the radiance of a white "
                                "Lambertian surface (what the reference renders)",
            "frame": "Mitsuba 3 world frame (environment maps +Y up)",
            "sh_convention": {**SHREF_CONVENTION,
                              "world_to_basis": m.projection.world_to_basis.tolist()},
            "colour_space": "linear Rec.709 (sRGB primaries, D65)",
            "coverage_threshold": M.COVERAGE_THRESHOLD,
            "relative_floor": M.RELATIVE_FLOOR,
            "pixel_tolerance": M.PIXEL_TOLERANCE,
            "z_score": M.Z_SCORE,
            "exposure": f"Delta E and previews: scaled so the reference's "
                        f"{M.EXPOSURE_PERCENTILE:g}th-percentile luminance is Y=1 (L*=100); "
                        "negatives clamped to 0 for Delta E",
            "definitions": "shref.measure.metrics (docstrings) and docs/report.md",
        },
        "settings": _jsonable(s.to_json()),
        "scene": dict(m.render.metadata.get("scene") or {"name": Path(s.scene).stem}),
        "envmap": _jsonable(m.rendered.describe()),
        "projection": {"order": m.projection.order,
                       "function": "shref.project(RenderedMap.of(envmap)): the lat-long "
                                   "Mitsuba renders",
                       "window": s.window,
                       "provenance": _jsonable(m.projection.provenance)},
        "spp": int(sampling["spp"]),
        "sampling": sampling,
        "resolution": [int(w), int(h)],
        "orders": list(s.orders),
        "per_order": {str(o): {ref: m.metrics[p.key][ref] for ref in m.references}
                      for o, p in sorted(family.items())},
        "predictions": [{**p.describe(), "metrics": m.metrics[key]}
                        for key, p in m.predictions.items()],
        "per_model": _per_model(m),
        "model_recommendation": _recommendation_json(model_recommendation(m), decision_reason(m)),
        "treatments": {t: {str(o): {ref: m.metrics[p.key][ref] for ref in m.references}
                           for o, p in sorted(m.treated_orders(t, s.window).items())}
                       for t in m.treatments},
        "occlusion": occlusion_summary(m),
        "noise_floor": m.noise_floor,
        "recommendation": _recommendation_json(shown, decision_reason(m)),
        "answer": decide_measurement(m).to_json(),
        "timing": dict(m.timing),
        "render_metadata": _jsonable(m.render.metadata),
        **_bakes_json(m),
    }


def _bakes_json(m: Measurement) -> dict:
    """``{"bakes": [...]}`` for the third-party bakes of ``m`` (keys ``bake:...``), or {}."""
    bakes = []
    for key, p in m.predictions.items():
        if not key.startswith("bake:"):
            continue
        prov = p.coefficients.provenance
        bakes.append({"key": key, "label": p.label, "file": str(prov.get("bake_file", "")),
                      "convention": str(prov.get("convention", "shref")), "order": p.order,
                      "diagnosis": str(prov.get("diagnosis", "")),
                      "metrics": {ref: m.metrics[key][ref] for ref in m.references}})
    return {"bakes": bakes} if bakes else {}


def write_report(m: Measurement, output_dir, *, started: float | None = None,
                 images: str = "key", progress: bool = False) -> Report:
    """Write the report directory of measurement ``m`` atomically (module docstring).

    Parameters
    ----------
    m
        The measurement.
    output_dir
        Report directory; replaced whole on success, untouched on failure.
    started
        ``time.perf_counter()`` when the run began (for ``timing.total_s``).
    images
        Which predictions get images (PNG previews and error maps; EXR besides the SH
        orders and lighting models): ``all``, ``key`` (those a reader needs: the answer's
        and the recommendations' choices and each family's best,
        :func:`~shref.report.images.key_predictions`) or ``none``.
    progress
        Progress bars on stderr (shown only on a terminal).
    """
    from tqdm import tqdm

    if images not in I.IMAGES:
        raise ShrefInputError(f"--images must be one of {', '.join(I.IMAGES)}, got {images!r}")
    started = time.perf_counter() if started is None else started
    t_write = time.perf_counter()
    with tqdm(total=5, desc="writing report", unit="step", file=sys.stderr, leave=False,
              disable=not progress or not sys.stderr.isatty()) as bar:
        bar.set_postfix_str("images")
        doc = metrics_document(m)
        shown = I.shown_predictions(m, doc, images)
        png, exr, scales = I.report_images(m, shown, family=m.sh_orders(m.settings.window),
                                           progress=progress)
        files = {"html": "index.html", "markdown": "report.md", "metrics": "metrics.json",
                 "coefficients": "coefficients.json"}
        files.update({f"png/{role}": "png/" + role.replace("/", "_") + ".png" for role in png})
        files.update({f"exr/{name}": f"exr/{name}.exr" for name in exr})
        files["png/plot"] = "png/error_vs_order.png"
        files["png/storage"] = "png/error_vs_storage.png"
        doc["files"] = files
        bar.update(1)
        bar.set_postfix_str("plots")
        png["plot"] = error_vs_order_png(doc)
        png["storage"] = error_vs_storage_png(doc)
        bar.update(1)

        with output_directory(output_dir, command="report") as stage:
            stage.chmod(0o777 & ~_umask())  # mkdtemp makes it 0700; a report is for sharing
            (stage / "png").mkdir()
            (stage / "exr").mkdir()
            bar.set_postfix_str("files")
            for role, data in png.items():
                (stage / files[f"png/{role}"]).write_bytes(data)
            for name, pixels in tqdm(exr.items(), desc="report EXR", unit="image",
                                     file=sys.stderr, leave=False,
                                     disable=not progress or not sys.stderr.isatty()):
                write_exr(stage / files[f"exr/{name}"], np.asarray(pixels, np.float32))
            m.projection.save(stage / "coefficients.json")
            bar.update(1)
            bar.set_postfix_str("checking metrics.json")
            # validated with the timing still to come (numbers of the same schema), so that
            # write_s includes the check; an invalid document never reaches disk
            doc["timing"] = {**doc["timing"], "write_s": 0.0, "total_s": 0.0}
            validate_metrics(doc)
            bar.update(1)
            bar.set_postfix_str("pages")
            now = time.perf_counter()
            doc["timing"] = {**doc["timing"], "write_s": now - t_write, "total_s": now - started}
            (stage / "metrics.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n",
                                                encoding="utf-8")
            (stage / "report.md").write_text(render_markdown(doc), encoding="utf-8")
            (stage / "index.html").write_text(render_html(doc, png, shown, scales),
                                              encoding="utf-8")
            bar.update(1)
    out = Path(output_dir)
    return Report(out, {role: out / rel for role, rel in files.items()}, doc)
