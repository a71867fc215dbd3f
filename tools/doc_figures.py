"""The generated blocks of the documents: block name -> text, from committed files only.

Used by ``tools/fill_docs.py``. Sources, relative to the repository root:

* ``reports/bench/bench.json``: the committed ``shref bench`` run (schema
  ``shref-bench/1``, docs/performance.md);
* ``reports/sphere-sunsky/metrics.json``: the committed default report (``make example``;
  format ``shref.metrics/1``; read whether or not it has the ``settings`` block and the
  recommendation's ``status``/``judged_by``, which later versions added);
* ``tests/hardening/corpus/``: the regression inputs (counted);
* ``shref/limits.py``: the resource limits (its ``LIMITS`` literal, read without
  importing shref);
* ``reports/bench-estimators/bench.json``: the committed ``shref bench --case
  reference_estimators`` run (docs/reference.md);
* ``reports/bench-sweep/bench.json``: the committed ``shref bench --case
  sweep_throughput`` run, ``reports/sweep-task-cost/task_cost*.json`` and
  ``reports/sweep-client-cost/client_cost.json`` (``benchmarks/sweep_task_cost.py``,
  ``benchmarks/sweep_client_cost.py``): the figures and the projection of
  ``docs/scaling.md``.

Every block says which run or file it comes from. Standard library only.
"""

from __future__ import annotations

import ast
import json
import re
from collections.abc import Callable
from pathlib import Path

__all__ = ["BLOCKS", "Sources", "SourceError"]

BENCH_JSON = "reports/bench/bench.json"
REPORT_DIR = "reports/sphere-sunsky"
CORPUS = "tests/hardening/corpus"
LIMITS_PY = "shref/limits.py"
SWEEP_BENCH_JSON = "reports/bench-sweep/bench.json"
TASK_COST_DIR = "reports/sweep-task-cost"
CLIENT_COST_JSON = "reports/sweep-client-cost/client_cost.json"
ESTIMATORS_BENCH_JSON = "reports/bench-estimators/bench.json"


class SourceError(Exception):
    """A source file is missing, unreadable or not what a block needs."""


