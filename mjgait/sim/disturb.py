"""Disturbances the controller does not know about: what they are and where each one acts.

    push          N·s   a horizontal impulse on the trunk's centre of mass (its sign the direction,
                        + forward), in the one physics step at mid-stance of step 3: the first
                        single-support step where the hip is over or ahead of the stance foot
    mu            —     floor friction in MuJoCo (the verdict's friction ratio is against it)
    mass_scale    —     the trunk's mass and inertia × S in MuJoCo only (added mass distributed
                        like the trunk's own; the controller keeps the design's model)
    step_height   m     the floor from step 3's touchdown on, raised (+) or lowered (−): its edge
                        halfway between the design's stance foot of step 3 and its landing point
    delay         s     the controller sees the state of `delay` s ago (a whole number of physics
                        steps); heel strikes (contact switches) are seen at once
    basin_radius  rad, rad/s  the start state x⁺ + r u, u a unit 10-vector (q, q̇) in the
                        post-impact section (the swing foot's height stays 0), drawn from
                        basin_seed

Where: `world` (the config MuJoCo simulates: μ, trunk), `floor_step` (the MJCF's step, and the
walk loop's floor),
`start` (the basin offset), and in simulate's loop `push_force` and the delay line.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from mjgait.physics import model as md
from mjgait.config import Config, ConfigError

DISTURBED_STEP = 3  # the push, and the step's touchdown: late enough that the walk has settled
#                     from its start (steps 1–2), early enough to leave 5 settled steps of 20
START_STEP = 1  # the basin offset acts on the start, so step 1 is its disturbed step
_EDGE = 0.5  # the step's edge, as a fraction of the step length before the design's landing
_SECTION_ITERATIONS = 3  # Newton steps back onto the section (quadratic: 1e-12 m after 3)


@dataclass(frozen=True)
class Disturbance:
    push: float = 0.0  # N·s
    mu: float | None = None  # None: the config's problem.mu
    mass_scale: float = 1.0
    step_height: float = 0.0  # m
    delay: float = 0.0  # s
    basin_radius: float = 0.0  # rad and rad/s together
    basin_seed: int = 0

    @property
    def active(self) -> bool:
        """Anything other than the nominal walk."""
        return self != Disturbance(basin_seed=self.basin_seed)

    def exempt_steps(self) -> tuple[int, ...]:
        """Steps where the survival criterion does not judge friction and sliding: the step a
        push or a floor step disturbs, the first step of an offset start. μ, trunk mass and delay
        act on every step, so none is exempt for them."""
        steps = set()
        if self.push or self.step_height:
            steps.add(DISTURBED_STEP)
        if self.basin_radius:
            steps.add(START_STEP)
        return tuple(sorted(steps))

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def check(self, config: Config) -> None:
        """ConfigError naming the field for a value no walk can have."""
        for name in ("push", "mass_scale", "step_height", "delay", "basin_radius"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ConfigError(f"{name} = {value!r}: must be a finite number")
        if self.mu is not None and (isinstance(self.mu, bool) or not isinstance(
                self.mu, (int, float)) or not 0 < self.mu < math.inf):
            raise ConfigError(f"mu = {self.mu!r}: must be a positive finite number")
        if self.mass_scale <= 0:
            raise ConfigError(f"mass_scale = {self.mass_scale!r}: must be positive")
        reach = config.robot.tibia.length + config.robot.femur.length
        if abs(self.step_height) >= reach:
            raise ConfigError(f"step_height = {self.step_height!r} m: must be within ± the legs' "
                              f"reach, {reach:g} m")
        dt = config.simulation.timestep
        if not 0 <= self.delay <= config.problem.T:
            raise ConfigError(f"delay = {self.delay!r} s: must be in [0, the step duration "
                              f"{config.problem.T:g} s]")
        if abs(self.delay / dt - round(self.delay / dt)) > 1e-6:
            raise ConfigError(f"delay = {self.delay!r} s: must be a whole number of physics steps "
                              f"(timestep {dt:g} s)")
        if not 0 <= self.basin_radius <= 1:
            raise ConfigError(f"basin_radius = {self.basin_radius!r}: must be in [0, 1] "
                              "(rad and rad/s)")
        if type(self.basin_seed) is not int or self.basin_seed < 0:
            raise ConfigError(f"basin_seed = {self.basin_seed!r}: must be a whole number ≥ 0")

    def delay_steps(self, timestep: float) -> int:
        return round(self.delay / timestep)


NONE = Disturbance()


def world(config: Config, d: Disturbance) -> Config:
    """The config MuJoCo simulates: floor friction d.mu, the trunk's mass and inertia × scale.
    The controller and the gait keep `config`."""
    robot = config.robot
    trunk = dataclasses.replace(robot.trunk, mass=robot.trunk.mass * d.mass_scale,
                                inertia=robot.trunk.inertia * d.mass_scale)
    problem = config.problem if d.mu is None else dataclasses.replace(config.problem, mu=d.mu)
    return dataclasses.replace(config, robot=dataclasses.replace(robot, trunk=trunk),
                               problem=problem)


def floor_step(config: Config, d: Disturbance) -> tuple[float, float] | None:
    """(x of the edge, height) of the floor's step [m], or None: the design's stance foot of step
    k is at (k − 1) L, its landing at k L."""
    if not d.step_height:
        return None
    L = config.problem.step_length
    return ((DISTURBED_STEP - _EDGE) * L, float(d.step_height))


def basin_direction(model: md.Model, x_plus: np.ndarray, seed: int) -> np.ndarray:
    """A random unit 10-vector (q, q̇) tangent to the post-impact section at x⁺ (its q part
    keeps the swing foot's height), from `seed`."""
    u = np.random.default_rng(seed).standard_normal(10)
    n = md.swing_height_gradient(model, x_plus[:5])
    u[:5] -= (u[:5] @ n) / (n @ n) * n
    return u / np.linalg.norm(u)


def start(model: md.Model, x_plus: np.ndarray, d: Disturbance) -> np.ndarray:
    """The start state: x⁺ + r u, its q put back on the section (swing foot height 0) by Newton
    steps along the height's gradient."""
    if not d.basin_radius:
        return x_plus
    x = x_plus + d.basin_radius * basin_direction(model, x_plus, d.basin_seed)
    q = x[:5]
    for _ in range(_SECTION_ITERATIONS):
        h, n = md.swing_height(model, q), md.swing_height_gradient(model, q)
        q = q - h / (n @ n) * n
    return np.concatenate([q, x[5:]])


def push_force(d: Disturbance, timestep: float) -> float:
    """The horizontal force [N] that gives the impulse d.push in one physics step."""
    return d.push / timestep
