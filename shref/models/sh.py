"""Linear SH of order L, optionally windowed: the model every engine knows.

The stored floats are the radiance coefficients of the exact projection of the map
(shref's convention, :mod:`shref.sh.coefficients`), truncated to band L and multiplied by
a window's factors h_l (``hann``, ``lanczos``, or Sloan's deringing, the Laplacian window
with the smallest strength that makes the irradiance non-negative; see
:mod:`shref.sh.windows`). The irradiance is the clamped-cosine convolution
E(n) = Σ Â_l h_l L_lm Y_lm(n) (Ramamoorthi & Hanrahan 2001), an SH expansion, so it is
imaged exactly from a render's basis moments.

References
----------
.. [1] R. Ramamoorthi and P. Hanrahan, "An Efficient Representation for Irradiance
       Environment Maps", SIGGRAPH 2001.
.. [2] P.-P. Sloan, "Stupid Spherical Harmonics (SH) Tricks", GDC 2008 (windowing).
.. [3] P.-P. Sloan, "Deringing Spherical Harmonics", SIGGRAPH Asia 2017 Technical Briefs.
"""

from __future__ import annotations

import numpy as np

from ..errors import ShrefInputError
from ..sh.basis import coefficient_count, order_from_count, real_sh_drjit
from ..sh.coefficients import SHCoefficients
from ..sh.orders import MAX_ORDER
from .base import LightingModel
from .params import Parameter

__all__ = ["SphericalHarmonicsModel"]


class SphericalHarmonicsModel(LightingModel):
    """SH of order ``order`` (3 (L+1)² floats), window ``window`` (module docstring)."""

    name = "sh"
    title = "Spherical harmonics (Ramamoorthi & Hanrahan 2001)"
    citation = ("R. Ramamoorthi and P. Hanrahan, An Efficient Representation for Irradiance "
                "Environment Maps, SIGGRAPH 2001; windows: P.-P. Sloan, Stupid SH Tricks, "
                "GDC 2008, and Deringing Spherical Harmonics, SIGGRAPH Asia 2017")
    PARAMETERS = {
        "order": Parameter("int", 2, "highest SH band L (3 (L+1)^2 floats)", low=0,
                           high=MAX_ORDER),
        "window": Parameter("choice", "none", "window against ringing",
                            choices=("none", "hann", "lanczos", "dering")),
    }
    DATA = ("coefficients",)
    STORED = ("radiance SH coefficients in shref's convention (orthonormal real SH, "
              "Condon-Shortley phase, index l(l+1)+m, identity world_to_basis), window "
              "factors applied; irradiance E = sum A_l c_lm Y_lm(n)")

    @property
    def label(self) -> str:
        window = self.params["window"]
        return f"SH order {self.params['order']}" + ("" if window == "none" else
                                                     f" ({window})")

    @classmethod
    def required_order(cls, params) -> int:
        return int(params["order"])

    @classmethod
    def fit(cls, source, params) -> SphericalHarmonicsModel:
        from ..sh.windows import apply_window

        order = int(params["order"])
        sh = SHCoefficients(source.radiance_sh(order))
        window = params["window"]
        if window != "none":
            try:
                sh = apply_window(sh, window)
            except ImportError as exc:
                raise ShrefInputError(f"window {window!r} is not available: {exc}") from None
        return cls(params, {"coefficients": sh.coefficients},
                   {"fit": "exact projection of the map, truncated to band "
                           f"{order}" + ("" if window == "none" else f", {window} window"),
                    **({"window": sh.provenance["window"]} if window != "none" else {})})

    def _check(self) -> None:
        c = self.data["coefficients"]
        count = coefficient_count(self.params["order"])
        if c.shape != (count, 3):
            raise ValueError(f"coefficients must have shape ({count}, 3) for order "
                             f"{self.params['order']}, got {c.shape}")

    def coefficients(self) -> SHCoefficients:
        """The stored radiance coefficients as :class:`~shref.sh.SHCoefficients`."""
        return SHCoefficients(self.data["coefficients"],
                              provenance={"model": self.spec, **self.provenance})

    def sh_irradiance(self) -> SHCoefficients:
        return self.coefficients().converted("irradiance")

    def irradiance(self, normals, *, divide_by_pi: bool = False) -> np.ndarray:
        return self.coefficients().irradiance(normals, divide_by_pi=divide_by_pi)

    def kernel_parameters(self) -> np.ndarray:
        return self.coefficients().converted("exitant").coefficients.reshape(-1)

    def trace(self, ops, x, y, z, p):
        order = order_from_count(len(p) // 3)
        basis = real_sh_drjit(x, y, z, order)
        rgb = []
        for channel in range(3):
            total = 0.0
            for k, y_k in enumerate(basis):
                total = total + p[3 * k + channel] * y_k
            rgb.append(total)
        return rgb
