"""Fixtures of the sweep tests: tiny settings and maps, a real Dask cluster, a built sweep.

Renders are tiny (8×8 pixels, 2 spp per seed, SH orders 0–2): the tests check what a
sweep stores, resumes and recovers, not the accuracy of the numbers, which the measure
tests own; every sweep value is compared with :func:`shref.measure.measure` run in the
test process.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

from shref.measure import RunSettings

#: what one tiny task measures
TINY = {"spp": 2, "resolution": (8, 8), "orders": (0, 1, 2)}
SCENES = ("sphere", "occlusion")


def tiny_settings(scene: str = "sphere", **changes) -> RunSettings:
    return RunSettings(scene=scene, **{**TINY, **changes})


@functools.lru_cache
def rows_per_task(scene: str = "sphere", occlusion: str | tuple = ()) -> int:
    """Rows one tiny task stores: its predictions (SH orders, the default lighting models
    and the ``occlusion`` treatments: RunSettings' default none, ``shref sweep``'s auto)
    × the references its render holds, counted from shref.measure itself."""
    from shref.measure import measure

    m = measure(tiny_settings(scene, envmap=lobe_maps(1)[0], occlusion=occlusion),
                progress=False)
    return len(m.predictions) * len(m.references)


def lobe_maps(n: int) -> list[str]:
    """n distinct cheap built-in maps (band-limited lobes at different azimuths)."""
    return [f"builtin:lobe?power=3&azimuth={15 * i}&width=64" for i in range(n)]


def write_map(path, seed: int, *, width: int = 32):
    """A small smooth positive lat-long EXR (W = 2H) with content fixed by ``seed``."""
    from shref.envmap.imageio import write_exr

    rng = np.random.default_rng(seed)
    h = width // 2
    theta = (np.arange(h) + 0.5) / h * np.pi
    phi = (np.arange(width) + 0.5) / width * 2 * np.pi
    base = 0.2 + rng.random(3)
    px = base * (1.5 + np.cos(theta)[:, None, None] * rng.random(3)
                 + 0.5 * np.sin(phi)[None, :, None] * rng.random(3))
    return write_exr(path, px.astype(np.float32))


@pytest.fixture(scope="session")
def dask_cluster(_hermetic_render_cache):
    """A real two-worker Dask LocalCluster (processes) for the whole session, configured as
    shref's local scheduler configures its own (a dead worker fails its task at once)."""
    import dask
    from distributed import LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0}):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                               dashboard_address=None)
    yield cluster
    cluster.close()


@pytest.fixture(scope="session")
def built_sweep(tmp_path_factory, _hermetic_render_cache):
    """A finished serial sweep: 3 maps (2 files, 1 built-in) × 2 scenes; (folder, maps)."""
    from shref.sweep import run_sweep

    root = tmp_path_factory.mktemp("built-sweep")
    maps = [str(write_map(root / "maps" / f"m{i}.exr", seed=i)) for i in range(2)]
    maps.append("builtin:lobe?power=3&azimuth=40&width=64")
    out = root / "sweep"
    outcome = run_sweep(maps, [tiny_settings(s) for s in SCENES], out, scheduler="serial",
                        progress=False)
    assert outcome.computed == 6 and outcome.failed == 0
    return out, maps
