"""Content-addressed cache of reference renders.

Key: SHA-256 of a canonical JSON of everything a render depends on: the scene file's
bytes and those of every file it references (meshes), the lat-long map Mitsuba renders
(node data, shape and frame), spp, resolution, seed, the SH basis order of the basis
moments, the Mitsuba variant, the shref version (which pins the integrator) and the
channel-layout version; the GI reference (:mod:`~shref.reference.gi`) is an entry of its
own whose key adds its maximum depth and albedo. No SH
coefficients: a render stores basis moments, from which the SH image of any coefficients
is computed (:meth:`~shref.reference.render.ReferenceRender.sh_image`), so one entry
serves every coefficient set up to its basis order.

Location: ``$SHREF_CACHE_DIR`` if set, else ``~/.cache/shref/renders``. Each entry is a
directory ``<key>/`` holding a saved :class:`~shref.reference.render.ReferenceRender`
plus ``checksum.json`` (SHA-256 of each file), written atomically as a whole. Before reuse
the checksums are verified; an entry that fails (truncated, edited, unreadable) is
reported on stderr, ignored and replaced by the fresh render.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import sys
from os import PathLike
from pathlib import Path

import numpy as np

from .._atomic import atomic_directory
from .._version import __version__
from ..envmap.rendered import RenderedMap
from ..errors import ShrefInputError
from .result import ReferenceRender
from .scenes import referenced_files

__all__ = ["RenderCache", "render_key", "default_cache_dir", "envmap_hash"]

_CHECKSUM = "checksum.json"


def default_cache_dir() -> Path:
    """``$SHREF_CACHE_DIR`` or ``~/.cache/shref/renders``."""
    env = os.environ.get("SHREF_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "shref" / "renders"


def _file_hash(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def envmap_hash(envmap) -> str:
    """SHA-256 of the lat-long map Mitsuba renders for ``envmap`` (data, shape, frame)."""
    latlong = RenderedMap.of(envmap).latlong
    h = hashlib.sha256()
    h.update(repr(latlong.data.shape).encode())
    h.update(np.ascontiguousarray(latlong.data, dtype=np.float32).tobytes())
    h.update(np.asarray(latlong.to_world, dtype=np.float64).tobytes())
    return h.hexdigest()


#: Version of the integrators' channel layout: bumped when a render gains channels (2: the
#: ambient-occlusion channels), so no entry of an older layout is mistaken for a new one.
CHANNELS_VERSION = 2


def render_key(scene_path: str | PathLike, envmap, *, basis_order, spp, resolution, seed,
               variant, extra: dict | None = None, estimator: dict | None = None) -> str:
    """The cache key (hex SHA-256) of a render; see the module docstring.

    ``extra`` holds what else a kind of render depends on (the GI reference: its
    integrator, maximum depth and albedo); None for the reference render itself.
    ``estimator`` is the direct render's estimator (name and control order).
    """
    scene_path = Path(scene_path)
    files = {}
    for ref in referenced_files(scene_path):
        try:
            files[ref.name + ":" + str(len(files))] = _file_hash(ref)
        except OSError:
            files[str(ref)] = "missing"
    doc = {
        "scene": _file_hash(scene_path), "scene_files": files,
        "envmap": envmap_hash(envmap), "spp": int(spp),
        "resolution": None if resolution is None else [int(v) for v in resolution],
        "seed": int(seed), "basis_order": int(basis_order),
        "variant": variant, "shref_version": __version__,
        "channels_version": CHANNELS_VERSION,
    }
    if extra is not None:
        doc["extra"] = extra
    if estimator is not None:
        doc["estimator"] = estimator
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


class RenderCache:
    """Renders stored by key under ``root`` (default :func:`default_cache_dir`)."""

    def __init__(self, root: str | PathLike | None = None):
        self.root = Path(root) if root is not None else default_cache_dir()

    def path(self, key: str) -> Path:
        """Directory of entry ``key``."""
        return self.root / key

    def _verify(self, entry: Path) -> str | None:
        """None if ``entry`` is intact, else what is wrong."""
        try:
            sums = json.loads((entry / _CHECKSUM).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            return f"unreadable {_CHECKSUM} ({exc})"
        if not isinstance(sums, dict) or not sums:
            return f"malformed {_CHECKSUM}"
        for name, digest in sums.items():
            try:
                if _file_hash(entry / name) != digest:
                    return f"checksum mismatch for {name}"
            except OSError as exc:
                return f"cannot read {name} ({exc.strerror})"
        return None

    def get(self, key: str, *, loader=ReferenceRender.load):
        """The cached render of ``key`` (read by ``loader``, default a
        :class:`ReferenceRender`), or None (missing or corrupt)."""
        entry = self.path(key)
        if not entry.is_dir():
            return None
        problem = self._verify(entry)
        if problem is None:
            try:
                render = loader(entry)
            except ShrefInputError as exc:
                problem = str(exc)
        if problem is not None:
            print(f"shref: ignoring corrupt cache entry {entry}: {problem}", file=sys.stderr)
            shutil.rmtree(entry, ignore_errors=True)
            return None
        render.metadata = {**render.metadata, "cache": {"hit": True, "key": key}}
        return render

    def put(self, key: str, render) -> Path:
        """Store ``render`` under ``key`` atomically (an existing entry is replaced)."""
        entry = self.path(key)
        with atomic_directory(entry) as staging:
            render.save(staging / "render")
            sums = {}
            for f in sorted((staging / "render").iterdir()):
                os.replace(f, staging / f.name)
                sums[f.name] = _file_hash(staging / f.name)
            (staging / "render").rmdir()
            (staging / _CHECKSUM).write_text(json.dumps(sums, indent=1) + "\n",
                                             encoding="utf-8")
        return entry
