"""The identity of a sweep's maps: the files a map spec reads and their content hash.

Which maps a list of files, folders and specs names is :func:`shref.envmap.expand_maps`
(one rule for every command).

:func:`map_content_hash` is the SHA-256 of what a map *is*: the bytes of its file (of its
six face files, in px nx py ny pz nz order, for a cube-face set), or for a built-in map
its spec and the shref version that computes it. A sweep identifies a task by this hash
(with the map's path and the settings), so an edited map file is measured again and an
unchanged one never is. Hashing happens on the worker that measures the map: the client
never needs to read the maps.

:func:`map_stat` is what a map's files look like without reading them: per file its
resolved path, size and ``st_mtime_ns``. A sweep records it with each task, so that a
resumed sweep recognises an unchanged map on the client from ``stat`` alone (the make
and rsync rule: same path, size and mtime means same content) and hashes only the maps
whose stat changed; the content hash stays the identity (a map touched but not edited is
still the same map, recognised by its hash).
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from collections.abc import Iterable
from pathlib import Path

from .._version import __version__
from ..envmap.load import BUILTIN_PREFIX
from ..envmap.read_cube import FACE_NAMINGS
from ..errors import ShrefInputError

__all__ = ["map_content_hash", "map_files", "map_stat", "display_names"]

_BLOCK = 1 << 20


def map_files(spec: str) -> list[Path]:
    """The files a map spec reads (none for a built-in map), in face order for cube faces."""
    if spec.startswith(BUILTIN_PREFIX):
        return []
    if "{face}" in spec:
        for naming in FACE_NAMINGS.values():
            paths = [Path(spec.replace("{face}", w)) for w in naming]
            if all(p.is_file() for p in paths):
                return paths
        raise ShrefInputError("cube-face pattern matches no complete set of six files", spec)
    return [Path(spec)]


def _file_sha256(path: Path) -> str:
    """SHA-256 of a regular file; anything else (a FIFO, a device: reading it could block
    or never end) is refused, and the file is opened non-blocking so that one swapped in
    after the check cannot block either."""
    h = hashlib.sha256()
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with open(fd, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ShrefInputError("is not a regular file (a FIFO, device or socket); a "
                                      "map is an image file", path)
            for block in iter(lambda: fh.read(_BLOCK), b""):
                h.update(block)
    except OSError as exc:
        raise ShrefInputError(f"cannot read the map ({exc.strerror})", path) from None
    return h.hexdigest()


def map_stat(spec: str) -> str | None:
    """``[[resolved path, size, mtime_ns], ...]`` of a map's files as compact JSON, in face
    order (module docstring); None for a built-in map (its hash costs no reading) or when
    a file cannot be stat'ed (then only its hash can tell)."""
    if spec.startswith(BUILTIN_PREFIX):
        return None
    try:
        out = []
        for path in map_files(spec):
            st = os.stat(path)
            out.append([os.path.realpath(path), st.st_size, st.st_mtime_ns])
    except (OSError, ShrefInputError):
        return None
    return json.dumps(out, separators=(",", ":"))


def map_content_hash(spec: str) -> str:
    """SHA-256 (hex) of a map's content (module docstring).

    A single file's hash is the SHA-256 of its bytes (what ``sha256sum`` prints); a
    cube-face set's is the SHA-256 of its six files' hex digests, in face order, joined
    by newlines; a built-in map's is that of ``"<spec>\\0shref <version>"``.

    Raises
    ------
    ShrefInputError
        A file that cannot be read.
    """
    if spec.startswith(BUILTIN_PREFIX):
        return hashlib.sha256(f"{spec}\0shref {__version__}".encode()).hexdigest()
    files = map_files(spec)
    if len(files) == 1:
        return _file_sha256(files[0])
    return hashlib.sha256("\n".join(_file_sha256(f) for f in files).encode()).hexdigest()


def display_names(specs: Iterable[str]) -> dict[str, str]:
    """spec -> a short name for tables: the path below the maps' common folder."""
    specs = list(dict.fromkeys(specs))
    files = [s for s in specs if not s.startswith(BUILTIN_PREFIX)]
    try:
        root = os.path.commonpath([os.path.dirname(s) for s in files]) if files else ""
    except ValueError:  # mixed absolute and relative paths
        root = ""
    out = {}
    for s in specs:
        if s.startswith(BUILTIN_PREFIX) or not root:
            out[s] = s
        else:
            out[s] = os.path.relpath(s, root)
    return out
