"""Debevec angular light probes (``layout="probe"``), resampled to a Mitsuba lat-long map.

The angular map (MANIFEST 'R&H / prefilter.c frame', debevec.org/Probes): for an N×N
image, pixel (row i, column j) has u = 2(j + 1/2)/N - 1 (image right) and
v = 1 - 2(i + 1/2)/N (image up), r = √(u² + v²), θ = π r, φ = atan2(v, u), and shows the
probe-frame direction (sin θ cos φ, sin θ sin φ, cos θ): +z at the centre, -z on the
circle r = 1. Pixels with r > 1 are unused. The probe frame goes to Mitsuba's world by
``frame=`` (default :data:`~shref.envmap.frames.FRAMES` ``"probe"`` = diag(-1, 1, 1):
x -> -X, y -> +Y, z -> +Z, so the probe centre lands at the centre of Mitsuba's
panorama, unmirrored), then ``rotate=``.

Radiance between pixel centres is bilinear in (u, v) (clamped at the image border). The
map is resampled, by that bilinear lookup, onto a Mitsuba lat-long grid of width 2N and
height N + 1 in the world frame: node spacing ≤ π/N rad in both directions, at least
twice finer than the probe's own pixel spacing (2π/N rad radially everywhere, and at
most 2π/N tangentially). The :class:`~shref.envmap.latlong.LatLongEnvMap` returned is
what shref projects and Mitsuba renders; the probe's bilinear function itself is only
approximated (``options["resampled_from"] = "probe"``). The direction exactly opposite
the probe centre is a singular point of the angular map.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ShrefInputError
from .frames import FRAMES
from .imageio import read_image
from .latlong import LatLongEnvMap, latlong_directions
from .validate import prepare_texels

__all__ = ["probe_directions", "probe_lookup", "probe_to_latlong", "read_probe",
           "DEFAULT_PROBE_FRAME"]

DEFAULT_PROBE_FRAME = "probe"


def probe_directions(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Probe-frame unit directions (N, N, 3) of the pixel centres, and the r <= 1 mask."""
    c = (2.0 * np.arange(n) + 1.0) / n - 1.0
    u = c[None, :]
    v = -c[:, None]
    r = np.hypot(u, v)
    theta = np.pi * np.minimum(r, 1.0)
    phi = np.arctan2(v, u)
    st = np.sin(theta)
    d = np.stack([st * np.cos(phi), st * np.sin(phi), np.cos(theta) * np.ones_like(phi)], -1)
    return d, r <= 1.0


def probe_lookup(pixels: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """Bilinear radiance (M, 3) of an N×N probe at probe-frame unit directions (M, 3)."""
    d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    n = pixels.shape[0]
    theta = np.arccos(np.clip(d[:, 2], -1.0, 1.0))
    s = np.hypot(d[:, 0], d[:, 1])
    r = theta / np.pi
    safe = np.where(s > 0, s, 1.0)
    u = np.where(s > 0, r * d[:, 0] / safe, 0.0)
    v = np.where(s > 0, r * d[:, 1] / safe, 0.0)
    x = np.clip((u + 1.0) * n / 2.0 - 0.5, 0.0, n - 1.0)
    y = np.clip((1.0 - v) * n / 2.0 - 0.5, 0.0, n - 1.0)
    j0 = np.minimum(np.floor(x).astype(np.int64), n - 2)
    i0 = np.minimum(np.floor(y).astype(np.int64), n - 2)
    tx = (x - j0)[:, None]
    ty = (y - i0)[:, None]
    p = pixels.astype(np.float64)
    top = p[i0, j0] * (1 - tx) + p[i0, j0 + 1] * tx
    bottom = p[i0 + 1, j0] * (1 - tx) + p[i0 + 1, j0 + 1] * tx
    return top * (1 - ty) + bottom * ty


def probe_to_latlong(pixels: np.ndarray, frame: np.ndarray, *, name="probe",
                     source="array") -> LatLongEnvMap:
    """Resample an N×N probe (probe frame -> world by ``frame``) to a 2N × (N+1) lat-long."""
    n = pixels.shape[0]
    world = latlong_directions(2 * n, n + 1).reshape(-1, 3)
    data = probe_lookup(pixels, world @ np.asarray(frame))  # probe dir = frameᵀ ω
    return LatLongEnvMap(data.reshape(n + 1, 2 * n, 3).astype(np.float32), name=name,
                         source=source)


def read_probe(path, image=None, *, to_world=None, nonfinite="error", negative="error",
               colour_space=None) -> LatLongEnvMap:
    """Read an angular-map probe; ``to_world`` is the probe frame -> world map.

    ``None`` takes the default frame ``"probe"``; :func:`shref.envmap.load.load_envmap`
    passes ``frame=``/``rotate=`` composed, with ``"probe"`` as the default frame.
    """
    p = Path(path)
    image = image or read_image(p)
    h, w = image.pixels.shape[:2]
    if h != w or w < 2:
        raise ShrefInputError(f"an angular-map probe is square; this image is {w}x{h}", p)
    px, info = prepare_texels(image.pixels, p, chromaticities=image.chromaticities,
                              nonfinite=nonfinite, negative=negative, colour_space=colour_space)
    frame = FRAMES[DEFAULT_PROBE_FRAME].matrix if to_world is None else to_world
    env = probe_to_latlong(px, frame, name=p.stem, source=str(p))
    env.options = {**info, "resampled_from": "probe", "probe_resolution": [w, h],
                   "probe_frame_to_world": np.asarray(frame).tolist()}
    return env
