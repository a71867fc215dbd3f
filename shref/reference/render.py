"""``render_reference``: render the ground-truth channels of a scene under a map.

What is rendered and why is :mod:`shref.reference.result` (the data) and
:mod:`shref.reference.integrator` (the estimator); this module runs Mitsuba: it loads the
scene under the map (:mod:`shref.reference.scenes`), splits the samples into passes that
bound memory, renders two independent seeds, assembles a
:class:`~shref.reference.result.ReferenceRender`, and reuses or stores it in the render
cache (:mod:`shref.reference.cache`).

The map is a :class:`~shref.envmap.rendered.RenderedMap` (an ``EnvMap`` is wrapped): the
lat-long Mitsuba renders, the same object a projection of the same run reads.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Iterable
from os import PathLike
from pathlib import Path

import numpy as np

from .._parse import check_int
from .._version import __version__
from ..envmap.base import EnvMap
from ..envmap.rendered import RenderedMap
from ..errors import ShrefInputError
from ..limits import check_render_pixels, check_render_values, check_spp
from ..sh.coefficients import SHREF_CONVENTION, SHCoefficients
from ..sh.orders import check_order
from .cache import RenderCache, render_key
from .control import DEFAULT_CONTROL_ORDER, DEFAULT_ESTIMATOR, Control, check_estimator
from .gi import GISettings, make_gi_integrator
from .integrator import INTEGRATOR_NAME, channel_layout, make_integrator
from .render_file import read_render_directory, write_render_directory
from .result import QUANTITY, ReferenceRender
from .scenes import BUILTIN_SCENES, load_scene, resolve_scene

__all__ = ["render_reference", "extend_reference", "attach_sh_images", "attach_gi", "mitsuba_seed",
           "SAMPLES_PER_PASS", "MAX_SEED", "GIRender", "GI_FORMAT_ID"]

#: ``format`` of a cached GI render's metadata.
GI_FORMAT_ID = "shref.gi-render/1"

#: Samples (pixels x spp) traced per Mitsuba call: bounds memory and paces the progress bar.
SAMPLES_PER_PASS = 1 << 22
_PASS_BITS = 12
#: Largest user seed: (2 seed + run) << 12 | pass must fit Mitsuba's 32-bit seed.
MAX_SEED = (1 << (32 - _PASS_BITS - 1)) - 1


def mitsuba_seed(seed: int, run: int, pass_index: int) -> int:
    """Mitsuba seed of pass ``pass_index`` of render ``run`` (0 or 1) for a user ``seed``.

    ((2 seed + run) << 12) | pass: distinct for every (seed, run, pass), so no two passes
    of any two renders share a random stream (Mitsuba's independent sampler hashes the
    seed with the sample index, TEA).
    """
    return ((2 * seed + run) << _PASS_BITS) | pass_index


def _check_orders(orders: Iterable[int], sh: SHCoefficients | None) -> list[int]:
    out = sorted({check_order(o) for o in orders})
    if out and sh is None:
        raise ShrefInputError("SH orders requested but no coefficients (sh) given")
    if out and sh.order < out[-1]:
        raise ShrefInputError(
            f"coefficients of order {sh.order} cannot give order {out[-1]}; project the map "
            f"to order >= {out[-1]}")
    return out


def _split_passes(spp: int, pixels: int) -> list[int]:
    per_pass = max(1, SAMPLES_PER_PASS // pixels)
    count = math.ceil(spp / per_pass)
    if count >= 1 << _PASS_BITS:
        raise ShrefInputError(f"spp {spp} at {pixels} pixels needs too many passes ({count})")
    base, extra = divmod(spp, count)
    return [base + (1 if i < extra else 0) for i in range(count)]


def _render_run(scene, integrator, passes: list[int], seed: int, run: int, names, bar, *,
                seeds: list[int] | None = None):
    """spp-weighted mean over passes of the developed channels.

    Returns dict name -> (H, W) float64 for the first ``len(names)`` channels, and the
    (H, W, K) basis moments after them (None if K = 0): float32 from a single pass (the
    film's own values, so no float64 copy of the (L+1)² channels), float64 from several.
    """
    import mitsuba as mi

    count = len(names)
    total = basis = None
    for p, spp in enumerate(passes):
        image = np.asarray(mi.render(scene, integrator=integrator, spp=spp,
                                     seed=mitsuba_seed(seed, run, p) if seeds is None
                                     else seeds[p]))
        head = spp * image[..., :count].astype(np.float64)
        total = head if total is None else total + head
        if image.shape[-1] > count:
            tail = image[..., count:] if len(passes) == 1 else \
                spp * image[..., count:].astype(np.float64)
            basis = tail if basis is None else basis + tail
        bar.update(1)
    mean = total / sum(passes)  # spp-weighted: passes may differ by one sample
    if basis is not None and len(passes) > 1:
        basis /= sum(passes)
    return {name: mean[..., i] for i, name in enumerate(names)}, basis


def _check_basis_order(basis_order, orders: list[int]) -> int:
    if basis_order is None:
        return orders[-1] if orders else -1
    basis_order = check_int("basis_order", basis_order, -1)
    if orders and basis_order < orders[-1]:
        raise ShrefInputError(f"basis_order {basis_order} cannot give SH order {orders[-1]}; "
                              f"use basis_order >= {orders[-1]} (or leave it out)")
    return basis_order


def attach_sh_images(render: ReferenceRender, sh: SHCoefficients | None,
                     orders: list[int]) -> ReferenceRender:
    """``render`` with the SH images of ``sh.truncated(L)`` for L in ``orders`` attached."""
    images = {} if not orders else render.truncation_images(sh, orders)
    out = render.with_sh_images(images)
    out.metadata = {**render.metadata, "orders": orders, "sh": None if sh is None else {
        "order": sh.order, "quantity": sh.quantity,
        "world_to_basis": np.asarray(sh.world_to_basis).tolist(),
        "provenance": sh.provenance}}
    return out


def render_reference(scene: str | PathLike, envmap: RenderedMap | EnvMap,
                     sh: SHCoefficients | None = None, *,
                     orders: Iterable[int] = (), basis_order: int | None = None,
                     spp: int = 64, resolution: tuple[int, int] | None = None,
                     seed: int = 0, cache: bool = True,
                     progress: bool = True, gi: GISettings | None = None,
                     estimator: str = DEFAULT_ESTIMATOR,
                     control_order: int = DEFAULT_CONTROL_ORDER) -> ReferenceRender:
    """Render the reference channels of ``scene`` under ``envmap``: two independent seeds.

    Parameters
    ----------
    scene
        A built-in scene name (``"sphere"``, ``"occlusion"``, ``"torus"``) or a Mitsuba
        XML file; shref's scene rules apply (:mod:`shref.reference.scenes`).
    envmap
        A :class:`~shref.envmap.rendered.RenderedMap` (or an ``EnvMap``, wrapped in one):
        Mitsuba renders its lat-long, the function a projection of it integrates.
    sh
        Coefficients of order >= max(orders) (radiance, irradiance or exitant; any
        ``world_to_basis``); order L uses ``sh.truncated(L)``. May be None if no orders.
        They are not rendered: their images come from the basis moments
        (:meth:`ReferenceRender.sh_image`), so they never affect the cache key.
    orders
        SH orders whose images to put in ``ReferenceRender.sh``.
    basis_order
        SH order L of the basis moments to render ((L+1)² channels; -1: none). Default
        max(orders), or -1 without orders. Must be >= max(orders).
    spp
        Samples per pixel of *each* of the two renders.
    resolution
        (width, height); None keeps the scene film's own (built-ins: small defaults).
    seed
        User seed in [0, 2^19); the renders use :func:`mitsuba_seed` (seed, 0|1, pass).
    cache
        Reuse / store the result in the render cache (:mod:`shref.reference.cache`); the
        key holds ``basis_order`` but not ``sh``, so other coefficients reuse an entry.
    progress
        tqdm progress bar on stderr (shown only when stderr is a terminal).
    gi
        Also render the GI reference (:mod:`~shref.reference.gi`) with these settings:
        two renders with the seeds of the direct ones (so the same camera rays), cached
        as an entry of its own; ``None``: no GI reference.
    estimator
        ``"cv"`` (default): the band-limited-kernel control variate, unbiased, with far
        less variance; ``"plain"``: Mitsuba's ``direct`` estimator
        (:mod:`~shref.reference.control`). The GI reference is always plain.
    control_order
        K of the ``cv`` control (ignored by ``plain``).

    Returns
    -------
    ReferenceRender

    Raises
    ------
    ShrefInputError
        Bad scene file, scene with no visible object, bad orders/basis_order/spp/
        resolution/seed.
    """
    from .._backend import select_variant

    variant = select_variant()
    rendered = RenderedMap.of(envmap)
    spp = check_spp(check_int("spp", spp, 1))
    seed = check_int("seed", seed, 0, MAX_SEED)
    orders = _check_orders(orders, sh)
    basis_order = _check_basis_order(basis_order, orders)
    if resolution is not None:
        if len(tuple(resolution)) != 2:
            raise ShrefInputError(f"resolution must be (width, height), got {resolution!r}")
        resolution = tuple(check_int("resolution", int(v) if isinstance(v, np.integer) else v,
                                      1, 16384) for v in resolution)
        check_render_pixels(*resolution)
    path = resolve_scene(scene)
    estimator = check_estimator(estimator)
    control_order = check_order(control_order) if estimator == "cv" else None

    key = None
    if cache:
        store = RenderCache()
        key = render_key(path, rendered, basis_order=basis_order, spp=spp,
                         resolution=resolution, seed=seed, variant=variant,
                         estimator=_estimator_json(estimator, control_order))
        result = store.get(key)
    if not cache or result is None:
        control = None if estimator == "plain" else Control.of(rendered, control_order)
        result = _render_moments(scene, path, rendered, basis_order=basis_order, spp=spp,
                                 resolution=resolution, seed=seed, variant=variant,
                                 progress=progress, control=control)
        _check_finite(result, rendered)  # before it is cached or measured
        if cache:
            _store(store, key, result)
    if gi is not None:
        result = _attach_gi(result, path, rendered, gi, resolution=resolution,
                            variant=variant, cache=cache, progress=progress)
    return attach_sh_images(result, sh, orders)


def extend_reference(render: ReferenceRender, envmap: RenderedMap | EnvMap, spp: int, *,
                     cache: bool = True, progress: bool = True) -> ReferenceRender:
    """``render`` (of ``envmap``) with ``spp`` more samples per pixel in each of its two
    renders: a sequential-sampling round.

    The new samples continue both renders' random streams (Mitsuba seeds
    :func:`mitsuba_seed` of the passes after the last one, so no sample repeats) with the
    render's scene, resolution, seed, basis order and estimator, and are merged with the
    old ones: spp-weighted means of every channel, per-pixel variances combined exactly
    from both parts' second moments (Chan, Golub and LeVeque's pairwise update). The
    result equals, in distribution, one render of the total spp; ``metadata["rounds"]``
    lists the spp of each round (a render of one call has one round), and the cache key
    holds it, so a rerun of the same schedule is read back. SH images are not carried
    over (attach them again). A GI reference is dropped (render it again with
    :func:`attach_gi`: it follows the new passes and seeds).
    """
    from .._backend import select_variant

    meta = render.metadata
    spp = check_spp(check_int("spp", spp, 1))
    total = int(meta["spp"]) + spp
    check_spp(total, what="the render's total spp")
    rounds = [*meta.get("rounds", [meta["spp"]]), spp]
    variant = select_variant()
    rendered = RenderedMap.of(envmap)
    path = Path(meta["scene"]["path"])
    estimator = meta.get("estimator", "plain")
    control_order = meta.get("control_order")
    resolution = tuple(meta["resolution"])
    basis_order = int(meta["basis_order"])
    key = store = None
    if cache:
        store = RenderCache()
        key = render_key(path, rendered, basis_order=basis_order, spp=total,
                         resolution=resolution, seed=meta["seed"], variant=variant,
                         estimator=_estimator_json(estimator, control_order),
                         extra={"rounds": rounds})
        merged = store.get(key)
        if merged is not None:
            return merged
    control = None if estimator == "plain" else Control.of(rendered, control_order)
    scene = meta["scene"]["name"] if meta["scene"].get("builtin") else path
    more = _render_moments(scene, path, rendered, basis_order=basis_order, spp=spp,
                           resolution=resolution, seed=meta["seed"], variant=variant,
                           progress=progress, control=control,
                           first_pass=len(meta["passes_spp"]))
    _check_finite(more, rendered)
    merged = _merge(render, more, rounds)
    if cache:
        _store(store, key, merged)
    return merged


#: render key -> the GI render of one sampling round of the sequential run in progress
_GI_ROUNDS: dict[str, GIRender] = {}


def _merge_gi(parts: list[GIRender]) -> GIRender:
    """One GI render of the rounds ``parts`` (spp-weighted means, pooled variances)."""
    spps = [int(p.metadata["spp"]) for p in parts]
    mean = spp_weighted([p.gi for p in parts], spps)
    meta = {**parts[0].metadata, "spp": sum(spps),
            "passes_spp": [n for p in parts for n in p.metadata["passes_spp"]],
            "seeds": [[x for p in parts for x in p.metadata["seeds"][run]] for run in (0, 1)],
            "render_seconds": round(sum(p.metadata["render_seconds"] for p in parts), 4)}
    return GIRender(mean, pooled_variance([p.gi for p in parts], [p.variance for p in parts],
                                          spps, mean),
                    spp_weighted([p.mask for p in parts], spps), meta)


def pooled_variance(means: list, variances: list, spps: list[int], mean) -> np.ndarray:
    """Variance of the pixel mean of the union of the rounds' samples, from each round's
    pixel mean and variance of its pixel mean (population variance = var × (spp − 1))."""
    total = sum(spps)
    pooled = 0.0
    grand = np.asarray(mean, dtype=np.float64)
    for m, v, n in zip(means, variances, spps, strict=True):
        within = np.nan_to_num(np.asarray(v, dtype=np.float64)) * (n - 1)
        delta = np.asarray(m, dtype=np.float64) - grand
        pooled = pooled + (n / total) * (within + delta * delta)
    return np.ascontiguousarray(pooled / max(total - 1, 1), dtype=np.float32)


def round_metadata(meta: dict) -> list[dict]:
    """The metadata of each round of a sequentially sampled render (one entry for a render
    of one call): its ``passes_spp``, ``seeds`` and ``spp``, the rest as ``meta``. A pass
    over a render's own samples (the GI reference, the occlusion pass) is computed per
    round, so each round's part is cached and reused when a run adds a round."""
    counts = meta.get("round_passes") or [len(meta["passes_spp"])]
    out, first = [], 0
    for count in counts:
        passes = meta["passes_spp"][first:first + count]
        out.append({**meta, "passes_spp": passes, "spp": sum(passes),
                    "seeds": [s[first:first + count] for s in meta["seeds"]],
                    "rounds": [sum(passes)], "round_passes": [count]})
        first += count
    return out


