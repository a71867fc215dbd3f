"""The global-illumination reference ``gi``: path-traced E/π with interreflections.

What users see in a scene whose surfaces reflect light onto each other is not the direct
light alone. ``shref_gi`` is a Mitsuba integrator that estimates, per pixel,

    E_gi(x)/π = (1/π) ∫ L_in(x, ω) max(0, n·ω) dω,

the irradiance (÷ π) at the camera's shading point x from the environment **and** from
every other surface of the scene, which reflect with the scene's albedo ρ (two-sided
diffuse; built-in scenes: :data:`~shref.reference.scenes.DEFAULT_GI_ALBEDO` everywhere,
user scenes: their own diffuse reflectance, :func:`~shref.reference.scenes.load_scene`).
At x itself the surface is white: the value is the radiance a white Lambertian surface
would leave in that light, the quantity of every other shref reference (E/π), so a
prediction of E/π is compared with like.

The estimator is Mitsuba's ``path`` integrator (``src/integrators/path.cpp``, v3.9.1),
mirrored statement by statement, sample draws included (per vertex: emitter sample
``next_2d``, BSDF sample ``next_1d`` then ``next_2d``, Russian roulette ``next_1d``), with
``hide_emitters`` (a camera ray that misses is 0, like every reference channel) and one
change: the first vertex's BSDF is the white two-sided diffuse (and, as in
``shref_reference``, an emitter sample's visibility is an unbounded ray: ``path`` tests a
segment of two bounding-sphere radii, too short where Mitsuba's scene bounding box misses
merged shapes). The direction it samples
is the same for any reflectance (the cosine warp of the same draw), so with the same
seed ``shref_gi`` × ρ equals ``path``'s image on a scene of constant albedo ρ whose
bounding box is right (tested),
and statistically otherwise. Depth follows Mitsuba: ``max_depth`` = 2 is direct light
only, every step above adds one bounce of interreflection; Russian roulette starts at
``rr_depth`` (default = ``max_depth``: none, the estimate is exactly the depth-truncated
integral). The loop is unrolled in Python (``max_depth`` is small), traced into one
kernel like ``path``'s megakernel.

AOVs: ``gi_m2.R/G/B``, the per-sample square (the per-pixel variance, as for the other
references). The film's alpha is the coverage.

References
----------
.. [1] J. T. Kajiya, "The rendering equation", SIGGRAPH 1986.
.. [2] Mitsuba 3, ``src/integrators/path.cpp`` (v3.9.1), the estimator mirrored here.
"""

from __future__ import annotations

__all__ = ["GI_INTEGRATOR_NAME", "make_gi_integrator", "GISettings", "DEFAULT_MAX_DEPTH",
           "MAX_DEPTH_LIMIT"]

#: Name under which the integrator is registered with ``mi.register_integrator``.
GI_INTEGRATOR_NAME = "shref_gi"

#: Default maximum path depth (Mitsuba's convention: 2 = direct light only), i.e. four
#: bounces of interreflection: with albedo 0.8 in a corner a fifth adds < 0.8⁵ · (the
#: fraction of hemisphere the scene covers)⁵ of the light.
DEFAULT_MAX_DEPTH = 6

#: Largest accepted max_depth: the loop is unrolled into one kernel, whose LLVM
#: compilation grows faster than linearly with the depth (depth 12: ~3 s, depth 32: minutes
#: on 2 cores); with albedo 0.8 the light of bounce 15 is < 0.8^14 = 4 % of a path's.
MAX_DEPTH_LIMIT = 16

_registered: set[str] = set()


class GISettings:
    """What a GI reference depends on: maximum depth, albedo of built-in scenes, RR depth.

    Parameters
    ----------
    max_depth
        Mitsuba's ``max_depth`` (>= 2; 2 = direct light only).
    albedo
        Reflectance of every surface of a built-in scene, and of user BSDFs without a
        diffuse reflectance (in (0, 1]).
    rr_depth
        Depth at which Russian roulette starts (default ``max_depth``: never).
    """

    def __init__(self, max_depth: int = DEFAULT_MAX_DEPTH, albedo: float | None = None, *,
                 rr_depth: int | None = None):
        from ..errors import ShrefInputError
        from .scenes import DEFAULT_GI_ALBEDO

        albedo = DEFAULT_GI_ALBEDO if albedo is None else albedo
        if isinstance(max_depth, bool) or not isinstance(max_depth, int) or not \
                2 <= max_depth <= MAX_DEPTH_LIMIT:
            raise ShrefInputError(f"GI max depth must be an integer in [2, "
                                  f"{MAX_DEPTH_LIMIT}], got {max_depth!r}")
        if isinstance(albedo, bool) or not isinstance(albedo, (int, float)) or not \
                0.0 < albedo <= 1.0:
            raise ShrefInputError(f"GI albedo must be in (0, 1], got {albedo!r}")
        rr = max_depth if rr_depth is None else rr_depth
        if isinstance(rr, bool) or not isinstance(rr, int) or rr < 1:
            raise ShrefInputError(f"GI rr_depth must be a positive integer, got {rr!r}")
        self.max_depth, self.albedo, self.rr_depth = int(max_depth), float(albedo), int(rr)

    @property
    def bounces(self) -> int:
        """Bounces of interreflection the depth allows (max_depth - 2)."""
        return self.max_depth - 2

    def to_json(self) -> dict:
        """The settings as JSON (recorded in metadata and in the cache key)."""
        return {"integrator": GI_INTEGRATOR_NAME, "max_depth": self.max_depth,
                "albedo": self.albedo, "rr_depth": self.rr_depth,
                "bounces": self.bounces}

    def __eq__(self, other) -> bool:
        return isinstance(other, GISettings) and self.to_json() == other.to_json()

    def __hash__(self) -> int:
        return hash((self.max_depth, self.albedo, self.rr_depth))

    def __repr__(self) -> str:
        return (f"GISettings(max_depth={self.max_depth}, albedo={self.albedo}, "
                f"rr_depth={self.rr_depth})")


