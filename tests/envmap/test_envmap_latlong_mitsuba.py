"""Lat-long radiance against Mitsuba's envmap emitter and against the OpenEXR LATLONG formula."""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import LatLongEnvMap, load_envmap
from shref.envmap.frames import rotation_about_up

from ._helpers import mitsuba_eval, openexr_latlong_bilinear, random_directions, write_openexr

#: Mitsuba evaluates in float32: directions, (u, v) and the bilinear weights each carry
#: ~6e-8 relative rounding; on texels of size <= 1 with per-texel steps <= 1 that bounds
#: the difference by ~(W + H)·1e-7 ≈ 5e-6 for the 32x17 maps here; 2e-5 leaves margin.
F32_TOL = 2e-5

FRAMES = {
    "identity": np.eye(3),
    "rotation": rotation_about_up(37.0) @ np.array([[1, 0, 0], [0, 0.6, -0.8], [0, 0.8, 0.6]]),
    "improper": rotation_about_up(-71.0) @ np.diag([1.0, -1.0, 1.0]),
    "mirror-x": np.diag([-1.0, 1.0, 1.0]),
}


@pytest.mark.parametrize("name", sorted(FRAMES))
def test_radiance_matches_mitsuba_eval(llvm_variant, name):
    data = np.random.default_rng(5).random((17, 32, 3)).astype(np.float32)
    env = LatLongEnvMap(data, to_world=FRAMES[name])
    d = random_directions(4000, seed=6)
    np.testing.assert_allclose(mitsuba_eval(env.to_mitsuba(), d), env.radiance(d), atol=F32_TOL)


def _exr_latlong(tmp_path, h=17, w=33, duplicate=True):
    import OpenEXR

    px = np.random.default_rng(7).random((h, w, 3)).astype(np.float32)
    if duplicate:
        px[:, -1] = px[:, 0]
    path = tmp_path / "latlong.exr"
    write_openexr(path, px, envmap=OpenEXR.ENVMAP_LATLONG)
    return path, px


def test_openexr_latlong_is_represented_exactly(tmp_path):
    path, px = _exr_latlong(tmp_path)
    env = load_envmap(path)  # header attribute -> rows="openexr"
    assert env.options["rows"] == "openexr" and env.width == px.shape[1] - 1
    d = random_directions(5000, seed=8)
    # float64 on both sides; residual is rounding only
    np.testing.assert_allclose(env.radiance(d), openexr_latlong_bilinear(px, d), atol=1e-12)


def test_openexr_latlong_through_mitsuba(tmp_path, llvm_variant):
    path, px = _exr_latlong(tmp_path)
    env = load_envmap(path, rotate=20.0)
    d = random_directions(4000, seed=9)
    world_to_file = rotation_about_up(20.0)  # the file's direction is R^T ω
    expect = openexr_latlong_bilinear(px, d @ world_to_file)
    np.testing.assert_allclose(mitsuba_eval(env.to_mitsuba(), d), expect, atol=F32_TOL)


def test_openexr_seam_mismatch_is_averaged_and_recorded(tmp_path):
    path, px = _exr_latlong(tmp_path, duplicate=False)
    env = load_envmap(path)
    assert env.options["openexr_seam_averaged"] is True
    # the average is stored as float32 (rounding 6e-8 relative): 1e-6
    np.testing.assert_allclose(env.data[:, 0], 0.5 * (px[:, 0] + px[:, -1]), rtol=1e-6)
    assert env.options["openexr_seam_max_difference"] == pytest.approx(
        np.abs(px[:, 0] - px[:, -1]).max(), rel=1e-6)


def test_orientation_latlong_file(shared_data, llvm_variant):
    import OpenEXR

    path = shared_data / "orientation_latlong.exr"
    raw = np.asarray(OpenEXR.File(str(path)).channels()["RGBA"].pixels, dtype=np.float64)[..., :3]
    env = load_envmap(path)
    seam = env.options["openexr_seam_max_difference"]
    assert seam <= 2 * 2.0**-10  # the last column repeats the first to half-float rounding
    d = random_directions(20000, seed=10)
    expect = openexr_latlong_bilinear(raw, d)
    # exact away from the seam column; at most the seam difference next to it
    np.testing.assert_allclose(env.radiance(d), expect, atol=seam + 1e-9)
    got = mitsuba_eval(env.to_mitsuba(), d)
    np.testing.assert_allclose(got, expect, atol=seam + F32_TOL * 1024 / 32)
