"""Babylon.js ``SphericalHarmonics``: E/π (Lambertian radiance), CS phase, left-handed world.

* basis (``SH3ylmBasisConstants`` × ``SH3ylmBasisTrigonometricTerms`` in
  ``sphericalPolynomial.ts``): √(1/4π), −√(3/4π) y, √(3/4π) z, −√(3/4π) x, √(15/4π) xy,
  −√(15/4π) yz, √(5/16π) (3z² − 1), −√(15/4π) xz, √(15/16π) (x² − y²): the
  Condon–Shortley phase, slots l00, l1_1, l10, l11, l2_2, l2_1, l20, l21, l22;
* stored: after ``convertIncidentRadianceToIrradiance`` (× Â_l) and
  ``convertIrradianceToLambertianRadiance`` (× 1/π): the coefficients of E/π; with
  ``preScaled`` (``preScaleForRendering``) the basis constants are folded in too and the
  shader's ``computeEnvironmentIrradiance`` evaluates the bare polynomial;
* frame: Babylon's default world is left-handed with +Y up; shref takes the usual port of
  a right-handed Y-up scene, z negated: ``world_to_dirn`` = diag(1, 1, −1) (an assumption
  about how the scene was ported; ``with_frame`` changes it).

References
----------
.. [1] BabylonJS/Babylon.js ``packages/dev/core/src/Maths/sphericalPolynomial.ts``
       (SphericalHarmonics, SH3ylmBasisConstants, convertIncidentRadianceToIrradiance,
       convertIrradianceToLambertianRadiance, preScaleForRendering).
.. [2] Babylon.js shader include ``harmonicsFunctions`` (computeEnvironmentIrradiance).
.. [3] doc.babylonjs.com, class SphericalHarmonics (typedoc).
"""

from __future__ import annotations

import numpy as np

from .base import Convention

__all__ = ["BABYLON", "LEFT_HANDED"]

#: Right-handed Y-up (Mitsuba) to left-handed Y-up: z negated.
LEFT_HANDED = np.diag([1.0, 1.0, -1.0])

BABYLON = Convention(
    name="babylon",
    description="Babylon.js SphericalHarmonics (not preScaled): E/pi, CS phase",
    quantity="exitant",
    quantities=("exitant",),
    normalisation="orthonormal",
    condon_shortley_phase=True,
    world_to_dirn=LEFT_HANDED,
    fixed_order=2,
    engine_evaluation="preScaleForRendering then computeEnvironmentIrradiance's "
                      "polynomial: E/pi at the (left-handed) world normal",
    file_format="babylon-json",
    sources=("BabylonJS/Babylon.js packages/dev/core/src/Maths/sphericalPolynomial.ts",
             "Babylon.js ShadersInclude/harmonicsFunctions (computeEnvironmentIrradiance)",
             "doc.babylonjs.com/typedoc/classes/_babylonjs_core.SphericalHarmonics"),
)
