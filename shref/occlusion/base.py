"""What a treatment is: a named way to add occlusion to a lighting prediction.

A :class:`Treatment` turns the plain prediction of a lighting model (its E/π image over
the reference's own samples) plus the occlusion pass of the same render
(:class:`~shref.occlusion.transfer.TransferData`) into the treated E/π image, once per
run (seed) of the pass, so the two estimates are independent (the noise-corrected
metrics pair run r with reference render r). Treatments that need only the model as a
function of the normal (``ao``, ``bent-normal``) apply to any lighting model; those that
need its SH coefficients (``cone``, ``prt-shadowed``, ``prt-interreflected``) to SH.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

__all__ = ["Treatment", "TreatmentInput"]


@dataclasses.dataclass(frozen=True)
class TreatmentInput:
    """The prediction a treatment applies to.

    Attributes
    ----------
    image
        (H, W, 3) E/π of the plain model over the reference's samples (premultiplied by
        coverage): the untreated prediction.
    function
        ``f(normals (N, 3) unit, world) -> (N, 3)`` E/π of the model, or None.
    sh
        The model's SH coefficients (:class:`~shref.sh.coefficients.SHCoefficients`,
        radiance for ``cone`` and PRT), or None for a model without them.
    """

    image: np.ndarray
    function: Callable[[np.ndarray], np.ndarray] | None = None
    sh: object | None = None


@dataclasses.dataclass(frozen=True)
class Treatment:
    """One occlusion treatment (one module per method, with its references).

    Attributes
    ----------
    name
        Registry name (``ao``, ``bent-normal``, ...), also the ``treatment`` of the
        predictions it makes.
    label
        For tables and plots (``SH x AO``).
    summary
        One line: what it does.
    needs_sh
        True when it needs SH coefficients (not only a function of the normal).
    transfer
        Which transfer vectors the occlusion pass must compute: ``None``, ``"shadowed"``
        or ``"interreflected"``.
    vertex_floats
        Floats per vertex (or texel) an engine stores for it at SH order L (RGB
        interreflected transfer counts 3 per coefficient unless the albedo is grey).
    apply
        ``(data, run, prediction) -> (H, W, 3)`` E/π of run ``run`` (0 or 1).
    """

    name: str
    label: str
    summary: str
    needs_sh: bool
    transfer: str | None
    vertex_floats: Callable[[int], int]
    apply: Callable

    def applies_to(self, prediction: TreatmentInput) -> bool:
        """Whether this treatment can treat ``prediction``."""
        if self.needs_sh:
            return prediction.sh is not None and getattr(prediction.sh, "quantity",
                                                         None) == "radiance"
        return prediction.function is not None

    def pair(self, data, prediction: TreatmentInput) -> np.ndarray:
        """(2, H, W, 3) float64: the treated prediction from each run of ``data``."""
        if not self.applies_to(prediction):
            need = "radiance SH coefficients" if self.needs_sh else "a function of the normal"
            raise ValueError(f"treatment {self.name!r} needs {need}")
        return np.stack([np.asarray(self.apply(data, run, prediction), np.float64)
                         for run in (0, 1)])


def covered_pixels(data, run: int) -> np.ndarray:
    """(H, W) bool: pixels run ``run`` covers at all (alpha > 0)."""
    return data.alpha[run] > 0


def with_correction(data, run: int, image: np.ndarray, values_new: Callable,
                    values_old: Callable, *, scale: np.ndarray | None = None) -> np.ndarray:
    """``scale * (image + alpha (g_new - g_old))`` on covered pixels, where g are model
    values per pixel (N, 3): the plain image keeps its exact footprint filtering and only
    the change the treatment makes at the pixel's mean normal is added."""
    out = np.array(image, dtype=np.float64)
    sel = covered_pixels(data, run)
    delta = values_new(sel) - values_old(sel)
    out[sel] += data.alpha[run][sel][:, None] * delta
    if scale is not None:
        out *= scale[..., None]
    return out