class Sources:
    """The committed files under ``root``, each read once, on first use."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self._cache: dict[str, object] = {}

    def _json(self, rel: str, key: str, prefix: str) -> dict:
        if rel not in self._cache:
            path = self.root / rel
            try:
                doc = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise SourceError(f"{rel}: cannot read it ({exc})") from None
            if not isinstance(doc, dict) or not str(doc.get(key, "")).startswith(prefix):
                raise SourceError(f"{rel}: not a {prefix}* document (its {key!r} field)")
            self._cache[rel] = doc
        return self._cache[rel]

    @property
    def bench(self) -> dict:
        """``reports/bench/bench.json``."""
        return self._json(BENCH_JSON, "schema", "shref-bench/1")

    @property
    def report(self) -> dict:
        """``reports/sphere-sunsky/metrics.json``."""
        return self._json(f"{REPORT_DIR}/metrics.json", "format", "shref.metrics/")

    @property
    def sweep_bench(self) -> dict:
        """``reports/bench-sweep/bench.json``."""
        return self._json(SWEEP_BENCH_JSON, "schema", "shref-bench/1")

    @property
    def estimators_bench(self) -> dict:
        """``reports/bench-estimators/bench.json``."""
        return self._json(ESTIMATORS_BENCH_JSON, "schema", "shref-bench/1")

    def task_cost(self, scene: str = "sphere") -> dict:
        """``reports/sweep-task-cost/task_cost[_SCENE].json``."""
        name = "task_cost" if scene == "sphere" else f"task_cost_{scene}"
        return self._json(f"{TASK_COST_DIR}/{name}.json", "script",
                          "benchmarks/sweep_task_cost.py")

    @property
    def client_cost(self) -> dict:
        """``reports/sweep-client-cost/client_cost.json``."""
        return self._json(CLIENT_COST_JSON, "script", "benchmarks/sweep_client_cost.py")

    def file_bytes(self, rel: str) -> int:
        """Size of a committed file."""
        try:
            return (self.root / rel).stat().st_size
        except OSError as exc:
            raise SourceError(f"{rel}: {exc}") from None

    def corpus_inputs(self) -> list[str]:
        """The regression inputs, by the rule ``tests/hardening/test_fuzz.py`` replays them."""
        folder = self.root / CORPUS
        if not folder.is_dir():
            raise SourceError(f"{CORPUS}: no such folder")
        return sorted(p.name for p in folder.iterdir() if "--" in p.name
                      and not p.name.endswith(".md"))

    def limits(self) -> dict[str, tuple[str, int, str]]:
        """``LIMITS`` of ``shref/limits.py``: name -> (variable, default, what it counts)."""
        try:
            tree = ast.parse((self.root / LIMITS_PY).read_text(encoding="utf-8"))
        except (OSError, SyntaxError) as exc:
            raise SourceError(f"{LIMITS_PY}: {exc}") from None
        for node in tree.body:  # module level: LIMITS[: ...] = Registry("limit", {...})
            targets = ([node.target] if isinstance(node, ast.AnnAssign)
                       else node.targets if isinstance(node, ast.Assign) else [])
            if not any(isinstance(t, ast.Name) and t.id == "LIMITS" for t in targets):
                continue
            call = node.value
            if isinstance(call, ast.Call) and len(call.args) == 2:
                try:
                    return _literal(call.args[1])
                except ValueError as exc:
                    raise SourceError(f"{LIMITS_PY}: LIMITS: {exc}") from None
        raise SourceError(f"{LIMITS_PY}: no LIMITS = Registry(kind, {{...}}) found")


def _literal(node: ast.AST):
    """A literal of constants, tuples, dicts and integer ``+ * **`` (``2**28``, ``64 * 2**20``)."""
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.Tuple):
        return tuple(_literal(e) for e in node.elts)
    if isinstance(node, ast.Dict):
        return {_literal(k): _literal(v) for k, v in zip(node.keys, node.values, strict=True)}
    if isinstance(node, ast.BinOp):
        ops = {ast.Add: int.__add__, ast.Mult: int.__mul__, ast.Pow: int.__pow__}
        a, b = _literal(node.left), _literal(node.right)
        if type(node.op) in ops and isinstance(a, int) and isinstance(b, int):
            return ops[type(node.op)](a, b)
    raise ValueError(f"not a plain literal: {ast.dump(node)[:80]}")


# ------------------------------------------------------------------------- formatting


def _ms(x: float) -> str:
    """A time in ms for prose and short tables: no decimal from 100, one from 1, else two."""
    return f"{x:.0f}" if x >= 100 else f"{x:.1f}" if x >= 1 else f"{x:.2f}"


def _t(t: dict) -> str:
    """A timing as ``median [min–max]``, 2 decimals (as bench.md)."""
    return f"{t['median']:.2f} [{t['min']:.2f}–{t['max']:.2f}]"


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _span(values: list[float], fmt: Callable[[float], str]) -> str:
    """``a–b`` of the smallest and largest formatted value, or one value if they agree."""
    lo, hi = fmt(min(values)), fmt(max(values))
    return lo if lo == hi else f"{lo}–{hi}"


_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def _count(n: int) -> str:
    """``10⁶`` for powers of ten, else the number with thin grouping."""
    k = len(str(n)) - 1
    return f"10{str(k).translate(_SUPERSCRIPT)}" if n == 10**k and k >= 3 else f"{n:,}"


def _utc(stamp: str) -> str:
    """``2026-12-13T07:43:27Z`` -> ``2026-12-13 07:43 UTC``."""
    m = re.match(r"(\d{4}-\d\d-\d\d)T(\d\d:\d\d)", stamp)
    return f"{m[1]} {m[2]} UTC" if m else stamp


def _and(items: list) -> str:
    """``a``, ``a and b``, ``a, b and c``."""
    words = [str(i) for i in items]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


def _orders_of(rows: list[dict]) -> str:
    orders = [r["order"] for r in rows]
    return f"order{'s' if len(orders) > 1 else ''} {_and(orders)}"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


# ------------------------------------------------------------------------- bench


def _case(src: Sources, name: str) -> dict | None:
    """The case of the committed run if it ran (status ok), else None."""
    case = src.bench["cases"].get(name)
    if case is None or case.get("status") != "ok":
        return None
    if "parameters" not in case:
        raise SourceError(f"{BENCH_JSON}: case {name} has no 'parameters' (a run older than "
                          "the bench package): re-run `make bench`")
    return case


def _not_run(src: Sources, name: str) -> str:
    case = src.bench["cases"].get(name)
    if case is None:
        return f"`{name}`: not in this run"
    return f"`{name}`: {case['status']} ({case.get('reason', 'no reason given')})"


def _run_line(src: Sources, *, versions: bool) -> str:
    b = src.bench
    m = b["machine"]
    v = m["versions"]
    parts = [f"{m['cpu_model']}", f"{m['cpu_count']} cores", f"{m['threads']} threads",
             f"`{m['variant']}`"]
    if versions:
        parts += [f"drjit {v['drjit']}", f"ducc0 {v['ducc0']}", f"numpy {v['numpy']}"]
    quick = " (--quick: sizes shrunk, numbers not meaningful)" if b["settings"]["quick"] else ""
    return (f"{_utc(b['started_utc'])}{quick}, {', '.join(parts)}; load average "
            f"{m['load_average'][0]:.2f} at start, {m['load_average_end'][0]:.2f} at end")


def _map(p: dict) -> str:
    return f"{p['width']}×{p['height']}"


def _latlong_short(case: dict) -> str:
    rows = []
    for r in case["rows"]:
        ducc = r.get("ducc0_analysis_2d_ms")
        rows.append([str(r["order"]), _ms(r["shref_ms"]["median"]),
                     _ms(ducc["median"]) if ducc else "–",
                     f"{r['ratio_shref_over_ducc0']:.2f}" if ducc else "–",
                     _ms(r["numpy_floor_ms"]["median"]), f"{r['ratio_shref_over_floor']:.2f}"])
    return _table(["order", "shref", "ducc0 `analysis_2d` ×3 channels", "shref / ducc0",
                   "numpy sum of the map (memory floor)", "shref / floor"], rows)


def _latlong_full(case: dict) -> str:
    rows = []
    for r in case["rows"]:
        ducc = r.get("ducc0_analysis_2d_ms")
        rows.append([str(r["order"]), _t(r["shref_ms"]), _t(r["row_sums_kernel_ms"]),
                     f"{_t(ducc)} ({r['ducc0_dtype']})" if ducc else "–",
                     f"{r['ratio_shref_over_ducc0']:.2f}" if ducc else "–",
                     _t(r["numpy_floor_ms"]), f"{r['ratio_shref_over_floor']:.2f}",
                     _ms(r["numpy_reference_ms"]),
                     f"{r['max_rel_diff_vs_numpy_reference']:.1e}"])
    return _table(["order", "shref `project_latlong`", "row-sum kernel",
                   "ducc0 `analysis_2d` ×3", "shref / ducc0", "numpy sum (floor)",
                   "shref / floor", "numpy reference", "max rel. diff"], rows)


def _recompiles(rows: list[dict]) -> str:
    again = [str(r["order"]) for r in rows if r["new_map_recompiled"]]
    if not again:
        return "a new map never recompiled"
    return f"a new map recompiled at order {', '.join(again)}"


def _jit_sentence(src: Sources) -> str:
    case = _case(src, "jit_first_call")
    if case is None:
        return _not_run(src, "jit_first_call") + "."
    rows = case["rows"]
    return (f"First call including LLVM compilation: "
            f"{_span([r['first_call_cold_disk_ms'] for r in rows], _ms)} ms with a cold Dr.Jit "
            f"kernel cache, {_span([r['first_call_warm_disk_ms'] for r in rows], _ms)} ms warm "
            f"({_orders_of(rows)}); {_recompiles(rows)}.")


def _memory_parts(case: dict) -> tuple[list[dict], dict]:
    *orders, peak = case["rows"]
    return orders, peak


def _memory_sentence(src: Sources) -> str:
    case = _case(src, "memory_large")
    if case is None:
        return _not_run(src, "memory_large") + "."
    orders, peak = _memory_parts(case)
    first = orders[0]
    return (f"A {_map(case['parameters'])} map projects in "
            f"{first['second_call_ms'] / 1e3:.2f} s (order {first['order']}, second call) at "
            f"{peak['map_gib']:.2f} GiB peak RSS.")


def _speedups(src: Sources, name: str) -> str | None:
    case = _case(src, name)
    if case is None:
        return None
    return _span([r["speedup"] for r in case["rows"]], lambda x: f"{x:.0f}") + "×"


def _others_sentence(src: Sources) -> str:
    parts, faster = [], []
    cube, mc = _speedups(src, "cubemap"), _speedups(src, "montecarlo")
    if cube:
        faster.append(f"cube maps (6×{_case(src, 'cubemap')['parameters']['face_size']}²) "
                      f"are {cube}")
    if mc:
        samples = [r["samples"] for r in _case(src, "montecarlo")["rows"]]
        faster.append(f"Monte Carlo ({_span(samples, _count)} samples) {mc}")
    if faster:
        text = " and ".join(faster)
        parts.append(f"{text[0].upper()}{text[1:]} faster than numpy implementations of the "
                     "same estimators.")
    parts += [_not_run(src, n) + "." for n in ("cubemap", "montecarlo") if not _case(src, n)]
    ref = _case(src, "reference_render")
    if ref is None:
        parts.append(_not_run(src, "reference_render") + ".")
    else:
        rows = ref["rows"]
        parts.append(
            f"The reference integrator costs "
            f"{_span([r['reference_ns_per_sample'] for r in rows], lambda x: f'{x:.0f}')} ns "
            f"per sample against "
            f"{_span([r['direct_ns_per_sample'] for r in rows], lambda x: f'{x:.0f}')} for "
            f"Mitsuba's `direct` (efficiency "
            f"{_span([r['efficiency_reference_over_direct'] for r in rows], lambda x: f'{x:.2f}')}"
            f"× at {_span([r['spp'] for r in rows], str)} spp).")
    return " ".join(parts)


def bench_readme(src: Sources) -> str:
    """README's Performance figures: the lat-long table and one paragraph for the rest."""
    case = _case(src, "latlong_exact")
    head = (f"From the committed run, [reports/bench/](reports/bench/), of "
            f"{_run_line(src, versions=False)}; every case and how it is timed: "
            "[docs/performance.md](docs/performance.md). shref, ducc0 and numpy are timed "
            "interleaved in the same process: on a shared machine read the ratios rather "
            "than the absolute times.")
    if case is None:
        table = _not_run(src, "latlong_exact") + "."
    else:
        table = (f"Exact projection of a {_map(case['parameters'])} RGB float32 lat-long map "
                 f"(median ms):\n\n{_latlong_short(case)}")
    rest = " ".join([_jit_sentence(src), _memory_sentence(src), _others_sentence(src)])
    return f"{head}\n\n{table}\n\n{rest}"


