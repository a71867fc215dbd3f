"""``build_report``: project, render the reference, measure, and write the report atomically.

Pipeline (one direction): the environment map is projected with :func:`shref.project` on
``envmap.to_latlong()`` — the lat-long map Mitsuba's ``envmap`` emitter renders, so the SH
coefficients are the exact integrals of the very function in the reference (for an
analytic map this is its sampled lat-long, not the formula) — at the highest requested
order; :func:`shref.reference.render.render_reference` renders two seeds of the shadowed
and unshadowed reference and the SH basis moments with the same camera rays, from which
every order's SH image is exact (a windowed order uses its own window's coefficients,
:meth:`~shref.reference.render.ReferenceRender.sh_image`); :mod:`shref.report.metrics`
measures; the files are built in a staging directory
(:func:`shref._atomic.atomic_directory`) that replaces ``output_dir`` only when complete,
so a failed run leaves no half-written report and keeps the previous one.

Files of a report directory::

    index.html        self-contained HTML (images embedded)
    report.md         Markdown for terminals and PR comments
    metrics.json      all numbers (schema: shref/schemas/metrics.schema.json)
    coefficients.json the projected radiance SH (shref convention)
    png/              previews: envmap, references, SH per order, heatmaps, plot
    exr/              linear float images: references (both seeds), normal, coverage,
                      SH per order, signed and relative error per order
"""

from __future__ import annotations

import dataclasses
import datetime
import json
import os
import time
from pathlib import Path

import numpy as np

from .._atomic import atomic_directory
from ..errors import ShrefInputError
from . import metrics as M

__all__ = ["Report", "build_report", "write_report", "load_schema", "validate_metrics",
           "METRICS_FORMAT"]

METRICS_FORMAT = "shref.metrics/1"


@dataclasses.dataclass(frozen=True)
class Report:
    """A written report: its directory, files by role, and the ``metrics.json`` document."""

    output_dir: Path
    files: dict
    metrics: dict

    @property
    def recommended_order(self) -> int | None:
        """Smallest order within the default tolerance, or None."""
        return self.metrics["recommendation"]["order"]

    @property
    def summary(self) -> str:
        """The one-paragraph summary (as in ``report.md``)."""
        from .markdown import summarise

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


def _check_orders(orders) -> list[int]:
    try:
        out = sorted({int(L) for L in orders})
    except (TypeError, ValueError):
        raise ShrefInputError(f"orders must be non-negative integers, got {orders!r}") from None
    if not out or out[0] < 0 or any(int(L) != L for L in orders):
        raise ShrefInputError(f"orders must be non-negative integers, got {orders!r}")
    return out


def _progress(enabled: bool, total: int):
    import sys

    from tqdm import tqdm

    return tqdm(total=total, desc="report", unit="step", file=sys.stderr, leave=False,
                disable=not enabled or not sys.stderr.isatty())


def build_report(scene, envmap, *, orders, spp: int, resolution, window=None, output_dir,
                 progress: bool = True, tolerance: float = M.DEFAULT_TOLERANCE,
                 seed: int = 0, cache: bool = True) -> Report:
    """Project ``envmap``, render ``scene`` under it, and write the accuracy report.

    Parameters
    ----------
    scene
        What :func:`~shref.reference.render.render_reference` accepts (a scene name such
        as ``"sphere"`` or a scene file).
    envmap
        An :class:`~shref.envmap.base.EnvMap` or a spec for :func:`shref.load_envmap`.
    orders
        SH orders to evaluate; projection is at ``max(orders)`` and lower orders are its
        truncations.
    spp
        Samples per pixel of each of the two reference seeds.
    resolution
        ``(width, height)`` in pixels.
    window
        Optional window against ringing (see :func:`shref.project`): order L is then
        ``project(..., L, window=window)`` (a window depends on its order), its image
        computed exactly from the render's basis moments
        (:meth:`~shref.reference.render.ReferenceRender.sh_image`).
    output_dir
        Report directory; replaced whole on success, untouched on failure.
    progress
        Progress bars on stderr (silent when not a TTY).
    tolerance, seed
        Tolerance of the recommendation (:func:`~shref.report.metrics.recommend_order`)
        and the first reference seed.
    cache
        Reuse a stored reference render with the same inputs (:mod:`shref.reference.cache`).

    Returns
    -------
    Report
    """
    from ..envmap import EnvMap, load_envmap
    from ..sh import project

    orders = _check_orders(orders)
    if isinstance(envmap, str):
        envmap = load_envmap(envmap)
    if not isinstance(envmap, EnvMap):
        raise ShrefInputError(f"envmap must be an EnvMap or a spec string, got {envmap!r}")
    if int(spp) < 1:
        raise ShrefInputError(f"spp must be >= 1, got {spp}")
    w, h = (int(x) for x in resolution)
    if w < 1 or h < 1:
        raise ShrefInputError(f"resolution must be positive, got {w}x{h}")
    t0 = time.perf_counter()
    with _progress(progress, 2) as bar:
        bar.set_description("projecting")
        latlong = envmap.to_latlong()
        try:
            by_order = {L: project(latlong, L, window=window) for L in orders} if window \
                else {}
        except ImportError as exc:
            raise ShrefInputError(f"window {window!r} is not available: {exc}") from None
        sh = by_order[orders[-1]] if window else project(latlong, orders[-1])
        bar.update()
        t1 = time.perf_counter()
        bar.set_description("rendering")
        from ..reference.render import render_reference

        # A window depends on the order it is designed for, so windowed order L is not a
        # truncation of windowed order max(orders): each order's image is computed from
        # the basis moments with its own coefficients (exact, same pixel filtering).
        render = render_reference(scene, envmap, None if window else sh,
                                  orders=[] if window else orders, basis_order=orders[-1],
                                  spp=int(spp), resolution=(w, h), seed=seed, cache=cache,
                                  progress=progress)
        if window:
            images = {L: np.ascontiguousarray(render.sh_image(c), dtype=np.float32)
                      for L, c in by_order.items()}
            render = dataclasses.replace(render, sh=images,
                                         metadata={**render.metadata, "orders": orders})
        bar.update()
    t2 = time.perf_counter()
    timing = {"project_s": t1 - t0, "render_s": t2 - t1}
    return write_report(render, sh, envmap, scene=scene, orders=orders, spp=int(spp),
                        window=window, output_dir=output_dir, timing=timing,
                        tolerance=tolerance, started=t0)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _scene_description(scene, render) -> dict:
    meta = getattr(render, "metadata", {}) or {}
    if isinstance(meta.get("scene"), dict) and "name" in meta["scene"]:
        return dict(meta["scene"])
    name = Path(str(scene)).stem if isinstance(scene, (str, Path)) else type(scene).__name__
    return {"name": name, "source": str(scene)}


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


