"""``RunSettings``: everything one measurement of SH lighting against a reference depends on.

``shref report``, ``shref recommend``, ``shref gate`` (one per check) and library sweeps
all describe their work as a :class:`RunSettings` and hand it to
:func:`shref.measure.measure`, so a scene, map, sample count or tolerance means the same
thing, is validated the same way (with one :class:`~shref.errors.ShrefInputError` per
problem) and is recorded the same way (:meth:`RunSettings.to_json`) everywhere.

The settings are plain, hashable data (the map is a spec string plus reader options, not
pixels), so they can be stored beside results, compared, and sent to other processes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .._parse import check_int
from ..envmap.builtin import DEFAULT_ENVMAP
from ..errors import ShrefInputError
from ..limits import check_render_pixels, check_spp
from ..models.catalog import DEFAULT_MODELS, canonical_model_spec
from ..occlusion import parse_treatments
from ..reference.control import DEFAULT_ESTIMATOR, check_estimator
from ..reference.gi import DEFAULT_MAX_DEPTH, GISettings
from ..reference.render import MAX_SEED
from ..reference.result import REFERENCES
from ..reference.scenes import DEFAULT_GI_ALBEDO
from ..sh.orders import check_order, check_orders
from ..sh.windows import split_window
from .metrics import DEFAULT_TOLERANCE
from .names import METRICS, check_tolerance

__all__ = ["RunSettings", "ENVMAP_OPTIONS"]

#: Reader options a map spec may carry (see :func:`shref.envmap.load_envmap`).
ENVMAP_OPTIONS = ("layout", "frame", "rotate", "colour_space", "rows", "nonfinite", "negative",
                  "force_layout")

#: Most samples per pixel (per render) ``spp="auto"`` spends unless told otherwise: 4x the
#: fixed default of earlier releases (256). ``cv`` decides a convex scene at 16; on an
#: occluded scene the reference and the treatments' occlusion pass cost about 0.3 s per
#: spp at 256² (measured, 2 cores: order-8 and interreflected transfer), so 1024 is a few
#: minutes there at worst: a bound a user waits for, not one that hides an hour.
DEFAULT_MAX_SPP = 1024

#: Largest render side accepted (Mitsuba films beyond this are refused before rendering).
_MAX_SIDE = 16384


@dataclasses.dataclass(frozen=True, kw_only=True)
class RunSettings:
    """What to measure and how; validated on construction.

    Parameters
    ----------
    scene
        Built-in scene name (``sphere``, ``occlusion``, ``torus``) or a Mitsuba XML path.
    envmap
        Map file or ``builtin:NAME[?k=v&...]`` spec.
    envmap_options
        Reader options for a map file (keys of :data:`ENVMAP_OPTIONS`), a mapping; stored
        as sorted ``(key, value)`` pairs (lists as tuples) so the settings stay hashable.
    orders
        SH orders to measure; the projection is at ``max(orders)``, lower orders are its
        truncations.
    spp
        Samples per pixel of each of the two reference renders, or ``"auto"``
        (sequential sampling, :mod:`shref.measure.sequential`): render in rounds until
        every decision of the run is resolved at the stated z, or ``max_spp`` or
        ``time_budget`` is spent.
    max_spp, time_budget
        The budget of ``spp="auto"``: most samples per pixel per render, and seconds of
        measuring (None: no time limit); a round is started only while both allow it.
    estimator
        The reference's estimator (:data:`shref.reference.control.ESTIMATORS`): ``cv``
        (default, the control variate) or ``plain`` (Mitsuba's ``direct``).
    resolution
        (width, height) of the render, or None for the scene film's own.
    seed
        First reference seed (the two renders use seeds derived from it).
    window
        Window against ringing (``hann``, ``lanczos:4``, ``dering``, ...) or None. With
        a window, every order is measured both plain and windowed (order L windowed =
        the window designed for L applied to the truncation to L).
    reference
        The reference decisions judge against: ``unshadowed`` (SH truncation error),
        ``shadowed`` (what users see, direct light), ``gi`` (what users see with
        interreflections; renders the GI reference) or ``auto`` (the default):
        ``shadowed`` when the render shows occlusion (some sampled direction blocked),
        ``unshadowed`` when it shows none (a convex object: AO = 1 exactly).
    metric, tolerance
        The metric decisions judge (a key of :data:`~shref.measure.names.METRICS`) and
        its largest accepted value.
    basis_order
        Order of the render's SH basis moments; None = ``max(orders)``. A larger value
        lets one cached render serve more orders (``shref gate`` uses 8).
    cache
        Reuse and store reference renders in the render cache.
    models
        Lighting model specs measured beside the SH orders (:mod:`shref.models`:
        ``zh3``, ``sg?lobes=12&fit=nnls``, ``sh?order=2&window=hann``, ...), stored in
        canonical form without duplicates; default :data:`~shref.models.DEFAULT_MODELS`.
        An ``sh`` spec adds its SH prediction unless the orders already hold it.
    occlusion
        Occlusion treatments (:data:`shref.occlusion.TREATMENTS`) to measure on top of
        every SH order: names, ``"all"``, ``"none"`` (``()``, the default) or ``"auto"``
        (all of them when the render shows occlusion, none on a convex view). Each adds
        predictions with ``treatment`` set, measured against every reference. The
        command line (``shref report``, ``shref sweep``) defaults to ``"auto"``; this API
        keeps the cheaper ``()`` (no occlusion pass).
    gi
        Also render the GI reference (always when ``reference == "gi"`` or the
        ``prt-interreflected`` treatment is measured).
    gi_max_depth, gi_albedo
        The GI reference's Mitsuba ``max_depth`` (2 = direct only; the interreflected
        transfer uses max_depth - 2 bounces) and the albedo of built-in scenes' surfaces
        (user scenes keep their own).
    bakes
        Third-party bakes judged on the same render: ``(file, convention)`` pairs, each read
        in its engine's convention (:func:`shref.measure.run.add_bakes`) and measured as a
        prediction ``bake:<file name>`` beside shref's own (never a candidate of the
        answer). Recorded in :meth:`to_json` only when given.
    engine_material
        Also predict what this engine's standard material shows for shref's export of
        the order it takes (:mod:`shref.export.materials`; ``"filament"``): a row
        ``bake:<name> material`` judged like a bake. Recorded only when given.
    """

    scene: str = "sphere"
    envmap: str = DEFAULT_ENVMAP
    envmap_options: tuple[tuple[str, Any], ...] | Mapping[str, Any] = ()
    orders: tuple[int, ...] = tuple(range(9))
    spp: int | str = "auto"
    max_spp: int = DEFAULT_MAX_SPP
    time_budget: float | None = None
    estimator: str = DEFAULT_ESTIMATOR
    resolution: tuple[int, int] | None = (256, 256)
    seed: int = 0
    window: str | None = None
    reference: str = "auto"
    metric: str = "rel_rmse"
    tolerance: float = DEFAULT_TOLERANCE
    basis_order: int | None = None
    cache: bool = True
    models: tuple[str, ...] = DEFAULT_MODELS
    occlusion: tuple[str, ...] | str = ()
    gi: bool = False
    gi_max_depth: int = DEFAULT_MAX_DEPTH
    gi_albedo: float = DEFAULT_GI_ALBEDO
    bakes: tuple[tuple[str, str], ...] = ()
    engine_material: str | None = None

    def __post_init__(self):
        def put(name, value):
            object.__setattr__(self, name, value)

        if not isinstance(self.scene, str) or not self.scene:
            raise ShrefInputError(f"scene must be a scene name or file, got {self.scene!r}")
        if not isinstance(self.envmap, str) or not self.envmap:
            raise ShrefInputError(f"envmap must be a file or builtin: spec, got {self.envmap!r}")
        options = dict(self.envmap_options or {})
        unknown = sorted(set(options) - set(ENVMAP_OPTIONS))
        if unknown:
            raise ShrefInputError(f"unknown map option(s) {', '.join(unknown)}; choose from "
                                  f"{', '.join(ENVMAP_OPTIONS)}")
        put("envmap_options", tuple(sorted((k, _frozen(v)) for k, v in options.items()
                                           if v is not None)))
        put("orders", check_orders(self.orders))
        if self.spp != "auto":
            put("spp", check_spp(check_int("spp", self.spp, 1)))
        put("max_spp", check_spp(check_int("max_spp", self.max_spp, 1), what="max_spp"))
        if self.time_budget is not None:
            if isinstance(self.time_budget, bool) or not isinstance(
                    self.time_budget, (int, float)) or not (
                    math.isfinite(self.time_budget) and self.time_budget > 0):
                raise ShrefInputError(f"time_budget must be a positive number of seconds, "
                                      f"got {self.time_budget!r}")
            put("time_budget", float(self.time_budget))
        check_estimator(self.estimator)
        if self.resolution is not None:
            res = tuple(self.resolution)
            if len(res) != 2:
                raise ShrefInputError(f"resolution must be (width, height), got {res!r}")
            res = tuple(check_int("resolution", v, 1, _MAX_SIDE) for v in res)
            check_render_pixels(*res)
            put("resolution", res)
        put("seed", check_int("seed", self.seed, 0, MAX_SEED))
        if self.window is not None:
            split_window(self.window)
        if self.reference != "auto" and self.reference not in REFERENCES:
            from ..errors import UnknownNameError

            raise UnknownNameError("reference", self.reference, [*REFERENCES, "auto"])
        METRICS.validate(self.metric)
        if isinstance(self.tolerance, bool) or not isinstance(self.tolerance, (int, float)) \
                or not (math.isfinite(self.tolerance) and self.tolerance > 0):
            raise ShrefInputError(f"tolerance must be a positive number, got {self.tolerance!r}")
        put("tolerance", check_tolerance(self.tolerance, metric=self.metric))
        put("bakes", _bakes(self.bakes))
        if self.engine_material is not None:
            from ..export.materials import engine_material

            needed = engine_material(self.engine_material).order
            if self.orders[-1] < needed:
                raise ShrefInputError(f"engine material {self.engine_material} needs SH "
                                      f"order {needed} in the orders (the engine takes "
                                      f"exactly that); they stop at {self.orders[-1]}")
        if self.basis_order is not None:
            top = check_order(self.basis_order, what="basis order")
            if top < self.orders[-1]:
                raise ShrefInputError(f"basis order {top} cannot give SH order "
                                      f"{self.orders[-1]}; use basis_order >= {self.orders[-1]}")
            put("basis_order", top)
        put("cache", bool(self.cache))
        put("models", _model_specs(self.models))
        put("occlusion", parse_treatments(self.occlusion))
        if not isinstance(self.gi, bool):
            raise ShrefInputError(f"gi must be true or false, got {self.gi!r}")
        if isinstance(self.gi_albedo, int) and not isinstance(self.gi_albedo, bool):
            put("gi_albedo", float(self.gi_albedo))
        self.gi_settings()  # validates gi_max_depth and gi_albedo

    @property
    def max_order(self) -> int:
        """The projection order: ``max(orders)``."""
        return self.orders[-1]

    @property
    def sequential(self) -> bool:
        """Whether the reference is sampled sequentially (``spp == "auto"``)."""
        return self.spp == "auto"

    @property
    def render_basis_order(self) -> int:
        """The basis order the reference is rendered with."""
        return self.max_order if self.basis_order is None else self.basis_order

    def gi_settings(self) -> GISettings:
        """The :class:`~shref.reference.gi.GISettings` of the GI reference."""
        return GISettings(self.gi_max_depth, self.gi_albedo)

    @property
    def wants_gi(self) -> bool:
        """Whether the GI reference is rendered whatever the render shows (explicit
        ``gi``, ``reference == "gi"``, or ``prt-interreflected`` named)."""
        return self.gi or self.reference == "gi" or (
            isinstance(self.occlusion, tuple) and "prt-interreflected" in self.occlusion)

    def replace(self, **changes) -> RunSettings:
        """A copy with ``changes`` (validated again)."""
        return dataclasses.replace(self, **changes)

    def load_envmap(self):
        """The :class:`~shref.envmap.base.EnvMap` of :attr:`envmap` with its options."""
        from ..envmap.load import load_envmap

        options = dict(self.envmap_options)
        layout = options.pop("layout", "auto")
        if "frame" in options and isinstance(options["frame"], tuple):
            options["frame"] = [list(row) for row in options["frame"]]
        return load_envmap(self.envmap, layout=layout, **options)

    def to_json(self) -> dict:
        """Plain JSON types, in field order (recorded in every output)."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.name in ("bakes", "engine_material") and not value:
                continue  # settings hashes of earlier runs unchanged
            if f.name == "envmap_options":
                value = {k: _thawed(v) for k, v in value}
            elif isinstance(value, tuple):
                value = list(value)
            out[f.name] = value
        return out


def _model_specs(models) -> tuple[str, ...]:
    """Canonical, de-duplicated model specs (a comma-separated string is accepted)."""
    if isinstance(models, str):
        models = [m for m in models.split(",") if m.strip()]
    if models is None or not all(isinstance(m, str) for m in models):
        raise ShrefInputError(f"models must be lighting model specs such as 'zh3', got "
                              f"{models!r}")
    return tuple(dict.fromkeys(canonical_model_spec(m) for m in models))


def _bakes(bakes) -> tuple[tuple[str, str], ...]:
    """``(file, convention)`` pairs, the convention checked against the registry."""
    out = []
    for item in bakes or ():
        if not (isinstance(item, (tuple, list)) and len(item) == 2
                and all(isinstance(v, str) and v for v in item)):
            raise ShrefInputError(f"a bake is a (file, convention) pair, got {item!r}")
        from ..export.bakes import check_bake_convention

        out.append((str(item[0]), check_bake_convention(str(item[1]))))
    return tuple(out)


def _frozen(value):
    """Lists (a frame matrix) as tuples, recursively, so that the settings hash."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(_frozen(v) for v in value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def _thawed(value):
    return [_thawed(v) for v in value] if isinstance(value, tuple) else value
