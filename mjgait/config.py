"""YAML → frozen dataclasses: the robot, the gait problem, the optimiser stages, the simulation,
the transition gaits between a library's speeds.

Every key is checked: unknown or missing keys, wrong types, non-finite numbers and values out of
their physical or numerical range raise `ConfigError` naming the key and the value. Built-in configs live in `mjgait/configs/`.
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from dataclasses import dataclass
from pathlib import Path

import yaml

from mjgait import runio
from mjgait.errors import MjgaitError

CONFIG_DIR = Path(__file__).parent / "configs"
FORMULATIONS = ("exact", "paper")
BOUNDARIES = ("fixed", "free", "transition")
METHODS = ("differential_evolution", "trust-constr", "slsqp")
OPTIONAL_ROWS = ("knees", "clearance", "torques", "rates", "friction", "impulse_cone", "lift_off")
WHEN = ("always", "infeasible")  # a stage runs always, or only after one that ended infeasible
CLOCKS = ("phase", "time")
NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}")  # safe in MJCF attributes and file names
MIN_MASS = 1e-6  # kg and kg·m²: MuJoCo's compiler rejects lighter bodies (the MJCF rounds to 1e-9)
_LINK_LIMITS = {"mass": (1e3, "kg"), "inertia": (1e3, "kg·m²"), "length": (10.0, "m")}
_GRAVITY = (0.1, 100.0)  # m/s²
_FOOT_RADIUS = 0.02  # m: the foot sphere stays below the shin's capsule (mjcf._SHIN_GAP)
_MOVED = {"simulation.foot_radius": ("robot.foot_radius", "the model's feet roll on it since; "
                                     "re-optimise a gait made before")}  # old key → (home, why)


class ConfigError(MjgaitError, ValueError):
    """A config that cannot describe a physical, periodic walking problem."""


@dataclass(frozen=True)
class Link:
    """One rigid segment. `com`: distance of its centre of mass from the knee (tibia) or the hip
    (femur, trunk), as the paper's Table 1 measures it [m]."""

    mass: float  # kg
    inertia: float  # kg·m², about the centre of mass
    length: float  # m
    com: float  # m

    def check(self, where: str) -> None:
        for key in ("mass", "inertia", "length"):
            if getattr(self, key) <= 0:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be positive")
        for key in ("mass", "inertia"):
            if getattr(self, key) < MIN_MASS:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be ≥ {MIN_MASS:g} "
                                  "(MuJoCo rejects lighter bodies)")
        for key, (limit, unit) in _LINK_LIMITS.items():
            if getattr(self, key) > limit:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be ≤ {limit:g} "
                                  f"{unit} (a walking robot's link)")
        if not 0 <= self.com <= self.length:
            raise ConfigError(
                f"{where}.com = {self.com!r}: the centre of mass must lie on the link, "
                f"0 ≤ com ≤ length = {self.length}")


@dataclass(frozen=True)
class Actuator:
    """A joint's drive: a motor through a gear of ratio `gear` (model.py: its rotor reflected as
    the armature gear² · rotor_inertia), the joint's friction τ_f = viscous q̇ + coulomb sgn q̇
    (model.joint_friction), and the motor's torque–speed line: the torque the amplifier can give
    while the motor drives falls linearly from problem.tau_max at rest to 0 at `no_load_speed`
    (joint side; None: no line, the constant tau_max alone)."""

    gear: float  # N: motor revolutions per joint revolution (≥ 1)
    rotor_inertia: float  # kg·m², the motor's rotor about its axis (motor side)
    viscous: float = 0.0  # N·m·s/rad at the joint
    coulomb: float = 0.0  # N·m at the joint
    no_load_speed: float | None = None  # rad/s at the joint

    @property
    def armature(self) -> float:
        """The rotor's inertia seen at the joint, N² J_rotor [kg·m²]."""
        return self.gear**2 * self.rotor_inertia

    def check(self, where: str) -> None:
        if not 1 <= self.gear <= 1000:
            raise ConfigError(f"{where}.gear = {self.gear!r}: must be in [1, 1000]")
        if not 0 <= self.rotor_inertia <= 0.01:
            raise ConfigError(f"{where}.rotor_inertia = {self.rotor_inertia!r}: must be in "
                              "[0, 0.01] kg·m² (a motor's rotor)")
        if not 0 <= self.armature <= 100:
            raise ConfigError(f"{where}: gear² · rotor_inertia = {self.armature:g} kg·m²: must be "
                              "≤ 100 kg·m² at the joint")
        for key in ("viscous", "coulomb"):
            if getattr(self, key) < 0:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be ≥ 0")
        if self.no_load_speed is not None and not self.no_load_speed > 0:
            raise ConfigError(f"{where}.no_load_speed = {self.no_load_speed!r}: must be positive "
                              "rad/s, or null (no torque–speed line)")