def _targets(src: Sources) -> str:
    lines = []
    for name, case in src.bench["cases"].items():
        if case.get("status") != "ok":
            continue
        for t in case.get("targets", []):
            value = t["value"]
            shown = ("yes" if value else "no") if isinstance(value, bool) else f"{value:.2f}"
            lines.append(f"- `{name}`: {t['target']}: {shown} — "
                         f"{'met' if t['met'] else 'NOT met'}")
    return "\n".join(lines) if lines else "No case of this run states a target."


def _jit_table(case: dict) -> str:
    rows = [[str(r["order"]), _ms(r["theta_table_ms"]), _ms(r["first_call_cold_disk_ms"]),
             _ms(r["llvm_compile_ms_cold"]), _ms(r["first_call_warm_disk_ms"]),
             _t(r["warm_ms"]), "yes" if r["new_map_recompiled"] else "no"]
            for r in case["rows"]]
    return _table(["order", "θ-weight table", "first call, cold disk cache",
                   "of which LLVM compile", "first call, warm disk cache", "warm",
                   "new map recompiles"], rows)


def _memory_full(src: Sources) -> str:
    case = _case(src, "memory_large")
    if case is None:
        return _not_run(src, "memory_large") + "."
    orders, peak = _memory_parts(case)
    calls = ", ".join(f"order {r['order']} {_ms(r['second_call_ms'])} ms" for r in orders)
    return (f"{_map(case['parameters'])} RGB float32 map ({orders[0]['map_gib']:.2f} GiB): "
            f"peak RSS {peak['map_gib']:.2f} GiB; {calls} (second call); numpy sum floor at "
            f"this size {_ms(orders[0]['numpy_floor_ms']['median'])} ms.")


