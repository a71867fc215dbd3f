"""SH pipeline: basis, projection, rotation, clamped-cosine convolution, coefficients."""

from .basis import coefficient_count, real_sh
from .coefficients import SHCoefficients, load_coefficients
from .irradiance import cosine_lobe_coefficients
from .project import MAX_ORDER, PROJECTION_METHODS, project

__all__ = [
    "SHCoefficients",
    "load_coefficients",
    "project",
    "PROJECTION_METHODS",
    "MAX_ORDER",
    "real_sh",
    "coefficient_count",
    "cosine_lobe_coefficients",
]
