"""``prt-interreflected``: transfer with diffuse interreflections (Sloan 2002, Green 2003).

The interreflected transfer vector adds to the shadowed one (:mod:`.prt_shadowed`) the
light that reaches the point after bouncing off the scene's other surfaces, with their
albedo, for a stated number of bounces (the occlusion pass's ``transfer_interreflected``,
:mod:`shref.occlusion.transfer`: a cosine-sampled path from each blocked direction). So
E_gi/π = Σ_k T_k L_k per colour channel, with the same truncation of the lighting as the
shadowed transfer. It predicts the ``gi`` reference of the same albedo and Mitsuba
``max_depth`` = bounces + 2. An engine stores (L+1)² floats per vertex for a grey albedo,
3 (L+1)² for a coloured one.

References
----------
.. [1] P.-P. Sloan, J. Kautz and J. Snyder, "Precomputed Radiance Transfer for Real-Time
       Rendering in Dynamic, Low-Frequency Lighting Environments", SIGGRAPH 2002, §5
       ("interreflected diffuse transfer").
.. [2] R. Green, "Spherical Harmonic Lighting: The Gritty Details", GDC 2003, "Diffuse
       Interreflected Transfer".
"""

from __future__ import annotations

import numpy as np

from .base import Treatment
from .prt_shadowed import transfer_image

__all__ = ["PRT_INTERREFLECTED"]


def _apply(data, run: int, prediction) -> np.ndarray:
    return transfer_image(data.transfer_interreflected[run], prediction.sh)


PRT_INTERREFLECTED = Treatment(
    name="prt-interreflected", label="PRT interreflected",
    summary="interreflected diffuse transfer vectors . lighting (Sloan 2002, Green 2003)",
    needs_sh=True, transfer="interreflected", vertex_floats=lambda order: (order + 1) ** 2,
    apply=_apply)
