"""Every input read as what it is, or refused (exit 2 naming the file), through the CLI.

Map headers shref cannot honour (luminance-chroma, integer channels, data windows),
Radiance EXPOSURE/COLORCORR (applied: checked against the same radiance stored without
them), a layout contradicting the file's envmap attribute, declared coefficient
conventions, scene meshes chosen by ``$param`` defaults (cache keys), PLY meshes Mitsuba
would crash on, non-regular files (a FIFO must not block), non-finite renders, degenerate
chromaticities.
"""

from __future__ import annotations

import json
import os

import numpy as np
import OpenEXR
import pytest

import shref  # noqa: F401  (sets up libLLVM before drjit loads)
from shref.cli import main
from shref.envmap.imageio import write_exr

RENDER = ["--resolution", "8x8", "--spp", "1", "--orders", "0", "--no-progress"]
_HEADER = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("shref: error: "), err
    return err[0]


def _project(path, out, *extra):
    return main(["project", str(path), "--order", "1", "-o", str(out), *extra])


def _c00(out) -> np.ndarray:
    return np.asarray(json.loads(out.read_text())["coefficients"][0])


# -- OpenEXR header facts ---------------------------------------------------------------

def _exr(path, channels, **header):
    OpenEXR.File({**_HEADER, **header}, channels).write(str(path))
    return path


@pytest.mark.parametrize("case, text", [
    ("luminance-chroma", "luminance-chroma"),
    ("uint", "hold integers (UINT)"),
    ("data-window", "is not the display window"),
    ("chromaticities", "unusable chromaticities"),
])
def test_exr_headers_shref_cannot_honour_refused(tmp_path, capsys, case, text):
    y = np.ones((8, 16), np.float32)
    path = tmp_path / f"{case}.exr"
    if case == "luminance-chroma":
        _exr(path, {"Y": y, "RY": 0.1 * y, "BY": 0.2 * y})
    elif case == "uint":
        _exr(path, {c: np.ones((8, 16), np.uint32) for c in "RGB"})
    elif case == "data-window":  # 16 x 8 pixels of a 32 x 16 display window
        _exr(path, {"RGB": np.ones((8, 16, 3), np.float32)}, dataWindow=((4, 2), (19, 9)),
             displayWindow=((0, 0), (31, 15)))
    else:  # all three primaries at one point: no colour space (was LinAlgError)
        _exr(path, {"RGB": np.ones((8, 16, 3), np.float32)},
             chromaticities=(0.3, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3127, 0.329))
    assert _project(path, tmp_path / "c.json") == 2
    line = _error(capsys)
    assert str(path) in line and text in line
    assert not (tmp_path / "c.json").exists()


def test_luminance_only_exr_is_grey(tmp_path):
    path = _exr(tmp_path / "y.exr", {"Y": np.full((8, 16), 0.5, np.float32)})
    rgb = write_exr(tmp_path / "rgb.exr", np.full((8, 16, 3), 0.5, np.float32))
    assert _project(path, tmp_path / "y.json") == 0
    assert _project(rgb, tmp_path / "rgb.json") == 0
    np.testing.assert_array_equal(_c00(tmp_path / "y.json"), _c00(tmp_path / "rgb.json"))


def test_layout_contradicting_the_envmap_attribute(tmp_path, capsys):
    # a 2:1 image whose header says cube: auto reads the header, an explicit layout is
    # refused unless forced
    cube = _exr(tmp_path / "cube.exr", {"RGB": np.ones((8, 16, 3), np.float32)},
                envmap=OpenEXR.ENVMAP_CUBE)
    for layout in ("latlong", "probe"):
        assert _project(cube, tmp_path / "c.json", "--layout", layout) == 2
        line = _error(capsys)
        assert "envmap attribute says CUBE" in line and "--force-layout" in line
    assert _project(cube, tmp_path / "c.json", "--layout", "latlong", "--force-layout") == 0


