"""Bad input: ShrefInputError naming the file and the problem; the CLI exits with 2."""

from __future__ import annotations

import numpy as np
import pytest

from shref.cli import main
from shref.envmap import load_envmap
from shref.envmap.cube import FACE_NAMES
from shref.errors import ShrefInputError

from ._helpers import write_openexr


def _faces_dir(tmp_path, sizes=None, names=FACE_NAMES):
    sizes = sizes or {}
    for name in names:
        h, w = sizes.get(name, (8, 8))
        write_openexr(tmp_path / f"sky_{name}.exr", np.full((h, w, 3), 0.5, np.float32))
    return tmp_path


def _expect(path_part, match, call):
    with pytest.raises(ShrefInputError, match=match) as info:
        call()
    assert path_part in str(info.value)
    return info.value


def test_missing_file(tmp_path):
    p = tmp_path / "nope.exr"
    _expect(str(p), "no such file", lambda: load_envmap(p))


@pytest.mark.parametrize("name", ["kerner_env_cube.exr", "footprint_court_px.hdr"])
def test_truncated_files(shared_data, tmp_path, name):
    data = (shared_data / name).read_bytes()
    p = tmp_path / name
    p.write_bytes(data[: len(data) // 3])
    _expect(str(p), "cannot decode", lambda: load_envmap(p))


def test_faces_of_unequal_size(tmp_path):
    d = _faces_dir(tmp_path, sizes={"py": (4, 4)})
    _expect("sky_py.exr", r"face py is 4x4 but face px .* is 8x8",
            lambda: load_envmap(d, layout="cube-faces"))


def test_face_not_square(tmp_path):
    d = _faces_dir(tmp_path, sizes={"nz": (8, 6)})
    _expect("sky_nz.exr", "not square", lambda: load_envmap(d, layout="cube-faces"))


def test_wrong_face_count(tmp_path):
    d = _faces_dir(tmp_path, names=FACE_NAMES[:5])
    _expect(str(d), "no complete set of six", lambda: load_envmap(d, layout="cube-faces"))
    _expect("sky_{face}.exr", r"missing .*sky_nz\.exr",
            lambda: load_envmap(d / "sky_{face}.exr"))


def test_unknown_layout_and_undetectable_aspect(tmp_path):
    p = tmp_path / "odd.exr"
    write_openexr(p, np.ones((3, 7, 3), np.float32))
    _expect(str(p), "unknown layout 'panorama'", lambda: load_envmap(p, layout="panorama"))
    err = _expect(str(p), "cannot tell the layout of a 7x3", lambda: load_envmap(p))
    for choice in ("latlong", "cube-faces", "cube-stacked", "cross-horizontal", "probe"):
        assert choice in str(err)
    _expect(str(p), "stacked cube map is s wide and 6s high",
            lambda: load_envmap(p, layout="cube-stacked"))
    _expect(str(p), "cross-vertical image is 3N x 4N",
            lambda: load_envmap(p, layout="cross-vertical"))
    _expect(str(p), "do not apply to layout 'probe'",
            lambda: load_envmap(p, layout="probe", rows="centres"))


def test_nonfinite_texels(tmp_path):
    px = np.ones((8, 16, 3), np.float32)
    px[2, 7, 1] = np.nan
    px[5, 1, 0] = np.inf
    p = tmp_path / "nan.exr"
    write_openexr(p, px)
    _expect(str(p), r"2 texels are NaN or infinite, at \(row 2, col 7\), \(row 5, col 1\)",
            lambda: load_envmap(p))
    env = load_envmap(p, nonfinite="zero")
    assert env.options["nonfinite_replaced"] == 2 and np.isfinite(env.data).all()
    # also through a cube face: the face file is named
    (tmp_path / "faces").mkdir()
    d = _faces_dir(tmp_path / "faces")
    write_openexr(d / "sky_ny.exr", np.where(np.arange(8)[:, None, None] == 3, np.nan,
                                             np.ones((8, 8, 3))).astype(np.float32))
    _expect("sky_ny.exr", r"NaN or infinite, at \(row 3, col 0\)",
            lambda: load_envmap(d, layout="cube-faces"))


def test_negative_texels(tmp_path):
    px = np.ones((8, 16, 3), np.float32)
    px[4, 4, 2] = -0.5
    p = tmp_path / "neg.exr"
    write_openexr(p, px)
    _expect(str(p), r"negative radiance .* \(row 4, col 4\)", lambda: load_envmap(p))
    assert load_envmap(p, negative="clamp").data.min() == 0.0
    assert load_envmap(p, negative="keep").data.min() == -0.5


def test_cli_exits_2(tmp_path, capsys):
    px = np.ones((8, 16, 3), np.float32)
    px[1, 1] = np.nan
    bad = tmp_path / "nan.exr"
    write_openexr(bad, px)
    out = str(tmp_path / "c.json")
    base = ["project", "--order", "2", "-o", out]
    assert main([*base, str(tmp_path / "missing.exr")]) == 2
    assert main([*base, str(bad)]) == 2
    assert "NaN" in capsys.readouterr().err
    assert main([*base, str(bad), "--nonfinite", "zero", "--frame", "bogus"]) == 2
    assert main([*base, str(bad), "--nonfinite", "zero", "--colour-space", "nope"]) == 2
    assert main([*base, str(tmp_path), "--layout", "cube-faces"]) == 2
    assert main([*base, str(bad), "--nonfinite", "zero", "--frame", "x,-z,y", "--rotate", "15",
                 "--colour-space", "acescg", "--negative", "clamp"]) == 0
