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

import dataclasses
import math

import numpy as np

__all__ = [
    "COVERAGE_THRESHOLD",
    "Z_SCORE",
    "RELATIVE_FLOOR",
    "PIXEL_TOLERANCE",
    "DEFAULT_TOLERANCE",
    "EXPOSURE_PERCENTILE",
    "covered",
    "luminance",
    "delta_e_2000",
    "error_metrics",
    "check_measurable",
    "noise_floor",
    "PixelErrors",
    "pixel_errors",
    "noise_corrected",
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

#: Default tolerance of recommendations: 1 % noise-corrected relative RMSE.
DEFAULT_TOLERANCE = 0.01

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


def noise_corrected(s: np.ndarray, a: np.ndarray, b: np.ndarray, *,
                    pair: tuple[np.ndarray, np.ndarray] | None = None) -> dict:
    """Noise-corrected relative RMSE of ``s`` (N, 3) given independent references a, b.

    ``pair``: for a prediction that is itself a Monte Carlo estimate (an occlusion
    treatment), its two estimates (s_a, s_b), s_a independent of b and s_b of a (s_a from
    the samples of render a's pixels, :mod:`shref.occlusion.transfer`): then
    Q = mean((s_a - a)(s_b - b)) has E[Q] = (E s - μ)² exactly, the prediction's own
    noise removed as the reference's is (its plain metrics use ``s`` = the mean).

    The estimate Q, its standard error, the z-sigma bounds and the noise-floor verdict of
    the module docstring. The standard error is the spread of the per-pixel products, so
    it also holds the pixel-to-pixel variation of the error itself: the bounds are exact
    (coverage Φ(z) = 97.7 % one-sided) when the error is comparable to the noise, and
    conservative when it is much larger (measured in tests/measure/test_bounds.py).
    """
    n = s.shape[0]
    if pair is None:
        q_pixel = ((s - a) * (s - b)).sum(axis=1)  # channels of a pixel share samples
    else:
        q_pixel = ((pair[0] - a) * (pair[1] - b)).sum(axis=1)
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


def check_measurable(render, *, source, references=("unshadowed", "shadowed")) -> None:
    """``ShrefInputError`` naming ``source`` when ``render`` has nothing to measure.

    Relative errors need covered pixels and a reference that is not black on them in
    both renders of each of ``references``: a map that is black (or lights only what the
    camera does not see) or a scene whose object misses the frame is a bad input of the
    command, not a failure of the check. ``source`` is the map's file or spec.
    """
    from ..errors import ShrefInputError

    sel = covered(render.mask)
    if not sel.any():
        raise ShrefInputError("no covered pixels: the scene's object is not visible in the "
                              "render; check the scene's camera and --resolution", source)
    for name in references:
        a, b = getattr(render, name)
        if not (float(np.max(a[sel])) > 0 and float(np.max(b[sel])) > 0):
            raise ShrefInputError(f"the map lights the visible surface black ({name} "
                                  "reference is zero): relative errors are undefined", source)


@dataclasses.dataclass(frozen=True)
class PixelErrors:
    """Per-pixel errors of one estimate ``s`` against one reference pair (a, b).

    Attributes
    ----------
    signed
        (H, W, 3) float64: s - r with r = (a + b)/2 on covered pixels, 0 elsewhere.
    relative
        (H, W) float64: e = max_c |s_c - r_c| / max(|r_c|, RELATIVE_FLOOR · peak) on
        covered pixels, NaN elsewhere: the per-pixel quantity of every relative metric.
    peak
        max(r) over covered pixels and channels.
    covered
        (H, W) bool: the pixels measured (:func:`covered`).
    """

    signed: np.ndarray
    relative: np.ndarray
    peak: float
    covered: np.ndarray


def pixel_errors(estimate: np.ndarray, reference_a: np.ndarray, reference_b: np.ndarray,
                 mask: np.ndarray) -> PixelErrors:
    """The per-pixel errors of ``estimate`` (see :class:`PixelErrors`); computed once and
    shared by :func:`error_metrics` and the report's error images."""
    sel = covered(mask)
    if not sel.any():
        raise ValueError("no covered pixels: the object is not visible in the render")
    r = 0.5 * (np.asarray(reference_a, np.float64) + reference_b)
    peak = float(r[sel].max())
    if peak <= 0:
        raise ValueError("the reference is black over the covered pixels")
    signed = np.where(sel[..., None], np.asarray(estimate, np.float64) - r, 0.0)
    relative = np.full(sel.shape, np.nan)
    relative[sel] = (np.abs(signed[sel]) / np.maximum(np.abs(r[sel]), RELATIVE_FLOOR * peak)
                     ).max(axis=1)
    return PixelErrors(signed, relative, peak, sel)


def error_metrics(estimate: np.ndarray, reference_a: np.ndarray, reference_b: np.ndarray,
                  mask: np.ndarray, *, errors: PixelErrors | None = None,
                  pair: np.ndarray | None = None) -> dict:
    """All metrics of one reconstruction against one two-seed reference.

    Parameters
    ----------
    estimate
        (H, W, 3) SH reconstruction ``s``.
    reference_a, reference_b
        (H, W, 3) independent reference renders.
    mask
        (H, W) coverage in [0, 1].
    errors
        The :func:`pixel_errors` of these arrays, if already computed.
    pair
        (2, H, W, 3): two independent estimates of a Monte Carlo prediction, estimate
        ``pair[r]`` paired with reference render r (:func:`noise_corrected`).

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
    if errors is None:
        errors = pixel_errors(estimate, reference_a, reference_b, mask)
    sel, peak = errors.covered, errors.peak
    s = np.asarray(estimate, dtype=np.float64)[sel]
    a = np.asarray(reference_a, dtype=np.float64)[sel]
    b = np.asarray(reference_b, dtype=np.float64)[sel]
    r = 0.5 * (a + b)
    diff = errors.signed[sel]
    rel = errors.relative[sel]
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
    pairs = None if pair is None else (np.asarray(pair[0], np.float64)[sel],
                                       np.asarray(pair[1], np.float64)[sel])
    return {"plain": plain, "noise_corrected": noise_corrected(s, a, b, pair=pairs)}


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
