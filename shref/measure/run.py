"""``measure``: project a map, render its reference, and measure every prediction against it.

One :class:`Measurement` is what ``shref report`` writes, what ``shref recommend`` and
``shref gate`` decide on, and what a sweep stores: the settings, the
:class:`~shref.envmap.rendered.RenderedMap` (the one lat-long both sides see), the
reference render, the projection, and the :class:`Prediction` s with their metrics
against each reference.

Pipeline (one direction):

1. ``rendered = RenderedMap.of(settings.load_envmap())``;
2. ``projection = project(rendered, max(orders))`` (exact quadrature of what Mitsuba
   renders);
3. ``render = render_reference(scene, rendered, basis_order=...)`` (two seeds, cached);
4. each prediction's E/π image is exact from the render's basis moments
   (:meth:`~shref.reference.result.ReferenceRender.sh_image`); its metrics against each
   reference come from :mod:`shref.measure.metrics`, per-pixel errors computed once and
   kept for the report's images.

Predictions of SH (:func:`sh_prediction`): order L is ``projection.truncated(L)``; with
a window, also ``apply_window(projection.truncated(L), window)`` (a window depends on the
order it is designed for). Someone else's coefficients (a gate's bake) are added with
:meth:`Measurement.add`.

Lighting models (``settings.models``, :mod:`shref.models`, :func:`add_model_predictions`)
are fitted from the same rendered map (sharing the projection); a model whose irradiance
is an SH expansion of order <= the render's basis order (ZH3: order 2) is imaged exactly
from the basis moments, every other model through one normal pass over the reference's
own samples (:func:`shref.reference.normal_pass.render_normal_functions`). Each is a
:class:`Prediction` keyed by its canonical spec (``model`` = family = the spec, ``floats``
its storage); an ``sh`` spec becomes the SH prediction of its order and window (skipped
when the orders already hold it).
"""

from __future__ import annotations

import contextlib
import dataclasses
import time
from collections.abc import Callable

import numpy as np

from ..envmap.base import EnvMap
from ..envmap.rendered import RenderedMap
from ..errors import ShrefInputError
from ..models.base import LightingModel
from ..models.catalog import fit_models, parse_model
from ..models.source import FitSource
from ..occlusion import TREATMENTS, TreatmentInput, occlusion_pass, resolve_auto
from ..reference.normal_pass import render_normal_functions
from ..reference.render import attach_gi, extend_reference, render_reference
from ..reference.result import REFERENCES, ReferenceRender
from ..sh.coefficients import SHCoefficients
from ..sh.projection import project
from ..sh.windows import apply_window
from .catalogue import sh_key as prediction_key
from .metrics import PixelErrors, check_measurable, error_metrics, noise_floor, pixel_errors
from .names import INTERVAL_METRICS
from .sequential import (
    FALLBACK_SPP,
    START_SPP,
    next_round,
    pending_decisions,
    sampling_record,
)
from .settings import RunSettings

__all__ = ["Prediction", "Measurement", "measure", "resolve_reference", "sh_prediction",
           "prediction_key",
           "add_model_predictions", "model_prediction", "model_images", "images_from_moments",
           "add_treatments", "treated_key", "add_bakes", "add_engine_material"]


def resolve_reference(reference: str, *, occluded: bool) -> str:
    """The reference decisions judge: ``reference``, or for ``auto`` what users see, the
    shadowed reference when the render shows occlusion and the unshadowed one (the same
    light) on a convex view. The one place ``auto`` is resolved; a sweep stores the result
    per task (``decision_reference``)."""
    if reference == "auto":
        return "shadowed" if occluded else "unshadowed"
    return reference


def treated_key(key: str, treatment: str) -> str:
    """The key of prediction ``key`` with an occlusion treatment: ``sh:2|ao``."""
    return f"{key}|{treatment}"


