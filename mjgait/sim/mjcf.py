"""Robot → MJCF: the planar walker MuJoCo validates gaits on; maps to and from the paper's q.

The walker (like dm_control's): the trunk is the root body, its origin at the hip, with joints slide
`rootx`, slide `rootz`, hinge `rooty` (qpos[2] = θ3: a positive rotation about +y turns the up
vector toward +x, the model's θ convention). Two identical legs `a`, `b`: femur_X (hinge hip_X) →
tibia_X (hinge knee_X) → foot sphere foot_X centred on the foot point. Every body frame is that of
its link at zero joint angle, +z pointing up the link, so θ_femur = θ3 + hip and
θ_tibia = θ_femur + knee:
    stance leg  hip = q3,  knee = q2        swing leg  hip = −q4,  knee = q5
and the motor torques follow by virtual work (`torques_to_ctrl`). World z is the model's y; the
floor is lowered by the foot radius, so a foot point at z = 0 touches it.

A Scene adds what a disturbance changes in MuJoCo only (disturb.scene): a floor of segments
(one box geom per segment), gravity turned for a slope, and a point-mass payload merged into the
trunk's inertial by the parallel-axis theorem (`loaded`).

`pinned_xml` is the same chain hinged to the world at the stance ankle, on a slide along x: the
tests' oracle for M and C q̇ + G, whose qpos = S q (`pinned_map`) is constant in q: the slide
x = r q1 (the rolling foot, model.py) and the hinges a signed copy of q.

Regenerate the committed model with `python -m mjgait.mjcf` (writes mjcf/rabbit.xml).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjgait.physics import model as md
from mjgait.config import Config, Link, Robot, Simulation, load

JOINTS = ("rootx", "rootz", "rooty", "hip_a", "knee_a", "hip_b", "knee_b")  # qpos/qvel order
MOTORS = ("hip_a", "knee_a", "hip_b", "knee_b")  # ctrl order
STANCES = ("a", "b")
LINK_GEOMS = ("trunk", "femur_a", "tibia_a", "femur_b", "tibia_b")  # a fall if they touch
XML_PATH = Path(__file__).parents[2] / "mjcf" / "rabbit.xml"

_LINK_RADIUS = 0.02  # m, drawn link capsules (massless; they touch the floor only in a fall)
_SHIN_GAP = 0.06  # m, the tibia capsule stops this far above the foot point: clear of the floor
#                   while the tibia is within 72° of vertical (cos θ > (0.02 − r_foot) / 0.06)
_AXIAL = 0.01  # inertia about a link's own (z) axis, as a fraction of I; x gets I. Motion is about
#                y only, so neither enters the dynamics; they satisfy the triangle inequality.
_HIP = md.POINTS.index("hip")
_STEP_HALF = (500.0, 0.5)  # m, half length and half width of a floor step's box: past any walk
#                           (1 km: 2000 steps of 0.5 m, a rough floor's confirming walk among them)
_STEP_BASE = 0.1  # m, a step's box reaches this far below the lower floor level


@dataclass(frozen=True)
class PointMass:
    """A load fixed to the trunk: its mass [kg] at (x, z) in the trunk's frame [m] (origin the
    hip, z up the trunk)."""

    mass: float
    at: tuple[float, float]


@dataclass(frozen=True)
class Scene:
    """What MuJoCo simulates besides the robot and the config (disturb.scene)."""

    floor: tuple[tuple[float, float], ...] = ()  # edges (x, height beyond it) [m], x increasing;
    #                                              height 0 before the first
    gravity: tuple[float, float] | None = None  # (x, z) [m/s²]; None: (0, −robot.gravity)
    payload: PointMass | None = None


FLAT = Scene()


@dataclass(frozen=True)
class Inertial:
    """A body's mass [kg], centre of mass (x, z) in its frame [m] and principal moments
    (I_x, I_y, I_z) about it [kg·m²]; motion is about y."""

    mass: float
    com: tuple[float, float]
    moments: tuple[float, float, float]


def loaded(link: Link, z: float, load: PointMass) -> Inertial:
    """The link (centre of mass at (0, z), I about it; the axial moment _AXIAL·I) and a point mass
    merged, by the parallel-axis theorem: m = m₁ + m₂, c = (m₁ c₁ + m₂ c₂) / m, and with
    S_x = Σ mᵢ (xᵢ − c_x)², S_z = Σ mᵢ (zᵢ − c_z)²: I_y = I + S_x + S_z (the one moment the
    planar motion feels), I_x = I + S_z, I_z = _AXIAL·I + S_x (the product of inertia −Σ mᵢ δx δz
    left out: it couples rotations about x and z only, which the planar walker never makes)."""
    parts = ((link.mass, np.array([0.0, z])), (load.mass, np.array(load.at, dtype=float)))
    mass = sum(m for m, _ in parts)
    com = sum(m * p for m, p in parts) / mass
    sx, sz = (sum(m * (p[i] - com[i]) ** 2 for m, p in parts) for i in (0, 1))
    i = link.inertia
    return Inertial(mass=float(mass), com=(float(com[0]), float(com[1])),
                    moments=(float(i + sz), float(i + sx + sz), float(_AXIAL * i + sx)))

# (θ3, hip_a, knee_a, hip_b, knee_b) = X q, from θ3 = q1 − q2 − q3 and the leg map above
_FROM_Q = {
    "a": np.array([[1, -1, -1, 0, 0],
                   [0, 0, 1, 0, 0],
                   [0, 1, 0, 0, 0],
                   [0, 0, 0, -1, 0],
                   [0, 0, 0, 0, 1]], dtype=float),
    "b": np.array([[1, -1, -1, 0, 0],
                   [0, 0, 0, -1, 0],
                   [0, 0, 0, 0, 1],
                   [0, 0, 1, 0, 0],
                   [0, 1, 0, 0, 0]], dtype=float),
}
TO_Q = {s: np.linalg.inv(X) for s, X in _FROM_Q.items()}  # exact: X is a signed unimodular matrix
# Virtual work: motor angles j = J (q2…q5) ⇒ τ = Jᵀ ctrl ⇒ ctrl = J⁻ᵀ τ.
CTRL = {s: np.linalg.inv(X[1:, 1:]).T for s, X in _FROM_Q.items()}


def to_paper(qpos: np.ndarray, qvel: np.ndarray, stance: str) -> tuple[np.ndarray, np.ndarray]:
    """Walker state (..., 7) → the paper's (q, q̇) (..., 5) with leg `stance` on the ground."""
    T = TO_Q[stance]
    return qpos[..., 2:] @ T.T, qvel[..., 2:] @ T.T


