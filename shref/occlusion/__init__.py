"""Occlusion treatments: what engines put on top of SH lighting on real, concave objects.

Real objects are not convex: bare SH cannot draw a contact shadow. Engines multiply by
ambient occlusion, shade with a bent normal, occlude with a cone, or precompute radiance
transfer. Each method is one module with its references, registered in
:data:`TREATMENTS` (a :class:`~shref.registry.Registry` of
:class:`~shref.occlusion.base.Treatment`):

==================== =========================================================== ==========
``ao``               plain prediction x ambient occlusion (:mod:`.ao`)            any model
``bent-normal``      model at the bent normal x AO (:mod:`.bent_normal`)          any model
``cone``             SH through a visibility cone about the bent normal (:mod:`.cone`) SH
``prt-shadowed``     shadowed transfer vectors . lighting (:mod:`.prt_shadowed`)  SH
``prt-interreflected`` transfer with interreflections (:mod:`.prt_interreflected`) SH
==================== =========================================================== ==========

Every treatment reads one occlusion pass of the reference render
(:func:`occlusion_pass`, :mod:`.transfer`): the same shading points as the reference,
directions independent of its noise, cached by scene, film, seeds and order (not by map:
transfer is lighting independent, so one pass serves every map).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

from ..errors import ShrefInputError
from ..reference.cache import RenderCache
from ..reference.render import round_metadata, spp_weighted
from ..reference.scenes import referenced_files
from ..registry import Registry
from .ao import AO
from .base import Treatment, TreatmentInput
from .bent_normal import BENT_NORMAL
from .cone import CONE
from .prt_interreflected import PRT_INTERREFLECTED
from .prt_shadowed import PRT_SHADOWED
from .transfer import TransferData, render_transfer

__all__ = ["TREATMENTS", "Treatment", "TreatmentInput", "TransferData", "occlusion_pass",
           "resolve_auto",
           "parse_treatments", "render_transfer"]

#: name -> :class:`~shref.occlusion.base.Treatment`, cheapest per vertex first.
TREATMENTS: Registry[Treatment] = Registry("occlusion treatment", {
    t.name: t for t in (AO, BENT_NORMAL, CONE, PRT_SHADOWED, PRT_INTERREFLECTED)},
    hint="or 'all', 'none', 'auto'")


def parse_treatments(spec) -> tuple[str, ...] | str:
    """Treatment names from ``spec``: a comma list, a sequence, ``all``, ``none`` or ``auto``.

    Returns the validated names (registry order), or ``"auto"`` (every treatment when
    the render shows occlusion, none otherwise, decided by :func:`resolve_auto`).
    """
    if spec is None:
        return ()
    if isinstance(spec, str):
        text = spec.strip().lower()
        if text == "auto":
            return "auto"
        if text in ("", "none"):
            return ()
        if text == "all":
            return tuple(TREATMENTS)
        items = [s.strip() for s in text.split(",") if s.strip()]
    else:
        items = [str(s) for s in spec]
        if items == ["auto"]:
            return "auto"
        if "all" in items:
            return tuple(TREATMENTS)
    for name in items:
        TREATMENTS.validate(name)
    return tuple(name for name in TREATMENTS if name in items)


def resolve_auto(treatments, render) -> tuple[str, ...]:
    """``"auto"`` -> every treatment if ``render`` shows occlusion, else none; names as is."""
    if treatments == "auto":
        return tuple(TREATMENTS) if render.occluded else ()
    return tuple(treatments)


def _pass_key(render, *, order: int, bounces: int, shadowed: bool, albedo: float) -> str:
    from .._version import __version__
    from ..reference.cache import _file_hash

    meta = render.metadata
    scene = Path(meta["scene"]["path"])
    files = []
    for ref in referenced_files(scene):
        try:
            files.append(_file_hash(ref))
        except OSError:
            files.append("missing")
    doc = {"kind": "occlusion-pass", "scene": _file_hash(scene), "files": files,
           "resolution": meta["resolution"], "seeds": meta["seeds"],
           "passes_spp": meta["passes_spp"], "variant": meta["variant"], "order": order,
           "bounces": bounces, "shadowed": shadowed,
           "albedo": albedo if bounces > 0 else None, "shref_version": __version__}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


#: pass key -> the occlusion pass of one sampling round, for the rounds of the sequential
#: run in progress (a few entries: a run re-reads its earlier rounds each round, also
#: with the render cache off)
_ROUNDS: dict[str, TransferData] = {}
_ROUNDS_KEPT = 4  # up to ~170 MB each at 256² with order-8 interreflected transfer


def _remember(key: str, data: TransferData) -> None:
    _ROUNDS[key] = data
    while len(_ROUNDS) > _ROUNDS_KEPT:
        _ROUNDS.pop(next(iter(_ROUNDS)))


class _RoundView:
    """A render's metadata restricted to one sampling round (all the pass reads)."""

    def __init__(self, metadata: dict):
        self.metadata = metadata


