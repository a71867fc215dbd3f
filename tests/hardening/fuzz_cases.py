"""The readers the hardening fuzzers attack, as a registry of cases.

A case is a reader plus a writer of valid seed files. To put a new reader under the fuzzers
(cube maps, light probes, other coefficient formats), :func:`register` a :class:`ReaderCase`
here: the byte-level, header and texel-value fuzzers, the corpus replay and the atheris
script then cover it. ``native=True`` cases go through a native decoder and are run in a
worker subprocess (``fuzz_worker.py``) so that a segfault or a hang is caught and the input
kept; pure-Python readers run in-process.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import shref  # noqa: F401  (libLLVM before drjit)

__all__ = ["ReaderCase", "CASES", "register", "digest", "classify"]


@dataclasses.dataclass(frozen=True)
class ReaderCase:
    """One reader under attack.

    Attributes
    ----------
    name
        Registry key; corpus files are named ``NAME--what.SUFFIX``.
    suffix
        File extension the reader expects.
    write_valid
        ``write_valid(path, values)`` writes a valid file holding the float32 texels
        ``values`` (H, W, 3) (a coefficients case uses them as coefficients).
    read
        ``read(path)`` loads the file and uses the result the way shref does next
        (e.g. projects a map to order 2); returns an array that is digested to compare
        with what was written.
    expect
        For formats that store any float32 exactly (EXR float, PFM, JSON):
        ``expect(values)`` is what a load of ``values`` must give back, or None if the
        load must be refused (non-finite or negative radiance).
    native
        The reader runs native decoding code: fuzz it in a worker subprocess.
    header_mutations
        Optional ``header_mutations(seed: bytes) -> hypothesis strategy of bytes``:
        format-aware edits (dimensions, types, structure).
    shape
        ``shape(n) -> (H, W)`` of the texel arrays written for this layout at size ``n``
        (lat-long: (n, 2n); stacked cube: (6n, n); horizontal cross: (3n, 4n); probe:
        (2n, 2n)).
    texels
        Fuzz the texel values (False where the writer ignores them, e.g. scenes).
    """

    name: str
    suffix: str
    write_valid: Callable[[Path, np.ndarray], None]
    read: Callable[[Path], Any]
    expect: Callable[[np.ndarray], np.ndarray | None] | None = None
    native: bool = True
    header_mutations: Callable[[bytes], Any] | None = None
    shape: Callable[[int], tuple[int, int]] = lambda n: (n, 2 * n)
    texels: bool = True


CASES: dict[str, ReaderCase] = {}


def register(case: ReaderCase) -> ReaderCase:
    """Add ``case`` to :data:`CASES` (the fuzzers parametrize over it)."""
    CASES[case.name] = case
    return case


def digest(array) -> str:
    """Shape and bytes of a float array, hashed: compares what was read with what was written."""
    a = np.ascontiguousarray(array, dtype=np.float64)  # exact for float32 and float64
    return f"{a.shape}:{hashlib.sha256(a.tobytes()).hexdigest()[:16]}"


def classify(read: Callable[[Path], Any], path: Path) -> dict:
    """Run ``read(path)``: ``ok`` (with digest), ``input_error`` (naming the file), or ``bug``."""
    import traceback

    from shref.errors import ShrefInputError

    try:
        result = read(path)
    except ShrefInputError as exc:
        if str(path) not in str(exc):
            return {"outcome": "bug", "detail": f"ShrefInputError not naming the file: {exc}"}
        return {"outcome": "input_error", "detail": str(exc)}
    except BaseException as exc:  # everything else is a bug the fuzzer reports  # noqa: BLE001
        if isinstance(exc, KeyboardInterrupt):
            raise
        return {"outcome": "bug", "detail": "".join(traceback.format_exception(exc))[-3000:]}
    return {"outcome": "ok", "digest": digest(result)}


# -- image cases ------------------------------------------------------------------------

def _read_latlong(path: Path):
    from shref.envmap import load_envmap
    from shref.sh.projection import project

    env = load_envmap(path)
    c = project(env, 2, backend="numpy").coefficients
    if not np.all(np.isfinite(c)):
        raise AssertionError(f"accepted map projects to non-finite coefficients {c[0]}")
    return env.to_latlong().data


def _read_any_layout(path: Path):
    """Auto-detected layout (cube, cross, probe, ...), then an order-2 projection."""
    from shref.envmap import load_envmap
    from shref.sh.projection import project

    c = project(load_envmap(path), 2, backend="numpy").coefficients
    if not np.all(np.isfinite(c)):
        raise AssertionError(f"accepted map projects to non-finite coefficients {c[0]}")
    return c


def _read_probe(path: Path):
    """``layout="probe"`` (a square file is a probe only when told so), then order 2."""
    from shref.envmap import load_envmap
    from shref.sh.projection import project

    c = project(load_envmap(path, layout="probe"), 2, backend="numpy").coefficients
    if not np.all(np.isfinite(c)):
        raise AssertionError(f"accepted map projects to non-finite coefficients {c[0]}")
    return c


def _radiance_expect(values: np.ndarray) -> np.ndarray | None:
    return values if np.isfinite(values).all() and (values >= 0).all() else None


def _write_exr(path: Path, values: np.ndarray) -> None:
    from shref.envmap.imageio import write_exr

    write_exr(path, values)


def _write_exr_tiled(path: Path, values: np.ndarray) -> None:
    """A tiled (4 x 4 tiles), half-float EXR: another decoder path of the library."""
    import OpenEXR

    tiles = OpenEXR.TileDescription()
    tiles.xSize = tiles.ySize = 4
    header = {"compression": OpenEXR.PIZ_COMPRESSION, "type": OpenEXR.tiledimage,
              "tiles": tiles}
    with np.errstate(over="ignore"):  # beyond 65504 becomes inf: the reader must refuse it
        half = values.astype(np.float16)
    OpenEXR.File(header, {"RGB": half}).write(str(path))


def _write_bitmap(path: Path, values: np.ndarray) -> None:
    import mitsuba as mi

    mi.Bitmap(np.ascontiguousarray(values, dtype=np.float32)).write(str(path))


def _write_pfm(path: Path, values: np.ndarray) -> None:
    h, w, _ = values.shape
    body = np.ascontiguousarray(values[::-1], dtype="<f4").tobytes()  # PFM: bottom row first
    path.write_bytes(f"PF\n{w} {h}\n-1.0\n".encode() + body)


def _interesting_ints():
    from hypothesis import strategies as st

    return st.one_of(
        st.sampled_from([0, 1, 2, 3, -1, -2, 7, 8, 16, 255, 256, 65535, 65536, 2**31 - 1,
                         2**31, 2**32 - 1, 2**32 + 16, 2**63, 10**30]),
        st.integers(-(2**31), 2**31 - 1),
        st.integers(0, 40000),
    )


def _pfm_headers(seed: bytes):
    from hypothesis import strategies as st

    body = seed[seed.index(b"-1.0\n") + 5:]
    token = st.one_of(_interesting_ints().map(str),
                      st.sampled_from(["nan", "inf", "-0", "1e9", "0x10", "", "8 8", "+8"]))
    scale = st.sampled_from(["-1.0", "1.0", "0", "nan", "-inf", "1e-45", "-1e38", "x"])
    magic = st.sampled_from(["PF", "Pf", "PF ", "Pf\r"])
    cut = st.integers(0, len(body))
    return st.builds(lambda m, w, h, s, k, sep: f"{m}{sep}{w} {h}{sep}{s}\n".encode() + body[:k],
                     magic, token, token, scale, cut, st.sampled_from(["\n", " ", "\r\n"]))


def _radiance_headers(seed: bytes):
    from hypothesis import strategies as st

    head, _, rest = seed.partition(b"\n\n")
    _, _, body = rest.partition(b"\n")
    axes = st.sampled_from(["-Y", "+Y", "-X", "+X", "Y", "-Z"])
    res = st.builds(lambda a, h, b, w: f"{a} {h} {b} {w}".encode(),
                    axes, _interesting_ints(), axes, _interesting_ints())
    fmt = st.sampled_from([b"FORMAT=32-bit_rle_rgbe", b"FORMAT=32-bit_rle_xyze", b"FORMAT=x",
                           b"EXPOSURE=0", b"EXPOSURE=nan", b""])
    return st.builds(lambda f, r, k: b"#?RADIANCE\n" + f + b"\n\n" + r + b"\n" + body[:k],
                     fmt, res, st.integers(0, len(body)))


def _exr_attribute_offsets(seed: bytes) -> dict[bytes, tuple[int, int]]:
    import struct

    pos, out = 8, {}
    while seed[pos] != 0:
        e = seed.index(b"\0", pos)
        t = seed.index(b"\0", e + 1)
        (size,) = struct.unpack_from("<i", seed, t + 1)
        out[seed[pos:e]] = (t + 5, size)
        pos = t + 5 + size
    out[b"<end>"] = (pos + 1, 0)
    return out


def _exr_headers(seed: bytes):
    import struct

    from hypothesis import strategies as st

    attrs = _exr_attribute_offsets(seed)
    i32 = _interesting_ints().map(lambda v: v % 2**32)

    def box(name):
        off, _ = attrs[name]
        return st.builds(lambda a, b, c, d: (off, struct.pack("<4I", a, b, c, d)),
                         i32, i32, i32, i32)

    def small(name):  # compression, lineOrder, or a channel's pixel type
        off, _ = attrs[name]
        return st.builds(lambda v: (off, bytes([v])), st.integers(0, 255))

    chan_off = attrs[b"channels"][0]
    chan_edits = st.builds(  # first channel: pixel type, sampling
        lambda n, t, xs, ys: (chan_off + n, struct.pack("<I4xII", t, xs, ys)),
        st.just(len(b"B") + 1), st.integers(0, 5), st.sampled_from([0, 1, 2, 3, 2**31]),
        st.sampled_from([0, 1, 2, 2**31]))
    version = st.builds(lambda v: (4, struct.pack("<I", v)),
                        st.sampled_from([2, 2 | 0x200, 2 | 0x400, 2 | 0x800, 2 | 0x1000, 3, 0]))
    end = attrs[b"<end>"][0]
    offsets = st.builds(lambda k, v: (end + 8 * k, struct.pack("<Q", v)),
                        st.integers(0, 0), st.sampled_from([0, 8, 2**40, 2**63, len(seed) - 4]))
    edits = [box(b"dataWindow"), box(b"displayWindow"), small(b"compression"),
             small(b"lineOrder"), chan_edits, version, offsets]
    if b"tiles" in attrs:  # tile size and level mode
        off = attrs[b"tiles"][0]
        edits.append(st.builds(lambda x, y, mode: (off, struct.pack("<IIB", x, y, mode)),
                               i32, i32, st.integers(0, 255)))
    edit = st.one_of(*edits)

    def apply(edits):
        b = bytearray(seed)
        for off, data in edits:
            b[off:off + len(data)] = data
        return bytes(b[: len(seed)])

    return st.lists(edit, min_size=1, max_size=4).map(apply)


register(ReaderCase("exr-latlong", ".exr", _write_exr, _read_latlong, expect=_radiance_expect,
                    header_mutations=_exr_headers))
register(ReaderCase("exr-tiled-latlong", ".exr", _write_exr_tiled, _read_latlong,
                    header_mutations=_exr_headers))
register(ReaderCase("exr-cube-stacked", ".exr", _write_exr, _read_any_layout,
                    header_mutations=_exr_headers, shape=lambda n: (6 * n, n)))
register(ReaderCase("hdr-cross-horizontal", ".hdr", _write_bitmap, _read_any_layout,
                    header_mutations=_radiance_headers, shape=lambda n: (3 * n, 4 * n)))
register(ReaderCase("pfm-probe", ".pfm", _write_pfm, _read_probe,
                    header_mutations=_pfm_headers, shape=lambda n: (2 * n, 2 * n)))
register(ReaderCase("hdr-latlong", ".hdr", _write_bitmap, _read_latlong,
                    header_mutations=_radiance_headers))
register(ReaderCase("pfm-latlong", ".pfm", _write_pfm, _read_latlong, expect=_radiance_expect,
                    header_mutations=_pfm_headers))


# -- coefficients JSON ------------------------------------------------------------------

def _square_rows(values: np.ndarray) -> np.ndarray:
    flat = values.reshape(-1, 3).astype(np.float64)
    return flat[: math.isqrt(len(flat)) ** 2]


def _write_coefficients(path: Path, values: np.ndarray) -> None:
    """The document :meth:`SHCoefficients.save` writes, NaN/Infinity allowed (to attack)."""
    import json

    from shref.sh.coefficients import SHCoefficients

    c = _square_rows(values)
    doc = SHCoefficients(np.zeros_like(c), provenance={"fuzz": "seed"}).to_json_dict()
    doc["coefficients"] = c.tolist()
    path.write_text(json.dumps(doc, indent=1, allow_nan=True))


def _coefficients_expect(values: np.ndarray) -> np.ndarray | None:
    c = _square_rows(values)
    return c if np.isfinite(c).all() else None


def _read_coefficients(path: Path):
    from shref.sh.coefficients import load_coefficients

    sh = load_coefficients(path)
    e = sh.irradiance(np.array([[0.0, 1.0, 0.0], [0.6, 0.0, 0.8]]))
    if e.shape != (2, 3):
        raise AssertionError(f"irradiance shape {e.shape}")
    return sh.coefficients


def _json_structures(seed: bytes):
    """Structure-aware JSON mutations: keys removed or replaced, deep nesting, huge numbers."""
    import json

    from hypothesis import strategies as st

    doc = json.loads(seed)
    leaves = st.one_of(st.none(), st.booleans(), st.integers(), st.floats(),
                       st.text(max_size=8), st.sampled_from([10**400, -(10**400), 2**64]))
    def containers(kids):
        return st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=5), kids,
                                                            max_size=3)

    values = st.recursive(leaves, containers, max_leaves=12)
    keys = st.sampled_from(sorted(doc) + ["convention.world_to_basis", "coefficients.0",
                                          "coefficients.0.0"])

    def put(d, key, value):
        d = json.loads(json.dumps(d))
        target, *rest = key.split(".")
        if not rest:
            d[target] = value
        elif target == "convention":
            d["convention"][rest[0]] = value
        elif len(rest) == 1:
            d["coefficients"][0] = value
        else:
            d["coefficients"][0][0] = value
        return d

    def drop(d, key):
        return {k: v for k, v in d.items() if k != key.split(".")[0]}

    def dump(d):
        return json.dumps(d, allow_nan=True, default=str).encode()

    replaced = st.builds(lambda k, v: dump(put(doc, k, v)), keys, values)
    dropped = st.builds(lambda k: dump(drop(doc, k)), keys)
    depth = st.integers(1, 100_000)
    nested = st.builds(lambda n: b"[" * n + b"1" + b"]" * n, depth)
    nested_in = st.builds(lambda n: dump(put(doc, "provenance", 0)).replace(
        b'"provenance": 0', b'"provenance": ' + b"[" * n + b"]" * n), depth)
    numbers = st.sampled_from([b"1e999", b"-1e999", b"NaN", b"Infinity", b"1" * 5000,
                               b"-" + b"9" * 400, b"1e-400", b"0x10", b"01", b"1.", b".5"])
    number_in = st.builds(lambda t: dump(put(doc, "coefficients.0.0", "@N@")).replace(
        b'"@N@"', t), numbers)
    not_utf8 = st.builds(lambda k, b: seed[:k] + b + seed[k:], st.integers(0, len(seed)),
                         st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x00",
                                          b"\xef\xbb\xbf"]))
    return st.one_of(replaced, dropped, nested, nested_in, number_in, not_utf8)


register(ReaderCase("coefficients-json", ".json", _write_coefficients, _read_coefficients,
                    expect=_coefficients_expect, native=False,
                    header_mutations=_json_structures))


# -- self-test cases: prove the harness sees crashes and hangs ------------------------------

def _read_bitmap_unchecked(path: Path):
    """Mitsuba's decoder without shref's header checks (a zero-height PFM kills it)."""
    import mitsuba as mi

    return np.array(mi.Bitmap(str(path)), dtype=np.float32)


def _read_hang(path: Path):
    import time

    time.sleep(3600)


import fuzz_cases_inputs  # noqa: E402, F401  (gate, scene, convention and import cases)

#: Not fuzzed; used by test_fuzz.py to check that the runner reports crashes and hangs.
SELFTEST_CASES = {
    "selftest-unchecked-bitmap": ReaderCase("selftest-unchecked-bitmap", ".pfm", _write_pfm,
                                            _read_bitmap_unchecked),
    "selftest-hang": ReaderCase("selftest-hang", ".bin", _write_pfm, _read_hang),
}
