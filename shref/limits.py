"""Resource limits: refuse inputs that would exhaust memory, with a clear error instead.

A hostile or mistaken input (an image header claiming 100000 x 100000 texels, a request
for 10^12 Monte Carlo samples) would otherwise end in an out-of-memory kill or a native
``std::bad_alloc`` deep inside a decoder. shref checks the sizes first, as soon as they are
known (image headers are parsed before decoding, see :mod:`shref.envmap.headers`), and
raises :class:`~shref.errors.ShrefInputError` naming the file, the size and the limit.

Each limit has a default and an environment override, read at every check (so a test or a
CI job can change it without restarting):

=====================  ============================  ===========================================
limit                  environment variable          default
=====================  ============================  ===========================================
map texels             ``SHREF_MAX_TEXELS``          2**28 (e.g. 16384 x 16384; 3 GiB as RGB
                                                     float32, the decoder needs about twice)
Monte Carlo samples    ``SHREF_MAX_SAMPLES``         2**31 (the Monte Carlo kernel streams
                                                     its samples; 2**31 is its index limit)
render pixels          ``SHREF_MAX_RENDER_PIXELS``   2**26 (e.g. 8192 x 8192)
render samples/pixel   ``SHREF_MAX_SPP``             2**16
JSON input bytes       ``SHREF_MAX_JSON_BYTES``      64 MiB (an order-128 coefficients file is
                                                     about 1 MB)
estimated peak memory  ``SHREF_MAX_MEMORY``          8 GiB, in bytes (every command estimates
                                                     its peak before any work: :mod:`shref._cost`)
=====================  ============================  ===========================================

Values are positive integers; ``2**28``-style powers and ``_`` separators are accepted.
"""

from __future__ import annotations

import os
import re
from os import PathLike

from .errors import ShrefInputError
from .registry import Registry

__all__ = [
    "LIMITS",
    "limit",
    "check_texels",
    "check_samples",
    "check_render_pixels",
    "check_spp",
    "check_json_bytes",
    "check_render_values",
]

#: limit name -> (environment variable, default, what it counts)
LIMITS: Registry[tuple[str, int, str]] = Registry("limit", {
    "texels": ("SHREF_MAX_TEXELS", 2**28, "environment-map texels"),
    "samples": ("SHREF_MAX_SAMPLES", 2**31, "Monte Carlo samples"),
    "render_pixels": ("SHREF_MAX_RENDER_PIXELS", 2**26, "render pixels"),
    "spp": ("SHREF_MAX_SPP", 2**16, "render samples per pixel"),
    "render_values": ("SHREF_MAX_RENDER_VALUES", 2**28,
                      "render film values (pixels x channels, incl. (L+1)^2 SH basis moments)"),
    "json_bytes": ("SHREF_MAX_JSON_BYTES", 64 * 2**20, "bytes of JSON input"),
    "memory_bytes": ("SHREF_MAX_MEMORY", 8 * 2**30,
                     "bytes of a command's estimated peak memory (shref._cost, before any work)"),
})

_POWER = re.compile(r"^\s*(\d+)\s*\*\*\s*(\d+)\s*$")


def limit(name: str) -> int:
    """The current value of limit ``name`` (a key of :data:`LIMITS`): env override or default."""
    var, default, _ = LIMITS[name]
    text = os.environ.get(var)
    if text is None or not text.strip():
        return default
    power = _POWER.match(text)
    try:
        value = int(power[1]) ** int(power[2]) if power else int(text.replace("_", ""))
    except ValueError:
        value = 0
    if value < 1:
        raise ShrefInputError(
            f"environment variable {var}={text!r} must be a positive integer (e.g. 2**28)"
        )
    return value


def _refuse(name: str, what: str, count: int, path) -> None:
    var, _, counts = LIMITS[name]
    cap = limit(name)
    if count > cap:
        raise ShrefInputError(
            f"{what}: {count:,} {counts}, more than shref's limit of {cap:,}; "
            f"raise it with the environment variable {var} if you have the memory",
            path,
        )


def _dimension(value, what: str, path) -> int:
    if isinstance(value, bool) or not isinstance(value, int) and not hasattr(value, "__index__"):
        raise ShrefInputError(f"{what} must be an integer, got {value!r}", path)
    value = int(value)
    if value < 1:
        raise ShrefInputError(f"{what} must be at least 1, got {value}", path)
    return value


def check_texels(width: int, height: int, *, layers: int = 1, path: str | PathLike | None = None,
                 what: str = "the map") -> int:
    """Refuse a ``width`` x ``height`` map (zero, negative or above ``SHREF_MAX_TEXELS``).

    ``layers`` > 1 counts texels of several faces or layers (6 for a cube map, the channel
    groups of a many-channel EXR).
    Returns the texel count.
    """
    w = _dimension(width, f"{what} width", path)
    h = _dimension(height, f"{what} height", path)
    n = w * h * _dimension(layers, f"{what} layer count", path)
    _refuse("texels", f"{what} ({w} x {h}{f' x {layers}' if layers > 1 else ''})", n, path)
    return n


def check_samples(samples: int, *, path: str | PathLike | None = None,
                  what: str = "the request") -> int:
    """Refuse a sample count that is not a positive integer or is above ``SHREF_MAX_SAMPLES``."""
    n = _dimension(samples, f"{what} sample count", path)
    _refuse("samples", what, n, path)
    return n


def check_render_pixels(width: int, height: int, *, path: str | PathLike | None = None,
                        what: str = "the render") -> int:
    """Refuse a render resolution above ``SHREF_MAX_RENDER_PIXELS``; returns the pixel count."""
    w = _dimension(width, f"{what} width", path)
    h = _dimension(height, f"{what} height", path)
    n = w * h
    _refuse("render_pixels", f"{what} ({w} x {h})", n, path)
    return n


def check_spp(spp: int, *, path: str | PathLike | None = None, what: str = "the render") -> int:
    """Refuse a samples-per-pixel count above ``SHREF_MAX_SPP``."""
    n = _dimension(spp, f"{what} samples per pixel", path)
    _refuse("spp", what, n, path)
    return n


def check_render_values(width: int, height: int, channels: int, *,
                        path: str | PathLike | None = None, what: str = "the render") -> int:
    """Refuse a film of ``width`` x ``height`` x ``channels`` float32 values above
    ``SHREF_MAX_RENDER_VALUES`` (default 2^28, 1 GiB per copy): the SH basis moments add
    (L+1)² channels per pixel, so order 100 at 256x256 would need 2.5 GiB per copy."""
    w = _dimension(width, f"{what} width", path)
    h = _dimension(height, f"{what} height", path)
    n = w * h * _dimension(channels, f"{what} channel count", path)
    _refuse("render_values", f"{what} ({w} x {h} pixels x {channels} channels)", n, path)
    return n


def check_json_bytes(size: int, *, path: str | PathLike | None = None) -> int:
    """Refuse a JSON input larger than ``SHREF_MAX_JSON_BYTES`` before reading it."""
    _refuse("json_bytes", "the file", int(size), path)
    return int(size)
