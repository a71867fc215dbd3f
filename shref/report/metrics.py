"""Error metrics of SH reconstructions against a two-seed Monte Carlo reference.

Every metric shref reports is defined here, once; ``docs/report.md`` and
``shref/schemas/metrics.schema.json`` point to these definitions.

Notation (all images are E/π, the radiance of a white Lambertian surface, linear Rec.709):

* ``s``: the SH reconstruction of one order, (H, W, 3);
* ``a``, ``b``: two reference renders with independent seeds, (H, W, 3) each, unbiased
  estimates of the true image ``μ``; ``r = (a + b) / 2`` is the reference a user would
  look at;
* the statistics run over *covered pixels*, those whose coverage (``mask``) is at least
  :data:`COVERAGE_THRESHOLD`: partly covered silhouette pixels blend the object with the
  black background and mix normals, so neither side is a single irradiance value there;
* ``peak`` is ``max(r)`` over covered pixels and channels.

Plain metrics (:func:`error_metrics`, key ``"plain"``) compare ``s`` with ``r``, so they
contain the reference's own noise. The noise-corrected estimate (key ``"noise_corrected"``)
removes it: for independent unbiased ``a`` and ``b``,
``E[(s - a)(s - b)] = (s - μ)²`` exactly, so ``Q = mean((s - a)(s - b))`` is an unbiased
estimate of the mean squared error of ``s`` against the truth, and
``D = mean(a b)`` an unbiased estimate of ``mean(μ²)``. The relative RMSE is
``sqrt(max(Q, 0) / D)``. Its standard error comes from the per-pixel spread of the
products (pixels are independent: the reference renderer uses a box pixel filter and an
independent sampler; the three channels of a pixel share samples, so they are summed into
one value per pixel before the spread is taken). An order whose ``Q`` is not significantly
above zero (``Q < z · SE(Q)``, one-sided, ``z`` = :data:`Z_SCORE`) is reported as
*below the noise floor*, with the upper confidence bound ``sqrt((max(Q, 0) + z SE) / D)``
as the statement that can be made about it.

The renderer's SH channel shares camera rays with ``a`` and ``b``; the correlation this
adds through the sample positions inside a pixel is of the order of E's variation across
one pixel, squared, over spp: negligible next to the sampling noise.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "COVERAGE_THRESHOLD",
    "Z_SCORE",
    "RELATIVE_FLOOR",
    "PIXEL_TOLERANCE",
    "DEFAULT_TOLERANCE",
    "DEFAULT_METRIC",
    "EXPOSURE_PERCENTILE",
    "covered",
    "luminance",
    "delta_e_2000",
    "error_metrics",
    "noise_floor",
    "order_metrics",
    "recommend_order",
]

#: Pixels with coverage at least this are "covered" (float32 coverage of an interior pixel
#: is 1 to rounding; silhouette pixels are fractional).
COVERAGE_THRESHOLD = 1.0 - 1e-4

#: One-sided z score of "significantly above the noise floor" (2.0: about 97.7 %).
Z_SCORE = 2.0

#: Per-pixel relative errors divide by ``max(|r|, RELATIVE_FLOOR · peak)``, so that pixels
#: the reference leaves (nearly) black (the night side under a sun) do not divide by ~0.
RELATIVE_FLOOR = 0.01

#: A pixel is "beyond tolerance" when its largest per-channel relative error exceeds this.
PIXEL_TOLERANCE = 0.05

#: Default tolerance of the recommendation, on :data:`DEFAULT_METRIC`.
DEFAULT_TOLERANCE = 0.01

#: The recommendation's metric: noise-corrected relative RMSE against the unshadowed
#: reference (SH truncation error), judged by its upper confidence bound.
DEFAULT_METRIC = "noise_corrected_relative_rmse_upper_bound"

#: Exposure for ΔE: both images are scaled so the reference's luminance at this percentile
#: (over covered pixels) becomes Y = 1, i.e. L* = 100 (diffuse white).
EXPOSURE_PERCENTILE = 99.0

#: Rec.709 / sRGB luminance weights (the Y row of the linear Rec.709 -> XYZ matrix, D65).
_LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def covered(mask: np.ndarray) -> np.ndarray:
    """Boolean (H, W) selection of fully covered pixels (see :data:`COVERAGE_THRESHOLD`)."""
    return np.asarray(mask) >= COVERAGE_THRESHOLD


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Relative luminance Y of linear Rec.709 RGB (..., 3) -> (...)."""
    return np.asarray(rgb, dtype=np.float64) @ _LUMINANCE


