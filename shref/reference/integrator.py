"""``shref_reference``: a Mitsuba integrator returning every ground-truth channel at once.

For each camera ray it computes, from the **same** camera sample, emitter sample and BSDF
sample (so every channel sees identical pixel filtering and footprint):

``shadowed``  (the RGB output)
    Direct illumination of the white diffuse surface by the environment, occlusion
    included: an unbiased estimate of E_shadowed(n)/π. Sample consumption and arithmetic
    are those of Mitsuba's ``direct`` integrator (one emitter sample, one BSDF sample,
    power-heuristic MIS): with the same seed both give the same image (see the tests),
    except that an emitter sample's visibility is an unbounded ray towards the
    environment, where ``direct`` tests a segment two bounding-sphere radii long (too
    short when the scene's bounding box misses shapes, as Mitsuba 3.9.1's does for
    merged rectangles).
``unshadowed.R/G/B``
    The same two samples and weights without any visibility test, with the clamped
    cosine taken at the shading normal directly (no one-sided BSDF test on the camera
    direction): an unbiased estimate of E(n)/π = (1/π) ∫ L(ω) max(0, n·ω) dω, which is
    what an SH irradiance model represents.
``shadowed_m2.R/G/B``, ``unshadowed_m2.R/G/B``
    Per-sample squares of the two estimates; with the box filter their pixel means give
    the per-pixel sample variance (m2 - m1²) and so the standard error of each pixel.
``normal.X/Y/Z``
    The shading normal (Mitsuba world frame).
``ao.Y``, ``bent_occluded.X/Y/Z``
    Ambient occlusion from the BSDF-sampled direction d (cosine-distributed about the
    camera-side normal n, whose visibility the shadowed estimate traces anyway): per
    sample 1 - O and O d with O = 1 when d is blocked. Their pixel means are the
    cosine-weighted visibility AO = (1/π) ∫ V(ω) max(0, n·ω) dω and the occluded part of
    the cosine-weighted mean direction, (1/π) ∫ (1 - V) ω max(0, n·ω) dω, so the bent
    normal is normalize((2/3) n̄ - bent_occluded) (n̄ the mean normal; (1/π)∫ ω cos dω =
    (2/3) n): written as 1 - O and O d (control variates), both are *exactly* the
    unoccluded values (1 and 0) on a surface no sampled ray leaves blocked (a convex
    object), not merely in expectation.
``basis.0000`` ... ``basis.<K-1>``, K = (L+1)² for ``basis_order`` L
    The real SH basis Y_k (:func:`shref.sh.basis.real_sh_drjit`, index k = l(l+1)+m) at
    the shading normal in shref's identity frame (the basis evaluated at the Mitsuba
    world normal). Their pixel means are the **basis moments** M_k = <Y_k(n)>. The SH
    reconstruction is linear in the coefficients, so the pixel value of the SH image of
    *any* coefficients is Σ_k c'_k M_k, with c' the E/π coefficients moved to the
    identity frame (``SHCoefficients.converted("exitant")``, then
    :func:`shref.sh.rotation.change_frame`): exactly the box-filtered mean of the
    per-sample reconstructions, with no coefficient in the kernel.
The film's alpha channel is the coverage (1 where the camera ray hits a shape).

Estimator. With a :class:`~shref.reference.control.Control` (``make_integrator(...,
control=...)``, the ``cv`` estimator) the ``shadowed`` and ``unshadowed`` estimates, and
their squares, are those of :mod:`shref.reference.control`: the same samples plus the
control's correction G_K(n) − MC[L κ_K] (times β, the dominant direction's visibility,
for ``shadowed``), which consumes no random numbers. Without one (``plain``) they are the
plain estimates above, bit for bit as before the control existed. The other channels do
not depend on the estimator.

Every channel is 0 for a camera ray that misses (so pixel values are premultiplied by
coverage at silhouettes) and the film must use the ``box`` pixel filter so no sample
leaks into a neighbouring pixel.

References
----------
.. [1] E. Veach and L. Guibas, "Optimally combining sampling techniques for Monte Carlo
       rendering", SIGGRAPH 1995 (power heuristic).
.. [2] Mitsuba 3, ``src/integrators/direct.cpp`` (v3.9.1), the estimator mirrored here.
"""

from __future__ import annotations