def _bullets(src: Sources) -> str:
    out = []
    cube = _case(src, "cubemap")
    if cube is None:
        out.append(f"- {_not_run(src, 'cubemap')}")
    else:
        n = cube["parameters"]["face_size"]
        out.append(f"- Cube map 6×{n}²: " + "; ".join(
            f"order {r['order']}: Dr.Jit {_ms(r['drjit_ms']['median'])} ms vs numpy "
            f"{_ms(r['numpy_ms']['median'])} ms ({r['speedup']:.0f}×)" for r in cube["rows"]))
    mc = _case(src, "montecarlo")
    if mc is None:
        out.append(f"- {_not_run(src, 'montecarlo')}")
    else:
        out.append(f"- Monte Carlo (order {mc['parameters']['order']}, "
                   f"{_map(mc['parameters'])} map): " + "; ".join(
                       f"{_count(r['samples'])} samples: Dr.Jit {_ms(r['drjit_ms']['median'])} "
                       f"ms vs numpy {_ms(r['numpy_ms']['median'])} ms ({r['speedup']:.0f}×)"
                       for r in mc["rows"]))
    ref = _case(src, "reference_render")
    if ref is None:
        out.append(f"- {_not_run(src, 'reference_render')}")
    else:
        p = ref["parameters"]
        out.append(f"- Reference render ({p['scene']} {_map(p)}): " + "; ".join(
            f"{r['spp']} spp: {r['reference_ns_per_sample']:.0f} ns/sample vs direct "
            f"{r['direct_ns_per_sample']:.0f}, noise ×"
            f"{r['reference_noise_rms'] / r['direct_noise_rms']:.2f} of direct's, efficiency "
            f"×{r['efficiency_reference_over_direct']:.2f}" for r in ref["rows"]))
    cuda = _case(src, "cuda")
    if cuda is None:
        out.append(f"- {_not_run(src, 'cuda')}")
    else:
        out.append(f"- CUDA (`cuda_ad_rgb`), {_map(cuda['parameters'])}:\n\n"
                   + _latlong_full(cuda))
    return "\n".join(out)


def bench_full(src: Sources) -> str:
    """docs/performance.md: every case of the committed run, as tables and bullets."""
    lat, jit = _case(src, "latlong_exact"), _case(src, "jit_first_call")
    parts = [f"Committed run: {_run_line(src, versions=True)} (shared machine: absolute "
             "times are inflated, ratios are what to read). The full tables are in "
             "`reports/bench/bench.md`."]
    if lat is None:
        parts.append(_not_run(src, "latlong_exact") + ".")
    else:
        parts.append(f"Exact projection of a {_map(lat['parameters'])} RGB float32 lat-long "
                     f"map (ms, median [min–max]):\n\n{_latlong_full(lat)}")
    parts.append("Targets, as the run reports them (benchmarks never assert):\n\n"
                 + _targets(src))
    if jit is None:
        parts.append(_not_run(src, "jit_first_call") + ".")
    else:
        parts.append(f"First call (fresh process, {_map(jit['parameters'])} map; ms):\n\n"
                     + _jit_table(jit))
    parts += [_memory_full(src), _bullets(src)]
    return "\n\n".join(parts)


def bench_memory(src: Sources) -> str:
    """docs/hardening.md: the committed benchmark's large-map figure, beside the old runs."""
    case = _case(src, "memory_large")
    if case is None:
        return f"The committed benchmark has no large-map figure: {_not_run(src, 'memory_large')}."
    orders, peak = _memory_parts(case)
    return (f"The committed benchmark (`reports/bench/`, run of "
            f"{_utc(src.bench['started_utc'])}, case `memory_large`) projects a "
            f"{_map(case['parameters'])} float32 map in a fresh process at "
            f"{peak['map_gib']:.2f} GiB peak RSS ({_orders_of(orders)}).")


# ------------------------------------------------------------------------- default report

#: names (old and new) of the recommendation's metric when it is the noise-corrected
#: relative RMSE, judged by its upper confidence bound (shref.measure.names.JUDGED_BY)
_JUDGED = frozenset({"rel_rmse", "rel_rmse_upper", "noise_corrected_relative_rmse_upper_bound"})


def _status(doc: dict) -> str | None:
    """The recommendation's status; derived for documents from before it was stored.

    The derivation is shref.measure.recommend's rule for the noise-corrected RMSE: not met
    if every order's lower confidence bound is above the tolerance, else (no order
    certified) more samples are needed. For other metrics it is not derived (None).
    """
    rec = doc["recommendation"]
    if "status" in rec:
        return rec["status"]
    if rec["order"] is not None:
        return "met"
    if rec["metric"] not in _JUDGED:
        return None
    lows = [doc["per_order"][str(o)][rec["reference"]]["noise_corrected"]
            ["relative_rmse_lower_bound"] for o in doc["orders"]]
    return "not_met" if all(lo > rec["tolerance"] for lo in lows) else "needs_more_samples"


def _corrected(nc: dict) -> str:
    if nc["below_noise_floor"]:
        return f"< {_pct(nc['relative_rmse_upper_bound'])} (below noise)"
    lo, hi = 100 * nc["relative_rmse_lower_bound"], 100 * nc["relative_rmse_upper_bound"]
    return f"{_pct(nc['relative_rmse'])} [{lo:.3g}, {hi:.3g}]"


def _seeds(doc: dict) -> int:
    """How many independent renders the reference averages (one list of seeds each)."""
    return len(doc["render_metadata"]["seeds"])


def _report_source(doc: dict) -> str:
    return (f"[{REPORT_DIR}/]({REPORT_DIR}/), created {_utc(doc['created'])}, shref "
            f"{doc['shref_version']}, `{doc['render_metadata']['variant']}`")


