"""``prt-shadowed``: precomputed radiance transfer with shadows (Sloan et al. 2002).

Per shading point, the shadowed diffuse transfer vector
T_k = (1/π) ∫ V(ω) max(0, n·ω) Y_k(ω) dω (the occlusion pass's ``transfer``,
:mod:`shref.occlusion.transfer`) turns the radiance coefficients L_k of the lighting into
E_shadowed/π = Σ_k T_k L_k: linear, so exact per pixel for lighting of order ≤ L, and the
only error left is the truncation of the *lighting* (visibility times cosine is not band
limited, so a sun still leaks). An engine stores (L+1)² floats per vertex (or texel).

References
----------
.. [1] P.-P. Sloan, J. Kautz and J. Snyder, "Precomputed Radiance Transfer for Real-Time
       Rendering in Dynamic, Low-Frequency Lighting Environments", SIGGRAPH 2002, §5
       ("shadowed diffuse transfer").
.. [2] R. Green, "Spherical Harmonic Lighting: The Gritty Details", GDC 2003.
"""

from __future__ import annotations

import numpy as np

from ..sh.rotation import change_frame
from .base import Treatment

__all__ = ["PRT_SHADOWED", "transfer_image"]


def transfer_image(transfer: np.ndarray, sh) -> np.ndarray:
    """Σ_k T_k L_k: (H, W, K) or (H, W, K, 3) transfer times radiance ``sh`` -> (H, W, 3).

    ``sh`` is moved to the identity frame and truncated to its order; the transfer may be
    of a higher order (its first (order+1)² vectors are used)."""
    c = change_frame(np.asarray(sh.coefficients, np.float64), sh.world_to_basis)
    count = c.shape[0]
    if transfer.shape[2] < count:
        raise ValueError(f"transfer of {transfer.shape[2]} coefficients cannot take SH of "
                         f"order {sh.order}")
    out = np.zeros(transfer.shape[:2] + (3,))
    for k in range(count):  # no float64 copy of all (H, W, K) vectors
        t = transfer[:, :, k].astype(np.float64)
        out += (t[..., None] if t.ndim == 2 else t) * c[k]
    return out


def _apply(data, run: int, prediction) -> np.ndarray:
    return transfer_image(data.transfer[run], prediction.sh)


PRT_SHADOWED = Treatment(name="prt-shadowed", label="PRT shadowed",
                         summary="shadowed diffuse transfer vectors . lighting (Sloan 2002)",
                         needs_sh=True, transfer="shadowed",
                         vertex_floats=lambda order: (order + 1) ** 2, apply=_apply)