def _mis_power(pdf_a, pdf_b):
    import drjit as dr

    a2 = pdf_a * pdf_a
    w = a2 / (a2 + pdf_b * pdf_b)
    return dr.select(dr.isfinite(w), w, 0.0)


def _define_class():
    import drjit as dr
    import mitsuba as mi

    class ShrefGIIntegrator(mi.SamplingIntegrator):
        """E_gi/π by path tracing (module docstring). Parameters ``max_depth``,
        ``rr_depth``."""

        def __init__(self, props):
            super().__init__(props)
            self.max_depth = int(props.get("max_depth", DEFAULT_MAX_DEPTH))
            self.rr_depth = int(props.get("rr_depth", self.max_depth))
            self.white = mi.load_dict({"type": "twosided", "bsdf": {
                "type": "diffuse", "reflectance": {"type": "rgb", "value": 1.0}}})

        def aov_names(self):
            return [f"gi_m2.{c}" for c in "RGB"]

        def sample(self, scene, sampler, ray, medium=None, active=True):
            ctx = mi.BSDFContext()
            ray = mi.Ray3f(ray)
            active = mi.Bool(active)
            throughput = mi.Color3f(1.0)
            result = mi.Color3f(0.0)
            depth = mi.UInt32(0)
            prev_pdf = mi.Float(1.0)
            valid = mi.Bool(False)
            env = scene.environment()
            for step in range(self.max_depth):
                si = scene.ray_intersect(ray, active)
                if step == 0:
                    valid = active & si.is_valid()
                else:  # the ray escaped: the environment, with the previous BSDF's MIS
                    # weight (path's `DirectionSample3f(scene, si, prev_si)`: for the map,
                    # the only emitter of a prepared scene, its value and pdf depend on the
                    # direction alone; the diffuse BSDFs are never delta)
                    hit_em = active & ~si.is_valid()
                    ds = dr.zeros(mi.DirectionSample3f)
                    ds.d = ray.d
                    ds.emitter = mi.EmitterPtr(env)
                    em_pdf = scene.pdf_emitter_direction(si, ds, hit_em)
                    mis_bsdf = _mis_power(prev_pdf, em_pdf)
                    si_env = dr.zeros(mi.SurfaceInteraction3f)
                    si_env.wi = -ray.d
                    si_env.wavelengths = si.wavelengths
                    emitted = env.eval(si_env, hit_em & (prev_pdf > 0.0))
                    result = dr.select(hit_em, dr.fma(throughput, emitted * mis_bsdf, result),
                                       result)
                if step + 1 >= self.max_depth:
                    break
                active_next = active & si.is_valid()
                bsdf = self.white if step == 0 else si.bsdf(ray)
                active_em = active_next & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
                ds, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(active),
                                                               False, active_em)
                active_em &= ds.pdf != 0.0
                # the environment is at infinity: an unbounded shadow ray (as
                # shref_reference; `path` tests a segment of 2 bounding-sphere radii)
                active_em &= ~scene.ray_test(si.spawn_ray(ds.d), active_em)
                wo = si.to_local(ds.d)
                sample_1 = sampler.next_1d(active)
                sample_2 = sampler.next_2d(active)
                bsdf_val, bsdf_pdf = bsdf.eval_pdf(ctx, si, wo, active_em)
                bs, bsdf_weight = bsdf.sample(ctx, si, sample_1, sample_2, active_next)
                mis_em = dr.select(ds.delta, 1.0, _mis_power(ds.pdf, bsdf_pdf))
                result = dr.select(active_em, dr.fma(throughput, bsdf_val * em_weight * mis_em,
                                                     result), result)
                ray = si.spawn_ray(si.to_world(bs.wo))
                throughput = dr.select(active, throughput * bsdf_weight, throughput)
                prev_pdf = dr.select(active, bs.pdf, prev_pdf)
                depth = dr.select(active & si.is_valid(), depth + 1, depth)
                throughput_max = dr.max(throughput)
                rr_prob = dr.minimum(throughput_max, 0.95)  # eta = 1: diffuse only
                rr_active = depth >= self.rr_depth
                rr_continue = sampler.next_1d(active) < rr_prob
                throughput = dr.select(active & rr_active, throughput / rr_prob, throughput)
                active = active_next & (~rr_active | rr_continue) & (throughput_max != 0.0)
            result = dr.select(valid, result, 0.0)
            return result, valid, [result[i] * result[i] for i in range(3)]

        def to_string(self):
            return f"ShrefGIIntegrator[max_depth={self.max_depth}, rr_depth={self.rr_depth}]"

    return ShrefGIIntegrator


def _register() -> None:
    import mitsuba as mi

    variant = mi.variant()
    if variant in _registered:
        return
    cls = _define_class()
    mi.register_integrator(GI_INTEGRATOR_NAME, lambda props: cls(props))
    _registered.add(variant)


def make_gi_integrator(settings: GISettings | None = None):
    """A ready ``shref_gi`` integrator for ``settings`` (default :class:`GISettings`)."""
    import mitsuba as mi

    settings = settings or GISettings()
    _register()
    return mi.load_dict({"type": GI_INTEGRATOR_NAME, "max_depth": settings.max_depth,
                         "rr_depth": settings.rr_depth})
