"""The benchmark cases, one module each; importing this package registers them all.

Import order is run order: ``latlong_exact``, ``jit_first_call``, ``memory_large``,
``cubemap``, ``montecarlo``, ``reference_render``, ``reference_estimators``,
``occlusion_transfer``,
``gi_reference``, ``sweep_throughput``, ``cuda``, ``models_fit``.
"""

from . import (  # noqa: F401, I001  (import order is run order)
    latlong, jit, memory, cubemap, montecarlo, reference, estimators, occlusion, sweep, cuda,
    models)

__all__ = ["latlong", "jit", "memory", "cubemap", "montecarlo", "reference", "estimators",
           "occlusion",
           "sweep", "cuda", "models"]