from ..sh.basis import real_sh_drjit
from .control import Control, control_terms, dominant_lit
from .render_file import basis_channel_names

__all__ = [
    "INTEGRATOR_NAME",
    "register",
    "channel_layout",
    "basis_channel_names",
    "make_integrator",
]

#: Name under which the integrator is registered with ``mi.register_integrator``.
INTEGRATOR_NAME = "shref_reference"

_registered: set[str] = set()


def channel_layout(basis_order: int) -> list[str]:
    """AOV channel names, in order, produced for SH basis order ``basis_order`` (-1: none)."""
    names = []
    for group in ("unshadowed", "shadowed_m2", "unshadowed_m2"):
        names += [f"{group}.{c}" for c in "RGB"]
    names += [f"normal.{c}" for c in "XYZ"]
    names += ["ao.Y"] + [f"bent_occluded.{c}" for c in "XYZ"]
    return names + basis_channel_names(basis_order)


def _mis_power(pdf_a, pdf_b):
    import drjit as dr

    a2 = pdf_a * pdf_a
    w = a2 / (a2 + pdf_b * pdf_b)
    return dr.select(dr.isfinite(w), w, 0.0)


def _define_class():
    import drjit as dr
    import mitsuba as mi

    class ShrefReferenceIntegrator(mi.SamplingIntegrator):
        """Shadowed, unshadowed, normal and SH basis channels from one set of samples.

        Plugin parameter: ``basis_order`` (integer, default -1 = no basis channels).
        """

        def __init__(self, props):
            super().__init__(props)
            order = props.get("basis_order", -1) if "basis_order" in props else -1
            self.basis_order = int(order)
            #: :class:`~shref.reference.control.Control` of the ``cv`` estimator, or
            #: None (``plain``); set by :func:`make_integrator`.
            self.control = None
            self.control_coefficients = None

        def aov_names(self):
            return channel_layout(self.basis_order)

        def _basis(self, n):
            """Y_k(n), shref's basis in the identity frame, for k < (L+1)², L the larger
            of the basis order and the control order (one evaluation serves both)."""
            order = max(self.basis_order, -1 if self.control is None else self.control.order)
            return [] if order < 0 else list(real_sh_drjit(n.x, n.y, n.z, order))

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, active)
            valid = mi.Bool(active) & si.is_valid()
            env = scene.environment()
            ctx = mi.BSDFContext()
            bsdf = si.bsdf(ray)
            # The shading normal on the camera's side (two-sided surfaces seen from
            # behind shade with the flipped normal, as Mitsuba's `twosided` does).
            n = dr.select(mi.Frame3f.cos_theta(si.wi) < 0.0, -si.sh_frame.n, si.sh_frame.n)

            # -- emitter sampling (same draw as `direct`: next_2d) ---------------------
            ds, emitter_weight = scene.sample_emitter_direction(
                si, sampler.next_2d(valid), False, valid)
            active_e = valid & (ds.pdf != 0.0)
            wo = si.to_local(ds.d)
            bsdf_val, bsdf_pdf = bsdf.eval_pdf(ctx, si, wo, active_e)
            # Visibility of the environment (at infinity): an unbounded ray along ds.d.
            # `direct` tests the segment to ds.p, 2 radii of the scene's bounding sphere
            # away, and Mitsuba 3.9.1's scene bounding box can miss shapes it merged (the
            # two rectangles of the built-in `occlusion` scene, whose emitter samples then
            # see through the back wall; tests/reference/test_integrator.py).
            visible = ~scene.ray_test(si.spawn_ray(ds.d), active_e)
            mis_e = dr.select(ds.delta, 1.0, _mis_power(ds.pdf, bsdf_pdf))
            shadowed_e = dr.select(active_e & visible, mis_e * bsdf_val * emitter_weight, 0.0)
            cos_e = dr.maximum(dr.dot(n, ds.d), 0.0)
            pdf_cos_e = cos_e * dr.inv_pi
            mis_ue = dr.select(ds.delta, 1.0, _mis_power(ds.pdf, pdf_cos_e))
            unshadowed_e = dr.select(active_e, mis_ue * pdf_cos_e * emitter_weight, 0.0)

            # -- BSDF sampling (the draws of `direct`, whose compiled C++ evaluates the
            # arguments `next_1d(), next_2d()` right to left: next_2d first) ------------
            sample2 = sampler.next_2d(valid)
            sample1 = sampler.next_1d(valid)
            bs, bs_weight = bsdf.sample(ctx, si, sample1, sample2, valid)
            # The same cosine-distributed direction about the camera-side normal: for a
            # white (two-sided) diffuse BSDF it is exactly the BSDF's sampled direction.
            w = mi.warp.square_to_cosine_hemisphere(sample2)
            pdf_u = mi.warp.square_to_cosine_hemisphere_pdf(w)
            d = dr.fma(si.sh_frame.s, w.x, dr.fma(si.sh_frame.t, w.y, n * w.z))
            si_env = dr.zeros(mi.SurfaceInteraction3f)
            si_env.wi = -d
            si_env.wavelengths = si.wavelengths
            ds_b = dr.zeros(mi.DirectionSample3f)
            ds_b.d = d
            ds_b.emitter = mi.EmitterPtr(env)
            active_b = valid & (pdf_u > 0.0)
            radiance = env.eval(si_env, active_b)
            emitter_pdf = scene.pdf_emitter_direction(si, ds_b, active_b)
            missed = ~scene.ray_test(si.spawn_ray(d), active_b)
            occluded = dr.select(active_b & ~missed, 1.0, 0.0)
            shadowed_b = dr.select(active_b & missed & (bs.pdf > 0.0) & dr.any(bs_weight != 0.0),
                                   bs_weight * radiance * _mis_power(bs.pdf, emitter_pdf), 0.0)
            unshadowed_b = dr.select(active_b, radiance * _mis_power(pdf_u, emitter_pdf), 0.0)

            shadowed = shadowed_e + shadowed_b
            unshadowed = unshadowed_e + unshadowed_b
            basis = self._basis(n)
            if self.control is not None:  # the cv estimator (shref.reference.control)
                correction = control_terms(
                    self.control, self.control_coefficients, n, basis,
                    ds.d, dr.select(active_e, mis_ue, 0.0), emitter_weight,
                    d, dr.select(active_b, _mis_power(pdf_u, emitter_pdf) / pdf_u, 0.0),
                    radiance)
                correction = mi.Color3f(*correction)
                beta = dominant_lit(self.control_coefficients, (self.control.order + 1) ** 2,
                                    scene, si, n, valid)
                shadowed = dr.fma(correction, beta, shadowed)
                unshadowed = unshadowed + correction
            shadowed = dr.select(valid, shadowed, 0.0)
            unshadowed = dr.select(valid, unshadowed, 0.0)
            aovs = [unshadowed[0], unshadowed[1], unshadowed[2]]
            aovs += [shadowed[i] * shadowed[i] for i in range(3)]
            aovs += [unshadowed[i] * unshadowed[i] for i in range(3)]
            aovs += [dr.select(valid, n[i], 0.0) for i in range(3)]
            aovs += [dr.select(valid, 1.0 - occluded, 0.0)]
            aovs += [dr.select(valid, occluded * d[i], 0.0) for i in range(3)]
            aovs += [dr.select(valid, v, 0.0) for v in basis[:(self.basis_order + 1) ** 2]]
            return shadowed, valid, aovs

        def to_string(self):
            estimator = "plain" if self.control is None else \
                f"cv, control_order={self.control.order}"
            return f"ShrefReferenceIntegrator[basis_order={self.basis_order}, {estimator}]"

    return ShrefReferenceIntegrator


def register() -> None:
    """Register ``shref_reference`` for the active Mitsuba variant (idempotent)."""
    import mitsuba as mi

    variant = mi.variant()
    if variant in _registered:
        return
    cls = _define_class()
    mi.register_integrator(INTEGRATOR_NAME, lambda props: cls(props))
    _registered.add(variant)


def make_integrator(basis_order: int = -1, control: Control | None = None):
    """A ready ``shref_reference`` integrator with SH basis channels up to ``basis_order``,
    estimating with ``control`` (the ``cv`` estimator, :mod:`~shref.reference.control`) or
    plainly (None)."""
    import mitsuba as mi

    register()
    integrator = mi.load_dict({"type": INTEGRATOR_NAME, "basis_order": int(basis_order)})
    if control is not None:
        integrator.control = control
        integrator.control_coefficients = control.drjit_coefficients()
    return integrator