@dataclass(frozen=True)
class Actuators:
    """The drives of the hips and of the knees, the same on both legs (the gait is one step of
    a symmetric walker)."""

    hip: Actuator
    knee: Actuator

    def check(self, where: str) -> None:
        self.hip.check(f"{where}.hip")
        self.knee.check(f"{where}.knee")


@dataclass(frozen=True)
class Robot:
    """The planar 5-link biped: two identical legs (tibia, femur) and a trunk, on rolling feet
    (model.py: a sphere of `foot_radius` centred on each ankle, in the MJCF as in the dynamics),
    and, given, the joints' drives (None: ideal torque sources, the paper's)."""

    tibia: Link
    femur: Link
    trunk: Link
    gravity: float  # m/s²
    foot_radius: float  # m
    actuators: Actuators | None = dataclasses.field(default=None, metadata=runio.WHEN_SET)

    def check(self, where: str) -> None:
        for name in ("tibia", "femur", "trunk"):
            getattr(self, name).check(f"{where}.{name}")
        if self.actuators is not None:
            self.actuators.check(f"{where}.actuators")
        if not 0 < self.foot_radius <= _FOOT_RADIUS:
            raise ConfigError(f"{where}.foot_radius = {self.foot_radius!r}: must be in (0, "
                              f"{_FOOT_RADIUS:g}] m (MuJoCo's foot sphere; the dynamics rolls on it)")
        if not _GRAVITY[0] <= self.gravity <= _GRAVITY[1]:
            raise ConfigError(f"{where}.gravity = {self.gravity!r}: must be in "
                              f"[{_GRAVITY[0]:g}, {_GRAVITY[1]:g}] m/s²")

    @property
    def links(self) -> tuple[Link, ...]:
        """Links 1…5: stance tibia, stance femur, trunk, swing femur, swing tibia."""
        return (self.tibia, self.femur, self.trunk, self.femur, self.tibia)


@dataclass(frozen=True)
class Robust:
    """Design against blind floor steps (issue 18): the swing foot clears a step up of `step_up`
    m whose edge is anywhere from over the stance foot to `edge` step lengths ahead of it
    (constraints.step_clearance)."""

    step_up: float  # m
    edge: float = 0.5  # of the step length (the stress campaign's floor step: halfway)

    def check(self, where: str) -> None:
        if not 0 < self.step_up <= 0.3:
            raise ConfigError(f"{where}.step_up = {self.step_up!r}: must be in (0, 0.3] m")
        if not 0 < self.edge < 1:
            raise ConfigError(f"{where}.edge = {self.edge!r}: must be in (0, 1) step lengths")


