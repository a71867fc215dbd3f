"""The reference's estimators: ``plain`` Monte Carlo and a band-limited-kernel control variate.

Both estimate, per camera sample with shading normal n, the same integrals (E/π):

    U(n) = (1/π) ∫ L(ω) max(0, n·ω) dω            (``unshadowed``)
    S(n) = (1/π) ∫ L(ω) V(ω) max(0, n·ω) dω       (``shadowed``)

from one emitter sample and one cosine (BSDF) sample combined with the power heuristic
(:mod:`~shref.reference.integrator`). Write MC[f] for that two-sample MIS estimate of
∫ f dω; it is unbiased for any f that is zero wherever neither technique can sample
(emitter sampling covers every direction where L > 0, cosine sampling the upper
hemisphere).

``plain``
    U ≈ MC[L cos⁺/π], S ≈ MC[L V cos⁺/π]: what Mitsuba's ``direct`` integrator computes.
``cv`` (control variate, control order K)
    The clamped cosine is replaced, inside the control, by its band-limited part

        κ_K(x) = Σ_{l ≤ K} Â_l (2l + 1) / (4π²) P_l(x),

    the order-K truncation of the Legendre series of max(0, x)/π (Â_l the
    clamped-cosine factors of :func:`shref.sh.irradiance.cosine_lobe_coefficients`).
    Its integral against the map is known exactly: by the addition theorem,

        G_K(n) = ∫ L(ω) κ_K(n·ω) dω = Σ_{l ≤ K} (Â_l/π) Σ_m L_lm Y_lm(n),

    the order-K E/π reconstruction of the map's **exact** SH coefficients L_lm (shref's
    quadrature of the bilinear map Mitsuba renders, :class:`~shref.envmap.rendered.
    RenderedMap`). The estimators are

        U_cv = MC[L cos⁺/π] + (G_K(n) − MC[L κ_K(n·ω)])
        S_cv = MC[L V cos⁺/π] + β(x) (G_K(n) − MC[L κ_K(n·ω)])

    on the **same** two samples and weights. E[MC[L κ_K]] = G_K(n) exactly (κ_K is
    sampled by the emitter technique below the horizon, where cosine sampling has no
    density, and the MIS weights there are 1), so the bracket has expectation 0 given the
    shading point, and both estimators are **unbiased** for every K, every map and any β
    that depends on the shading point alone; only the variance changes.

    The residual integrand of U_cv is L(ω) (cos⁺(n·ω)/π − κ_K(n·ω)): the map times the
    truncation error of the cosine kernel, which is small everywhere and has the map as a
    factor, so the importance sampling that suits L suits it too. (A control built from
    the map's own SH, L_K(ω), has neither property: it rings where the map is dark and
    the emitter rarely samples, and raised the per-sample variance of the sphere under
    ``builtin:sunsky`` 1.2x to 48x for K = 0..8 when measured.)

    β(x) ∈ {0, 1} is the visibility of the map's dominant direction (its brightest node,
    :func:`dominant_direction`: the sun) from the shading point, traced with one
    deterministic shadow ray, and 1 where that direction is below the horizon. Where the
    sun is blocked, the plain shadowed estimate has little variance (the emitter samples
    that go to the sun are zero) and the control would add that of the whole unshadowed
    light; where it is visible the control removes it. (With β = 1 everywhere the
    occlusion scene under a sun disk map had 9x the plain variance; with β, 1/1.6 of it.)
    On a convex object β = 1 and S_cv = U_cv sample by sample.

    Measured variance of the pixel mean relative to ``plain`` (K = 8, 128², 64 spp, same
    seeds; variance × render time in brackets, the extra kernel work and shadow ray
    included): sphere 1/1200 [1/975] (``builtin:sunsky``), 1/1270 [1/1280]
    (venice_sunset_1k), 1/1970 [1/1750] (rooitou_park_1k); occlusion scene, shadowed
    1/21.9 [1/19.3], 1/4.5 [1/3.9], 1/16.6 [1/11.9]; bunny 1/34 [1/32], 1/4.7 [1/3.4],
    1/15.9 [1/11.7]. The derivation and the benchmark are in docs/reference.md.

Both keep the two independent seeds of the reference, so the noise correction
(mean((s − a)(s − b))) and its bounds hold unchanged: the per-sample second moments the
integrator writes are those of the estimator used.

References
----------
.. [1] R. Ramamoorthi and P. Hanrahan, "An Efficient Representation for Irradiance
       Environment Maps", SIGGRAPH 2001 (Â_l; the addition theorem gives G_K).
.. [2] A. B. Owen, "Monte Carlo theory, methods and examples", 2013, ch. 8.9 (control
       variates: an exactly integrable g on the same samples, coefficient 1).
.. [3] E. Veach, "Robust Monte Carlo Methods for Light Transport Simulation", 1997,
       ch. 9 (MIS: unbiased when the weights sum to 1 wherever f ≠ 0).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ShrefInputError, UnknownNameError
from ..sh.irradiance import cosine_lobe_coefficients
from ..sh.orders import check_order

__all__ = ["ESTIMATORS", "DEFAULT_ESTIMATOR", "DEFAULT_CONTROL_ORDER", "Control",
           "check_estimator", "kernel_weights"]

#: The reference's estimators: name -> what it is.
ESTIMATORS = {
    "plain": "two-sample MIS Monte Carlo of the clamped cosine (Mitsuba's `direct`)",
    "cv": "the same samples with the band-limited cosine kernel kappa_K as a control "
          "variate, its exact integral G_K(n) from the map's exact SH added back "
          "(unbiased; see shref.reference.control)",
}
#: The estimator a render uses when none is named.
DEFAULT_ESTIMATOR = "cv"
#: Control order K of ``cv``: on the sphere under ``builtin:sunsky`` (64², 64 spp) K = 2
#: left 1/76 of the plain per-sample variance, K = 8 1/837, K = 16 1/1630, K = 32 1/1950
#: (what remains is mostly G_K's variation over the pixel footprint), while the kernel's
#: per-sample cost grows as (K+1)² (G_K at the normal): 8 is where the gain flattens.
DEFAULT_CONTROL_ORDER = 8


def check_estimator(name: str) -> str:
    """``name`` if it is an estimator of :data:`ESTIMATORS`, else UnknownNameError."""
    if name not in ESTIMATORS:
        raise UnknownNameError("estimator", name, ESTIMATORS)
    return name


def kernel_weights(order: int) -> list[float]:
    """Legendre weights of κ_K: Â_l (2l + 1) / (4π²) for l = 0..K (module docstring)."""
    a = cosine_lobe_coefficients(order)
    return [float(a[l] * (2 * l + 1) / (4.0 * math.pi ** 2)) for l in range(order + 1)]


@dataclasses.dataclass(frozen=True)
class Control:
    """The control of a ``cv`` render: its order K and the map's E/π coefficients.

    Attributes
    ----------
    order
        K, the band limit of κ_K and G_K.
    exitant
        ((K+1)², 3) float64: E/π coefficients (Â_l/π × the exact radiance SH of the
        rendered map) in shref's identity frame (Mitsuba world), index l(l+1)+m, so
        that G_K(n) = Σ_k exitant[k] Y_k(n).
    dominant
        (3,) unit world direction of the map's brightest node
        (:func:`dominant_direction`), whose visibility is β of the shadowed control.
    """

    order: int
    exitant: np.ndarray
    dominant: np.ndarray = dataclasses.field(
        default_factory=lambda: np.array([0.0, 1.0, 0.0]))

    @classmethod
    def of(cls, rendered, order: int = DEFAULT_CONTROL_ORDER) -> Control:
        """The control of ``rendered`` (a RenderedMap): its exact order-K projection."""
        from ..sh.projection import project
        from ..sh.rotation import change_frame

        order = check_order(order)
        sh = project(rendered, order)
        exitant = change_frame(sh.converted("exitant").coefficients, sh.world_to_basis)
        with np.errstate(over="ignore", invalid="ignore"):
            finite = np.all(np.isfinite(np.asarray(exitant, dtype=np.float32)))
        if not finite:  # the kernel's float32 sums would be NaN, which films zero silently
            raise ShrefInputError(
                "the reference render under this map is not finite: its SH "
                "coefficients overflow float32 (largest texel "
                f"{float(np.max(rendered.latlong.data)):.3g}); scale the map down",
                getattr(rendered.source, "source", None) or rendered.name)
        return cls(order=order, exitant=np.asarray(exitant, dtype=np.float64),
                   dominant=dominant_direction(rendered))

    def drjit_coefficients(self):
        """:attr:`exitant` as one channel-major Dr.Jit Float array (3 (K+1)² values),
        followed by :attr:`dominant` (3 values): data, not kernel literals."""
        import mitsuba as mi

        values = np.concatenate([self.exitant.T.ravel(), self.dominant])
        return mi.Float(np.ascontiguousarray(values, dtype=np.float32))


def dominant_direction(rendered) -> np.ndarray:
    """The world direction of the map's brightest node (Rec.709 luminance): where a sun
    is. :attr:`Control.dominant`, whose visibility gates the shadowed control."""
    from ..envmap.latlong import latlong_directions

    latlong = rendered.latlong
    luminance = latlong.data[..., :3].astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])
    local = latlong_directions(latlong.width, latlong.height).reshape(-1, 3)
    d = np.asarray(latlong.to_world, dtype=np.float64) @ local[int(np.argmax(luminance))]
    return d / np.linalg.norm(d)


def dominant_lit(control_coefficients, count: int, scene, si, n, active):
    """Dr.Jit: β of the shadowed control, 1.0 or 0.0 per camera sample: 0 where the
    dominant direction is above the shading normal's horizon and blocked, else 1. A
    function of the shading point alone (one deterministic shadow ray, no random
    number), hence independent of the sample's emitter and cosine directions, so that
    E[β (G_K − MC[L κ_K])] = E[β · 0] and the estimator stays unbiased for any β."""
    import drjit as dr
    import mitsuba as mi

    d = mi.Vector3f(*(dr.gather(mi.Float, control_coefficients, 3 * count + i)
                      for i in range(3)))
    up = active & (dr.dot(n, d) > 0.0)
    blocked = scene.ray_test(si.spawn_ray(d), up)
    return dr.select(up & blocked, 0.0, 1.0)


def control_terms(control: Control, coefficients, n, basis, d_e, weight_e, radiance_e,
                  d_b, weight_b, radiance_b) -> list:
    """Dr.Jit: G_K(n) − MC[L κ_K(n·ω)] of one camera sample, one Float per channel.

    ``basis`` holds Y_k(n) for k < (K+1)² at least (:func:`shref.sh.basis.real_sh_drjit`);
    ``coefficients`` is the Dr.Jit Float array of ``control.exitant``, channel-major
    (3 (K+1)² values), passed as data so that a new map compiles no new kernel.
    ``d_e``/``d_b`` are the emitter and cosine sample directions; ``weight_e`` ×
    ``radiance_e`` (and ``weight_b`` × ``radiance_b``) must be the sample's MIS weight ×
    L(ω)/pdf(ω), with the weights of the unshadowed estimate and 0 where a sample is
    inactive (the integrator passes mis × Mitsuba's emitter weight L/pdf, and
    mis/pdf × L).
    """
    import drjit as dr

    k = control.order
    count = (k + 1) ** 2
    weights = kernel_weights(k)

    def kappa(x):
        p_prev, p = x * 0.0 + 1.0, x
        acc = p_prev * weights[0]
        if k >= 1:
            acc = dr.fma(p, weights[1], acc)
        for l in range(1, k):
            p_prev, p = p, ((2 * l + 1) * x * p - l * p_prev) / (l + 1)
            if weights[l + 1] != 0.0:
                acc = dr.fma(p, weights[l + 1], acc)
        return acc

    scale_e = weight_e * kappa(dr.dot(n, d_e))
    scale_b = weight_b * kappa(dr.dot(n, d_b))
    out = []
    for channel in range(3):
        g = n.x * 0.0
        for index in range(count):
            c = dr.gather(type(g), coefficients, channel * count + index)
            g = dr.fma(c, basis[index], g)
        out.append(g - scale_e * radiance_e[channel] - scale_b * radiance_b[channel])
    return out