def spp_weighted(parts: list, spps: list[int]):
    """Σ spp_i part_i / Σ spp_i (float32; None stays None): merges per-round means."""
    if parts[0] is None:
        return None
    total = sum(spps)
    acc = sum(np.asarray(p, dtype=np.float64) * (n / total) for p, n in zip(parts, spps,
                                                                         strict=True))
    return np.ascontiguousarray(acc, dtype=np.float32)


def _merge(a: ReferenceRender, b: ReferenceRender, rounds: list[int]) -> ReferenceRender:
    """One render of both ``a``'s and ``b``'s samples (same scene and seeds, disjoint
    passes): spp-weighted means; variances of the pixel means from the pooled second
    moments."""
    spps = [int(a.metadata["spp"]), int(b.metadata["spp"])]
    n = sum(spps)

    def mean(x, y):
        return spp_weighted([x, y], spps)

    def variance(ma, va, mb, vb):
        return pooled_variance([ma, mb], [va, vb], spps, mean(ma, mb))

    meta = dict(a.metadata)
    meta.update({
        "spp": n, "rounds": rounds,
        "round_passes": [*a.metadata.get("round_passes", [len(a.metadata["passes_spp"])]),
                         len(b.metadata["passes_spp"])],
        "passes_spp": [*a.metadata["passes_spp"], *b.metadata["passes_spp"]],
        "seeds": [[*sa, *sb] for sa, sb in zip(a.metadata["seeds"], b.metadata["seeds"],
                                                strict=True)],
        "render_seconds": round(a.metadata["render_seconds"] + b.metadata["render_seconds"],
                                4),
        "run_seconds": b.metadata.get("run_seconds"),  # of the latest round
    })
    meta.pop("gi", None)
    return ReferenceRender(
        shadowed=mean(a.shadowed, b.shadowed), unshadowed=mean(a.unshadowed, b.unshadowed),
        normal=mean(a.normal, b.normal), mask=mean(a.mask, b.mask), metadata=meta,
        shadowed_variance=variance(a.shadowed, a.shadowed_variance, b.shadowed,
                                   b.shadowed_variance),
        unshadowed_variance=variance(a.unshadowed, a.unshadowed_variance, b.unshadowed,
                                     b.unshadowed_variance),
        basis=mean(a.basis, b.basis), ao=mean(a.ao, b.ao),
        bent_occluded=mean(a.bent_occluded, b.bent_occluded))


