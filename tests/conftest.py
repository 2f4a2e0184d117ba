"""Shared fixtures: the robots every physics test runs on, random states, the default config."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mjgait.physics import model as md
from mjgait.config import Robot, load


@pytest.fixture(scope="session")
def rabbit():
    """The default config (Table 1–4 RABBIT)."""
    return load("rabbit")


BIG_FOOT = 0.05  # m: a rolling foot 25 times the configs', so its terms in the dynamics show


@pytest.fixture(scope="session", params=["rabbit", "rabbit-hardware", "big-foot"])
def robot(request) -> Robot:
    """The robots of the physics tests: two configs' and RABBIT on feet of radius BIG_FOOT."""
    if request.param == "big-foot":
        return dataclasses.replace(load("rabbit").robot, foot_radius=BIG_FOOT)
    return load(request.param).robot


@pytest.fixture(scope="session")
def model(robot) -> md.Model:
    return md.build(robot)


@pytest.fixture(scope="session")
def states() -> tuple[np.ndarray, np.ndarray]:
    """50 random states (q, q̇), (50, 5) each: angles within ±1 rad, rates within ±3 rad/s."""
    rng = np.random.default_rng(0)
    return rng.uniform(-1, 1, (50, 5)), rng.uniform(-3, 3, (50, 5))
