"""``RenderedMap``: an environment map together with the lat-long map Mitsuba renders for it.

Ground truth and projection must see the same function. Mitsuba renders
``envmap.to_latlong()`` (a file's own nodes; a cube map, probe or formula resampled), so
everything that compares SH with a reference render takes a :class:`RenderedMap` and
projects ``rendered.latlong`` while rendering ``rendered.to_mitsuba()``: one object, one
function, on both sides (:func:`shref.sh.project` accepts it directly).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib

import numpy as np

from .base import EnvMap
from .latlong import LatLongEnvMap

__all__ = ["RenderedMap"]


@dataclasses.dataclass(frozen=True, eq=False)
class RenderedMap:
    """The map a user gave (``source``) and the lat-long Mitsuba renders for it (``latlong``).

    Build it with :meth:`of`; ``latlong`` is ``source.to_latlong()``, computed once.
    """

    source: EnvMap
    latlong: LatLongEnvMap

    @classmethod
    def of(cls, envmap: EnvMap | RenderedMap) -> RenderedMap:
        """The rendered map of ``envmap`` (a ``RenderedMap`` is returned as it is)."""
        if isinstance(envmap, RenderedMap):
            return envmap
        if not isinstance(envmap, EnvMap):
            raise TypeError(f"expected an EnvMap, got {type(envmap).__name__}")
        return cls(envmap, envmap.to_latlong())

    @property
    def name(self) -> str:
        return self.source.name

    def to_mitsuba(self) -> dict:
        """The ``envmap`` emitter dictionary: exactly :attr:`latlong` (see its docstring)."""
        return self.latlong.to_mitsuba()

    @functools.cached_property
    def content_hash(self) -> str:
        """sha256 of what Mitsuba renders: the lat-long's float32 texels, its shape and its
        frame. Two runs with equal hashes saw the same light, whatever the file was called
        (a baseline of another map is told apart by this; ``shref gate --baseline``)."""
        h = hashlib.sha256()
        h.update(repr((self.latlong.data.shape, str(self.latlong.data.dtype))).encode())
        h.update(memoryview(np.ascontiguousarray(self.latlong.data)).cast("B"))  # no copy
        h.update(np.asarray(self.latlong.to_world, np.float64).tobytes())
        return h.hexdigest()

    def describe(self) -> dict:
        """The source map's description with the size of what Mitsuba renders and the
        :attr:`content_hash` of it."""
        return {**self.source.describe(),
                "rendered_latlong": [self.latlong.width, self.latlong.height],
                "mitsuba_is_exact": bool(self.source.mitsuba_is_exact),
                "content_sha256": self.content_hash}
