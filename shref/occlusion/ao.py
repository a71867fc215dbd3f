"""``ao``: the plain prediction multiplied by ambient occlusion.

E/π ≈ AO(x) · Ẽ(n)/π with AO = (1/π) ∫ V(ω) max(0, n·ω) dω, the cosine-weighted
visibility of the hemisphere (the pass's ``ao`` / coverage,
:mod:`shref.occlusion.transfer`). Exact when the light is constant; it darkens every
direction alike, so a shadow cast by a bright sun is spread over the whole hemisphere.
Applies to any lighting model (a function of the normal). AO = 1 exactly on a surface
whose sampled directions are never blocked, so the product is the plain prediction
there, bit for bit.

References
----------
.. [1] S. Zhukov, A. Iones and G. Kronin, "An ambient light illumination model",
       Rendering Techniques 1998.
.. [2] H. Landis, "Production-Ready Global Illumination", SIGGRAPH 2002 course notes.
"""

from __future__ import annotations

import numpy as np

from .base import Treatment

__all__ = ["AO"]


def _apply(data, run: int, prediction) -> np.ndarray:
    return np.asarray(prediction.image, np.float64) * data.ambient_occlusion(run)[..., None]


AO = Treatment(name="ao", label="x AO", summary="plain prediction x ambient occlusion "
               "(cosine-weighted visibility)", needs_sh=False, transfer=None,
               vertex_floats=lambda order: 1, apply=_apply)
