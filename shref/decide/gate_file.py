"""Gate files: TOML declaring accuracy checks, parsed with every error tied to its line.

Format (all keys of a ``[[check]]`` may also be set once in ``[defaults]``)::

    [defaults]
    scene = "sphere"          # built-in scene name or a Mitsuba XML path
    spp = 64
    resolution = "96x96"

    [[check]]
    name = "sunsky, order 2"  # unique; shown in output and JUnit
    envmap = "builtin:sunsky" # file or builtin:NAME
    order = 2
    metric = "rel_rmse"       # see METRICS
    reference = "auto"        # default: what users see, as shref report decides (shadowed
                              # when the scene shows occlusion, else unshadowed);
                              # "unshadowed" (SH truncation), "shadowed", "gi" (with
                              # interreflections)
    occlusion = "ao"          # optional: judge SH with an occlusion treatment (ao,
                              # bent-normal, cone, prt-shadowed, prt-interreflected)
    threshold = 0.05          # pass when the measured value <= threshold: a fraction
                              # (5 % is 0.05; above 1 is refused) but for delta_e metrics
    window = "hann"           # optional window against ringing
    coefficients = "their.json"   # optional: check someone else's bake instead of shref's
    convention = "threejs"        # the convention of `coefficients` (default "shref")
    baseline_margin = 0.001   # optional: also fail when value > baseline value + margin

    [[check]]                 # a lighting model instead of an SH order (shref.models)
    name = "sunsky, ZH3"
    envmap = "builtin:sunsky"
    model = "zh3"             # any model spec: "sg?lobes=12&fit=nnls", "ambient-cube", ...
    metric = "rel_rmse"
    threshold = 0.08
    coefficients = "bake.json"    # optional: a third party's bake of that model, in
                                  # shref's model file format (shref fit ... -o bake.json)

A check gives ``order`` (an SH order) or ``model`` (a lighting model spec), not both.

Library checks judge every map of a library at once and fail when any map (or more than
``max_fraction`` of them) exceeds the threshold, naming the offending maps:

    [[check]]
    name = "library, SH order 2"
    sweep = "nightly/"        # a sweep folder (or its sweep.sqlite): values from the database
    scene = "occlusion"
    order = 2                 # or model = "zh3", or prediction = "sh:2+hann" (any key)
    occlusion = "ao"          # optional, as for one map
    metric = "rel_rmse"
    threshold = 0.05
    max_fraction = 0.02       # optional: fail only when more than 2 % of the maps exceed

    [[check]]
    name = "folder, SH order 2"
    envmap = "maps/"          # a folder of maps: each is measured (render cache applies)
    order = 2
    metric = "p99_rel"
    threshold = 0.2

A map whose sweep task failed, or that lacks the prediction, counts as offending. With a
baseline (a previous ``--json``), ``baseline_margin`` applies map by map.

Relative paths are resolved against the gate file's directory.
"""

from __future__ import annotations

import dataclasses
import re
from os import PathLike
from pathlib import Path
from typing import Any

from .._parse import parse_resolution
from ..errors import ShrefInputError, UnknownNameError
from ..io import parse_toml, read_text_file
from ..measure.names import METRICS, check_tolerance
from ..models.catalog import canonical_model_spec
from ..reference.result import REFERENCES as _REFERENCES
from ..registry import Registry

__all__ = ["GateCheck", "read_gate_file", "CHECK_KEYS", "REFERENCES"]

#: The references a check may judge against (those of the reference renders).
REFERENCES = Registry("reference", {
    "auto": "what users see, as shref report decides: shadowed when the scene shows "
            "occlusion, else unshadowed (shref.measure.run.Measurement.decision_reference)",
    **{name: text for name, text in _REFERENCES.items()}})

