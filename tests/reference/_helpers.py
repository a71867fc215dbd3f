"""Helpers for the reference-render tests: a small sun map and a brute-force irradiance rule."""

from __future__ import annotations

import numpy as np

from shref.envmap.latlong import LatLongEnvMap, latlong_directions


def sun_map(width: int = 128) -> LatLongEnvMap:
    """Sky gradient plus a small bright sun (peak ~60x the sky): a hard, coloured map."""
    height = width // 2 + 1
    d = latlong_directions(width, height).reshape(-1, 3)
    sun = np.array([0.5, 0.6, -0.62])
    sun /= np.linalg.norm(sun)
    sky = 0.2 + 0.6 * np.clip(d[:, 1:2], 0, 1) * np.array([0.6, 0.8, 1.0])
    ground = 0.15 * (d[:, 1:2] < 0)
    blob = 60.0 * np.exp(-(1.0 - d @ sun) / 0.004)[:, None] * np.array([1.0, 0.9, 0.7])
    data = (sky + ground + blob).reshape(height, width, 3).astype(np.float32)
    return LatLongEnvMap(data, name="sun-test", source="tests/reference/conftest.py")


def brute_force_exitant(envmap, normals: np.ndarray, *, mu_nodes=160, phi_nodes=320):
    """E(n)/π = (1/π) ∫ L(ω) max(0, n·ω) dω by a product rule on the hemisphere about n.

    Gauss-Legendre in μ = n·ω over [0, 1] times the uniform (trapezoid, periodic) rule in
    the azimuth about n; the clamped cosine is exactly μ, so the only non-smoothness left
    is the map's own (bilinear kinks). Uses ``envmap.radiance`` only (no Mitsuba, no SH).
    """
    x, w = np.polynomial.legendre.leggauss(mu_nodes)
    mu = 0.5 * (x + 1.0)
    wmu = 0.5 * w
    phi = 2.0 * np.pi * (np.arange(phi_nodes) + 0.5) / phi_nodes
    out = []
    for n in np.asarray(normals, dtype=np.float64).reshape(-1, 3):
        n = n / np.linalg.norm(n)
        a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        s = np.cross(n, a)
        s /= np.linalg.norm(s)
        t = np.cross(n, s)
        st = np.sqrt(1.0 - mu**2)[:, None]
        dirs = (st[..., None] * (np.cos(phi)[None, :, None] * s + np.sin(phi)[None, :, None] * t)
                + mu[:, None, None] * n)
        L = envmap.radiance(dirs.reshape(-1, 3)).reshape(mu_nodes, phi_nodes, 3)
        E = np.einsum("i,ijc->c", wmu * mu, L) * (2.0 * np.pi / phi_nodes)
        out.append(E / np.pi)
    return np.array(out)


def scene_variant(name: str, directory, **defaults) -> str:
    """Copy built-in scene ``name`` into ``directory`` with other <default> values."""
    import xml.etree.ElementTree as ET
    from pathlib import Path

    from shref.reference.scenes import SCENE_DIR

    root = ET.parse(SCENE_DIR / f"{name}.xml").getroot()
    for el in root.findall("default"):
        if el.get("name") in defaults:
            el.set("value", str(defaults.pop(el.get("name"))))
    assert not defaults, f"scene {name} has no defaults {sorted(defaults)}"
    path = Path(directory) / f"{name}-variant.xml"
    path.write_text(ET.tostring(root, encoding="unicode"), encoding="utf-8")
    return str(path)
