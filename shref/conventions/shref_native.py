"""shref's own convention: orthonormal real SH, CS phase, index l(l+1)+m, Mitsuba world.

Definition: shref/sh/basis.py and shref/sh/coefficients.py (identical to
``drjit.sh_eval``, polar axis world +Z); any order; radiance, irradiance or E/π.
"""

from __future__ import annotations

from .base import Convention

__all__ = ["SHREF"]

SHREF = Convention(
    name="shref",
    description="shref's coefficients JSON (shref.sh-coefficients/1)",
    quantity="radiance",
    quantities=("radiance", "irradiance", "exitant"),
    normalisation="orthonormal",
    condon_shortley_phase=True,
    engine_evaluation="sum c_k Y_k(world_to_basis @ n); convert with Â_l for irradiance",
    file_format="shref-json",
    sources=("shref/sh/basis.py", "shref/sh/coefficients.py"),
)