def _orders(doc: dict) -> str:
    o = doc["orders"]
    return f"{o[0]}–{o[-1]}" if o == list(range(o[0], o[-1] + 1)) else ", ".join(map(str, o))


def _sky(doc: dict) -> str:
    env = doc["envmap"]
    p = env.get("parameters") or {}
    if {"year", "month", "day", "hour", "minute", "latitude", "longitude"} <= set(p):
        tz = p.get("timezone", 0)
        lat, lon = p["latitude"], p["longitude"]
        return (f"`{env['name']}` sky of {p['year']}-{p['month']:02d}-{p['day']:02d} "
                f"{int(p['hour']):02d}:{int(p['minute']):02d} (UTC{tz:+g}) at "
                f"{abs(lat):.2f}° {'N' if lat >= 0 else 'S'}, "
                f"{abs(lon):.2f}° {'E' if lon >= 0 else 'W'}")
    return f"`{env.get('source', env['name'])}`"


def _verdict(doc: dict) -> str:
    rec = doc["recommendation"]
    ref = rec["reference"]
    top = doc["orders"][-1]
    status = _status(doc)
    judged = rec.get("judged_by", rec["metric"])
    tol = _pct(rec["tolerance"])

    def value(order: int) -> str:
        entry = doc["per_order"][str(order)][ref]
        if judged in _JUDGED:
            return f"noise-corrected relative RMSE {_corrected(entry['noise_corrected'])}"
        return f"`{judged}`"

    if status == "met":
        return (f"order {rec['order']} is the smallest within {tol}, judged by `{judged}` "
                f"({value(rec['order'])})")
    if status == "not_met":
        return (f"no order in {_orders(doc)} is within {tol}: the error is provably above it "
                f"at every order (order {top}: {value(top)})")
    if status == "needs_more_samples":
        return (f"none certified: {tol} lies within the reference's noise (order {top}: "
                f"{value(top)}); render with more spp")
    return f"no order in {_orders(doc)} is within {tol} (judged by `{judged}`)"


def report_findings(src: Sources) -> str:
    """docs/report.md: the default report's per-order errors, recommendation, noise floor."""
    doc = src.report
    rec = doc["recommendation"]
    ref = rec["reference"]
    floor = doc["noise_floor"][ref]
    rows = []
    for order in doc["orders"]:
        e = doc["per_order"][str(order)][ref]
        rows.append([str(order), _corrected(e["noise_corrected"]),
                     _pct(e["plain"]["relative_rmse"]),
                     _pct(e["plain"]["max_abs_error_over_peak"])])
    w, h = doc["resolution"]
    return (
        f"What the committed default report says ({_report_source(doc)}): {_sky(doc)} on the "
        f"`{doc['scene']['name']}` scene, {w}×{h}, {_seeds(doc)} × {doc['spp']} spp; "
        f"relative RMSE against the {ref} reference, noise-corrected with its confidence "
        "interval:\n\n"
        + _table(["order", "noise-corrected rel. RMSE [lower, upper]", "plain rel. RMSE",
                  "max \\|err\\| / peak"], rows)
        + f"\n\nRecommendation (tolerance {_pct(rec['tolerance'])}): {_verdict(doc)}. "
        f"Noise floor of the reference: {_pct(floor['relative_rmse_single'])} relative RMSE "
        f"for one render, {_pct(floor['relative_rmse_mean'])} for the mean of the two; the "
        f"noise-corrected estimate resolves errors down to about "
        f"{_pct(floor['corrected_resolution'])} ({floor['covered_pixels']} covered pixels).")


def _render_time(doc: dict) -> str:
    """The render stage's wall time, saying so when the render came from the cache.

    A cache hit returns the stored render, whose metadata keep the seconds it took when
    it was rendered; a wall time below those means the run did not render.
    """
    t = doc["timing"]
    stored = doc["render_metadata"].get("render_seconds")
    if stored is not None and t["render_s"] < stored:
        return (f"{t['render_s']:.1f} s (read from the render cache; it took "
                f"{stored:.1f} s when it was stored)")
    return f"{t['render_s']:.1f} s"


def report_cost(src: Sources) -> str:
    """docs/report.md: what the default run cost, stage by stage."""
    doc = src.report
    t = doc["timing"]
    w, h = doc["resolution"]
    html = src.file_bytes(f"{REPORT_DIR}/index.html") / 1e6
    return (
        f"The committed default report ({_report_source(doc)}; `make example`, the run `make demo` "
        f"makes in `out/`: {_sky(doc)} on "
        f"the `{doc['scene']['name']}` scene, orders {_orders(doc)}, {w}×{h}, "
        f"{_seeds(doc)} × {doc['spp']} spp), one run:\n\n"
        + _table(["wall", "project", "render", "metrics", "write",
                  "`index.html`"],
                 [[f"{t['total_s']:.1f} s", f"{t['project_s']:.2f} s",
                   _render_time(doc), f"{t['metrics_s']:.1f} s",
                   f"{t['write_s']:.1f} s", f"{html:.1f} MB"]]))


def report_readme(src: Sources) -> str:
    """README: the default run's cost and verdict in two sentences."""
    doc = src.report
    t = doc["timing"]
    w, h = doc["resolution"]
    return (f"The committed default report ({_report_source(doc)}) took {t['total_s']:.1f} s, "
            f"{_render_time(doc)} of it rendering ({_seeds(doc)} × {doc['spp']} spp at "
            f"{w}×{h}); its verdict: {_verdict(doc)}.{_answer(doc)} Per-order figures: "
            "[docs/report.md](docs/report.md).")


