"""Ground-truth reference renders with Mitsuba 3: E/π of white diffuse scenes.

See :func:`render_reference` and :class:`ReferenceRender`; the integrator is
:mod:`shref.reference.integrator`, scenes and the user-scene rules
:mod:`shref.reference.scenes`, the render cache :mod:`shref.reference.cache`.
"""

from .cache import RenderCache, default_cache_dir
from .integrator import INTEGRATOR_NAME, make_integrator
from .render import FORMAT_ID, QUANTITY, ReferenceRender, render_reference
from .scenes import BUILTIN_SCENES, SCENE_DIR, load_scene, resolve_scene

__all__ = [
    "render_reference",
    "ReferenceRender",
    "RenderCache",
    "default_cache_dir",
    "BUILTIN_SCENES",
    "SCENE_DIR",
    "load_scene",
    "resolve_scene",
    "make_integrator",
    "INTEGRATOR_NAME",
    "FORMAT_ID",
    "QUANTITY",
]
