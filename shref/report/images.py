"""Report images: tone-mapped previews and false-colour error heatmaps with colour bars.

Tone mapping (previews only, never metrics): linear Rec.709 is multiplied by an exposure
``k`` (by default the one of :func:`shref.measure.metrics.delta_e_2000`: the reference's
99th-percentile luminance becomes 1, shared by every image of a report so they compare
directly), clipped to [0, 1] and encoded with the sRGB transfer function (IEC 61966-2-1).

Heatmaps are drawn with matplotlib's object API (no pyplot state), uncovered pixels grey:

* signed error ``s - r`` (luminance) in units of the reference peak, diverging colour
  map, symmetric limits;
* relative error ``|s - r| / max(|r|, RELATIVE_FLOOR · peak)`` (largest channel), the
  per-pixel quantity of the metrics, sequential colour map from 0.

Both come from :class:`~shref.measure.metrics.PixelErrors`, computed once per prediction
and reference by the measurement and shared with its metrics.
"""

from __future__ import annotations

import io
import re

import numpy as np

from ..measure.metrics import EXPOSURE_PERCENTILE, covered, luminance

__all__ = [
    "exposure_for",
    "srgb_encode",
    "tone_map",
    "png_bytes",
    "heatmap_png",
    "envmap_preview",
    "report_images",
    "model_images",
    "model_slug",
]

#: Background of uncovered pixels in heatmaps (RGBA).
_BACKGROUND = (0.55, 0.55, 0.55, 1.0)