def _answer(doc: dict) -> str:
    """' Its answer (shref.measure.decision): ≤ 1 %: none; ≤ 2 %: SH order 6, 147 floats;
    ...' from the answer block, or '' for a report without one."""
    a = doc.get("answer")
    if not a:
        return ""
    rows = []
    for r in a["rows"]:
        c = r["choice"]
        what = ("none" if r["status"] == "not_met" else "undecided") if c is None else (
            f"{c['label']}, {c['floats']} floats" + (f" + {c['vertex_floats']} per vertex"
                                                     if c["vertex_floats"] else ""))
        rows.append(f"≤ {100 * r['tolerance']:.3g} %: {what}")
    return (f" Its answer, the cheapest prediction within each tolerance against the "
            f"{a['reference']} reference: " + "; ".join(rows) + ".")


# ------------------------------------------------------------------------- hardening


def hardening_corpus(src: Sources) -> str:
    """README and docs/hardening.md: how many regression inputs are committed."""
    n = len(src.corpus_inputs())
    return (f"{n} regression inputs are kept in `{CORPUS}/` (counted in the committed "
            "folder); `test_corpus_refused_cleanly` replays each of them in every test run.")


def _default(name: str, value: int) -> str:
    k = value.bit_length() - 1
    power = f"2^{k}" if value == 1 << k else f"{value:,}"
    if name.endswith("bytes") and value % 2**20 == 0:
        return f"{power} ({value // 2**20} MiB)"
    return power


def limits_table(src: Sources) -> str:
    """docs/hardening.md: the resource limits, from ``LIMITS`` in shref/limits.py."""
    rows = [[f"`{name}`", f"`{var}`", _default(name, default), what]
            for name, (var, default, what) in src.limits().items()]
    return (f"From `LIMITS` in `{LIMITS_PY}`:\n\n"
            + _table(["limit", "environment variable", "default", "counts"], rows))


# ------------------------------------------------------------------------- sweeps

#: the projection of docs/scaling.md: maps, scenes, worker counts, an example node, a price
PROJECTION_MAPS = 10_000
PROJECTION_SCENES = ("sphere", "occlusion", "torus")
NODE_CORES, NODE_GIB = 16, 64
PROJECTION_NODES = (4, 16, 64)
#: an assumed price of one core-hour (USD), stated beside every cost it gives
CORE_HOUR_USD = 0.05
#: GPU render speed over one CPU core: not measured here (no GPU), scenarios only
GPU_SPEEDUPS = (10, 30)


def _sweep_case(src: Sources) -> dict:
    case = src.sweep_bench["cases"].get("sweep_throughput")
    if case is None or case.get("status") != "ok":
        raise SourceError(f"{SWEEP_BENCH_JSON}: case sweep_throughput did not run")
    return case


def _sweep_rows(src: Sources) -> dict[str, dict]:
    return {r["mode"]: r for r in _sweep_case(src)["rows"]}


def _cost_rows(src: Sources, scene: str = "sphere") -> dict[str, dict]:
    return {r["map"]: r for r in src.task_cost(scene)["rows"] if "skipped" not in r}


def _cpu(row: dict) -> float:
    """Core-seconds of a task: its CPU time where recorded, else its wall time (1 thread)."""
    return row.get("cpu_s") or row["task_s"]


def _duration(seconds: float) -> str:
    if seconds >= 2 * 3600:
        return f"{seconds / 3600:.1f} h"
    if seconds >= 120:
        return f"{seconds / 60:.0f} min"
    return f"{seconds:.0f} s"


def _run_line_of(b: dict) -> str:
    """When and where a committed single-case bench run ran."""
    m = b["machine"]
    return (f"{_utc(b['started_utc'])}, {m['cpu_model']}, {m['cpu_count']} cores, "
            f"`{m['variant']}`; load average {m['load_average'][0]:.2f} at start, "
            f"{m['load_average_end'][0]:.2f} at end")


def _sweep_run_line(src: Sources) -> str:
    b = src.sweep_bench
    m = b["machine"]
    return (f"{_utc(b['started_utc'])}, {m['cpu_model']}, {m['cpu_count']} cores, "
            f"`{m['variant']}`; load average {m['load_average'][0]:.2f} at start, "
            f"{m['load_average_end'][0]:.2f} at end")


def sweep_throughput(src: Sources) -> str:
    """docs/scaling.md: the committed sweep_throughput run."""
    case = _sweep_case(src)
    p = case["parameters"]
    rows = _sweep_rows(src)
    body = []
    for mode, r in rows.items():
        body.append([f"`{mode}`", str(r["drjit_threads"]), str(r["workers"]),
                     f"{r['command_wall_s']:.0f} s", f"{r['tasks_per_minute']:.2f}",
                     f"{r['task_s_mean']:.1f} s ({r['task_s_sphere']:.1f} / "
                     f"{r['task_s_occlusion']:.1f})",
                     f"{r['cpu_s_per_task']:.1f} s", f"{r['cores_used']:.2f}",
                     f"{r['cores_busy_with_other_work']:.2f}",
                     f"{r['dispatch_gap_ms']:.1f} ms", f"{100 * r['overhead_fraction']:.2f} %",
                     f"{r['peak_rss_mib'] / 1024:.2f} GiB"])
    local = rows["local"]
    ratios = _and([f"{r['throughput_ratio_command']:.2f}× against `{mode}`"
                   for mode, r in rows.items() if mode != "local"])
    targets = "; ".join(f"{t['target']}: {'met' if t['met'] else 'not met'}"
                        + (f" ({t['value']:.3g})" if isinstance(t["value"], float) else "")
                        for t in case["targets"])
    return (
        f"Committed run `reports/bench-sweep/` ({_sweep_run_line(src)}): "
        f"{len(p['maps'])} maps × {len(p['scenes'])} scenes "
        f"({', '.join(p['scenes'])}) = {local['tasks']} tasks at the default settings, each "
        "mode one `shref sweep` process with an empty render cache:\n\n"
        + _table(["mode", "Dr.Jit threads", "workers", "wall", "tasks / min",
                  "task time (sphere / occlusion)", "CPU per task", "cores used",
                  "cores others used", "gap between tasks", "overhead per task",
                  "peak memory"], body)
        + f"\n\n`local`'s throughput: {ratios}. Targets: {targets}. "
        f"{case['notes'][-1][0].upper()}{case['notes'][-1][1:]}.")


