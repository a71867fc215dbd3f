"""CubeEnvMap: nearest-texel radiance, exact solid angles, quadrature, readers and layouts."""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import load_envmap
from shref.envmap.builtin import polynomial_map
from shref.envmap.cube import (
    FACE_NAMES,
    CubeEnvMap,
    face_directions,
    rectangle_solid_angle,
    texel_edges,
    texel_nodes,
    texel_solid_angles,
)
from shref.envmap.frames import rotation_about_up
from shref.envmap.read_cube import CROSS_LAYOUTS, cross_from_faces
from shref.errors import ShrefInputError
from shref.sh.basis import real_sh
from shref.sh.projection import project
from shref.sh.quadrature_cube import project_cube_drjit, project_cube_numpy
from shref.sh.rotation import sphere_quadrature

from ._helpers import write_openexr

IMPROPER = rotation_about_up(25.0) @ np.diag([1.0, 1.0, -1.0])


def _faces_of(function, n, to_world=None, grid="centres"):
    """Faces holding function(world direction) at each texel's sample point."""
    to_world = np.eye(3) if to_world is None else to_world
    a = texel_nodes(n, grid)
    aa, bb = np.meshgrid(a, a)  # aa: column coordinate, bb: row coordinate
    return np.stack([function(face_directions(f, aa, bb).reshape(-1, 3) @ to_world.T)
                     .reshape(n, n, 3) for f in range(6)]).astype(np.float32)


@pytest.mark.parametrize("grid", ["centres", "corners"])
def test_solid_angles_are_exact(grid):
    n = 9
    omega = texel_solid_angles(n, grid)
    assert 6 * omega.sum() == pytest.approx(4 * np.pi, rel=1e-14)
    # against a fine midpoint integral of the gnomonic Jacobian over one texel
    e = texel_edges(n, grid)
    t = (np.arange(400) + 0.5) / 400
    a = e[2] + t * (e[3] - e[2])
    b = e[0] + t * (e[1] - e[0])
    aa, bb = np.meshgrid(a, b)
    numeric = ((1 + aa**2 + bb**2) ** -1.5).mean() * (e[3] - e[2]) * (e[1] - e[0])
    # midpoint rule error ~ (h/400)^2 / 24 * |J''| < 1e-9 relative
    assert omega[0, 2] == pytest.approx(numeric, rel=1e-8)
    assert rectangle_solid_angle(-1.0, 1.0, -1.0, 1.0) == pytest.approx(4 * np.pi / 6)


@pytest.mark.parametrize("grid", ["centres", "corners"])
def test_radiance_is_the_nearest_texel(grid):
    n = 6
    faces = np.random.default_rng(11).random((6, n, n, 3)).astype(np.float32)
    env = CubeEnvMap(faces, to_world=IMPROPER, grid=grid)
    a = texel_nodes(n, grid) * (1 - 1e-9)  # keep 'corners' edge nodes inside their face
    aa, bb = np.meshgrid(a, a)
    for f in range(6):
        world = face_directions(f, aa, bb).reshape(-1, 3) @ IMPROPER.T
        np.testing.assert_array_equal(env.radiance(world).reshape(n, n, 3), faces[f])


@pytest.mark.parametrize("grid", ["centres", "corners"])
def test_drjit_kernel_matches_numpy_reference(llvm_variant, grid):
    faces = np.random.default_rng(12).random((6, 8, 8, 3)).astype(np.float32)
    for order in (0, 3, 5):
        ref = project_cube_numpy(faces, IMPROPER, order, grid=grid)
        got = project_cube_drjit(faces, IMPROPER, order, grid=grid)
        # same float64 rule, different summation order: rounding only
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_texel_integrals_against_brute_force():
    # Independent rule: s x s sub-rectangles, basis at each one's centre direction times
    # its exact solid angle (midpoint rule, error ~ s^-2). The default Gauss rule must lie
    # within the brute-force error, estimated by Richardson as |b(2s) - b(s)| / 3.
    n, order = 4, 4
    faces = np.random.default_rng(13).random((6, n, n, 3))
    e = texel_edges(n)

    def brute(s):
        out = np.zeros(((order + 1) ** 2, 3))
        for f in range(6):
            for r in range(n):
                for c in range(n):
                    ea = np.linspace(e[c], e[c + 1], s + 1)
                    eb = np.linspace(e[r], e[r + 1], s + 1)
                    am, bm = np.meshgrid(0.5 * (ea[1:] + ea[:-1]), 0.5 * (eb[1:] + eb[:-1]))
                    w = rectangle_solid_angle(ea[None, :-1], ea[None, 1:],
                                              eb[:-1, None], eb[1:, None])
                    y = real_sh(face_directions(f, am, bm).reshape(-1, 3) @ IMPROPER.T, order)
                    out += np.outer((y * w.reshape(-1, 1)).sum(0), faces[f, r, c])
        return out

    b1, b2 = brute(16), brute(32)
    bound = np.abs(b2 - b1).max() / 3 * 2  # x2: safety over the asymptotic estimate
    got = project_cube_numpy(faces, IMPROPER, order)
    assert np.abs(got - b2).max() < bound
    assert bound < 1e-4  # the check has teeth: the brute force itself is that accurate


