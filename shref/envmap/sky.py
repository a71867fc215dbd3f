"""Built-in procedural skies: a sun disk over a gradient sky, with exact SH coefficients.

World frame: Mitsuba's, **+Y up**. A sun at elevation e and azimuth a (degrees) points at

    s = (sin a · cos e, sin e, -cos a · cos e),

so the azimuth is Mitsuba's lat-long longitude: a = 360° · u of the ``envmap`` emitter,
a = 0 looks along -Z (u = 0), a = 90° along +X (u = 1/4), a = 180° along +Z.

The radiance is L(ω) = L_sky(ω_y) + L_s · 1[s·ω ≥ cos α]:

* the **sun** is a uniform disk (spherical cap) of angular radius α and radiance L_s, or
  equivalently of irradiance E = 2π (1 - cos α) L_s at normal incidence; the ground does
  not hide it (it is a test light, not a physical sky);
* the **sky** depends on the height y = ω_y only: L_sky = horizon + (zenith - horizon) · y
  for y >= 0 and ``ground`` for y < 0 (a linear gradient and a constant ground colour,
  discontinuous at the horizon unless ground = horizon).

Both parts are zonal, so their SH coefficients follow from the Funk–Hecke theorem,
c_lm = 2π g_l Y_lm(axis) with g_l = ∫ g(x) P_l(x) dx [1]_:

* sun cap (axis s): g_l = L_s ∫_{cos α}^1 P_l = L_s (P_{l-1} - P_{l+1})(cos α)/(2l+1),
  evaluated without cancellation as L_s sin²α · P_l'(cos α)/(l(l+1)) (the Legendre
  equation integrated from cos α to 1), and L_s (1 - cos α) for l = 0;
* sky (axis +Y): the piecewise polynomial is integrated against P_l by Gauss–Legendre on
  each side of the horizon with enough nodes to be exact.

Evaluating Y_lm at the axis is the same as rotating the zonal series c_l0 = 2π g_l
√((2l+1)/4π) to it (the addition theorem); the tests check both.

Mitsuba cannot render a disk smaller than a lat-long cell from point samples, so
:meth:`SunSkyEnvMap.to_latlong` bakes it with :func:`bake_latlong`, which conserves the
sun's power exactly (see there).

References
----------
.. [1] R. Ramamoorthi and P. Hanrahan, "On the relationship between radiance and
       irradiance", JOSA A 18(10), 2001 (Funk–Hecke for zonal lights).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from ..errors import ShrefInputError
from ..sh.basis import real_sh
from .analytic import AnalyticEnvMap
from .latlong import LatLongEnvMap, latlong_directions, latlong_uv

__all__ = [
    "SunCap",
    "SunSkyEnvMap",
    "bake_latlong",
    "cap_legendre_integrals",
    "direction_from_angles",
    "sky_legendre_integrals",
    "sun_disk_map",
    "sun_sky_map",
    "node_solid_angles",
    "DEFAULT_SUN_RADIUS_DEG",
]

#: Mitsuba's ``sunsky`` default aperture 0.5358° halved: the Sun's mean angular radius.
DEFAULT_SUN_RADIUS_DEG = 0.5 * 0.5358

_UP = np.array([0.0, 1.0, 0.0])


def direction_from_angles(elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    """World unit vector of elevation/azimuth in degrees (see the module docstring)."""
    e = math.radians(elevation_deg)
    a = math.radians(azimuth_deg)
    return np.array([math.sin(a) * math.cos(e), math.sin(e), -math.cos(a) * math.cos(e)])


def _legendre_and_derivative(x: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    """P_l(x) and P_l'(x) for l = 0..order+1 by the stable three-term recurrences."""
    p = np.zeros(order + 2)
    dp = np.zeros(order + 2)
    p[0] = 1.0
    if order + 1 >= 1:
        p[1] = x
        dp[1] = 1.0
    for l in range(1, order + 1):  # noqa: E741
        p[l + 1] = ((2 * l + 1) * x * p[l] - l * p[l - 1]) / (l + 1)
        dp[l + 1] = dp[l - 1] + (2 * l + 1) * p[l]  # P'_{l+1} = P'_{l-1} + (2l+1) P_l
    return p, dp


