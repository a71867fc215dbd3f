"""google/spherical-harmonics: orthonormal real SH with CS phase, z-polar, radiance.

* ``EvalSH`` / ``HardcodedSH``: real SH with the Condon–Shortley phase (e.g.
  Y_1,-1 = −0.488603 y, Y_1,1 = −0.488603 x), index ``GetIndex(l, m) = l (l + 1) + m``,
  directions from ``ToVector(phi, theta) = (cos φ sin θ, sin φ sin θ, cos θ)``: the same
  basis as shref's, any order;
* stored: radiance coefficients (``ProjectEnvironment``); ``RenderDiffuseIrradiance``
  applies the cosine-lobe band factors π, 2π/3, π/4, ... and returns irradiance E;
* frame: the library has no world of its own; ``world_to_dirn`` = identity (its z axis is
  the vector you pass).

References
----------
.. [1] google/spherical-harmonics ``sh/spherical_harmonics.cc`` and ``.h`` (EvalSH,
       HardcodedSH, GetIndex, ToVector, RenderDiffuseIrradiance).
"""

from __future__ import annotations

from .base import Convention

__all__ = ["GOOGLE_SH"]

GOOGLE_SH = Convention(
    name="google-sh",
    description="google/spherical-harmonics coefficient vector (radiance, CS phase)",
    quantity="radiance",
    quantities=("radiance", "irradiance"),
    normalisation="orthonormal",
    condon_shortley_phase=True,
    engine_evaluation="RenderDiffuseIrradiance: band factors pi, 2pi/3, pi/4, ... applied "
                      "at run time, returns irradiance E",
    file_format="coefficients-json",
    sources=("google/spherical-harmonics sh/spherical_harmonics.cc",
             "google/spherical-harmonics sh/spherical_harmonics.h"),
)
