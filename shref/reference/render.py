"""``render_reference``: ground-truth E/π images of a scene under an environment map.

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
when rendering. The render cache therefore keys on the basis order, never on the
coefficients.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from collections.abc import Iterable
from os import PathLike
from pathlib import Path

import numpy as np

from .._atomic import atomic_directory
from ..errors import ShrefInputError
from ..limits import check_render_pixels, check_render_values, check_spp
from ..sh.coefficients import SHREF_CONVENTION, SHCoefficients
from ..sh.rotation import change_frame
from .integrator import (
    INTEGRATOR_NAME,
    basis_channel_names,
    channel_layout,
    exitant_coefficients,
    make_integrator,
)
from .scenes import BUILTIN_SCENES, load_scene, resolve_scene

__all__ = ["ReferenceRender", "render_reference", "mitsuba_seed", "FORMAT_ID", "QUANTITY"]

FORMAT_ID = "shref.reference-render/2"

QUANTITY = ("E/pi: radiance leaving a white Lambertian surface (reflectance 1) lit directly "
            "by the environment map, linear Rec.709 RGB; premultiplied by coverage")

#: Samples (pixels x spp) traced per Mitsuba call: bounds memory and paces the progress bar.
SAMPLES_PER_PASS = 1 << 22
_PASS_BITS = 12
_MAX_SEED = (1 << (32 - _PASS_BITS - 1)) - 1

_EXR_NAME = "render.exr"
_META_NAME = "metadata.json"


def mitsuba_seed(seed: int, run: int, pass_index: int) -> int:
    """Mitsuba seed of pass ``pass_index`` of render ``run`` (0 or 1) for a user ``seed``.

    ((2 seed + run) << 12) | pass: distinct for every (seed, run, pass), so no two passes
    of any two renders share a random stream (Mitsuba's independent sampler hashes the
    seed with the sample index, TEA).
    """
    return ((2 * seed + run) << _PASS_BITS) | pass_index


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
    sh
        order -> (H, W, 3) float32: SH reconstruction of E/π of that order, averaged over
        the samples like ``normal`` (:meth:`sh_image` of the coefficients given to
        :func:`render_reference`, truncated to the order).
    metadata
        JSON-ready facts: scene, envmap, spp, resolution, seeds, variant, timings, ...
    shadowed_variance, unshadowed_variance
        (2, H, W, 3): per-pixel variance of each render's pixel mean, from per-sample
        second moments, (m2 - m1²)/(spp - 1); NaN when spp == 1.
    basis
        (H, W, (L+1)²) float32 or None: basis moments M_k, the mean over both renders'
        samples of Y_k (:func:`shref.sh.basis.real_sh_drjit`, index l(l+1)+m) at the
        shading normal in the identity frame (Mitsuba world), premultiplied by coverage.
    """

    shadowed: np.ndarray
    unshadowed: np.ndarray
    normal: np.ndarray
    mask: np.ndarray
    sh: dict
    metadata: dict
    shadowed_variance: np.ndarray | None = None
    unshadowed_variance: np.ndarray | None = None
    basis: np.ndarray | None = None

    @property
    def resolution(self) -> tuple[int, int]:
        """(width, height)."""
        return int(self.mask.shape[1]), int(self.mask.shape[0])

    @property
    def orders(self) -> list[int]:
        """SH orders present, ascending."""
        return sorted(self.sh)

    @property
    def basis_order(self) -> int:
        """SH order L of the basis moments ((L+1)² channels); -1 when there are none."""
        if self.basis is None:
            return -1
        return math.isqrt(self.basis.shape[-1]) - 1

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
        return self._truncation_images(sh, [sh.order])[sh.order]

    def _truncation_images(self, sh: SHCoefficients, orders: list[int]) -> dict:
        """order -> :meth:`sh_image` of ``sh.truncated(order)``, in one pass over the
        moments: a frame change maps each band to itself, so truncating before or after
        :func:`~shref.sh.rotation.change_frame` is the same, and order L's image is the
        partial sum of bands 0..L."""
        c = change_frame(exitant_coefficients(sh.truncated(max(orders))), sh.world_to_basis)
        image, out = np.zeros(self.basis.shape[:-1] + (3,)), {}
        for band in range(max(orders) + 1):
            for k in range(band * band, (band + 1) ** 2):  # no float64 copy of all moments
                image += self.basis[..., k, None].astype(np.float64) * c[k]
            if band in orders:
                out[band] = image.copy()
        return out

    # -- files ---------------------------------------------------------------------------
    def _channels(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}

        def put(name: str, image: np.ndarray, labels: str) -> None:
            for i, c in enumerate(labels):
                out[f"{name}.{c}"] = np.ascontiguousarray(image[..., i], dtype=np.float32)

        for run, tag in enumerate("ab"):
            put(f"shadowed_{tag}", self.shadowed[run], "RGB")
            put(f"unshadowed_{tag}", self.unshadowed[run], "RGB")
            if self.shadowed_variance is not None:
                put(f"shadowed_var_{tag}", self.shadowed_variance[run], "RGB")
            if self.unshadowed_variance is not None:
                put(f"unshadowed_var_{tag}", self.unshadowed_variance[run], "RGB")
        put("normal", self.normal, "XYZ")
        out["mask.Y"] = np.ascontiguousarray(self.mask, dtype=np.float32)
        for order in self.orders:
            put(f"sh{order}", self.sh[order], "RGB")
        if self.basis is not None:
            for k, name in enumerate(basis_channel_names(self.basis_order)):
                out[name] = np.ascontiguousarray(self.basis[..., k], dtype=np.float32)
        return out

    def save(self, directory: str | PathLike) -> Path:
        """Write ``render.exr`` (every channel, float32) and ``metadata.json``, atomically.

        The EXR's channels are ``shadowed_a.R`` ... (render a), ``shadowed_b.*`` (render
        b), ``unshadowed_a/b.*``, ``shadowed_var_a/b.*``, ``unshadowed_var_a/b.*``,
        ``normal.X/Y/Z``, ``mask.Y``, ``sh<L>.R/G/B`` and the basis moments
        ``basis.0000`` ... ``basis.<(L+1)²-1>``; its header attribute
        ``shref_metadata`` holds the metadata JSON too. The directory is replaced whole.
        """
        import OpenEXR

        meta_text = json.dumps({"format": FORMAT_ID, **self.metadata}, indent=1,
                               sort_keys=True, allow_nan=False, default=_json_default)
        header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage,
                  "shref_metadata": meta_text}
        directory = Path(directory)
        with atomic_directory(directory) as staging:
            OpenEXR.File(header, self._channels()).write(str(staging / _EXR_NAME))
            (staging / _META_NAME).write_text(meta_text + "\n", encoding="utf-8")
        return directory

    @classmethod
    def load(cls, directory: str | PathLike) -> ReferenceRender:
        """Read a directory written by :meth:`save`; ShrefInputError naming what is wrong."""
        import OpenEXR

        directory = Path(directory)
        exr, meta_path = directory / _EXR_NAME, directory / _META_NAME
        for p in (exr, meta_path):
            if not p.is_file():
                raise ShrefInputError("missing; not a shref reference render directory", p)
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ShrefInputError(f"cannot read render metadata: {exc}", meta_path) from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT_ID:
            raise ShrefInputError(f"'format' is not {FORMAT_ID!r}", meta_path)
        meta.pop("format")
        try:
            channels = {k: np.asarray(v.pixels, dtype=np.float32)
                        for k, v in OpenEXR.File(str(exr), separate_channels=True)
                        .channels().items()}
        except Exception as exc:  # the OpenEXR bindings raise several types on bad files
            raise ShrefInputError(f"cannot decode render EXR: {exc}", exr) from None

        def get(name: str, labels: str, *, optional: bool = False):
            keys = [f"{name}.{c}" for c in labels]
            if not all(k in channels for k in keys):
                if optional:
                    return None
                raise ShrefInputError(f"EXR lacks channels {name}.{labels}", exr)
            return np.stack([channels[k] for k in keys], axis=-1)

        def pair(name: str, *, optional: bool = False):
            a = get(f"{name}_a", "RGB", optional=optional)
            b = get(f"{name}_b", "RGB", optional=optional)
            return None if a is None or b is None else np.stack([a, b])

        if "mask.Y" not in channels:
            raise ShrefInputError("EXR lacks channel mask.Y", exr)
        orders = sorted(int(k[2:].split(".")[0]) for k in channels
                        if k.startswith("sh") and k.endswith(".R") and k[2:-2].isdigit())
        return cls(
            basis=_load_basis(channels, exr),
            shadowed=pair("shadowed"), unshadowed=pair("unshadowed"),
            normal=get("normal", "XYZ"), mask=channels["mask.Y"],
            sh={o: get(f"sh{o}", "RGB") for o in orders}, metadata=meta,
            shadowed_variance=pair("shadowed_var", optional=True),
            unshadowed_variance=pair("unshadowed_var", optional=True))