def _estimator_json(estimator: str, control_order: int | None) -> dict:
    """What a render records (and its cache key holds) of its estimator."""
    doc = {"estimator": estimator}
    if control_order is not None:
        doc["control_order"] = control_order
    return doc


def _check_finite(render, rendered: RenderedMap) -> None:
    """Refuse a render that came out NaN or infinite (a map whose radiance overflows
    float32 in Mitsuba's sums): its metrics would be NaN, and NaN passes every ``<=``
    gate nobody wrote for it."""
    names = ["shadowed", "unshadowed"]
    if render.metadata.get("spp", 0) >= 2:  # with 1 spp the variance is undefined
        names += ["shadowed_variance", "unshadowed_variance"]
    for name in names:
        values = getattr(render, name)
        if values is not None and not np.all(np.isfinite(values)):
            raise ShrefInputError(
                f"the reference render under this map is not finite ({name} has NaN or "
                "infinite pixels): its radiance overflows float32 in the renderer's sums "
                f"(largest texel {float(np.max(rendered.latlong.data)):.3g}); scale the map "
                "down", getattr(rendered.source, "source", None) or rendered.name)


def _store(store: RenderCache, key: str, render) -> None:
    try:
        store.put(key, render)
    except OSError as exc:  # a read-only or full cache must not lose the render
        print(f"shref: could not store the render in the cache {store.root}: {exc}",
              file=sys.stderr)


