"""``map_size`` (headers only) against what ``load_envmap`` really renders, per layout."""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import load_envmap
from shref.envmap.imageio import write_exr
from shref.envmap.size import map_size


def _rendered(spec, **options):
    data = load_envmap(spec, **options).to_latlong().data
    return data.shape[1], data.shape[0]


@pytest.mark.parametrize("shape, name, options", [
    ((16, 32), "sky.exr", {}),                                     # lat-long 2:1
    ((16, 32), "sky.exr", {"rows": "centres"}),                    # 2H + 1 rows
    ((48, 8), "cube.exr", {}),                                     # stacked 1:6
    ((24, 32), "cross.exr", {}),                                   # horizontal cross 4:3
    ((32, 24), "cross.exr", {}),                                   # vertical cross 3:4
    ((8, 8), "x_probe.exr", {}),                                   # a probe by name
    ((8, 8), "face.exr", {"layout": "probe"}),                     # a probe when told
])
def test_map_size_is_what_load_envmap_renders(tmp_path, shape, name, options):
    path = write_exr(tmp_path / name, np.full((*shape, 3), 0.5, np.float32))
    size = map_size(str(path), layout=options.get("layout", "auto"), rows=options.get("rows"))
    assert (size.width, size.height) == _rendered(path, **options)
    assert size.decoded == shape[0] * shape[1]


def test_map_size_of_cube_faces_and_builtins(tmp_path):
    for face in ("px", "nx", "py", "ny", "pz", "nz"):
        write_exr(tmp_path / f"sky_{face}.exr", np.full((4, 4, 3), 0.5, np.float32))
    pattern = str(tmp_path / "sky_{face}.exr")
    size = map_size(pattern)
    assert (size.width, size.height) == _rendered(pattern) and size.decoded == 6 * 16
    size = map_size(str(tmp_path), layout="cube-faces")
    assert (size.width, size.height) == _rendered(tmp_path, layout="cube-faces")
    for spec in ("builtin:constant", "builtin:sun_disk", "builtin:lobe?power=4&width=64"):
        size = map_size(spec)
        assert (size.width, size.height) == _rendered(spec), spec


def test_map_size_reads_no_special_file_and_no_missing_one(tmp_path):
    import os

    os.mkfifo(tmp_path / "sky_px.exr")  # would block if opened
    assert map_size(str(tmp_path / "missing.exr")) is None
    assert map_size(str(tmp_path / "sky_px.exr")) is None
    assert map_size(str(tmp_path), layout="cube-faces") is None