@dataclasses.dataclass(frozen=True)
class Prediction:
    """One lighting model's prediction of the reference, as an E/π image.

    Attributes
    ----------
    key
        Unique name within a measurement (``sh:2``, ``sh:2+hann``, ``bake:theirs``).
    label
        For tables and plots (``SH order 2``).
    model
        Model family (``sh``).
    order
        SH order, or None for models without one.
    window
        Window applied, or None.
    floats
        Storage: floats per probe (RGB), 3 (L+1)² for SH.
    coefficients
        What the image was computed from (SH coefficients, or a lighting model).
    image
        (H, W, 3) float64 E/π, the box-filtered mean over the reference's own samples.
    treatment
        How occlusion is treated on top of the lighting model (``"none"``: plain; else a
        name of :data:`shref.occlusion.TREATMENTS`).
    pair
        (2, H, W, 3) or None: for a Monte Carlo prediction (a treatment), its estimates
        from each run's samples; ``image`` is their mean and the noise-corrected metrics
        pair run r with reference render r (:func:`~shref.measure.metrics.noise_corrected`).
    vertex_floats
        Floats per vertex (or texel) the treatment stores besides the probe's ``floats``.
    """

    key: str
    label: str
    model: str
    order: int | None
    window: str | None
    floats: int
    coefficients: object
    image: np.ndarray
    treatment: str = "none"
    pair: np.ndarray | None = dataclasses.field(default=None, repr=False)
    vertex_floats: int = 0

    @property
    def family(self) -> str:
        """Predictions differing only in their size (order) form a family: one curve."""
        return (self.model + (f"+{self.window}" if self.window else "")
                + ("" if self.treatment == "none" else f" x {self.treatment}"))

    def describe(self) -> dict:
        """JSON-ready facts about the prediction (no image)."""
        return {"key": self.key, "label": self.label, "model": self.model,
                "family": self.family, "order": self.order, "window": self.window,
                "treatment": self.treatment, "floats": self.floats,
                "vertex_floats": self.vertex_floats}


def sh_prediction(render: ReferenceRender, sh: SHCoefficients, *, key: str | None = None,
                  label: str | None = None, window: str | None = None,
                  image: np.ndarray | None = None) -> Prediction:
    """The :class:`Prediction` of SH coefficients ``sh`` on ``render`` (image from moments)."""
    key = key or prediction_key(sh.order, window)
    label = label or (f"SH order {sh.order}" + (f" ({window})" if window else ""))
    if image is None:
        image = render.sh_image(sh)
    return Prediction(key=key, label=label, model="sh", order=sh.order, window=window,
                      floats=3 * (sh.order + 1) ** 2, coefficients=sh, image=image)


