"""Sequential sampling (``--spp auto``, shref.measure.sequential) and the rounds it renders."""

from __future__ import annotations

import json

import numpy as np
import pytest

from shref.cli import main
from shref.envmap import RenderedMap, load_envmap
from shref.measure import measure
from shref.measure.decision import decide_measurement
from shref.measure.sequential import START_SPP
from shref.measure.settings import RunSettings
from shref.reference import render as render_module
from shref.reference.render import extend_reference, render_reference

pytestmark = pytest.mark.usefixtures("llvm_variant")

SUN = "builtin:sun_sky?elevation=35&azimuth=20&width=256"


def test_a_round_added_equals_one_render_of_the_same_passes(monkeypatch):
    """render(4) + extend(4) is the render of 8 spp whose passes are [4, 4]: the same Mitsuba
    seeds, and every channel equal up to the float32 rounding of the merge (means) or of
    the pooled second moments (variances)."""
    monkeypatch.setattr(render_module, "SAMPLES_PER_PASS", 16 * 16 * 4)  # 4 spp per pass
    rendered = RenderedMap.of(load_envmap(SUN))
    kw = dict(resolution=(16, 16), seed=4, cache=False, progress=False, basis_order=2)
    for estimator in ("plain", "cv"):
        whole = render_reference("occlusion", rendered, spp=8, estimator=estimator, **kw)
        assert whole.metadata["passes_spp"] == [4, 4]
        first = render_reference("occlusion", rendered, spp=4, estimator=estimator, **kw)
        merged = extend_reference(first, rendered, 4, cache=False, progress=False)
        assert merged.metadata["seeds"] == whole.metadata["seeds"]
        assert merged.metadata["rounds"] == [4, 4] and merged.metadata["spp"] == 8
        for name in ("shadowed", "unshadowed", "normal", "mask", "basis", "ao",
                     "bent_occluded"):
            np.testing.assert_allclose(getattr(merged, name), getattr(whole, name),
                                       rtol=1e-6, atol=1e-7, err_msg=name)
        for name in ("shadowed_variance", "unshadowed_variance"):
            # var × (spp − 1) + m² reconstructed from float32 parts: relative 1e-4
            np.testing.assert_allclose(getattr(merged, name), getattr(whole, name),
                                       rtol=1e-3, atol=1e-9, err_msg=name)


def _settings(**changes) -> RunSettings:
    base = dict(scene="sphere", envmap=SUN, resolution=(24, 24), cache=False,
                models=("zh3",), orders=(0, 1, 2, 4))
    return RunSettings(**{**base, **changes})


def test_auto_is_the_default_and_stops_when_decided():
    s = _settings()
    assert s.spp == "auto" and s.estimator == "cv"
    m = measure(s, progress=False)
    rec = m.sampling
    assert rec["rule"] == "auto" and rec["stopped"] == "decided" and rec["open"] == []
    assert rec["rounds"][0]["spp"] == START_SPP and rec["spp"] == m.render.metadata["spp"]
    # the time budget's rate: the warm (second) render of the round, per spp
    assert rec["rounds"][0]["warm_s_per_spp"] > 0
    assert len(m.render.metadata["run_seconds"]) == 2
    answer = decide_measurement(m)
    assert all(r.status in ("met", "not_met") and not r.open for r in answer.rows)


def _straddled_tolerance(**changes) -> float:
    """A tolerance at order 2's own measured error: its row stays open while the interval
    holds it, which is far longer than a few rounds."""
    m = measure(_settings(spp=16, **changes), progress=False)
    return m.metrics["sh:2"][m.decision_reference]["noise_corrected"]["relative_rmse"]


def test_max_spp_stops_with_what_is_open():
    """--max-spp 32 allows one round after the first and then stops, listing the open
    decisions (a tolerance at order 2's error keeps one open)."""
    kw = dict(estimator="plain", resolution=(12, 12))
    m = measure(_settings(max_spp=32, tolerance=_straddled_tolerance(**kw), **kw),
                progress=False)
    rec = m.sampling
    assert [r["spp"] for r in rec["rounds"]] == [16, 32]
    assert rec["stopped"] == "max-spp" and rec["open"], rec
    assert all(set(o) == {"decision", "spp"} for o in rec["open"])