@dataclass(frozen=True)
class Problem:
    """The gait problem of the paper's Tables 3–4 and constraints 1–8.

    `boundary`: `fixed` takes q(0), q(T) from `q_initial`, `q_final` (Table 4); `free` makes q(T)
    a decision variable with the swing foot on the ground at (step_length, 0) and q(0) = R q(T),
    `q_final` (or R `q_initial`) then being only the starting guess; `transition` is one
    non-periodic step from (q_initial, dq_initial) to (q_final, dq_final) (transition.py)."""

    step_length: float  # m
    speed: float  # m/s; step time T = step_length / speed
    tau_max: float  # N·m
    dq_max: float  # rad/s
    mu: float  # floor friction coefficient
    friction_margin: float  # the optimiser's cone is mu·(1 − margin)
    knee_max: float  # rad, upper bound on q2 and q5
    clearance: float  # m, swing foot height ≥ clearance·4s(1 − s)
    zero_dynamics_tol: float  # N·m, |row-1 residual| bound of the `paper` formulation
    boundary: str = "fixed"  # "fixed" (q_initial, q_final) or "free" (q(T) found)
    q_initial: tuple[float, ...] | None = None  # rad, relative angles q1…q5 at t = 0 (Table 4)
    q_final: tuple[float, ...] | None = None  # rad, at t = T
    touchdown_vx_max: float | None = None  # m/s, |ẋ| of the swing foot at t = T; None: no bound
    touchdown_vy_min: float | None = None  # m/s, ẏ of the swing foot at t = T ≥ it; None: no bound
    trunk_lean_max: float | None = None  # rad, |θ3| ≤ it at every node; None: no bound
    stance_load_min: float = 0.0  # N, the stance foot's normal force ≥ it at every node
    dq_initial: tuple[float, ...] | None = None  # rad/s, q̇(0) of a `transition` boundary
    dq_final: tuple[float, ...] | None = None  # rad/s, q̇(T) of a `transition` boundary
    robust: Robust | None = None  # design against blind floor steps; None: the nominal floor
    start_friction_margin: float | None = None  # the cone over the step's first START_WINDOW
    #   (constraints.py), just after its heel strike, is mu·(1 − it); None: the step's own
    touchdown_vy_max: float | None = None  # m/s, ẏ of the swing foot at t = T ≤ it; None: no bound
    constraints_off: tuple[str, ...] = ()  # inequalities left out (OPTIONAL_ROWS): a peer's problem

    @property
    def T(self) -> float:
        """Step duration [s]."""
        return self.step_length / self.speed

    @property
    def mu_opt(self) -> float:
        """Friction coefficient the optimiser may use."""
        return self.mu * (1.0 - self.friction_margin)

    @property
    def mu_start(self) -> float | None:
        """Friction coefficient the optimiser may use over a step's start (start_friction_margin)."""
        m = self.start_friction_margin
        return None if m is None else self.mu * (1.0 - m)

    def check(self, where: str) -> None:
        for key in ("step_length", "speed", "tau_max", "dq_max", "mu", "knee_max"):
            if getattr(self, key) <= 0:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be positive")
        for key in ("clearance", "zero_dynamics_tol", "stance_load_min"):
            if getattr(self, key) < 0:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be ≥ 0")
        _check_fractions(self, where, ("friction_margin", "start_friction_margin"))
        if self.boundary not in BOUNDARIES:
            raise ConfigError(
                f"{where}.boundary = {self.boundary!r}: must be one of {list(BOUNDARIES)}")
        for key in ("q_initial", "q_final", "dq_initial", "dq_final"):
            value = getattr(self, key)
            rates = key.startswith("dq")
            needed = ("transition",) if rates else ("fixed", "transition")
            if value is None and self.boundary in needed:
                raise ConfigError(f"{where}.{key}: missing key (needed with boundary: "
                                  f"{self.boundary})")
            if value is not None and rates and self.boundary != "transition":
                raise ConfigError(f"{where}.{key}: only with boundary: transition (or null)")
            if value is not None and len(value) != 5:
                raise ConfigError(f"{where}.{key} = {list(value)!r}: needs 5 "
                                  f"{'rates' if rates else 'angles'}")
        if self.robust is not None:
            self.robust.check(f"{where}.robust")
        if self.trunk_lean_max is not None and self.trunk_lean_max <= 0:
            raise ConfigError(
                f"{where}.trunk_lean_max = {self.trunk_lean_max!r}: must be positive or null")
        unknown = [name for name in self.constraints_off if name not in OPTIONAL_ROWS]
        if unknown or len(set(self.constraints_off)) < len(self.constraints_off):
            raise ConfigError(f"{where}.constraints_off = {list(self.constraints_off)!r}: each "
                              f"once, of {list(OPTIONAL_ROWS)}")
        if self.touchdown_vx_max is not None and self.touchdown_vx_max <= 0:
            raise ConfigError(
                f"{where}.touchdown_vx_max = {self.touchdown_vx_max!r}: must be positive or null")


@dataclass(frozen=True)
class Stage:
    """One optimiser stage (the paper's Fig. 3 levels), run from the previous stage's best."""

    method: str
    when: str = "always"  # "infeasible": run only if the stage before ended with a row unmet
    # differential_evolution (level 1, Table 2)
    population: int = 300
    knot_range: float = 0.8  # rad, search box for the knot deviations (trajectory.py)
    rate_range: float = 5.0  # rad/s, search box for q̇1(0) of `exact`
    recombination: float = 0.8  # Table 2's crossover fraction
    mutation: tuple[float, ...] = (0.5, 1.0)
    boundary_range: float = 0.3  # rad, search box of a free q(T) about its guess
    stall_generations: int = 50
    max_evaluations: int = 10401
    penalty: float = 1.0e4  # r in F(x, r) = J + r·Σ violation²
    grid: int | None = None  # time nodes of level 1's coarse grid; None: optimiser.grid
    feasible_ish: float = 0.1  # worst violation, in constraints.scales units, of a start
    distinct: float = 0.1  # starts differ by more than this fraction of the search box
    enough_starts: int = 4  # level 1 stops once it holds this many distinct feasible-ish starts
    # trust-constr / slsqp (level 2)
    tol: float = 0.01  # SLSQP: ftol = tol·1e-3 on J/J(x0)
    maxiter: int = 200
    starts: int = 1  # level 2 is run from this many of level 1's starts (best J first)

    def check(self, where: str) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"{where}.method = {self.method!r}: must be one of {list(METHODS)}")
        if self.when not in WHEN:
            raise ConfigError(f"{where}.when = {self.when!r}: must be one of {list(WHEN)}")
        for key in ("population", "stall_generations", "max_evaluations", "maxiter", "starts",
                    "enough_starts"):
            if getattr(self, key) < 1:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be ≥ 1")
        if self.grid is not None and self.grid < 11:
            raise ConfigError(f"{where}.grid = {self.grid!r}: must be ≥ 11 nodes or null")
        for key in ("penalty", "tol", "knot_range", "rate_range", "boundary_range",
                    "feasible_ish", "distinct"):
            if getattr(self, key) <= 0:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be positive")
        if not 0 <= self.recombination <= 1:
            raise ConfigError(f"{where}.recombination = {self.recombination!r}: must be in [0, 1]")
        if not 5 <= self.population <= 100_000:
            raise ConfigError(f"{where}.population = {self.population!r}: must be in [5, 100000] "
                              "(scipy's differential evolution needs at least 5)")
        if len(self.mutation) != 2 or not 0 <= self.mutation[0] <= self.mutation[1] < 2:
            raise ConfigError(f"{where}.mutation = {list(self.mutation)!r}: must be [min, max] "
                              "with 0 ≤ min ≤ max < 2")


