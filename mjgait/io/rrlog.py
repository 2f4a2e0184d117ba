"""Rerun logging: the only module that imports rerun (entity paths, blueprint, log_gait, log_sim).

Entity paths (joint numbering and signs as in the naming header of model.py):
  gait/q/q1…q5, gait/dq/dq1…dq5, gait/tau/tau1…tau4      timeline gait_time [s], N rows each
  gait/robot/links, gait/robot/joints                     stick figure, stance foot at the origin
  sim/q/q1…q5 with sim/q_ref/q1…q5, sim/dq/dq1…dq5 with sim/dq_ref/dq1…dq5,
  sim/tau/tau1…tau4, sim/contact/foot_{a,b}/{fx,fz} [N], sim/contact/friction_ratio (max |Fx|/Fz
  of the loaded feet), sim/contact/mu (if summary has "mu"), sim/stance (0 = leg a),
  sim/swing_height [m], sim/orbit/{q,dq} (|q − q_gait(θ)|, |q̇ − q̇_gait(θ)|, per sample)
                                                          timeline sim_time [s], K rows each
  sim/robot/links, sim/robot/joints                       the walker in the world, x forward, z up
  sim/robot/follow                                        frame at (x_hip, 0, 0) for the camera
                                                          (these three: every `robot_dt`, 10 ms)
  sim/impacts                                             heel strike k = 1…S ends step k (S rows)
  sim/steps/<metric>                                      per-step numbers (not the t_* times),
                                                          timeline step (and sim_time at t_end)
  sim/summary, world/ground                               static
  schedule/scheduled, schedule/gait, schedule/measured    a speed schedule (schedule.py): the
                                                          scheduled speed, the gait walked and
                                                          MuJoCo's step speed [m/s], timeline
                                                          schedule_step (one row a step)
rerun's API changes between versions (this is written for rerun-sdk 0.41): keep every call here.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
import rerun.chunk

from mjgait.sim import metrics
from mjgait.physics import model as md
from mjgait import runio

GAIT_TIME, SIM_TIME, STEP = "gait_time", "sim_time", "step"
SCHEDULE_STEP = "schedule_step"  # a speed schedule's steps (transition.py)
JOINTS = ("stance tibia", "stance knee", "stance hip", "swing hip", "swing knee")  # q1…q5
ROBOT_DT = 0.01  # s, period of the drawn walker (the plots keep every sample)

_JOINT_COLORS = ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189))
_REF_COLOR = (150, 150, 150)
_LEG_COLORS = ((230, 120, 30), (40, 110, 210))  # leg a, leg b
_TRUNK_COLOR = (90, 90, 90)
_GROUND_COLOR = (120, 100, 80)
_LINK_RADIUS = 0.015  # m
_JOINT_RADIUS = 0.025  # m
_TICK = 0.5  # m, ground tick spacing
_STEP_VIEWS = {  # per-step views: title → metric names (metrics.per_step's)
    "step-to-step error": ("step_error", "step_error_q", "step_error_dq"),
    "error to the gait's touchdown x*": ("impact_error", "impact_error_q", "impact_error_dq"),
    "orbit error (RMS, peak) [rad, rad/s]": ("orbit_error_q_rms", "orbit_error_q_max",
                                             "orbit_error_dq_rms", "orbit_error_dq_max"),
    "friction / μ": ("friction_peak", "friction_single_support", "friction_strike_peak",
                     "friction_strike_impulse"),
    "skid, sliding, slip [m]": ("skid", "sliding", "slip"),
    "clearance [m]": ("clearance",),
    "duration, length: error to the gait": ("duration_error", "length_error"),
}
_FORCE_MARGIN = 0.25  # of the single-support range, above and below it, in the contact-force view
_IMPACT_VIEW = 0.01  # s after a heel strike left out of the contact-force axis (kN impact peaks)


# --- the layout -------------------------------------------------------------------------------

def _series_view(name: str, *paths: str) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(name=name, origin="/", contents=[f"+ {p}" for p in paths],
                              plot_legend=rrb.PlotLegend(visible=True))


def _step_view(title: str) -> rrb.TimeSeriesView:
    return _series_view(title, *(f"sim/steps/{key}" for key in _STEP_VIEWS[title]))


def _joint_views(kind: str) -> list[rrb.TimeSeriesView]:
    leaf, unit = ("q", "rad") if kind == "q" else ("dq", "rad/s")
    return [_series_view(f"{leaf}{i} {JOINTS[i - 1]} [{unit}]", f"sim/{kind}/{leaf}{i}",
                         f"sim/{kind}_ref/{leaf}{i}") for i in range(1, 6)]


def _robot_view(name: str, contents: list[str], look_x: float, distance: float,
                origin: str = "/", grid: bool = True) -> rrb.Spatial3DView:
    """A side view (from −y) of the x–z plane of `origin`, looking at x = look_x from `distance`
    metres."""
    eye = rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital, position=(look_x, -distance, 0.7),
                            look_target=(look_x, 0.0, 0.7), eye_up=(0.0, 0.0, 1.0))
    return rrb.Spatial3DView(name=name, origin=origin, contents=[f"+ {c}" for c in contents],
                             eye_controls=eye, line_grid=grid)


def blueprint(with_sim: bool = True, x_range: tuple[float, float] = (0.0, 0.5),
              force_range: tuple[float, float] = (-100.0, 600.0)) -> rrb.Blueprint:
    """The viewer layout: walker, joints (actual vs reference), torques, contact, orbit error,
    steps, gait.

    `x_range`: the walk's extent in x [m], for the whole-walk camera; `force_range` [N]: the
    contact-force axis, the single-support forces' (the heel strikes' kN spikes leave it). The walker view follows the
    hip by taking the moving frame sim/robot/follow as its origin (the ground's ticks pass by);
    rerun 0.41's `tracking_entity` ignores the given eye position and sets its distance from the
    scene's bounds, which put the robot out of sight.
    """
    gait_tab = rrb.Horizontal(
        _robot_view("gait: stick figure", ["gait/robot/**", "world/**"], 0.25, 3.0),
        rrb.Vertical(_series_view("gait q [rad]", "gait/q/**"),
                     _series_view("gait q̇ [rad/s]", "gait/dq/**"),
                     _series_view("gait τ [N·m]", "gait/tau/**")),
        name="gait (timeline gait_time)")
    if not with_sim:
        return rrb.Blueprint(rrb.Tabs(gait_tab), rrb.TimePanel(timeline=GAIT_TIME))
    x0, x1 = x_range
    walker = rrb.Tabs(
        _robot_view("walker (following the hip)", ["sim/robot/**", "world/**"], 0.0, 1.8,
                    origin="sim/robot/follow", grid=False),
        _robot_view("whole walk", ["sim/robot/**", "world/**"], 0.5 * (x0 + x1),
                    max(3.0, 0.4 * (x1 - x0))))
    left = rrb.Vertical(
        walker,
        rrb.Horizontal(_series_view("friction ratio |Fx|/Fz", "sim/contact/friction_ratio",
                                    "sim/contact/mu"),
                       rrb.TimeSeriesView(
                           name="contact forces [N] (single support; heel strikes off scale)",
                           origin="/", contents=["+ sim/contact/foot_a/**",
                                                 "+ sim/contact/foot_b/**"],
                           plot_legend=rrb.PlotLegend(visible=True),
                           axis_y=rrb.ScalarAxis(range=force_range, zoom_lock=False))),
        rrb.Horizontal(_series_view("orbit error: q − q_gait(θ) [rad], q̇ − q̇_gait(θ) [rad/s]",
                                    "sim/orbit/**"),
                       _step_view("step-to-step error"),
                       _series_view("swing foot height [m]", "sim/swing_height")),
        row_shares=[3, 2, 2])
    right = rrb.Vertical(
        rrb.Tabs(rrb.Vertical(*_joint_views("q"), name="q vs reference"),
                 rrb.Vertical(*_joint_views("dq"), name="q̇ vs reference")),
        _series_view("torques [N·m]", "sim/tau/**"),
        row_shares=[4, 1])
    sim_tab = rrb.Horizontal(left, right, column_shares=[3, 2], name="simulation")
    steps_tab = rrb.Horizontal(
        rrb.Grid(*[_step_view(title) for title in _STEP_VIEWS],
                 _series_view("all per-step metrics", "sim/steps/**"), grid_columns=2),
        rrb.Vertical(rrb.TextDocumentView(name="summary", origin="sim/summary"),
                     rrb.TextLogView(name="heel strikes", origin="sim/impacts")),
        column_shares=[3, 2], name="steps")
    return rrb.Blueprint(rrb.Tabs(sim_tab, steps_tab, gait_tab),
                         rrb.TimePanel(timeline=SIM_TIME))


# --- small helpers ----------------------------------------------------------------------------

def _style(rec, path: str, name: str, color, width: float = 2.0) -> None:
    rec.log(path, rr.SeriesLines(names=name, colors=[color], widths=width), static=True)


def _scalars(rec, path: str, times, values) -> None:
    rec.send_columns(path, indexes=times,
                     columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=np.float64)))


def _joint_series(rec, root: str, times, values, leaf: str, reference: bool = False) -> None:
    for i in range(values.shape[1]):
        path = f"{root}/{leaf}{i + 1}"
        label = f"{leaf}{i + 1} ref" if reference else f"{leaf}{i + 1}"
        color = _REF_COLOR if reference else _JOINT_COLORS[i % len(_JOINT_COLORS)]
        _style(rec, path, label, color, 1.5 if reference else 2.0)
        _scalars(rec, path, times, values[:, i])


def _xyz(points_xz: np.ndarray) -> np.ndarray:
    """(..., 2) planar (x, z) → (..., 3) with y = 0."""
    return np.insert(points_xz, 1, 0.0, axis=-1).astype(np.float32)


def _stick_figure(rec, root: str, times, pts: np.ndarray, stance=None) -> None:
    """Links as three strips a frame (stance leg, trunk, swing leg) and the six points."""
    n = len(pts)
    p = _xyz(pts)
    # POINTS: stance_foot, stance_knee, hip, head, swing_knee, swing_foot; three points a strip
    # (the trunk's head twice), so that rerun takes them as one array
    strips = p[:, [[0, 1, 2], [2, 3, 3], [2, 4, 5]]].reshape(3 * n, 3, 3)
    leg = np.zeros(n, dtype=int) if stance is None else np.asarray(stance, dtype=int) % 2
    colors = np.empty((n, 3, 3), dtype=np.uint8)
    colors[:, 0] = np.array(_LEG_COLORS, dtype=np.uint8)[leg]
    colors[:, 1] = _TRUNK_COLOR
    colors[:, 2] = np.array(_LEG_COLORS, dtype=np.uint8)[1 - leg]
    rec.send_columns(f"{root}/links", indexes=times, columns=rr.LineStrips3D.columns(
        strips=strips, colors=colors.reshape(-1, 3)).partition(np.full(n, 3)))
    rec.send_columns(f"{root}/joints", indexes=times, columns=rr.Points3D.columns(
        positions=p.reshape(-1, 3)).partition(np.full(n, len(md.POINTS))))
    rec.log(f"{root}/links", rr.LineStrips3D.from_fields(radii=_LINK_RADIUS), static=True)
    rec.log(f"{root}/joints", rr.Points3D.from_fields(radii=_JOINT_RADIUS,
                                                      colors=[_TRUNK_COLOR]), static=True)


def _world(rec, x_min: float, x_max: float) -> None:
    """x forward, z up; the floor z = 0 from x_min to x_max with a tick every 0.5 m."""
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    ticks = np.arange(np.ceil(x_min / _TICK), np.floor(x_max / _TICK) + 1) * _TICK
    strips = [[(x_min, 0.0, 0.0), (x_max, 0.0, 0.0)]] + [[(x, 0.0, 0.0), (x, 0.0, -0.05)]
                                                         for x in ticks]
    rec.log("world/ground", rr.LineStrips3D(strips, colors=[_GROUND_COLOR], radii=0.006),
            static=True)


def _decimate(t: np.ndarray, dt: float | None) -> np.ndarray:
    """Indices of the first sample at or after each multiple of dt (and the last sample)."""
    if not dt or len(t) < 2:
        return np.arange(len(t))
    idx = np.searchsorted(t, np.arange(t[0], t[-1], dt), side="left")
    return np.unique(np.append(idx, len(t) - 1))


def _is_number(value) -> bool:
    return (isinstance(value, (bool, int, float, np.bool_, np.integer, np.floating))
            and math.isfinite(float(value)))


# --- the gait and the simulation ---------------------------------------------------------------

def log_gait(rec: rr.RecordingStream, model: md.Model, gait) -> None:
    """The optimised gait on `gait_time`: q, q̇, τ per joint and the stick figure (N rows each)."""
    times = [rr.TimeColumn(GAIT_TIME, duration=np.asarray(gait.t, dtype=np.float64))]
    _joint_series(rec, "gait/q", times, gait.q, "q")
    _joint_series(rec, "gait/dq", times, gait.dq, "dq")
    _joint_series(rec, "gait/tau", times, gait.tau, "tau")
    _stick_figure(rec, "gait/robot", times, md.points(model, gait.q))


def log_sim(rec: rr.RecordingStream, model: md.Model, sim,
            robot_dt: float | None = ROBOT_DT) -> None:
    """A simulation result (see module docstring) on `sim_time` and `step`. The walker is drawn
    every `robot_dt` seconds (None or 0: every sample); every plotted series keeps all K samples;
    the references come with the result (q_ref, dq_ref)."""
    t = np.asarray(sim.t, dtype=np.float64)
    times = [rr.TimeColumn(SIM_TIME, duration=t)]
    _joint_series(rec, "sim/q", times, np.asarray(sim.q), "q")
    _joint_series(rec, "sim/q_ref", times, np.asarray(sim.q_ref), "q", reference=True)
    _joint_series(rec, "sim/dq", times, np.asarray(sim.dq), "dq")
    _joint_series(rec, "sim/dq_ref", times, np.asarray(sim.dq_ref), "dq", reference=True)
    _joint_series(rec, "sim/tau", times, np.asarray(sim.tau), "tau")
    _log_contact(rec, sim, times)
    for leaf, actual, ref, color in (("q", sim.q, sim.q_ref, _JOINT_COLORS[0]),
                                     ("dq", sim.dq, sim.dq_ref, _JOINT_COLORS[3])):
        path = f"sim/orbit/{leaf}"
        _style(rec, path, f"|{leaf} − {leaf}_gait(θ)|", color)
        _scalars(rec, path, times, np.linalg.norm(np.asarray(actual) - np.asarray(ref), axis=1))
    _style(rec, "sim/stance", "stance leg (0 = a, 1 = b)", _TRUNK_COLOR)
    _scalars(rec, "sim/stance", times, sim.stance)
    _style(rec, "sim/swing_height", "swing foot height", _LEG_COLORS[1])
    _scalars(rec, "sim/swing_height", times, sim.swing_height)
    _log_walker(rec, model, sim, t, robot_dt)
    _log_impacts(rec, sim)
    _log_steps(rec, sim)
    _log_summary(rec, sim)


def _log_contact(rec, sim, times) -> None:
    """Both feet's (Fx, Fz) and the friction ratio the cone sees (metrics' friction × μ)."""
    force = np.asarray(sim.foot_force, dtype=np.float64)  # (K, foot, (Fx, Fz))
    for foot, name in enumerate(("foot_a", "foot_b")):
        for axis, comp in enumerate(("fx", "fz")):
            path = f"sim/contact/{name}/{comp}"
            _style(rec, path, f"{name} {comp}", _LEG_COLORS[foot], 2.0 if axis else 1.5)
            _scalars(rec, path, times, force[:, foot, axis])
    each = metrics.friction_ratio(force)
    ratio = np.fmax(each[:, 0], each[:, 1])  # NaN in the air: a gap in the plot
    _style(rec, "sim/contact/friction_ratio", "max |Fx|/Fz of the loaded feet", _JOINT_COLORS[3])
    _scalars(rec, "sim/contact/friction_ratio", times, ratio)
    mu = (getattr(sim, "summary", None) or {}).get("mu")
    if _is_number(mu) and len(sim.t):
        _style(rec, "sim/contact/mu", "mu", _REF_COLOR, 1.0)
        ends = np.asarray([sim.t[0], sim.t[-1]], dtype=np.float64)
        _scalars(rec, "sim/contact/mu", [rr.TimeColumn(SIM_TIME, duration=ends)], [mu, mu])


def _log_walker(rec, model: md.Model, sim, t: np.ndarray, robot_dt) -> None:
    idx = _decimate(t, robot_dt)
    foot = np.asarray(sim.stance_foot, dtype=np.float64)
    pts = md.points(model, np.asarray(sim.q)[idx]) + foot[idx, None, :]  # (F, 6, 2): world x, z
    x = np.concatenate([pts[..., 0].ravel(), foot[:, 0]]) if len(t) else np.zeros(1)
    _world(rec, float(x.min()) - 1.0, float(x.max()) + 1.0)
    times = [rr.TimeColumn(SIM_TIME, duration=t[idx])]
    _stick_figure(rec, "sim/robot", times, pts, np.asarray(sim.stance)[idx])
    follow = np.zeros((len(idx), 3), dtype=np.float32)  # the walker view's moving origin
    follow[:, 0] = pts[:, md.POINTS.index("hip"), 0]
    rec.send_columns("sim/robot/follow", indexes=times,
                     columns=rr.Transform3D.columns(translation=follow))


def _log_impacts(rec, sim) -> None:
    impact_t = np.asarray(getattr(sim, "impact_t", ()), dtype=np.float64).reshape(-1)
    if not len(impact_t):
        return
    state = np.asarray(sim.impact_state, dtype=np.float64).reshape(len(impact_t), -1)
    text = [f"heel strike {k} at t = {ti:.4f} s: q = {np.array2string(s[:5], precision=3)}, "
            f"q̇ = {np.array2string(s[5:], precision=3)}"
            for k, (ti, s) in enumerate(zip(impact_t, state), start=1)]
    number = np.arange(1, len(text) + 1)  # heel strike k ends step k (metrics.py)
    rec.send_columns("sim/impacts", indexes=[rr.TimeColumn(SIM_TIME, duration=impact_t),
                                             rr.TimeColumn(STEP, sequence=number)],
                     columns=rr.TextLog.columns(text=text, level=["INFO"] * len(text)))


def _step_end_times(sim, steps: list[dict]) -> np.ndarray | None:
    """When each step ends: its "t_end" if every step has one, else the heel strikes if they
    pair up one to one, else unknown."""
    if steps and all(_is_number(s.get("t_end")) for s in steps):
        return np.array([float(s["t_end"]) for s in steps])
    impact_t = np.asarray(getattr(sim, "impact_t", ()), dtype=np.float64).reshape(-1)
    return impact_t if len(impact_t) == len(steps) else None


def _log_steps(rec, sim) -> None:
    steps = [s for s in (getattr(sim, "steps", None) or []) if isinstance(s, dict)]
    if not steps:
        return
    number = np.array([int(s["step"]) if _is_number(s.get("step")) else i
                       for i, s in enumerate(steps)])
    ends = _step_end_times(sim, steps)
    keys = dict.fromkeys(k for s in steps for k in s if k != "step" and not k.startswith("t_"))
    for n, key in enumerate(keys):
        rows = [i for i, s in enumerate(steps) if _is_number(s.get(key))]
        if not rows:
            continue
        indexes = [rr.TimeColumn(STEP, sequence=number[rows])]
        if ends is not None:
            indexes.append(rr.TimeColumn(SIM_TIME, duration=ends[rows]))
        path = f"sim/steps/{key}"
        color = _JOINT_COLORS[n % len(_JOINT_COLORS)]
        rec.log(path, rr.SeriesLines(names=key, colors=[color]),
                rr.SeriesPoints(names=key, colors=[color], marker_sizes=3.0), static=True)
        _scalars(rec, path, indexes, [float(steps[i][key]) for i in rows])


def _flat(tree: dict, prefix: str = ""):
    """(dotted key, leaf) pairs of a nested dict."""
    for key, value in tree.items():
        if isinstance(value, dict):
            yield from _flat(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _text(value) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{value:.4g}"
    return str(value).replace("|", "\\|").replace("\n", " ")


def _log_summary(rec, sim) -> None:
    summary = getattr(sim, "summary", None) or {}
    if not summary:
        return
    lines = ["| | |", "|---|---|"] + [f"| {k} | {_text(v)} |" for k, v in _flat(summary)]
    rec.log("sim/summary", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN),
            static=True)


# --- files ------------------------------------------------------------------------------------

def _force_range(sim) -> tuple[float, float]:
    """The contact-force axis [N]: the forces more than _IMPACT_VIEW after a stance change (the
    single support; the last sample of a stance is the heel strike's first physics step) with a
    margin; a default without a walk."""
    if sim is None or not len(sim.t):
        return (-100.0, 600.0)
    t, stance = np.asarray(sim.t), np.asarray(sim.stance)
    changes = np.concatenate([t[:1], t[1:][np.diff(stance) != 0]])
    since = t - changes[np.searchsorted(changes, t, side="right") - 1]
    strike = np.append(np.diff(stance) != 0, False)
    force = np.asarray(sim.foot_force)[(since > _IMPACT_VIEW) & ~strike]
    if not len(force):
        return (-100.0, 600.0)
    lo, hi = float(force.min()), float(force.max())
    pad = _FORCE_MARGIN * (hi - lo or 1.0)
    return (lo - pad, hi + pad)


def _x_range(model: md.Model, sim) -> tuple[float, float]:
    """World x extent of the walk [m] (hips), for the overview camera."""
    if sim is None or not len(sim.t):
        return (0.0, 0.5)
    hip = md.points(model, np.asarray(sim.q))[:, md.POINTS.index("hip"), 0]
    x = hip + np.asarray(sim.stance_foot)[:, 0]
    return (float(x.min()), float(x.max()))


def _log_schedule(rec, schedule: dict) -> None:
    """A speed schedule's steps (module docstring) on their own timeline."""
    steps = schedule["steps"]
    index = [rr.TimeColumn(SCHEDULE_STEP, sequence=[s["step"] for s in steps])]
    for leaf, key in (("scheduled", "scheduled"), ("gait", "gait_speed"), ("measured", "speed")):
        _scalars(rec, f"schedule/{leaf}", index, [s[key] for s in steps])


def write_rrd(path: str | Path, model: md.Model, gait, sim=None, app_id: str = "mjgait",
              robot_dt: float | None = ROBOT_DT, schedule: dict | None = None) -> None:
    """Blueprint, gait and (if given) simulation into one .rrd, written atomically (a temporary
    file in the same folder, then rename). No viewer, no network. Rerun's strict mode is on
    meanwhile, so malformed data raises instead of being dropped with a warning."""
    strict = rr.strict_mode()
    rr.set_strict_mode(True)
    try:
        _write_rrd(Path(path), model, gait, sim, app_id, robot_dt, schedule)
    finally:
        rr.set_strict_mode(strict)


def _write_rrd(path: Path, model: md.Model, gait, sim, app_id: str, robot_dt,
               schedule: dict | None) -> None:
    with runio.replacing(path) as tmp:
        _record(tmp, path.parent.name or path.stem, model, gait, sim, app_id, robot_dt, schedule)


def _record(tmp: Path, name: str, model: md.Model, gait, sim, app_id: str, robot_dt,
            schedule: dict | None = None) -> None:
    rec = rr.RecordingStream(app_id)
    try:
        rec.save(str(tmp))
        rec.send_blueprint(blueprint(with_sim=sim is not None, x_range=_x_range(model, sim),
                                     force_range=_force_range(sim)))
        rec.send_recording_name(name)
        log_gait(rec, model, gait)
        if sim is None:
            pts = md.points(model, gait.q)[..., 0]
            _world(rec, float(pts.min()) - 0.5, float(pts.max()) + 0.5)
        else:
            log_sim(rec, model, sim, robot_dt=robot_dt)
        if schedule is not None:
            _log_schedule(rec, schedule)
        rec.flush()
    finally:
        rec.disconnect()  # closes the file and writes its footer


def read_entities(path: str | Path) -> dict[str, int]:
    """{entity path: rows} of the recording in an .rrd. Rows count the temporal samples; an entity
    with static data only counts its static rows. Rerun's own /__properties is left out."""
    temporal: dict[str, int] = {}
    static: dict[str, int] = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        entity = chunk.entity_path.lstrip("/") or "/"
        if entity.startswith("__"):
            continue
        counts = static if chunk.is_static else temporal
        counts[entity] = counts.get(entity, 0) + chunk.num_rows
    return dict(sorted({**static, **temporal}.items()))


def read_rows(path: str | Path, entity: str, component: str) -> list:
    """The temporal rows of one component of `entity` (e.g. "Scalars:scalars",
    "Points3D:positions"), in the order they were logged: one list of values per row."""
    rows: list = []
    for chunk in rr.chunk.RrdReader(path).stream():
        if chunk.entity_path.lstrip("/") != entity.lstrip("/") or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if component in batch.schema.names:
            rows += batch.column(component).to_pylist()
    return rows


def main(argv: list[str] | None = None) -> int:
    """`python -m mjgait.rrlog FILE…`: each file's entity paths and row counts."""
    files = sys.argv[1:] if argv is None else argv
    if not files:
        print("usage: python -m mjgait.rrlog FILE.rrd…", file=sys.stderr)
        return 2
    for name in files:
        entities = read_entities(name)
        print(f"{name}: {len(entities)} entities")
        width = max((len(k) for k in entities), default=0)
        for entity, rows in entities.items():
            print(f"  {entity:<{width}}  {rows}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
