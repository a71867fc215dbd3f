"""Report images: tone-mapped previews and false-colour error maps on shared scales.

Tone mapping (previews only, never metrics): linear Rec.709 is multiplied by an exposure
``k`` (by default the one of :func:`shref.measure.metrics.delta_e_2000`: the reference's
99th-percentile luminance becomes 1, shared by every image of a report so they compare
directly), clipped to [0, 1] and encoded with the sRGB transfer function (IEC 61966-2-1).

Error maps are coloured arrays (no figure per map), uncovered pixels grey, on **one**
:class:`ErrorScale` per kind and reference shared by every prediction shown, so that
rows compare by eye; the page draws each scale's colour bar once:

* signed error ``s - r`` (luminance) in units of the reference peak, diverging colour
  map, symmetric logarithmic scale;
* relative error ``|s - r| / max(|r|, RELATIVE_FLOOR · peak)`` (largest channel), the
  per-pixel quantity of the metrics, sequential colour map, logarithmic scale.

Both come from :class:`~shref.measure.metrics.PixelErrors`, computed once per prediction
and reference by the measurement and shared with its metrics. Which predictions get
images: :func:`shown_predictions` (``--images``). PNGs are encoded in parallel
(:func:`shref.page.encode_pngs`).
"""

from __future__ import annotations

import dataclasses
import re

import numpy as np

from ..measure.metrics import EXPOSURE_PERCENTILE, covered, luminance
from ..models import LightingModel
from ..page import encode_pngs
from ..page import png_bytes as _page_png