def test_time_budget_stops_before_a_round_that_would_end_past_it():
    kw = dict(estimator="plain", resolution=(12, 12))
    m = measure(_settings(time_budget=1e-3, tolerance=_straddled_tolerance(**kw), **kw),
                progress=False)
    assert m.sampling["stopped"] == "time-budget"
    assert [r["spp"] for r in m.sampling["rounds"]] == [16]


def test_a_metric_without_an_interval_renders_a_fixed_count():
    m = measure(_settings(metric="rel_rmse_plain", resolution=(8, 8)), progress=False)
    assert m.sampling["rule"] == "fixed" and m.sampling["spp"] == 256
    assert "no confidence interval" in m.sampling["why"]


def test_fixed_spp_is_one_round():
    m = measure(_settings(spp=8), progress=False)
    assert m.sampling == {"estimator": "cv", "spp": 8, "renders": 2, "rule": "fixed",
                          "control_order": 8}
    assert "rounds" not in m.render.metadata


def test_rounds_are_cached_and_replayed(tmp_path, monkeypatch):
    monkeypatch.setenv("SHREF_CACHE_DIR", str(tmp_path))
    kw = dict(estimator="plain", resolution=(12, 12))
    s = _settings(max_spp=64, cache=True, tolerance=_straddled_tolerance(**kw), **kw)
    a = measure(s, progress=False)
    b = measure(s, progress=False)
    assert a.sampling["rounds"][-1]["spp"] == b.sampling["rounds"][-1]["spp"] > START_SPP
    assert b.render.metadata.get("cache", {}).get("hit")
    np.testing.assert_array_equal(a.render.shadowed, b.render.shadowed)
    assert a.metrics == b.metrics


def test_report_prints_and_records_what_it_spent(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["report", "--envmap", SUN, "--resolution", "16x16", "--orders", "0-2",
                 "--models", "none", "--images", "none", "--no-cache", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "reference: cv estimator, 16 spp x 2 renders, --spp auto: rounds 16 spp; " \
           "stopped: every decision resolved" in text
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["sampling"]["rule"] == "auto" and doc["spp"] == doc["sampling"]["spp"]
    assert doc["settings"]["spp"] == "auto" and doc["settings"]["estimator"] == "cv"


@pytest.mark.parametrize("argv, message", [
    (["--spp", "many"], "--spp must be a whole number or 'auto'"),
    (["--spp", "0"], "--spp"),
    (["--max-spp", "0"], "--max-spp"),
    (["--time-budget", "-1"], "--time-budget must be a positive number"),
])
def test_bad_sampling_options_exit_2(tmp_path, capsys, argv, message):
    assert main(["report", "--envmap", SUN, "-o", str(tmp_path / "r"), *argv]) == 2
    assert message in capsys.readouterr().err


def test_render_refuses_auto(tmp_path, capsys):
    assert main(["render", "sphere", "--envmap", SUN, "--spp", "auto",
                 "-o", str(tmp_path / "r")]) == 2
    assert "shref render makes none" in capsys.readouterr().err


def test_gate_checks_sample_until_their_verdict_is_certain(tmp_path):
    gate = tmp_path / "g.toml"
    gate.write_text(f"""
[defaults]
resolution = "16x16"
envmap = "{SUN}"
metric = "rel_rmse"

[[check]]
name = "order 2"
order = 2
threshold = 0.5
""")
    out = tmp_path / "r.json"
    assert main(["gate", str(gate), "--json", str(out)]) == 0
    check = json.loads(out.read_text())["checks"][0]
    sampling = check["details"]["metrics"]["measured"]["sampling"]
    assert sampling["rule"] == "auto" and sampling["stopped"] == "decided"


def test_the_last_round_is_measured_against_every_reference():
    """Rounds measure the decision reference alone; the run's result has every reference
    (the GI one that --occlusion auto shows beside prt-interreflected included)."""
    m = measure(_settings(scene="occlusion", occlusion="auto", resolution=(12, 12),
                          orders=(0, 2)), progress=False)
    assert m.sampling["rule"] == "auto" and not m.decisive_only
    assert m.references == ("unshadowed", "shadowed", "gi")
    assert all(set(v) == set(m.references) for v in m.metrics.values())
    assert set(m.noise_floor) == set(m.references)
