"""The occlusion pass: ambient occlusion, bent normals and PRT transfer vectors per pixel.

One Mitsuba pass per reference render (``shref_occlusion``), with **that render's film,
passes and Mitsuba seeds**, so every sample lands on the very shading point (and normal)
of the reference's sample (Mitsuba's independent sampler draws the camera dimensions
first; :mod:`shref.reference.normal_pass` relies on the same fact). The pass then draws,
and discards, the five dimensions the reference integrator drew after the camera (its
emitter and BSDF samples), and traces its own cosine-distributed direction d about the
camera-side normal n from the *next* dimensions of the stream: random numbers the
reference never used. So the pass's estimates are independent of the reference's noise
(which the noise-corrected metrics need: a prediction correlated with the reference
would hide part of its error) while sharing its pixel footprint exactly.

Per sample, with O = 1 when d is blocked (0 otherwise) and Y_k the real SH basis
(:func:`shref.sh.basis.real_sh_drjit`, identity frame = Mitsuba world, index l(l+1)+m):

``ao``
    1 - O: its mean is AO = (1/π) ∫ V(ω) max(0, n·ω) dω (cosine-weighted visibility).
``bent_occluded``
    O d: the blocked part of (1/π) ∫ ω max(0, n·ω) dω = (2/3) n; the cosine-weighted bent
    normal is normalize((2/3) n̄ - mean(O d)).
``transfer`` (shadowed, Sloan, Kautz & Snyder 2002)
    (Â_l/π) Y_k(n) - O Y_k(d): its mean is T_k = (1/π) ∫ V(ω) max(0, n·ω) Y_k(ω) dω,
    using ∫ max(0, n·ω) Y_k(ω) dω = Â_l Y_k(n) (Funk–Hecke) as a control variate: so
    E_shadowed/π = Σ_k T_k L_k exactly for lighting of order ≤ L (L_k the radiance
    coefficients), per pixel.
``transfer_interreflected`` (Sloan et al. 2002 §6; Green 2003 "Diffuse interreflected
transfer"), RGB
    The shadowed transfer plus, when d is blocked, a cosine-sampled path continuing from
    the surface it hits (reflecting with that surface's albedo ρ) for up to ``bounces``
    bounces: when it escapes along e after reflections with albedos ρ_1 … ρ_j it adds
    ρ_1 ⋯ ρ_j Y_k(e). Its mean is the transfer of light reaching x directly or after at
    most ``bounces`` diffuse interreflections; the GI reference with Mitsuba max_depth
    ``bounces + 2`` is the same light.

Written as 1 - O, O d and (Â_l/π) Y_k(n) - O ... (control variates), the channels are
*exactly* the unoccluded values on a surface none of whose sampled directions is blocked:
AO = coverage, bent normal = mean normal, Σ_k T_k L_k = the SH image of the basis moments
(a convex object gets exactly plain SH from every treatment, not only in expectation).

All channels are premultiplied by coverage (pixel means over all samples, misses = 0).

References
----------
.. [1] P.-P. Sloan, J. Kautz and J. Snyder, "Precomputed Radiance Transfer for Real-Time
       Rendering in Dynamic, Low-Frequency Lighting Environments", SIGGRAPH 2002.
.. [2] R. Green, "Spherical Harmonic Lighting: The Gritty Details", GDC 2003.
.. [3] H. Landis, "Production-Ready Global Illumination", SIGGRAPH 2002 course notes
       (ambient occlusion, bent normals).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..reference.render_file import read_render_directory, write_render_directory
from ..reference.result import ReferenceRender
from ..reference.scenes import load_scene, unlit_map
from ..sh.basis import band_of, real_sh_drjit
from ..sh.irradiance import cosine_lobe_coefficients

__all__ = ["TransferData", "render_transfer", "OCCLUSION_INTEGRATOR", "TRANSFER_FORMAT_ID",
           "REFERENCE_DIMENSIONS"]

#: Name under which the pass integrator is registered with Mitsuba.
OCCLUSION_INTEGRATOR = "shref_occlusion"

#: ``format`` of a cached occlusion pass.
TRANSFER_FORMAT_ID = "shref.occlusion-pass/1"

#: Sampler dimensions the reference integrator draws after the camera's, in order
#: (emitter sample, BSDF sample 2D, BSDF sample 1D): skipped so that the pass's own
#: directions are random numbers the reference never used.
REFERENCE_DIMENSIONS = (2, 2, 1)

_registered: set[str] = set()


@dataclasses.dataclass
class TransferData:
    """The occlusion pass of one reference render: per run (seed) r ∈ {0, 1}.

    Attributes
    ----------
    alpha
        (2, H, W): coverage of each run (as the reference's own).
    normal
        (2, H, W, 3): mean shading normal (camera side) of each run, premultiplied.
    ao
        (2, H, W): mean of 1 - O (premultiplied): AO = ao / alpha.
    bent_occluded
        (2, H, W, 3): mean of O d (premultiplied).
    transfer
        (2, H, W, K) or None: shadowed transfer vectors T_k (premultiplied), K = (L+1)².
    transfer_interreflected
        (2, H, W, K, 3) or None: interreflected transfer per colour channel.
    metadata
        order, bounces, seeds, seconds, ...
    """

    alpha: np.ndarray
    normal: np.ndarray
    ao: np.ndarray
    bent_occluded: np.ndarray
    transfer: np.ndarray | None
    transfer_interreflected: np.ndarray | None
    metadata: dict

    @property
    def order(self) -> int:
        """SH order L of the transfer vectors (-1: none)."""
        return int(self.metadata["order"])

    @property
    def bounces(self) -> int:
        """Bounces of the interreflected transfer (-1: none)."""
        return int(self.metadata["bounces"])

    def ambient_occlusion(self, run: int) -> np.ndarray:
        """(H, W) AO of run ``run``: ao / alpha; exactly 1 where no sampled direction was
        blocked, and 1 (no information, no change) where the run covers nothing."""
        return np.divide(self.ao[run], self.alpha[run], out=np.ones(self.ao.shape[1:]),
                         where=self.alpha[run] > 0)

    def mean_normal(self, run: int) -> np.ndarray:
        """(H, W, 3) unit mean shading normal of run ``run`` ((0, 0, 0) where uncovered)."""
        return _unit(self.normal[run].astype(np.float64))

    def bent_normal(self, run: int) -> np.ndarray:
        """(H, W, 3) unit cosine-weighted bent normal normalize(n̄ - 1.5 mean(O d)):
        bit for bit :meth:`mean_normal` where nothing was blocked."""
        return _unit(self.normal[run].astype(np.float64) - 1.5 * self.bent_occluded[run])

    # -- files ---------------------------------------------------------------------------
    def save(self, directory) -> Path:
        """Write the pass as ``render.exr`` + ``metadata.json`` (cache entries)."""
        ch: dict[str, np.ndarray] = {}

        def put(name, image):
            ch[name] = np.ascontiguousarray(image, np.float32)

        for r, tag in enumerate("ab"):
            put(f"alpha_{tag}.Y", self.alpha[r])
            put(f"ao_{tag}.Y", self.ao[r])
            for i, c in enumerate("XYZ"):
                put(f"normal_{tag}.{c}", self.normal[r, ..., i])
                put(f"bent_occluded_{tag}.{c}", self.bent_occluded[r, ..., i])
            if self.transfer is not None:
                for k in range(self.transfer.shape[-1]):
                    put(f"transfer_{tag}.{k:04d}", self.transfer[r, ..., k])
            if self.transfer_interreflected is not None:
                for k in range(self.transfer_interreflected.shape[-2]):
                    for i, c in enumerate("RGB"):
                        put(f"transfer_ir_{tag}.{k:04d}{c}",
                            self.transfer_interreflected[r, ..., k, i])
        return write_render_directory(directory, ch, self.metadata,
                                      format_id=TRANSFER_FORMAT_ID)

    @classmethod
    def load(cls, directory) -> TransferData:
        """Read a directory written by :meth:`save`."""
        from ..errors import ShrefInputError

        ch, meta, exr = read_render_directory(directory, format_id=TRANSFER_FORMAT_ID)
        count = (int(meta.get("order", -1)) + 1) ** 2
        try:
            def runs(fn):
                return np.stack([fn(t) for t in "ab"])

            alpha = runs(lambda t: ch[f"alpha_{t}.Y"])
            ao = runs(lambda t: ch[f"ao_{t}.Y"])
            normal = runs(lambda t: np.stack([ch[f"normal_{t}.{c}"] for c in "XYZ"], -1))
            bent = runs(lambda t: np.stack([ch[f"bent_occluded_{t}.{c}"] for c in "XYZ"], -1))
            transfer = None if not meta.get("shadowed") else runs(
                lambda t: np.stack([ch[f"transfer_{t}.{k:04d}"] for k in range(count)], -1))
            inter = None if int(meta.get("bounces", -1)) < 0 else runs(
                lambda t: np.stack([np.stack([ch[f"transfer_ir_{t}.{k:04d}{c}"]
                                              for c in "RGB"], -1) for k in range(count)], -2))
        except KeyError as exc:
            raise ShrefInputError(f"EXR lacks channel {exc.args[0]}", exr) from None
        return cls(alpha, normal, ao, bent, transfer, inter, meta)


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)


def channel_names(order: int, bounces: int, shadowed: bool) -> list[str]:
    """AOV names of the pass, in order (after R, G, B, A)."""
    count = (order + 1) ** 2
    names = [f"normal.{c}" for c in "XYZ"] + ["ao.Y"] + [f"bent_occluded.{c}" for c in "XYZ"]
    if shadowed:
        names += [f"transfer.{k:04d}" for k in range(count)]
    if bounces >= 0:
        names += [f"transfer_ir.{k:04d}{c}" for k in range(count) for c in "RGB"]
    return names


def camera_side_normal(si):
    """The shading normal of ``si`` turned to the side its ray came from."""
    import drjit as dr
    import mitsuba as mi

    return dr.select(mi.Frame3f.cos_theta(si.wi) < 0.0, -si.sh_frame.n, si.sh_frame.n)


def cosine_direction(si, n, u):
    """(direction, valid) of the cosine-distributed sample ``u`` about ``n`` (± the
    shading normal of ``si``, whose tangents it uses)."""
    import drjit as dr
    import mitsuba as mi

    w = mi.warp.square_to_cosine_hemisphere(u)
    d = dr.fma(si.sh_frame.s, w.x, dr.fma(si.sh_frame.t, w.y, n * w.z))
    return d, mi.warp.square_to_cosine_hemisphere_pdf(w) > 0.0


def escape_after_bounces(scene, si, alive, bounces: int, next_2d):
    """(albedo product, direction) of the escape of a cosine-sampled diffuse path.

    The path starts on the surface ``si`` (lanes ``alive``) and reflects, with each
    surface's diffuse reflectance, for at most ``bounces`` bounces, drawing each
    direction from ``next_2d(alive)`` (a Point2f); where it does not escape the scene
    within them the weight is 0 (direction +z, unused). Shared by the occlusion pass and
    :mod:`shref.occlusion.vertex`, so per-pixel and per-vertex transfer are one walk.
    """
    import drjit as dr
    import mitsuba as mi

    weight = mi.Color3f(0.0)
    escape = mi.Vector3f(0.0, 0.0, 1.0)
    if bounces == 0 or si is None:
        return weight, escape
    throughput = mi.Color3f(1.0)
    alive = mi.Bool(alive)
    for _ in range(bounces):
        throughput = throughput * si.bsdf().eval_diffuse_reflectance(si, alive)
        d, ok = cosine_direction(si, camera_side_normal(si), next_2d(alive))
        alive &= ok
        nxt = scene.ray_intersect(si.spawn_ray(d), alive)
        escaped = alive & ~nxt.is_valid()
        weight = dr.select(escaped, throughput, weight)
        escape = dr.select(escaped, d, escape)
        alive &= nxt.is_valid()
        si = nxt
    return weight, escape


def _define_class():
    import drjit as dr
    import mitsuba as mi

    class OcclusionIntegrator(mi.SamplingIntegrator):
        """AO, bent normal and transfer channels (module docstring); RGB output 0.

        Plugin parameters: ``order`` (transfer order, -1: none), ``bounces`` (-1: no
        interreflected transfer), ``shadowed`` (bool: the shadowed transfer channels).
        """

        def __init__(self, props):
            super().__init__(props)
            self.order = int(props.get("order", -1))
            self.bounces = int(props.get("bounces", -1))
            self.shadowed = bool(props.get("shadowed", True))
            bands = band_of(max(self.order, 0))
            a = cosine_lobe_coefficients(max(self.order, 0)) / math.pi
            self.lobe = [float(a[bands[k]]) for k in range((self.order + 1) ** 2)]

        def aov_names(self):
            return channel_names(self.order, self.bounces, self.shadowed)

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, active)
            valid = mi.Bool(active) & si.is_valid()
            n = camera_side_normal(si)
            for dims in REFERENCE_DIMENSIONS:  # the reference's draws: never reused here
                if dims == 2:
                    sampler.next_2d(valid)
                else:
                    sampler.next_1d(valid)
            d, ok = cosine_direction(si, n, sampler.next_2d(valid))
            active_d = valid & ok
            want_hit = self.bounces > 0
            if want_hit:
                si_hit = scene.ray_intersect(si.spawn_ray(d), active_d)
                blocked = active_d & si_hit.is_valid()
            else:
                blocked = active_d & scene.ray_test(si.spawn_ray(d), active_d)
            occ = dr.select(blocked, 1.0, 0.0)
            aovs = [dr.select(valid, n[i], 0.0) for i in range(3)]
            aovs += [dr.select(valid, 1.0 - occ, 0.0)]
            aovs += [dr.select(valid, occ * d[i], 0.0) for i in range(3)]
            if self.order < 0:
                return mi.Color3f(0.0), valid, aovs
            y_n = real_sh_drjit(n.x, n.y, n.z, self.order)
            y_d = real_sh_drjit(d.x, d.y, d.z, self.order)
            shadowed = [dr.select(valid, dr.fma(-occ, yd, a * yn), 0.0)
                        for a, yn, yd in zip(self.lobe, y_n, y_d, strict=True)]
            if self.shadowed:
                aovs += shadowed
            if self.bounces >= 0:
                weight, escape = escape_after_bounces(
                    scene, si_hit if want_hit else None, blocked, self.bounces, sampler.next_2d)
                y_e = real_sh_drjit(escape.x, escape.y, escape.z, self.order)
                for t, ye in zip(shadowed, y_e, strict=True):
                    aovs += [dr.select(valid, dr.fma(weight[i], ye, t), 0.0) for i in range(3)]
            return mi.Color3f(0.0), valid, aovs

        def to_string(self):
            return (f"OcclusionIntegrator[order={self.order}, bounces={self.bounces}, "
                    f"shadowed={self.shadowed}]")

    return OcclusionIntegrator


def make_occlusion_integrator(order: int = -1, *, bounces: int = -1, shadowed: bool = True):
    """A ready ``shref_occlusion`` integrator (see the module docstring)."""
    import mitsuba as mi

    variant = mi.variant()
    if variant not in _registered:
        cls = _define_class()
        mi.register_integrator(OCCLUSION_INTEGRATOR, lambda props: cls(props))
        _registered.add(variant)
    return mi.load_dict({"type": OCCLUSION_INTEGRATOR, "order": int(order),
                         "bounces": int(bounces), "shadowed": bool(shadowed)})


def render_transfer(render: ReferenceRender, *, order: int = -1, bounces: int = -1,
                    shadowed: bool = True, albedo: float | None = None,
                    progress: bool = False) -> TransferData:
    """The occlusion pass of ``render`` (module docstring): both runs, its seeds.

    Parameters
    ----------
    render
        The reference render whose film, passes and seeds to use (its scene file must be
        unchanged since).
    order
        SH order of the transfer vectors (-1: AO and bent normal only).
    bounces
        Bounces of the interreflected transfer (-1: none; 0 equals the shadowed one).
    shadowed
        Whether to output the shadowed transfer vectors (needs ``order >= 0``).
    albedo
        Albedo of the scene's surfaces for the interreflected transfer (as the GI
        reference: built-in scenes get this value, user scenes keep theirs); default
        :data:`~shref.reference.scenes.DEFAULT_GI_ALBEDO`.
    progress
        tqdm progress bar on stderr (shown only on a terminal).
    """
    import mitsuba as mi
    from tqdm import tqdm

    from ..reference.scenes import DEFAULT_GI_ALBEDO

    meta = render.metadata
    width, height = (int(v) for v in meta["resolution"])
    albedo = DEFAULT_GI_ALBEDO if albedo is None else float(albedo)
    scene = load_scene(Path(meta["scene"]["path"]), unlit_map(),
                       resolution=(width, height), albedo=albedo if bounces > 0 else None)
    integrator = make_occlusion_integrator(order, bounces=bounces, shadowed=shadowed)
    names = ["R", "G", "B", "A"] + channel_names(order, bounces, shadowed)
    passes, seeds = meta["passes_spp"], meta["seeds"]
    start = time.perf_counter()
    runs = []
    with tqdm(total=2 * len(passes), desc="occlusion pass", unit="pass", file=sys.stderr,
              disable=not progress or not sys.stderr.isatty(), leave=False) as bar:
        run_seconds = []
        for run in (0, 1):
            t_run = time.perf_counter()
            total = None
            for index, spp in enumerate(passes):
                image = np.asarray(mi.render(scene, integrator=integrator, spp=spp,
                                             seed=seeds[run][index]))
                part = spp * image.astype(np.float64) if len(passes) > 1 else image
                total = part if total is None else total + part
                bar.update(1)
            runs.append(total / sum(passes) if len(passes) > 1 else total)
            run_seconds.append(round(time.perf_counter() - t_run, 4))
    seconds = time.perf_counter() - start
    if runs[0].shape[-1] != len(names):
        raise RuntimeError(f"occlusion pass returned {runs[0].shape[-1]} channels, not "
                           f"{len(names)}")
    stack = np.stack(runs).astype(np.float32, copy=False)
    col = {name: i for i, name in enumerate(names)}
    count = (order + 1) ** 2

    def block(first: str, size: int) -> np.ndarray:
        return stack[..., col[first]:col[first] + size]

    transfer = block("transfer.0000", count) if shadowed and order >= 0 else None
    inter = None
    if bounces >= 0 and order >= 0:
        inter = block("transfer_ir.0000R", 3 * count).reshape(stack.shape[:3] + (count, 3))
    return TransferData(
        alpha=stack[..., col["A"]], normal=block("normal.X", 3), ao=stack[..., col["ao.Y"]],
        bent_occluded=block("bent_occluded.X", 3), transfer=transfer,
        transfer_interreflected=inter,
        metadata={"order": order, "bounces": bounces, "shadowed": bool(shadowed and order >= 0),
                  "albedo": albedo, "seeds": seeds, "passes_spp": passes,
                  "render_seconds": round(seconds, 4), "run_seconds": run_seconds,
                  "integrator": OCCLUSION_INTEGRATOR,
                  "skipped_dimensions": list(REFERENCE_DIMENSIONS)})
