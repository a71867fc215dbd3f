"""shref: a physically based reference validator for spherical-harmonic diffuse lighting.

Public API::

    env = shref.load_envmap("map.exr")            # or "builtin:sunsky"
    sh = shref.project(env, 2)                      # radiance SH, shref's convention
    E = shref.irradiance(sh, normals)               # irradiance at world normals (N, 3)
    sh.save("coeffs.json"); shref.load_coefficients("coeffs.json")

World frame: Mitsuba 3's. Convention: :mod:`shref.sh.coefficients`.
"""

from ._backend import configure_llvm as _configure_llvm

_configure_llvm()  # before anything imports drjit

__version__ = "0.1.0"

from .decide import gate  # noqa: E402
from .envmap import EnvMap, load_envmap  # noqa: E402
from .errors import ShrefInputError  # noqa: E402
from .sh import SHCoefficients, load_coefficients, project  # noqa: E402


def irradiance(sh: SHCoefficients, normals, *, divide_by_pi: bool = False):
    """Irradiance E(n) (not divided by π; or E/π) at world normals (N, 3) -> (N, 3) float64."""
    return sh.irradiance(normals, divide_by_pi=divide_by_pi)


__all__ = [
    "__version__",
    "load_envmap",
    "project",
    "irradiance",
    "load_coefficients",
    "SHCoefficients",
    "EnvMap",
    "ShrefInputError",
    "gate",
]
