"""Models inside measure(): imaging over the reference's own samples, reports, decisions.

Renders are small and seeded (sphere, 32x32, 16 spp per seed) and shared by the module.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from shref.cli import main
from shref.measure import RunSettings, measure
from shref.reference.normal_pass import render_normal_functions

from ._quadrature import random_normals

MAP = "builtin:sun_sky?width=64"
SPECS = ("sh-l1-geomerics", "zh3", "ambient-cube", "sg?lobes=6", "ambient-dice",
         "ambient-dice-bezier?colour=ycocg", "sg?lobes=6&fit=running-average&samples=500",
         "sh?order=2&window=hann", "sh?order=1")
SMALL = {"spp": 16, "resolution": (32, 32)}


@pytest.fixture(scope="module")
def measured(tmp_path_factory, llvm_variant):
    settings = RunSettings(envmap=MAP, orders=(0, 1, 2, 3), models=SPECS, **SMALL)
    return measure(settings, progress=False)


def test_every_model_is_a_prediction_with_its_storage(measured):
    p = measured.predictions
    models = measured.model_predictions()
    assert list(models) == ["sh-l1-geomerics", "zh3", "ambient-cube", "sg?lobes=6",
                            "ambient-dice", "ambient-dice-bezier?colour=ycocg",
                            "sg?lobes=6&fit=running-average&samples=500"]
    for key, pred in models.items():
        assert pred.model == pred.family == key and pred.order is None
        assert pred.floats == pred.coefficients.floats
        assert np.all(np.isfinite(pred.image)) and pred.image.max() > 0
        assert set(measured.metrics[key]) == {"unshadowed", "shadowed"}
    # SH specs become SH predictions: order 1 was already measured, hann is new
    assert "sh:2+hann" in p and p["sh:2+hann"].family == "sh+hann"
    assert [k for k in p if k.startswith("sh:1")] == ["sh:1"]


def test_zh3_from_moments_equals_its_normal_pass(measured):
    """ZH3's E is SH of order 2: imaged exactly from the basis moments. The normal pass
    over the same samples must give the same image to float32 accumulation (both sum the
    same samples; 2e-6 of the peak)."""
    pred = measured.predictions["zh3"]
    passed = render_normal_functions(measured.render,
                                     {"zh3": pred.coefficients.drjit_function()})["zh3"]
    assert np.abs(passed - pred.image).max() <= 2e-6 * pred.image.max()


def _lipschitz(model) -> float:
    """Largest |E(a) - E(b)|/|a - b| over 20000 random pairs 0.02 rad apart (E/π)."""
    a = random_normals(20000, 2)
    t = np.cross(a, random_normals(20000, 3))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    b = a * math.cos(0.02) + t * math.sin(0.02)
    fa, fb = (model.irradiance(x, divide_by_pi=True) for x in (a, b))
    return float(np.max(np.abs(fa - fb)) / 0.02)


def test_normal_pass_images_match_numpy_at_the_pixel_normals(measured):
    """A covered pixel is the mean of f over its samples' normals; those lie within one
    pixel's angular spacing δ of the mean normal, so |pixel - f(n̄)| <= 1.5 Lip(f) δ
    (1.5: the Lipschitz constant is estimated from 20000 pairs) + float32 rounding."""
    render = measured.render
    inside = render.mask >= 1 - 1e-6
    inside[0, :] = inside[-1, :] = inside[:, 0] = inside[:, -1] = False
    n = render.normal / np.maximum(np.linalg.norm(render.normal, axis=-1, keepdims=True),
                                   1e-30)
    spacing = np.zeros(render.mask.shape)
    for axis in (0, 1):
        for shift in (1, -1):
            other = np.roll(n, shift, axis=axis)
            angle = np.arccos(np.clip(np.sum(n * other, axis=-1), -1, 1))
            spacing = np.maximum(spacing, angle)
    spacing = np.where(inside & np.roll(inside, 1, 0) & np.roll(inside, -1, 0)
                       & np.roll(inside, 1, 1) & np.roll(inside, -1, 1), spacing, np.nan)
    ok = np.isfinite(spacing)
    assert ok.sum() > 200
    for key in ("sh-l1-geomerics", "ambient-cube", "sg?lobes=6", "ambient-dice",
                "ambient-dice-bezier?colour=ycocg",
                "sg?lobes=6&fit=running-average&samples=500"):
        pred = measured.predictions[key]
        want = pred.coefficients.irradiance(n[ok], divide_by_pi=True)
        got = pred.image[ok]
        bound = 1.5 * _lipschitz(pred.coefficients) * spacing[ok][:, None] \
            + 1e-6 * np.abs(want).max()
        assert np.all(np.abs(got - want) <= bound), key


def test_report_has_per_model_section_and_error_maps(measured, tmp_path):
    from shref.report.build import write_report

    rep = write_report(measured, tmp_path / "rep", images="all")  # validates the schema
    doc = rep.metrics
    assert set(doc["per_model"]) == set(measured.model_predictions())
    entry = doc["per_model"]["zh3"]
    assert entry["imaging"] == "basis moments" and entry["floats"] == 15
    assert doc["per_model"]["sg?lobes=6"]["imaging"] == "normal pass"
    html = rep.files["html"].read_text()
    assert "Lighting models" in html and "Cheapest representation" in html
    assert (tmp_path / "rep" / "png" / "prediction_sg_lobes_6.png").is_file()
    assert (tmp_path / "rep" / "exr" / "model_error_relative_ambient-cube.exr").is_file()
    md = rep.files["markdown"].read_text()
    assert "| L1 SH, Geomerics (sh-l1-geomerics) | 12 | 24 |" in md
    rec = doc["model_recommendation"]
    assert rec["choice"] is None or rec["floats"] == next(
        p["floats"] for p in doc["predictions"] if p["key"] == rec["choice"])


def test_cheapest_recommendation_and_budget(measured):
    from shref.decide.recommend import cheapest

    loose = cheapest(measured.__class__(**{**measured.__dict__,
                                           "settings": measured.settings.replace(
                                               tolerance=0.5)}))
    assert loose.status == "met"
    floats = {k: p.floats for k, p in measured.predictions.items()}
    meeting = [k for k, p in measured.predictions.items()
               if measured.metrics[k]["unshadowed"]["noise_corrected"][
                   "relative_rmse_upper_bound"] <= 0.5]
    assert loose.floats == min(floats[k] for k in meeting)
    capped = cheapest(measured, budget=11)
    assert capped.choice in (None, "sh:0") and set(capped.values) <= {"sh:0"}


def test_gate_checks_a_model_and_a_third_party_bake(tmp_path, capsys, llvm_variant):
    """A ZH3 check on a map that is L1 plus one zonal band: ZH3 is exact there, like SH
    order 2, so it scores what order 2 scores (reference noise only: 0.039 upper bound
    measured at 16 spp, 32x32; the hallucinated ZH3 scores 0.115, L1 0.139: threshold
    0.05 between). The bake of the same model from `shref fit` scores the same; a bake
    of another model is refused (exit 2)."""
    env = "builtin:zonal?legendre=0.6,0.4,0.9&elevation=35&azimuth=120"
    assert main(["fit", env, "--model", "zh3", "-o", str(tmp_path / "bake.json")]) == 0
    assert main(["fit", env, "--model", "zh3-hallucinated", "-o",
                 str(tmp_path / "other.json")]) == 0
    gate = tmp_path / "g.toml"
    gate.write_text(f"""
