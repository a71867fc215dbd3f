"""The shref_reference integrator against Mitsuba's `direct`, brute force and closed forms."""

from __future__ import annotations

import numpy as np
import pytest

import shref
from shref.envmap import load_envmap
from shref.reference import ReferenceRender, load_scene, make_integrator, render_reference
from shref.reference.integrator import channel_layout
from shref.reference.render_file import basis_channel_names
from shref.sh.basis import real_sh
from shref.sh.coefficients import SHCoefficients

from ._helpers import brute_force_exitant, scene_variant, sun_map

pytestmark = pytest.mark.usefixtures("llvm_variant")


def _render_once(scene, envmap, basis_order, spp, seed, resolution):
    """One Mitsuba render with shref_reference: dict channel -> (H, W) array."""
    import mitsuba as mi

    mi_scene = load_scene(scene, envmap, resolution=resolution)
    image = np.array(mi.render(mi_scene, integrator=make_integrator(basis_order), spp=spp,
                               seed=seed))
    names = ["R", "G", "B", "A"] + channel_layout(basis_order)
    assert image.shape[-1] == len(names)
    return {n: image[..., i] for i, n in enumerate(names)}, mi_scene


def _rgb(ch, prefix, labels="RGB"):
    return np.stack([ch[prefix + c] for c in labels], axis=-1)


def test_constant_map_sphere_is_one():
    """L = 1 everywhere: E/π = 1 at every normal, so the sphere renders 1 within noise."""
    env = load_envmap("builtin:constant")
    sh = shref.project(env, 2)
    r = render_reference("sphere", env, sh, orders=[0, 2], spp=16, resolution=(48, 48),
                         cache=False, progress=False)
    full = r.mask == 1
    assert full.sum() > 500
    # Unshadowed and shadowed agree exactly on a convex shape (no visibility test fails).
    np.testing.assert_array_equal(r.shadowed, r.unshadowed)
    # Premultiplied: a pixel is coverage x 1. Each pixel's noise from its own variance
    # estimate (spp - 1 degrees of freedom, so Student's t): threshold at a family-wise
    # false-alarm rate of 1e-3 over all pixels and channels.
    from scipy.stats import t as student_t

    sigma = np.sqrt(r.shadowed_variance[:, full]) + 1e-7
    z = (r.shadowed[:, full] - 1.0) / sigma
    limit = student_t.ppf(1.0 - 1e-3 / (2 * z.size), df=16 - 1)
    assert np.all(np.abs(z) < limit), (np.abs(z).max(), limit)
    # Whole-image mean: standard error from the per-pixel variances, 4 sigma.
    mean = r.shadowed[:, full].mean()
    se = np.sqrt(r.shadowed_variance[:, full].sum()) / r.shadowed[:, full].size
    assert abs(mean - 1.0) < 4.0 * se, (mean, se)
    # Partially covered pixels: shadowed / coverage is 1 too (coverage premultiplication).
    part = (r.mask > 0.2) & (r.mask < 1)
    ratio = r.shadowed.mean(0)[part].mean() / r.mask[part].mean()
    assert abs(ratio - 1.0) < 0.05  # ~100 edge pixels at rel. sd ~0.25/4 each: 5% is > 8 se
    # SH of a constant map: exactly 1 (float32) at every covered sample.
    for order in (0, 2):
        # float32 moments of a constant map summing to 1: ~10 float32 roundings (6e-8 each)
        np.testing.assert_allclose(r.sh[order][full], 1.0, rtol=2e-6)


def test_shadowed_equals_direct_same_seed():
    """Same seed, same sample stream: our shadowed channel is Mitsuba's `direct` image.

    On the torus (self-shadowing, and a scene bounding box that holds every shape):
    `direct` tests an emitter sample's visibility on a segment two bounding-sphere radii
    long, shref with an unbounded ray; they coincide where the bounding box is right.
    (Mitsuba 3.9.1's bounding box of the `occlusion` scene misses its two rectangles, so
    there `direct` sees the map through the back wall: tests/occlusion's PRT closure
    catches that.)
    """
    import mitsuba as mi

    env = sun_map()
    ch, scene = _render_once("torus", env, -1, spp=4, seed=7, resolution=(40, 30))
    direct = mi.load_dict({"type": "direct", "hide_emitters": True})
    ref = np.array(mi.render(scene, integrator=direct, spp=4, seed=7))
    ours = _rgb(ch, "")
    assert np.any(ours > 0) and np.any(ours != _rgb(ch, "unshadowed."))  # shadows present
    # float32 round-off of the same arithmetic in two kernels: 0 difference on an Intel
    # Xeon, 1.6e-5 relative on 3 of 3600 values on an AMD EPYC (LLVM's instruction
    # selection, FMA contraction, differs by CPU); a missing shadow or a wrong sample
    # weight is >= 1e-2. 1e-4 holds the former and fails the latter.
    np.testing.assert_allclose(ours, ref[..., :3], rtol=1e-4, atol=1e-6)
    np.testing.assert_array_equal(ch["A"], ref[..., 3])


