"""The environment-map abstraction: radiance as a function of world direction.

Every :class:`EnvMap` has one canonical meaning: radiance L(ω) for unit directions ω in
**Mitsuba's world frame**, linear Rec.709 RGB. :meth:`EnvMap.to_latlong` gives the
lat-long map that Mitsuba's ``envmap`` emitter renders for it, and
:meth:`EnvMap.to_mitsuba` the emitter's dictionary. For :class:`~shref.envmap.latlong.LatLongEnvMap`
these describe the very same function, to float precision; other layouts (cube maps) are
resampled for Mitsuba and say so in :attr:`EnvMap.mitsuba_is_exact`.
"""

from __future__ import annotations

import abc
from typing import Any

import numpy as np

__all__ = ["EnvMap", "as_frame", "MITSUBA_TO_POLAR"]

#: Orthogonal map from Mitsuba's lat-long local frame (+Y up, u = 0 along -Z) to the polar
#: frame of the separable quadrature: (x, y, z) -> (-z, x, y), so that θ is measured from
#: +Y and φ = 2πu is the usual azimuth of the result.
MITSUBA_TO_POLAR = np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def as_frame(matrix: Any, *, what: str = "frame") -> np.ndarray:
    """Validate a 3x3 orthogonal matrix (rotation or reflection) and return it as float64."""
    m = np.asarray(matrix, dtype=np.float64)
    if m.shape != (3, 3):
        raise ValueError(f"{what} must be a 3x3 matrix, got shape {m.shape}")
    if not np.allclose(m @ m.T, np.eye(3), atol=1e-6):
        raise ValueError(f"{what} must be orthogonal (a rotation or reflection), got\n{m}")
    return m


class EnvMap(abc.ABC):
    """Radiance over world directions (Mitsuba frame), linear Rec.709 RGB.

    Attributes
    ----------
    name
        Short label for reports (file stem or built-in name).
    source
        Where it came from (path or built-in description), recorded in outputs.
    """

    name: str
    source: str

    #: True if :meth:`to_mitsuba` renders exactly :meth:`radiance`.
    mitsuba_is_exact: bool = True

    @abc.abstractmethod
    def radiance(self, directions: np.ndarray) -> np.ndarray:
        """Radiance (N, 3) float64 at unit world directions (N, 3)."""

    @abc.abstractmethod
    def to_latlong(self):
        """The :class:`~shref.envmap.latlong.LatLongEnvMap` Mitsuba renders for this map."""

    def to_mitsuba(self) -> dict:
        """Dictionary for ``mi.load_dict``: Mitsuba's ``envmap`` emitter showing this map."""
        return self.to_latlong().to_mitsuba()

    def describe(self) -> dict:
        """JSON-ready facts about the map for reports (with the reader's ``options``)."""
        out = {"name": self.name, "source": self.source, "type": type(self).__name__}
        options = getattr(self, "options", None)
        if options:
            out["options"] = options
        return out