def _merge_rounds(parts: list[TransferData]) -> TransferData:
    """The occlusion pass of all rounds: spp-weighted means of every (mean) channel."""
    spps = [int(sum(p.metadata["passes_spp"])) for p in parts]
    meta = {**parts[0].metadata,
            "passes_spp": [n for p in parts for n in p.metadata["passes_spp"]],
            "seeds": [[x for p in parts for x in p.metadata["seeds"][run]] for run in (0, 1)],
            "render_seconds": round(sum(p.metadata["render_seconds"] for p in parts), 4),
            "run_seconds": parts[-1].metadata.get("run_seconds")}  # of the latest round
    return TransferData(**{name: spp_weighted([getattr(p, name) for p in parts], spps)
                           for name in ("alpha", "normal", "ao", "bent_occluded", "transfer",
                                        "transfer_interreflected")}, metadata=meta)


def occlusion_pass(render, treatments, *, order: int, bounces: int = 0,
                   albedo: float | None = None, cache: bool = True,
                   progress: bool = False) -> TransferData:
    """The occlusion pass the ``treatments`` need on ``render``, from the cache or rendered.

    ``order``: SH order of the transfer vectors (PRT treatments); ``bounces``: of the
    interreflected transfer (``prt-interreflected``); ``albedo``: of its scene (default
    :data:`~shref.reference.scenes.DEFAULT_GI_ALBEDO`).
    """
    from ..reference.scenes import DEFAULT_GI_ALBEDO

    names = [TREATMENTS[t].transfer for t in treatments]
    shadowed = "shadowed" in names
    interreflected = "interreflected" in names
    order = order if (shadowed or interreflected) else -1
    bounces = int(bounces) if interreflected else -1
    albedo = DEFAULT_GI_ALBEDO if albedo is None else float(albedo)
    if render.metadata.get("scene", {}).get("path") is None:
        raise ShrefInputError("the render does not name its scene file; the occlusion pass "
                              "needs it")
    parts = []
    for part_meta in round_metadata(render.metadata):  # per sampling round, each cached
        part = _RoundView(part_meta)
        key = _pass_key(part, order=order, bounces=bounces, shadowed=shadowed, albedo=albedo)
        store = RenderCache() if cache else None
        data = _ROUNDS.get(key)  # a sequential run's earlier rounds, cache or not
        if data is None and cache:
            data = store.get(key, loader=TransferData.load)
        if data is None:
            data = render_transfer(part, order=order, bounces=bounces, shadowed=shadowed,
                                   albedo=albedo, progress=progress)
            if cache:
                try:
                    store.put(key, data)
                except OSError as exc:
                    print(f"shref: could not store the occlusion pass in the cache "
                          f"{store.root}: {exc}", file=sys.stderr)
        _remember(key, data)
        parts.append(data)
    data = parts[0] if len(parts) == 1 else _merge_rounds(parts)
    return data
