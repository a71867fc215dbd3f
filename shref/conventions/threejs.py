"""three.js ``SphericalHarmonics3`` / ``LightProbe``: radiance, no CS phase, Y-up world.

* ``SphericalHarmonics3.getBasisAt``: 0.282095, 0.488603 y, 0.488603 z, 0.488603 x,
  1.092548 xy, 1.092548 yz, 0.315392 (3z² − 1), 1.092548 xz, 0.546274 (x² − y²):
  positive constants, **no** Condon–Shortley phase; slot order l(l+1)+m;
* stored: radiance coefficients (``getAt`` returns radiance);
* run time: ``getIrradianceAt`` and the shader's ``shGetIrradianceAt`` multiply by
  0.886227 (= π·0.282095), 2·0.511664, 2·0.429043, 0.743125, 0.247708, 0.429043: the R&H
  form, returning irradiance E (the Lambert BRDF's 1/π is applied afterwards);
* frame: the normal in three.js world coordinates, right-handed with +Y up, the same
  handedness and up axis as Mitsuba's world: ``world_to_dirn`` = identity;
* ``LightProbe.toJSON`` writes ``sh`` (27 numbers, r g b per coefficient) and
  ``intensity``; ``fromJSON`` reads them back.

References
----------
.. [1] mrdoob/three.js ``src/math/SphericalHarmonics3.js`` (getAt, getIrradianceAt,
       getBasisAt; "Primary reference: graphics.stanford.edu/papers/envmap/envmap.pdf").
.. [2] mrdoob/three.js ``src/lights/LightProbe.js`` (toJSON/fromJSON) and
       ``src/renderers/shaders/ShaderChunk/lights_pars_begin.glsl.js`` (shGetIrradianceAt).
"""

from __future__ import annotations

from .base import Convention

__all__ = ["THREEJS"]

THREEJS = Convention(
    name="threejs",
    description="three.js SphericalHarmonics3 / LightProbe JSON (radiance coefficients)",
    quantity="radiance",
    quantities=("radiance",),
    normalisation="orthonormal",
    condon_shortley_phase=False,
    fixed_order=2,
    engine_evaluation="getIrradianceAt / shGetIrradianceAt: R&H constants applied at run "
                      "time, returns irradiance E at the world normal",
    file_format="threejs-json",
    sources=("mrdoob/three.js src/math/SphericalHarmonics3.js",
             "mrdoob/three.js src/lights/LightProbe.js",
             "mrdoob/three.js src/renderers/shaders/ShaderChunk/lights_pars_begin.glsl.js"),
)