def test_band_limited_map_converges_second_order(llvm_variant):
    # L(ω) is a degree-2 polynomial; its exact SH come from an exact product rule. The
    # nearest-texel map differs by O(h) per texel with first-order terms cancelling over
    # symmetric texels, so the error must fall ~4x per doubling of N (measured 4.0x).
    pm = polynomial_map()
    d, w = sphere_quadrature(8)
    exact = (real_sh(d, 4) * w[:, None]).T @ pm.radiance(d)
    errors = []
    for n in (8, 16, 32):
        env = CubeEnvMap(_faces_of(pm.radiance, n, IMPROPER), to_world=IMPROPER)
        c = project(env, 4).coefficients
        errors.append(np.abs(c - exact).max() / np.abs(exact).max())
    assert errors[0] < 2e-3  # measured 8.6e-4 at N = 8
    assert errors[1] < errors[0] / 3.5 and errors[2] < errors[1] / 3.5


def test_to_latlong_samples_the_nearest_texel():
    faces = np.random.default_rng(14).random((6, 5, 5, 3)).astype(np.float32)
    env = CubeEnvMap(faces, to_world=IMPROPER)
    ll = env.to_latlong()
    assert (ll.width, ll.height) == (20, 11) and env.mitsuba_is_exact is False
    from shref.envmap.latlong import latlong_directions

    world = latlong_directions(20, 11).reshape(-1, 3) @ IMPROPER.T
    np.testing.assert_array_equal(ll.data.reshape(-1, 3), env.radiance(world).astype(np.float32))


@pytest.mark.parametrize("layout", sorted(CROSS_LAYOUTS))
def test_cross_round_trip_and_seams(tmp_path, layout):
    n = 16
    faces = np.random.default_rng(15).random((6, n, n, 3)).astype(np.float32)
    path = tmp_path / "cross.exr"
    write_openexr(path, cross_from_faces(faces, layout))
    env = load_envmap(path)  # aspect 4:3 / 3:4 -> this cross
    assert env.options["cross"] == layout
    np.testing.assert_array_equal(env.faces, faces)
    # Seams: a smooth map written into canonical faces and unfolded into the cross must be
    # continuous across every edge shared inside the cross. Adjacent texel centres are at
    # most 2/N rad apart and |grad(1 + d)| <= 1, so a jump is <= 2/N = 0.125 (measured
    # 0.046); one face turned by 90 degrees gives 1.17 (measured).
    smooth = _faces_of(lambda d: 1.0 + d, n)
    image = cross_from_faces(smooth, layout)
    rows, cols, cells = CROSS_LAYOUTS[layout]
    occupied = {(r, c) for r, c, _ in cells.values()}
    jumps = []
    for r, c in occupied:
        if (r, c + 1) in occupied:
            jumps.append(np.abs(image[r * n:(r + 1) * n, (c + 1) * n - 1]
                                - image[r * n:(r + 1) * n, (c + 1) * n]).max())
        if (r + 1, c) in occupied:
            jumps.append(np.abs(image[(r + 1) * n - 1, c * n:(c + 1) * n]
                                - image[(r + 1) * n, c * n:(c + 1) * n]).max())
    # across a correct seam the two pixels are one pixel (2/n of the face's [-1, 1]) apart and
    # |∂(1 + d)/∂u| <= 1, so the jump is < 2/n; a misplaced face jumps by O(1)
    assert len(jumps) == 5 and max(jumps) < 2.0 / n


