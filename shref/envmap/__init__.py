"""Environment maps: files of every layout and built-in maps, as radiance over world directions."""

from .analytic import AnalyticEnvMap
from .base import EnvMap
from .builtin import BUILTIN_MAPS, builtin_envmap
from .latlong import LatLongEnvMap
from .load import LAYOUTS, load_envmap

__all__ = [
    "EnvMap",
    "LatLongEnvMap",
    "AnalyticEnvMap",
    "load_envmap",
    "builtin_envmap",
    "LAYOUTS",
    "BUILTIN_MAPS",
]