#: key -> (accepted Python types, description)
CHECK_KEYS: dict[str, tuple[tuple[type, ...], str]] = {
    "name": ((str,), "unique label"),
    "scene": ((str,), "built-in scene name or Mitsuba XML path"),
    "envmap": ((str,), "environment map file or builtin:NAME"),
    "order": ((int,), "SH order"),
    "model": ((str,), "lighting model spec (shref.models), instead of an order"),
    "metric": ((str,), "metric name"),
    "reference": ((str,), "auto (default), unshadowed, shadowed or gi"),
    "occlusion": ((str,), "occlusion treatment (shref.occlusion.TREATMENTS) or none"),
    "threshold": ((int, float), "largest accepted value"),
    "window": ((str,), "window name"),
    "coefficients": ((str,), "coefficients file to check instead of shref's projection"),
    "convention": ((str,), "convention of the coefficients file"),
    "baseline_margin": ((int, float), "allowed increase over the baseline"),
    "spp": ((int, str), "reference samples per pixel, or \"auto\" (the default: sampled "
                        "until the check's verdict is certain, shref.measure.sequential)"),
    "resolution": ((str,), "WxH"),
    "sweep": ((str,), "sweep folder or database to read a library's values from"),
    "max_fraction": ((int, float), "largest share of a library's maps allowed to exceed"),
    "prediction": ((str,), "prediction name (sh:2+hann, zh3, sh:2|ao; shref.measure."
                           "catalogue), instead of order/model/window/occlusion"),
}
_REQUIRED = ("metric", "threshold")

@dataclasses.dataclass(frozen=True)
class GateCheck:
    """One declared check, with the gate file line where it starts."""

    name: str
    scene: str
    envmap: str
    order: int | None
    metric: str
    threshold: float
    reference: str = "auto"
    window: str | None = None
    coefficients: str | None = None
    convention: str = "shref"
    baseline_margin: float | None = None
    occlusion: str = "none"
    spp: int = 64
    resolution: tuple[int, int] = (96, 96)
    line: int = 0
    model: str | None = None
    sweep: str | None = None
    max_fraction: float | None = None
    prediction: str | None = None
    #: ``"sweep"`` (values from a sweep database), ``"folder"`` (every map of a folder
    #: measured) or None (one map)
    library: str | None = None
    #: the keys the file sets for this check (its own and [defaults]): a sweep check
    #: selects settings by spp and resolution only when they are given
    given: frozenset = frozenset()

    @property
    def is_library(self) -> bool:
        """Whether the check judges a library (every map of a sweep or folder)."""
        return self.library is not None


def _key_lines(text: str) -> tuple[dict[tuple[int, str], int], list[int], dict[str, int]]:
    """Line numbers of keys per [[check]] block, of each block header, and of [defaults] keys.

    A locator over the raw text, used only to point error messages at lines: parsing
    itself is tomllib's.
    """
    lines: dict[tuple[int, str], int] = {}
    headers: list[int] = []
    defaults: dict[str, int] = {}
    section = None
    for number, raw in enumerate(text.splitlines(), start=1):
        stripped = raw.strip()
        if re.match(r"^\[\[\s*check\s*\]\]", stripped):
            headers.append(number)
            section = "check"
        elif stripped.startswith("["):
            section = "defaults" if re.match(r"^\[\s*defaults\s*\]", stripped) else "other"
        else:
            m = re.match(r"^([A-Za-z0-9_\-]+|\"[^\"]+\")\s*=", stripped)
            if m:
                key = m.group(1).strip('"')
                if section == "check":
                    lines[(len(headers) - 1, key)] = number
                elif section == "defaults":
                    defaults[key] = number
    return lines, headers, defaults


def _parse_resolution(value: str, where: str, path) -> tuple[int, int]:
    try:
        return parse_resolution(value)
    except ShrefInputError as exc:
        raise ShrefInputError(f"{where}: {exc.problem}", path) from None


