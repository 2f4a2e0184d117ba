"""Shared fixtures: the robots every physics test runs on, random states, the default config."""

from __future__ import annotations

import numpy as np
import pytest

from mjgait import model as md
from mjgait.config import CONFIG_DIR, Link, Robot, load

# Stand-in for configs/rabbit-hardware.yaml while it does not exist: numbers unlike the paper's.
_HARDWARE = Robot(tibia=Link(mass=3.2, inertia=0.20, length=0.4, com=0.24),
                  femur=Link(mass=6.8, inertia=0.47, length=0.4, com=0.11),
                  trunk=Link(mass=12.0, inertia=1.33, length=0.625, com=0.24),
                  gravity=9.81)


def _robot(name: str) -> Robot:
    if name == "rabbit-hardware" and not (CONFIG_DIR / "rabbit-hardware.yaml").exists():
        return _HARDWARE
    return load(name).robot


@pytest.fixture(scope="session")
def rabbit():
    """The default config (Table 1–4 RABBIT)."""
    return load("rabbit")


@pytest.fixture(scope="session", params=["rabbit", "rabbit-hardware"])
def robot(request) -> Robot:
    return _robot(request.param)


@pytest.fixture(scope="session")
def model(robot) -> md.Model:
    return md.build(robot)


@pytest.fixture(scope="session")
def states() -> tuple[np.ndarray, np.ndarray]:
    """50 random states (q, q̇), (50, 5) each: angles within ±1 rad, rates within ±3 rad/s."""
    rng = np.random.default_rng(0)
    return rng.uniform(-1, 1, (50, 5)), rng.uniform(-3, 3, (50, 5))