def write_report(render, sh, envmap, *, scene, orders, spp, window, output_dir, timing,
                 tolerance=M.DEFAULT_TOLERANCE, started=None) -> Report:
    """Measure ``render`` and write the report directory atomically (see module docstring).

    ``render`` is a :class:`~shref.reference.render.ReferenceRender` (or any object with
    its fields); ``sh`` the projected radiance coefficients; ``timing`` the seconds spent
    so far (``project_s``, ``render_s``).
    """
    from .. import __version__
    from ..envmap.imageio import write_exr
    from ..sh.coefficients import SHREF_CONVENTION
    from . import images as I
    from .html import render_html
    from .markdown import render_markdown
    from .plots import error_vs_order_png

    started = time.perf_counter() if started is None else started
    t_metrics = time.perf_counter()
    if not M.covered(render.mask).any():
        raise ShrefInputError(
            f"the scene {scene!r} shows no object at {render.mask.shape[1]}x"
            f"{render.mask.shape[0]}: no fully covered pixels to measure")
    measured = M.order_metrics(render, orders=orders)
    recommendation = M.recommend_order(measured["orders"], tolerance=tolerance)
    timing = {**timing, "metrics_s": time.perf_counter() - t_metrics}

    t_write = time.perf_counter()
    png, exr = I.report_images(render, envmap, orders)
    files = {"html": "index.html", "markdown": "report.md", "metrics": "metrics.json",
             "coefficients": "coefficients.json"}
    files.update({f"png/{role}": "png/" + role.replace("/", "_") + ".png" for role in png})
    files.update({f"exr/{name}": f"exr/{name}.exr" for name in exr})
    files["png/plot"] = "png/error_vs_order.png"

    w, h = render.mask.shape[1], render.mask.shape[0]
    doc = {
        "format": METRICS_FORMAT,
        "shref_version": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "conventions": {
            "quantity": "E/pi",
            "quantity_meaning": "irradiance divided by pi: the radiance of a white "
                                "Lambertian surface (what the reference renders)",
            "frame": "Mitsuba 3 world frame (environment maps +Y up)",
            "sh_convention": {**SHREF_CONVENTION, "world_to_basis": sh.world_to_basis.tolist()},
            "colour_space": "linear Rec.709 (sRGB primaries, D65)",
            "coverage_threshold": M.COVERAGE_THRESHOLD,
            "relative_floor": M.RELATIVE_FLOOR,
            "pixel_tolerance": M.PIXEL_TOLERANCE,
            "z_score": M.Z_SCORE,
            "exposure": f"Delta E and previews: scaled so the reference's "
                        f"{M.EXPOSURE_PERCENTILE:g}th-percentile luminance is Y=1 (L*=100); "
                        "negatives clamped to 0 for Delta E",
            "definitions": "shref.report.metrics (docstrings) and docs/report.md",
        },
        "scene": _scene_description(scene, render),
        "envmap": _jsonable(envmap.describe()),
        "projection": {"order": sh.order, "function": "shref.project(envmap.to_latlong())",
                       "window": None if window is None else str(window),
                       "provenance": _jsonable(sh.provenance)},
        "spp": int(spp),
        "resolution": [int(w), int(h)],
        "orders": list(orders),
        "per_order": measured["orders"],
        "noise_floor": measured["noise_floor"],
        "recommendation": recommendation,
        "timing": timing,
        "render_metadata": _jsonable(getattr(render, "metadata", {}) or {}),
        "files": files,
    }
    png["plot"] = error_vs_order_png({**doc, "timing": {**timing, "total_s": 0.0}})

    with atomic_directory(output_dir) as stage:
        stage.chmod(0o777 & ~_umask())  # mkdtemp makes it 0700; a report is for sharing
        (stage / "png").mkdir()
        (stage / "exr").mkdir()
        for role, data in png.items():
            (stage / files[f"png/{role}"]).write_bytes(data)
        for name, pixels in exr.items():
            write_exr(stage / files[f"exr/{name}"], np.asarray(pixels, np.float32))
        sh.save(stage / "coefficients.json")
        now = time.perf_counter()
        doc["timing"] = {**timing, "write_s": now - t_write, "total_s": now - started}
        validate_metrics(doc)
        (stage / "metrics.json").write_text(json.dumps(doc, indent=1, allow_nan=False) + "\n",
                                            encoding="utf-8")
        (stage / "report.md").write_text(render_markdown(doc), encoding="utf-8")
        (stage / "index.html").write_text(render_html(doc, png), encoding="utf-8")
    out = Path(output_dir)
    return Report(out, {role: out / rel for role, rel in files.items()}, doc)

