"""Environment maps: files of every layout and built-in maps, as radiance over world directions."""

from .analytic import AnalyticEnvMap
from .base import EnvMap
from .builtin import BUILTIN_MAPS, builtin_envmap
from .colourspace import COLOUR_SPACES
from .cube import CubeEnvMap
from .frames import FRAMES, parse_frame, rotation_about_up
from .latlong import LatLongEnvMap
from .load import LAYOUTS, load_envmap

__all__ = [
    "EnvMap",
    "LatLongEnvMap",
    "CubeEnvMap",
    "AnalyticEnvMap",
    "load_envmap",
    "builtin_envmap",
    "LAYOUTS",
    "BUILTIN_MAPS",
    "FRAMES",
    "COLOUR_SPACES",
    "parse_frame",
    "rotation_about_up",
]
