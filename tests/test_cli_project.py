"""`shref project`: writes coefficients, exit 2 with one clear line on bad input."""

from __future__ import annotations

import numpy as np
import pytest

from shref.cli import main
from shref.sh.coefficients import load_coefficients


def test_project_builtin(tmp_path, capsys):
    out = tmp_path / "c.json"
    assert main(["project", "builtin:constant?radiance=2", "--order", "3", "-o", str(out)]) == 0
    sh = load_coefficients(out)
    assert sh.order == 3
    # c_00 = L·√(4π) exactly (exact quadrature; repr() JSON round trip is exact): float64
    # rounding of the quadrature sum only
    np.testing.assert_allclose(sh.coefficients[0], 2 * np.sqrt(4 * np.pi), rtol=1e-14)
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["project", "/no/such.exr", "--order", "2"], "no such file"),
        (["project", "builtin:constant", "--order", "-1"], "must be >= 0"),
        (["project", "builtin:constant", "--order", "100000"], "limit"),
        (["project", "builtin:nonesuch", "--order", "2"], "unknown built-in"),
        (["project", "builtin:constant?radiance=-1", "--order", "2"], "non-negative"),
        (["project", "builtin:constant", "--order", "2", "--method", "magic"],
         "unknown projection"),
    ],
)
def test_bad_input_exits_2(tmp_path, capsys, argv, message):
    out = tmp_path / "c.json"
    assert main([*argv, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_not_an_image(tmp_path, capsys):
    bad = tmp_path / "x.exr"
    bad.write_bytes(b"hello world, not an image")
    assert main(["project", str(bad), "--order", "2", "-o", str(tmp_path / "c.json")]) == 2
    assert str(bad) in capsys.readouterr().err


def test_usage_error_exits_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["project"])
    assert info.value.code == 2