class GIRender:
    """The GI reference of one render: two renders of E_gi/π and their variances.

    Rendered with the passes and Mitsuba seeds of the direct reference it belongs to (the
    same camera rays), cached as an entry of its own, and attached to that
    :class:`ReferenceRender` (:attr:`~ReferenceRender.gi`).
    """

    def __init__(self, gi: np.ndarray, variance: np.ndarray, mask: np.ndarray, metadata: dict):
        self.gi, self.variance, self.mask, self.metadata = gi, variance, mask, metadata

    def save(self, directory) -> Path:
        """Write ``render.exr`` (``gi_a/b``, ``gi_var_a/b``, ``mask.Y``) and metadata."""
        channels = {"mask.Y": np.ascontiguousarray(self.mask, np.float32)}
        for run, tag in enumerate("ab"):
            for name, image in (("gi", self.gi), ("gi_var", self.variance)):
                for i, c in enumerate("RGB"):
                    channels[f"{name}_{tag}.{c}"] = np.ascontiguousarray(image[run, ..., i],
                                                                         np.float32)
        return write_render_directory(directory, channels, self.metadata,
                                      format_id=GI_FORMAT_ID)

    @classmethod
    def load(cls, directory) -> GIRender:
        """Read a directory written by :meth:`save`."""
        channels, meta, exr = read_render_directory(directory, format_id=GI_FORMAT_ID)

        def pair(name):
            try:
                return np.stack([np.stack([channels[f"{name}_{t}.{c}"] for c in "RGB"], -1)
                                 for t in "ab"])
            except KeyError:
                raise ShrefInputError(f"EXR lacks channels {name}_a/b.RGB", exr) from None

        if "mask.Y" not in channels:
            raise ShrefInputError("EXR lacks channel mask.Y", exr)
        return cls(pair("gi"), pair("gi_var"), channels["mask.Y"], meta)


