"""Cheap header checks run before an image is handed to a native decoder.

Mitsuba's ``Bitmap`` and the OpenEXR library allocate the whole image from the header's
dimensions before reading a pixel, and Mitsuba's PFM reader divides by the height (a PFM
header with height 0 kills the process with SIGFPE; see ``tests/hardening/corpus``). So
shref parses the header itself (a few hundred bytes, pure Python), refuses zero, negative
or absurd dimensions with :func:`shref.limits.check_texels`, and for PFM (uncompressed)
also refuses a file shorter than its header promises.

References
----------
.. [1] OpenEXR file layout, https://openexr.com/en/latest/OpenEXRFileLayout.html
.. [2] G. Ward, "Real Pixels" (Graphics Gems II, 1991) and the Radiance file formats
       manual: the ``#?RADIANCE`` header, a blank line, then ``-Y H +X W``.
.. [3] PFM, http://www.pauldebevec.com/Research/HDR/PFM/
"""

from __future__ import annotations

import re
import struct
from pathlib import Path

from .. import limits
from ..errors import ShrefInputError

__all__ = ["ImageHeader", "check_header", "EXR_MAGIC"]

EXR_MAGIC = b"\x76\x2f\x31\x01"

#: Bytes read to parse a Radiance or PFM header: far more than any real one needs.
HEADER_BYTES = 1 << 16
#: Bytes read to parse OpenEXR headers (attributes such as previews and ICC profiles can be
#: large; a header beyond this is refused as malformed).
EXR_HEADER_BYTES = 1 << 24

_PFM = re.compile(rb"^(P[Ff])\s+(\S+)\s+(\S+)\s+(\S+)\s")
_RADIANCE_RES = re.compile(rb"^([-+])([XY])\s+(\d+)\s+([-+])([XY])\s+(\d+)\s*$")


class ImageHeader:
    """What a header promises: ``width``, ``height`` and ``layers`` (EXR parts x channel groups)."""

    def __init__(self, width: int, height: int, layers: int = 1):
        self.width, self.height, self.layers = width, height, layers


def _pfm(head: bytes, size: int, path: Path) -> ImageHeader:
    m = _PFM.match(head)
    if m is None:
        raise ShrefInputError("malformed PFM header (expected 'PF', width, height, scale)", path)
    try:
        w, h = int(m[2]), int(m[3])
        scale = float(m[4])
    except ValueError:
        raise ShrefInputError(
            f"malformed PFM header: width {m[2]!r}, height {m[3]!r}, scale {m[4]!r}", path
        ) from None
    limits.check_texels(w, h, path=path, what="the PFM image")
    if not scale or scale != scale or abs(scale) == float("inf"):
        raise ShrefInputError(
            f"PFM scale must be a finite non-zero number, got {m[4].decode(errors='replace')!r}",
            path,
        )
    need = w * h * (3 if m[1] == b"PF" else 1) * 4
    if size - m.end() < need:
        raise ShrefInputError(
            f"truncated PFM: a {w} x {h} image needs {need:,} bytes of pixels, "
            f"the file has {max(size - m.end(), 0):,}",
            path,
        )
    return ImageHeader(w, h)


def _radiance(head: bytes, path: Path) -> ImageHeader:
    lines = head.split(b"\n")
    try:
        blank = next(i for i, line in enumerate(lines) if not line.strip(b"\r"))
        res = lines[blank + 1].strip(b"\r")
    except (StopIteration, IndexError):
        raise ShrefInputError(
            f"malformed Radiance header: no blank line and resolution string in the first "
            f"{HEADER_BYTES} bytes",
            path,
        ) from None
    m = _RADIANCE_RES.match(res)
    if m is None or m[2] == m[5]:
        raise ShrefInputError(
            f"malformed Radiance resolution string {res[:40]!r} (expected e.g. '-Y 512 +X 1024')",
            path,
        )
    first, second = int(m[3]), int(m[6])
    w, h = (second, first) if m[2] == b"Y" else (first, second)
    limits.check_texels(w, h, path=path, what="the Radiance image")
    return ImageHeader(w, h)