@dataclasses.dataclass
class Measurement:
    """A reference render and the predictions measured against it (module docstring).

    Attributes
    ----------
    settings
        What was measured.
    rendered
        The map as given and as Mitsuba renders it.
    render
        The two-seed reference (:class:`~shref.reference.result.ReferenceRender`).
    projection
        Radiance SH of ``rendered.latlong`` at ``settings.max_order``.
    predictions
        key -> :class:`Prediction`, in the order added.
    metrics
        key -> reference -> the :func:`~shref.measure.metrics.error_metrics` dict.
    noise_floor
        reference -> :func:`~shref.measure.metrics.noise_floor`.
    floor_metrics
        reference -> the metrics of one reference seed against the pair: what a perfect
        prediction scores on plain (noise-including) metrics, plus
        ``corrected_resolution`` (the recommender's floors).
    timing
        Seconds: ``project_s``, ``render_s``, ``metrics_s`` (and ``occlusion_s``).
    decision_reference
        The reference decisions judge against: ``settings.reference``, or for ``auto``
        ``shadowed`` when the render shows occlusion and ``unshadowed`` when not.
    transfer
        The occlusion pass (:class:`~shref.occlusion.TransferData`) of the treatments, or
        None.
    """

    settings: RunSettings
    rendered: RenderedMap
    render: ReferenceRender
    projection: SHCoefficients
    predictions: dict[str, Prediction] = dataclasses.field(default_factory=dict)
    metrics: dict[str, dict[str, dict]] = dataclasses.field(default_factory=dict)
    noise_floor: dict[str, dict] = dataclasses.field(default_factory=dict)
    floor_metrics: dict[str, dict] = dataclasses.field(default_factory=dict)
    timing: dict = dataclasses.field(default_factory=dict)
    _errors: dict = dataclasses.field(default_factory=dict, repr=False)
    #: a progress bar counting the predictions measured (:func:`measure` sets it)
    _progress: object | None = dataclasses.field(default=None, repr=False)
    decision_reference: str = "unshadowed"
    transfer: object | None = dataclasses.field(default=None, repr=False)
    #: how the reference was sampled (:func:`shref.measure.sequential.sampling_record`)
    sampling: dict = dataclasses.field(default_factory=dict)
    #: while a sequential round decides: only the decision reference is measured
    #: (:meth:`complete` adds the others once the run has stopped)
    decisive_only: bool = False

    @classmethod
    def of(cls, settings: RunSettings, rendered: RenderedMap, render: ReferenceRender,
           projection: SHCoefficients, *, timing: dict | None = None) -> Measurement:
        """A measurement of an existing render (no predictions yet): checks that the
        render has something to measure and computes the noise floors."""
        refs = render.references
        check_measurable(render, source=rendered.source.source, references=refs)
        decision = resolve_reference(settings.reference, occluded=render.occluded)
        return cls(settings, rendered, render, projection,
                   noise_floor={ref: noise_floor(*render.reference(ref), render.mask)
                                for ref in refs},
                   floor_metrics={ref: _floor_metrics(render, ref) for ref in refs},
                   timing=dict(timing or {}), decision_reference=decision)

    @property
    def references(self) -> tuple[str, ...]:
        """The references measured against: those of
        :data:`~shref.reference.result.REFERENCES` the render holds."""
        refs = tuple(r for r in REFERENCES if r in self.render.references)
        return (self.decision_reference,) if self.decisive_only else refs

    @property
    def spent_spp(self) -> int | None:
        """Samples per pixel each reference render spent (a sequential run's total), or
        None when the render does not say (and the settings give no number)."""
        spp = self.render.metadata.get("spp", self.settings.spp)
        return int(spp) if isinstance(spp, int) else None

    def complete(self, render: ReferenceRender | None = None) -> None:
        """Measure every prediction against every reference of ``render`` (default: the
        current one; a render with the GI reference attached may replace it), after a
        sequential round measured the decision reference alone."""
        t0 = time.perf_counter()
        if render is not None:
            self.render = render
            for ref in render.references:
                if ref not in self.noise_floor:
                    self.noise_floor[ref] = noise_floor(*render.reference(ref), render.mask)
                    self.floor_metrics[ref] = _floor_metrics(render, ref)
        self.decisive_only = False
        for key, prediction in self.predictions.items():
            for ref in self.references:
                if ref not in self.metrics[key]:
                    self.metrics[key][ref] = error_metrics(
                        prediction.image, *self.render.reference(ref), self.render.mask,
                        errors=self.pixel_errors(key, ref), pair=prediction.pair)
        self.timing["metrics_s"] = self.timing.get("metrics_s", 0.0) + time.perf_counter() - t0

    def add(self, prediction: Prediction) -> Prediction:
        """Measure ``prediction`` against every reference and keep it (key must be new)."""
        if prediction.key in self.predictions:
            raise ValueError(f"prediction {prediction.key!r} is already measured")
        t0 = time.perf_counter()
        self.predictions[prediction.key] = prediction
        self.metrics[prediction.key] = {
            ref: error_metrics(prediction.image, *self.render.reference(ref), self.render.mask,
                               errors=self.pixel_errors(prediction.key, ref),
                               pair=prediction.pair)
            for ref in self.references}
        self.timing["metrics_s"] = self.timing.get("metrics_s", 0.0) + time.perf_counter() - t0
        if self._progress is not None:
            self._progress.update(1)
        return prediction

    def pixel_errors(self, key: str, reference: str) -> PixelErrors:
        """Per-pixel errors of prediction ``key`` against ``reference`` (computed once)."""
        if (key, reference) not in self._errors:
            a, b = self.render.reference(reference)
            self._errors[(key, reference)] = pixel_errors(self.predictions[key].image, a, b,
                                                          self.render.mask)
        return self._errors[(key, reference)]

    def families(self) -> dict[str, list[Prediction]]:
        """family -> its predictions, cheapest (fewest floats) first."""
        out: dict[str, list[Prediction]] = {}
        for p in self.predictions.values():
            out.setdefault(p.family, []).append(p)
        return {k: sorted(v, key=lambda p: (p.floats, p.key)) for k, v in out.items()}

    def sh_orders(self, window: str | None = None) -> dict[int, Prediction]:
        """order -> the SH prediction of that order (windowed with ``window`` or plain)."""
        return {p.order: p for p in self.predictions.values()
                if p.model == "sh" and p.window == window and p.treatment == "none"
                and p.key == prediction_key(
                    p.order, window)}

    def model_predictions(self) -> dict[str, Prediction]:
        """key -> prediction of each lighting model other than SH (in the order added)."""
        return {k: p for k, p in self.predictions.items()
                if isinstance(p.coefficients, LightingModel)}

    def treated_orders(self, treatment: str, window: str | None = None
                       ) -> dict[int, Prediction]:
        """order -> the SH prediction of that order with occlusion ``treatment``."""
        return {p.order: p for p in self.predictions.values()
                if p.model == "sh" and p.window == window and p.treatment == treatment
                and p.key == treated_key(prediction_key(p.order, window), treatment)}

    @property
    def treatments(self) -> tuple[str, ...]:
        """The occlusion treatments measured (registry order)."""
        have = {p.treatment for p in self.predictions.values()}
        return tuple(t for t in TREATMENTS if t in have)

    def order_metrics(self, reference: str, window: str | None = None) -> dict[int, dict]:
        """order -> metrics against ``reference`` of the SH predictions (plain or windowed)."""
        return {o: self.metrics[p.key][reference] for o, p in self.sh_orders(window).items()}