def attach_gi(render: ReferenceRender, envmap: RenderedMap | EnvMap, gi: GISettings, *,
              cache: bool = True, progress: bool = True) -> ReferenceRender:
    """``render`` (of ``envmap``) with its GI reference attached: from the cache or rendered
    now with ``render``'s passes and seeds (as :func:`render_reference` with ``gi=``)."""
    from .._backend import select_variant

    have = render.metadata.get("gi") or {}
    if render.gi is not None and all(have.get(k) == v for k, v in gi.to_json().items()):
        return render
    meta = render.metadata
    return _attach_gi(render, Path(meta["scene"]["path"]), RenderedMap.of(envmap), gi,
                      resolution=tuple(meta["resolution"]), variant=select_variant(),
                      cache=cache, progress=progress)


def _attach_gi(render: ReferenceRender, path: Path, rendered: RenderedMap, gi: GISettings, *,
               resolution, variant: str, cache: bool, progress: bool) -> ReferenceRender:
    """``render`` with its GI reference (from the cache or rendered now) attached."""
    import dataclasses

    meta = render.metadata
    parts = []
    for part_meta in round_metadata(meta):  # one part per sampling round, each cached
        store = RenderCache() if cache else None
        key = render_key(path, rendered, basis_order=-1, spp=part_meta["spp"],
                         resolution=meta["resolution"], seed=meta["seed"], variant=variant,
                         extra={**gi.to_json(), "passes": part_meta["passes_spp"],
                                "seeds": part_meta["seeds"]})
        entry = _GI_ROUNDS.get(key)  # a sequential run's earlier rounds, cache or not
        if entry is None and cache:
            entry = store.get(key, loader=GIRender.load)
        if entry is None:
            entry = _render_gi(path, rendered, gi, part_meta, progress=progress)
            if cache:
                _store(store, key, entry)
        _GI_ROUNDS[key] = entry
        while len(_GI_ROUNDS) > 8:
            _GI_ROUNDS.pop(next(iter(_GI_ROUNDS)))
        parts.append(entry)
    entry = parts[0] if len(parts) == 1 else _merge_gi(parts)
    if entry.gi.shape[1:3] != render.mask.shape or not (
            np.array_equal(entry.mask, render.mask) if len(parts) == 1
            else np.allclose(entry.mask, render.mask, rtol=0, atol=1e-6)):  # merge rounding
        raise RuntimeError("the GI render does not cover the pixels of the direct render "
                           "(the scene file changed between the two?)")
    return dataclasses.replace(render, gi=entry.gi, gi_variance=entry.variance,
                               metadata={**meta, "gi": entry.metadata})