def _cstring(buf: bytes, pos: int, path: Path, what: str) -> tuple[bytes, int]:
    end = buf.find(b"\0", pos, pos + 256)
    if end < 0:
        raise ShrefInputError(f"malformed OpenEXR header: {what} is not a short NUL-ended name",
                              path)
    return buf[pos:end], end + 1


def _exr_attributes(buf: bytes, pos: int, path: Path) -> tuple[dict, int]:
    attrs: dict[bytes, tuple[bytes, bytes]] = {}
    while True:
        if pos >= len(buf):
            raise ShrefInputError("truncated OpenEXR header", path)
        if buf[pos] == 0:
            return attrs, pos + 1
        name, pos = _cstring(buf, pos, path, "an attribute name")
        typ, pos = _cstring(buf, pos, path, f"the type of attribute {name!r}")
        if pos + 4 > len(buf):
            raise ShrefInputError("truncated OpenEXR header", path)
        (n,) = struct.unpack_from("<i", buf, pos)
        pos += 4
        if n < 0 or pos + n > len(buf):
            raise ShrefInputError(
                f"malformed OpenEXR header: attribute {name.decode(errors='replace')!r} has "
                f"size {n}",
                path,
            )
        attrs[name] = (typ, buf[pos:pos + n])
        pos += n


def _exr_channels(chlist: bytes) -> int:
    count, pos = 0, 0
    while pos < len(chlist) and chlist[pos] != 0:
        end = chlist.find(b"\0", pos)
        if end < 0:
            break
        pos = end + 1 + 16
        count += 1
    return count


def _exr(buf: bytes, path: Path) -> ImageHeader:
    if len(buf) < 8:
        raise ShrefInputError("truncated OpenEXR header", path)
    (version,) = struct.unpack_from("<I", buf, 4)
    if version & 0x800:
        raise ShrefInputError("deep OpenEXR images are not environment maps; shref reads "
                              "flat scanline or tiled images", path)
    multipart = bool(version & 0x1000)
    pos, parts = 8, []
    while True:
        attrs, pos = _exr_attributes(buf, pos, path)
        parts.append(attrs)
        if not multipart or (pos < len(buf) and buf[pos] == 0):
            break
    width = height = 0
    layers = 0
    for attrs in parts:
        typ, value = attrs.get(b"dataWindow", (b"", b""))
        if typ != b"box2i" or len(value) != 16:
            raise ShrefInputError("OpenEXR header has no valid dataWindow (box2i)", path)
        if attrs.get(b"type", (b"", b""))[1].startswith(b"deep"):
            raise ShrefInputError("deep OpenEXR parts are not environment maps", path)
        xmin, ymin, xmax, ymax = struct.unpack("<4i", value)
        w, h = xmax - xmin + 1, ymax - ymin + 1
        channels = _exr_channels(attrs.get(b"channels", (b"", b""))[1])
        layers += max(1, -(-channels // 3))
        width, height = max(width, w), max(height, h)
        limits.check_texels(w, h, path=path, what="the OpenEXR data window")
    limits.check_texels(width, height, layers=layers, path=path,
                        what="the OpenEXR image (all parts and channels)")
    return ImageHeader(width, height, layers)


def check_header(path: Path, magic: bytes, size: int) -> ImageHeader | None:
    """Parse and check the header of ``path`` (format from ``magic``) before decoding.

    Returns the promised dimensions, or None for a format this module does not parse.

    Raises
    ------
    ShrefInputError
        Malformed header, zero/negative dimensions, more texels than ``SHREF_MAX_TEXELS``,
        or (PFM) fewer pixel bytes than the header promises.
    """
    exr = magic.startswith(EXR_MAGIC)
    with open(path, "rb") as fh:
        head = fh.read(EXR_HEADER_BYTES if exr else HEADER_BYTES)
    if exr:
        return _exr(head, path)
    if magic.startswith((b"#?RADIANCE", b"#?RGBE")):
        return _radiance(head, path)
    if magic[:2] in (b"PF", b"Pf"):
        return _pfm(head, size, path)
    return None
