"""End-to-end closure: shref's projection and clamped-cosine constants against Mitsuba, band
by band, with the statistical power to see a 2 % error in any one band's Â_l.

What is compared. The truth is Mitsuba's own `direct` estimator: on the convex sphere the
render's ``shadowed`` channel *is* `direct`'s image, sample for sample
(``test_integrator.py::test_shadowed_equals_direct_same_seed``), of E/π under
``builtin:lobe?power=16`` (band-limited to 16, non-negative, every band present). shref's
side is the whole pipeline: ``project(RenderedMap)`` (exact quadrature of the lat-long
Mitsuba renders) → Â_l/π per band → the E/π image from the render's basis moments. The
reference image r is regressed on the band images s_l of shref's prediction:

    r ≈ β_0 s_0 + β_1 s_1 + β_2 s_2 + β_4 s_4 + β_rest (s_5 + ... + s_16)

(odd bands > 1 vanish: Â_l = 0). Correct constants give every β = 1; Â_l wrong by a
factor (1 + ε) gives β_l = 1/(1 + ε). Truncation cannot bias the fit: the map has no band
above 16 and all 17 are in the model.

Estimator. Weighted least squares per seed, each seed's pixels weighted by the *other*
seed's per-pixel variance estimate (weights from the same seed correlate with its values
and bias β by several standard errors on this map: measured), standard errors from the
heteroscedasticity-robust sandwich (pixels are independent: box filter, independent
sampler), the two seeds' fits averaged. One channel (green): the lobe is grey.

Power. The test rejects |β_l - 1| > Z SE_l with Z = 4 (false alarm 6e-5 per band, 3e-4
for the five). A 2 % error moves β_l by 0.0196; it is detected with probability
>= 97.7 % when 0.0196 >= (Z + 2) SE_l, i.e. SE_l <= 0.0033. Measured at 128x128, 512 spp
per seed, lobe at elevation 35°, azimuth 20°, seed 3: β = 0.9998 ± 0.0005 (l=0),
0.9996 ± 0.0007 (1), 0.9992 ± 0.0009 (2), 0.9972 ± 0.0021 (4), 0.990 ± 0.0065 (rest), all
within 1.5 SE of 1; the test asserts SE_l <= 0.0033 for l = 0, 1, 2, 4, so it also fails
if it loses its power. (Â_3 = 0: a 2 % change of it is no change; band 3's image
is checked to be exactly zero instead.)

Both estimators. On ``plain`` the fit tests the projection and Â_l against Mitsuba's
own estimator. On ``cv`` (shref.reference.control) the reference is unbiased whatever
Â_l is (its control's kernel and exact integral share them), so a wrong Â_l still moves
β_l, now with far smaller standard errors; but the control's exact integral uses shref's
projection, so a wrong projection would bias the ``cv`` reference the same way as the
prediction: that is caught by the ``plain`` fit and by test_control.py's unbiasedness
test (cv − plain on the same samples).
"""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import RenderedMap, load_envmap
from shref.measure.metrics import covered
from shref.reference.render import render_reference
from shref.sh import project
from shref.sh.coefficients import SHCoefficients

pytestmark = pytest.mark.usefixtures("llvm_variant")

ORDER = 16
SPEC = f"builtin:lobe?power={ORDER}&elevation=35&azimuth=20&ambient=0.01"
Z = 4.0
MAX_SE = 0.0033  # the power condition of the module docstring
BANDS = {"0": [0], "1": [1], "2": [2], "4": [4], "rest": list(range(5, ORDER + 1))}


def _band_image(render, sh, bands, sel):
    c = np.zeros_like(sh.coefficients)
    for band in bands:
        c[band * band:(band + 1) ** 2] = sh.coefficients[band * band:(band + 1) ** 2]
    return render.sh_image(SHCoefficients(c))[sel][:, 1]


def _fit(x, y, variance):
    w = 1.0 / variance
    xtwx = (x * w[:, None]).T @ x
    beta = np.linalg.solve(xtwx, (x * w[:, None]).T @ y)
    resid = y - x @ beta
    bread = np.linalg.inv(xtwx)
    meat = (x * (w**2 * resid**2)[:, None]).T @ x
    return beta, bread @ meat @ bread


@pytest.fixture(scope="module", params=["plain", "cv"])
def fit(request):
    rendered = RenderedMap.of(load_envmap(SPEC))
    sh = project(rendered, ORDER)
    r = render_reference("sphere", rendered, basis_order=ORDER, spp=512, resolution=(128, 128),
                         seed=3, cache=False, progress=False, estimator=request.param)
    sel = covered(r.mask)
    x = np.stack([_band_image(r, sh, b, sel) for b in BANDS.values()], axis=1)
    seeds = [r.shadowed[i][sel][:, 1].astype(np.float64) for i in (0, 1)]
    var = [r.shadowed_variance[i][sel][:, 1].astype(np.float64) for i in (0, 1)]
    fits = [_fit(x, seeds[0], var[1]), _fit(x, seeds[1], var[0])]
    beta = 0.5 * (fits[0][0] + fits[1][0])
    se = np.sqrt(np.diag(0.25 * (fits[0][1] + fits[1][1])))
    three = _band_image(r, sh, [3], sel)
    return dict(zip(BANDS, beta, strict=True)), dict(zip(BANDS, se, strict=True)), three


def test_closure_has_the_power_to_see_a_two_percent_band_error(fit):
    _, se, _ = fit
    for band in ("0", "1", "2", "4"):
        assert se[band] <= MAX_SE, (band, se[band])


@pytest.mark.parametrize("band", list(BANDS))
def test_each_band_of_shref_matches_mitsuba(fit, band):
    beta, se, _ = fit
    assert abs(beta[band] - 1.0) <= Z * se[band], (band, beta[band], se[band])


def test_band_three_vanishes(fit):
    """Â_3 = 0 (odd l > 1): shref's band-3 irradiance image is exactly zero."""
    assert np.all(fit[2] == 0.0)