def test_shadowed_matches_direct_independent_seeds():
    """Different seeds: shadowed vs `direct` agree within the per-pixel noise estimates."""
    import mitsuba as mi

    env = sun_map()
    spp = 32
    ch, scene = _render_once("torus", env, -1, spp=spp, seed=1, resolution=(40, 30))
    direct = mi.load_dict({"type": "direct", "hide_emitters": True})
    ref = np.array(mi.render(scene, integrator=direct, spp=spp, seed=12345))[..., :3]
    ours = _rgb(ch, "")
    var = np.maximum(_rgb(ch, "shadowed_m2.") - ours**2, 0) / (spp - 1)
    # `direct` is the same estimator: its variance is estimated by ours, hence 2 var.
    sd = np.sqrt(2.0 * var) + 1e-6
    z = (ours - ref) / sd
    # Per pixel: the heavy-tailed sun makes a few |z| > 4 likely; allow 1 % of pixels.
    assert np.mean(np.abs(z) > 4.0) < 0.01
    # Image mean: standard error sqrt(sum 2 var)/N, 4 sigma.
    se = np.sqrt((2.0 * var).sum()) / ours.size
    assert abs((ours - ref).mean()) < 4.0 * se, ((ours - ref).mean(), se)


def test_brute_force_rule():
    """The quadrature used below reproduces the polynomial map's closed-form E/π."""
    env = load_envmap("builtin:polynomial")
    normals = np.array([[0, 1, 0], [0.6, 0, 0.8], [-0.3, -0.5, 0.81]], dtype=float)
    p = env.parameters
    a, b, c = np.array(p["a"]), np.array(p["b"]), np.array(p["c"])
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    exact = (np.pi * a + (2 * np.pi / 3) * n @ b
             + (np.pi / 4) * (np.einsum("iic->c", c) + np.einsum("ni,ijc,nj->nc", n, c, n)))
    # Gauss-Legendre is exact for this smooth integrand up to float64 round-off.
    np.testing.assert_allclose(brute_force_exitant(env, n), exact / np.pi, rtol=1e-10)


@pytest.mark.parametrize("estimator, spp", [("plain", 4096), ("cv", 256)])
@pytest.mark.parametrize("view", [(0.05, 1.0, 0.1), (0.6, 0.5, -0.62), (-0.7, -0.2, 0.68)])
def test_unshadowed_matches_brute_force(tmp_path, view, estimator, spp):
    """Unshadowed E/π equals a fine quadrature of the map at each pixel's normal.

    A 3-degree camera looks straight at the sphere point with normal ``view`` (the sun,
    the zenith, a side lit through the sky): the normals inside one pixel then span
    ~0.004 rad, so the pixel footprint changes E by ~1e-5 relative, far below the noise,
    and the comparison tests the estimator alone. Both estimators: ``cv`` at 256 spp has
    a per-pixel sd of ~7e-4 relative (measured), 10x below ``plain``'s at 4096 spp, and
    still 30x above the quadrature's own error (2.5e-5 relative at 128 x 256 nodes,
    against 512 x 1024 nodes).
    """
    env = sun_map()
    v = np.array(view) / np.linalg.norm(view)
    scene = scene_variant("sphere", tmp_path, fov=3, origin=", ".join(map(str, 4 * v)),
                          target=", ".join(map(str, v)), width=6, height=6)
    r = render_reference(scene, env, None, orders=[], spp=spp, cache=False, progress=False,
                         estimator=estimator)
    assert np.all(r.mask == 1)
    n = r.normal.reshape(-1, 3).astype(np.float64)
    # the 3° view from 4v aimed at v sees a cap of the unit sphere around v: measured
    # min n·v = 0.9957 (5.3°) for all three views, so 0.99 (8°) leaves margin
    assert np.all(n @ v > 0.99)
    expected = brute_force_exitant(env, n, mu_nodes=128, phi_nodes=256)
    measured = r.unshadowed.mean(0).reshape(-1, 3)
    sd = np.sqrt(r.unshadowed_variance.sum(0)).reshape(-1, 3) / 2.0  # sd of the 2-run mean
    z = (measured - expected) / sd
    # Per pixel: 4.5 sd (108 values, variance estimates with 8190 dof: false alarm ~1e-3).
    assert np.all(np.abs(z) < 4.5), np.abs(z).max()
    # Mean over pixels: a bias of 0.5 sd per pixel would show as 0.5 sqrt(108) = 5 sigma.
    assert abs(z.mean()) < 4.0 / np.sqrt(z.size), z.mean()


def test_basis_channels_are_real_sh_at_normals():
    """1 spp: each pixel is one sample, so basis channel k = Y_k(n) (numpy real_sh)."""
    env = sun_map()
    ch, _ = _render_once("torus", env, 6, spp=1, seed=0, resolution=(48, 36))
    hit = ch["A"] == 1
    # the torus must be in view: > 300 of the 48x36 = 1728 pixels fully covered, enough
    # pixels that the per-pixel comparison below means something
    assert hit.sum() > 300
    n = _rgb(ch, "normal.", "XYZ")[hit].astype(np.float64)
    got = np.stack([ch[name] for name in basis_channel_names(6)], axis=-1)
    # the float32 Dr.Jit recurrence vs float64 numpy at the same (float32) normal:
    # |Y_k| <= sqrt((2l+1)/4π) < 1.03 at l = 6, so 1e-5 absolute is ~30 float32 ulps
    np.testing.assert_allclose(got[hit], real_sh(n, 6), atol=1e-5)
    assert np.all(got[~hit] == 0)


