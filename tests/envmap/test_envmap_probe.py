"""Angular-map light probes: synthesised from an analytic map, read back, SH compared."""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import LatLongEnvMap, load_envmap
from shref.envmap.builtin import polynomial_map
from shref.envmap.frames import FRAMES, rotation_about_up
from shref.envmap.probe import probe_directions, probe_lookup
from shref.sh import project
from shref.sh.basis import real_sh
from shref.sh.rotation import sphere_quadrature

from ._helpers import write_openexr


def _synthetic_probe(n, function, frame):
    """Probe pixels: function(world direction of each pixel centre), 0 outside r = 1."""
    d, inside = probe_directions(n)
    px = function(d.reshape(-1, 3) @ frame.T).reshape(n, n, 3)
    return np.where(inside[..., None], px, 0.0).astype(np.float32)


def test_probe_directions_follow_the_manifest_formula():
    d, inside = probe_directions(4)
    # pixel (row 0, col 3): u = 0.75, v = 0.75 -> r = 1.06 > 1: outside
    assert not inside[0, 3]
    # pixel (row 1, col 2): u = v = 0.25, r = 0.3536, θ = π r, φ = 45°
    theta = np.pi * np.hypot(0.25, 0.25)
    expect = [np.sin(theta) * np.cos(np.pi / 4), np.sin(theta) * np.sin(np.pi / 4), np.cos(theta)]
    np.testing.assert_allclose(d[1, 2], expect, atol=1e-15)


def test_lookup_returns_pixels_at_their_centres():
    n = 16
    px = np.random.default_rng(20).random((n, n, 3))
    d, inside = probe_directions(n)
    got = probe_lookup(px, d[inside])
    np.testing.assert_allclose(got, px[inside], atol=1e-12)


def test_default_frame_puts_the_probe_centre_at_plus_z(tmp_path):
    n = 32
    px = np.zeros((n, n, 3), np.float32)
    px[n // 2 - 1:n // 2 + 1, n // 2 - 1:n // 2 + 1] = 1.0  # a bright spot at the centre
    path = tmp_path / "spot_probe.exr"
    write_openexr(path, px)
    env = load_envmap(path)  # 1:1 and named a probe -> probe
    assert isinstance(env, LatLongEnvMap) and env.options["resampled_from"] == "probe"
    # the centre node samples only the 2x2 spot texels (1.0) and the back only zeros;
    # float32 storage: 1e-6
    np.testing.assert_allclose(env.radiance(np.array([[0.0, 0.0, 1.0]])), 1.0, atol=1e-6)
    np.testing.assert_allclose(env.radiance(np.array([[0.0, 0.0, -1.0]])), 0.0, atol=1e-6)


@pytest.mark.parametrize("frame_name", ["probe", "z-up"])
def test_probe_sh_converges_to_the_analytic_map(tmp_path, llvm_variant, frame_name):
    # The analytic map is a degree-2 polynomial (exact SH by a product rule). Pixels hold
    # it at the pixel centres; shref interpolates bilinearly in the probe, then bilinearly
    # on its lat-long: an O(h^2) error (ratio 4 per doubling ideally; the angular map's
    # singular back point lowers it: measured 3.0x at 64 -> 128, 3.5x at 128 -> 256).
    pm = polynomial_map()
    d, w = sphere_quadrature(8)
    exact = (real_sh(d, 4) * w[:, None]).T @ pm.radiance(d)
    frame = rotation_about_up(40.0) @ FRAMES[frame_name].matrix
    errors = []
    for n in (64, 128):
        path = tmp_path / f"probe{n}.exr"
        write_openexr(path, _synthetic_probe(n, pm.radiance, frame))
        env = load_envmap(path, layout="probe", frame=frame_name, rotate=40.0)
        assert (env.width, env.height) == (2 * n, n + 1)
        c = project(env, 4).coefficients
        errors.append(np.abs(c - exact).max() / np.abs(exact).max())
    assert errors[1] < 3e-4  # measured 1.4e-4 with the default frame
    assert errors[1] < errors[0] / 2.5


def test_wrong_frame_is_detected(tmp_path, llvm_variant):
    # The same probe read with the mirrored (identity) frame must be far off: teeth.
    pm = polynomial_map()
    d, w = sphere_quadrature(8)
    exact = (real_sh(d, 2) * w[:, None]).T @ pm.radiance(d)
    path = tmp_path / "probe.exr"
    write_openexr(path, _synthetic_probe(64, pm.radiance, FRAMES["probe"].matrix))
    c = project(load_envmap(path, frame="mitsuba"), 2).coefficients
    assert np.abs(c - exact).max() / np.abs(exact).max() > 1e-2
