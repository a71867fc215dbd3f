"""Resource limits (shref.limits) and the header checks that apply them before decoding."""

from __future__ import annotations

import json

import numpy as np
import pytest

from shref import limits
from shref.cli import main
from shref.envmap import load_envmap
from shref.envmap.headers import check_header
from shref.envmap.imageio import read_image, write_exr
from shref.errors import ShrefInputError
from shref.sh.coefficients import SHCoefficients, load_coefficients

PIXELS = np.random.default_rng(3).uniform(0.1, 2.0, (8, 16, 3)).astype(np.float32)


def _write_all(tmp_path):
    """The same 16 x 8 map as EXR, Radiance and PFM."""
    import mitsuba as mi

    paths = {"exr": tmp_path / "m.exr", "hdr": tmp_path / "m.hdr", "pfm": tmp_path / "m.pfm"}
    write_exr(paths["exr"], PIXELS)
    mi.Bitmap(PIXELS).write(str(paths["hdr"]))
    mi.Bitmap(PIXELS).write(str(paths["pfm"]))
    return paths


def test_defaults_and_overrides(monkeypatch):
    for name, (var, default, _) in limits.LIMITS.items():
        monkeypatch.delenv(var, raising=False)
        assert limits.limit(name) == default
    monkeypatch.setenv("SHREF_MAX_TEXELS", "2**10")
    assert limits.limit("texels") == 1024
    monkeypatch.setenv("SHREF_MAX_TEXELS", "1_000")
    assert limits.limit("texels") == 1000
    for bad in ("0", "-5", "lots", "2**"):
        monkeypatch.setenv("SHREF_MAX_TEXELS", bad)
        with pytest.raises(ShrefInputError, match="SHREF_MAX_TEXELS"):
            limits.limit("texels")
    with pytest.raises(ValueError, match="unknown limit"):
        limits.limit("nonesuch")


def test_check_functions(monkeypatch):
    monkeypatch.setenv("SHREF_MAX_TEXELS", "100")
    assert limits.check_texels(10, 10) == 100
    with pytest.raises(ShrefInputError, match=r"f\.exr: .*\(11 x 10\): 110 .*SHREF_MAX_TEXELS"):
        limits.check_texels(11, 10, path="f.exr")
    with pytest.raises(ShrefInputError, match="x 6"):
        limits.check_texels(5, 5, layers=6)
    for w, h in ((0, 4), (4, -1), (True, 4), (2.5, 4)):
        with pytest.raises(ShrefInputError):
            limits.check_texels(w, h)
    monkeypatch.setenv("SHREF_MAX_SAMPLES", "1000")
    assert limits.check_samples(np.int64(1000)) == 1000
    with pytest.raises(ShrefInputError, match="SHREF_MAX_SAMPLES"):
        limits.check_samples(1001)
    monkeypatch.setenv("SHREF_MAX_RENDER_PIXELS", "64")
    assert limits.check_render_pixels(8, 8) == 64
    with pytest.raises(ShrefInputError, match="SHREF_MAX_RENDER_PIXELS"):
        limits.check_render_pixels(8, 9)
    monkeypatch.setenv("SHREF_MAX_SPP", "16")
    with pytest.raises(ShrefInputError, match="SHREF_MAX_SPP"):
        limits.check_spp(17)


@pytest.mark.parametrize("fmt", ["exr", "hdr", "pfm"])
def test_maps_above_the_cap_are_refused_before_decoding(tmp_path, monkeypatch, fmt):
    path = _write_all(tmp_path)[fmt]
    monkeypatch.setenv("SHREF_MAX_TEXELS", str(16 * 8))
    assert read_image(path).pixels.shape == (8, 16, 3)
    monkeypatch.setenv("SHREF_MAX_TEXELS", str(16 * 8 - 1))
    with pytest.raises(ShrefInputError, match=rf"{path}: .*\(16 x 8\): 128 .*SHREF_MAX_TEXELS"):
        read_image(path)


def test_centred_rows_count_the_texels_mitsuba_renders(tmp_path, monkeypatch):
    path = _write_all(tmp_path)["exr"]
    monkeypatch.setenv("SHREF_MAX_TEXELS", str(16 * 17 - 1))  # 2H+1 rows as Mitsuba renders
    load_envmap(path)
    with pytest.raises(ShrefInputError, match=r"\(16 x 17\)"):
        load_envmap(path, rows="centres")