def exposure_for(reference: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Exposure k mapping the reference's 99th-percentile luminance to 1 (covered pixels)."""
    ref = np.asarray(reference, dtype=np.float64)
    y = luminance(ref[covered(mask)] if mask is not None else ref.reshape(-1, 3))
    y_p = float(np.percentile(y, EXPOSURE_PERCENTILE)) if y.size else 0.0
    return 1.0 / y_p if y_p > 0 else 1.0


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) of values in [0, 1]."""
    x = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def tone_map(rgb: np.ndarray, exposure: float) -> np.ndarray:
    """Linear Rec.709 (H, W, 3) -> 8-bit sRGB (H, W, 3) uint8 at ``exposure``."""
    return np.round(srgb_encode(np.asarray(rgb) * exposure) * 255.0).astype(np.uint8)


def png_bytes(image: np.ndarray) -> bytes:
    """Encode an (H, W, 3|4) uint8 image as PNG."""
    from matplotlib.image import imsave

    buf = io.BytesIO()
    imsave(buf, np.ascontiguousarray(image), format="png")
    return buf.getvalue()


def heatmap_png(values: np.ndarray, *, kind: str, limit: float, title: str,
                label: str) -> bytes:
    """A false-colour (H, W) map with a colour bar, as PNG bytes.

    ``kind`` is ``"signed"`` (diverging, [-limit, limit]) or ``"relative"`` (sequential,
    [0, limit]); NaN pixels are drawn grey.
    """
    from matplotlib import colormaps
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if kind == "signed":
        cmap, vmin, vmax = colormaps["RdBu_r"], -limit, limit
    elif kind == "relative":
        cmap, vmin, vmax = colormaps["magma"], 0.0, limit
    else:
        raise ValueError(f"kind must be 'signed' or 'relative', got {kind!r}")
    cmap = cmap.with_extremes(bad=_BACKGROUND)
    h, w = values.shape
    fig = Figure(figsize=(4.2, 3.6 * h / w + 0.4), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    im = ax.imshow(np.ma.masked_invalid(values), cmap=cmap, vmin=vmin, vmax=vmax,
                   interpolation="nearest")
    ax.set_title(title, fontsize=9)
    ax.set_axis_off()
    bar = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    bar.set_label(label, fontsize=8)
    bar.ax.tick_params(labelsize=7)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight")
    return buf.getvalue()


def envmap_preview(envmap, *, width: int = 512) -> np.ndarray:
    """8-bit preview of the lat-long map Mitsuba renders, box-downsampled to ``width``.

    Exposure: its 99th-percentile luminance maps to 1 (a sun saturates, the sky shows).
    """
    data = np.asarray(envmap.to_latlong().data, dtype=np.float64)
    h, w = data.shape[:2]
    f = max(1, w // width)
    hh, ww = (h // f) * f, (w // f) * f
    small = data[:hh, :ww].reshape(hh // f, f, ww // f, f, 3).mean(axis=(1, 3))
    return tone_map(small, exposure_for(small))


def _self_shadowed(render) -> bool:
    """True if the shadowed reference differs from the unshadowed beyond float32 rounding
    (a convex object does not shadow itself: then no separate shadowed error maps)."""
    gap = float(np.abs(render.shadowed - render.unshadowed).max())
    return gap > 1e-5 * max(float(np.abs(render.unshadowed).max()), 1e-30)


def model_slug(key: str) -> str:
    """A file-name-safe form of a model spec (``sg?fit=nnls`` -> ``sg_fit_nnls``)."""
    return re.sub(r"[^A-Za-z0-9.-]+", "_", key).strip("_")


def _error_maps(measurement, key: str, name: str, title: str) -> tuple[bytes, bytes, dict]:
    """(signed PNG, relative PNG, EXR arrays) of prediction ``key`` against ``name``."""
    errors = measurement.pixel_errors(key, name)
    signed = luminance(errors.signed) / errors.peak
    signed[~errors.covered] = np.nan
    rel = errors.relative
    signed_png = heatmap_png(
        signed, kind="signed", limit=max(float(np.nanpercentile(np.abs(signed), 99.5)), 1e-4),
        title=f"{title}: signed error vs {name}", label="(s − r) / peak, luminance")
    relative_png = heatmap_png(
        rel, kind="relative", limit=max(float(np.nanpercentile(rel, 99.5)), 1e-4),
        title=f"{title}: relative error vs {name}",
        label="|s − r| / max(r, 1% peak), max channel")
    exr = {"signed": errors.signed,
           "relative": np.repeat(np.nan_to_num(rel)[..., None], 3, axis=-1)}
    return signed_png, relative_png, exr


def model_images(measurement, predictions: dict) -> tuple[dict, dict]:
    """PNG and EXR images of the lighting models' predictions (key -> Prediction).

    Roles ``model/SLUG`` (the reconstruction, at the report's shared exposure),
    ``model_signed/REF/SLUG`` and ``model_relative/REF/SLUG`` (REF as for the orders,
    :func:`report_images`); EXR ``model_SLUG``, ``model_error_signed_SLUG``,
    ``model_error_relative_SLUG`` (``_shadowed`` suffix against the shadowed reference),
    SLUG = :func:`model_slug` of the key.
    """
    render = measurement.render
    k = exposure_for(render.unshadowed.mean(axis=0), render.mask)
    refs = ["unshadowed"] + (["shadowed"] if _self_shadowed(render) else [])
    png, exr = {}, {}
    for key, pred in predictions.items():
        slug = model_slug(key)
        png[f"model/{slug}"] = png_bytes(tone_map(pred.image, k))
        exr[f"model_{slug}"] = pred.image
        for name in refs:
            signed_png, relative_png, maps = _error_maps(measurement, key, name, pred.label)
            png[f"model_signed/{name}/{slug}"] = signed_png
            png[f"model_relative/{name}/{slug}"] = relative_png
            sfx = "" if name == "unshadowed" else "_shadowed"
            exr[f"model_error_signed_{slug}{sfx}"] = maps["signed"]
            exr[f"model_error_relative_{slug}{sfx}"] = maps["relative"]
    return png, {name: np.asarray(v, np.float32) for name, v in exr.items()}


def report_images(measurement, predictions: dict) -> tuple[dict, dict]:
    """The PNG previews (bytes by role) and EXR images (float32 (H, W, 3) by name).

    ``predictions`` maps an order L to the :class:`~shref.measure.run.Prediction` shown
    for it. Roles: ``envmap``, ``reference_unshadowed``, ``reference_shadowed``, ``sh/L``,
    ``signed/REF/L``, ``relative/REF/L`` (REF ``unshadowed``, and ``shadowed`` when the
    scene shadows itself). EXR: both seeds of both references, ``normal``, ``coverage``,
    ``sh_L<L>``, ``error_signed_L<L>`` (s - r in E/π), ``error_relative_L<L>`` (replicated
    to RGB), with a ``_shadowed`` suffix against the shadowed reference. The errors are
    the measurement's own per-pixel errors (:meth:`~shref.measure.run.Measurement.pixel_errors`),
    the ones its metrics were computed from.
    """
    render = measurement.render
    mask = render.mask
    un_mean = render.unshadowed.mean(axis=0)
    sh_mean = render.shadowed.mean(axis=0)
    k = exposure_for(un_mean, mask)
    png = {
        "envmap": png_bytes(envmap_preview(measurement.rendered.latlong)),
        "reference_unshadowed": png_bytes(tone_map(un_mean, k)),
        "reference_shadowed": png_bytes(tone_map(sh_mean, k)),
    }
    if render.gi is not None:
        png["reference_gi"] = png_bytes(tone_map(render.gi.mean(axis=0), k))
    if render.ao is not None and render.occluded:
        ao = np.divide(render.ao, render.mask, out=np.zeros_like(render.ao),
                       where=render.mask > 0)
        png["ambient_occlusion"] = png_bytes(tone_map(np.repeat(ao[..., None], 3, -1), 1.0))
    exr = {
        "reference_unshadowed_seed0": render.unshadowed[0],
        "reference_unshadowed_seed1": render.unshadowed[1],
        "reference_shadowed_seed0": render.shadowed[0],
        "reference_shadowed_seed1": render.shadowed[1],
        "normal": render.normal,
        "coverage": np.repeat(np.asarray(mask, np.float32)[..., None], 3, axis=-1),
    }
    if render.gi is not None:
        exr["reference_gi_seed0"], exr["reference_gi_seed1"] = render.gi
    if render.ao is not None:
        exr["ambient_occlusion"] = np.repeat(np.asarray(render.ao)[..., None], 3, axis=-1)
        exr["bent_normal"] = render.bent_normal()
    refs = ["unshadowed"] + (["shadowed"] if _self_shadowed(render) else [])
    for L, pred in sorted(predictions.items()):
        s = pred.image
        png[f"sh/{L}"] = png_bytes(tone_map(s, k))
        exr[f"sh_L{L}"] = s
        for name in refs:
            errors = measurement.pixel_errors(pred.key, name)
            signed = luminance(errors.signed) / errors.peak
            signed[~errors.covered] = np.nan
            rel = errors.relative
            png[f"signed/{name}/{L}"] = heatmap_png(
                signed, kind="signed", limit=max(float(np.nanpercentile(np.abs(signed), 99.5)),
                                                 1e-4),
                title=f"order {L}: signed error vs {name}", label="(s − r) / peak, luminance")
            png[f"relative/{name}/{L}"] = heatmap_png(
                rel, kind="relative", limit=max(float(np.nanpercentile(rel, 99.5)), 1e-4),
                title=f"order {L}: relative error vs {name}",
                label="|s − r| / max(r, 1% peak), max channel")
            sfx = "" if name == "unshadowed" else "_shadowed"
            exr[f"error_signed_L{L}{sfx}"] = errors.signed
            exr[f"error_relative_L{L}{sfx}"] = np.repeat(np.nan_to_num(rel)[..., None], 3,
                                                         axis=-1)
    return png, {name: np.asarray(v, np.float32) for name, v in exr.items()}