def _floor_metrics(render: ReferenceRender, reference: str) -> dict:
    a, b = render.reference(reference)
    floor = error_metrics(a, a, b, render.mask)
    floor["corrected_resolution"] = noise_floor(a, b, render.mask)["corrected_resolution"]
    return floor


def measure(settings: RunSettings, *, envmap: EnvMap | RenderedMap | None = None,
            progress: bool = True, predict: bool = True,
            decisions: Callable[[Measurement], list] | None = None) -> Measurement:
    """Project, render and measure ``settings`` (module docstring).

    Parameters
    ----------
    settings
        What to measure.
    envmap
        The map already loaded (e.g. with options a spec cannot carry); default
        ``settings.load_envmap()``.
    progress
        Progress bars on stderr (shown only on a terminal).
    predict
        Add the SH predictions of ``settings.orders`` (and their windowed versions); with
        False the measurement holds only the render and projection (:meth:`Measurement.add`
        adds predictions).
    decisions
        With ``settings.spp == "auto"``: the decisions the run makes, as a function of a
        measurement returning those still open (:func:`~shref.measure.sequential.
        pending_decisions`, the default, is the answer's ladder; ``shref gate`` passes its
        checks). Rounds of samples are added until none is open or the budget is spent
        (:mod:`shref.measure.sequential`); ``m.sampling`` records what was spent and why
        it stopped.

    Raises
    ------
    ShrefInputError
        Bad settings or map, a scene showing nothing, a map lighting it black.
    """
    if not isinstance(settings, RunSettings):
        raise TypeError(f"measure takes RunSettings, got {type(settings).__name__}")
    t0 = time.perf_counter()
    rendered = RenderedMap.of(settings.load_envmap() if envmap is None else envmap)
    projection = project(rendered, settings.max_order)
    t1 = time.perf_counter()
    gi = settings.gi_settings()
    sequential = settings.sequential and settings.metric in INTERVAL_METRICS
    if sequential:
        spp = min(START_SPP, settings.max_spp)
    else:  # a metric without an interval certifies nothing to stop on: a fixed count
        spp = min(FALLBACK_SPP, settings.max_spp) if settings.sequential else settings.spp
    render = render_reference(settings.scene, rendered, basis_order=settings.render_basis_order,
                              spp=spp, resolution=settings.resolution,
                              seed=settings.seed, cache=settings.cache, progress=progress,
                              gi=gi if settings.wants_gi else None,
                              estimator=settings.estimator)
    render_s = time.perf_counter() - t1
    round_render_s, round_start, added = render_s, t1, spp
    rounds: list[dict] = []
    while True:
        m = _measure_render(settings, rendered, render, projection, gi, progress=progress,
                            predict=predict, project_s=t1 - t0, render_s=render_s,
                            decisive=sequential)
        if not sequential:
            m.sampling = sampling_record(settings, m.render)
            return m
        pending = pending_decisions(m) if decisions is None else decisions(m)
        now = time.perf_counter()
        rounds.append({"spp": int(m.render.metadata["spp"]), "open": len(pending),
                       "elapsed_s": round(now - t0, 3), "added_spp": added,
                       # this round's cost: what grows with its samples, and the rest
                       "sampling_s": round(round_render_s + m.timing.get("occlusion_s", 0.0),
                                           3),
                       "warm_s_per_spp": _warm_seconds_per_spp(m, added),
                       "round_s": round(now - round_start, 3)})
        more, stopped = next_round(m, pending, rounds=rounds,
                                   elapsed=time.perf_counter() - t0)
        if more is None:
            m.sampling = sampling_record(settings, m.render, rounds=rounds, stopped=stopped,
                                         pending=pending)
            t2 = time.perf_counter()
            full = m.render
            if "prt-interreflected" in resolve_auto(settings.occlusion, full) \
                    and full.gi is None:  # the GI reference "auto" shows beside the treatment
                full = attach_gi(full, rendered, gi, cache=settings.cache, progress=progress)
            m.timing["render_s"] += time.perf_counter() - t2
            m.complete(full)
            return m
        t2 = round_start = time.perf_counter()
        render = extend_reference(m.render, rendered, more, cache=settings.cache,
                                  progress=progress)
        if settings.wants_gi:
            render = attach_gi(render, rendered, gi, cache=settings.cache, progress=progress)
        round_render_s, added = time.perf_counter() - t2, more
        render_s += round_render_s