def test_cli_exits_2_and_writes_nothing(tmp_path, monkeypatch, capsys):
    path = _write_all(tmp_path)["exr"]
    out = tmp_path / "c.json"
    monkeypatch.setenv("SHREF_MAX_TEXELS", "64")
    assert main(["project", str(path), "--order", "2", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "SHREF_MAX_TEXELS" in err and str(path) in err and "Traceback" not in err
    assert not out.exists()
    monkeypatch.setenv("SHREF_MAX_SAMPLES", "10")
    assert main(["project", "builtin:constant", "--order", "2", "--samples", "11",
                 "-o", str(out)]) == 2
    assert "SHREF_MAX_SAMPLES" in capsys.readouterr().err and not out.exists()


def test_json_size_cap(tmp_path, monkeypatch):
    path = SHCoefficients(np.ones((9, 3))).save(tmp_path / "c.json")
    size = path.stat().st_size
    monkeypatch.setenv("SHREF_MAX_JSON_BYTES", str(size))
    assert load_coefficients(path).order == 2
    monkeypatch.setenv("SHREF_MAX_JSON_BYTES", str(size - 1))
    with pytest.raises(ShrefInputError, match="SHREF_MAX_JSON_BYTES"):
        load_coefficients(path)


def test_json_strictness(tmp_path):
    doc = SHCoefficients(np.ones((4, 3)), standard_error=np.full((4, 3), 0.1)).to_json_dict()
    path = tmp_path / "c.json"
    cases = {
        "standard_error": ([[-1.0, 0, 0]] * 4, "non-negative"),
        "quantity": (["radiance"], "'quantity'"),
        "coefficients": ([[1, 2, True]] * 4, "only numbers"),
    }
    for key, (value, message) in cases.items():
        path.write_text(json.dumps({**doc, key: value}))
        with pytest.raises(ShrefInputError, match=message):
            load_coefficients(path)
    path.write_text(json.dumps(doc))
    assert load_coefficients(path).standard_error[0, 0] == 0.1


def test_radiance_orientation_and_xyze(tmp_path):
    import colour

    hdr = _write_all(tmp_path)["hdr"]
    flipped = tmp_path / "flipped.hdr"
    flipped.write_bytes(hdr.read_bytes().replace(b"-Y 8 +X 16", b"+Y 8 +X 16"))
    with pytest.raises(ShrefInputError, match="resolution line"):
        read_image(flipped)
    # an XYZE file written here (Mitsuba's own writer mis-strides XYZ pixels)
    m, e = np.frexp(PIXELS.max(axis=-1))
    mantissa = np.floor(PIXELS * (256.0 / np.ldexp(1.0, e))[..., None]).astype(np.uint8)
    rgbe = np.concatenate([mantissa, (e + 128).astype(np.uint8)[..., None]], axis=-1)
    assert tuple(rgbe[0, 0, :2]) != (2, 2)  # so the pixels are read flat, not as RLE
    xyz = tmp_path / "xyz.hdr"
    xyz.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 8 +X 16\n" + rgbe.tobytes())
    decoded = mantissa * np.ldexp(1.0, e - 8)[..., None]  # the RGBE value, exactly
    expected = colour.XYZ_to_RGB(decoded, colour.RGB_COLOURSPACES["sRGB"],
                                 apply_cctf_encoding=False)
    # Mitsuba converts in float32 with its own rounding of the sRGB/D65 matrix: measured
    # max difference 6e-4 absolute, 1.1e-4 of the largest value; 1e-3 leaves margin
    np.testing.assert_allclose(read_image(xyz).pixels, expected, rtol=1e-3, atol=1e-3)


def test_headers_of_the_real_maps_match_their_decoded_shapes(shared_data):
    for path in sorted(shared_data.iterdir()):
        if path.suffix.lower() not in (".exr", ".hdr"):
            continue
        header = check_header(path, path.read_bytes()[:16], path.stat().st_size)
        h, w = read_image(path).pixels.shape[:2]
        assert (header.width, header.height) == (w, h), path.name