def from_paper(model: md.Model, q: np.ndarray, dq: np.ndarray, stance: str,
               foot_xy) -> tuple[np.ndarray, np.ndarray]:
    """The paper's (q, q̇) (..., 5) → walker (qpos, qvel) (..., 7), the stance ankle at
    foot_xy = (x, z), rolling (its contact point at rest): hip = foot + p_hip(q), hip velocity
    = J_hip(q) q̇ + (r q̇1, 0)."""
    X = _FROM_Q[stance]
    hip = np.asarray(foot_xy) + md.points(model, q)[..., _HIP, :]
    hip_vel = (np.einsum("...cj,...j->...c", md.point_jacobian(model.point_coef[_HIP], q), dq)
               + md.ankle_velocity(model, dq))
    return (np.concatenate([hip, q @ X.T], axis=-1),
            np.concatenate([hip_vel, dq @ X.T], axis=-1))


def torques_to_ctrl(tau: np.ndarray, stance: str) -> np.ndarray:
    """The paper's τ1…τ4 (on q2…q5), (..., 4) → motor commands in MOTORS order. With leg a on the
    ground: (hip_a, knee_a, hip_b, knee_b) = (τ2, τ1, −τ3, τ4)."""
    return tau @ CTRL[stance].T


def _f(x: float) -> str:
    return repr(float(x))


