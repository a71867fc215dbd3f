"""shref's own regression gate over built-in scenes and maps, and a caught regression."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import tomllib

from shref.cli import main
from shref.sh.basis import real_sh
from shref.sh.coefficients import SHCoefficients

GATES = Path(__file__).resolve().parents[1] / "gates" / "builtin.toml"


def test_builtin_gate_passes(tmp_path, capsys, llvm_variant):
    junit = tmp_path / "gate.xml"
    code = main(["gate", str(GATES), "--junit", str(junit), "--json", str(tmp_path / "r.json")])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "FAIL" not in out and junit.is_file()
    results = json.loads((tmp_path / "r.json").read_text())
    # every check the gate file declares was run (counted from the file itself, not the code)
    assert results["quantity"].startswith("E/pi") and "Mitsuba 3" in results["frame"]
    assert results["sh_convention"]["normalisation"].startswith("orthonormal")
    declared = tomllib.loads(GATES.read_text(encoding="utf-8"))["check"]
    assert results["passed"] and len(results["checks"]) == len(declared)


def _naive_projection(latlong, order, *, solid_angle: bool) -> np.ndarray:
    """A deliberately wrong bake: pixel-centred rows (θ = π(i+0.5)/H, the textbook rule
    Mitsuba's rows-on-poles map does not follow) and optionally no sin θ weights."""
    h, w, _ = latlong.data.shape
    theta = np.pi * (np.arange(h) + 0.5) / h
    phi = 2 * np.pi * (np.arange(w) + 0.5) / w
    t, p = np.meshgrid(theta, phi, indexing="ij")
    local = np.stack([np.sin(p) * np.sin(t), np.cos(t), -np.cos(p) * np.sin(t)], -1)
    world = local.reshape(-1, 3) @ latlong.to_world.T
    weight = (np.sin(t) if solid_angle else np.full_like(t, 2 / np.pi)) * (np.pi / h) * (
        2 * np.pi / w)
    basis = real_sh(world, order) * weight.reshape(-1, 1)
    return basis.T @ latlong.data.reshape(-1, 3).astype(np.float64)


def test_baseline_catches_degraded_projections(tmp_path, capsys, llvm_variant):
    from shref.envmap import load_envmap

    spec = "builtin:sun_sky?width=32"  # coarse on purpose: 32x17 nodes
    latlong = load_envmap(spec).to_latlong()
    gate = """
[defaults]
scene = "sphere"
spp = 64
resolution = "48x48"

[[check]]
name = "bake order 2"
envmap = "{spec}"
order = 2
metric = "rel_rmse"
threshold = 0.5
baseline_margin = 0.005
{extra}
"""
    good = tmp_path / "good.toml"
    good.write_text(gate.format(spec=spec, extra=""))
    base = tmp_path / "base.json"
    assert main(["gate", str(good), "--json", str(base)]) == 0
    for label, solid in (("pixel_centred", True), ("no_solid_angle", False)):
        bad = SHCoefficients(_naive_projection(latlong, 2, solid_angle=solid))
        bad.save(tmp_path / f"{label}.json")
        theirs = tmp_path / f"{label}.toml"
        theirs.write_text(gate.format(spec=spec, extra=f'coefficients = "{label}.json"'))
        capsys.readouterr()
        assert main(["gate", str(theirs), "--baseline", str(base)]) == 1, label
        assert "WORSE than baseline" in capsys.readouterr().out