def test_openexr_stacked_cube_follows_the_manifest_formula(tmp_path):
    # Build an OpenEXR CUBE image pixel by pixel from the MANIFEST's face formulas with a
    # smooth map, read it, and look up each pixel's own direction: it must return that pixel.
    import OpenEXR

    s = 8
    m = s - 1
    pm = polynomial_map()
    y, x = np.mgrid[0:s, 0:s]
    coords = {0: (m - y, x), 1: (m - y, m - x), 2: (x, m - y), 3: (x, y), 4: (m - x, m - y),
              5: (x, m - y)}
    image = np.zeros((6 * s, s, 3), np.float32)
    dirs = []
    for f in range(6):
        pxc, pyc = coords[f]
        a, b = 2.0 * pxc / m - 1, 2.0 * pyc / m - 1
        comps = [a, b]
        comps.insert(f // 2, np.full_like(a, 1.0 if f % 2 == 0 else -1.0))
        d = np.stack(comps, -1).reshape(-1, 3)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        image[f * s:(f + 1) * s] = pm.radiance(d).reshape(s, s, 3)
        dirs.append(d)
    path = tmp_path / "cube.exr"
    write_openexr(path, image, envmap=OpenEXR.ENVMAP_CUBE)
    env = load_envmap(path)
    assert isinstance(env, CubeEnvMap) and env.grid == "corners"
    for f in range(6):
        inner = dirs[f] * np.where(np.arange(3) == f // 2, 1.0, 1 - 1e-9)  # edges: own face
        inner /= np.linalg.norm(inner, axis=1, keepdims=True)
        np.testing.assert_array_equal(env.radiance(inner).reshape(s, s, 3).astype(np.float32),
                                      image[f * s:(f + 1) * s])


def _edge_seam_metric(env: CubeEnvMap) -> float:
    """Mean |Δ log(1 + L)| between the two texels met across every cube edge."""
    t = np.linspace(-1, 1, 402)[1:-1]
    n = env.size
    delta = 1.0 / n  # half a texel, in face units
    diffs = []
    for f in range(6):
        for a, b in [(np.full_like(t, 1.0), t), (np.full_like(t, -1.0), t),
                     (t, np.full_like(t, 1.0)), (t, np.full_like(t, -1.0))]:
            edge = face_directions(f, a, b)
            inside = face_directions(f, a * (1 - delta) if a[0] in (1, -1) else a,
                                     b * (1 - delta) if b[0] in (1, -1) else b)
            outward = edge - inside
            outward /= np.linalg.norm(outward, axis=1, keepdims=True)
            across = edge + delta * outward
            across /= np.linalg.norm(across, axis=1, keepdims=True)
            li = env.local_radiance(inside).mean(1)
            lo = env.local_radiance(across).mean(1)
            diffs.append(np.abs(np.log1p(li) - np.log1p(lo)))
    return float(np.concatenate(diffs).mean())


def test_footprint_court_faces_are_seam_consistent(shared_data):
    env = load_envmap(shared_data / "footprint_court_{face}.hdr")
    assert [env.options["faces"][n].endswith(f"_{n}.hdr") for n in FACE_NAMES] == [True] * 6
    good = _edge_seam_metric(env)
    # MANIFEST: 0.0043 across edges for this assignment (this sampling, corners included:
    # 0.0076), below the 0.010 between neighbouring pixels inside a face; the alternatives
    # give 0.08-0.31 there (0.14-0.22 here).
    assert good < 0.010
    for swap in [(4, 5), (0, 1), (2, 3)]:  # front/back, +-X, +-Y swapped
        order = list(range(6))
        order[swap[0]], order[swap[1]] = order[swap[1]], order[swap[0]]
        alt = CubeEnvMap(env.faces[order])
        # measured 0.14-0.22 for the swaps vs 0.0076 for the right faces (>= 18x): 5x has margin
        assert _edge_seam_metric(alt) > 5 * good


def test_footprint_court_directory_and_glTF_names(shared_data, tmp_path):
    by_pattern = load_envmap(shared_data / "footprint_court_{face}.hdr")
    # the directory holds exactly one px..nz set among other maps: a library unless the
    # layout is given
    with pytest.raises(ShrefInputError, match="a folder of maps is a library"):
        load_envmap(shared_data)
    by_dir = load_envmap(shared_data, layout="cube-faces")
    np.testing.assert_array_equal(by_dir.faces, by_pattern.faces)
    gltf = {"px": "right", "nx": "left", "py": "top", "ny": "bottom", "pz": "front",
            "nz": "back"}
    for face, word in gltf.items():
        target = shared_data / f"footprint_court_{face}.hdr"
        (tmp_path / f"specular_{word}_0.hdr").symlink_to(target)
    with pytest.raises(ShrefInputError, match="a folder of maps is a library"):
        load_envmap(tmp_path)  # a folder is a library even when it holds only six faces
    np.testing.assert_array_equal(load_envmap(tmp_path, layout="cube-faces").faces,
                                  by_pattern.faces)
    # solid-angle mean over all six faces, MANIFEST table: 0.2702, 0.2409, 0.3125
    mean = project(by_pattern, 0).coefficients[0] / np.sqrt(4 * np.pi)
    np.testing.assert_allclose(mean, [0.2702, 0.2409, 0.3125], atol=5e-5)  # 4 printed digits
