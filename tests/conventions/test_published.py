"""Published coefficients: R&H 2001 Grace Cathedral (Figure 2) and Rost's Uffizi table.

The maps are read with ``rows="centres"`` (MANIFEST.md: θ = π(i + 0.5)/H,
φ = 2π(j + 0.5)/W, which is Mitsuba's u = (j + 0.5)/W) and a ``to_world`` that puts
MANIFEST's R&H probe frame on Mitsuba's world axes, so that the ``rh2001`` convention
(identity frame) applies as is. Mitsuba's local direction is
d_m = (sin φ sin θ, cos θ, −cos φ sin θ) and MANIFEST's d = (sin θ cos φ, sin θ sin φ,
cos θ) = (−d_m.z, d_m.x, d_m.y). Hence:

* Grace (pbrt): (x, y, z)_RH = (−d_y, −d_z, −d_x) = (−d_m.x, −d_m.y, d_m.z);
* Uffizi (ICT): (x, y, z)_RH = (d_x, d_z, −d_y) = (−d_m.z, d_m.y, −d_m.x).

The published numbers were looked up in public copies: the paper's Figure 2 (two
digits), e.g. quoted as "Taken directly from the original Ramamoorthi paper"; Rost's
Uffizi table from the OpenGL Shading Language shader sources ("Constants for Uffizi
Gallery lighting").
"""

from __future__ import annotations

import numpy as np

from shref.conventions import CONVENTIONS, to_native
from shref.conventions.diagnose import diagnose
from shref.envmap.imageio import read_image
from shref.envmap.read_latlong import latlong_from_pixels
from shref.sh import project

# Ramamoorthi & Hanrahan 2001, Figure 2, Grace Cathedral: L00, L1-1, L10, L11, L2-2,
# L2-1, L20, L21, L22 (r, g, b).
GRACE_RH2001 = np.array([
    [.79, .44, .54], [.39, .35, .60], [-.34, -.18, -.27], [-.29, -.06, .01],
    [-.11, -.05, -.12], [-.26, -.22, -.47], [-.16, -.09, -.15], [.56, .21, .14],
    [.21, -.05, -.30]])

# Rost, OpenGL Shading Language 2nd ed. §12.3, Uffizi Gallery.
UFFIZI_ROST = np.array([
    [0.3168843, 0.3073441, 0.3495361], [0.3711289, 0.3682168, 0.4292092],
    [-0.0034406, -0.0031891, -0.0039797], [-0.0084237, -0.0087049, -0.0116718],
    [-0.0190313, -0.0192164, -0.0250836], [-0.0110002, -0.0102972, -0.0119522],
    [-0.2787319, -0.2752035, -0.3184335], [0.0011448, 0.0009613, 0.0008975],
    [-0.2419374, -0.2410955, -0.2842899]])

GRACE_TO_WORLD = np.diag([-1.0, -1.0, 1.0])
UFFIZI_TO_WORLD = np.array([[0.0, 0, -1], [0, 1, 0], [-1, 0, 0]])


def _rh(shared_data, name, to_world, rows="centres"):
    image = read_image(shared_data / name)
    env = latlong_from_pixels(image.pixels, rows=rows, to_world=to_world)
    sh = project(env, 2)
    return sh, to_native(sh, CONVENTIONS["rh2001"])


def test_grace_reproduces_rh2001_figure2(shared_data):
    """Better than 1 % of the largest coefficient (the task's bound).

    pbrt-v2's conversion stores 1/10 of the probe's radiance: MANIFEST's solid-angle mean
    0.022387 gives L00 = 0.022387 · 4π · 0.282095 = 0.0794 = 0.79/10, so the comparison is
    at 10×. The paper prints two digits (rounding up to 0.005 = 0.63 % of 0.79); measured
    0.94 %.
    """
    sh, theirs = _rh(shared_data, "grace_latlong_pbrt.exr", GRACE_TO_WORLD)
    err = np.abs(10 * theirs - GRACE_RH2001).max() / np.abs(GRACE_RH2001).max()
    assert err < 0.01, err
    d = diagnose(GRACE_RH2001, sh, convention="rh2001")
    assert d.explained and d.differences == ("a factor 9.935 applied",)


def test_grace_pole_rows_are_worse(shared_data):
    """Placing the file's rows on the poles (Mitsuba's default) misplaces them: > 1 %."""
    _, theirs = _rh(shared_data, "grace_latlong_pbrt.exr", GRACE_TO_WORLD, rows="poles")
    err = np.abs(10 * theirs - GRACE_RH2001).max() / np.abs(GRACE_RH2001).max()
    # the same 1 % bound as the correct placement above must now be exceeded
    assert err > 0.01


def test_uffizi_reproduces_ten_times_rost(shared_data):
    """MANIFEST: 10× Rost's table to 0.4 % of the largest coefficient; asserted < 1 %."""
    sh, theirs = _rh(shared_data, "uffizi_ict_256x128.hdr", UFFIZI_TO_WORLD)
    ref = 10 * UFFIZI_ROST
    err = np.abs(theirs - ref).max() / np.abs(ref).max()
    assert err < 0.01, err
    # diagnose from the plain shref projection (no to_world): the probe frame is found
    plain = project(latlong_from_pixels(read_image(shared_data / "uffizi_ict_256x128.hdr")
                                        .pixels, rows="centres"), 2)
    d = diagnose(UFFIZI_ROST, plain)
    assert d.explained
    assert "a factor 0.1" in d.message or "0.1" in d.message
