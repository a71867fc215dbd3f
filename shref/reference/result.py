"""``ReferenceRender``: the ground-truth channels of one scene under one map, in memory.

Quantity everywhere: **E/π**, the radiance leaving a white Lambertian surface
(reflectance 1) lit directly by the environment (no interreflection), linear Rec.709 RGB.

Two independent renders (seeds) of the shadowed and unshadowed estimates are kept, so
that error metrics can remove the reference noise: for a prediction s and the two
renders a, b, mean((s - a)(s - b)) estimates the squared error of s without the noise
term and mean((a - b)²)/2 the noise variance (GROUNDWORK, "Ground truth"). Each render
also carries its per-pixel variance estimate (from per-sample second moments).

All channels come from the same camera rays through the ``box`` pixel filter and are
premultiplied by coverage: a sample whose camera ray misses contributes 0. Divide by
``mask`` for the mean over the covered part of a pixel; ``mask == 1`` selects pixels
fully covered by one or more surfaces.

SH images come from **basis moments**: the renderer stores, per pixel, the mean over
samples of the real SH basis at the shading normal, M_k = <Y_k(n)> (k < (L+1)², shref's
identity frame). The SH image of any coefficients c is then Σ_k c'_k M_k with c' their
E/π coefficients in the identity frame (:meth:`ReferenceRender.sh_image`): the same
box-filtered mean of per-sample reconstructions, for coefficients that need not be known
when rendering.

The file form is :mod:`shref.reference.render_file`.
"""

from __future__ import annotations

import dataclasses
import math
from os import PathLike
from pathlib import Path

import numpy as np

from ..errors import ShrefInputError
from ..sh.coefficients import SHCoefficients
from ..sh.rotation import change_frame
from .render_file import (
    decode_channels,
    encode_channels,
    read_render_directory,
    write_render_directory,
)

__all__ = ["ReferenceRender", "REFERENCES", "QUANTITY"]

#: The references a render holds: name -> what it shows.
REFERENCES = {
    "unshadowed": "E(n)/pi at the shading normal, no visibility: what an SH irradiance "
                  "model represents (isolates truncation error)",
    "shadowed": "E_shadowed/pi, occlusion included: what users see (direct light)",
    "gi": "E_gi/pi, occlusion and interreflections included (path traced, the scene's "
          "albedo at every bounce after the first): what users see with global "
          "illumination; rendered only when asked for (render_reference(gi=...))",
}

QUANTITY = ("E/pi: radiance leaving a white Lambertian surface (reflectance 1) lit directly "
            "by the environment map, linear Rec.709 RGB; premultiplied by coverage")


