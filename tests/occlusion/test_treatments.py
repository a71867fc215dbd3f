"""Occlusion treatments: exact on convex objects, PRT closes on the references, the cone
kernel against quadrature, and what the registry accepts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shref.envmap import load_envmap
from shref.envmap.rendered import RenderedMap
from shref.errors import ShrefInputError
from shref.occlusion import TREATMENTS, TreatmentInput, occlusion_pass, parse_treatments
from shref.occlusion.cone import cap_factors, cap_factors_numeric, cone_exitant
from shref.reference import render_reference
from shref.reference.gi import GISettings
from shref.sh import project
from shref.sh.irradiance import cosine_lobe_coefficients

pytestmark = pytest.mark.usefixtures("llvm_variant")


def _paired_q(pair, a, b, mask):
    """Q = mean((s_a - a)(s_b - b)) over covered pixels, its standard error, and mean(ab):
    the noise-corrected squared error of a Monte Carlo prediction (shref.measure.metrics)."""
    sel = mask >= 1.0
    q = ((pair[0] - a) * (pair[1] - b)).sum(-1)[sel] / 3.0
    return q.mean(), q.std(ddof=1) / math.sqrt(q.size), float((a * b)[sel].mean())


def _mean_bias_z(pair, a, b, mask):
    """z-score of the mean difference: D = ((s_a - a) + (s_b - b))/2 per covered pixel (its
    two halves independent), mean(D) over its standard error std(D)/√N (conservative: the
    spread includes the pixels' own differences). Sensitive to a bias in the image mean,
    which Q (a mean of squares) dilutes with the per-pixel noise."""
    sel = mask >= 1.0
    d = (((pair[0] - a) + (pair[1] - b)) / 2.0).sum(-1)[sel]
    return d.mean() / (d.std(ddof=1) / math.sqrt(d.size))


def _inputs(render, sh):
    return TreatmentInput(image=render.sh_image(sh), sh=sh,
                          function=lambda n: sh.irradiance(n, divide_by_pi=True))


def test_every_treatment_is_plain_sh_on_a_convex_object():
    """The sphere: AO = 1 exactly, so AO, bent normal and cone give the plain SH image bit
    for bit, and the PRT transfer (control variate (Â_l/π) Y_k(n)) reproduces it to float32
    round-off of the transfer vectors (1e-6 of the peak)."""
    env = RenderedMap.of(load_envmap("builtin:sunsky"))
    sh = project(env, 3)
    r = render_reference("sphere", env, basis_order=3, spp=8, resolution=(24, 24),
                         cache=False, progress=False)
    data = occlusion_pass(r, list(TREATMENTS), order=3, bounces=2, cache=False)
    np.testing.assert_array_equal(data.ao, data.alpha)
    source = _inputs(r, sh)
    for name, treatment in TREATMENTS.items():
        pair = treatment.pair(data, source)
        if name in ("ao", "bent-normal", "cone"):
            np.testing.assert_array_equal(pair[0], source.image, err_msg=name)
            np.testing.assert_array_equal(pair[1], source.image, err_msg=name)
        else:  # run r's transfer is run r's samples; their mean is the pooled moments
            np.testing.assert_allclose(pair.mean(0), source.image, rtol=0,
                                       atol=1e-6 * source.image.max(), err_msg=name)


@pytest.fixture(scope="module")
def occluded_band_limited():
    """The occlusion scene under a lobe of degree 6 (exactly SH of order 6) low behind the
    back wall (elevation 15°, towards -Z), which shadows the ground up to the camera;
    transfer of order 6."""
    env = RenderedMap.of(load_envmap("builtin:lobe?power=6&elevation=15&azimuth=0&ambient=0.05"))
    sh = project(env, 6)
    gi = GISettings(max_depth=4)
    r = render_reference("occlusion", env, basis_order=6, spp=32, resolution=(48, 36),
                         cache=False, progress=False, gi=gi)
    data = occlusion_pass(r, list(TREATMENTS), order=6, bounces=gi.bounces, cache=False)
    return r, sh, data


def test_prt_shadowed_closes_on_the_shadowed_reference(occluded_band_limited):
    """Lighting and transfer of order 6: Σ_k T_k L_k is E_shadowed/π exactly, so the
    noise-corrected squared error is 0 within its standard error (|Q| < 3 SE; Q ~ N(0, SE)
    for an unbiased prediction) and so is the mean difference (|z| < 3), while plain SH
    errs by > 20 SE. The transfer's directions are independent of the reference's (other
    sampler dimensions). This catches a biased reference: with `direct`'s visibility
    segments (too short in this scene, whose bounding box misses the back wall) the mean
    difference was z = -4.1 (measured; 0.96 of the image mean)."""
    r, sh, data = occluded_band_limited
    pair = TREATMENTS["prt-shadowed"].pair(data, _inputs(r, sh))
    q, se, _ = _paired_q(pair, *r.shadowed, r.mask)
    assert abs(q) < 3.0 * se, (q, se)
    assert abs(_mean_bias_z(pair, *r.shadowed, r.mask)) < 3.0
    image = r.sh_image(sh)
    q_plain, se_plain, _ = _paired_q(np.stack([image, image]), *r.shadowed, r.mask)
    assert q_plain > 20.0 * se_plain


def test_prt_interreflected_closes_on_the_gi_reference(occluded_band_limited):
    """Transfer with 2 bounces and the GI reference of depth 4 (2 bounces), same albedo:
    the same light, so Q and the mean difference are 0 within 3 SE; the shadowed transfer
    misses the interreflections (Q > 5 SE against GI)."""
    r, sh, data = occluded_band_limited
    source = _inputs(r, sh)
    pair = TREATMENTS["prt-interreflected"].pair(data, source)
    q, se, _ = _paired_q(pair, *r.gi, r.mask)
    assert abs(q) < 3.0 * se, (q, se)
    assert abs(_mean_bias_z(pair, *r.gi, r.mask)) < 3.0
    q_sh, se_sh, _ = _paired_q(TREATMENTS["prt-shadowed"].pair(data, source), *r.gi, r.mask)
    assert q_sh > 5.0 * se_sh


def test_treatments_order_0_agree(occluded_band_limited):
    """At order 0 (constant light) every direct treatment is L_00 Y_00 AO: AO, bent normal
    (SH of order 0 does not depend on the normal), cone (k_0/π = sin²α = AO) and PRT
    (T_0 = AO Y_00) agree to float rounding."""
    r, sh, data = occluded_band_limited
    sh0 = sh.truncated(0)
    source = _inputs(r, sh0)
    ao = TREATMENTS["ao"].pair(data, source)
    for name in ("bent-normal", "cone", "prt-shadowed"):
        np.testing.assert_allclose(TREATMENTS[name].pair(data, source), ao, rtol=2e-5,
                                   atol=1e-6, err_msg=name)


def test_cap_factors():
    """k_l(c) = 2π ∫_c^1 t P_l(t) dt: Â_l at c = 0, π sin²α for l = 0, the quadratic closed
    forms, and scipy quadrature for every l <= 8."""
    np.testing.assert_allclose(cap_factors(0.0, 8), cosine_lobe_coefficients(8), atol=1e-13)
    for c in (0.0, 0.3, 0.77, 1.0):
        k = cap_factors(c, 8)
        np.testing.assert_allclose(k, cap_factors_numeric(c, 8), atol=1e-12)
        np.testing.assert_allclose(k[:3], [math.pi * (1 - c * c),
                                           2 * math.pi / 3 * (1 - c**3),
                                           math.pi * (0.75 * (1 - c**4) - 0.5 * (1 - c * c))],
                                   atol=1e-13)


def test_cone_against_quadrature_of_the_cap():
    """cone_exitant = (1/π) ∫_cap L(ω) (b·ω) dω by Gauss-Legendre x azimuth quadrature over
    the cap of half-angle α about b, with L the SH lighting itself."""
    env = load_envmap("builtin:lobe?power=4&elevation=20&azimuth=100")
    sh = project(RenderedMap.of(env), 4)
    rng = np.random.default_rng(5)
    axes = rng.normal(size=(4, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    ao = np.array([1.0, 0.7, 0.35, 0.05])
    got = cone_exitant(sh, axes, ao)
    x, w = np.polynomial.legendre.leggauss(48)
    phi = 2 * np.pi * (np.arange(96) + 0.5) / 96
    for b, a, value in zip(axes, ao, got, strict=True):
        c = math.sqrt(1 - a)
        mu = 0.5 * (1 - c) * x + 0.5 * (1 + c)
        s = np.cross(b, [1.0, 0, 0] if abs(b[0]) < 0.9 else [0, 1.0, 0])
        s /= np.linalg.norm(s)
        t = np.cross(b, s)
        st = np.sqrt(1 - mu**2)[:, None, None]
        d = st * (np.cos(phi)[None, :, None] * s + np.sin(phi)[None, :, None] * t) \
            + mu[:, None, None] * b
        radiance = sh.evaluate(d.reshape(-1, 3)).reshape(48, 96, 3)
        integral = np.einsum("i,ijc->c", 0.5 * (1 - c) * w * mu, radiance) * 2 * np.pi / 96
        np.testing.assert_allclose(value, integral / np.pi, rtol=1e-9, atol=1e-12)


def test_parse_treatments():
    assert parse_treatments("all") == tuple(TREATMENTS)
    assert parse_treatments("none") == () and parse_treatments(None) == ()
    assert parse_treatments("auto") == "auto"
    assert parse_treatments("cone, ao") == ("ao", "cone")  # registry order
    with pytest.raises(ShrefInputError, match="unknown occlusion treatment 'ssao'"):
        parse_treatments("ao,ssao")
