"""What lighting models are fitted from: exact integrals of the map Mitsuba renders.

Every fit in :mod:`shref.models` is a function of a few linear functionals of the
radiance L, and :class:`FitSource` computes each exactly:

* ``radiance_sh(L)``: the radiance SH to band L, :func:`shref.sh.project` of the map
  (for a :class:`~shref.envmap.rendered.RenderedMap`, the exact integral of Mitsuba's
  bilinear lat-long function; closed forms for analytic maps). One projection at the
  highest band any requested model needs serves them all (lower bands are its
  truncations, which are exact too).
* ``radiance(directions)``: L where Mitsuba reads it (the samples of fits that are
  defined on samples, such as Probulator's running-average SG fits);
* ``axis_irradiance(axes)``: E(a) = ∫ L(ω) max(0, a·ω) dω at a few normals (the ambient
  cube's classic projection). The clamped cosine is not band-limited (its SH series
  converges like 1/L at a point), so this is **not** taken from SH: for a lat-long map
  and an axis along the map's polar axis or in its equatorial plane (every axis of an
  axis-aligned or Y-rotated frame), the kernel separates in (θ, φ) and E(a) is a
  weighted sum of the texels with weights integrated exactly per bilinear cell
  (Gauss–Legendre, cells split at the kernel's kinks, error below 1e-15 relative).
  Other axes (a tilted frame) use 4x4 Gauss points per cell, exact except on the cells
  the kink crosses (documented in the provenance). A band-limited analytic map (degree
  B) gives E(a) = Σ_{l<=B} Â_l L_lm Y_lm(a) exactly.

World frame: Mitsuba's (+Y up); the SH are in shref's convention with the identity
frame (:mod:`shref.sh.coefficients`).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..envmap.analytic import AnalyticEnvMap
from ..envmap.base import EnvMap
from ..envmap.latlong import LatLongEnvMap
from ..envmap.rendered import RenderedMap
from ..sh.basis import band_of, real_sh
from ..sh.coefficients import SHCoefficients
from ..sh.irradiance import cosine_lobe_coefficients
from ..sh.rotation import change_frame

__all__ = ["FitSource", "latlong_axis_irradiance", "hat_integrals"]

#: Gauss–Legendre nodes per (sub)cell of the separable rule: the integrands are analytic
#: with bandwidth <= 2 on cells of width <= π/(H-1), so 12 nodes are exact to rounding.
_NODES = 12


class FitSource:
    """Exact functionals of one environment map, computed on demand and cached.

    Build with :meth:`of` (a map) or :meth:`from_coefficients` (radiance SH given in
    closed form, e.g. by tests).
    """

    def __init__(self, *, envmap: EnvMap | RenderedMap | None, sh: SHCoefficients | None,
                 describe: dict, axis_function=None):
        self._envmap = envmap
        self._sh = sh
        self._describe = describe
        self._axis_function = axis_function

    @classmethod
    def of(cls, envmap: EnvMap | RenderedMap, *,
           projection: SHCoefficients | None = None) -> FitSource:
        """The functionals of ``envmap`` (a ``RenderedMap``: of what Mitsuba renders).

        ``projection`` is the map's radiance SH if already computed (``project(envmap, L)``
        of this very map): fits needing bands <= L reuse it.
        """
        if not isinstance(envmap, (EnvMap, RenderedMap)):
            raise TypeError(f"expected an EnvMap or RenderedMap, got {type(envmap).__name__}")
        if projection is not None and projection.quantity != "radiance":
            raise ValueError("the projection must be radiance SH")
        return cls(envmap=envmap, sh=None if projection is None else _identity_frame(projection),
                   describe=envmap.describe())

    @classmethod
    def from_coefficients(cls, sh: SHCoefficients, *, axis_irradiance=None) -> FitSource:
        """Radiance SH given directly; ``axis_irradiance(axes) -> (N, 3)`` optionally."""
        if sh.quantity != "radiance":
            raise ValueError("lighting models are fitted from radiance SH")
        return cls(envmap=None, sh=_identity_frame(sh),
                   describe={"source": "coefficients", **sh.provenance},
                   axis_function=axis_irradiance)

    def describe(self) -> dict:
        """JSON-ready facts about the map the models are fitted to."""
        return dict(self._describe)

    def radiance_sh(self, order: int) -> np.ndarray:
        """((order+1)², 3) exact radiance coefficients (identity frame) to band ``order``."""
        if self._sh is None or self._sh.order < order:
            if self._envmap is None:
                raise ValueError(f"the coefficients given reach band {self._sh.order}; "
                                 f"this fit needs band {order}")
            from ..sh.projection import project

            self._sh = _identity_frame(project(self._envmap, order))
        return self._sh.coefficients[: (order + 1) ** 2]

    def radiance(self, directions: np.ndarray) -> np.ndarray:
        """L at unit world directions (N, 3): Mitsuba's bilinear lookup of the rendered
        lat-long (the map's own radiance for an :class:`EnvMap`; the SH expansion for
        coefficients, exact when they hold the whole map)."""
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        if self._envmap is None:
            return real_sh(d, self._sh.order) @ self._sh.coefficients
        if isinstance(self._envmap, RenderedMap):
            return self._envmap.latlong.radiance(d)
        return np.asarray(self._envmap.radiance(d), dtype=np.float64)

    def projection_provenance(self) -> dict:
        """How the radiance SH were computed (the projection's own provenance)."""
        return {} if self._sh is None else dict(self._sh.provenance)

    def axis_irradiance(self, axes: np.ndarray) -> tuple[np.ndarray, str]:
        """(E at the unit world normals ``axes`` (N, 3), the rule used)."""
        axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
        if self._envmap is None:
            if self._axis_function is None:
                raise ValueError("no exact irradiance given with these coefficients")
            return np.asarray(self._axis_function(axes), dtype=np.float64), "given"
        source = self._envmap.source if isinstance(self._envmap, RenderedMap) else self._envmap
        if isinstance(source, AnalyticEnvMap) and not isinstance(self._envmap, RenderedMap) \
                and source.band_limit is not None:
            order = source.band_limit
            c = self.radiance_sh(order)
            a = cosine_lobe_coefficients(order)[band_of(order)]
            return real_sh(axes, order) @ (c * a[:, None]), \
                f"band-limited map (degree {order}): sum of A_l L_lm Y_lm(a), exact"
        latlong = self._envmap.latlong if isinstance(self._envmap, RenderedMap) \
            else self._envmap.to_latlong()
        return latlong_axis_irradiance(latlong, axes)


def _identity_frame(sh: SHCoefficients) -> SHCoefficients:
    if np.array_equal(sh.world_to_basis, np.eye(3)):
        return sh
    c = change_frame(sh.coefficients, sh.world_to_basis)
    return SHCoefficients(c, sh.quantity, np.eye(3), None, sh.provenance)


def hat_integrals(nodes: np.ndarray, kernel, breakpoints, *, periodic: bool) -> np.ndarray:
    """∫ Λ_i(t) kernel(t) dt for the hat functions Λ_i of ``nodes`` (ascending).

    Cells [t_i, t_{i+1}] (and [t_{W-1}, t_0 + 2π] when ``periodic``) are split at the
    ``breakpoints`` (the kernel's kinks) and integrated by Gauss–Legendre; the hat is
    linear on each cell, so the rule is exact to rounding for analytic kernels.
    """
    t = np.asarray(nodes, dtype=np.float64)
    n = t.size
    ends = np.append(t[1:], t[0] + 2.0 * math.pi) if periodic else t[1:]
    starts = t[: ends.size]
    cells = np.arange(ends.size)
    # segments: every cell whole, except the few a breakpoint falls in (split there)
    lo, hi, owner = [starts], [ends], [cells]
    split = np.zeros(ends.size, dtype=bool)
    for k in cells:
        cuts = sorted(_unwrapped(breakpoints, starts[k], ends[k], periodic))
        if cuts:
            split[k] = True
            edges = [starts[k], *cuts, ends[k]]
            lo.append(np.array(edges[:-1]))
            hi.append(np.array(edges[1:]))
            owner.append(np.full(len(cuts) + 1, k))
    whole = ~split
    lo[0], hi[0], owner[0] = starts[whole], ends[whole], cells[whole]
    lo, hi, owner = np.concatenate(lo), np.concatenate(hi), np.concatenate(owner)
    g, w = np.polynomial.legendre.leggauss(_NODES)
    s = lo[:, None] + (hi - lo)[:, None] * (g + 1.0) / 2.0  # (segments, nodes)
    weight = w * ((hi - lo) / 2.0)[:, None] * kernel(s)
    frac = (s - starts[owner][:, None]) / (ends - starts)[owner][:, None]
    out = np.zeros(n)
    np.add.at(out, owner, np.sum(weight * (1.0 - frac), axis=1))
    np.add.at(out, (owner + 1) % n, np.sum(weight * frac, axis=1))
    return out


def _unwrapped(points, a: float, b: float, periodic: bool):
    for p in points:
        for shift in ((-2 * math.pi, 0.0, 2 * math.pi, 4 * math.pi) if periodic else (0.0,)):
            if a < p + shift < b:
                yield p + shift


@functools.lru_cache(maxsize=16)
def _theta_weights(height: int) -> dict[str, np.ndarray]:
    theta = math.pi * np.arange(height) / (height - 1)
    half = [math.pi / 2.0]
    return {
        "sin": hat_integrals(theta, lambda s: np.sin(s) ** 2, [], periodic=False),
        "up": hat_integrals(theta, lambda s: np.maximum(np.cos(s), 0.0) * np.sin(s), half,
                            periodic=False),
        "down": hat_integrals(theta, lambda s: np.maximum(-np.cos(s), 0.0) * np.sin(s), half,
                              periodic=False),
    }


def _phi_weights(width: int, phase: float) -> np.ndarray:
    """∫ Φ_j(φ) max(0, cos(φ - phase)) dφ for Mitsuba's columns φ_j = 2π(j + ½)/W."""
    phi = 2.0 * math.pi * (np.arange(width) + 0.5) / width
    kinks = [phase - math.pi / 2.0, phase + math.pi / 2.0]
    return hat_integrals(phi, lambda s: np.maximum(np.cos(s - phase), 0.0), kinks,
                         periodic=True)


#: Components below this (in a unit axis, in the map's local frame) count as zero for the
#: separable rule: the error they leave is of that relative size.
_SEPARABLE_TOLERANCE = 1e-12


def latlong_axis_irradiance(latlong: LatLongEnvMap, axes: np.ndarray) -> tuple[np.ndarray, str]:
    """(E(a) for each unit world axis (N, 3), the rule) of Mitsuba's bilinear lat-long map.

    Local direction of (θ, φ): d = (sin φ sin θ, cos θ, -cos φ sin θ) (Mitsuba's lat-long,
    rows on the poles, columns at φ_j = 2π(j + ½)/W), world = ``to_world`` · d, so
    a·ω = a_y cos θ + sin θ (a_x sin φ - a_z cos φ) with a the local axis. For a_x = a_z = 0
    the kernel is max(0, ±cos θ); for a_y = 0 it is sin θ |a_xz| max(0, cos(φ - φ_a)):
    both separate, and E(a) = Σ_ij L_ij w_i v_j exactly (module docstring).
    """
    axes = np.asarray(axes, dtype=np.float64).reshape(-1, 3)
    local = axes @ latlong.to_world  # rows: to_worldᵀ a
    h, w = latlong.height, latlong.width
    theta = _theta_weights(h)
    columns, rows, general = [], [], []
    for k, (ax, ay, az) in enumerate(local):
        horizontal = math.hypot(ax, az)
        if horizontal <= _SEPARABLE_TOLERANCE:
            columns.append(np.full(w, 2.0 * math.pi / w))
            rows.append(theta["up" if ay > 0 else "down"])
        elif abs(ay) <= _SEPARABLE_TOLERANCE:
            # a_x sin φ - a_z cos φ = |a_xz| cos(φ - φ_a) with φ_a = atan2(a_x, -a_z)
            columns.append(horizontal * _phi_weights(w, math.atan2(ax, -az)))
            rows.append(theta["sin"])
        else:
            general.append(k)
            columns.append(np.zeros(w))
            rows.append(np.zeros(h))
    out = np.zeros((axes.shape[0], 3))
    v = np.stack(columns, axis=1)  # (W, N)
    tile = max(1, (1 << 22) // max(1, w * 3))
    for r0 in range(0, h, tile):
        block = latlong.data[r0 : r0 + tile].astype(np.float64)  # (rows, W, 3)
        sums = np.tensordot(block, v, axes=([1], [0]))  # (rows, 3, N)
        wt = np.stack([r[r0 : r0 + tile] for r in rows], axis=1)  # (rows, N)
        out += np.einsum("rcn,rn->nc", sums, wt)
    rule = ("exact: separable kernel, hat functions integrated per bilinear cell "
            "(Gauss-Legendre, split at the kinks)")
    if general:
        out[general] = _gauss_cells(latlong, axes[general])
        rule += ("; tilted axes: 4x4 Gauss-Legendre points per bilinear cell (exact except "
                 "on cells crossed by the horizon of the axis)")
    return out, rule


def _gauss_cells(latlong: LatLongEnvMap, axes: np.ndarray) -> np.ndarray:
    """E(a) by 4x4 Gauss points per (θ, φ) cell of the bilinear map (tilted axes)."""
    h, w = latlong.height, latlong.width
    g, gw = np.polynomial.legendre.leggauss(4)
    s = (g + 1.0) / 2.0
    gw = gw / 2.0
    dt, dp = math.pi / (h - 1), 2.0 * math.pi / w
    data = latlong.data  # float32; each row is widened in the loop (no float64 copy)
    nxt = np.roll(np.arange(w), -1)
    out = np.zeros((axes.shape[0], 3))
    local_axes = axes @ latlong.to_world
    for i in range(h - 1):
        top, bottom = data[i].astype(np.float64), data[i + 1].astype(np.float64)
        for a, wa in zip(s, gw, strict=True):
            theta = (i + a) * dt
            row = (1 - a) * top + a * bottom  # (W, 3) along θ
            for b, wb in zip(s, gw, strict=True):
                phi = 2.0 * math.pi * (np.arange(w) + 0.5 + b) / w
                value = (1 - b) * row + b * row[nxt]
                d = np.stack([np.sin(phi) * math.sin(theta), np.full(w, math.cos(theta)),
                              -np.cos(phi) * math.sin(theta)], axis=1)
                kernel = np.maximum(d @ local_axes.T, 0.0)  # (W, N)
                out += (wa * wb * dt * dp * math.sin(theta)) * (kernel.T @ value)
    return out