@dataclasses.dataclass
class ReferenceRender:
    """Reference channels of one scene under one map (numpy float32, rows top to bottom).

    Attributes
    ----------
    shadowed
        (2, H, W, 3): two independent renders of E_shadowed/π (occlusion included).
    unshadowed
        (2, H, W, 3): the same samples without visibility: E(n)/π, what SH represents.
    normal
        (H, W, 3): shading normal (Mitsuba world frame, camera side), coverage-weighted
        mean over both renders' samples (not renormalised).
    mask
        (H, W): coverage in [0, 1] (fraction of samples hitting a surface).
    metadata
        JSON-ready facts: scene, envmap, spp, resolution, seeds, variant, timings, ...
    shadowed_variance, unshadowed_variance
        (2, H, W, 3): per-pixel variance of each render's pixel mean, from per-sample
        second moments, (m2 - m1²)/(spp - 1); NaN when spp == 1.
    basis
        (H, W, (L+1)²) float32 or None: basis moments M_k, the mean over both renders'
        samples of Y_k (:func:`shref.sh.basis.real_sh_drjit`, index l(l+1)+m) at the
        shading normal in the identity frame (Mitsuba world), premultiplied by coverage.
    sh
        order -> (H, W, 3) float32: SH images attached for output (``shref render``
        writes them beside the reference); empty in the render cache.
    ao
        (H, W) or None: ambient occlusion, the mean over both renders' samples of the
        visibility of the BSDF-sampled (cosine-distributed) direction, written 1 - O
        (:mod:`~shref.reference.integrator`), premultiplied by coverage: AO / mask is the
        cosine-weighted visibility (1/π) ∫ V max(0, n·ω) dω; exactly ``mask`` where no
        sampled direction was blocked (a convex object).
    bent_occluded
        (H, W, 3) or None: mean of O d over the same samples (the blocked part of the
        cosine-weighted mean direction); the bent normal is
        normalize(normal - 1.5 bent_occluded) (:meth:`bent_normal`).
    gi, gi_variance
        (2, H, W, 3) or None: two independent renders of E_gi/π (path traced with
        interreflections, :mod:`~shref.reference.gi`) and their per-pixel variances;
        present when rendered with ``gi=`` (see :data:`REFERENCES`).
    """

    shadowed: np.ndarray
    unshadowed: np.ndarray
    normal: np.ndarray
    mask: np.ndarray
    metadata: dict
    shadowed_variance: np.ndarray | None = None
    unshadowed_variance: np.ndarray | None = None
    basis: np.ndarray | None = None
    sh: dict = dataclasses.field(default_factory=dict)
    ao: np.ndarray | None = None
    bent_occluded: np.ndarray | None = None
    gi: np.ndarray | None = None
    gi_variance: np.ndarray | None = None

    @property
    def references(self) -> tuple[str, ...]:
        """The references this render holds (of :data:`REFERENCES`, in that order)."""
        return tuple(name for name in REFERENCES if getattr(self, name) is not None)

    @property
    def occluded(self) -> bool | None:
        """True if any BSDF-sampled direction of the render was blocked (the scene shadows
        itself as seen from this camera); False if none was (AO = 1 exactly, a convex
        view: then shadowed = unshadowed in expectation); None without AO channels."""
        if self.bent_occluded is None:
            return None
        return bool(np.any(self.bent_occluded != 0) or np.any(self.ao != self.mask))

    def bent_normal(self) -> np.ndarray:
        """(H, W, 3) unit cosine-weighted bent normal normalize((2/3) n̄ - bent_occluded)
        of each pixel (n̄ = :attr:`normal`, the mean shading normal); (0, 0, 0) where
        nothing is covered. Equal to normalize(n̄) exactly where nothing is occluded."""
        if self.bent_occluded is None:
            raise ShrefInputError("the render has no bent-normal channel (rendered by an "
                                  "older shref); render it again")
        v = self.normal.astype(np.float64) - 1.5 * self.bent_occluded
        length = np.linalg.norm(v, axis=-1, keepdims=True)
        return np.divide(v, length, out=np.zeros_like(v), where=length > 0)

    @property
    def resolution(self) -> tuple[int, int]:
        """(width, height)."""
        return int(self.mask.shape[1]), int(self.mask.shape[0])

    @property
    def orders(self) -> list[int]:
        """Orders of the attached SH images, ascending."""
        return sorted(self.sh)

    @property
    def basis_order(self) -> int:
        """SH order L of the basis moments ((L+1)² channels); -1 when there are none."""
        if self.basis is None:
            return -1
        return math.isqrt(self.basis.shape[-1]) - 1

    def reference(self, name: str) -> np.ndarray:
        """The (2, H, W, 3) pair of renders of reference ``name`` (see :data:`REFERENCES`)."""
        if name not in REFERENCES:
            from ..errors import UnknownNameError

            raise UnknownNameError("reference", name, REFERENCES)
        value = getattr(self, name)
        if value is None:
            raise ShrefInputError(f"the render has no {name!r} reference; render it with "
                                  f"render_reference(..., gi=GISettings()) (CLI: --reference "
                                  f"gi or --occlusion)")
        return value

    def sh_image(self, sh: SHCoefficients) -> np.ndarray:
        """(H, W, 3) float64 E/π image of coefficients ``sh``, from the basis moments.

        ``sh`` may be of any quantity (radiance, irradiance, exitant) and any
        ``world_to_basis``; its order must be <= :attr:`basis_order`. The value is
        Σ_k c'_k M_k over the first (sh.order+1)² moments, c' the E/π coefficients moved
        to the identity frame: the box-filtered mean over the pixel's samples of
        ``sh.irradiance(n, divide_by_pi=True)``, premultiplied by coverage.

        Raises
        ------
        ShrefInputError
            No basis moments, or ``sh.order`` above :attr:`basis_order`.
        """
        if sh.order > self.basis_order:
            have = "no basis moments" if self.basis is None else \
                f"basis moments of order {self.basis_order}"
            raise ShrefInputError(
                f"the render has {have}; SH of order {sh.order} needs basis_order >= "
                f"{sh.order} (render with render_reference(..., basis_order={sh.order}))")
        return self.truncation_images(sh, [sh.order])[sh.order]

    def truncation_images(self, sh: SHCoefficients, orders) -> dict[int, np.ndarray]:
        """order -> :meth:`sh_image` of ``sh.truncated(order)``, in one pass over the
        moments: a frame change maps each band to itself, so truncating before or after
        :func:`~shref.sh.rotation.change_frame` is the same, and order L's image is the
        partial sum of bands 0..L."""
        orders = sorted(set(orders))
        top = orders[-1]
        if top > self.basis_order:
            return {o: self.sh_image(sh.truncated(o)) for o in orders}  # raises the error
        c = change_frame(sh.truncated(top).converted("exitant").coefficients,
                         sh.world_to_basis)
        image, out = np.zeros(self.basis.shape[:-1] + (3,)), {}
        for band in range(top + 1):
            for k in range(band * band, (band + 1) ** 2):  # no float64 copy of all moments
                image += self.basis[..., k, None].astype(np.float64) * c[k]
            if band in orders:
                out[band] = image.copy()
        return out

    def with_sh_images(self, images: dict[int, np.ndarray]) -> ReferenceRender:
        """A copy with SH images attached (float32), e.g. for :meth:`save`."""
        return dataclasses.replace(self, sh={int(o): np.ascontiguousarray(v, np.float32)
                                             for o, v in images.items()})

    # -- files ---------------------------------------------------------------------------
    def _fields(self) -> dict:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if f.name not in ("metadata", "sh")}

    def save(self, directory: str | PathLike) -> Path:
        """Write the render directory (:mod:`~shref.reference.render_file`), atomically."""
        return write_render_directory(directory, encode_channels(self._fields(), self.sh),
                                      self.metadata)

    @classmethod
    def load(cls, directory: str | PathLike) -> ReferenceRender:
        """Read a directory written by :meth:`save`; ShrefInputError naming what is wrong."""
        channels, meta, exr = read_render_directory(directory)
        fields, sh = decode_channels(channels, exr)
        return cls(metadata=meta, sh=sh, **fields)