# -- Radiance EXPOSURE= and COLORCORR= (applied) ----------------------------------------

def _hdr(path, value, header_lines=b""):
    import mitsuba as mi

    mi.Bitmap(np.full((8, 16, 3), value, np.float32)).write(str(path))
    data = path.read_bytes()
    i = data.index(b"\n\n")
    path.write_bytes(data[:i] + header_lines + data[i:])
    return path


def test_radiance_exposure_applied(tmp_path, capsys):
    # stored = radiance * EXPOSURE (cumulative) * COLORCORR: 0.5 stored under EXPOSURE=2
    # and EXPOSURE=2 is radiance 0.125, compared with 0.125 stored plainly (all three
    # values are exact in RGBE)
    exposed = _hdr(tmp_path / "e.hdr", 0.5, b"\nEXPOSURE=2\nEXPOSURE=2")
    plain = _hdr(tmp_path / "p.hdr", 0.125)
    assert _project(exposed, tmp_path / "e.json") == 0
    assert _project(plain, tmp_path / "p.json") == 0
    np.testing.assert_array_equal(_c00(tmp_path / "e.json"), _c00(tmp_path / "p.json"))
    corr = _hdr(tmp_path / "c.hdr", 0.5, b"\nCOLORCORR=1 2 4")
    assert _project(corr, tmp_path / "c.json") == 0
    c = _c00(tmp_path / "c.json")
    np.testing.assert_allclose(c / c[0], [1.0, 0.5, 0.25], rtol=1e-12)
    for bad in (b"\nEXPOSURE=0", b"\nEXPOSURE=-1", b"\nEXPOSURE=nan", b"\nEXPOSURE=x",
                b"\nCOLORCORR=1 2"):
        path = _hdr(tmp_path / "bad.hdr", 0.5, bad)
        assert _project(path, tmp_path / "bad.json") == 2
        line = _error(capsys)
        assert str(path) in line and "Radiance" in line, line
        assert not (tmp_path / "bad.json").exists()


# -- declared coefficient conventions ---------------------------------------------------

def test_coefficient_conventions_honoured_or_refused(tmp_path, capsys):
    src = tmp_path / "c.json"
    assert main(["project", "builtin:polynomial", "--order", "2", "-o", str(src)]) == 0
    capsys.readouterr()
    doc = json.loads(src.read_text())
    assert main(["export", str(src), "--format", "seed", "-o", str(tmp_path / "a.txt")]) == 0
    # B, G, R columns declared as such: honoured, the same export
    bgr = {**doc, "convention": {**doc["convention"], "channels": ["B", "G", "R"]},
           "coefficients": [[b, g, r] for r, g, b in doc["coefficients"]]}
    (tmp_path / "bgr.json").write_text(json.dumps(bgr))
    assert main(["export", str(tmp_path / "bgr.json"), "--format", "seed", "-o",
                 str(tmp_path / "b.txt")]) == 0
    assert (tmp_path / "a.txt").read_text() == (tmp_path / "b.txt").read_text()
    capsys.readouterr()
    for key, value in (("channels", ["R", "G", "A"]), ("basis", "complex spherical harmonics"),
                       ("normalisation", "4pi (Schmidt semi-normalised)"),
                       ("colour_space", "ACEScg"), ("index", "FuMa")):
        bad = {**doc, "convention": {**doc["convention"], key: value}}
        (tmp_path / "bad.json").write_text(json.dumps(bad))
        assert main(["export", str(tmp_path / "bad.json"), "--format", "seed"]) == 2
        line = _error(capsys)
        assert "bad.json" in line and key in line


# -- scenes: $param defaults, PLY meshes, non-regular files ------------------------------

def _ply(path, vertices, faces):
    from plyfile import PlyData, PlyElement

    v = np.array([tuple(p) for p in vertices], dtype=[("x", "f4"), ("y", "f4"), ("z", "f4")])
    f = np.empty(len(faces), dtype=[("vertex_indices", "i4", (3,))])
    f["vertex_indices"] = faces
    PlyData([PlyElement.describe(v, "vertex"), PlyElement.describe(f, "face")]).write(str(path))
    return path