__all__ = [
    "exposure_for",
    "srgb_encode",
    "tone_map",
    "png_bytes",
    "ErrorScale",
    "error_scales",
    "signed_map",
    "envmap_preview",
    "error_references",
    "key_predictions",
    "shown_predictions",
    "IMAGES",
    "report_images",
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
    """Encode an (H, W, 3|4) uint8 image as PNG (:func:`shref.page.png_bytes`)."""
    return _page_png(image)


@dataclasses.dataclass(frozen=True)
class ErrorScale:
    """One colour scale shared by every error map of one kind against one reference, so
    that maps of different predictions compare by eye.

    ``kind`` ``"signed"``: (s - r) / peak (luminance) on a symmetric logarithmic scale
    (diverging map, linear within ``±limit/1000``); ``"relative"``: the per-pixel
    relative error on a logarithmic scale from ``limit/1000`` to ``limit`` (sequential
    map). ``limit`` is the largest 99.5th percentile over the predictions shown.
    """

    kind: str
    reference: str
    limit: float

    def norm(self):
        from matplotlib.colors import LogNorm, SymLogNorm

        if self.kind == "signed":
            return SymLogNorm(linthresh=self.limit / DECADES, vmin=-self.limit,
                              vmax=self.limit, base=10)
        if self.kind == "relative":
            return LogNorm(vmin=self.limit / DECADES, vmax=self.limit, clip=True)
        raise ValueError(f"kind must be 'signed' or 'relative', got {self.kind!r}")

    def cmap(self):
        from matplotlib import colormaps

        name = "RdBu_r" if self.kind == "signed" else "magma"
        return colormaps[name].with_extremes(bad=_BACKGROUND)

    @property
    def label(self) -> str:
        return ("(s − r) / peak, luminance" if self.kind == "signed"
                else "|s − r| / max(r, 1% peak), max channel")

    def colourise(self, values: np.ndarray) -> np.ndarray:
        """(H, W) values -> (H, W, 4) uint8 RGBA; NaN (uncovered) grey."""
        v = np.ma.masked_invalid(np.asarray(values, np.float64))
        if self.kind == "relative":  # a log scale: zeros are the smallest colour
            v = np.ma.maximum(v, self.limit / DECADES)
        return self.cmap()(self.norm()(v), bytes=True)

    def strip(self, width: int = 256) -> np.ndarray:
        """(1, width, 4) uint8: the colour bar, low values left."""
        return self.cmap()(np.linspace(0.0, 1.0, width)[None, :], bytes=True)

    def ticks(self) -> list[tuple[float, str]]:
        """(position in [0, 1] along :meth:`strip`, label) at every decade of the scale."""
        norm = self.norm()
        top = self.limit
        if self.kind == "relative":
            values = [top / 10.0**i for i in range(int(round(np.log10(DECADES))), -1, -1)]
        else:
            values = [-top, -top / 100.0, 0.0, top / 100.0, top]
        return [(float(norm(v)), _tick(v, percent=self.kind == "relative")) for v in values]


def _tick(value: float, *, percent: bool) -> str:
    if value == 0:
        return "0"
    v = 100 * value if percent else value
    text = f"{v:.0f}" if abs(v) >= 10 else f"{v:.2g}"
    return f"{text} %" if percent else (text if v < 0 else "+" + text)


#: Decades of the logarithmic error scales below their limit.
DECADES = 1000.0


def signed_map(errors) -> np.ndarray:
    """(H, W) signed luminance error over the peak; NaN where uncovered."""
    signed = luminance(errors.signed) / errors.peak
    signed[~errors.covered] = np.nan
    return signed


def error_scales(measurement, references, keys) -> dict[tuple[str, str], ErrorScale]:
    """(kind, reference) -> the :class:`ErrorScale` shared by the maps of the predictions
    ``keys`` (those a page shows: its rows compare by eye)."""
    out = {}
    for ref in references:
        sig, rel = [], []
        for key in keys:
            e = measurement.pixel_errors(key, ref)
            sig.append(float(np.nanpercentile(np.abs(signed_map(e)), 99.5)))
            rel.append(float(np.nanpercentile(e.relative, 99.5)))
        out[("signed", ref)] = ErrorScale("signed", ref, max(max(sig, default=0.0), 1e-4))
        out[("relative", ref)] = ErrorScale("relative", ref, max(max(rel, default=0.0), 1e-3))
    return out


def envmap_preview(envmap, *, width: int = 512) -> np.ndarray:
    """8-bit preview of the lat-long map Mitsuba renders, box-downsampled to ``width``.

    Exposure: its 99th-percentile luminance maps to 1 (a sun saturates, the sky shows).
    """
    data = envmap.to_latlong().data
    h, w = data.shape[:2]
    f = max(1, w // width)
    hh, ww = (h // f) * f, (w // f) * f
    # one band of f rows at a time, widened to float64: no float64 copy of the whole map
    small = np.stack([data[r : r + f, :ww].astype(np.float64).reshape(f, ww // f, f, 3)
                      .mean(axis=(0, 2)) for r in range(0, hh, f)])
    return tone_map(small, exposure_for(small))


def _self_shadowed(render) -> bool:
    """True if the shadowed reference differs from the unshadowed beyond float32 rounding
    (a convex object does not shadow itself: then no separate shadowed error maps)."""
    gap = float(np.abs(render.shadowed - render.unshadowed).max())
    return gap > 1e-5 * max(float(np.abs(render.unshadowed).max()), 1e-30)


def model_slug(key: str) -> str:
    """A file-name-safe form of a prediction key (``sg?fit=nnls`` -> ``sg_fit_nnls``,
    ``sh:2|ao`` -> ``sh_2_ao``)."""
    return re.sub(r"[^A-Za-z0-9.-]+", "_", key).strip("_")


def error_references(measurement) -> list[str]:
    """The references error maps are drawn against: the decision reference first, then
    the unshadowed and shadowed ones it does not already cover (shadowed only where the
    scene shadows itself)."""
    refs = [measurement.decision_reference]
    for ref in ("unshadowed", "shadowed"):
        if ref not in refs and (ref == "unshadowed" or _self_shadowed(measurement.render)):
            refs.append(ref)
    return [r for r in refs if r in measurement.references]


def _judged(metrics: dict) -> float:
    nc = metrics["noise_corrected"]
    return nc["relative_rmse_upper_bound"] if nc["below_noise_floor"] else nc["relative_rmse"]


def key_predictions(measurement, doc: dict) -> dict[str, list[str]]:
    """key -> why a reader needs its images (``--images key``): the answer's choices,
    the recommendations, and each family's best against the decision reference."""
    why: dict[str, list[str]] = {}

    def add(key, reason):
        if key in measurement.predictions and reason not in why.setdefault(key, []):
            why[key].append(reason)

    answer = doc.get("answer") or {}
    for row in answer.get("rows", []):
        if row.get("choice"):
            add(row["choice"]["key"], f"answer ≤ {100 * row['tolerance']:g} %")
    if answer.get("best"):
        add(answer["best"]["key"], "best of all")
    for block in ("recommendation", "model_recommendation"):
        if (doc.get(block) or {}).get("choice"):
            add(doc[block]["choice"], "recommended")
    ref = measurement.decision_reference
    for family, preds in measurement.families().items():
        best = min(preds, key=lambda p: (_judged(measurement.metrics[p.key][ref]), p.floats))
        add(best.key, f"best of {family}")
    return why


#: What ``--images`` may ask for (:func:`shown_predictions`).
IMAGES = ("all", "key", "none")


def shown_predictions(measurement, doc: dict, images: str = "key") -> dict[str, list[str]]:
    """key -> reasons, of the predictions whose images a report shows, cheapest first
    (floats per probe plus per vertex): every one (``all``), those a reader needs
    (``key``, :func:`key_predictions`), or none (``none``)."""
    if images not in IMAGES:
        raise ValueError(f"images must be one of {IMAGES}, got {images!r}")
    if images == "none":
        return {}
    why = key_predictions(measurement, doc)
    preds = measurement.predictions
    position = {k: i for i, k in enumerate(preds)}
    keys = list(preds) if images == "all" else list(why)
    keys.sort(key=lambda k: (preds[k].floats + preds[k].vertex_floats, preds[k].floats,
                             position[k]))
    return {k: why.get(k, []) for k in keys}


def report_images(measurement, shown, *, family: dict | None = None,
                  progress: bool = False) -> tuple[dict, dict, dict]:
    """The PNG previews (bytes by role), EXR images (float32 (H, W, 3) by name) and
    error scales ((kind, reference) -> :class:`ErrorScale`).

    ``shown`` lists the keys of the predictions to image (:func:`shown_predictions`).
    PNG roles: ``envmap``, ``reference_unshadowed``, ``reference_shadowed`` (and
    ``reference_gi``, ``ambient_occlusion``); per shown prediction ``prediction/SLUG``
    (its image at the report's shared exposure), ``signed/REF/SLUG`` and
    ``relative/REF/SLUG`` (REF: :func:`error_references`, SLUG: :func:`model_slug` of its
    key), coloured on one :class:`ErrorScale` per kind and reference over the shown
    predictions; ``colourbar/KIND/REF`` the strip of each scale (its ticks:
    :meth:`ErrorScale.ticks`). Encoded in parallel
    (:func:`shref.page.encode_pngs`).

    EXR: both seeds of each reference, ``normal``, ``coverage`` (and
    ``ambient_occlusion``, ``bent_normal``); for every SH order of ``family`` (order ->
    prediction: the orders the report's tables show), every lighting model and every
    shown prediction, the image and its signed (s - r in E/π) and relative (replicated to
    RGB) errors: ``sh_L<L>``, ``error_signed_L<L>``, ``error_relative_L<L>`` for the
    orders, ``model_SLUG``, ``model_error_signed_SLUG``, ``model_error_relative_SLUG``
    for the others, with a ``_shadowed`` suffix against the shadowed reference. The
    errors are the measurement's own (:meth:`~shref.measure.run.Measurement.pixel_errors`),
    the ones its metrics were computed from.
    """
    render = measurement.render
    mask = render.mask
    un_mean = render.unshadowed.mean(axis=0)
    k = exposure_for(un_mean, mask)
    arrays = {
        "envmap": envmap_preview(measurement.rendered.latlong),
        "reference_unshadowed": tone_map(un_mean, k),
        "reference_shadowed": tone_map(render.shadowed.mean(axis=0), k),
    }
    if render.gi is not None:
        arrays["reference_gi"] = tone_map(render.gi.mean(axis=0), k)
    if render.ao is not None and render.occluded:
        ao = np.divide(render.ao, render.mask, out=np.zeros_like(render.ao),
                       where=render.mask > 0)
        arrays["ambient_occlusion"] = tone_map(np.repeat(ao[..., None], 3, -1), 1.0)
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
    refs = error_references(measurement)
    scales = error_scales(measurement, refs, shown) if shown else {}
    for key in shown:
        slug = model_slug(key)
        arrays[f"prediction/{slug}"] = tone_map(measurement.predictions[key].image, k)
        for ref in refs:
            errors = measurement.pixel_errors(key, ref)
            arrays[f"signed/{ref}/{slug}"] = scales[("signed", ref)].colourise(
                signed_map(errors))
            arrays[f"relative/{ref}/{slug}"] = scales[("relative", ref)].colourise(
                errors.relative)
    exr.update(_prediction_exr(measurement, shown, family or {}))
    for (kind, ref), scale in scales.items():
        arrays[f"colourbar/{kind}/{ref}"] = scale.strip()
    png = encode_pngs(arrays, progress=progress, desc="report images")
    return png, {name: np.asarray(v, np.float32) for name, v in exr.items()}, scales


def _prediction_exr(measurement, shown, family: dict) -> dict:
    """The EXR images of the predictions (:func:`report_images`)."""
    exr_refs = ["unshadowed"] + (["shadowed"] if _self_shadowed(measurement.render) else [])
    orders = {p.key: L for L, p in family.items()}
    models = [key for key, p in measurement.predictions.items()
              if isinstance(p.coefficients, LightingModel) and p.treatment == "none"]
    out = {}
    for key in dict.fromkeys([*sorted(orders, key=orders.get), *models, *shown]):
        L = orders.get(key)
        name, err = ((f"sh_L{L}", f"error_{{}}_L{L}") if L is not None else
                     (f"model_{model_slug(key)}", f"model_error_{{}}_{model_slug(key)}"))
        out[name] = measurement.predictions[key].image
        for ref in exr_refs:
            errors = measurement.pixel_errors(key, ref)
            sfx = "" if ref == "unshadowed" else "_shadowed"
            out[err.format("signed") + sfx] = errors.signed
            out[err.format("relative") + sfx] = np.repeat(
                np.nan_to_num(errors.relative)[..., None], 3, axis=-1)
    return out
