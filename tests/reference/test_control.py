"""The ``cv`` estimator (shref.reference.control): unbiased, far less variance, deliberate
biases caught.

Unbiasedness is tested where it can fail: ``cv`` and ``plain`` draw the *same* samples
(the control consumes no random numbers), so per seed the difference of their image
means is exactly the control's error, mean(G_K(n) − MC[L κ_K]), whose expectation is 0
if and only if the control's integral is exact. Over 32 seeds the mean difference must be
within 4 standard errors (of the 32 per-seed differences) of 0: a false alarm 6e-5 per
case. A control whose expectation is 1 % off (its coefficients × 1.01) must fail the same
statistic by far (``test_a_biased_control_is_caught``).
"""

from __future__ import annotations

import numpy as np
import pytest

from shref.envmap import RenderedMap, load_envmap
from shref.reference import control as control_module
from shref.reference.render import render_reference

pytestmark = pytest.mark.usefixtures("llvm_variant")

SEEDS = 32
Z = 4.0
#: a sun map (a small bright disk: the hard case for Monte Carlo) and a smooth one
MAPS = {"sun": "builtin:sun_sky?elevation=35&azimuth=20&width=512",
        "sunsky": "builtin:sunsky",
        "smooth": "builtin:lobe?power=4&elevation=50&azimuth=-30&ambient=0.1"}


def _maps():
    return {name: RenderedMap.of(load_envmap(spec)) for name, spec in MAPS.items()}


@pytest.fixture(scope="module")
def maps():
    return _maps()


def _bias_z(scene: str, rendered, *, reference: str, resolution=(48, 48), spp: int = 32,
            control_order: int = 8) -> tuple[float, float, float]:
    """(z, mean relative difference, its standard error) of cv − plain over SEEDS seeds."""
    diffs, level = [], []
    for seed in range(SEEDS):
        kw = dict(spp=spp, resolution=resolution, seed=seed, cache=False, progress=False)
        plain = render_reference(scene, rendered, estimator="plain", **kw)
        cv = render_reference(scene, rendered, estimator="cv", control_order=control_order,
                              **kw)
        a, b = getattr(plain, reference), getattr(cv, reference)
        diffs.append(float((b - a).mean()))
        level.append(float(a.mean()))
    d = np.array(diffs)
    se = d.std(ddof=1) / np.sqrt(len(d))
    scale = float(np.mean(level))
    return float(d.mean() / se), float(d.mean() / scale), float(se / scale)


@pytest.mark.parametrize("map_name", ["sun", "smooth"])
@pytest.mark.parametrize("scene, reference", [("sphere", "unshadowed"),
                                              ("occlusion", "shadowed"),
                                              ("bunny", "shadowed")])
def test_cv_is_unbiased(maps, scene, reference, map_name):
    """E[cv] = E[plain] within 4 standard errors over 32 seeds (module docstring)."""
    z, rel, se = _bias_z(scene, maps[map_name], reference=reference)
    assert abs(z) < Z, (scene, map_name, z, rel, se)
    # the statistic has power: a 1 % error of the control would be >= 10 standard errors
    assert se < 1e-3, se


def test_a_biased_control_is_caught(maps, monkeypatch):
    """The same statistic on a control whose expectation is 1 % too high fails by far."""
    real = control_module.Control.of

    def biased(rendered, order=control_module.DEFAULT_CONTROL_ORDER):
        c = real(rendered, order)
        return control_module.Control(order=c.order, exitant=1.01 * c.exitant)

    monkeypatch.setattr(control_module.Control, "of", staticmethod(biased))
    z, rel, se = _bias_z("sphere", maps["sun"], reference="unshadowed")
    assert abs(z) > Z and abs(rel - 0.01) < 4 * se, (z, rel, se)


