"""Images of any function of the shading normal, over exactly a reference render's samples.

A lighting model that is not linear in the SH basis (L1 Geomerics, ambient cube,
spherical Gaussians, ...) cannot be imaged from the render's basis moments. It can be
imaged with the *same filtering as the reference*: render the scene again with the same
film, the same passes and the same Mitsuba seeds, and evaluate the model at every sample's
shading normal. Mitsuba's independent sampler draws a sample's camera dimensions first,
so the same seeds give the same primary rays whatever the integrator does afterwards:
every sample lands on the same point with the same normal as in the reference. (The
tests check it: an SH function imaged this way equals the basis-moment image to float32
rounding.) Only primary rays are traced, so a pass costs a small part of the reference.

The functions are Dr.Jit-traceable: ``f(x, y, z) -> (r, g, b)`` on Float arrays of the
unit world normal (camera side, as in the reference), returning E/π. Parameters must be
Dr.Jit arrays or ``dr.opaque`` values, not Python floats, or every new value recompiles
the kernel.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from .result import ReferenceRender
from .scenes import load_scene, unlit_map

__all__ = ["render_normal_functions", "NORMAL_PASS_INTEGRATOR"]

#: Name under which the pass integrator is registered with Mitsuba.
NORMAL_PASS_INTEGRATOR = "shref_normal_functions"

_registered: set[str] = set()


def _define_class():
    import drjit as dr
    import mitsuba as mi

    class NormalFunctionIntegrator(mi.SamplingIntegrator):
        """AOVs ``<name>.R/G/B`` = f(n) at the camera-side shading normal; RGB output 0."""

        def __init__(self, props):
            super().__init__(props)
            self.functions: list[tuple[str, Callable]] = []

        def aov_names(self):
            return [f"{name}.{c}" for name, _ in self.functions for c in "RGB"]

        def sample(self, scene, sampler, ray, medium=None, active=True):
            si = scene.ray_intersect(ray, active)
            valid = mi.Bool(active) & si.is_valid()
            n = dr.select(mi.Frame3f.cos_theta(si.wi) < 0.0, -si.sh_frame.n, si.sh_frame.n)
            aovs = []
            for _, fn in self.functions:
                aovs += [dr.select(valid, v, 0.0) for v in fn(n.x, n.y, n.z)]
            return mi.Color3f(0.0), valid, aovs

        def to_string(self):
            return f"NormalFunctionIntegrator[{len(self.functions)} functions]"

    return NormalFunctionIntegrator


def _integrator(functions: Mapping[str, Callable]):
    import mitsuba as mi

    variant = mi.variant()
    if variant not in _registered:
        cls = _define_class()
        mi.register_integrator(NORMAL_PASS_INTEGRATOR, lambda props: cls(props))
        _registered.add(variant)
    integrator = mi.load_dict({"type": NORMAL_PASS_INTEGRATOR})
    integrator.functions = list(functions.items())
    return integrator


def render_normal_functions(render: ReferenceRender, functions: Mapping[str, Callable], *,
                            progress: bool = False) -> dict[str, np.ndarray]:
    """name -> (H, W, 3) float64 image of each function, premultiplied by coverage.

    The value of a pixel is the mean of f(n) over both of ``render``'s renders' samples,
    exactly like its basis moments (:attr:`~shref.reference.result.ReferenceRender.basis`):
    the scene, film, passes and seeds are read from ``render.metadata``. The scene file
    must be unchanged since the render (the cache keys on its bytes).
    """
    import sys

    import mitsuba as mi
    from tqdm import tqdm

    if not functions:
        return {}
    meta = render.metadata
    width, height = (int(v) for v in meta["resolution"])
    scene = load_scene(Path(meta["scene"]["path"]), unlit_map(),
                       resolution=(width, height))
    integrator = _integrator(functions)
    passes, seeds = meta["passes_spp"], meta["seeds"]
    total = np.zeros((height, width, 3 * len(functions)))
    with tqdm(total=2 * len(passes), desc="normal pass", unit="pass", file=sys.stderr,
              disable=not progress or not sys.stderr.isatty(), leave=False) as bar:
        for run in (0, 1):
            for index, spp in enumerate(passes):
                image = np.asarray(mi.render(scene, integrator=integrator, spp=spp,
                                             seed=seeds[run][index]))
                total += spp * image[..., 4:].astype(np.float64)  # after R, G, B, A
                bar.update(1)
    total /= 2.0 * sum(passes)
    return {name: total[..., 3 * i:3 * i + 3] for i, name in enumerate(functions)}
