"""Shared fixtures of the test suite."""

from __future__ import annotations

import numpy as np
import pytest

import sogm


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


@pytest.fixture
def grid() -> sogm.SemanticGrid:
    """A 40 x 30 grid of 0.1 m cells at origin (-1, -0.5) with the default layers."""
    return sogm.SemanticGrid(40, 30, 0.1, origin=(-1.0, -0.5))
