"""Fixtures of the occlusion tests."""

from __future__ import annotations

import pytest


@pytest.fixture(autouse=True)
def _isolated_cache(tmp_path, monkeypatch):
    """Every test gets its own empty render cache (never the user's)."""
    monkeypatch.setenv("SHREF_CACHE_DIR", str(tmp_path / "render-cache"))
