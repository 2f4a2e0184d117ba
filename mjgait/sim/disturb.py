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
    rough         m     a rough floor: from step 3's touchdown on, the floor's height changes by
                        u_k ~ U[−rough, +rough] at every step's edge (k − ½) L, 3 ≤ k ≤
                        stress.rough_steps (the floor step's placement), a random walk of
                        heights drawn from rough_seed, level after it
    slope         °     a uniform slope, + uphill: gravity turned by it in the sagittal plane,
                        g (−sin α, 0, −cos α), the floor staying z = 0 (exact for a plane)
    payload       kg    a point mass fixed to the trunk in MuJoCo only, at payload_at (x, z) from
                        the trunk's centre of mass in its frame (z up the trunk; None: the trunk's
                        top, the point of its axis farthest from the hip, where a load changes the
                        trunk's moment p·z and inertia p·z² about the hip most; issue 18 recalls
                        RABBIT walking with +10 kg on its torso)
    noise         rad   zero-mean Gaussian encoder noise of RMS `noise` on each of the five
                        angles q the controller sees, drawn afresh at every sample from
                        noise_seed; q̇ stays clean (differentiated white noise would have RMS
                        √2·noise/dt, 2800× noise at dt = 0.5 ms, which no robot feeds back: its
                        rates come from a filter or a tachometer, whose noise is another axis)
    period        s     the controller's sample period (None: simulation.control_period)
    encoder       —     the encoders' counts per revolution (None: simulation.encoder_counts)
    model         —     the walker's model off the design's by up to ±model (a fraction): each
                        link's mass, inertia and centre of mass (tibia, femur, trunk; both legs
                        alike), each drive's rotor inertia and friction (hip, knee) × a factor
                        drawn from U[1 − model, 1 + model] with model_seed, the centres of mass
                        kept on their links; the controller keeps the design's model

