"""Named frames, axis-permutation parsing, rotate= and their composition in load_envmap."""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import LatLongEnvMap, load_envmap
from shref.envmap.frames import FRAMES, parse_frame, rotation_about_up, user_frame
from shref.errors import ShrefInputError

from ._helpers import random_directions, write_openexr


def test_every_named_frame_is_orthogonal_and_sourced():
    for frame in FRAMES.values():
        m = frame.matrix
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)  # exact 0/±1 entries
        # each frame cites where it comes from: a sentence, not an empty or placeholder string
        assert len(frame.source) > 20


def test_probe_frame_makes_the_ict_fit_a_rotation_about_up():
    # MANIFEST: ICT lat-long -> R&H is proper; with the probe frame the composite must be a
    # rotation about +Y (two unmirrored panoramas differ by a turn only).
    m = FRAMES["ict-latlong"].matrix
    # entries are exactly 0/±1, so det is exactly ±1; approx only for LAPACK's arithmetic
    assert np.linalg.det(m) == pytest.approx(1.0)
    np.testing.assert_allclose(m @ [0, 1, 0], [0, 1, 0], atol=1e-12)
    # grace_latlong_pbrt is upside down (MANIFEST): improper
    assert np.linalg.det(FRAMES["grace-pbrt"].matrix) == pytest.approx(-1.0)


def test_axis_permutation_string():
    d = random_directions(5, seed=1)
    m = parse_frame("x,-z,y")
    np.testing.assert_array_equal(d @ m.T, np.stack([d[:, 0], -d[:, 2], d[:, 1]], axis=1))
    for bad in ("x,x,y", "x,y", "x,-w,y", "nonsense"):
        with pytest.raises(ShrefInputError):
            parse_frame(bad)
    with pytest.raises(ShrefInputError):
        parse_frame([[1, 0, 0], [0, 2, 0], [0, 0, 1]])


def test_rotation_about_up_shifts_latlong_columns_exactly():
    # A turn by 360 k / W degrees is a roll of the columns by k: independent of any formula
    # for the rotation matrix beyond its angle and sign convention (content moves to smaller u).
    rng = np.random.default_rng(2)
    data = rng.random((7, 12, 3)).astype(np.float32)
    k = 3
    turned = LatLongEnvMap(data, to_world=rotation_about_up(360.0 * k / 12))
    rolled = LatLongEnvMap(np.roll(data, -k, axis=1))
    d = random_directions(500, seed=3)
    # the rotated direction differs from the rolled lookup by float64 rounding of cos/sin
    # (~1e-16) times the bilinear slope (texels <= 1 over 1/12 turn): ~1e-15
    np.testing.assert_allclose(turned.radiance(d), rolled.radiance(d), atol=1e-12)
    # cos(π/2) = 6e-17 in float64
    np.testing.assert_allclose(rotation_about_up(90) @ [0, 0, -1], [-1, 0, 0], atol=1e-15)


def test_user_frame_applies_rotate_after_frame():
    m = user_frame("z-up", 30.0)
    # the same float64 product: rounding only (assert_allclose's default rtol 1e-7 is loose)
    np.testing.assert_allclose(m, rotation_about_up(30.0) @ FRAMES["z-up"].matrix)
    with pytest.raises(ShrefInputError):
        user_frame(None, float("nan"))


def test_load_envmap_composes_frame_rotate_and_native(tmp_path):
    # OpenEXR LATLONG: native correction R_y(180/(W-1)); user part R_y(rotate) @ frame.
    h, w = 9, 17
    px = np.random.default_rng(4).random((h, w, 3)).astype(np.float32)
    px[:, -1] = px[:, 0]
    import OpenEXR

    path = tmp_path / "ll.exr"
    write_openexr(path, px, envmap=OpenEXR.ENVMAP_LATLONG)
    env = load_envmap(path, frame="x,-z,y", rotate=15.0)
    expect = rotation_about_up(15.0) @ parse_frame("x,-z,y") @ rotation_about_up(180.0 / (w - 1))
    # a product of three float64 rotations: rounding ~1e-16
    np.testing.assert_allclose(env.to_world, expect, atol=1e-12)
    with pytest.raises(ShrefInputError, match="not both"):
        load_envmap(path, frame="z-up", to_world=np.eye(3))


#: Ramamoorthi & Hanrahan 2001, Fig. 2 (Grace Cathedral) and Rost 2006 §12.3 (Uffizi), in
#: their basis (no Condon-Shortley phase), order L00, L1-1, L10, L11, L2-2, L2-1, L20, L21, L22.
PUBLISHED = {
    "grace": [[.79, .44, .54], [.39, .35, .60], [-.34, -.18, -.27], [-.29, -.06, .01],
              [-.11, -.05, -.12], [-.26, -.22, -.47], [-.16, -.09, -.15], [.56, .21, .14],
              [.21, -.05, -.30]],
    "uffizi": [[.32, .31, .35], [.37, .37, .43], [0, 0, 0], [-.01, -.01, -.01],
               [-.02, -.02, -.03], [-.01, -.01, -.01], [-.28, -.28, -.32], [0, 0, 0],
               [-.24, -.24, -.28]],
}


@pytest.mark.parametrize("name, file, frame, scale", [
    ("grace", "grace_latlong_pbrt.exr", "grace-pbrt", 10.0),  # file is 1/10 of R&H's scale
    ("uffizi", "uffizi_ict_256x128.hdr", "ict-latlong", 0.1),  # Rost's table is 1/10 (MANIFEST)
])
def test_named_frames_reproduce_published_coefficients(shared_data, llvm_variant, name, file,
                                                       frame, scale):
    # World coefficients -> R&H probe frame (the 'probe' frame maps it to world) -> R&H's
    # basis, which lacks the Condon-Shortley phase (sign flip for m = ±1).
    from shref.sh import project
    from shref.sh.rotation import change_frame

    env = load_envmap(shared_data / file, rows="centres", frame=frame)
    c = change_frame(project(env, 2).coefficients, FRAMES["probe"].matrix) * scale
    c[[1, 3, 5, 7]] *= -1
    published = np.asarray(PUBLISHED[name])
    # MANIFEST: better than 1% of the largest coefficient; the tables print 2 decimals
    # (±0.005), so 1% of the largest plus that rounding.
    assert np.abs(c - published).max() <= 0.01 * np.abs(published).max() + 0.005


def test_latlong_radiance_normalises_directions():
    # Mitsuba's wi is unit; a scaled direction must give the same texel lookup (θ from
    # arccos(y) of a non-unit vector was wrong). One division: float64 rounding, 1e-12.
    data = np.random.default_rng(8).random((9, 16, 3)).astype(np.float32)
    env = LatLongEnvMap(data)
    d = random_directions(200, seed=9)
    np.testing.assert_allclose(env.radiance(0.5 * d), env.radiance(d), atol=1e-12)
