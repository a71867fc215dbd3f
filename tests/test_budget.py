"""Every command estimates its memory (and a long run its time) before any work (issue 21).

Through the CLI: ``SHREF_MAX_MEMORY`` below a command's estimate refuses it with exit 2 and
one line (the largest term, the estimate, the limit, the variable) before anything is read
or written; long runs print one estimate line on stderr; and the estimate of a small
render is within the stated factor of the peak RSS a fresh process really reaches.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import shref  # noqa: F401  (sets up libLLVM before drjit loads)
from shref._cost import Workload, estimate, is_long
from shref.cli import build_parser, main
from shref.cli._budget import BUILDERS
from shref.cli.common import check_flags
from shref.envmap.imageio import write_exr

ROOT = Path(__file__).resolve().parents[1]


def _error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("shref: error: "), err
    return err[0]


def _map(tmp_path, w=64, h=32, name="sky.exr"):
    return write_exr(tmp_path / name, np.full((h, w, 3), 0.5, np.float32))


def _commands(tmp_path) -> dict[str, list[str]]:
    """One cheap valid invocation per command (each would succeed under the default limit)."""
    sky = str(_map(tmp_path))
    coeffs = tmp_path / "c.json"
    assert main(["project", sky, "--order", "1", "-o", str(coeffs)]) == 0
    gate = tmp_path / "g.toml"
    gate.write_text(f'[[check]]\nname = "a"\nscene = "sphere"\nenvmap = "{sky}"\norder = 1\n'
                    'metric = "rel_rmse"\nthreshold = 0.5\nspp = 1\nresolution = "8x8"\n')
    small = ["--spp", "1", "--resolution", "8x8", "--orders", "0", "--no-progress"]
    out = str(tmp_path / "out")
    return {
        "project": ["project", sky, "--order", "2", "-o", str(tmp_path / "p.json")],
        "fit": ["fit", sky, "--model", "zh3", "-o", str(tmp_path / "f.json")],
        "diagnose": ["diagnose", str(coeffs), "--envmap", sky],
        "export": ["export", str(coeffs), "--format", "glsl"],
        "import": ["import", str(coeffs), "--convention", "shref", "-o",
                   str(tmp_path / "i.json")],
        "render": ["render", "sphere", "--envmap", sky, *small, "-o", out],
        "transfer": ["transfer", "sphere", "--order", "1", "--samples", "4", "-o", out],
        "report": ["report", "sphere", "--envmap", sky, *small, "-o", out],
        "recommend": ["recommend", "--envmap", sky, *small],
        "gate": ["gate", str(gate)],
        "sweep": ["sweep", sky, *small, "-o", out],
        "bench": ["bench", "--quick", "-o", out],
    }


def test_every_command_has_a_builder():
    from shref.cli import COMMANDS

    assert set(BUILDERS) == set(COMMANDS)


@pytest.mark.parametrize("command", ["project", "fit", "diagnose", "export", "import",
                                     "render", "transfer", "report", "recommend", "gate",
                                     "sweep", "bench"])
def test_every_command_refuses_above_the_memory_limit_before_any_work(
        tmp_path, monkeypatch, capsys, command):
    argv = _commands(tmp_path)[command]
    capsys.readouterr()
    before = sorted(p.name for p in tmp_path.iterdir())
    monkeypatch.setenv("SHREF_MAX_MEMORY", "2**20")  # 1 MiB: below every command's floor
    assert main(argv) == 2
    line = _error(capsys)
    assert f"{command} would need an estimated" in line
    assert "more than shref's limit of 1 MiB" in line and "SHREF_MAX_MEMORY" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_the_refusal_names_the_map_and_its_size(tmp_path, monkeypatch, capsys):
    """A map too big for the limit: the message names the file and its texels; one MiB
    more than the estimate lets it run."""
    sky = _map(tmp_path, 1024, 512)
    argv = ["render", "sphere", "--envmap", str(sky), "--spp", "1", "--resolution", "8x8",
            "--orders", "0", "--no-cache", "--no-progress", "-o", str(tmp_path / "r")]
    args = build_parser().parse_args(argv)
    check_flags(args)
    need = estimate(BUILDERS["render"](args)).bytes
    monkeypatch.setenv("SHREF_MAX_MEMORY", str(need - 1))
    assert main(argv) == 2
    line = _error(capsys)
    assert line.startswith(f"shref: error: {sky}: render would need an estimated")
    assert "the map, rendered by Mitsuba (524,288 texels)" in line
    assert not (tmp_path / "r").exists()
    monkeypatch.setenv("SHREF_MAX_MEMORY", str(need))
    assert main(argv) == 0


def test_the_issues_16k_report_is_refused_up_front(tmp_path, monkeypatch, capsys):
    """The issue's case, a 16384 x 8192 map in a 16x16, 1-spp report (12 GB measured): the
    estimate comes from the header alone, so a Radiance header without pixels reproduces
    it; the default limit refuses it before anything is decoded. Raised above the estimate,
    the run goes on to the reader, which finds the pixels missing."""
    monkeypatch.delenv("SHREF_MAX_MEMORY", raising=False)
    sky = tmp_path / "sky16k.hdr"
    sky.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 8192 +X 16384\n")
    argv = ["report", "sphere", "--envmap", str(sky), "--spp", "1", "--resolution", "16x16",
            "--no-progress", "-o", str(tmp_path / "r")]
    assert main(argv) == 2
    line = _error(capsys)
    assert line.startswith(f"shref: error: {sky}: report would need an estimated 11.6 GiB")
    assert "(134,217,728 texels)" in line and "limit of 8.0 GiB" in line
    monkeypatch.setenv("SHREF_MAX_MEMORY", "2**34")
    assert main(argv) == 2
    line = _error(capsys)
    assert "would need" not in line and str(sky) in line  # the reader's own refusal
    assert not (tmp_path / "r").exists()


def test_the_default_limit_refuses_the_issues_report_at_the_texel_cap():
    """A map at the texel cap (2^28) is refused by the default 8 GiB in a report, and
    projected within it; a 4096 x 2048 one is far below."""
    def report(texels, rows):
        return estimate(Workload("report", map_texels=texels, rendered_texels=texels,
                                 rendered_rows=rows, project_order=8, render_pixels=256,
                                 spp=1, renders=2, basis_order=8))

    assert report(2**28, 16384).bytes > 8 * 2**30
    assert report(4096 * 2048, 2048).bytes < 2**30
    project = estimate(Workload("project", map_texels=2**28, rendered_texels=2**28,
                                rendered_rows=16384, project_order=2))
    assert project.bytes < 8 * 2**30  # a map shref reads can always be projected


def _workload(argv: str):
    args = build_parser().parse_args(shlex.split(argv))
    check_flags(args)
    return BUILDERS[args.command](args)


@pytest.mark.parametrize("argv", [
    "recommend --envmap builtin:constant --orders 0-60",  # the issue's --max-order 60
    "project builtin:polynomial --order 128 -o x.json",  # the issue's --orders 0-128
    "report --orders 0-40 --resolution 64x64",  # (0-128 at 256x256: SHREF_MAX_RENDER_VALUES)
    "project builtin:constant --order 2 --method montecarlo --samples 2147483648 -o x.json",
    "render sphere --envmap builtin:constant --orders 0-17 -o x",  # the issue: orders > 16
])
def test_the_issues_long_runs_are_long(argv):
    w = _workload(argv)
    assert is_long(w, estimate(w))


def test_default_runs_are_not_announced():
    for argv in ("report", "project builtin:sunsky --order 8 -o x.json",
                 "recommend --envmap builtin:constant"):
        w = _workload(argv)
        assert not is_long(w, estimate(w)), argv


def test_a_long_run_prints_its_estimate_first(tmp_path, capsys):
    """Order 17 of a closed-form map is quick but above the announced order (the issue:
    orders > 16); order 16 is not announced: one stderr line with the time and memory."""
    assert main(["project", "builtin:constant", "--order", "16", "-o",
                 str(tmp_path / "c.json")]) == 0
    assert capsys.readouterr().err == ""
    assert main(["project", "builtin:constant", "--order", "17", "-o",
                 str(tmp_path / "c.json")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("shref: project: estimated "), err
    assert "of memory" in err[0] and "factor of 3" in err[0]


_PEAK_CHILD = """
import sys
from shref.cli import main
rc = main(sys.argv[2:])
with open('/proc/self/status') as f:  # this process image's peak (reset by exec)
    hwm = next(line.split()[1] for line in f if line.startswith('VmHWM:'))
