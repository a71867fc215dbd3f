"""Cube maps: six square faces, radiance piecewise constant per texel (nearest texel).

Canonical face orientation (the OpenGL cube-map convention, MANIFEST 'footprint_court'):
faces in the order ``px, nx, py, ny, pz, nz`` (:data:`FACE_NAMES`), each an N×N image
with rows top-down. Texel (row, col) has face coordinates (a, b) (``a`` grows with the
column, ``b`` with the row) and the local direction o + a·e_a + b·e_b, normalised:

====  ===============  ======================
face  direction        (o, e_a, e_b)
====  ===============  ======================
px    ( 1, -b, -a)     +X, -Z, -Y
nx    (-1, -b,  a)     -X, +Z, -Y
py    ( a,  1,  b)     +Y, +X, +Z
ny    ( a, -1, -b)     -Y, +X, -Z
pz    ( a, -b,  1)     +Z, +X, -Y
nz    (-a, -b, -1)     -Z, -X, -Y
====  ===============  ======================

Texel grids (``grid=``):

* ``"centres"`` (default; OpenGL, glTF): texel k covers a ∈ [2k/N - 1, 2(k+1)/N - 1];
* ``"corners"`` (OpenEXR CUBE): texel *nodes* at a = 2k/(N-1) - 1, so the outermost
  texels lie on the face edges (and repeat on the neighbouring face); texel k covers the
  half-way points to its neighbours, clipped to [-1, 1] (edge texels are half texels).

The radiance in world directions is L_world(ω) = L_local(to_worldᵀ ω), with L_local the
texel whose region contains the direction (nearest texel).

Quadrature (:meth:`CubeEnvMap.project_quadrature`) integrates this piecewise-constant
function: c_k = Σ_t L_t ∫_t Y_k dΩ. Each texel integral uses an n×n Gauss–Legendre rule
in (a, b) with the gnomonic Jacobian dΩ = da db / (1 + a² + b²)^{3/2}, and its weights
are rescaled to sum to the texel's **exact** solid angle
Ω = F(a₁,b₁) - F(a₀,b₁) - F(a₁,b₀) + F(a₀,b₀), F(a, b) = atan(ab / √(1 + a² + b²)), so
constants are integrated exactly. The integrand is analytic on the texel; n is chosen,
like :func:`shref.sh.quadrature._gauss_nodes_per_cell`, so that the Gauss remainder
estimate (ω h/2)^{2n}/(2n)! with ω = L + 3 (band L plus the Jacobian's power) and
h = the widest texel in face units is below 1e-12 relative to Ω·max|Y|; the test
checks the result against a 12×12-point reference. The kernel runs in Dr.Jit (LLVM or
CUDA); :func:`project_cube_numpy` is the same rule in numpy, for tests.

Mitsuba cannot render a cube map: :meth:`CubeEnvMap.to_latlong` point-samples it (nearest
texel) at the nodes of a Mitsuba lat-long map of width 4N and height 2N + 1. Its node
spacing, π/(2N) ≈ 1.57/N rad, is finer than the texels at the face centres (2/N rad) and
coarser than those at the face corners (≈ 0.9/N rad). That resampled map is what a
reference render sees: ``mitsuba_is_exact`` is False.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..sh.basis import coefficient_count, real_sh, real_sh_drjit
from .base import EnvMap, as_frame
from .latlong import LatLongEnvMap, latlong_directions

__all__ = [
    "CubeEnvMap",
    "FACE_NAMES",
    "FACE_AXES",
    "GRIDS",
    "texel_edges",
    "texel_nodes",
    "face_directions",
    "direction_to_face",
    "rectangle_solid_angle",
    "texel_solid_angles",
    "gauss_points",
    "project_cube_numpy",
    "project_cube_drjit",
]

FACE_NAMES = ("px", "nx", "py", "ny", "pz", "nz")
#: (6, 3, 3): per face the rows o, e_a, e_b of the table above.
FACE_AXES = np.array([
    [[1, 0, 0], [0, 0, -1], [0, -1, 0]],
    [[-1, 0, 0], [0, 0, 1], [0, -1, 0]],
    [[0, 1, 0], [1, 0, 0], [0, 0, 1]],
    [[0, -1, 0], [1, 0, 0], [0, 0, -1]],
    [[0, 0, 1], [1, 0, 0], [0, -1, 0]],
    [[0, 0, -1], [-1, 0, 0], [0, -1, 0]],
], dtype=np.float64)
FACE_AXES.setflags(write=False)
GRIDS = ("centres", "corners")
#: Target of the per-texel Gauss remainder estimate (relative to Ω·max|Y|).
_TEXEL_TOLERANCE = 1e-12


def texel_nodes(n: int, grid: str = "centres") -> np.ndarray:
    """Face coordinate of each texel's sample point (texel centre or node), (n,)."""
    if grid == "centres":
        return (2.0 * np.arange(n) + 1.0) / n - 1.0
    if grid == "corners":
        return 2.0 * np.arange(n) / (n - 1) - 1.0
    raise ValueError(f"grid must be one of {GRIDS}, got {grid!r}")


