"""The GI reference against Mitsuba's `path`, the white furnace, and the AO channels."""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import load_envmap
from shref.envmap.builtin import constant_map
from shref.reference import load_scene, render_reference
from shref.reference.gi import GISettings, make_gi_integrator
from shref.reference.scenes import resolve_scene

from ._helpers import sun_map

pytestmark = pytest.mark.usefixtures("llvm_variant")


def test_gi_equals_path_same_seed():
    """Same seed: shref_gi x albedo is Mitsuba's `path` image (hide_emitters, no RR).

    The torus (interreflections between its inner faces) at albedo 0.7, depth 4: shref_gi
    differs from `path` only by the white first vertex (x albedo) and the unbounded shadow
    ray (equal where the bounding box holds every shape, as the torus'), so the images
    agree to float32 round-off (measured 6e-8 absolute).
    """
    import mitsuba as mi

    gi = GISettings(max_depth=4, albedo=0.7)
    scene = load_scene(resolve_scene("torus"), sun_map(), resolution=(40, 30), albedo=0.7)
    ours = np.asarray(mi.render(scene, integrator=make_gi_integrator(gi), spp=4, seed=3))
    path = mi.load_dict({"type": "path", "max_depth": 4, "rr_depth": 4,
                         "hide_emitters": True})
    ref = np.asarray(mi.render(scene, integrator=path, spp=4, seed=3))
    assert ref[..., :3].max() > 0.1
    np.testing.assert_allclose(0.7 * ours[..., :3], ref[..., :3], rtol=1e-5, atol=1e-6)
    # interreflection is there: depth 4 is brighter than depth 2 (direct only) on average
    direct = mi.render(scene, integrator=make_gi_integrator(GISettings(2, 0.7)), spp=4, seed=3)
    assert ours[..., :3].mean() > 1.02 * np.asarray(direct)[..., :3].mean()


def test_white_furnace():
    """Albedo 1 under a constant map of radiance 1: E_gi/π = 1 on every surface.

    The light field of a closed-form furnace is uniform (every surface reflects all it
    receives), whatever the geometry; the occlusion scene's concave corners, tube and
    contact make the direct part as low as AO (the shadowed reference), and the
    interreflections (Russian roulette after 3 bounces, depth 12) must fill the rest in.
    Truncation at depth 12 keeps the light of paths blocked 10 times in a row: the
    scene's mean blocked fraction is 0.36 (1 - AO), 0.36^10 = 4e-5, far below the noise.
    The image mean is 1 within 4 standard errors (per-pixel variances from the renders'
    second moments), and the direct-only reference is far below it.
    """
    gi = GISettings(max_depth=12, albedo=1.0, rr_depth=3)
    r = render_reference("occlusion", constant_map(), spp=16, resolution=(32, 24), cache=False,
                         progress=False, gi=gi)
    full = r.mask >= 1.0
    values = r.gi[:, full]  # (2, N, 3)
    se = np.sqrt(r.gi_variance[:, full].sum()) / values.size
    assert abs(values.mean() - 1.0) < 4.0 * se, (values.mean(), se)
    assert r.shadowed[:, full].mean() < 0.9  # the direct light alone is visibly short


def test_ao_channels_on_a_convex_object():
    """The sphere: no sampled direction is blocked, so AO is the coverage and the bent
    normal the mean normal, bit for bit (control variates), and the render says so."""
    r = render_reference("sphere", load_envmap("builtin:sunsky"), spp=4, resolution=(24, 24),
                         cache=False, progress=False)
    assert r.occluded is False
    np.testing.assert_array_equal(r.ao, r.mask)
    np.testing.assert_array_equal(r.bent_occluded, 0.0)
    n = r.normal.astype(np.float64)
    unit = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-30)
    np.testing.assert_array_equal(r.bent_normal()[r.mask > 0], unit[r.mask > 0])


def test_ao_channels_round_trip_and_occluded(tmp_path):
    """The occlusion scene shows occlusion; AO and GI channels survive save/load."""
    from shref.reference import ReferenceRender

    r = render_reference("occlusion", constant_map(), spp=4, resolution=(24, 18), cache=False,
                         progress=False, gi=GISettings(max_depth=3))
    assert r.occluded is True and r.references == ("unshadowed", "shadowed", "gi")
    # a constant map of radiance 1: the shadowed estimate of each sample is visibility
    # weighted, so per pixel its mean over both renders estimates AO (same camera rays)
    full = r.mask >= 1.0
    assert abs(r.shadowed[:, full].mean() - r.ao[full].mean()) < 0.05
    back = ReferenceRender.load(r.save(tmp_path / "r"))
    for name in ("ao", "bent_occluded", "gi", "gi_variance"):
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