def _render_gi(path: Path, rendered: RenderedMap, gi: GISettings, meta: dict, *,
               progress: bool) -> GIRender:
    """Two renders of ``shref_gi`` with the passes and seeds of the direct render ``meta``."""
    from tqdm import tqdm

    width, height = (int(v) for v in meta["resolution"])
    mi_scene = load_scene(path, rendered, resolution=(width, height), albedo=gi.albedo)
    integrator = make_gi_integrator(gi)
    passes, seeds, spp = meta["passes_spp"], meta["seeds"], meta["spp"]
    names = ["R", "G", "B", "A", "gi_m2.R", "gi_m2.G", "gi_m2.B"]
    start = time.perf_counter()
    runs = []
    with tqdm(total=2 * len(passes), desc=f"GI {path.name} {spp} spp x 2", unit="pass",
              file=sys.stderr, disable=not progress or not sys.stderr.isatty(),
              leave=False) as bar:
        for run in (0, 1):
            runs.append(_render_run(mi_scene, integrator, passes, meta["seed"], run, names,
                                    bar, seeds=seeds[run])[0])
    seconds = time.perf_counter() - start

    def rgb(ch, prefix):
        return np.stack([ch[f"{prefix}{c}"] for c in "RGB"], axis=-1)

    def variance(ch):
        if spp == 1:
            return np.full((height, width, 3), np.nan)
        mean = rgb(ch, "")
        return np.maximum(rgb(ch, "gi_m2.") - mean * mean, 0.0) / (spp - 1)

    f32 = np.float32
    return GIRender(
        gi=np.ascontiguousarray([rgb(ch, "") for ch in runs], dtype=f32),
        variance=np.ascontiguousarray([variance(ch) for ch in runs], dtype=f32),
        mask=np.ascontiguousarray(0.5 * (runs[0]["A"] + runs[1]["A"]), dtype=f32),
        metadata={**gi.to_json(), "quantity": "E_gi/pi: irradiance / pi at a white "
                  "first surface, interreflections with the scene's albedo",
                  "render_seconds": round(seconds, 4), "seeds": seeds,
                  "passes_spp": passes, "spp": spp})