def texel_edges(n: int, grid: str = "centres") -> np.ndarray:
    """Boundaries (n+1,) of the texels in face coordinates, from -1 to 1."""
    if grid == "centres":
        return 2.0 * np.arange(n + 1) / n - 1.0
    nodes = texel_nodes(n, grid)
    return np.concatenate([[-1.0], 0.5 * (nodes[1:] + nodes[:-1]), [1.0]])


def face_directions(face: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unit local directions (..., 3) of face coordinates (a, b) on ``face``."""
    o, ea, eb = FACE_AXES[face]
    d = o + np.asarray(a)[..., None] * ea + np.asarray(b)[..., None] * eb
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def direction_to_face(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(face index, a, b) of local directions (N, 3): the major axis picks the face."""
    d = np.asarray(d, dtype=np.float64).reshape(-1, 3)
    axis = np.argmax(np.abs(d), axis=1)
    negative = d[np.arange(len(d)), axis] < 0
    face = 2 * axis + negative
    o, ea, eb = FACE_AXES[face, 0], FACE_AXES[face, 1], FACE_AXES[face, 2]
    depth = np.einsum("ij,ij->i", d, o)
    a = np.einsum("ij,ij->i", d, ea) / depth
    b = np.einsum("ij,ij->i", d, eb) / depth
    return face, np.clip(a, -1.0, 1.0), np.clip(b, -1.0, 1.0)


def _corner(a, b):
    return np.arctan(a * b / np.sqrt(1.0 + a * a + b * b))


def rectangle_solid_angle(a0, a1, b0, b1) -> np.ndarray:
    """Exact solid angle of the face rectangle [a0, a1] × [b0, b1] (any face)."""
    return _corner(a1, b1) - _corner(a0, b1) - _corner(a1, b0) + _corner(a0, b0)


def texel_solid_angles(n: int, grid: str = "centres") -> np.ndarray:
    """Exact solid angle (n, n) of each texel [row, col] (the same on every face)."""
    e = texel_edges(n, grid)
    return rectangle_solid_angle(e[None, :-1], e[None, 1:], e[:-1, None], e[1:, None])


def gauss_points(n: int, order: int, grid: str = "centres") -> int:
    """Gauss–Legendre points per texel axis meeting the estimate in the module docstring."""
    h = float(np.max(np.diff(texel_edges(n, grid))))
    x = (order + 3) * h / 2.0
    k = 1
    while (2 * k) * math.log(max(x, 1e-300)) - math.lgamma(2 * k + 1) > math.log(_TEXEL_TOLERANCE):
        k += 1
    return k


def _sub_rule(points: int):
    t, g = np.polynomial.legendre.leggauss(points)
    return 0.5 * (t + 1.0), 0.5 * g


def project_cube_numpy(faces: np.ndarray, to_world: np.ndarray, order: int, *,
                       grid: str = "centres", points: int | None = None) -> np.ndarray:
    """Reference quadrature of :class:`CubeEnvMap` in numpy (float64); ((L+1)², 3)."""
    n = faces.shape[1]
    points = points or gauss_points(n, order, grid)
    t, g = _sub_rule(points)
    e = texel_edges(n, grid)
    omega = texel_solid_angles(n, grid)
    out = np.zeros((coefficient_count(order), faces.shape[3]))
    a0, a1 = e[None, :-1], e[None, 1:]
    b0, b1 = e[:-1, None], e[1:, None]
    for f in range(6):
        basis = np.zeros((n, n, coefficient_count(order)))
        wsum = np.zeros((n, n))
        for ti, gi in zip(t, g, strict=True):
            for tj, gj in zip(t, g, strict=True):
                a = np.broadcast_to(a0 + ti * (a1 - a0), (n, n))
                b = np.broadcast_to(b0 + tj * (b1 - b0), (n, n))
                w = gi * gj * (a1 - a0) * (b1 - b0) / (1.0 + a * a + b * b) ** 1.5
                d = face_directions(f, a, b) @ np.asarray(to_world).T
                basis += real_sh(d, order) * w[..., None]
                wsum += w
        basis *= (omega / wsum)[..., None]
        out += np.einsum("rck,rcz->kz", basis, faces[f].astype(np.float64))
    return out


#: Upper bound on the per-lane partial sums kept by the kernel (float64 values): lanes x
#: 3(L+1)² <= this, i.e. <= 64 MB, whatever the face size and order.
_MAX_PARTIAL_SUMS = 8 * 1024 * 1024


def project_cube_drjit(faces: np.ndarray, to_world: np.ndarray, order: int, *,
                       grid: str = "centres", points: int | None = None) -> np.ndarray:
    """The quadrature of :func:`project_cube_numpy` as one Dr.Jit kernel (float64 sums).

    Each lane walks a run of consecutive texels (outer Dr.Jit loop); per texel an inner
    loop over the n×n sub-points evaluates the basis in world directions, the weights
    are rescaled to the exact texel solid angle, and texel RGB × basis integral is added
    to the lane's 3(L+1)² float64 sums. The run length keeps lanes × 3(L+1)² below
    :data:`_MAX_PARTIAL_SUMS`; the lanes' sums are added in numpy in a fixed order, so the
    result is deterministic. Texels, edges, solid angles, the rule and the frame are
    arrays or opaque, so new pixels, frames or sizes reuse the compiled kernel (one per
    order).
    """
    import drjit as dr

    from .._backend import array_namespace

    ns = array_namespace()
    n = faces.shape[1]
    points = points or gauss_points(n, order, grid)
    t, g = _sub_rule(points)
    f64, u32 = ns.Float64, ns.UInt32
    k_count = coefficient_count(order)
    total = 6 * n * n
    run = max(1, -(-total * 3 * k_count // _MAX_PARTIAL_SUMS))
    lanes = -(-total // run)
    texels = ns.Float32(np.ascontiguousarray(faces[..., :3], dtype=np.float32).ravel())
    edges = f64(texel_edges(n, grid))
    omega = f64(texel_solid_angles(n, grid).ravel())
    axes = f64(FACE_AXES.ravel())
    frame = f64(np.asarray(to_world, dtype=np.float64).ravel())
    m = [dr.gather(f64, frame, u32(k)) for k in range(9)]
    sub_t = f64(np.repeat(t, points))  # sub-point s = (i, j): a at t_i, b at t_j
    sub_u = f64(np.tile(t, points))
    sub_w = f64(np.outer(g, g).ravel())
    count = dr.opaque(u32, points * points)
    nn = dr.opaque(u32, n)
    end_all = dr.opaque(u32, total)
    first = dr.arange(u32, lanes) * dr.opaque(u32, run)
    last = dr.minimum(first + dr.opaque(u32, run), end_all)

    def texel_cond(i, *_):
        return i < last

    def texel_body(i, *sums):
        col = i % nn
        row = (i // nn) % nn
        face = i // (nn * nn)
        a0, a1 = dr.gather(f64, edges, col), dr.gather(f64, edges, col + 1)
        b0, b1 = dr.gather(f64, edges, row), dr.gather(f64, edges, row + 1)
        ax = [dr.gather(f64, axes, face * 9 + k) for k in range(9)]

        def sub_cond(s, *_):
            return s < count

        def sub_body(s, wsum, *acc):
            ti, tj = dr.gather(f64, sub_t, s), dr.gather(f64, sub_u, s)
            a = a0 + ti * (a1 - a0)
            b = b0 + tj * (b1 - b0)
            inv = dr.rsqrt(1.0 + a * a + b * b)
            w = dr.gather(f64, sub_w, s) * (a1 - a0) * (b1 - b0) * inv * inv * inv
            lx = (ax[0] + a * ax[3] + b * ax[6]) * inv
            ly = (ax[1] + a * ax[4] + b * ax[7]) * inv
            lz = (ax[2] + a * ax[5] + b * ax[8]) * inv
            ys = real_sh_drjit(m[0] * lx + m[1] * ly + m[2] * lz,
                               m[3] * lx + m[4] * ly + m[5] * lz,
                               m[6] * lx + m[7] * ly + m[8] * lz, order)
            return (s + 1, wsum + w, *[dr.fma(w, yk, ak) for yk, ak in zip(ys, acc, strict=True)])

        state = dr.while_loop((u32(0), f64(0.0), *[f64(0.0) for _ in range(k_count)]),
                              sub_cond, sub_body, label="shref_cube_subpoints")
        scale = dr.gather(f64, omega, row * nn + col) / state[1]
        out = list(sums)
        for c in range(3):
            value = f64(dr.gather(ns.Float32, texels, i * 3 + c)) * scale
            for k, ak in enumerate(state[2:]):
                out[c * k_count + k] = dr.fma(value, ak, out[c * k_count + k])
        return (i + 1, *out)

    state = dr.while_loop((u32(first), *[f64(0.0) for _ in range(3 * k_count)]),
                          texel_cond, texel_body, label="shref_cube_texels")
    sums = state[1:]
    dr.eval(*sums)
    totals = np.stack([np.asarray(v, dtype=np.float64).sum() for v in sums])
    return totals.reshape(3, k_count).T


@dataclasses.dataclass(eq=False)
class CubeEnvMap(EnvMap):
    """Six square faces in the canonical orientation (module docstring), nearest texel.

    Parameters
    ----------
    faces
        float32 (6, N, N, 3), faces ``px, nx, py, ny, pz, nz``, linear Rec.709 radiance.
    to_world
        3x3 orthogonal map from the canonical local frame to Mitsuba's world.
    grid
        ``"centres"`` or ``"corners"`` (see the module docstring).
    """

    faces: np.ndarray
    to_world: np.ndarray = dataclasses.field(default_factory=lambda: np.eye(3))
    grid: str = "centres"
    name: str = "cube"
    source: str = "array"

    mitsuba_is_exact = False

    def __post_init__(self):
        faces = np.ascontiguousarray(self.faces, dtype=np.float32)
        if faces.ndim != 4 or faces.shape[0] != 6 or faces.shape[1] != faces.shape[2] \
                or faces.shape[3] != 3 or faces.shape[1] < 1:
            raise ValueError(f"cube faces must have shape (6, N, N, 3), got {faces.shape}")
        if self.grid not in GRIDS:
            raise ValueError(f"grid must be one of {GRIDS}, got {self.grid!r}")
        if self.grid == "corners" and faces.shape[1] < 2:
            raise ValueError("a 'corners' grid needs faces of at least 2x2 texels")
        faces.setflags(write=False)
        self.faces = faces
        self.to_world = as_frame(self.to_world, what="to_world")
        self._latlong = None

    @property
    def size(self) -> int:
        return self.faces.shape[1]

    def local_radiance(self, local: np.ndarray) -> np.ndarray:
        """Nearest-texel radiance (N, 3) float64 at unit local directions."""
        face, a, b = direction_to_face(local)
        inner = texel_edges(self.size, self.grid)[1:-1]
        col = np.searchsorted(inner, a, side="right")
        row = np.searchsorted(inner, b, side="right")
        return self.faces[face, row, col].astype(np.float64)

    def radiance(self, directions: np.ndarray) -> np.ndarray:
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        return self.local_radiance(d @ self.to_world)

    def project_quadrature(self, order: int, *, backend: str = "drjit",
                           points: int | None = None):
        """Radiance SH coefficients of the nearest-texel function (module docstring)."""
        from ..sh.coefficients import SHCoefficients

        impl = {"drjit": project_cube_drjit, "numpy": project_cube_numpy}
        if backend not in impl:
            raise ValueError(f"unknown backend {backend!r}; choose one of {sorted(impl)}")
        points = points or gauss_points(self.size, order, self.grid)
        c = impl[backend](self.faces, self.to_world, order, grid=self.grid, points=points)
        return SHCoefficients(c, provenance={
            "method": "quadrature",
            "rule": (f"cube map, nearest texel: {points}x{points} Gauss-Legendre points per "
                     "texel, weights rescaled to the exact texel solid angle"),
            "backend": backend})

    def to_latlong(self) -> LatLongEnvMap:
        if self._latlong is None:
            n = self.size
            w, h = 4 * n, 2 * n + 1
            local = latlong_directions(w, h).reshape(-1, 3)
            data = self.local_radiance(local).reshape(h, w, 3).astype(np.float32)
            self._latlong = LatLongEnvMap(data, to_world=self.to_world, name=self.name,
                                          source=self.source)
        return self._latlong

    def describe(self) -> dict:
        n = self.size
        return {**super().describe(),
                "layout": f"cube, canonical OpenGL faces {'/'.join(FACE_NAMES)}, "
                          f"grid {self.grid}, nearest texel",
                "resolution": [n, n], "to_world": self.to_world.tolist(),
                "mitsuba_is_exact": False, "mitsuba_latlong": [4 * n, 2 * n + 1]}