def test_cv_removes_most_of_the_variance(maps):
    """Variance of the pixel mean, cv against plain on the same samples (64², 16 spp): on
    the convex sphere under the sun disk map the control leaves 1/95 of it (measured;
    1/1200 under ``builtin:sunsky`` at 128²: the sun disk map's footprint term is larger),
    asserted 1/30; on the occlusion scene under ``builtin:sunsky`` the blocked light keeps
    part of the shadowed variance (measured 1/21.9 at 128², 64 spp), asserted 1/5; under
    the sun disk map, where much of the scene is in the sun's shadow, β (the sun's
    visibility) keeps the control out of the shadow: 1/1.6 measured (at 32² and 64²),
    asserted below plain's (1/1.2), where β = 1 everywhere gave 9x plain's variance."""
    for scene, map_name, reference, factor in (("sphere", "sun", "unshadowed", 30.0),
                                               ("occlusion", "sunsky", "shadowed", 5.0),
                                               ("occlusion", "sun", "shadowed", 1.2)):
        kw = dict(spp=16, resolution=(64, 64), seed=5, cache=False, progress=False)
        plain = render_reference(scene, maps[map_name], estimator="plain", **kw)
        cv = render_reference(scene, maps[map_name], estimator="cv", **kw)
        sel = plain.mask == 1
        vp = getattr(plain, f"{reference}_variance")[:, sel].mean()
        vc = getattr(cv, f"{reference}_variance")[:, sel].mean()
        assert vp > factor * vc, (scene, vp / vc)


def test_cv_on_a_convex_object_is_the_same_for_both_references(maps):
    """On the sphere nothing is blocked: shadowed and unshadowed cv estimates are equal
    sample by sample (the control cancels the same MC terms in both)."""
    r = render_reference("sphere", maps["sun"], spp=8, resolution=(16, 16), cache=False,
                         progress=False)
    assert r.metadata["estimator"] == "cv"
    np.testing.assert_allclose(r.shadowed, r.unshadowed, rtol=1e-6, atol=1e-7)


def test_plain_is_mitsubas_direct():
    """``estimator="plain"`` through ``render_reference`` is Mitsuba's `direct` at the same
    Mitsuba seed (torus: its bounding box is right, docs/reference.md), as the integrator
    alone is (test_integrator.py::test_shadowed_equals_direct_same_seed, whose tolerance
    and its reason apply: float32 round-off of one arithmetic in two kernels)."""
    import mitsuba as mi

    from shref.reference.render import mitsuba_seed
    from shref.reference.scenes import load_scene, resolve_scene

    rendered = RenderedMap.of(load_envmap(MAPS["sun"]))
    r = render_reference("torus", rendered, spp=16, resolution=(24, 18), seed=2,
                         estimator="plain", cache=False, progress=False)
    scene = load_scene(resolve_scene("torus"), rendered, resolution=(24, 18))
    direct = mi.load_dict({"type": "direct", "hide_emitters": True})
    image = np.asarray(mi.render(scene, integrator=direct, spp=16,
                                 seed=mitsuba_seed(2, 0, 0)))[..., :3]
    assert np.any(r.shadowed[0] != r.unshadowed[0])  # shadows present
    np.testing.assert_allclose(r.shadowed[0], image, rtol=1e-4, atol=1e-6)


def test_estimator_is_in_the_metadata_and_the_cache_key(maps, tmp_path, monkeypatch):
    monkeypatch.setenv("SHREF_CACHE_DIR", str(tmp_path))
    kw = dict(spp=4, resolution=(8, 8), seed=1, progress=False)
    a = render_reference("sphere", maps["smooth"], estimator="plain", **kw)
    b = render_reference("sphere", maps["smooth"], estimator="cv", **kw)
    c = render_reference("sphere", maps["smooth"], estimator="cv", control_order=2, **kw)
    assert [x.metadata["estimator"] for x in (a, b, c)] == ["plain", "cv", "cv"]
    assert "control_order" not in a.metadata
    assert (b.metadata["control_order"], c.metadata["control_order"]) == (8, 2)
    assert len(list(tmp_path.iterdir())) == 3  # three entries, none reused for another
    assert not np.array_equal(a.unshadowed, b.unshadowed)


def test_unknown_estimator_is_refused(maps):
    from shref.errors import ShrefInputError

    with pytest.raises(ShrefInputError, match="estimator"):
        render_reference("sphere", maps["smooth"], estimator="fancy", spp=1,
                         resolution=(4, 4), cache=False, progress=False)
