"""Helpers shared by the environment-map tests (not collected: leading underscore)."""

from __future__ import annotations

import numpy as np


def random_directions(n: int, seed: int) -> np.ndarray:
    """n unit vectors, uniform on the sphere, fixed seed."""
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True)


def write_openexr(path, pixels, **header) -> None:
    """Write RGB pixels as a scanline EXR with extra header attributes (test inputs)."""
    import OpenEXR

    h = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage, **header}
    OpenEXR.File(h, {"RGB": np.ascontiguousarray(pixels, dtype=np.float32)}).write(str(path))


def openexr_latlong_bilinear(pixels: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """ImfEnvmap LATLONG lookup, from the MANIFEST formula, bilinear in pixel (x, y).

    λ = -2π(x/(W-1) - 1/2), β = -π(y/(H-1) - 1/2), d = (sin λ cos β, sin β, cos λ cos β).
    """
    h, w = pixels.shape[:2]
    d = np.asarray(directions, dtype=np.float64)
    lon = np.arctan2(d[:, 0], d[:, 2])
    lat = np.arcsin(np.clip(d[:, 1], -1, 1))
    x = (0.5 - lon / (2 * np.pi)) * (w - 1)
    y = (0.5 - lat / np.pi) * (h - 1)
    j0 = np.clip(np.floor(x).astype(int), 0, w - 2)
    i0 = np.clip(np.floor(y).astype(int), 0, h - 2)
    tx, ty = (x - j0)[:, None], (y - i0)[:, None]
    p = pixels[..., :3].astype(np.float64)
    top = p[i0, j0] * (1 - tx) + p[i0, j0 + 1] * tx
    bot = p[i0 + 1, j0] * (1 - tx) + p[i0 + 1, j0 + 1] * tx
    return top * (1 - ty) + bot * ty


def mitsuba_eval(emitter_dict: dict, directions: np.ndarray) -> np.ndarray:
    """Radiance Mitsuba's emitter returns for world directions (rays arriving from them)."""
    import drjit as dr
    import mitsuba as mi

    emitter = mi.load_dict(emitter_dict)
    si = dr.zeros(mi.SurfaceInteraction3f, len(directions))
    si.wi = mi.Vector3f(-np.asarray(directions, dtype=np.float32).T)
    return np.array(emitter.eval(si), dtype=np.float64).T
