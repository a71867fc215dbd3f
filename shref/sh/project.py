"""``project``: environment map -> radiance SH coefficients, with a registry of methods."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..envmap.analytic import AnalyticEnvMap
from ..envmap.base import EnvMap
from ..envmap.latlong import LatLongEnvMap
from ..errors import ShrefInputError
from .coefficients import SHCoefficients
from .quadrature import project_latlong
from .rotation import sphere_quadrature

__all__ = ["project", "PROJECTION_METHODS", "MAX_ORDER", "register_method", "check_order"]

#: Largest order accepted: (L+1)² coefficients and O(L²) work per θ row grow quickly, and
#: no diffuse-lighting use needs more; raise it here if you do.
MAX_ORDER = 128


def check_order(order: object) -> int:
    """Validate an SH order from user input; ``ShrefInputError`` if it is unusable."""
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)):
        raise ShrefInputError(f"SH order must be an integer, got {order!r}")
    if order < 0:
        raise ShrefInputError(f"SH order must be >= 0, got {order}")
    if order > MAX_ORDER:
        raise ShrefInputError(
            f"SH order {order} is larger than shref's limit {MAX_ORDER} "
            "((order+1)^2 coefficients); diffuse lighting needs far fewer bands"
        )
    return int(order)


def _quadrature(envmap: EnvMap, order: int, *, backend: str = "drjit", **_) -> SHCoefficients:
    if isinstance(envmap, AnalyticEnvMap):
        if envmap.exact_coefficients is not None:
            return SHCoefficients(envmap.exact_coefficients(order),
                                  provenance={"method": "quadrature", "rule": "closed form"})
        if envmap.band_limit is not None:
            from .basis import real_sh

            d, w = sphere_quadrature(envmap.band_limit + order)
            c = (real_sh(d, order) * w[:, None]).T @ envmap.radiance(d)
            return SHCoefficients(c, provenance={
                "method": "quadrature",
                "rule": f"Gauss-Legendre x uniform, degree {envmap.band_limit + order} (exact)"})
        envmap = envmap.to_latlong()
    if isinstance(envmap, LatLongEnvMap):
        c = project_latlong(envmap, order, backend=backend)
        return SHCoefficients(c, provenance={
            "method": "quadrature",
            "rule": "exact integral of Mitsuba's bilinear lat-long interpolant",
            "backend": backend})
    if hasattr(envmap, "project_quadrature"):
        return envmap.project_quadrature(order, backend=backend)
    raise ShrefInputError(f"no quadrature for maps of type {type(envmap).__name__}")


#: method name -> function(envmap, order, *, samples, seed, backend) -> SHCoefficients
PROJECTION_METHODS = {"quadrature": _quadrature}


def register_method(name: str, function: Callable[..., SHCoefficients]) -> None:
    """Add a projection method to :data:`PROJECTION_METHODS`."""
    PROJECTION_METHODS[name] = function


def project(envmap: EnvMap, order: int, *, method: str = "quadrature", samples: int | None = None,
            seed: int = 0, window: str | None = None, backend: str = "drjit"
            ) -> SHCoefficients:
    """Project an environment map onto real SH up to ``order``: radiance coefficients.

    Parameters
    ----------
    envmap
        Any :class:`~shref.envmap.base.EnvMap`.
    order
        Highest band L (0 <= L <= :data:`MAX_ORDER`).
    method
        A key of :data:`PROJECTION_METHODS`: ``"quadrature"`` (exact integral of the
        function Mitsuba renders) or a Monte Carlo estimator.
    samples, seed
        Monte Carlo sample count and seed.
    window
        A window against ringing (see :mod:`shref.sh.windows`), or None.
    backend
        ``"drjit"`` (default, LLVM/CUDA kernels) or ``"numpy"`` (the reference).

    Returns
    -------
    SHCoefficients
        ((order+1)², 3) radiance coefficients in shref's convention, world frame identity.
    """
    order = check_order(order)
    try:
        fn = PROJECTION_METHODS[method]
    except KeyError:
        raise ShrefInputError(
            f"unknown projection method {method!r}; choose one of {', '.join(PROJECTION_METHODS)}"
        ) from None
    sh = fn(envmap, order, samples=samples, seed=seed, backend=backend)
    prov = {**sh.provenance, "envmap": envmap.describe()}
    sh = SHCoefficients(sh.coefficients, sh.quantity, sh.world_to_basis, sh.standard_error, prov)
    if window is not None:
        from .windows import apply_window

        sh = apply_window(sh, window)
    return sh