def _one_sample_render(scene, envmap, basis_order, resolution):
    """A ReferenceRender of ONE 1-spp Mitsuba render (render_reference averages two
    seeds, so two samples): every pixel's moments are the basis at one sample's normal."""
    ch, _ = _render_once(scene, envmap, basis_order, spp=1, seed=0, resolution=resolution)
    rgb = np.stack([_rgb(ch, "")] * 2)
    return ReferenceRender(
        shadowed=rgb, unshadowed=rgb, normal=_rgb(ch, "normal.", "XYZ"), mask=ch["A"],
        sh={}, metadata={},
        basis=np.stack([ch[name] for name in basis_channel_names(basis_order)], axis=-1))


def test_sh_image_equals_irradiance_at_normals():
    """1 spp: each pixel is one sample, so sh_image(sh.truncated(L)) equals
    sh.truncated(L).irradiance(n)/π at the sample's normal (non-identity frame)."""
    env = sun_map()
    rot = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # a frame change
    base = shref.project(env, 6)
    sh = SHCoefficients(base.coefficients, world_to_basis=rot)
    r = _one_sample_render("torus", env, 6, (48, 36))
    hit = r.mask == 1
    # the torus must be in view: > 300 of the 48x36 = 1728 pixels fully covered, enough
    # pixels that the per-pixel comparison below means something
    assert hit.sum() > 300
    n = r.normal[hit].astype(np.float64)
    # float32 normals: |n| = 1 to ~1e-7; 1e-5 for Mitsuba's interpolated shading normals
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
    for order in (1, 2, 6):
        expected = sh.truncated(order).irradiance(n, divide_by_pi=True)
        got = r.sh_image(sh.truncated(order))[hit]
        # float32 basis recurrence and normals: errors ~1e-6 of the map's mean E/π.
        np.testing.assert_allclose(got, expected, atol=2e-5 * np.abs(expected).max())
    assert np.all(r.sh_image(sh)[~hit] == 0)


def test_sh_image_of_a_windowed_projection_equals_per_sample_evaluation():
    """A windowed projection (not a truncation of anything rendered) at 1 spp:
    sh_image = the windowed coefficients' E/π at each sample's normal."""
    env = sun_map()
    sh = shref.project(env, 5, window="lanczos")
    assert sh.provenance.get("window") is not None
    r = _one_sample_render("torus", env, 8, (40, 30))
    hit = r.mask == 1
    n = r.normal[hit].astype(np.float64)
    expected = sh.irradiance(n, divide_by_pi=True)
    # float32 moments and normals, as above
    np.testing.assert_allclose(r.sh_image(sh)[hit], expected,
                               atol=2e-5 * np.abs(expected).max())


@pytest.mark.shared_data
@pytest.mark.parametrize("estimator", ["plain", "cv"])
def test_real_map_unshadowed_matches_brute_force(shared_data, tmp_path, estimator):
    """A real HDR map (Uffizi, 256x128): Mitsuba's rendering of `to_mitsuba()` and the
    quadrature of `radiance()` agree, so the map conventions and the estimator hold.

    The camera's field of view is 0.5 degrees: each pixel then spans ~0.0044 rad of
    normals, and E averaged over that footprint differs from E at the mean normal by
    ~(h²/24)·6·(band-2 share) ≈ 1e-6 relative. (At 3 degrees it was 4.5e-5, measured
    with ``cv`` to ±1.8e-6 over 8 seeds of 65536 spp: 0.4 of ``cv``'s per-pixel sd at 4096
    spp, which the mean-z test below would flag.)
    """
    env = load_envmap(shared_data / "uffizi_ict_256x128.hdr")
    v = np.array([0.3, 0.8, -0.52])
    v /= np.linalg.norm(v)
    scene = scene_variant("sphere", tmp_path, fov=0.5, origin=", ".join(map(str, 4 * v)),
                          target=", ".join(map(str, v)), width=6, height=6)
    r = render_reference(scene, env, None, orders=[], spp=4096, cache=False, progress=False,
                         estimator=estimator)
    n = r.normal.reshape(-1, 3).astype(np.float64)
    # 256 x 512 nodes: 4x finer than the map's 1.4-degree texels.
    expected = brute_force_exitant(env, n, mu_nodes=256, phi_nodes=512)
    measured = r.unshadowed.mean(0).reshape(-1, 3)
    sd = np.sqrt(r.unshadowed_variance.sum(0)).reshape(-1, 3) / 2.0
    z = (measured - expected) / sd
    # Same thresholds as the synthetic test above (108 values, 4.5 sd; mean 4/sqrt(N)).
    assert np.all(np.abs(z) < 4.5), np.abs(z).max()
    assert abs(z.mean()) < 4.0 / np.sqrt(z.size), z.mean()
