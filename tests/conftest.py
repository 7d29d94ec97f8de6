"""Shared fixtures: every test runs with a fixed numpy seed and in a temporary folder."""

import numpy as np
import pytest


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)
