"""Filament (``cmgen`` and ``IndirectLight``): CS phase, x mirrored by default, three forms.

* basis (``CubemapSH::computeShBasis`` and ``Kml``): real SH with the Condon–Shortley phase
  (the Legendre recursion's (1 − 2m) factor), index l(l+1)+m, any number of bands;
* ``cmgen --sh``: radiance coefficients (``filament-sh``);
* ``cmgen --sh-irradiance``: multiplied by ``computeTruncatedCosSh(l) / π`` = Â_l/π: the
  coefficients of E/π (``filament-sh-irradiance``);
* ``cmgen --sh-shader`` (implies --sh-irradiance, 3 bands): also multiplied by the basis
  constants (``CubemapSH::preprocessSHForShader``), so that the shader's
  ``Irradiance_SphericalHarmonics`` polynomial sh[0] + sh[1] y + sh[2] z + sh[3] x +
  sh[4] yx + sh[5] yz + sh[6] (3z² − 1) + sh[7] zx + sh[8] (x² − y²) returns E/π
  (``filament``: what ``IndirectLight::Builder::irradiance(3, sh)`` takes);
* frame: ``cmgen`` mirrors the environment by default (``--no-mirror`` turns it off):
  ``CubemapUtils::mirrorCubemap`` writes dst(N) = src(−N.x, N.y, N.z), so the stored
  coefficients are those of E(M n), M = diag(−1, 1, 1). Filament's world is right-handed
  with +Y up like Mitsuba's, so ``world_to_dirn`` = M (assumption: the map is placed in
  both worlds the same way; not checked against cmgen output here);
* text form: cmgen's ``sh.txt``, one ``(r, g, b); // Llm`` line per coefficient.

References
----------
.. [1] google/filament ``libs/ibl/src/CubemapSH.cpp`` (computeShBasis, Kml,
       computeTruncatedCosSh, computeSH with ``irradiance``, computeIrradianceSH3Bands,
       renderPreScaledSH3Bands).
.. [2] google/filament ``libs/ibl/src/CubemapUtils.cpp`` (mirrorCubemap).
.. [3] cmgen(1) manual page (--sh, --sh-irradiance, --sh-shader, --no-mirror).
"""

from __future__ import annotations

import numpy as np

from .base import Convention

__all__ = ["FILAMENT", "FILAMENT_SH", "FILAMENT_SH_IRRADIANCE", "CMGEN_MIRROR"]

#: cmgen's default mirror, dst(N) = src(−N.x, N.y, N.z).
CMGEN_MIRROR = np.diag([-1.0, 1.0, 1.0])

_SOURCES = ("google/filament libs/ibl/src/CubemapSH.cpp",
            "google/filament libs/ibl/src/CubemapUtils.cpp (mirrorCubemap)",
            "cmgen(1) manual page")

FILAMENT = Convention(
    name="filament",
    description="Filament IndirectLight irradiance SH (cmgen --sh-shader, pre-scaled)",
    quantity="exitant",
    quantities=("exitant",),
    normalisation="polynomial",
    condon_shortley_phase=None,
    world_to_dirn=CMGEN_MIRROR,
    fixed_order=2,
    engine_evaluation="Irradiance_SphericalHarmonics: sh[0] + sh[1] y + sh[2] z + sh[3] x "
                      "+ sh[4] yx + sh[5] yz + sh[6] (3z^2-1) + sh[7] zx + sh[8] (x^2-y^2)"
                      " = E/pi",
    file_format="filament-text",
    sources=_SOURCES,
)

FILAMENT_SH = Convention(
    name="filament-sh",
    description="cmgen --sh: radiance coefficients, CS phase, mirrored x",
    quantity="radiance",
    quantities=("radiance",),
    normalisation="orthonormal",
    condon_shortley_phase=True,
    world_to_dirn=CMGEN_MIRROR,
    engine_evaluation="sum c_k Y_k (CS phase) at the mirrored normal: radiance",
    file_format="filament-text",
    sources=_SOURCES,
)

FILAMENT_SH_IRRADIANCE = Convention(
    name="filament-sh-irradiance",
    description="cmgen --sh-irradiance: Â_l/pi folded in (E/pi), CS phase, mirrored x",
    quantity="exitant",
    quantities=("exitant",),
    normalisation="orthonormal",
    condon_shortley_phase=True,
    world_to_dirn=CMGEN_MIRROR,
    engine_evaluation="sum c_k Y_k (CS phase) at the mirrored normal: E/pi",
    file_format="filament-text",
    sources=_SOURCES,
)