def _warm_seconds_per_spp(m: Measurement, added: int) -> float | None:
    """Seconds per spp of this round's new samples with warm kernels: the second of the
    two renders (the first compiles) of the reference and of the occlusion pass, each
    doubled, over the spp they rendered; None when a part does not say."""
    if m.render.gi is not None:  # the GI reference's renders are not timed apart
        return None
    parts = [m.render.metadata.get("run_seconds")]
    if m.transfer is not None:
        parts.append(m.transfer.metadata.get("run_seconds"))
    if any(not p or len(p) != 2 for p in parts):
        return None
    return round(sum(2.0 * p[1] for p in parts) / max(1, added), 5)


def _measure_render(settings: RunSettings, rendered: RenderedMap, render: ReferenceRender,
                    projection: SHCoefficients, gi, *, progress: bool, predict: bool,
                    project_s: float, render_s: float, decisive: bool = False) -> Measurement:
    """The measurement of one render: treatments resolved, the GI reference attached
    where ``auto`` needs it, every prediction measured. ``decisive``: a sequential round,
    measured against the decision reference only (no GI attached for ``auto``; the caller
    completes the measurement of the last round)."""
    t1 = time.perf_counter()
    treatments = resolve_auto(settings.occlusion, render)
    if "prt-interreflected" in treatments and render.gi is None and not decisive:
        render = attach_gi(render, rendered, gi, cache=settings.cache, progress=progress)
    _release_render_memory()
    m = Measurement.of(settings, rendered, render, projection,
                       timing={"project_s": project_s,
                               "render_s": render_s + time.perf_counter() - t1})
    m.decisive_only = decisive
    if predict:
        with _prediction_progress(m, progress):
            _add_predictions(m, settings, treatments, progress)
    return m


def _release_render_memory() -> None:
    """Hand the memory of the finished render's Mitsuba scene (its envmap emitter holds
    about 3x the map's float32 size, docs/hardening.md "Memory") back to the system:
    Dr.Jit keeps freed allocations in a cache of its own, which would otherwise sit under
    every later stage (fits, images) and raise the run's peak by that much."""
    import gc

    import drjit as dr

    gc.collect()
    dr.flush_malloc_cache()


@contextlib.contextmanager
def _prediction_progress(m: Measurement, progress: bool):
    """A progress bar over the predictions measured (metrics of each against every
    reference take seconds on a default report), on a terminal only."""
    import sys

    from tqdm import tqdm

    with tqdm(desc="measure", unit=" predictions", file=sys.stderr, leave=False,
              disable=not progress or not sys.stderr.isatty()) as bar:
        m._progress = bar
        try:
            yield bar
        finally:
            m._progress = None


def _add_predictions(m: Measurement, settings: RunSettings, treatments, progress) -> None:
    """Every prediction ``settings`` asks for, in the order a report lists them."""
    add_sh_predictions(m, settings.orders, window=None)
    if settings.window is not None:
        add_sh_predictions(m, settings.orders, window=settings.window)
    add_model_predictions(m, settings.models, progress=progress)
    if treatments:  # on top of every plain prediction, models included
        add_treatments(m, treatments, progress=progress)
    if settings.bakes:  # judged beside the candidates, never among them
        add_bakes(m, settings.bakes)
    if settings.engine_material is not None:  # the same
        add_engine_material(m, settings.engine_material)