def _load_basis(channels: dict, exr: Path) -> np.ndarray | None:
    """The (H, W, K) moments from channels ``basis.0000`` ...; None if there are none."""
    count = sum(1 for k in channels if k.startswith("basis."))
    if count == 0:
        return None
    order = math.isqrt(count) - 1
    names = basis_channel_names(order)
    if len(names) != count or not all(n in channels for n in names):
        raise ShrefInputError(f"EXR has {count} basis.* channels, not basis.0000 ... "
                              f"basis.{(order + 1) ** 2 - 1:04d} of one SH order", exr)
    return np.stack([channels[n] for n in names], axis=-1)


def _json_default(value):
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _check_int(name: str, value, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ShrefInputError(f"{name} must be an integer, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ShrefInputError(f"{name} must be {rng}, got {value}")
    return int(value)


def _check_orders(orders: Iterable[int], sh: SHCoefficients | None) -> list[int]:
    out = sorted({_check_int("SH order", o, 0) for o in orders})
    if out and sh is None:
        raise ShrefInputError("SH orders requested but no coefficients (sh) given")
    if out and sh.order < out[-1]:
        raise ShrefInputError(
            f"coefficients of order {sh.order} cannot give order {out[-1]}; project the map "
            f"to order >= {out[-1]}")
    return out


def _split_passes(spp: int, pixels: int) -> list[int]:
    per_pass = max(1, SAMPLES_PER_PASS // pixels)
    count = math.ceil(spp / per_pass)
    if count >= 1 << _PASS_BITS:
        raise ShrefInputError(f"spp {spp} at {pixels} pixels needs too many passes ({count})")
    base, extra = divmod(spp, count)
    return [base + (1 if i < extra else 0) for i in range(count)]


def _render_run(scene, integrator, passes: list[int], seed: int, run: int, names, bar):
    """spp-weighted mean over passes of the developed channels.

    Returns dict name -> (H, W) float64 for the first ``len(names)`` channels, and the
    (H, W, K) basis moments after them (None if K = 0): float32 from a single pass (the
    film's own values, so no float64 copy of the (L+1)² channels), float64 from several.
    """
    import mitsuba as mi

    count = len(names)
    total = basis = None
    for p, spp in enumerate(passes):
        image = np.asarray(mi.render(scene, integrator=integrator, spp=spp,
                                     seed=mitsuba_seed(seed, run, p)))
        head = spp * image[..., :count].astype(np.float64)
        total = head if total is None else total + head
        if image.shape[-1] > count:
            tail = image[..., count:] if len(passes) == 1 else \
                spp * image[..., count:].astype(np.float64)
            basis = tail if basis is None else basis + tail
        bar.update(1)
    mean = total / sum(passes)
    if basis is not None and len(passes) > 1:
        basis /= sum(passes)
    return {name: mean[..., i] for i, name in enumerate(names)}, basis


def _check_basis_order(basis_order, orders: list[int]) -> int:
    if basis_order is None:
        return orders[-1] if orders else -1
    basis_order = _check_int("basis_order", basis_order, -1)
    if orders and basis_order < orders[-1]:
        raise ShrefInputError(f"basis_order {basis_order} cannot give SH order {orders[-1]}; "
                              f"use basis_order >= {orders[-1]} (or leave it out)")
    return basis_order


def _with_sh(render: ReferenceRender, sh: SHCoefficients | None,
             orders: list[int]) -> ReferenceRender:
    """``render`` with the SH images of ``sh.truncated(L)`` for L in ``orders`` attached."""
    images = {} if not orders else {
        o: np.ascontiguousarray(image, dtype=np.float32)
        for o, image in render._truncation_images(sh, orders).items()}
    metadata = {**render.metadata, "orders": orders, "sh": None if sh is None else {
        "order": sh.order, "quantity": sh.quantity,
        "world_to_basis": np.asarray(sh.world_to_basis).tolist(),
        "provenance": sh.provenance}}
    return dataclasses.replace(render, sh=images, metadata=metadata)


def render_reference(scene: str | PathLike, envmap, sh: SHCoefficients | None = None, *,
                     orders: Iterable[int] = (), basis_order: int | None = None,
                     spp: int = 64, resolution: tuple[int, int] | None = None,
                     seed: int = 0, cache: bool = True,
                     progress: bool = True) -> ReferenceRender:
    """Render the reference channels of ``scene`` under ``envmap``: two independent seeds.

    Parameters
    ----------
    scene
        A built-in scene name (``"sphere"``, ``"occlusion"``, ``"torus"``) or a Mitsuba
        XML file; shref's scene rules apply (:mod:`shref.reference.scenes`).
    envmap
        The :class:`~shref.envmap.base.EnvMap`; Mitsuba renders ``envmap.to_mitsuba()``.
    sh
        Coefficients of order >= max(orders) (radiance, irradiance or exitant; any
        ``world_to_basis``); order L uses ``sh.truncated(L)``. May be None if no orders.
        They are not rendered: their images come from the basis moments
        (:meth:`ReferenceRender.sh_image`), so they never affect the cache key.
    orders
        SH orders whose images to put in ``ReferenceRender.sh``.
    basis_order
        SH order L of the basis moments to render ((L+1)² channels; -1: none). Default
        max(orders), or -1 without orders. Must be >= max(orders).
    spp
        Samples per pixel of *each* of the two renders.
    resolution
        (width, height); None keeps the scene film's own (built-ins: small defaults).
    seed
        User seed in [0, 2^19); the renders use :func:`mitsuba_seed` (seed, 0|1, pass).
    cache
        Reuse / store the result in the render cache (:mod:`shref.reference.cache`); the
        key holds ``basis_order`` but not ``sh``, so other coefficients reuse an entry.
    progress
        tqdm progress bar on stderr (shown only when stderr is a terminal).

    Returns
    -------
    ReferenceRender

    Raises
    ------
    ShrefInputError
        Bad scene file, scene with no visible object, bad orders/basis_order/spp/
        resolution/seed.
    """
    from .._backend import select_variant

    variant = select_variant()
    spp = check_spp(_check_int("spp", spp, 1))
    seed = _check_int("seed", seed, 0, _MAX_SEED)
    orders = _check_orders(orders, sh)
    basis_order = _check_basis_order(basis_order, orders)
    if resolution is not None:
        if len(tuple(resolution)) != 2:
            raise ShrefInputError(f"resolution must be (width, height), got {resolution!r}")
        resolution = tuple(_check_int("resolution", int(v) if isinstance(v, np.integer) else v,
                                      1, 16384) for v in resolution)
        check_render_pixels(*resolution)
    path = resolve_scene(scene)

    key = None
    if cache:
        from .cache import RenderCache, render_key

        store = RenderCache()
        key = render_key(path, envmap, basis_order=basis_order, spp=spp,
                         resolution=resolution, seed=seed, variant=variant)
        hit = store.get(key)
        if hit is not None:
            return _with_sh(hit, sh, orders)

    result = _render_moments(scene, path, envmap, basis_order=basis_order, spp=spp,
                             resolution=resolution, seed=seed, variant=variant,
                             progress=progress)
    if cache:
        try:
            store.put(key, result)
        except OSError as exc:  # a read-only or full cache must not lose the render
            print(f"shref: could not store the render in the cache {store.root}: {exc}",
                  file=sys.stderr)
    return _with_sh(result, sh, orders)


def _render_moments(scene, path: Path, envmap, *, basis_order: int, spp: int, resolution,
                    seed: int, variant: str, progress: bool) -> ReferenceRender:
    """The two renders with basis moments, no SH images (what the cache stores)."""
    from .. import __version__

    mi_scene = load_scene(path, envmap, resolution=resolution)
    width, height = (int(v) for v in mi_scene.sensors()[0].film().size())
    check_render_pixels(width, height, path=path)  # a user scene's own film size
    names = ["R", "G", "B", "A"] + channel_layout(-1)  # the basis channels come after
    check_render_values(width, height, len(names) + (basis_order + 1) ** 2, path=path)
    integrator = make_integrator(basis_order)
    passes = _split_passes(spp, width * height)

    from tqdm import tqdm

    start = time.perf_counter()
    runs, moment_runs = [], []
    with tqdm(total=2 * len(passes), desc=f"render {path.name} {spp} spp x 2", unit="pass",
              file=sys.stderr, disable=not progress or not sys.stderr.isatty(),
              leave=False) as bar:
        for run in (0, 1):
            channels, moments = _render_run(mi_scene, integrator, passes, seed, run, names,
                                            bar)
            if run == 0 and not np.any(channels["A"] > 0):
                raise ShrefInputError("no object is visible from the camera (coverage is 0 "
                                      "in every pixel)", path)
            runs.append(channels)
            moment_runs.append(moments)
    seconds = time.perf_counter() - start

    def rgb(ch, name, labels="RGB"):
        return np.stack([ch[f"{name}{c}"] for c in labels], axis=-1)

    def variance(ch, name):
        if spp == 1:
            return np.full((height, width, 3), np.nan)
        mean = rgb(ch, "") if name == "shadowed" else rgb(ch, "unshadowed.")
        m2 = rgb(ch, f"{name}_m2.")
        return np.maximum(m2 - mean * mean, 0.0) / (spp - 1)

    def f32(a):
        return np.ascontiguousarray(a, dtype=np.float32)

    shadowed = f32([rgb(ch, "") for ch in runs])
    unshadowed = f32([rgb(ch, "unshadowed.") for ch in runs])
    normal = f32(0.5 * (rgb(runs[0], "normal.", "XYZ") + rgb(runs[1], "normal.", "XYZ")))
    mask = f32(0.5 * (runs[0]["A"] + runs[1]["A"]))
    # float32 inputs (one pass): 0.5 (a + b) rounds once, as the float64 sum would
    basis = None if basis_order < 0 else f32(0.5 * (moment_runs[0] + moment_runs[1]))
    if basis is not None and basis.shape[-1] != (basis_order + 1) ** 2:
        raise RuntimeError(f"integrator returned {basis.shape[-1]} basis channels, not "
                           f"{(basis_order + 1) ** 2}")
    scene_name = str(scene) if str(scene) in BUILTIN_SCENES else None
    metadata = {
        "quantity": QUANTITY,
        "frame": SHREF_CONVENTION["world_frame"],
        "sh_convention": {**SHREF_CONVENTION, "world_to_basis": np.eye(3).tolist()},
        "scene": {"name": scene_name or path.stem, "builtin": scene_name is not None,
                  "path": str(path)},
        "envmap": envmap.describe(),
        "spp": spp,
        "resolution": [width, height],
        "seed": seed,
        "seeds": [[mitsuba_seed(seed, run, p) for p in range(len(passes))] for run in (0, 1)],
        "passes_spp": passes,
        "basis_order": basis_order,
        "integrator": INTEGRATOR_NAME,
        "pixel_filter": "box",
        "variant": variant,
        "render_seconds": round(seconds, 4),
        "shref_version": __version__,
        "mitsuba_version": __import__("mitsuba").__version__,
        "channels": {
            "shadowed": "2 independent renders (seeds), E_shadowed/pi, occlusion included",
            "unshadowed": "same samples, no visibility test: E(n)/pi at the shading normal",
            "normal": "shading normal, camera side, world frame, coverage-weighted mean",
            "mask": "coverage: fraction of samples whose camera ray hits a surface",
            "basis": "basis moments: mean over both renders' samples of the real SH basis "
                     "Y_k (index l(l+1)+m, identity frame = world) at the shading normal, "
                     "k < (basis_order+1)^2",
            "sh": "order-L SH reconstruction of E/pi, sum_k c'_k basis_k with c' the "
                  "E/pi coefficients in the identity frame (= the mean over the samples "
                  "of the reconstruction at each sample's shading normal)",
            "variance": "per-render variance of the pixel mean, (m2 - m1^2)/(spp - 1)",
        },
    }
    return ReferenceRender(
        shadowed=shadowed, unshadowed=unshadowed, normal=normal, mask=mask, sh={},
        metadata=metadata,
        shadowed_variance=f32([variance(ch, "shadowed") for ch in runs]),
        unshadowed_variance=f32([variance(ch, "unshadowed") for ch in runs]),
        basis=basis)
