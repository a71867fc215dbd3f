"""``shref report`` on bad input: exit 2, one clear line, no report directory."""

from __future__ import annotations

import pytest

from shref.cli import main


@pytest.mark.parametrize("argv, message", [
    (["--orders", "5-2"], "orders '5-2'"),
    (["--orders", "x"], "orders 'x'"),
    (["--orders", "-1"], "orders"),
    (["--resolution", "64"], "resolution '64'"),
    (["--resolution", "0x64"], "resolution"),
    (["--spp", "0"], "--spp"),
    (["--envmap", "builtin:nosuchmap"], "unknown built-in map"),
    (["--envmap", "does/not/exist.exr"], "no such file"),
])
def test_bad_options_exit_2_without_report(tmp_path, capsys, argv, message):
    out = tmp_path / "reports" / "r"
    assert main(["report", *argv, "-o", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()
    assert not (tmp_path / "reports").exists() or list((tmp_path / "reports").iterdir()) == []


def test_default_envmap_is_a_builtin_that_loads():
    from shref.cli.report import default_envmap
    from shref.envmap import load_envmap

    spec = default_envmap()
    assert spec.startswith("builtin:")
    assert load_envmap(spec).name