@dataclass(frozen=True)
class Optimiser:
    formulation: str  # "exact" (q1 from the zero-dynamics ODE) or "paper" (all polynomial)
    degree: int  # polynomial degree in t
    grid: int  # time nodes on which constraints and the cost are evaluated
    seed: int
    stages: tuple[Stage, ...]

    def check(self, where: str) -> None:
        if self.formulation not in FORMULATIONS:
            raise ConfigError(
                f"{where}.formulation = {self.formulation!r}: must be one of {list(FORMULATIONS)}")
        if self.degree < 3:
            raise ConfigError(f"{where}.degree = {self.degree!r}: must be ≥ 3 (the paper uses 4)")
        if self.degree > 12:
            raise ConfigError(f"{where}.degree = {self.degree!r}: must be ≤ 12 (J has converged "
                              "by degree 10)")
        if not 11 <= self.grid <= 10_001:
            raise ConfigError(f"{where}.grid = {self.grid!r}: must be in [11, 10001] nodes")
        if self.seed < 0:
            raise ConfigError(f"{where}.seed = {self.seed!r}: must be ≥ 0")
        if not self.stages:
            raise ConfigError(f"{where}.stages: at least one stage is needed")
        for i, stage in enumerate(self.stages):
            stage.check(f"{where}.stages[{i}]")
        if self.stages[0].when != "always":
            raise ConfigError(f"{where}.stages[0].when = {self.stages[0].when!r}: the first "
                              "stage has no stage before it, so it must be 'always'")