def read_gate_file(path: str | PathLike) -> list[GateCheck]:
    """Parse and validate a gate file; ``ShrefInputError`` with ``line N`` on any problem.

    Metric names are checked against :data:`shref.measure.names.METRICS`, references
    against :data:`REFERENCES`.
    """
    p, text = read_text_file(path, what="gate file")
    doc = parse_toml(text, p)
    key_lines, headers, default_lines = _key_lines(text)
    unknown_top = set(doc) - {"defaults", "check"}
    if unknown_top:
        raise ShrefInputError(
            f"unknown top-level key(s) {sorted(unknown_top)}; a gate file has [defaults] and "
            "[[check]] tables", p)
    defaults = doc.get("defaults", {})
    if not isinstance(defaults, dict):
        raise ShrefInputError("'defaults' must be a table: [defaults]", p)
    checks = doc.get("check", [])
    if not isinstance(checks, list) or not checks:
        raise ShrefInputError("no checks: add at least one [[check]] table", p)

    def where(index: int | None, key: str | None) -> str:
        if index is None:
            line = default_lines.get(key or "", 0)
            return f"line {line}, [defaults] key {key!r}" if line else "[defaults]"
        line = key_lines.get((index, key), headers[index] if index < len(headers) else 0)
        return f"line {line}, check {index + 1}" + (f" key {key!r}" if key else "")

    for key, value in defaults.items():
        _check_value(key, value, where(None, key), p)
    out: list[GateCheck] = []
    names: set[str] = set()
    for index, raw in enumerate(checks):
        if not isinstance(raw, dict):
            raise ShrefInputError(f"{where(index, None)}: each check must be a table", p)
        for key, value in raw.items():
            _check_value(key, value, where(index, key), p)
        merged = {**defaults, **raw}
        missing = [k for k in _REQUIRED if k not in merged]
        if "envmap" not in merged and "sweep" not in merged:
            missing.insert(0, "envmap")
        if missing:
            raise ShrefInputError(f"{where(index, None)}: missing key(s) {missing}", p)
        _check_library_keys(merged, lambda key, i=index: where(i, key), p)
        try:  # a fraction for every metric but ΔE: 5 % is 0.05, never 5
            check_tolerance(merged["threshold"], merged["metric"], what="threshold", zero=True)
        except ShrefInputError as exc:
            line = where(index if "threshold" in raw else None, "threshold")
            raise ShrefInputError(f"{line}: {exc.problem}", p) from None
        if "prediction" not in merged and ("order" in merged) == ("model" in merged):
            raise ShrefInputError(f"{where(index, None)}: give 'order' (an SH order) or "
                                  "'model' (a lighting model spec), exactly one", p)
        model = merged.get("model")
        if model is not None:
            try:
                model = canonical_model_spec(model)
            except ShrefInputError as exc:
                raise ShrefInputError(f"{where(index, 'model')}: {exc.problem}", p) from None
            if merged.get("window") is not None:
                raise ShrefInputError(f"{where(index, 'window')}: a window applies to SH "
                                      "orders; give it in the model spec (sh?order=2&"
                                      "window=hann)", p)
            if merged.get("convention", "shref") != "shref":
                raise ShrefInputError(f"{where(index, 'convention')}: a model bake is read "
                                      "in shref's model file format; conventions apply to "
                                      "SH coefficients", p)
        what = (f"order {merged['order']}" if "order" in merged
                else model if model is not None else merged["prediction"])
        name = merged.get("name") or (
            f"check {index + 1}: {merged.get('envmap') or merged['sweep']} {what}")
        if name in names:
            raise ShrefInputError(f"{where(index, 'name')}: duplicate check name {name!r}", p)
        names.add(name)

        def resolve(value: str | None, base: Path = p.parent) -> str | None:
            """Paths relative to the gate file; built-in names and specs unchanged."""
            if value is None or value.startswith("builtin:") or "/" not in value and \
                    not value.endswith((".xml", ".json", ".exr", ".hdr", ".pfm")):
                return value
            return str((base / value).resolve()) if not Path(value).is_absolute() else value

        resolution = merged.get("resolution")
        envmap = resolve(merged.get("envmap"))
        sweep = merged.get("sweep")
        if sweep is not None and not Path(sweep).is_absolute():
            sweep = str((p.parent / sweep).resolve())
        if envmap is not None and not envmap.startswith("builtin:") \
                and not Path(envmap).is_absolute() and (p.parent / envmap).is_dir():
            envmap = str((p.parent / envmap).resolve())
        library = "sweep" if sweep is not None else \
            "folder" if envmap is not None and not envmap.startswith("builtin:") \
            and Path(envmap).is_dir() else None
        if library is None and merged.get("max_fraction") is not None:
            raise ShrefInputError(f"{where(index, 'max_fraction')}: only a library check (a "
                                  "sweep, or envmap naming a folder) has a fraction of maps", p)
        if library == "folder" and merged.get("coefficients") is not None:
            raise ShrefInputError(f"{where(index, 'coefficients')}: a folder of maps has no "
                                  "single bake to check; drop coefficients or name one map", p)
        out.append(GateCheck(
            name=name,
            scene=resolve(merged.get("scene", "sphere")),
            envmap=envmap or "",
            order=merged.get("order"),
            model=model,
            metric=merged["metric"],
            threshold=float(merged["threshold"]),
            reference=merged.get("reference", "auto"),
            window=merged.get("window"),
            coefficients=resolve(merged.get("coefficients")),
            convention=merged.get("convention", "shref"),
            baseline_margin=None if merged.get("baseline_margin") is None
            else float(merged["baseline_margin"]),
            occlusion=merged.get("occlusion", "none"),
            spp=merged.get("spp", "auto"),
            resolution=(96, 96) if resolution is None
            else _parse_resolution(resolution, where(index, "resolution"), p),
            line=headers[index] if index < len(headers) else 0,
            sweep=sweep,
            max_fraction=None if merged.get("max_fraction") is None
            else float(merged["max_fraction"]),
            prediction=merged.get("prediction"),
            library=library,
            given=frozenset(merged),
        ))
    return out


