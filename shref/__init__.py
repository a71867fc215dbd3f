"""shref: a physically based reference validator for spherical-harmonic diffuse lighting.

Public API::

    env = shref.load_envmap("map.exr")            # or "builtin:sunsky"
    sh = shref.project(env, 2)                      # radiance SH, shref's convention
    E = shref.irradiance(sh, normals)               # irradiance at world normals (N, 3)
    sh.save("coeffs.json"); shref.load_coefficients("coeffs.json")
    zh3 = shref.fit(env, "zh3")                     # a lighting model (shref.models)
    E = zh3.irradiance(normals); zh3.save("zh3.json"); shref.load_model("zh3.json")

World frame: Mitsuba 3's. Convention: :mod:`shref.sh.coefficients`.

The names below are loaded on first use (PEP 562), so ``import shref.sh.basis`` loads
the SH basis and what it needs, not the report and decision stages above it.
"""

from ._backend import configure_llvm as _configure_llvm

_configure_llvm()  # before anything imports drjit

from ._version import __version__  # noqa: E402

#: public name -> (module, attribute), imported on first access
_LAZY = {
    "load_envmap": ("shref.envmap", "load_envmap"),
    "EnvMap": ("shref.envmap", "EnvMap"),
    "project": ("shref.sh", "project"),
    "SHCoefficients": ("shref.sh", "SHCoefficients"),
    "load_coefficients": ("shref.sh", "load_coefficients"),
    "ShrefInputError": ("shref.errors", "ShrefInputError"),
    "RunSettings": ("shref.measure", "RunSettings"),
    "fit": ("shref.models", "fit"),
    "load_model": ("shref.models", "load_model"),
    "MODELS": ("shref.models", "MODELS"),
    "gate": ("shref.decide.gate", None),
}


def irradiance(sh, normals, *, divide_by_pi: bool = False):
    """Irradiance E(n) (not divided by π; or E/π) at world normals (N, 3) -> (N, 3) float64.

    ``sh`` are :class:`~shref.sh.SHCoefficients` of any quantity: radiance is convolved
    with the clamped cosine, irradiance and E/π are converted (see
    :meth:`~shref.sh.SHCoefficients.irradiance`).
    """
    return sh.irradiance(normals, divide_by_pi=divide_by_pi)


def __getattr__(name: str):
    try:
        module, attribute = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'shref' has no attribute {name!r}") from None
    import importlib

    value = importlib.import_module(module)
    if attribute is not None:
        value = getattr(value, attribute)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = ["__version__", "irradiance", *_LAZY]