@dataclass(frozen=True)
class Simulation:
    """MuJoCo validation: contact, controller and the verdict's thresholds."""

    timestep: float  # s
    steps: int  # heel strikes to simulate
    clock: str  # "phase" (hip over the stance foot) or "time" (since the last heel strike)
    kp: float  # 1/s², PD on the outputs y = q_a − h(s) (as a desired ÿ)
    kd: float  # 1/s
    correction_until: float  # fraction of the step by which the post-impact correction is gone
    perturb: float  # relative change of the initial joint rates for --perturb
    impratio: float
    solref: tuple[float, ...]  # (timeconst s, dampratio) of the foot contact
    solimp: tuple[float, ...]  # (dmin, dmax, width m) of the foot contact
    impact_duration: float  # s after touchdown the soft contact takes to absorb the impact
    log_every: float  # s between logged samples
    max_step_error: float  # verdict: mean step-to-step error of the last 5 steps
    max_duration_error: float  # verdict: |settled step duration / the gait's − 1|
    max_length_error: float  # verdict: |settled step length / the gait's − 1|
    max_orbit_error_q: float  # rad, verdict: settled RMS of q − q_gait(θ)
    max_orbit_error_dq: float  # rad/s, verdict: settled RMS of q̇ − q̇_gait(θ)
    max_friction_ratio: float  # verdict, of mu: peak |Fx/Fz| in single support, |∫Fx|/∫Fz of an impact
    max_slip: float  # m, stance-foot sliding per step (touchdown skid plus stance sliding)
    max_swing_load: float  # N, verdict: peak swing-foot normal force once it has lifted
    min_stance_load: float  # N, verdict: stance Fz in single support after the impact
    min_hip_height: float  # m, below it the walker has fallen
    survival_error: float = 0.02  # a disturbed walk survives: |settled duration and length / the
    #                               design's − 1| within it (issue 8), besides not falling
    noslip_iterations: int = 0  # MuJoCo's noslip passes after the main solver (0: off;
    #                             benchmarks/contact_convergence.py measures 20)
    speed_gain: float = 0.3  # the fraction of the settled speed error the trunk's lean removes
    #                          at each heel strike (sim/regulator.py; on by default: issue 28,
    #                          docs/decisions.md); 0: no regulation
    max_lean: float = 0.3  # rad, the regulator's largest lean (chosen on `rabbit`'s slopes and
    #                        payload: docs/decisions.md)
    reach_drop: float = 0.5  # past the designed touchdown the swing foot descends this many m a
    #                          m of the hip's travel (sim/reach.py); 0: the gait's Taylor extension
    reach_forward: float = 0.5  # m the foot moves ahead of the hip a m of descent
    reach_coast: float = 0.02  # m of the hip's travel over which the rates blend (coast) in
    recovery_height: float = 0.005  # m: a heel strike this far off the floor's design height
    #                                 (from the joint angles) starts a recovery step
    recovery_until: float = 0.9  # a recovery step's correction_until
    recovery_lift: bool = True  # after a step down, the swing foot kept over the floor it
    #                             leaves while it is behind the stance foot (sim/lift.py)
    friction_guard: float = 0.9  # the law keeps the model's predicted stance reaction within
    #                              this fraction of μ (sim/control.py's friction guard: the
    #                              verdict's own max_friction_ratio, not chosen by walking; 0: off)
    placement_at: float = 0.6  # fraction of the step at which the swing leg's touchdown angle
    #                            is set from the hip's measured speed (sim/placement.py; 0: off)
    placement_deadband: float = 0.4  # |centre-of-mass speed error| at or below which it is not
    placement_limit: float = 0.25  # of the step length: the most the rotation moves the foot
    control_period: float = dataclasses.field(default=0.0, metadata=runio.WHEN_SET)  # s: the
    #                       law computed once a period, its torques held between (0: every
    #                       physics step); a whole number of timesteps
    encoder_counts: int = dataclasses.field(default=0, metadata=runio.WHEN_SET)  # counts per
    #                       revolution of each angle the controller reads, its rates their
    #                       differences over a period (0: exact angles and rates)

    def check(self, where: str) -> None:
        if not 0 <= self.control_period <= 0.02:
            raise ConfigError(f"{where}.control_period = {self.control_period!r}: must be in "
                              "[0, 0.02] s")
        steps = self.control_period / self.timestep
        if self.control_period and abs(steps - round(steps)) > 1e-6:
            raise ConfigError(f"{where}.control_period = {self.control_period!r}: must be a whole "
                              f"number of physics steps (timestep {self.timestep:g} s)")
        if not (self.encoder_counts == 0 or 16 <= self.encoder_counts <= 2**32):
            raise ConfigError(f"{where}.encoder_counts = {self.encoder_counts!r}: must be 0 "
                              "(exact) or in [16, 2³²] counts per revolution")
        for key in ("timestep", "kp", "kd", "impratio", "log_every",
                    "impact_duration", "max_step_error", "max_duration_error",
                    "max_length_error", "max_orbit_error_q", "max_orbit_error_dq",
                    "max_friction_ratio", "max_slip", "min_hip_height", "survival_error"):
            if getattr(self, key) <= 0:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be positive")
        if not 0 <= self.speed_gain <= 1:
            raise ConfigError(f"{where}.speed_gain = {self.speed_gain!r}: must be in [0, 1]")
        if not 0 <= self.reach_drop <= 5:
            raise ConfigError(f"{where}.reach_drop = {self.reach_drop!r}: must be in [0, 5] m/m")
        if not 0 <= self.reach_forward <= 5:
            raise ConfigError(f"{where}.reach_forward = {self.reach_forward!r}: must be in [0, 5] "
                              "m/m")
        if not 0 < self.reach_coast <= 1:
            raise ConfigError(f"{where}.reach_coast = {self.reach_coast!r}: must be in (0, 1] m")
        if not self.recovery_height > 0:
            raise ConfigError(f"{where}.recovery_height = {self.recovery_height!r}: must be "
                              "positive")
        if not self.correction_until <= self.recovery_until <= 1:
            raise ConfigError(f"{where}.recovery_until = {self.recovery_until!r}: must be in "
                              f"[correction_until = {self.correction_until!r}, 1]")
        if not 0 <= self.friction_guard <= 1:
            raise ConfigError(f"{where}.friction_guard = {self.friction_guard!r}: must be in "
                              "[0, 1] (a fraction of μ; 0 turns it off)")
        if not (self.placement_at == 0 or 0.5 <= self.placement_at < 1):
            raise ConfigError(f"{where}.placement_at = {self.placement_at!r}: must be 0 (off) or "
                              "in [0.5, 1) of the step (after mid-stance)")
        if self.placement_at and not self.reach_drop:
            raise ConfigError(f"{where}.placement_at = {self.placement_at!r} needs the reach past "
                              f"the touchdown ({where}.reach_drop > 0): a swing leg turned forward "
                              "lands past the gait's end; set placement_at: 0 to walk without it")
        if not 0 <= self.placement_deadband <= 1:
            raise ConfigError(f"{where}.placement_deadband = {self.placement_deadband!r}: must be "
                              "in [0, 1]")
        if not 0 < self.placement_limit <= 0.5:
            raise ConfigError(f"{where}.placement_limit = {self.placement_limit!r}: must be in "
                              "(0, 0.5] of the step length")
        if not 0 < self.max_lean <= 0.5:
            raise ConfigError(f"{where}.max_lean = {self.max_lean!r}: must be in (0, 0.5] rad")
        for key in ("max_swing_load", "min_stance_load", "noslip_iterations"):
            if getattr(self, key) < 0:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be ≥ 0")
        if not 0 < self.correction_until <= 1:
            raise ConfigError(
                f"{where}.correction_until = {self.correction_until!r}: must be in (0, 1]")
        if not 1e-5 <= self.timestep <= 1e-3:
            raise ConfigError(f"{where}.timestep = {self.timestep!r}: must be in [1e-05, 0.001] s")
        if not self.timestep <= self.log_every <= 0.01:
            raise ConfigError(f"{where}.log_every = {self.log_every!r}: must be in [timestep = "
                              f"{self.timestep!r}, 0.01] s")
        if not 0 < self.perturb <= 1:
            raise ConfigError(f"{where}.perturb = {self.perturb!r}: must be in (0, 1]")
        if self.steps < 1:
            raise ConfigError(f"{where}.steps = {self.steps!r}: must be ≥ 1")
        if self.clock not in CLOCKS:
            raise ConfigError(f"{where}.clock = {self.clock!r}: must be one of {list(CLOCKS)}")
        if len(self.solref) != 2 or min(self.solref) <= 0:
            raise ConfigError(f"{where}.solref = {list(self.solref)!r}: must be [timeconst, dampratio] > 0")
        if len(self.solimp) != 3 or not 0 < self.solimp[0] <= self.solimp[1] < 1 \
                or self.solimp[2] <= 0:
            raise ConfigError(f"{where}.solimp = {list(self.solimp)!r}: must be [dmin, dmax, "
                              "width] with 0 < dmin ≤ dmax < 1 and width > 0")
        if self.solref[0] < 2 * self.timestep:
            raise ConfigError(f"{where}.solref = {list(self.solref)!r}: the time constant must be "
                              f"≥ 2 timesteps = {2 * self.timestep!r} s (MuJoCo's rule)")