def _check_library_keys(merged: dict, where, path) -> None:
    """The keys of library checks: ``sweep`` xor ``envmap``, sweep-only selectors,
    ``max_fraction`` in [0, 1] and only on a library."""
    if "sweep" in merged and "envmap" in merged:
        raise ShrefInputError(f"{where('sweep')}: give either envmap or sweep, not both", path)
    if "sweep" in merged and merged.get("coefficients") is not None:
        raise ShrefInputError(f"{where('coefficients')}: a sweep check reads shref's own "
                              "predictions from the database; drop coefficients", path)
    if "prediction" in merged:  # one name for every prediction (shref.measure.catalogue)
        from ..measure.catalogue import parse_prediction

        try:
            name = parse_prediction(merged["prediction"])
        except ShrefInputError as exc:
            raise ShrefInputError(f"{where('prediction')}: {exc.problem}", path) from None
        if name.kind == "bake":
            raise ShrefInputError(f"{where('prediction')}: a bake is checked with "
                                  "coefficients = FILE (and its convention)", path)
        if merged.get("coefficients") is not None:
            raise ShrefInputError(f"{where('prediction')}: coefficients = FILE judges that "
                                  "file; give order or model for it, not prediction", path)
    if "prediction" in merged and any(k in merged for k in ("order", "model", "window",
                                                            "occlusion")):
        raise ShrefInputError(f"{where('prediction')}: give either prediction or "
                              "order/model/window/occlusion (the key names them), not both", path)
    fraction = merged.get("max_fraction")
    if fraction is not None and not 0 <= fraction <= 1:
        raise ShrefInputError(f"{where('max_fraction')}: must be in [0, 1], got {fraction!r}",
                              path)


def _check_value(key: str, value: Any, where: str, path) -> None:
    if key not in CHECK_KEYS:
        raise ShrefInputError(
            f"{where}: unknown key; allowed keys are {', '.join(CHECK_KEYS)}", path)
    types, what = CHECK_KEYS[key]
    if isinstance(value, bool) or not isinstance(value, types):
        kind = " or ".join(t.__name__ for t in types)
        raise ShrefInputError(f"{where}: must be {kind} ({what}), got {value!r}", path)
    if key == "spp" and isinstance(value, str):
        if value != "auto":
            raise ShrefInputError(f"{where}: must be a whole number or \"auto\", got "
                                  f"{value!r}", path)
    elif key in ("order", "spp") and value < (0 if key == "order" else 1):
        raise ShrefInputError(f"{where}: must be >= {0 if key == 'order' else 1}", path)
    if key in ("threshold", "baseline_margin") and not value >= 0:
        raise ShrefInputError(f"{where}: must be a non-negative number, got {value!r}", path)
    try:
        if key == "reference":
            REFERENCES.validate(value)
        if key == "metric":
            METRICS.validate(value)
        if key == "occlusion" and value != "none":
            from ..occlusion import TREATMENTS

            TREATMENTS.validate(value)
    except UnknownNameError as exc:
        raise ShrefInputError(f"{where}: {exc.problem}", path) from None
