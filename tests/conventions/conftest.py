"""Fixtures for the convention tests."""

from __future__ import annotations

import pytest
from conv_helpers import random_radiance

from shref.sh import SHCoefficients


@pytest.fixture
def radiance2() -> SHCoefficients:
    return random_radiance(2, 7)