@dataclass(frozen=True)
class Transitions:
    """Transition gaits between library speeds (design/transition.py: one step; multistep.py: K
    steps solved jointly); their module docstrings give the measurements behind each default."""

    steps: tuple[int, ...] = (3, 2)  # chains tried, in order, for a hop straight to the target
    steps_via: tuple[int, ...] = (2, 3)  # chains tried, in order, for a hop to a speed on the way
    homotopy: int = 4  # homotopy steps from the origin gait's end state (and T) to the target's
    halvings: int = 3  # a homotopy step not met: retried at half the step, this many times in all
    extra_degree: int = 2  # polynomial degree above the library's (the end rates take 2 knots)
    grid_refine: int = 2  # a one-step transition's grid: the library's intervals divided by this
    chain_grid_refine: int = 4  # a multi-step chain's grid: the library's intervals divided by this
    maxiter: int = 60  # SLSQP iterations a homotopy step at most (the library stage's if fewer)
    stance_load: float = 30.0  # N: every chained step's stance load at least this
    friction_margin: float = 0.2  # every chained step but the last: cone μ(1 − this) at most
    start_friction_margin: float = 0.8  # every transition step's first 5 %: cone μ(1 − this)

    def check(self, where: str) -> None:
        for key in ("steps", "steps_via"):
            value = getattr(self, key)
            if any(not _CHAIN[0] <= k <= _CHAIN[1] for k in value) or len(set(value)) < len(value):
                raise ConfigError(f"{where}.{key} = {list(value)!r}: must be distinct step counts "
                                  f"in [{_CHAIN[0]}, {_CHAIN[1]}] (one step is always tried first)")
        for key, (lo, hi) in _TRANSITION_INTS.items():
            if not lo <= getattr(self, key) <= hi:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be in "
                                  f"[{lo}, {hi}]")
        if self.stance_load < 0:
            raise ConfigError(f"{where}.stance_load = {self.stance_load!r}: must be ≥ 0 N")
        _check_fractions(self, where, ("friction_margin", "start_friction_margin"))


def _check_fractions(section, where: str, keys) -> None:
    """Each of `keys` of `section` None or in [0, 1) (a margin), else a one-line ConfigError."""
    for key in keys:
        value = getattr(section, key)
        if value is not None and not 0 <= value < 1:
            raise ConfigError(f"{where}.{key} = {value!r}: must be in [0, 1)")


_CHAIN = (2, 6)  # steps of a multi-step transition
_TRANSITION_INTS = {"homotopy": (1, 100), "halvings": (0, 20), "extra_degree": (0, 4),
                    "grid_refine": (1, 8), "chain_grid_refine": (1, 8), "maxiter": (1, 1000)}


STRESS_AXES = ("push_forward", "push_backward", "mu", "trunk_mass", "step_down", "step_up",
               "delay", "basin", "rough", "slope_up", "slope_down", "payload",
               "noise", "model", "period", "encoder")  # stress_axes.AXES's names (a test checks