def model_prediction(model: LightingModel, image: np.ndarray) -> Prediction:
    """The :class:`Prediction` of a (non-SH) lighting model with its E/π ``image``."""
    return Prediction(key=model.spec, label=model.label, model=model.spec, order=None,
                      window=None, floats=model.floats, coefficients=model, image=image)


def images_from_moments(render: ReferenceRender, model: LightingModel) -> bool:
    """True if ``model``'s irradiance is SH of order <= the render's basis order (then its
    image is the exact sum over the basis moments)."""
    sh = model.sh_irradiance()
    return sh is not None and sh.order <= render.basis_order


def model_images(render: ReferenceRender, models: dict[str, LightingModel], *,
                 progress: bool = False) -> dict[str, np.ndarray]:
    """key -> (H, W, 3) E/π image of each model over ``render``'s own samples: from the
    basis moments where exact, the others in one normal pass."""
    images, passes = {}, {}
    for key, model in models.items():
        if images_from_moments(render, model):
            images[key] = render.sh_image(model.sh_irradiance())
        else:
            passes[key] = model.drjit_function()
    images.update(render_normal_functions(render, passes, progress=progress))
    return images


def add_model_predictions(m: Measurement, specs, *, progress: bool = False) -> None:
    """Fit the lighting models ``specs`` to ``m.rendered`` and add their predictions.

    SH specs become SH predictions (skipped when already measured); the others are
    imaged from the basis moments when their irradiance is SH of order <= the render's
    basis order, else all together in one normal pass (module docstring).
    """
    t0 = time.perf_counter()
    wanted = []
    for spec in specs:
        parsed = parse_model(spec)
        if parsed.cls.name == "sh":
            window = None if parsed.params["window"] == "none" else parsed.params["window"]
            if prediction_key(parsed.params["order"], window) in m.predictions:
                continue
        elif parsed.spec in m.predictions:
            continue
        wanted.append(parsed.spec)
    if not wanted:
        return
    models = fit_models(FitSource.of(m.rendered, projection=m.projection), wanted)
    t1 = time.perf_counter()
    images = model_images(m.render, models, progress=progress)
    t2 = time.perf_counter()
    for key, model in models.items():
        if model.name == "sh":
            window = None if model.params["window"] == "none" else model.params["window"]
            m.add(sh_prediction(m.render, model.coefficients(), window=window,
                                image=images[key]))
        else:
            m.add(model_prediction(model, images[key]))
    m.timing["models_fit_s"] = m.timing.get("models_fit_s", 0.0) + t1 - t0
    m.timing["models_image_s"] = m.timing.get("models_image_s", 0.0) + t2 - t1


def _normal_function(coefficients):
    """E/π of a model at unit normals (N, 3) -> (N, 3), or None: SH coefficients and the
    lighting models of :mod:`shref.models` (both ``irradiance(normals, divide_by_pi=True)``)."""
    if isinstance(coefficients, (SHCoefficients, LightingModel)):
        return lambda normals: coefficients.irradiance(normals, divide_by_pi=True)
    return None


def add_treatments(m: Measurement, treatments, *, predictions=None,
                   progress: bool = False) -> list[Prediction]:
    """Add every treatment of ``treatments`` on top of each plain prediction.

    ``predictions`` default: the plain (untreated) predictions of ``m``. A treatment is
    applied where it can be (:meth:`~shref.occlusion.Treatment.applies_to`: ``ao`` and
    ``bent-normal`` to any prediction that is a function of the normal, ``cone`` and PRT
    to radiance SH); each treated prediction keeps the model, order, window and probe
    ``floats`` of its base, with ``treatment`` set, its two per-run estimates in ``pair``
    and the per-vertex storage in ``vertex_floats``. The occlusion pass is computed once
    (transfer of order max(orders), interreflected with ``settings.gi_max_depth - 2``
    bounces) and kept in ``m.transfer``.
    """
    t0 = time.perf_counter()
    s = m.settings
    names = [TREATMENTS.validate(t) for t in treatments]
    base = [p for p in (predictions if predictions is not None else m.predictions.values())
            if p.treatment == "none"]
    order = max([p.order for p in base if p.order is not None] or [-1])
    data = occlusion_pass(m.render, names, order=order, bounces=s.gi_max_depth - 2,
                          albedo=s.gi_albedo, cache=s.cache, progress=progress)
    m.transfer = data
    added = []
    for p in base:
        source = TreatmentInput(image=p.image, function=_normal_function(p.coefficients),
                                sh=p.coefficients if isinstance(p.coefficients, SHCoefficients)
                                else None)
        for name in names:
            treatment = TREATMENTS[name]
            if not treatment.applies_to(source):
                continue
            pair = treatment.pair(data, source)
            vertex = treatment.vertex_floats(p.order if p.order is not None else 0)
            if name == "prt-interreflected" and not _grey(data):
                vertex *= 3
            added.append(m.add(dataclasses.replace(
                p, key=treated_key(p.key, name), label=f"{p.label}, {treatment.label}",
                image=pair.mean(axis=0), treatment=name, pair=pair, vertex_floats=vertex)))
    m.timing["occlusion_s"] = m.timing.get("occlusion_s", 0.0) + time.perf_counter() - t0
    return added


