"""Colour-space conversion to linear Rec.709 and the OpenEXR chromaticities attribute."""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import load_envmap
from shref.envmap.colourspace import conversion_matrix, to_working_space
from shref.errors import ShrefInputError

from ._helpers import write_openexr

ACESCG_CHROMATICITIES = (0.713, 0.293, 0.165, 0.830, 0.128, 0.044, 0.32168, 0.33767)
REC709_CHROMATICITIES = (0.64, 0.33, 0.30, 0.60, 0.15, 0.06, 0.3127, 0.3290)


def _map(tmp_path, pixels, **header):
    path = tmp_path / "map.exr"
    write_openexr(path, pixels, **header)
    return path


def test_conversion_is_colour_science_with_cat02():
    import colour

    rgb = np.random.default_rng(30).random((50, 3))
    got, info = to_working_space(rgb, colour_space="acescg")
    expect = colour.RGB_to_RGB(rgb, colour.RGB_COLOURSPACES["ACEScg"],
                               colour.RGB_COLOURSPACES["ITU-R BT.709"],
                               chromatic_adaptation_transform="CAT02")
    np.testing.assert_allclose(got, expect, rtol=1e-6)  # float32 output
    assert info["chromatic_adaptation"] == "CAT02"


@pytest.mark.parametrize("space", ["ACEScg", "ACES2065-1", "ITU-R BT.2020", "Display P3"])
def test_white_stays_white(space):
    # Chromatic adaptation maps the source white to D65 and the white point to RGB
    # (1, 1, 1) in both spaces, so (1, 1, 1) is fixed; colour-science derives the
    # normalised primary matrices from the white point (measured <= 2.5e-10: ACES2065-1's
    # published matrix is rounded), so 1e-9.
    import colour

    m = conversion_matrix(colour.RGB_COLOURSPACES[space])
    np.testing.assert_allclose(m @ np.ones(3), np.ones(3), atol=1e-9)


def test_chromaticities_attribute_is_honoured(tmp_path):
    px = np.random.default_rng(31).random((8, 16, 3)).astype(np.float32) * 0.5 + 0.25
    from_attr = load_envmap(_map(tmp_path, px, chromaticities=ACESCG_CHROMATICITIES),
                            negative="clamp")
    explicit = load_envmap(_map(tmp_path, px), colour_space="acescg", negative="clamp")
    np.testing.assert_allclose(from_attr.data, explicit.data, rtol=2e-4)  # attribute is f32
    assert from_attr.options["colour_space"] == "file chromaticities"
    # ACEScg (AP1) red x = 0.713 (SMPTE S-2014-004), stored as float32 in the attribute
    assert from_attr.options["file_chromaticities"][0] == pytest.approx(0.713)
    rec709 = load_envmap(_map(tmp_path, px, chromaticities=REC709_CHROMATICITIES))
    np.testing.assert_array_equal(rec709.data, px)
    assert "conversion_matrix" not in rec709.options


def test_out_of_gamut_follows_the_negative_policy(tmp_path):
    px = np.zeros((8, 16, 3), np.float32)
    px[3, 5] = (0.0, 1.0, 0.0)  # saturated ACEScg green is outside Rec.709 (R < 0)
    px[px.sum(-1) == 0] = 0.5
    path = _map(tmp_path, px)
    with pytest.raises(ShrefInputError, match=r"after conversion from acescg.*row 3, col 5"):
        load_envmap(path, colour_space="acescg")
    env = load_envmap(path, colour_space="acescg", negative="clamp")
    assert env.data.min() >= 0 and env.options["negative_clamped"] == 1
    with pytest.raises(ShrefInputError, match="unknown colour space"):
        load_envmap(path, colour_space="sRGB-ish")