#                                                        they agree)


@dataclass(frozen=True)
class AxisSearch:
    """One axis's search (stress.py), in place of its default ladder: the magnitudes
    first·2^j ≤ top, then bisected until failed − survived ≤ resolution (the magnitude's unit:
    N·s, μ below the floor's, × trunk mass above 1, m, physics steps of delay, the basin's radius,
    m of a rough floor, degrees of slope, kg of payload, rad RMS of noise, the model's ± fraction,
    physics steps of a control period, rad of an encoder's count)."""

    name: str
    first: float
    top: float
    resolution: float

    def check(self, where: str) -> None:
        if self.name not in STRESS_AXES:
            raise ConfigError(f"{where}.name = {self.name!r}: no such axis (the axes are "
                              f"{', '.join(STRESS_AXES)})")
        if not 0 < self.first < self.top:
            raise ConfigError(f"{where}: first = {self.first!r}, top = {self.top!r}: must be "
                              "0 < first < top")
        if not 0 < self.resolution < self.top:
            raise ConfigError(f"{where}.resolution = {self.resolution!r}: must be in (0, top)")


@dataclass(frozen=True)
class Stress:
    """`mjgait stress`'s search (stress.py's docstring; its AXES give each axis's default
    ladder)."""

    axes: tuple[AxisSearch, ...] = ()  # the axes searched, each with its ladder; () = stress's
    #                                    DEFAULT axes on their default ladders
    basin_samples: int = 16  # seeded directions a basin radius must survive
    samples: int = 10  # seeds (floors, noises) a rough floor's height or a noise level walks
    share: float = 0.9  # ... which passes when this share of them do (rounded up)
    rough_steps: int = 100  # steps a rough floor is rough (its height new at each), level after
    recovery_steps: int = 40  # a disturbed walk goes on this many steps at most after the
    #                           disturbance's last step, until it has recovered (metrics.survival)
    confirm_factor: float = 3.0  # each boundary found is walked again this many times as long
    #                              (at a fixed length), and must pass again to stand
    settle_tolerance: float = 0.01  # recovered: the last 5 steps' durations and lengths within
    #                                 this of each other ((max − min) / mean; docs/stress.md)
    quick_samples: int = 4  # basin directions and seeds with --quick
    quick_coarser: float = 4.0  # --quick: every resolution × this
    probes: int = 3  # interior points a bisection round: the bracket shrinks (probes + 1)× a round

    def check(self, where: str) -> None:
        names = [a.name for a in self.axes]
        if len(set(names)) < len(names):
            raise ConfigError(f"{where}.axes: {names!r} names an axis twice")
        for i, axis in enumerate(self.axes):
            axis.check(f"{where}.axes[{i}]")
        for key, (lo, hi) in {"basin_samples": (1, 1024), "quick_samples": (1, 1024),
                              "samples": (1, 1024), "rough_steps": (8, 10000),
                              "recovery_steps": (10, 10000),
                              "probes": (1, 15)}.items():
            if not lo <= getattr(self, key) <= hi:
                raise ConfigError(f"{where}.{key} = {getattr(self, key)!r}: must be in "
                                  f"[{lo}, {hi}]")
        if not 1.0 <= self.confirm_factor <= 100.0:
            raise ConfigError(f"{where}.confirm_factor = {self.confirm_factor!r}: must be in "
                              "[1, 100]")
        if not 0 < self.settle_tolerance < 1:
            raise ConfigError(f"{where}.settle_tolerance = {self.settle_tolerance!r}: must be in "
                              "(0, 1)")
        if not 0 < self.share <= 1:
            raise ConfigError(f"{where}.share = {self.share!r}: must be in (0, 1]")
        if not 1.0 <= self.quick_coarser <= 100.0:
            raise ConfigError(f"{where}.quick_coarser = {self.quick_coarser!r}: must be in "
                              "[1, 100]")


@dataclass(frozen=True)
class Config:
    name: str
    robot: Robot
    problem: Problem
    optimiser: Optimiser
    simulation: Simulation
    transitions: Transitions = Transitions()
    stress: Stress = Stress()

    def check(self) -> None:
        if not NAME.fullmatch(self.name):
            raise ConfigError(f"name = {self.name!r}: must be 1–64 letters, digits, '_', '-' or "
                              "'.', starting with a letter or digit")
        self.robot.check("robot")
        self.problem.check("problem")
        self.optimiser.check("optimiser")
        self.simulation.check("simulation")
        self.transitions.check("transitions")
        self.stress.check("stress")
        for joint in ("hip", "knee"):
            drive = getattr(self.robot.actuators, joint, None)
            if drive is not None and drive.coulomb >= self.problem.tau_max:
                raise ConfigError(f"robot.actuators.{joint}.coulomb = {drive.coulomb!r}: must be "
                                  f"below problem.tau_max = {self.problem.tau_max:g} N·m (the "
                                  "motor could not move its joint)")
        reach = self.robot.tibia.length + self.robot.femur.length
        if self.simulation.min_hip_height >= reach:
            raise ConfigError(f"simulation.min_hip_height = {self.simulation.min_hip_height!r}: "
                              f"must be below the legs' reach, tibia + femur = {reach:g} m")