def _grey(data) -> bool:
    """Whether the interreflected transfer is the same in every colour channel."""
    t = data.transfer_interreflected
    return t is None or bool(np.array_equal(t[..., 0], t[..., 1])
                             and np.array_equal(t[..., 0], t[..., 2]))


def add_sh_predictions(m: Measurement, orders, *, window: str | None) -> None:
    """Add the SH predictions of ``orders`` (truncations of the projection) to ``m``."""
    if window is None:  # all orders' images in one pass over the moments
        images = m.render.truncation_images(m.projection, orders)
        for order in orders:
            m.add(sh_prediction(m.render, m.projection.truncated(order), image=images[order]))
        return
    for order in orders:
        try:
            sh = apply_window(m.projection.truncated(order), window)
        except ImportError as exc:  # a window needing an optional package
            raise ShrefInputError(f"window {window!r} is not available: {exc}") from None
        m.add(sh_prediction(m.render, sh, window=window))


def add_bakes(m: Measurement, bakes) -> list[Prediction]:
    """Add each third-party bake ``(file, convention)`` of ``bakes`` to ``m`` as a
    prediction ``bake:<file name>`` with a family of its own (``bake:<convention>``).

    Each is read by :func:`shref.export.bakes.read_bake` (imported into shref's
    convention, so judged in that engine's frame, its diagnosis in the provenance) and
    measured against every reference like any prediction; the answer judges bakes beside
    its candidates, never among them (:func:`shref.measure.decision.candidates_of`).
    """
    from ..export.bakes import read_bake

    added = []
    for path, convention in bakes:
        sh = read_bake(path, convention, m.rendered, projection=m.projection)
        name = sh.provenance["bake_name"]
        key, n = f"bake:{name}", 2
        while key in m.predictions:
            key, n = f"bake:{name}#{n}", n + 1
        prediction = sh_prediction(m.render, sh, key=key,
                                   label=f"bake {name} ({convention}, order {sh.order})")
        added.append(m.add(dataclasses.replace(prediction, model=f"bake:{convention}")))
    return added


def add_engine_material(m: Measurement, name: str) -> Prediction:
    """Add what engine material ``name`` shows for shref's export of its order.

    The image is the SH prediction of that order (the numbers the export holds) shaded by
    the material (:mod:`shref.export.materials`) at each pixel's n·v (the render's normal,
    the direction to the scene's camera). A row of its own, ``bake:<name> material``,
    judged against the references and, like a bake, never a candidate of the answer.
    """
    from ..export.materials import engine_material
    from ..reference.scenes import load_scene, unlit_map, view_directions

    material = engine_material(name)
    sh = m.projection.truncated(material.order)
    plain = sh_prediction(m.render, sh)
    normal = np.asarray(m.render.normal, dtype=np.float64)
    length = np.linalg.norm(normal, axis=-1, keepdims=True)
    n = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    v = view_directions(load_scene(m.settings.scene, unlit_map(),
                                   resolution=m.render.resolution), m.render.resolution)
    image = material.shade(plain.image, np.sum(n * v, axis=-1))
    sh = dataclasses.replace(sh, provenance={
        **sh.provenance, "bake_file": f"shref export --format {material.convention}",
        "convention": material.convention,
        "diagnosis": f"predicted, not baked: {material.description}"})
    return m.add(dataclasses.replace(plain, key=f"bake:{name} material",
                                     model=f"bake:{material.convention}",
                                     label=f"{name} standard material (order "
                                           f"{material.order})",
                                     coefficients=sh, image=image))