open(sys.argv[1], 'w').write(hwm)
sys.exit(rc)
"""


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="needs Linux /proc")
def test_memory_estimate_within_its_factor_of_a_measured_peak(tmp_path):
    """A fresh ``shref render`` of a 2048 x 1024 map (the map's term is the largest): its
    peak RSS within a factor 1.35 of the estimate either way (docs/hardening.md: this case
    measured 1.10, all 29 cases 0.82-1.24; 1.35 leaves that spread as margin and still
    fails when the per-texel cost of a rendered map is doubled or halved). The peak is the
    child's own VmHWM: ``wait4``'s ``ru_maxrss`` would count the pytest process it was
    forked from (getrusage keeps the maximum across exec)."""
    sky = _map(tmp_path, 2048, 1024)
    argv = ["render", "sphere", "--envmap", str(sky), "--spp", "1", "--resolution", "8x8",
            "--orders", "0-2", "--no-cache", "--no-progress", "-o", str(tmp_path / "r")]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    hwm = tmp_path / "hwm"
    proc = subprocess.run([sys.executable, "-c", _PEAK_CHILD, str(hwm), *argv], env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    peak = int(hwm.read_text()) * 1024  # kB
    args = build_parser().parse_args(argv)
    check_flags(args)
    predicted = estimate(BUILDERS["render"](args)).bytes
    assert 1 / 1.35 <= predicted / peak <= 1.35, (predicted / 2**20, peak / 2**20)


def test_fixed_channels_are_the_integrators():
    from shref._cost import FIXED_CHANNELS
    from shref.reference.integrator import channel_layout

    assert FIXED_CHANNELS == len(["R", "G", "B", "A"]) + len(channel_layout(-1))


def test_orders_0_128_refused_before_the_projection(monkeypatch, capsys, tmp_path):
    """The issue's ``--orders 0-128`` at the default 256x256: a film of 16,661 channels per
    pixel is above SHREF_MAX_RENDER_VALUES. The renderer refused it only after the order-128
    projection had run; the budget refuses it first, with the renderer's message."""
    import shref.measure.run as run

    def never(*args, **kwargs):
        raise AssertionError("projected before the refusal")

    monkeypatch.setattr(run, "project", never)
    assert main(["report", "--orders", "0-128", "-o", str(tmp_path / "r")]) == 2
    line = _error(capsys)
    assert "16661 channels" in line and "SHREF_MAX_RENDER_VALUES" in line
    assert not (tmp_path / "r").exists()