def delta_e_2000(estimate: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """CIEDE2000 ΔE per pixel of two linear Rec.709 images (N, 3), after exposure.

    Exposure normalisation: both images are multiplied by ``k = 1 / Y_p`` where ``Y_p`` is
    the reference's :data:`EXPOSURE_PERCENTILE`-th percentile luminance, so that the
    reference's bright end is diffuse white (Y = 1, L* = 100). Negative values (SH
    ringing) are clamped to 0 first: no display shows them, and ringing is reported
    separately (``min_value``). Then linear Rec.709 -> CIE XYZ (sRGB primaries, D65 white,
    no transfer function) -> CIE L*a*b* (D65) -> ΔE 2000 (colour-science).
    """
    import colour

    ref = np.asarray(reference, dtype=np.float64)
    est = np.asarray(estimate, dtype=np.float64)
    y_p = float(np.percentile(luminance(ref), EXPOSURE_PERCENTILE))
    k = 1.0 / y_p if y_p > 0 else 1.0
    labs = []
    for img in (est, ref):
        xyz = colour.RGB_to_XYZ(np.clip(img * k, 0.0, None), "sRGB", apply_cctf_decoding=False)
        labs.append(colour.XYZ_to_Lab(xyz))
    return np.asarray(colour.delta_E(labs[0], labs[1], method="CIE 2000"))


def _corrected(s: np.ndarray, a: np.ndarray, b: np.ndarray) -> dict:
    """Noise-corrected relative RMSE of ``s`` (N, 3) given independent references a, b."""
    n = s.shape[0]
    q_pixel = ((s - a) * (s - b)).sum(axis=1)  # channels of a pixel share samples
    q = float(q_pixel.mean()) / 3.0
    se = float(q_pixel.std(ddof=1)) / math.sqrt(n) / 3.0 if n > 1 else math.inf
    d = float((a * b).mean())
    if d <= 0:
        raise ValueError("the reference is black (mean(a*b) <= 0) over the covered pixels")
    below = q < Z_SCORE * se
    return {
        "relative_rmse": math.sqrt(max(q, 0.0) / d),
        "relative_mse": q / d,
        "relative_mse_standard_error": se / d,
        "relative_rmse_upper_bound": math.sqrt(max(q, 0.0) / d + Z_SCORE * se / d),
        "relative_rmse_lower_bound": math.sqrt(max(q - Z_SCORE * se, 0.0) / d),
        "below_noise_floor": bool(below),
        "status": "below_noise_floor" if below else "resolved",
    }


def error_metrics(estimate: np.ndarray, reference_a: np.ndarray, reference_b: np.ndarray,
                  mask: np.ndarray) -> dict:
    """All metrics of one reconstruction against one two-seed reference.

    Parameters
    ----------
    estimate
        (H, W, 3) SH reconstruction ``s``.
    reference_a, reference_b
        (H, W, 3) independent reference renders.
    mask
        (H, W) coverage in [0, 1].

    Returns
    -------
    dict
        ``{"plain": {...}, "noise_corrected": {...}}``. ``plain`` (against r = (a+b)/2):

        * ``relative_rmse``: sqrt(Σ (s - r)² / Σ r²) over covered pixels and channels;
        * ``mean_abs_relative_error``, ``p95_relative_error``, ``p99_relative_error``,
          ``max_relative_error``: statistics of the per-pixel relative error
          e = max_c |s_c - r_c| / max(|r_c|, RELATIVE_FLOOR · peak);
        * ``max_abs_error_over_peak``: max |s - r| / peak;
        * ``fraction_beyond_tolerance``: fraction of covered pixels with e > PIXEL_TOLERANCE;
        * ``delta_e_mean``, ``delta_e_p95``, ``delta_e_max``: CIEDE2000 (:func:`delta_e_2000`);
        * ``min_value``, ``min_value_over_peak``: the smallest reconstructed value
          (negative means ringing below zero).

        ``noise_corrected``: see the module docstring.
    """
    sel = covered(mask)
    n = int(sel.sum())
    if n == 0:
        raise ValueError("no covered pixels: the object is not visible in the render")
    s = np.asarray(estimate, dtype=np.float64)[sel]
    a = np.asarray(reference_a, dtype=np.float64)[sel]
    b = np.asarray(reference_b, dtype=np.float64)[sel]
    r = 0.5 * (a + b)
    peak = float(r.max())
    if peak <= 0:
        raise ValueError("the reference is black over the covered pixels")
    diff = s - r
    rel = (np.abs(diff) / np.maximum(np.abs(r), RELATIVE_FLOOR * peak)).max(axis=1)
    de = delta_e_2000(s, r)
    plain = {
        "relative_rmse": math.sqrt(float((diff**2).sum()) / float((r**2).sum())),
        "mean_abs_relative_error": float(rel.mean()),
        "p95_relative_error": float(np.percentile(rel, 95)),
        "p99_relative_error": float(np.percentile(rel, 99)),
        "max_relative_error": float(rel.max()),
        "max_abs_error_over_peak": float(np.abs(diff).max()) / peak,
        "fraction_beyond_tolerance": float((rel > PIXEL_TOLERANCE).mean()),
        "delta_e_mean": float(de.mean()),
        "delta_e_p95": float(np.percentile(de, 95)),
        "delta_e_max": float(de.max()),
        "min_value": float(s.min()),
        "min_value_over_peak": float(s.min()) / peak,
    }
    return {"plain": plain, "noise_corrected": _corrected(s, a, b)}


def noise_floor(reference_a: np.ndarray, reference_b: np.ndarray, mask: np.ndarray) -> dict:
    """The reference's own noise over covered pixels.

    ``v = (a - b)² / 2`` per pixel and channel is an unbiased estimate of the noise variance
    of one render; the average r = (a + b)/2 has half of it. Returns

    * ``relative_rmse_single``: sqrt(mean(v) / mean(a b)), one render's noise as a relative
      RMSE (what a plain metric of a perfect estimate against one render would show);
    * ``relative_rmse_mean``: the same for r (÷ √2), the floor of every ``plain`` relative
      RMSE;
    * ``corrected_resolution``: sqrt(z · SE(Q) / mean(a b)) for a perfect estimate, about
      the smallest relative RMSE the noise-corrected estimate can tell from zero at this
      spp (SE(Q) from the Gaussian fourth moment of a - b, channels fully correlated);
    * ``mean_relative_std_single``: mean over covered pixels of sqrt(v) / max(|r|, floor).
    """
    sel = covered(mask)
    a = np.asarray(reference_a, dtype=np.float64)[sel]
    b = np.asarray(reference_b, dtype=np.float64)[sel]
    if a.size == 0:
        raise ValueError("no covered pixels: the object is not visible in the render")
    r = 0.5 * (a + b)
    v = 0.5 * (a - b) ** 2
    d = float((a * b).mean())
    peak = float(r.max())
    # SE(Q) of a perfect estimate: Var(Σ_c n_a,c n_b,c) = (Σ_c σ_c²)² for channels whose
    # noise is fully correlated (a white surface: all channels share the samples), and
    # σ⁴ = E[v²]/3 for Gaussian noise (the fourth moment of a - b).
    v_pixel = v.sum(axis=1)
    se_perfect = math.sqrt(float((v_pixel**2).mean()) / 3.0 / v_pixel.size) / 3.0
    return {
        "relative_rmse_single": math.sqrt(float(v.mean()) / d),
        "relative_rmse_mean": math.sqrt(float(v.mean()) / d / 2.0),
        "corrected_resolution": math.sqrt(Z_SCORE * se_perfect / d),
        "mean_relative_std_single": float(
            (np.sqrt(v) / np.maximum(np.abs(r), RELATIVE_FLOOR * peak)).mean()),
        "covered_pixels": int(sel.sum()),
    }


def order_metrics(render, *, orders=None) -> dict:
    """Per-order metrics against both references of a ``ReferenceRender``.

    Returns ``{"orders": {str(order): {"unshadowed": ..., "shadowed": ...}},
    "noise_floor": {"unshadowed": ..., "shadowed": ...}}`` with the dictionaries of
    :func:`error_metrics` and :func:`noise_floor`.
    """
    orders = sorted(render.sh) if orders is None else list(orders)
    out = {}
    for order in orders:
        s = render.sh[order]
        out[str(order)] = {
            name: error_metrics(s, ref[0], ref[1], render.mask)
            for name, ref in (("unshadowed", render.unshadowed), ("shadowed", render.shadowed))
        }
    floor = {name: noise_floor(ref[0], ref[1], render.mask)
             for name, ref in (("unshadowed", render.unshadowed), ("shadowed", render.shadowed))}
    return {"orders": out, "noise_floor": floor}


def recommend_order(per_order: dict, *, tolerance: float = DEFAULT_TOLERANCE,
                    reference: str = "unshadowed") -> dict:
    """Smallest order whose noise-corrected relative RMSE is provably within ``tolerance``.

    "Provably": the upper confidence bound (``relative_rmse_upper_bound``) is at most
    ``tolerance``, so reference noise can never make an order look good enough. Against
    the unshadowed reference by default: that isolates SH truncation, which the order
    controls; shadowing is an error no order removes. ``order`` is None when no order
    qualifies (the tolerance is below the map's truncation error at the highest order, or
    below what the reference's noise can resolve: render with more spp).
    """
    if not 0 < tolerance:
        raise ValueError(f"tolerance must be positive, got {tolerance}")
    chosen = None
    for key in sorted(per_order, key=int):
        nc = per_order[key][reference]["noise_corrected"]
        if nc["relative_rmse_upper_bound"] <= tolerance:
            chosen = int(key)
            break
    return {"order": chosen, "tolerance": tolerance, "metric": DEFAULT_METRIC,
            "reference": reference}
