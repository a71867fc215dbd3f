"""Windows: closed-form factors, dering minimal and non-negative, the sphere minimum finder
against brute force + SciPy, validation of specs (ShrefInputError, CLI exit 2)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from shref.cli import main
from shref.envmap.latlong import LatLongEnvMap
from shref.errors import ShrefInputError
from shref.sh import project
from shref.sh.basis import band_of, real_sh
from shref.sh.coefficients import SHCoefficients, load_coefficients
from shref.sh.windows import (
    WINDOWS,
    apply_window,
    dering_strength,
    hann_factors,
    lanczos_factors,
    laplacian_factors,
    reconstruction_minimum,
)

R2 = math.sqrt(2.0)


def test_hann_closed_form():
    # (1 + cos(π l / 4)) / 2 for l = 0..3
    np.testing.assert_allclose(hann_factors(3), [1, (1 + R2 / 2) / 2, 0.5, (1 - R2 / 2) / 2],
                               rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(hann_factors(3, 2), [1, 0.5, 0, 0], atol=1e-16)


def test_lanczos_closed_form():
    # sin(π l / 4) / (π l / 4): 1, 2√2/π, 2/π, 2√2/(3π)
    np.testing.assert_allclose(lanczos_factors(3), [1, 2 * R2 / math.pi, 2 / math.pi,
                                                    2 * R2 / (3 * math.pi)], rtol=1e-15)
    np.testing.assert_allclose(lanczos_factors(3, 2), [1, 2 / math.pi, 0, 0], atol=1e-16)


def test_laplacian_closed_form():
    np.testing.assert_allclose(laplacian_factors(2, 0.5), [1, 1 / 3, 1 / 19], rtol=1e-15)


def sun_map() -> LatLongEnvMap:
    """Dim blue sky and a small sun 10⁵x brighter: its low-order irradiance rings negative
    (the order-2 ringing of a directional light is −4 % of its peak, GROUNDWORK.md)."""
    h, w = 65, 128
    data = np.zeros((h, w, 3), dtype=np.float32) + np.array([0.01, 0.015, 0.025], np.float32)
    data[14:16, 30:32] = 2000.0
    return LatLongEnvMap(data)


@pytest.fixture(scope="module")
def sun_sh():
    return {order: project(sun_map(), order) for order in (2, 4)}


def brute_min(sh: SHCoefficients, n=200_000, seed=0):
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    e = sh.irradiance(d)
    return e.min(axis=0), d[np.argmin(e, axis=0)]


@pytest.mark.parametrize("order", [2, 4])
def test_reconstruction_minimum_vs_brute_force_and_scipy(sun_sh, order):
    from scipy.optimize import minimize

    sh = sun_sh[order]
    m = reconstruction_minimum(sh)
    bmin, bdir = brute_min(sh)
    # it is a true minimum over the sphere: no random point goes lower (rounding: 1e-12 E)
    scale = float(np.abs(sh.irradiance(bdir)).max())
    assert np.all(m.value <= bmin + 1e-12 * scale)
    assert m.negative  # the sun's ringing
    # the value is the irradiance at the returned direction
    np.testing.assert_allclose(np.diag(sh.irradiance(m.direction)), m.value, rtol=1e-12)
    # SciPy polishing from the best random point lands on the same value (1e-9 of the
    # scale: Nelder-Mead's default tolerances in (θ, φ))
    for ch in range(3):
        def f(tp, ch=ch):
            t, p = tp
            d = np.array([[math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)]])
            return float(sh.irradiance(d)[0, ch])

        x, y, z = bdir[ch]
        res = minimize(f, [math.acos(z), math.atan2(y, x)], method="Nelder-Mead",
                       options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 4000})
        assert abs(res.fun - m.value[ch]) < 1e-9 * scale


@pytest.mark.parametrize("order", [2, 4])
def test_dering_non_negative_and_minimal(sun_sh, order):
    sh = sun_sh[order]
    assert reconstruction_minimum(sh).negative
    out = apply_window(sh, "dering")
    lam = out.provenance["window"]["strength"]
    assert lam > 0
    assert np.all(reconstruction_minimum(out).value >= 0.0)
    # independent check: no random direction has negative irradiance
    assert np.all(brute_min(out, seed=1)[0] >= 0.0)
    # minimal: 0.1 % less strength rings negative again
    weaker = SHCoefficients(sh.coefficients * laplacian_factors(order, lam * 0.999)[
        band_of(order), None])
    m = reconstruction_minimum(weaker)
    assert m.negative
    assert np.min(np.diag(weaker.irradiance(m.direction))) < 0
    assert out.provenance["window"]["irradiance_minimum"]["negative"] is False


def test_dering_radiance_is_stronger_than_irradiance(sun_sh):
    """Radiance rings more than its cosine-smoothed irradiance: a larger λ is needed."""
    sh = sun_sh[4]
    assert dering_strength(sh, quantity="radiance") > dering_strength(sh)
    out = apply_window(sh, "dering:radiance")
    assert np.all(reconstruction_minimum(out, quantity="radiance").value >= 0)


def test_dering_already_non_negative_is_identity():
    c = np.zeros((9, 3))
    c[0] = 1.0
    c[2] = 0.1  # far from negative
    assert dering_strength(SHCoefficients(c)) == 0.0
    np.testing.assert_array_equal(apply_window(SHCoefficients(c), "dering").coefficients, c)


def test_dering_impossible_for_non_positive_mean():
    c = np.zeros((4, 3))
    c[0] = [1.0, -1.0, 1.0]
    c[1] = 0.5
    with pytest.raises(ShrefInputError, match="mean"):
        apply_window(SHCoefficients(c), "dering")


def test_apply_window_scales_bands_and_se():
    rng = np.random.default_rng(3)
    c, se = rng.normal(size=(16, 3)), rng.random((16, 3))
    sh = SHCoefficients(c, standard_error=se, provenance={"method": "x"})
    out = apply_window(sh, "hann:3")
    h = hann_factors(3, 3.0)[band_of(3)][:, None]
    np.testing.assert_array_equal(out.coefficients, c * h)
    np.testing.assert_array_equal(out.standard_error, se * h)
    w = out.provenance["window"]
    assert w["name"] == "hann" and w["width"] == 3.0 and w["spec"] == "hann:3"
    assert out.provenance["method"] == "x"


def test_window_none_unchanged_and_project_records_window():
    env = sun_map()
    a = project(env, 2)
    assert apply_window(a, None) is a
    assert "window" not in a.provenance
    b = project(env, 2, window="lanczos")
    np.testing.assert_allclose(
        b.coefficients, a.coefficients * lanczos_factors(2)[band_of(2)][:, None], rtol=1e-15)
    assert b.provenance["window"]["name"] == "lanczos"
    assert b.provenance["envmap"]["type"] == "LatLongEnvMap"


@pytest.mark.parametrize("spec, message", [
    ("gauss", "unknown window 'gauss'; choose one of hann, lanczos, laplacian, dering"),
    ("", "window must be"),
    ("hann:-1", "positive"),
    ("lanczos:abc", "positive"),
    ("laplacian", "strength"),
    ("laplacian:-2", "strength"),
    ("dering:colour", "quantity"),
])
def test_bad_window_specs(spec, message):
    sh = SHCoefficients(np.ones((9, 3)))
    with pytest.raises(ShrefInputError, match=message):
        apply_window(sh, spec)


def test_registry_names():
    assert list(WINDOWS) == ["hann", "lanczos", "laplacian", "dering"]


def test_cli_window(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    argv = ["project", "builtin:polynomial", "--order", "2", "-o", str(bad)]
    assert main(argv + ["--window", "gauss"]) == 2
    assert "unknown window" in capsys.readouterr().err
    assert not bad.exists()
    good = tmp_path / "good.json"
    assert main(["project", "builtin:polynomial", "--order", "2", "--window", "hann",
                 "-o", str(good)]) == 0
    sh = load_coefficients(good)
    assert sh.provenance["window"]["factors"] == hann_factors(2).tolist()


def test_minimum_of_a_known_function():
    """f = Y00·a + Y10·b (radiance): min over the sphere is a/√(4π) − |b|√(3/4π) at −z."""
    c = np.zeros((4, 3))
    c[0] = 1.0
    c[2] = [0.5, -0.25, 0.0]
    m = reconstruction_minimum(SHCoefficients(c), quantity="radiance")
    expect = 1 / math.sqrt(4 * math.pi) - np.abs(c[2]) * math.sqrt(3 / (4 * math.pi))
    np.testing.assert_allclose(m.value, expect, rtol=1e-13)
    # the function is quadratic at its minimum, so the position is only defined to
    # ~sqrt(float64 eps) ≈ 1e-8 rad; 1e-6 allows for that
    np.testing.assert_allclose(m.direction[0], [0, 0, -1], atol=1e-6)
    np.testing.assert_allclose(m.direction[1], [0, 0, 1], atol=1e-6)
    # check against the basis directly
    np.testing.assert_allclose(np.diag(real_sh(m.direction[:2], 1) @ c[:, :2]), m.value[:2],
                               rtol=1e-15)


@pytest.mark.shared_data
def test_dering_real_sunny_map(shared_data):
    """rooitou_park_1k at order 2: irradiance dips to −3.8 % of its mean (blue channel);
    dering lifts it to >= 0 with the smallest strength."""
    from shref import load_envmap

    sh = project(load_envmap(shared_data / "rooitou_park_1k.hdr"), 2)
    assert reconstruction_minimum(sh).negative
    out = apply_window(sh, "dering")
    assert np.all(reconstruction_minimum(out).value >= 0)
    assert np.all(brute_min(out)[0] >= 0)
    lam = out.provenance["window"]["strength"]
    weaker = SHCoefficients(sh.coefficients * laplacian_factors(2, lam * 0.999)[band_of(2), None])
    assert reconstruction_minimum(weaker).negative