def _build(cls, data, where: str):
    """Build dataclass `cls` from a mapping, strictly: every field typed, no key unknown."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where or 'config'}: expected a mapping, got {_short(data)}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = sorted(map(str, set(data) - set(fields)))
    if unknown:
        raise ConfigError(f"{where}.{unknown[0]}: unknown key (known: {', '.join(fields)})")
    values = {}
    for name, field in fields.items():
        key = f"{where}.{name}" if where else name
        if name not in data:
            if field.default is dataclasses.MISSING:
                raise ConfigError(f"{key}: missing key")
            continue
        hint = _optional(hints[name])
        if hint is not None and data[name] is None:
            values[name] = None
        else:
            values[name] = _coerce(hint or hints[name], data[name], key)
    return cls(**values)


def _optional(hint):
    """T for a hint `T | None`, else None."""
    args = typing.get_args(hint)
    if type(None) in args and len(args) == 2:
        return next(a for a in args if a is not type(None))
    return None


def _coerce(hint, value, key: str):
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, key)
    origin = typing.get_origin(hint)
    if origin is tuple:
        (item, _) = typing.get_args(hint)
        if not isinstance(value, list):
            raise ConfigError(f"{key} = {value!r}: expected a list")
        return tuple(_coerce(item, v, f"{key}[{i}]") for i, v in enumerate(value))
    if hint is float and isinstance(value, (int, float)) and not isinstance(value, bool):
        number = float(value) if abs(value) < 1e308 else math.inf
        if not math.isfinite(number):
            raise ConfigError(f"{key} = {_short(value)}: must be a finite number")
        return number
    if hint in (int, str, bool) and type(value) is hint:
        return value
    raise ConfigError(f"{key} = {_short(value)}: expected {getattr(hint, '__name__', hint)}")


def _short(value) -> str:
    """repr(value), cut to one short line."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def from_dict(data: dict) -> Config:
    """A checked Config from a parsed YAML mapping. Only the data is checked here; whether the
    boundary configurations are one periodic step is physics (`boundary.check`)."""
    for old, (new, why) in _MOVED.items():
        section, key = old.split(".")
        if isinstance(data, dict) and isinstance(data.get(section), dict) and key in data[section]:
            raise ConfigError(f"{old}: moved to {new} ({why})")
    config = _build(Config, data, "")
    config.check()
    return config


def resolve(source: str | Path | dict | Config) -> Config:
    """A checked Config: a built-in name (`rabbit`), a YAML path, a mapping shaped like the YAML,
    or a Config (checked again, so one made by dataclasses.replace is held to the same rules)."""
    if isinstance(source, Config):
        return from_dict(to_dict(source))
    if isinstance(source, dict):
        return from_dict(source)
    if isinstance(source, (str, Path)):
        return load(source)
    raise ConfigError(f"config: expected a name, a path or a mapping, got "
                      f"{type(source).__name__}")


def load(path: str | Path) -> Config:
    """Load a YAML file, or a built-in config by name (`rabbit`, `rabbit-hardware`)."""
    path = Path(path)
    if not path.suffix and (CONFIG_DIR / f"{path.name}.yaml").exists():
        path = CONFIG_DIR / f"{path.name}.yaml"
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"cannot read config {str(path)!r}: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise ConfigError(f"{path}: not UTF-8 text ({err.reason} at byte {err.start})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {_one_line(err)}") from None
    try:
        return from_dict(data)
    except ConfigError as err:
        raise ConfigError(f"{path}: {err}") from None


def _one_line(err: yaml.YAMLError) -> str:
    """A YAML error as one line: its problem and where it is."""
    mark = getattr(err, "problem_mark", None)
    where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
    return f"{getattr(err, 'problem', None) or err}{where}"


def builtin_names() -> list[str]:
    return sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))


def dump(config: Config) -> str:
    """YAML text that `load` reads back to an equal config: a built-in config as it ships (its
    commented file, what `mjgait config NAME` prints), any other its keys in the YAML's order."""
    config = resolve(config)
    if config.name in builtin_names() and load(config.name) == config:
        return (CONFIG_DIR / f"{config.name}.yaml").read_text(encoding="utf-8")
    header = (f"# mjgait config {config.name!r}, written by mjgait.dump_config; every key is the "
              "built-ins' (`mjgait config rabbit` comments each)\n")
    return header + runio.yaml_text(to_dict(config))


def to_dict(config: Config) -> dict:
    """The config as plain YAML-ready data (tuples as lists)."""
    return runio.plain(config)