[defaults]
spp = 16
resolution = "32x32"
envmap = "{env}"
metric = "rel_rmse_upper"

[[check]]
name = "zh3 exact"
model = "zh3"
threshold = 0.05

[[check]]
name = "zh3 bake"
model = "zh3"
coefficients = "bake.json"
threshold = 0.05

[[check]]
name = "order 2"
order = 2
threshold = 0.05
""")
    out = tmp_path / "r.json"
    assert main(["gate", str(gate), "--json", str(out)]) == 0, capsys.readouterr().out
    checks = json.loads(out.read_text())["checks"]
    assert checks[0]["model"] == "zh3" and checks[2]["model"] is None
    # the bake is fitted to the formula, the check to Mitsuba's lat-long of it: equal to
    # the float32 texels' rounding
    assert abs(checks[0]["value"] - checks[1]["value"]) < 1e-4
    assert abs(checks[0]["value"] - checks[2]["value"]) < 1e-3
    gate.write_text(gate.read_text().replace('"bake.json"', '"other.json"'))
    assert main(["gate", str(gate)]) == 2
    assert "holds lighting model 'zh3-hallucinated'" in capsys.readouterr().err


def test_gate_checks_a_bezier_ambient_dice_bake(tmp_path, capsys, llvm_variant):
    """The Bézier Ambient Dice through the gate: shref's own fit and the bake `shref fit`
    writes for the same map score the same (the bake is fitted to the formula, the check
    to Mitsuba's float32 lat-long of it)."""
    env = "builtin:sun_sky?width=64"
    bake = tmp_path / "ad.json"
    assert main(["fit", env, "--model", "ambient-dice-bezier", "-o", str(bake)]) == 0
    gate = tmp_path / "g.toml"
    gate.write_text(f"""
[defaults]
spp = 4
resolution = "16x16"
envmap = "{env}"
metric = "rel_rmse"
threshold = 1.0

[[check]]
name = "dice"
model = "ambient-dice-bezier"

[[check]]
name = "dice bake"
model = "ambient-dice-bezier"
coefficients = "ad.json"
""")
    out = tmp_path / "r.json"
    assert main(["gate", str(gate), "--json", str(out)]) == 0, capsys.readouterr().out
    checks = json.loads(out.read_text())["checks"]
    assert [c["model"] for c in checks] == ["ambient-dice-bezier"] * 2
    # the two fits differ (formula vs float32 lat-long): 2.2e-4 apart against the cv
    # reference, whose noise no longer blurs it (measured); a wrong bake is >= 1e-2 off
    assert abs(checks[0]["value"] - checks[1]["value"]) < 1e-3


@pytest.mark.parametrize("body,needle", [
    ('order = 2\nmodel = "zh3"', "give 'order' (an SH order) or 'model'"),
    ('model = "zh9"', "unknown lighting model 'zh9'"),
    ('model = "zh3"\nwindow = "hann"', "a window applies to SH orders"),
])
def test_gate_file_model_errors_name_the_line(tmp_path, body, needle):
    from shref.decide.gate_file import read_gate_file
    from shref.errors import ShrefInputError

    gate = tmp_path / "g.toml"
    gate.write_text(f'[[check]]\nenvmap = "builtin:constant"\nmetric = "rel_rmse"\n'
                    f"threshold = 0.1\n{body}\n")
    with pytest.raises(ShrefInputError) as err:
        read_gate_file(gate)
    assert needle in str(err.value) and "line" in str(err.value)


def test_cli_fit_export_and_errors(tmp_path, capsys):
    model = tmp_path / "sg.json"
    assert main(["fit", MAP, "--model", "sg?lobes=4&fit=nnls", "-o", str(model)]) == 0
    for fmt in ("glsl", "hlsl", "json", "packed"):
        target = tmp_path / f"out.{fmt}"
        assert main(["export", str(model), "--format", fmt, "-o", str(target)]) == 0
    assert target.stat().st_size == 24  # 4 lobes x RGB x 2 bytes
    assert "shref_sg_irradiance" in (tmp_path / "out.glsl").read_text()
    assert main(["export", str(model), "--format", "threejs"]) == 2
    sh = tmp_path / "sh.json"
    assert main(["fit", MAP, "--model", "sh?order=2", "-o", str(sh)]) == 0
    assert main(["export", str(sh), "--format", "threejs", "-o", str(tmp_path / "t.json")]) == 0
    assert json.loads((tmp_path / "t.json").read_text())["object"]["type"] == "LightProbe"
    capsys.readouterr()
    assert main(["fit", MAP, "--model", "sg?lobes=0"]) == 2
    assert "model parameter 'lobes'" in capsys.readouterr().err
    assert main(["report", "--models", "zh3,sg?fit=magic", "-o", str(tmp_path / "r")]) == 2


def test_gate_baseline_from_a_report_matches_the_model_by_spec(measured):
    """A report's metrics.json is a gate baseline: a model check reads its per_model."""
    from shref.decide.gate import _baseline_value
    from shref.decide.gate_file import GateCheck
    from shref.measure.names import metric_value
    from shref.report.build import metrics_document

    doc = {**metrics_document(measured), "_path": "metrics.json"}
    check = GateCheck(name="c", scene="sphere", envmap=MAP, order=None, model="zh3",
                      metric="rel_rmse", threshold=1.0)
    want = metric_value("rel_rmse", measured.metrics["zh3"]["unshadowed"])
    assert _baseline_value(doc, check) == want
    missing = GateCheck(name="c", scene="sphere", envmap=MAP, order=None, model="sg",
                        metric="rel_rmse", threshold=1.0)
    assert _baseline_value(doc, missing) is None