def _projection(src: Sources) -> tuple[list[dict], float, dict]:
    """Per map size: core-seconds of a map's 3 tasks, memory; and the concurrency factor.

    Memory per worker is the sphere's peak at that size plus the most any scene adds to
    it at 1K (the occlusion pass's buffers, which depend on the render, not the map)."""
    sphere = _cost_rows(src)
    base = {scene: _cpu(_cost_rows(src, scene)["1024x512"]) for scene in PROJECTION_SCENES}
    scene_mib = max(_cost_rows(src, scene)["1024x512"]["peak_rss_mib"]
                    for scene in PROJECTION_SCENES) - sphere["1024x512"]["peak_rss_mib"]
    rows = _sweep_rows(src)
    kappa = rows["local"]["cpu_s_per_task"] / rows.get(
        "serial_1_thread", rows["serial"])["cpu_s_per_task"]
    out = []
    for size, r in sphere.items():
        extra = _cpu(r) - base["sphere"]  # what the larger map adds, per task
        core_s = sum(base.values()) + len(PROJECTION_SCENES) * extra
        out.append({"size": size, "core_s": core_s,
                    "peak_gib": (r["peak_rss_mib"] + scene_mib) / 1024,
                    "task_s": r["task_s"], "render_s": r["render_s"]})
    return out, kappa, base


def sweep_task_cost(src: Sources) -> str:
    """docs/scaling.md: one task by map size, and the three scenes at 1K."""
    doc = src.task_cost()
    body = [[r["map"], f"{r['file_mib']:.0f} MiB", f"{r['hash_s']:.2f} s",
             f"{r['project_s']:.2f} s", f"{r['render_s']:.1f} s", f"{r['metrics_s']:.2f} s",
             f"{r['task_s']:.1f} s", f"{_cpu(r):.1f} s", f"{r['peak_rss_mib'] / 1024:.2f} GiB"]
            for r in _cost_rows(src).values()]
    _, _, base = _projection(src)
    scenes = _and([f"{scene} {seconds:.1f} s" for scene, seconds in base.items()])
    return (f"Committed run `reports/sweep-task-cost/` ({_utc(doc['started_utc'])}, "
            f"`benchmarks/sweep_task_cost.py`: {doc['settings']}, Dr.Jit 1 thread, a fresh "
            "process per task, synthetic float32 OpenEXR maps):\n\n"
            + _table(["map", "file", "hash", "read + project", "render (scene load + 2 "
                      "seeds)", "metrics", "task", "CPU", "peak memory"], body)
            + f"\n\nOne core's CPU per task at 1K by scene: {scenes}.")


def sweep_client(src: Sources) -> str:
    """docs/scaling.md: what the client and the database cost per task."""
    c = src.client_cost
    local = _sweep_rows(src)["local"]
    feed = local["task_s_mean"] / (c["client_ms_per_task"] / 1e3)
    return (f"The client commits a task (its {c['rows_per_task']} rows, its floors and the "
            f"run's counts, one fsync'ed transaction) in {c['client_ms_per_task']:.1f} ms "
            f"on average (median {c['record_ms_median']:.1f} ms, 95th percentile "
            f"{c['record_ms_p95']:.1f} ms; `benchmarks/sweep_client_cost.py`, "
            f"{c['tasks']:,} tasks, {_utc(c['started_utc'])}); a database holds "
            f"{c['database_kib_per_task']:.0f} KiB per task at the default orders; a resumed "
            f"run reads what is done for {c['tasks']:,} tasks in "
            f"{1e3 * c['known_s_for_all_tasks']:.0f} ms, and the summary of {c['tasks']:,} "
            f"tasks takes {c['summary_s_for_all_tasks']:.1f} s. At the mean task time of the "
            f"`local` run ({local['task_s_mean']:.1f} s) one client keeps up with about "
            f"{feed:,.0f} workers.")


def sweep_projection(src: Sources) -> str:
    """docs/scaling.md: 10,000 maps × 3 scenes, from the measured figures."""
    sizes, kappa, _ = _projection(src)
    local = _sweep_rows(src)["local"]
    c = src.client_cost
    tasks = PROJECTION_MAPS * len(PROJECTION_SCENES)
    body = []
    for z in sizes:
        core_h = PROJECTION_MAPS * z["core_s"] * kappa / 3600
        per_node = min(NODE_CORES, int(0.95 * NODE_GIB / z["peak_gib"]))
        walls = [_duration(core_h * 3600 / (n * per_node) + z["task_s"]
                           + local["startup_and_teardown_s"]) for n in PROJECTION_NODES]
        paid = core_h * NODE_CORES / per_node
        body.append([z["size"], f"{z['core_s']:.0f} s", f"{core_h:,.0f}",
                     f"{z['peak_gib']:.1f} GiB", str(per_node), *walls,
                     f"{paid:,.0f} (${paid * CORE_HOUR_USD:,.0f})"])
    storage = (f"{tasks * c['database_kib_per_task'] / 2**20:.1f} GiB of database and "
               f"{tasks * local['render_cache_mib_per_task'] / 2**10:,.0f} GiB of render "
               "cache (none with `--no-cache`)")
    return (
        f"{PROJECTION_MAPS:,} maps × {len(PROJECTION_SCENES)} scenes "
        f"({', '.join(PROJECTION_SCENES)}) = {tasks:,} tasks at the default settings, "
        f"CPU workers (one core each, `llvm_ad_rgb`), nodes of {NODE_CORES} cores and "
        f"{NODE_GIB} GiB (an example size), {kappa:.2f}× the one-process CPU per task "
        "(the measured cost of running tasks side by side, `local` against "
        "`serial_1_thread` above):\n\n"
        + _table(["map size", "core-s per map (3 scenes)", "core-hours",
                  "memory per worker", "workers per node",
                  *[f"wall, {n} nodes" for n in PROJECTION_NODES],
                  f"core-hours paid (at ${CORE_HOUR_USD:.2f})"], body)
        + f"\n\nStorage for the {tasks:,} tasks: {storage}.")


