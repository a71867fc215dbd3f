"""``bent-normal``: the model evaluated at the bent normal, times ambient occlusion.

E/π ≈ AO(x) · Ẽ(b)/π, b = normalize((1/π) ∫ V(ω) ω max(0, n·ω) dω) the cosine-weighted
mean unoccluded direction (the pass's ``bent_occluded``: b = normalize(n̄ - 1.5 mean(O d)),
:mod:`shref.occlusion.transfer`). Tilting the normal towards the open part of the
hemisphere moves the light to where it can come from.

The image is AO · (plain image + coverage · (Ẽ(b) - Ẽ(n̂))/π) with n̂ the pixel's mean
normal: the plain image keeps its exact footprint filtering and only the change of the
model from n̂ to b at that pixel is added. Where nothing is blocked b equals n̂ bit for
bit, so the result is the plain prediction exactly. Applies to any lighting model (a
function of the normal); its bias from normalising a finite-sample mean is O(1/spp).

References
----------
.. [1] H. Landis, "Production-Ready Global Illumination", SIGGRAPH 2002 course notes
       (bent normals).
.. [2] O. Klehm, T. Ritschel, E. Eisemann and H.-P. Seidel, "Bent Normals and Cones in
       Screen-space", VMV 2011.
"""

from __future__ import annotations

import numpy as np

from .base import Treatment, with_correction

__all__ = ["BENT_NORMAL"]


def _apply(data, run: int, prediction) -> np.ndarray:
    bent, mean = data.bent_normal(run), data.mean_normal(run)
    f = prediction.function
    return with_correction(data, run, prediction.image, lambda sel: f(bent[sel]),
                           lambda sel: f(mean[sel]), scale=data.ambient_occlusion(run))


BENT_NORMAL = Treatment(name="bent-normal", label="bent normal x AO",
                        summary="model at the bent normal x ambient occlusion",
                        needs_sh=False, transfer=None, vertex_floats=lambda order: 4,
                        apply=_apply)