Where: `world` (the config MuJoCo simulates: μ, the model, trunk), `scene` (the MJCF's floor, gravity and
payload, and the walk loop's floor), `start` (the basin offset), and in the walk loop
(engine.py, simulate.hardware) `push_force`, the delay line, the sample period and the
encoders.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from mjgait import runio
from mjgait.physics import model as md
from mjgait.config import Config, ConfigError
from mjgait.sim import metrics, mjcf

DISTURBED_STEP = 3  # the push, and the step's touchdown: late enough that the walk has settled
#                     from its start (steps 1–2), early enough to leave 5 settled steps of 20
START_STEP = 1  # the basin offset acts on the start, so step 1 is its disturbed step
_EDGE = 0.5  # the step's edge, as a fraction of the step length before the design's landing
_SECTION_ITERATIONS = 3  # Newton steps back onto the section (quadratic: 1e-12 m after 3)
_MAX_SLOPE = 45.0  # degrees: no foot of μ ≤ 1 stands on a steeper floor
_MAX_NOISE = 1.0  # rad RMS
_SEEDS = 2 ** 32  # numba's generator takes a 32-bit seed
_LATER = runio.WHEN_SET  # issue 18's fields: left out of a case's record at their defaults, so
#                          the cases of the earlier axes keep their keys


@dataclass(frozen=True)
class Disturbance:
    push: float = 0.0  # N·s
    mu: float | None = None  # None: the config's problem.mu
    mass_scale: float = 1.0
    step_height: float = 0.0  # m
    delay: float = 0.0  # s
    basin_radius: float = 0.0  # rad and rad/s together
    basin_seed: int = 0
    rough: float = dataclasses.field(default=0.0, metadata=_LATER)  # m
    rough_seed: int = dataclasses.field(default=0, metadata=_LATER)
    slope: float = dataclasses.field(default=0.0, metadata=_LATER)  # degrees, + uphill
    payload: float = dataclasses.field(default=0.0, metadata=_LATER)  # kg
    payload_at: tuple[float, float] | None = dataclasses.field(default=None, metadata=_LATER)
    noise: float = dataclasses.field(default=0.0, metadata=_LATER)  # rad RMS
    noise_seed: int = dataclasses.field(default=0, metadata=_LATER)
    period: float | None = dataclasses.field(default=None, metadata=_LATER)  # s
    encoder: int | None = dataclasses.field(default=None, metadata=_LATER)  # counts a revolution
    model: float = dataclasses.field(default=0.0, metadata=_LATER)  # fraction
    model_seed: int = dataclasses.field(default=0, metadata=_LATER)

    @property
    def active(self) -> bool:
        """Anything other than the nominal walk."""
        return self != Disturbance(basin_seed=self.basin_seed, rough_seed=self.rough_seed,
                                   payload_at=self.payload_at, noise_seed=self.noise_seed,
                                   model_seed=self.model_seed)

    def window(self, rough_steps: int) -> metrics.Window:
        """The steps it acts on (metrics.Window), on a rough floor rough for `rough_steps` steps
        (config.stress.rough_steps). first … last: a push's or a floor step's step, a rough
        floor's steps 3 … rough_steps (each lands on a new height; the floor is level after), an
        offset start's step 1. Those steps are exempt from the survival criterion's friction and
        sliding limits. μ, trunk mass, delay, slope, payload and noise act on every step alike
        (last 0: nothing is exempt, and the walk must settle on the cycle they make)."""
        if self.rough:
            steps = tuple(range(DISTURBED_STEP, rough_steps + 1))  # config: rough_steps ≥ 8
            return metrics.Window(first=DISTURBED_STEP, last=steps[-1], exempt=steps)
        if self.push or self.step_height:
            return metrics.Window(first=DISTURBED_STEP, last=DISTURBED_STEP,
                                  exempt=(DISTURBED_STEP,))
        if self.basin_radius:
            return metrics.Window(first=START_STEP, last=START_STEP, exempt=(START_STEP,))
        return metrics.Window()

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def check(self, config: Config) -> None:
        """ConfigError naming the field for a value no walk can have."""
        for name in ("push", "mass_scale", "step_height", "delay", "basin_radius", "rough",
                     "slope", "payload", "noise"):
            _finite(name, getattr(self, name))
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
        if self.period is not None:
            _finite("period", self.period)
            steps = self.period / dt
            if not 0 < self.period <= config.problem.T or abs(steps - round(steps)) > 1e-6:
                raise ConfigError(f"period = {self.period!r} s: must be a whole number of physics "
                                  f"steps (timestep {dt:g} s) up to the step duration "
                                  f"{config.problem.T:g} s")
        if self.encoder is not None and (type(self.encoder) is not int
                                         or not 4 <= self.encoder <= 2**32):
            raise ConfigError(f"encoder = {self.encoder!r}: must be a whole number of counts a "
                              "revolution in [4, 2³²]")
        _finite("model", self.model)
        if not 0 <= self.model < 1:
            raise ConfigError(f"model = {self.model!r}: must be in [0, 1) (a fraction of each "
                              "figure)")
        for name in ("basin_seed", "rough_seed", "model_seed"):
            if type(getattr(self, name)) is not int or getattr(self, name) < 0:
                raise ConfigError(f"{name} = {getattr(self, name)!r}: must be a whole number ≥ 0")
        if type(self.noise_seed) is not int or not 0 <= self.noise_seed < _SEEDS:
            raise ConfigError(f"noise_seed = {self.noise_seed!r}: must be a whole number in "
                              "[0, 2³²) (the compiled loop's generator takes 32 bits)")
        if not 0 <= self.rough < reach:
            raise ConfigError(f"rough = {self.rough!r} m: must be in [0, the legs' reach "
                              f"{reach:g} m)")
        if not abs(self.slope) < _MAX_SLOPE:
            raise ConfigError(f"slope = {self.slope!r}°: must be within ±{_MAX_SLOPE:g}°")
        if self.payload < 0:
            raise ConfigError(f"payload = {self.payload!r} kg: must be ≥ 0")
        if self.payload_at is not None:
            at = self.payload_at
            if not (isinstance(at, tuple) and len(at) == 2):
                raise ConfigError(f"payload_at = {at!r}: must be (x, z) in m")
            for value in at:
                _finite("payload_at", value)
            trunk = config.robot.trunk
            if math.hypot(*at) > trunk.length:
                raise ConfigError(f"payload_at = {at!r} m: must be within the trunk's length "
                                  f"{trunk.length:g} m of its centre of mass")
        if not 0 <= self.noise <= _MAX_NOISE:
            raise ConfigError(f"noise = {self.noise!r} rad: must be in [0, {_MAX_NOISE:g}] rad "
                              "RMS")

    def delay_steps(self, timestep: float) -> int:
        return round(self.delay / timestep)


NONE = Disturbance()


def _finite(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(f"{name} = {value!r}: must be a finite number")


def mismatched(robot, spread: float, seed: int):
    """The robot with each figure of `Disturbance.model` × U[1 − spread, 1 + spread], drawn
    from `seed` in a fixed order (links tibia, femur, trunk: mass, inertia, com; drives hip, knee:
    rotor inertia, viscous, coulomb)."""
    if not spread:
        return robot
    rng = np.random.default_rng(seed)
    links = {}
    for name in ("tibia", "femur", "trunk"):
        link = getattr(robot, name)
        m, i, c = rng.uniform(1 - spread, 1 + spread, 3)
        links[name] = dataclasses.replace(link, mass=link.mass * m, inertia=link.inertia * i,
                                          com=min(link.com * c, link.length))
    drives = robot.actuators
    if drives is not None:
        scaled = {}
        for name in ("hip", "knee"):
            a = getattr(drives, name)
            j, b, f = rng.uniform(1 - spread, 1 + spread, 3)
            scaled[name] = dataclasses.replace(a, rotor_inertia=a.rotor_inertia * j,
                                               viscous=a.viscous * b, coulomb=a.coulomb * f)
        drives = dataclasses.replace(drives, **scaled)
    return dataclasses.replace(robot, **links, actuators=drives)


def world(config: Config, d: Disturbance) -> Config:
    """The config MuJoCo simulates: floor friction d.mu, the robot off its design by d.model,
    the trunk's mass and inertia × scale. The controller and the gait keep `config`."""
    robot = mismatched(config.robot, d.model, d.model_seed)
    trunk = dataclasses.replace(robot.trunk, mass=robot.trunk.mass * d.mass_scale,
                                inertia=robot.trunk.inertia * d.mass_scale)
    problem = config.problem if d.mu is None else dataclasses.replace(config.problem, mu=d.mu)
    return dataclasses.replace(config, robot=dataclasses.replace(robot, trunk=trunk),
                               problem=problem)


def floor(config: Config, d: Disturbance, steps: int) -> tuple[tuple[float, float], ...]:
    """The floor of a walk of `steps`: its edges and the heights beyond them, ((x, z), …) [m],
    z = 0 before the first edge. The design's stance foot of step k is at (k − 1) L, its landing
    at k L; an edge halfway, at (k − ½) L. A floor step: one edge, k = 3, at step_height. A rough
    floor: an edge for each k = 3 … min(steps + 1, R), R = config.stress.rough_steps (step R
    lands on the last new height; the floor is level from there), the height beyond edge k
    step_height + Σ_{j=3..k} u_j, u_j ~ U[−rough, rough] drawn in turn from rough_seed (so a
    longer walk's floor begins as a shorter one's)."""
    if not (d.step_height or d.rough):
        return ()
    L = config.problem.step_length
    if not d.rough:
        return (((DISTURBED_STEP - _EDGE) * L, float(d.step_height)),)
    k = np.arange(DISTURBED_STEP, max(min(steps + 1, config.stress.rough_steps),
                                      DISTURBED_STEP) + 1)
    u = np.random.default_rng(d.rough_seed).uniform(-d.rough, d.rough, len(k))
    return tuple(zip(((k - _EDGE) * L).tolist(), (d.step_height + np.cumsum(u)).tolist()))


def gravity(config: Config, d: Disturbance) -> tuple[float, float] | None:
    """Gravity (x, z) [m/s²] in the floor's frame on a slope α = d.slope (+ uphill, toward +x):
    g (−sin α, −cos α); None on the level."""
    if not d.slope:
        return None
    a, g = math.radians(d.slope), config.robot.gravity
    return (-g * math.sin(a), -g * math.cos(a))


def payload(config: Config, d: Disturbance) -> mjcf.PointMass | None:
    """The payload as a point mass in the trunk's frame (origin the hip, z up the trunk), or None:
    at payload_at from the trunk's centre of mass, by default its top."""
    if not d.payload:
        return None
    trunk = config.robot.trunk
    x, z = d.payload_at if d.payload_at is not None else (0.0, trunk.length - trunk.com)
    return mjcf.PointMass(mass=float(d.payload), at=(float(x), trunk.com + float(z)))


def scene(config: Config, d: Disturbance, steps: int) -> mjcf.Scene:
    """What MuJoCo simulates besides the robot under d, on a walk of `steps`: the floor, gravity,
    the payload."""
    return mjcf.Scene(floor=floor(config, d, steps), gravity=gravity(config, d),
                      payload=payload(config, d))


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