def _compared(src: Sources) -> tuple[int, int]:
    """(rows compared, rows different) between the serial and local databases."""
    case = _sweep_case(src)
    for note in case["notes"]:
        m = re.match(r"metrics: (\d+) rows .*?, (\d+) differ", note)
        if m:
            return int(m[1]), int(m[2])
    raise SourceError(f"{SWEEP_BENCH_JSON}: sweep_throughput has no 'metrics:' note")


def sweep_readme(src: Sources) -> str:
    """README.md: the sweep throughput in one sentence."""
    rows = _sweep_rows(src)
    local = rows["local"]
    against = _and([f"{r['throughput_ratio_command']:.2f}× the throughput of one process "
                    f"on {r['drjit_threads']} Dr.Jit thread{'s' if r['drjit_threads'] > 1 else ''}"
                    for mode, r in rows.items() if mode != "local"])
    compared, different = _compared(src)
    return (f"Library sweeps (`shref sweep`; committed run [reports/bench-sweep/]"
            f"(reports/bench-sweep/), {_sweep_run_line(src)}): over the 1k maps of "
            f"`../shared/data` on two scenes, `--scheduler local` reaches {against}, with "
            f"{100 * local['overhead_fraction']:.2f} % scheduler overhead per task; "
            f"{different} of {compared} rows of metrics differ between the ways. Costs per "
            "task by map size and the plan for 10,000 maps: [docs/scaling.md]"
            "(docs/scaling.md).")


def sweep_gpu(src: Sources) -> str:
    """docs/scaling.md: GPU scenarios on the measured split of a task."""
    sizes, _, _ = _projection(src)
    body = []
    for z in sizes:
        cpu_part = z["task_s"] - z["render_s"]
        row = [z["size"], f"{z['render_s']:.1f} s", f"{cpu_part:.1f} s"]
        for s in GPU_SPEEDUPS:
            gpu = z["render_s"] / s
            row += [f"{cpu_part + gpu:.1f} s", f"{cpu_part / gpu:.0f}"]
        body.append(row)
    header = ["map size", "render on one core", "rest of the task (CPU)"]
    for s in GPU_SPEEDUPS:
        header += [f"task at S = {s}", f"cores to keep a GPU busy at S = {s}"]
    return _table(header, body)


#: block name (the marker's NAME) -> generator
def _x(v: float) -> str:
    """A ratio as ``1234x``, ``12.3x`` or ``1.23x``."""
    return f"{v:.0f}x" if v >= 100 else f"{v:.1f}x" if v >= 10 else f"{v:.2f}x"


def reference_estimators(src: Sources) -> str:
    """docs/reference.md: cv against plain per scene and map, from the committed run."""
    doc = src.estimators_bench
    case = doc.get("cases", {}).get("reference_estimators") or {}
    if case.get("status") != "ok":
        raise SourceError(f"{ESTIMATORS_BENCH_JSON}: case reference_estimators did not run")
    p = case["parameters"]
    rows = [[r["scene"], r["map"], r["reference"], _x(r["variance_ratio"]),
             _x(r["time_ratio"]), f"**{_x(r['gain_variance_x_time'])}**",
             f"{r['plain_relative_noise_per_pixel']:.3g}",
             f"{r['cv_relative_noise_per_pixel']:.3g}"] for r in case["rows"]]
    table = _table(["scene", "map", "reference judged", "variance plain / cv",
                    "time cv / plain", "gain (variance x time)", "pixel noise plain",
                    "pixel noise cv"], rows)
    gains = {r["scene"]: [] for r in case["rows"]}
    for r in case["rows"]:
        gains[r["scene"]].append(r["gain_variance_x_time"])
    spans = "; ".join(f"{scene} {_span(g, _x)}" for scene, g in gains.items())
    return (f"Committed run `reports/bench-estimators/` ({_run_line_of(doc)}; "
            f"{p['width']}x{p['height']}, {p['spp']} spp per render, same seeds for both "
            f"estimators): the same noise in this many times less render time: {spans}. "
            f"Pixel noise: the standard deviation of one pixel's mean relative to the image "
            f"mean at this spp (0 is a noise-free reference).\n\n{table}")


BLOCKS: dict[str, Callable[[Sources], str]] = {
    "bench-readme": bench_readme,
    "bench-full": bench_full,
    "bench-memory": bench_memory,
    "report-readme": report_readme,
    "report-cost": report_cost,
    "report-findings": report_findings,
    "hardening-corpus": hardening_corpus,
    "limits-table": limits_table,
    "sweep-throughput": sweep_throughput,
    "sweep-task-cost": sweep_task_cost,
    "sweep-client": sweep_client,
    "sweep-projection": sweep_projection,
    "sweep-gpu": sweep_gpu,
    "sweep-readme": sweep_readme,
    "reference-estimators": reference_estimators,
}
