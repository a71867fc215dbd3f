"""Unity ``SphericalHarmonicsL2``: pre-multiplied polynomial form of E/π, left-handed world.

* stored (``sh[channel, i]``, i = 0..8): Unity keeps the coefficients pre-multiplied by the
  basis constants and Â_l/π (Sloan's ``SetSHEMapConstants`` constants 1/(2√π), √3/(3√π),
  √15/(8√π), √5/(16√π), √15/(16√π), with the CS signs), so that the shader's
  ``ShadeSH9`` evaluates sh0 + sh1 y + sh2 z + sh3 x + sh4 xy + sh5 yz + sh6 (3z² − 1) +
  sh7 xz + sh8 (x² − y²): the packing unity_SHA = (sh3, sh1, sh2, sh0 − sh6),
  unity_SHB = (sh4, sh5, 3 sh6, sh7), unity_SHC = sh8 gives exactly this polynomial,
  whose value is E/π (``AddAmbientLight(c)`` adds c to sh0: a uniform radiance c shades
  a white surface c);
* channel layout: channel-major ``sh[rgb, coefficient]``;
* frame: Unity's world is left-handed with +Y up; as for Babylon, ``world_to_dirn`` =
  diag(1, 1, −1) (assumed port of a right-handed Y-up scene).

References
----------
.. [1] Unity Manual, "Light Probes: technical information" and Scripting API
       ``Rendering.SphericalHarmonicsL2`` (AddAmbientLight, indexer sh[rgb, i]).
.. [2] needle-mirror/com.unity.rendering.hybrid ``Unity.Rendering.Hybrid/Probes/SHProperties.cs``
       (GetSHA/GetSHB/GetSHC packing of SphericalHarmonicsL2 into unity_SH*).
.. [3] pema99/SHTools ``README.md`` ("Unity stores SH data in a ... pre-multiplied
       convention").
.. [4] P.-P. Sloan, "Stupid Spherical Harmonics (SH) Tricks", GDC 2008 (SetSHEMapConstants).
"""

from __future__ import annotations

from .babylon import LEFT_HANDED
from .base import Convention

__all__ = ["UNITY"]

UNITY = Convention(
    name="unity",
    description="Unity SphericalHarmonicsL2 (pre-multiplied, as ShadeSH9 consumes it)",
    quantity="exitant",
    quantities=("exitant",),
    normalisation="polynomial",
    condon_shortley_phase=None,
    world_to_dirn=LEFT_HANDED,
    fixed_order=2,
    channel_layout="channel-major",
    engine_evaluation="ShadeSH9 (unity_SHA/B/C packing): sh0 + sh1 y + sh2 z + sh3 x + "
                      "sh4 xy + sh5 yz + sh6 (3z^2-1) + sh7 xz + sh8 (x^2-y^2) = E/pi",
    file_format="unity-json",
    sources=("Unity Manual: Light Probes technical information; "
             "Scripting API Rendering.SphericalHarmonicsL2",
             "needle-mirror/com.unity.rendering.hybrid "
             "Unity.Rendering.Hybrid/Probes/SHProperties.cs",
             "pema99/SHTools README.md"),
)