_TRI = [(-1, -1, 0), (1, -1, 0), (0, 1, 0)]
_SENSOR = ('<sensor type="perspective"><transform name="to_world"><lookat origin="0, 0, 4" '
           'target="0, 0, 0" up="0, 1, 0"/></transform></sensor>')


def _scene(path, mesh, *, param=False):
    value = "$mesh" if param else mesh
    default = f'<default name="mesh" value="{mesh}"/>' if param else ""
    path.write_text(f'<scene version="3.0.0">{default}{_SENSOR}<shape type="ply">'
                    f'<string name="filename" value="{value}"/></shape></scene>')
    return path


def test_param_default_mesh_in_the_cache_key(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SHREF_CACHE_DIR", str(tmp_path / "cache"))
    _ply(tmp_path / "m.ply", _TRI, [[0, 1, 2]])
    scene = _scene(tmp_path / "s.xml", "m.ply", param=True)
    argv = ["render", str(scene), "--envmap", "builtin:constant", *RENDER]

    def run(out):
        assert main([*argv, "-o", str(tmp_path / out)]) == 0
        meta = json.loads((tmp_path / out / "metadata.json").read_text())
        return meta.get("cache", {}).get("hit", False)  # recorded on hits only

    assert run("a") is False
    assert run("b") is True  # same files: from the cache
    _ply(tmp_path / "m.ply", [(-2, -2, 0), (2, -2, 0), (0, 2, 0)], [[0, 1, 2]])
    assert run("c") is False  # the mesh the default names changed: rendered again
    from shref.sweep.task import scene_content_hash

    before = scene_content_hash(str(scene))
    _ply(tmp_path / "m.ply", _TRI, [[0, 1, 2]])
    assert scene_content_hash(str(scene)) != before  # and the sweep's resume key


@pytest.mark.parametrize("faces, vertices, text", [
    ([[0, 1, 3]], _TRI, "face indices must be 0 .. 2"),  # segfaulted Mitsuba
    ([[0, 1, -1]], _TRI, "face indices must be 0 .. 2"),  # rendered garbage
    ([[0, 1, 2]], [(0, 0, 0), (1, float("nan"), 0), (0, 1, 0)], "NaN or infinite"),
])
def test_bad_ply_meshes_refused(tmp_path, capsys, faces, vertices, text):
    mesh = _ply(tmp_path / "m.ply", vertices, faces)
    scene = _scene(tmp_path / "s.xml", "m.ply")
    for argv in (["render", str(scene), "--envmap", "builtin:constant", *RENDER, "--no-cache",
                  "-o", str(tmp_path / "r")],
                 ["transfer", str(scene), "--order", "-1", "--samples", "4", "-o",
                  str(tmp_path / "t")]):
        assert main(argv) == 2
        line = _error(capsys)
        assert str(mesh) in line and text in line
    assert not (tmp_path / "r").exists() and not (tmp_path / "t").exists()


def test_fifos_refused_not_read(tmp_path, capsys, make_fifo):
    fifo = make_fifo(tmp_path / "map.exr")
    assert _project(fifo, tmp_path / "c.json") == 2
    assert "not a regular file" in _error(capsys)
    assert main(["gate", str(fifo)]) == 2
    assert "not a regular file" in _error(capsys)
    scene = tmp_path / "s.xml"
    scene.write_text('<scene version="3.0.0"><shape type="ply">'
                     '<string name="filename" value="map.exr"/></shape></scene>')
    assert main(["render", str(scene), "--envmap", "builtin:constant", *RENDER,
                 "-o", str(tmp_path / "r")]) == 2
    assert "not a regular file" in _error(capsys)


@pytest.mark.parametrize("estimator", ["plain", "cv"])
def test_non_finite_render_refused_with_the_map_named(tmp_path, capsys, estimator):
    # finite texels near float32 max: Mitsuba's float32 sums of 2 spp overflow to infinity
    # (1 spp has no sum; measured: finite); cv: the control's coefficients overflow first
    # (and a NaN sample would be zeroed by the film, silently: refused before rendering)
    path = write_exr(tmp_path / "huge.exr", np.full((8, 16, 3), 3e38, np.float32))
    assert main(["render", "sphere", "--envmap", str(path), *RENDER, "--spp", "2",
                 "--estimator", estimator, "--no-cache", "-o", str(tmp_path / "r")]) == 2
    line = _error(capsys)
    assert str(path) in line and "not finite" in line
    assert not (tmp_path / "r").exists()


def test_errors_never_quote_the_file(tmp_path, capsys):
    """A file named as a map or a mesh that is really something else (say a password
    file): the message names the file and the problem, never its content."""
    secret = b"root-secret-0123:x:0:0"
    pfm = tmp_path / "a.pfm"
    pfm.write_bytes(b"PF\n" + secret + b" 4\n-1\n" + bytes(64))
    hdr = tmp_path / "a.hdr"
    hdr.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y " + secret + b" +X 8\n")
    text = tmp_path / "mesh.txt"
    text.write_bytes(secret + b"\nmore\n")
    scene = tmp_path / "s.xml"
    scene.write_text(f'<scene version="3.0.0">{_SENSOR}<shape type="ply">'
                     '<string name="filename" value="mesh.txt"/></shape></scene>')
    for argv in (["project", str(pfm), "--order", "1", "-o", str(tmp_path / "c.json")],
                 ["project", str(hdr), "--order", "1", "-o", str(tmp_path / "c.json")],
                 ["render", str(scene), "--envmap", "builtin:constant", *RENDER, "--no-cache",
                  "-o", str(tmp_path / "r")]):
        assert main(argv) == 2, argv
        line = _error(capsys)
        assert secret.decode() not in line and "root-secret" not in line, line


def test_a_folder_of_maps_is_a_library_not_a_cube(tmp_path, capsys):
    """A folder holding one cube's six faces among other maps was read as that cube; now a
    folder is a library everywhere (six faces alone too): a cube is given explicitly."""
    lib = tmp_path / "lib"
    lib.mkdir()
    for face in ("px", "nx", "py", "ny", "pz", "nz"):
        write_exr(lib / f"sky_{face}.exr", np.full((4, 4, 3), 0.5, np.float32))
    for extra in (False, True):  # only the six faces, then with another map beside them
        if extra:
            write_exr(lib / "other.exr", np.full((8, 16, 3), 0.5, np.float32))
        assert _project(lib, tmp_path / "c.json") == 2
        line = _error(capsys)
        assert str(lib) in line and "a folder of maps is a library" in line
        assert "--layout cube-faces" in line and not (tmp_path / "c.json").exists()
    assert _project(lib / "sky_{face}.exr", tmp_path / "p.json") == 0
    assert _project(lib, tmp_path / "d.json", "--layout", "cube-faces") == 0
    np.testing.assert_array_equal(_c00(tmp_path / "d.json"), _c00(tmp_path / "p.json"))


def test_a_square_image_needs_layout_probe(tmp_path, capsys):
    """A square image is one face of a cube as often as an angular probe: read as a probe
    only when told (--layout probe) or when its name says so."""
    face = write_exr(tmp_path / "sky_px.exr", np.full((8, 8, 3), 0.5, np.float32))
    assert _project(face, tmp_path / "c.json") == 2
    line = _error(capsys)
    assert str(face) in line and "--layout probe" in line and "square 8x8" in line
    assert not (tmp_path / "c.json").exists()
    assert _project(face, tmp_path / "c.json", "--layout", "probe") == 0
    named = tmp_path / "grace_probe.exr"
    named.write_bytes(face.read_bytes())
    assert _project(named, tmp_path / "n.json") == 0  # named a probe
    np.testing.assert_array_equal(_c00(tmp_path / "n.json"), _c00(tmp_path / "c.json"))


def _obj(path, text):
    path.write_text(text)
    return path


_OBJ_V = "v -1 -1 0\nv 1 -1 0\nv 0 1 0\n"


@pytest.mark.parametrize("body, text", [
    (_OBJ_V + "f 1 2 4\n", "v indices must be 1 .. 3"),  # Mitsuba: its words, the scene named
    (_OBJ_V + "f 1 2 0\n", "v indices must be 1 .. 3"),
    (_OBJ_V + "f -1 -2 -3\n", "relative (negative)"),  # Mitsuba read it as 2^32 - 1
    ("v -1 -1 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "1 of 3 OBJ vertex positions are NaN"),
    (_OBJ_V + "f 1/1 2/1 3/1\n", "vt indices but the file has no vt"),
    (_OBJ_V + "vn 0 0 1\nf 1//1 2//1 3//2\n", "vn indices must be 1 .. 1"),
    (_OBJ_V + "f 1 2\n", "a face needs at least 3 vertices"),
    ("root:x:0:0:root:/root:/bin/bash\n", "OBJ mesh has no faces"),  # Mitsuba: "normals"
    ("v secret:x:0 0 0\n" + _OBJ_V + "f 1 2 3\n", "line 1 of the OBJ mesh is not a valid v"),
    (_OBJ_V + "f secret 2 3\n", "line 4 of the OBJ mesh is not a valid f"),
])
def test_bad_obj_meshes_refused_naming_the_mesh(tmp_path, capsys, body, text):
    mesh = _obj(tmp_path / "m.obj", body)
    scene = tmp_path / "s.xml"
    scene.write_text(f'<scene version="3.0.0">{_SENSOR}<shape type="obj">'
                     '<string name="filename" value="m.obj"/></shape></scene>')
    assert main(["render", str(scene), "--envmap", "builtin:constant", *RENDER, "--no-cache",
                 "-o", str(tmp_path / "r")]) == 2
    line = _error(capsys)
    assert str(mesh) in line and text in line
    rest = line.replace(str(mesh), "").replace(str(scene), "")
    assert "secret" not in rest and "root" not in rest  # never the file's contents
    assert not (tmp_path / "r").exists()


def test_good_obj_mesh_renders(tmp_path):
    """Comments, groups, polygons and v/vt/vn corners are read; the check passes them."""
    _obj(tmp_path / "m.obj", "# a quad\no quad\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
         "vt 0 0\nvn 0 0 1\nf 1/1/1 2/1/1 3/1/1 4/1/1\n")
    scene = tmp_path / "s.xml"
    scene.write_text(f'<scene version="3.0.0">{_SENSOR}<shape type="obj">'
                     '<string name="filename" value="m.obj"/></shape></scene>')
    assert main(["render", str(scene), "--envmap", "builtin:constant", *RENDER, "--no-cache",
                 "-o", str(tmp_path / "r")]) == 0


@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")
def test_scene_mesh_at_dev_zero_refused_not_hashed(tmp_path, capsys):
    """/dev/zero (read, never written) as a $param default mesh: refused before the cache key
    or the sweep's resume key would hash it (the issue: 1 TB read in 700 s)."""
    scene = _scene(tmp_path / "s.xml", "/dev/zero", param=True)
    for argv in (["render", str(scene), "--envmap", "builtin:constant", *RENDER,
                  "-o", str(tmp_path / "r")],
                 ["recommend", str(scene), "--envmap", "builtin:constant", *RENDER]):
        assert main(argv) == 2
        assert "/dev/zero, which is not a regular file" in _error(capsys)
    from shref.errors import ShrefInputError
    from shref.sweep.task import scene_content_hash

    with pytest.raises(ShrefInputError, match="not a regular file"):
        scene_content_hash(str(scene))