def _vec(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _inertial(link: Link, z: float) -> str:
    """Explicit inertial: centre of mass at (0, 0, z) on the link's axis, I about y."""
    i = link.inertia
    return (f'<inertial pos="0 0 {_f(z)}" mass="{_f(link.mass)}" '
            f'diaginertia="{_vec(i, i, round(_AXIAL * i, 9))}"/>')


def _trunk_inertial(trunk: Link, payload: PointMass | None) -> str:
    if payload is None:
        return _inertial(trunk, trunk.com)
    body = loaded(trunk, trunk.com, payload)
    return (f'<inertial pos="{_vec(body.com[0], 0, body.com[1])}" mass="{_f(body.mass)}" '
            f'diaginertia="{_vec(*body.moments)}"/>')


def _drive(robot: Robot, joint: str) -> str:
    """A joint's drive (robot.actuators.hip or .knee) as MuJoCo's joint attributes: the rotor's
    armature N² J_rotor, the viscous friction as damping, the Coulomb friction as frictionloss
    (model.py's); nothing without actuators."""
    if robot.actuators is None:
        return ""
    a = getattr(robot.actuators, joint)
    return (f' armature="{_f(a.armature)}" damping="{_f(a.viscous)}"'
            f' frictionloss="{_f(a.coulomb)}"')


def _leg(side: str, robot: Robot) -> str:
    femur, tibia = robot.femur, robot.tibia
    shin_end = _f(round(_SHIN_GAP - tibia.length, 9))
    return f"""
      <body name="femur_{side}">
        <joint name="hip_{side}"{_drive(robot, "hip")}/>
        {_inertial(femur, -femur.com)}
        <geom name="femur_{side}" class="link_{side}" fromto="0 0 0 0 0 {_f(-femur.length)}"/>
        <body name="tibia_{side}" pos="0 0 {_f(-femur.length)}">
          <joint name="knee_{side}"{_drive(robot, "knee")}/>
          {_inertial(tibia, -tibia.com)}
          <geom name="tibia_{side}" class="link_{side}" fromto="0 0 0 0 0 {shin_end}"/>
          <geom name="foot_{side}" class="foot" pos="0 0 {_f(-tibia.length)}"/>
        </body>
      </body>"""


def _floor(r_foot: float, floor: tuple[tuple[float, float], ...]) -> str:
    """The floor (a foot point at z = 0 touches it; Scene.floor's segments). Flat: a plane. One
    edge (x_edge, h): the plane at the lower level and a box `step` whose top is the higher one
    (beyond x_edge for h > 0, before it for h < 0). More: a box `floor_i` per segment i (0 before
    the first edge), its top the segment's height, over its x span (the first and last reaching
    2·500 m past their edge), each down to _STEP_BASE below the lowest, over the plane there."""
    z0 = -r_foot
    plane = '<geom name="floor" type="plane" pos="0 0 {}" size="0 0 0.1" contype="1"{}' \
            'rgba="0.6 0.6 0.6 1"/>'
    if not floor:
        return plane.format(_f(z0), "\n          ")
    if len(floor) == 1:
        ((edge, h),) = floor
        low, high = z0 + min(h, 0.0), z0 + max(h, 0.0)
        x = edge + _STEP_HALF[0] if h > 0 else edge - _STEP_HALF[0]
        return plane.format(_f(low), " ") + "\n    " + _box("step", x, _STEP_HALF[0], low, high)
    edges = [e for e, _ in floor]
    heights = [0.0] + [h for _, h in floor]
    low = z0 + min(heights)
    bounds = [edges[0] - 2 * _STEP_HALF[0], *edges, edges[-1] + 2 * _STEP_HALF[0]]
    boxes = [_box(f"floor_{i}", 0.5 * (a + b), 0.5 * (b - a), low, z0 + h)
             for i, (a, b, h) in enumerate(zip(bounds, bounds[1:], heights))]
    return "\n    ".join([plane.format(_f(low - _STEP_BASE), " "), *boxes])


def _box(name: str, x: float, half_x: float, low: float, top: float) -> str:
    """A floor box centred at x, half length half_x, its top at `top`, its bottom _STEP_BASE
    below `low`."""
    half_z = 0.5 * (top - low) + 0.5 * _STEP_BASE
    return (f'<geom name="{name}" type="box" pos="{_vec(x, 0, top - half_z)}" '
            f'size="{_vec(half_x, _STEP_HALF[1], half_z)}" contype="1" '
            f'rgba="0.5 0.5 0.55 1"/>')


def _sensors() -> str:
    """Per physics step in sensordata: each foot's contact count and net force on the floor
    (world frame, on the floor from the foot), each link's contact count, each foot's position."""
    feet = "\n".join(f'    <contact name="contact_{s}" geom1="foot_{s}" body2="world" '
                     f'data="found force" reduce="netforce"/>' for s in STANCES)
    links = "\n".join(f'    <contact name="touch_{g}" geom1="{g}" body2="world" data="found"/>'
                      for g in LINK_GEOMS)
    where = "\n".join(f'    <framepos name="at_{s}" objtype="geom" objname="foot_{s}"/>'
                      for s in STANCES)
    return f"  <sensor>\n{feet}\n{links}\n{where}\n  </sensor>\n"


def walker_xml(robot: Robot, sim: Simulation, mu: float, tau_max: float,
               name: str = "custom", scene: Scene = FLAT, sensors: bool = False) -> str:
    """The floating planar walker: motors ±tau_max [N·m], floor friction mu, from config `name`;
    the scene's floor, gravity and payload; the sensors of `_sensors` if asked."""
    trunk, r_foot, cap = robot.trunk, robot.foot_radius, _f(_LINK_RADIUS)
    gravity = (f"0 0 {_f(-robot.gravity)}" if scene.gravity is None
               else _vec(scene.gravity[0], 0, scene.gravity[1]))
    solref, solimp = _vec(*sim.solref), _vec(*sim.solimp)
    noslip = f' noslip_iterations="{sim.noslip_iterations}"' if sim.noslip_iterations else ""
    legs = _leg("a", robot) + _leg("b", robot)
    motors = "\n".join(f'    <motor name="{j}" joint="{j}" gear="1" ctrllimited="true" '
                       f'ctrlrange="{_vec(-tau_max, tau_max)}"/>' for j in MOTORS)
    return f"""<!-- generated by mjgait.mjcf from config {name}; do not edit -->
<mujoco model="{name}">
  <compiler angle="radian" inertiafromgeom="false"/>
  <!-- Heel strike: fully plastic, non-slipping (benchmarks/contact_convergence.py). The foot geoms
       have priority, so the foot/floor contact takes their solref = (time constant s, damping
       ratio) = {solref}: overdamped, so the impact's penetration is not given back as a bounce,
       the damping rate 2/(dmax·timeconst) at the timestep's limit. solimp = {solimp}: the
       impedance is dmin at zero penetration, so the soft constraint's regulariser R·f outweighs
       the contact point's velocity-product acceleration (J̇q̇, which MuJoCo's constraint
       acceleration leaves out) and the loaded stance foot does not chatter; it reaches dmax
       within width metres, so the heel strike is stiff.
       Elliptic cones with impratio {_f(sim.impratio)} make friction hard relative to the normal
       force, so a foot inside the cone does not creep; Newton converges these stiff contacts in
       few iterations; implicitfast is MuJoCo's recommended integrator. -->
  <option timestep="{_f(sim.timestep)}" gravity="{gravity}" integrator="implicitfast"
          cone="elliptic" solver="Newton" impratio="{_f(sim.impratio)}"{noslip}/>
  <default>
    <joint type="hinge" axis="0 1 0" damping="0" armature="0"/>
    <!-- links collide with the floor (contype 1) but not with each other (contype 0) -->
    <geom contype="0" conaffinity="1" condim="3" friction="{_f(mu)} 0.005 0.0001"/>
    <default class="link_a"><geom type="capsule" size="{cap}" rgba="0.8 0.4 0.2 1"/></default>
    <default class="link_b"><geom type="capsule" size="{cap}" rgba="0.2 0.4 0.8 1"/></default>
    <default class="foot">
      <geom type="sphere" size="{_f(r_foot)}" priority="1" solref="{solref}" solimp="{solimp}"
            rgba="0 0 0 1"/>
    </default>
  </default>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <!-- a foot point at z = 0 touches the floor -->
    {_floor(r_foot, scene.floor)}
    <body name="trunk">
      <joint name="rootx" type="slide" axis="1 0 0"/>
      <joint name="rootz" type="slide" axis="0 0 1"/>
      <joint name="rooty"/>
      {_trunk_inertial(trunk, scene.payload)}
      <geom name="trunk" type="capsule" size="{cap}" fromto="0 0 0 0 0 {_f(trunk.length)}"
            rgba="0.5 0.5 0.5 1"/>
      <site name="hip" size="0.03"/>
      <camera name="side" mode="trackcom" pos="0 -3 0" xyaxes="1 0 0 0 0 1"/>{legs}
    </body>
  </worldbody>
  <actuator>
{motors}
  </actuator>
{_sensors() if sensors else ""}</mujoco>
"""


def pinned_map(robot: Robot) -> np.ndarray:
    """S (6, 5): qpos of `pinned_xml` = S q, (x, θ1, θ2 − θ1, …, θ5 − θ4) = (r q1, q1, −q2, −q3,
    −q4, q5); its qvel and qacc are S q̇ and S q̈, and generalised forces map back by Sᵀ."""
    S = np.zeros((6, 5))
    S[0, 0] = robot.foot_radius
    S[1:] = np.diag([1.0, -1.0, -1.0, -1.0, 1.0])
    return S


def pinned_xml(robot: Robot) -> str:
    """The chain of the model's single-support phase, its stance ankle hinged on a slide along x
    (`pinned_map`): the dynamics oracle of the tests."""
    tibia, femur, trunk = robot.tibia, robot.femur, robot.trunk
    return f"""<mujoco model="pinned">
  <option gravity="0 0 {_f(-robot.gravity)}"/>
  <default><joint type="hinge" axis="0 1 0"/></default>
  <worldbody>
    <body name="stance_tibia">
      <joint name="ankle_x" type="slide" axis="1 0 0"/>
      <joint name="ankle"/>
      {_inertial(tibia, tibia.length - tibia.com)}
      <body name="stance_femur" pos="0 0 {_f(tibia.length)}">
        <joint name="stance_knee"{_drive(robot, "knee")}/>
        {_inertial(femur, femur.length - femur.com)}
        <body name="trunk" pos="0 0 {_f(femur.length)}">
          <joint name="stance_hip"{_drive(robot, "hip")}/>
          {_inertial(trunk, trunk.com)}
          <body name="swing_femur">
            <joint name="swing_hip"{_drive(robot, "hip")}/>
            {_inertial(femur, -femur.com)}
            <body name="swing_tibia" pos="0 0 {_f(-femur.length)}">
              <joint name="swing_knee"{_drive(robot, "knee")}/>
              {_inertial(tibia, -tibia.com)}
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def config_xml(config: Config, scene: Scene = FLAT, sensors: bool = False) -> str:
    """walker_xml for a loaded config."""
    return walker_xml(config.robot, config.simulation, config.problem.mu, config.problem.tau_max,
                      config.name, scene, sensors)


if __name__ == "__main__":
    XML_PATH.write_text(config_xml(load("rabbit")))
    print(f"wrote {XML_PATH}")