def _render_moments(scene, path: Path, rendered: RenderedMap, *, basis_order: int, spp: int,
                    resolution, seed: int, variant: str, progress: bool,
                    control: Control | None = None, first_pass: int = 0) -> ReferenceRender:
    """The two renders with basis moments, no SH images (what the cache stores); their
    passes are numbered from ``first_pass`` (an extension continues the streams)."""
    mi_scene = load_scene(path, rendered, resolution=resolution)
    width, height = (int(v) for v in mi_scene.sensors()[0].film().size())
    check_render_pixels(width, height, path=path)  # a user scene's own film size
    names = ["R", "G", "B", "A"] + channel_layout(-1)  # the basis channels come after
    check_render_values(width, height, len(names) + (basis_order + 1) ** 2, path=path)
    integrator = make_integrator(basis_order, control)
    passes = _split_passes(spp, width * height)
    if first_pass + len(passes) >= 1 << _PASS_BITS:
        raise ShrefInputError(f"{first_pass + len(passes)} passes are more than the seed "
                              f"scheme numbers ({1 << _PASS_BITS}); render fewer rounds")
    seeds = [[mitsuba_seed(seed, run, first_pass + p) for p in range(len(passes))]
             for run in (0, 1)]

    from tqdm import tqdm

    start = time.perf_counter()
    runs, moment_runs = [], []
    with tqdm(total=2 * len(passes), desc=f"render {path.name} {spp} spp x 2", unit="pass",
              file=sys.stderr, disable=not progress or not sys.stderr.isatty(),
              leave=False) as bar:
        run_seconds = []
        for run in (0, 1):
            t_run = time.perf_counter()
            channels, moments = _render_run(mi_scene, integrator, passes, seed, run, names,
                                            bar, seeds=seeds[run])
            run_seconds.append(round(time.perf_counter() - t_run, 4))
            if run == 0 and not np.any(channels["A"] > 0):
                raise ShrefInputError("no object is visible from the camera (coverage is 0 "
                                      "in every pixel)", path)
            runs.append(channels)
            moment_runs.append(moments)
    seconds = time.perf_counter() - start

    def rgb(ch, name, labels="RGB"):
        return np.stack([ch[f"{name}{c}"] for c in labels], axis=-1)

    def variance(ch, name):
        if spp == 1:
            return np.full((height, width, 3), np.nan)
        mean = rgb(ch, "") if name == "shadowed" else rgb(ch, "unshadowed.")
        m2 = rgb(ch, f"{name}_m2.")
        return np.maximum(m2 - mean * mean, 0.0) / (spp - 1)

    def f32(a):
        return np.ascontiguousarray(a, dtype=np.float32)

    ao = f32(0.5 * (runs[0]["ao.Y"] + runs[1]["ao.Y"]))
    bent_occluded = f32(0.5 * (rgb(runs[0], "bent_occluded.", "XYZ")
                               + rgb(runs[1], "bent_occluded.", "XYZ")))
    shadowed = f32([rgb(ch, "") for ch in runs])
    unshadowed = f32([rgb(ch, "unshadowed.") for ch in runs])
    normal = f32(0.5 * (rgb(runs[0], "normal.", "XYZ") + rgb(runs[1], "normal.", "XYZ")))
    mask = f32(0.5 * (runs[0]["A"] + runs[1]["A"]))
    # float32 inputs (one pass): 0.5 (a + b) rounds once, as the float64 sum would
    basis = None if basis_order < 0 else f32(0.5 * (moment_runs[0] + moment_runs[1]))
    if basis is not None and basis.shape[-1] != (basis_order + 1) ** 2:
        raise RuntimeError(f"integrator returned {basis.shape[-1]} basis channels, not "
                           f"{(basis_order + 1) ** 2}")
    scene_name = str(scene) if str(scene) in BUILTIN_SCENES else None
    metadata = {
        "quantity": QUANTITY,
        "frame": SHREF_CONVENTION["world_frame"],
        "sh_convention": {**SHREF_CONVENTION, "world_to_basis": np.eye(3).tolist()},
        "scene": {"name": scene_name or path.stem, "builtin": scene_name is not None,
                  "path": str(path)},
        "envmap": rendered.describe(),
        "spp": spp,
        "resolution": [width, height],
        "seed": seed,
        "seeds": seeds,
        "passes_spp": passes,
        "basis_order": basis_order,
        "integrator": INTEGRATOR_NAME,
        **_estimator_json("plain" if control is None else "cv",
                          None if control is None else control.order),
        "pixel_filter": "box",
        "variant": variant,
        "render_seconds": round(seconds, 4),
        # per render: the first includes compiling the kernel, the second is warm
        "run_seconds": run_seconds,
        "shref_version": __version__,
        "mitsuba_version": __import__("mitsuba").__version__,
        "channels": {
            "shadowed": "2 independent renders (seeds), E_shadowed/pi, occlusion included",
            "unshadowed": "same samples, no visibility test: E(n)/pi at the shading normal",
            "normal": "shading normal, camera side, world frame, coverage-weighted mean",
            "mask": "coverage: fraction of samples whose camera ray hits a surface",
            "basis": "basis moments: mean over both renders' samples of the real SH basis "
                     "Y_k (index l(l+1)+m, identity frame = world) at the shading normal, "
                     "k < (basis_order+1)^2",
            "sh": "order-L SH reconstruction of E/pi, sum_k c'_k basis_k with c' the "
                  "E/pi coefficients in the identity frame (= the mean over the samples "
                  "of the reconstruction at each sample's shading normal)",
            "variance": "per-render variance of the pixel mean, (m2 - m1^2)/(spp - 1), "
                        "of the estimator used (`estimator`)",
            "ao": "ambient occlusion: mean over both renders' samples of 1 - O, O = 1 when "
                  "the BSDF-sampled (cosine) direction is blocked; AO/mask = (1/pi) "
                  "int V max(0, n.w) dw",
            "bent_occluded": "mean of O d (d the BSDF-sampled direction): bent normal = "
                             "normalize(normal - 1.5 bent_occluded)",
        },
    }
    return ReferenceRender(
        shadowed=shadowed, unshadowed=unshadowed, normal=normal, mask=mask, metadata=metadata,
        shadowed_variance=f32([variance(ch, "shadowed") for ch in runs]),
        unshadowed_variance=f32([variance(ch, "unshadowed") for ch in runs]),
        basis=basis, ao=ao, bent_occluded=bent_occluded)
