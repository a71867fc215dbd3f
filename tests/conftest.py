"""Shared fixtures: Mitsuba variants that skip missing backends, and ../shared/data.

Also the suite's fixed hypothesis profile (tests/hypothesis_profiles.py) and the skip
summary printed at the end of every run (tests/skip_summary.py).
"""

from __future__ import annotations

import os
from pathlib import Path

import hypothesis_profiles
import pytest
from skip_summary import pytest_terminal_summary  # noqa: F401  (the hook, by its name)

import shref  # noqa: F401  (configures libLLVM before drjit is imported)

hypothesis_profiles.load()

REPO = Path(__file__).resolve().parents[1]
SHARED_DATA = Path(os.environ.get("SHREF_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture
def make_fifo():
    """``make_fifo(path)``: a FIFO at ``path`` whose write end is opened after 5 s if
    something blocks reading it, so that a test of a refusal fails on its assertions
    instead of hanging (the timers are cancelled at teardown)."""
    import threading

    timers = []

    def make(path: Path) -> Path:
        os.mkfifo(path)

        def opener():
            try:
                os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
            except OSError:
                pass  # no reader: nothing blocked
        timer = threading.Timer(5.0, opener)
        timer.daemon = True
        timer.start()
        timers.append(timer)
        return path

    yield make
    for timer in timers:
        timer.cancel()


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The real HDR maps of ../shared/data (see its MANIFEST.md); skip when absent."""
    if not (SHARED_DATA / "MANIFEST.md").is_file():
        pytest.skip(f"real maps not available: {SHARED_DATA} is absent (as in a user's clone)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def llvm_variant() -> str:
    """Activate llvm_ad_rgb, or skip with the reason."""
    from shref._backend import BackendError, select_variant

    try:
        return select_variant("llvm_ad_rgb")
    except BackendError as exc:
        pytest.skip(f"llvm_ad_rgb unavailable: {exc}")


@pytest.fixture(scope="session")
def cuda_variant() -> str:
    """Activate cuda_ad_rgb, or skip with the reason (no GPU on CI machines)."""
    import drjit as dr

    if not dr.has_backend(dr.JitBackend.CUDA):
        pytest.skip("cuda_ad_rgb unavailable: no CUDA device or driver on this machine")
    from shref._backend import select_variant

    return select_variant("cuda_ad_rgb")


@pytest.fixture(autouse=True, scope="session")
def _hermetic_render_cache(tmp_path_factory):
    """Renders cached for this test session only, never in the user's ~/.cache/shref."""
    mp = pytest.MonkeyPatch()
    mp.setenv("SHREF_CACHE_DIR", str(tmp_path_factory.mktemp("render-cache")))
    yield
    mp.undo()


@pytest.fixture(autouse=True, scope="session")
def _default_variant():
    """Tests compute with llvm_ad_rgb unless they ask for another variant."""
    from shref._backend import BackendError, select_variant

    try:
        select_variant(os.environ.get("SHREF_VARIANT", "llvm_ad_rgb"))
    except BackendError:
        pass