def cap_legendre_integrals(one_minus_cos: float, order: int) -> np.ndarray:
    """I_l = ∫_{cos α}^1 P_l(x) dx for l = 0..order, accurate for tiny α.

    Takes 1 - cos α (= 2 sin²(α/2), which keeps its precision when α -> 0).
    I_0 = 1 - cos α; I_l = sin²α P_l'(cos α)/(l(l+1)), equal to
    (P_{l-1} - P_{l+1})(cos α)/(2l+1) but free of its cancellation when α -> 0.
    """
    q = float(one_minus_cos)
    c = 1.0 - q
    sin2 = max(0.0, q * (2.0 - q))
    _, dp = _legendre_and_derivative(c, order)
    out = np.empty(order + 1)
    out[0] = q
    ls = np.arange(1, order + 1)
    out[1:] = sin2 * dp[1 : order + 1] / (ls * (ls + 1))
    return out


def sky_legendre_integrals(zenith, horizon, ground, order: int) -> np.ndarray:
    """g_l = ∫_{-1}^1 L_sky(x) P_l(x) dx per channel, (order+1, 3), exact.

    L_sky(x) = horizon + (zenith - horizon) x on [0, 1], ground on [-1, 0): polynomials
    of degree <= order + 1 on each half, integrated exactly by Gauss–Legendre with
    order/2 + 2 nodes per half.
    """
    zenith, horizon, ground = (np.asarray(v, dtype=np.float64) for v in (zenith, horizon, ground))
    t, w = np.polynomial.legendre.leggauss(order // 2 + 2)
    x_up = 0.5 * (t + 1.0)  # nodes on [0, 1]
    w_half = 0.5 * w
    p_up = np.polynomial.legendre.legvander(x_up, order)  # (n, order+1): P_l(x)
    p_down = np.polynomial.legendre.legvander(-x_up, order)
    sky = horizon[None, :] + (zenith - horizon)[None, :] * x_up[:, None]  # (n, 3)
    return (p_up * w_half[:, None]).T @ sky + np.outer((p_down * w_half[:, None]).sum(0), ground)


def _zonal_coefficients(axis: np.ndarray, g: np.ndarray) -> np.ndarray:
    """c_lm = 2π g_l Y_lm(axis): ((L+1)², C) from per-band integrals g (L+1, C)."""
    order = g.shape[0] - 1
    y = real_sh(np.asarray(axis, dtype=np.float64), order)
    bands = np.repeat(np.arange(order + 1), 2 * np.arange(order + 1) + 1)
    return 2.0 * math.pi * y[:, None] * g[bands]


@dataclasses.dataclass(frozen=True)
class SunCap:
    """A uniform disk on the sky: radiance ``radiance`` where ``1 - direction·ω <= one_minus_cos``.

    The radius is held as 1 - cos α, which stays accurate for tiny disks.
    ``above_horizon`` keeps only the part with ω_y >= 0 (a sun setting behind the ground).
    """

    direction: np.ndarray
    one_minus_cos: float
    radiance: np.ndarray
    above_horizon: bool = False

    def solid_angle(self) -> float:
        """2π (1 - cos α), the whole cap (ignoring ``above_horizon``)."""
        return 2.0 * math.pi * self.one_minus_cos


def node_solid_angles(width: int, height: int) -> np.ndarray:
    """∫ ψ_ij dΩ per row (H,): the solid angle of a node's bilinear hat function.

    ψ_ij = Λ_i(θ) Φ_j(φ), the bilinear weight of node (i, j); ∫ Φ_j dφ = 2π/W and
    ∫ Λ_i sin θ dθ has the closed form below (the hat is linear on each side of θ_i).
    """
    h = math.pi / (height - 1)
    theta = np.arange(height) * h

    def side(a, b, up):  # ∫_a^b hat sin t dt, hat rising from a to b if up else falling
        # ∫ (t - a)/h sin t dt = [-(t - a) cos t + sin t]/h
        if up:
            return (-(b - a) * np.cos(b) + np.sin(b) - np.sin(a)) / h
        return ((b - a) * np.cos(a) - np.sin(b) + np.sin(a)) / h

    w = np.zeros(height)
    w[1:] += side(theta[:-1], theta[1:], True)
    w[:-1] += side(theta[:-1], theta[1:], False)
    return w * (2.0 * math.pi / width)


def _scatter_bilinear(directions, values, width, height) -> np.ndarray:
    """Σ over samples of value · ψ_n(ω): samples spread on their 4 nodes; (H, W, C)."""
    u, v = latlong_uv(directions)
    x = u * width - 0.5
    j0 = np.floor(x)
    tx = x - j0
    j0 = j0.astype(np.int64) % width
    j1 = (j0 + 1) % width
    y = v * (height - 1)
    i0 = np.clip(np.floor(y).astype(np.int64), 0, height - 2)
    ty = y - i0
    out = np.zeros((height * width, values.shape[1]))
    for ii, jj, wgt in ((i0, j0, (1 - tx) * (1 - ty)), (i0, j1, tx * (1 - ty)),
                        (i0 + 1, j0, (1 - tx) * ty), (i0 + 1, j1, tx * ty)):
        idx = ii * width + jj
        for c in range(values.shape[1]):
            out[:, c] += np.bincount(idx, weights=wgt * values[:, c], minlength=height * width)
    return out.reshape(height, width, values.shape[1])


def _cap_samples(cap: SunCap, n_radial: int = 48, n_around: int = 96):
    """Directions and solid-angle weights of a product rule on a cap.

    Gauss–Legendre in 1 - cos ρ (the area variable) times uniform in the angle around the
    axis: the weights sum to the cap's solid angle exactly, and the rule integrates the
    piecewise-bilinear hat functions to O(spacing²) at their kinks.
    """
    t, w = np.polynomial.legendre.leggauss(n_radial)
    one_minus_c = cap.one_minus_cos
    q = 0.5 * (t + 1.0) * one_minus_c  # 1 - cos ρ
    wq = 0.5 * w * one_minus_c
    cos_r = 1.0 - q
    sin_r = np.sqrt(q * (2.0 - q))
    beta = 2.0 * math.pi * (np.arange(n_around) + 0.5) / n_around
    s = np.asarray(cap.direction, dtype=np.float64)
    s = s / np.linalg.norm(s)
    helper = np.array([1.0, 0.0, 0.0]) if abs(s[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    e1 = np.cross(s, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(s, e1)
    ring = np.cos(beta)[:, None] * e1 + np.sin(beta)[:, None] * e2  # (B, 3)
    d = cos_r[:, None, None] * s + sin_r[:, None, None] * ring[None]
    wts = np.repeat(wq * (2.0 * math.pi / n_around), n_around)
    d = d.reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return d, wts


def _horizon_rows(height: int) -> list[int]:
    """Rows whose hat support contains the horizon θ = π/2 in its interior."""
    h = math.pi / (height - 1)
    return [i for i in range(height)
            if (i - 1) * h < math.pi / 2 - 1e-12 and math.pi / 2 + 1e-12 < (i + 1) * h]


def _hat_average_rows(function, rows, width, height, n_gauss: int = 8) -> dict:
    """Hat-weighted averages ∫ f ψ_ij / ∫ ψ_ij for every node of the given rows.

    Gauss–Legendre on each smooth piece of the hat's support (split at θ_i and π/2) in θ,
    and on each side of φ_j in φ: exact to rounding for the piecewise-polynomial weights,
    and accurate for a function smooth on each side of the horizon.
    """
    t, w = np.polynomial.legendre.leggauss(n_gauss)
    h = math.pi / (height - 1)
    dphi = 2.0 * math.pi / width
    # φ offsets from the node and their hat weights (two cells)
    off = np.concatenate([(0.5 * (t + 1.0) - 1.0) * dphi, 0.5 * (t + 1.0) * dphi])
    woff = np.concatenate([0.5 * w * dphi * (1 - np.abs(off[:n_gauss]) / dphi),
                           0.5 * w * dphi * (1 - np.abs(off[n_gauss:]) / dphi)])
    phi_nodes = dphi * (np.arange(width) + 0.5)
    out = {}
    for i in rows:
        theta_i = i * h
        cuts = sorted({max(0.0, theta_i - h), theta_i, min(math.pi, theta_i + h)}
                      | ({math.pi / 2} if abs(theta_i - math.pi / 2) < h else set()))
        th, wth = [], []
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            x = a + 0.5 * (t + 1.0) * (b - a)
            th.append(x)
            wth.append(0.5 * w * (b - a) * (1 - np.abs(x - theta_i) / h) * np.sin(x))
        th = np.concatenate(th)
        wth = np.concatenate(wth)
        phi = phi_nodes[:, None, None] + off[None, None, :]  # (W, 1, P)
        st = np.sin(th)[None, :, None]
        ct = np.broadcast_to(np.cos(th)[None, :, None], (width, th.size, off.size))
        d = np.stack([np.sin(phi) * st, ct, -np.cos(phi) * st], axis=-1).reshape(-1, 3)
        f = np.asarray(function(d), dtype=np.float64).reshape(width, th.size, off.size, -1)
        wt = wth[:, None] * woff[None, :]
        out[i] = np.einsum("wtpc,tp->wc", f, wt) / wt.sum()
    return out


def bake_latlong(smooth: Callable[[np.ndarray], np.ndarray], width: int, *,
                 caps: tuple[SunCap, ...] = ()) -> np.ndarray:
    """Node values (H, W, 3), H = W/2 + 1, of a Mitsuba lat-long map of sky + sun disks.

    The scheme, node by node (ψ_n is node n's bilinear hat function, the weight with
    which Mitsuba's interpolation spreads the node's value; Σ_n ψ_n = 1):

    * ``smooth`` (smooth on each side of the horizon, world +Y up) is point-sampled at
      the nodes, except on the rows whose hat support straddles the horizon, where the
      node takes the hat-weighted average ∫ f ψ_n / ∫ ψ_n (so the sky/ground step does
      not leak power);
    * each :class:`SunCap` adds, at every node its disk touches, its hat-weighted
      average ∫_cap L ψ_n dΩ / ∫ ψ_n dΩ, computed with the product rule of
      :func:`_cap_samples`. Since Σ_n ψ_n = 1 the baked disk's power is exactly the
      rule's ∫_cap L dΩ = L · 2π (1 - cos α) (less the part below the horizon for a
      cap with ``above_horizon``), however small the disk is against the cells.

    The bilinear map Mitsuba renders then has the disk's power and centroid; its
    shape is spread over the 2x2 nodes around it (≈ 2 cells, 0.7° at W = 1024).
    """
    if width < 4 or width % 2:
        raise ShrefInputError(f"lat-long width must be an even number >= 4, got {width}")
    height = width // 2 + 1
    d = latlong_directions(width, height).reshape(-1, 3)
    data = np.asarray(smooth(d), dtype=np.float64).reshape(height, width, 3).copy()
    for i, row in _hat_average_rows(smooth, _horizon_rows(height), width, height).items():
        data[i] = row
    if caps:
        area = node_solid_angles(width, height)[:, None, None]
        for cap in caps:
            dirs, wts = _cap_samples(cap)
            if cap.above_horizon:
                keep = dirs[:, 1] >= 0.0
                dirs, wts = dirs[keep], wts[keep]
            if dirs.shape[0] == 0:
                continue
            vals = wts[:, None] * np.asarray(cap.radiance, dtype=np.float64)[None, :]
            data += _scatter_bilinear(dirs, vals, width, height) / area
    return data


@dataclasses.dataclass(eq=False)
class SunSkyEnvMap(AnalyticEnvMap):
    """:class:`AnalyticEnvMap` of a gradient sky plus a sun disk (see the module docstring).

    ``to_latlong`` bakes with :func:`bake_latlong` (power-conserving for the disk)
    instead of point sampling.
    """

    sky: Callable[[np.ndarray], np.ndarray] | None = None
    sun: SunCap | None = None

    def to_latlong(self) -> LatLongEnvMap:
        if self._latlong is None:
            def smooth(d):
                if self.sky is None:
                    return np.zeros((d.shape[0], 3))
                return self.sky(d)

            caps = () if self.sun is None else (self.sun,)
            data = bake_latlong(smooth, self.latlong_width, caps=caps)
            self._latlong = LatLongEnvMap(data.astype(np.float32), name=self.name,
                                          source=self.source)
        return self._latlong

    def describe(self) -> dict:
        return {**super().describe(), "frame": "Mitsuba world, +Y up",
                "azimuth": "degrees, 360*u of Mitsuba's lat-long: 0 along -Z, 90 along +X",
                "baking": "sky point-sampled at nodes (hat averages on horizon rows); sun "
                          "disk as hat-weighted averages over its footprint (power exact)"}


def _rgb(value, what: str) -> np.ndarray:
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=np.float64), (3,)).copy()
    except (ValueError, TypeError):
        raise ShrefInputError(
            f"{what} must be a number or 3 numbers (RGB), got {value!r}") from None
    if not np.all(np.isfinite(arr)) or np.any(arr < 0):
        raise ShrefInputError(f"{what} must be finite and >= 0, got {arr.tolist()}")
    return arr


def _number(value, what: str) -> float:
    if isinstance(value, (list, tuple, np.ndarray)) or isinstance(value, (bool, str)):
        raise ShrefInputError(f"{what} must be one number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ShrefInputError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(out):
        raise ShrefInputError(f"{what} must be finite, got {value!r}")
    return out


def _width(value) -> int:
    w = _number(value, "width")
    if w != int(w) or int(w) < 4 or int(w) % 2:
        raise ShrefInputError(f"width must be an even integer >= 4, got {value!r}")
    return int(w)


def _sun(elevation, azimuth, radius, irradiance, radiance) -> tuple[SunCap, dict]:
    elevation = _number(elevation, "elevation")
    azimuth = _number(azimuth, "azimuth")
    radius = _number(radius, "radius")
    if not -90.0 <= elevation <= 90.0:
        raise ShrefInputError(f"elevation must be within [-90, 90] degrees, got {elevation}")
    if not 0.0 < radius <= 90.0:
        raise ShrefInputError(f"radius (sun's angular radius) must be in (0, 90] degrees, "
                              f"got {radius}")
    if irradiance is not None and radiance is not None:
        raise ShrefInputError("give the sun's irradiance or its radiance, not both")
    alpha = math.radians(radius)
    one_minus_c = 2.0 * math.sin(0.5 * alpha) ** 2  # 1 - cos α without cancellation
    if radiance is not None:
        l_sun = _rgb(radiance, "radiance")
    else:
        e = _rgb(10.0 if irradiance is None else irradiance, "irradiance")
        l_sun = e / (2.0 * math.pi * one_minus_c)
    cap = SunCap(direction_from_angles(elevation, azimuth), one_minus_c, l_sun)
    params = {"elevation_deg": elevation, "azimuth_deg": azimuth, "radius_deg": radius,
              "sun_radiance": l_sun.tolist(),
              "sun_irradiance_normal": (l_sun * 2.0 * math.pi * one_minus_c).tolist()}
    return cap, params


def _cap_function(cap: SunCap):
    s = cap.direction

    def f(d):  # |ω - s|² = 2 (1 - s·ω), accurate near the disk where 1 - s·ω is tiny
        inside = ((d - s) ** 2).sum(axis=1) <= 2.0 * cap.one_minus_cos
        return inside[:, None] * cap.radiance[None, :]
    return f


def _cap_coefficients(cap: SunCap, order: int) -> np.ndarray:
    g = np.outer(cap_legendre_integrals(cap.one_minus_cos, order), cap.radiance)
    return _zonal_coefficients(cap.direction, g)


def sun_disk_map(*, elevation=45.0, azimuth=0.0, radius=DEFAULT_SUN_RADIUS_DEG,
                 irradiance=None, radiance=None, width=1024) -> SunSkyEnvMap:
    """A lone sun disk on a black sky ("small sun" test map).

    Parameters
    ----------
    elevation, azimuth
        Sun direction in degrees (module docstring: +Y up, azimuth = 360° u).
    radius
        Angular radius α in degrees, in (0, 90].
    irradiance, radiance
        The disk's irradiance at normal incidence E (default 10 per channel) or its
        radiance L_s = E / (2π (1 - cos α)); one number or RGB. Give at most one.
    width
        Width of the baked Mitsuba lat-long (height width/2 + 1).
    """
    cap, params = _sun(elevation, azimuth, radius, irradiance, radiance)
    width = _width(width)
    f = _cap_function(cap)
    return SunSkyEnvMap(f, band_limit=None,
                        exact_coefficients=lambda order: _cap_coefficients(cap, order),
                        latlong_width=width, name="sun_disk",
                        source=(f"builtin:sun_disk elevation={params['elevation_deg']} "
                                f"azimuth={params['azimuth_deg']} radius={params['radius_deg']}"),
                        parameters=params, sky=None, sun=cap)


def sun_sky_map(*, elevation=45.0, azimuth=0.0, radius=DEFAULT_SUN_RADIUS_DEG,
                irradiance=None, radiance=None, zenith=(0.25, 0.45, 0.9),
                horizon=(0.8, 0.85, 0.95), ground=(0.3, 0.27, 0.24),
                width=1024) -> SunSkyEnvMap:
    """A sun disk over a gradient sky and a constant ground (module docstring).

    Parameters
    ----------
    elevation, azimuth, radius, irradiance, radiance
        The sun, as in :func:`sun_disk_map` (default E = 10 per channel at normal
        incidence; the default sky gives 1.4, 1.8, 2.9 on an upward normal).
    zenith, horizon, ground
        Sky radiance at the zenith and at the horizon (linear in ω_y between them), and
        the ground's radiance below the horizon; one number or RGB, >= 0.
    width
        Width of the baked Mitsuba lat-long (height width/2 + 1).
    """
    cap, params = _sun(elevation, azimuth, radius, irradiance, radiance)
    width = _width(width)
    zen, hor, gnd = _rgb(zenith, "zenith"), _rgb(horizon, "horizon"), _rgb(ground, "ground")

    def sky(d):
        y = d[:, 1:2]
        return np.where(y >= 0.0, hor + (zen - hor) * y, gnd)

    sun_f = _cap_function(cap)

    def exact(order):
        return (_zonal_coefficients(_UP, sky_legendre_integrals(zen, hor, gnd, order))
                + _cap_coefficients(cap, order))

    params = {**params, "zenith": zen.tolist(), "horizon": hor.tolist(), "ground": gnd.tolist()}
    return SunSkyEnvMap(lambda d: sky(d) + sun_f(d), band_limit=None, exact_coefficients=exact,
                        latlong_width=width, name="sun_sky",
                        source=(f"builtin:sun_sky elevation={params['elevation_deg']} "
                                f"azimuth={params['azimuth_deg']} radius={params['radius_deg']}"),
                        parameters=params, sky=sky, sun=cap)
