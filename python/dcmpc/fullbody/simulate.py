"""One closed-loop walk of the full-body robot: ``simulate_fullbody(scenario) -> Result``.

Per 1 ms tick: measure COM/DCM in MuJoCo -> ``_core.Walker.tick`` (pattern, controller, delta u,
delta T, hip acceleration, swing feet) -> whole-body layer (wholebody.py) -> joint servos ->
``mj_step``. The push of the scenario is applied at the pelvis as an external force while it
lasts (same start/duration semantics as the LIPFM walk, via ``_core.Disturbance``).
Fall: pelvis below ``fall_pelvis_height`` or a body other than a foot touching the ground.

| setting             | unit | default | range      | meaning                                   |
|---------------------|------|---------|------------|-------------------------------------------|
| fall_pelvis_height  | m    | 0.5     | (0, 1)     | fall when the pelvis is lower             |
| debris_count        | -    | 0       | [0, 200]   | random blocks on the floor (0: flat floor) |
| debris_seed         | -    | 0       | int        | seed of the block layout                   |
| debris_height       | m    | 0.01    | [0, 0.05]  | block height                               |
| debris_size         | m    | 0.04    | [0.005, 0.2] | block side length                        |
| wholebody           | -    | see wholebody.py | - | whole-body layer settings           |
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Optional

import mujoco
import numpy as np

from .. import _core
from ..errors import ScenarioError
from ..result import Result
from ..simulation import resolve
from .debris import block_layout
from .model import DEFAULT_MODEL, Biped
from .stance import initial_stance, make_walker, mean_heading
from .walk_log import COPY_CHANNELS, TouchdownTracker, lipfm_channels, walk_summary
from .wholebody import WholeBody, WholeBodySettings

SETTLE_TIME = 0.5  # [s] standing on the initial pose before the walk starts (not logged)
SETTLE_DROP = 0.002  # [m]
EXTRA_CHANNELS = ["com_z", "pelvis_z", "measured_zmp_x", "measured_zmp_y", "foot_force_left", "foot_force_right",
                  "com_des_x", "com_des_y", "left_sole_x", "left_sole_y", "left_sole_z",
                  "right_sole_x", "right_sole_y", "right_sole_z", "pelvis_roll", "pelvis_pitch",
                  "left_sole_yaw", "right_sole_yaw", "pelvis_yaw", "left_foot_yaw", "right_foot_yaw", "frame_yaw"]


@dataclass
class FullBodySettings:
    fall_pelvis_height: float = 0.5
    debris_count: int = 0
    debris_seed: int = 0
    debris_height: float = 0.01
    debris_size: float = 0.04
    wholebody: WholeBodySettings = field(default_factory=WholeBodySettings)

    def validate(self) -> None:
        checks = [("fullbody.fall_pelvis_height", 0.0 < self.fall_pelvis_height < 1.0, "(0, 1) m"),
                  ("fullbody.debris_count", isinstance(self.debris_count, int) and 0 <= self.debris_count <= 200,
                   "an integer in [0, 200]"),
                  ("fullbody.debris_height", 0.0 <= self.debris_height <= 0.05, "[0, 0.05] m"),
                  ("fullbody.debris_size", 0.005 <= self.debris_size <= 0.2, "[0.005, 0.2] m")]
        for key, ok, rng in checks:
            if not ok:
                raise ScenarioError(key, f"must be {rng}")
        self.wholebody.validate()


def model_xml(settings: FullBodySettings, x_range=(0.15, 1.0), y_range=(-0.25, 0.25)) -> Optional[str]:
    """The robot's MJCF with ``debris_count`` seeded random blocks added to the world (None: plain model)."""
    if settings.debris_count == 0:
        return None
    with open(DEFAULT_MODEL, encoding="utf-8") as f:
        xml = f.read()
    half, hz = 0.5 * settings.debris_size, 0.5 * settings.debris_height
    blocks = []
    for i, (x, y, yaw) in enumerate(block_layout(settings.debris_count, settings.debris_seed, x_range, y_range)):
        blocks.append(f'<geom name="debris{i}" type="box" size="{half:.4f} {half:.4f} {hz:.4f}" '
                      f'pos="{x:.4f} {y:.4f} {hz:.4f}" euler="0 0 {yaw:.4f}" rgba="0.55 0.35 0.2 1"/>')
    return xml.replace('<geom name="floor"', "\n    ".join(blocks) + '\n    <geom name="floor"', 1)


def simulate_fullbody(scenario=None, overrides: Optional[Mapping[str, Any]] = None,
                      settings: Optional[FullBodySettings] = None,
                      frame_callback: Optional[Callable[[Biped, float, np.ndarray], None]] = None, frame_every: int = 33,
                      robot: Optional[str] = None) -> Result:
    """Run one full-body walk. ``scenario``/``overrides`` as for :func:`dcmpc.simulate`.

    ``robot``: the body ("gazelle-like", "g1", "talos"); default the scenario's ``[fullbody] robot``.
    A humanoid walks through :func:`dcmpc.fullbody.humanoid_walk.walk_humanoid` (the debris settings
    and the frame callback passed on; its blocks lie on its own path, :mod:`dcmpc.fullbody.debris`).

    ``frame_callback(biped, t, push)`` is called every ``frame_every`` ticks (video rendering).
    Returns a :class:`~dcmpc.result.Result` whose log has the LIPFM channels (com/dcm measured in
    MuJoCo, torso from the waist joints) plus EXTRA_CHANNELS; summary has ``fall_reason``.
    """
    settings = settings or FullBodySettings()
    settings.validate()
    sc = resolve(scenario, overrides)
    robot = robot or sc.fullbody_robot
    if robot != "gazelle-like":  # the humanoid's blocks lie on its own path (debris.py)
        from .debris import Debris
        from .humanoid_walk import walk_humanoid

        debris = Debris(settings.debris_count, settings.debris_seed, settings.debris_height, settings.debris_size)
        return walk_humanoid(robot, sc, debris=debris, frame_callback=frame_callback, frame_every=frame_every)
    core = sc.core_parameters()
    controller = sc.build_controller(core)
    walker = make_walker(core, controller)  # the straight walk of [gait] or the footstep plan (turning)
    try:
        dist = _core.Disturbance(core.pushes, core.settings.tick)
    except ValueError as exc:
        raise ScenarioError.from_message(str(exc)) from exc
    tick = core.settings.tick
    biped = Biped(xml=model_xml(settings))
    m, d = biped.model, biped.data
    if abs(m.opt.timestep - tick) > 1e-12:
        m.opt.timestep = tick
    omega = core.robot.omega()
    wb = WholeBody(biped, omega, tick, settings.wholebody)

    names = list(_core.Walker.target_names)
    ix = {n: i for i, n in enumerate(names)}
    out = np.zeros(len(names))
    channels = lipfm_channels() + EXTRA_CHANNELS
    ch = {n: i for i, n in enumerate(channels)}
    log = np.zeros((walker.max_ticks, len(channels)))

    # initial pose: feet on the plan's initial footholds and headings, COM above the origin at com_height
    l0, lyaw0, r0, ryaw0, origin = initial_stance(core)
    feet0 = (np.r_[l0, 0.0], np.r_[r0, 0.0])
    z_com = settings.wholebody.com_height if settings.wholebody.com_height is not None else core.robot.com_height
    if not 0.6 <= z_com <= 0.8:
        raise ScenarioError("robot.com_height", f"the full-body robot reaches COM heights in [0.6, 0.8] m, got {z_com}")
    pelvis = np.array([origin[0], origin[1], z_com + 0.06])
    for _ in range(20):
        wb.pose(pelvis, feet0[0], feet0[1], np.zeros(2), lyaw0, ryaw0)
        mujoco.mj_forward(m, d)
        err = np.array([origin[0], origin[1], z_com]) - biped.com()
        pelvis += err
        if np.max(np.abs(err)) < 1e-7:
            break
    d.ctrl[biped.leg_ctrl["l"]] = d.qpos[biped.leg_qpos["l"]]
    d.ctrl[biped.leg_ctrl["r"]] = d.qpos[biped.leg_qpos["r"]]
    d.ctrl[biped.waist_ctrl] = 0.0
    d.qpos[2] += SETTLE_DROP  # start just above the floor, let the servos settle on it
    for _ in range(int(round(SETTLE_TIME / m.opt.timestep))):
        mujoco.mj_step(m, d)
    wb.start(biped.com().copy(), float(pelvis[2]), mean_heading(lyaw0, ryaw0))
    wb.set_foot_yaw(lyaw0, ryaw0)

    forces = np.zeros((2, 3))
    dcm = np.zeros(2)
    left, right = np.zeros(3), np.zeros(3)
    fell, fall_time, fall_reason = False, None, None
    max_err, zmp_out, cmp_out, first_cmp_out = 0.0, 0, 0, None
    rows = 0
    touchdowns = TouchdownTracker()
    feet_ids = (biped.feet["l"], biped.feet["r"])
    start = time.perf_counter()
    for k in range(walker.max_ticks):
        com = biped.com().copy()
        vel = biped.com_velocity().copy()
        dcm[:] = com[:2] + vel[:2] / omega
        # The push is looked up with this tick's phase/time_in_phase (known after the walker's
        # phase-end step inside tick(), as in the LIPFM walk) and acts during the following
        # physics step, so the measured DCM sees it one tick (1 ms) later than the LIPFM's does.
        theta, rate = wb.theta.copy(), wb.theta_rate.copy()
        walker.hold_standing(dist.acting())  # a push still acting keeps the final double support going
        if not walker.tick(dcm, theta, rate, out):
            break
        t, phase, tis = out[ix["t"]], int(out[ix["phase"]]), out[ix["time_in_phase"]]
        push = dist.force(t, walker.push_phase(phase), tis)  # the step numbering of pushes
        d.xfrc_applied[biped.pelvis, :2] = push
        left[:] = (out[ix["left_foot_x"]], out[ix["left_foot_y"]], out[ix["left_foot_z"]])
        right[:] = (out[ix["right_foot_x"]], out[ix["right_foot_y"]], out[ix["right_foot_z"]])
        cmp = np.array((out[ix["cmp_x"]], out[ix["cmp_y"]]))
        wb.swing(int(out[ix["support"]]), tis, out[ix["step_duration"]],
                 out[[ix["swing_target_x"], ix["swing_target_y"]]], left, right)
        wb.touchdown(int(out[ix["support"]]), forces, left, right)  # forces: the last tick's
        hip = np.array((out[ix["hip_accel_roll"]], out[ix["hip_accel_pitch"]]))
        foot_yaws = (out[ix["left_foot_yaw"]], out[ix["right_foot_yaw"]])
        wb.set_foot_yaw(*foot_yaws)
        touchdowns.update(int(out[ix["support"]]), out[[ix["swing_target_x"], ix["swing_target_y"]]], foot_yaws,
                          (d.xpos[feet_ids[0]], d.xpos[feet_ids[1]]),
                          (_yaw_of(d.xmat[feet_ids[0]]), _yaw_of(d.xmat[feet_ids[1]])))
        biped.foot_forces(forces)
        zmp_cmd = out[[ix["zmp_x"], ix["zmp_y"]]]
        wb.stabilise(zmp_cmd, forces)
        wb.ankle_control(int(out[ix["support"]]), zmp_cmd, forces)
        wb.control(com, vel, d.xpos[biped.pelvis], d.xmat[biped.pelvis], cmp, hip, left, right, d.ctrl)

        # log (at t, before the physics step)
        fz = forces[:, 0].sum()
        zmp_meas = (forces[:, 1].sum() / fz, forces[:, 2].sum() / fz) if fz > 1.0 else (np.nan, np.nan)
        r = log[rows]
        _fill_row(r, ch, ix, out, push, com, vel, theta, rate, zmp_meas, forces, wb, biped, d)
        step = walker.push_phase(phase)  # the step numbering (an intermediate double support: the next step's)
        r[ch["step"]] = (step if step >= 0 else walker.push_phase(phase + 1)) - 1
        rows += 1
        err = float(np.hypot(out[ix["dcm_error_x"]], out[ix["dcm_error_y"]]))
        max_err = max(max_err, err)
        zmp_out += int(out[ix["zmp_outside_support"]])
        if out[ix["cmp_outside_support"]]:
            cmp_out += 1
            first_cmp_out = t if first_cmp_out is None else first_cmp_out

        mujoco.mj_step(m, d)
        if frame_callback is not None and k % frame_every == 0:
            frame_callback(biped, t, push)
        reason = None
        if d.xpos[biped.pelvis][2] < settings.fall_pelvis_height:
            reason = "pelvis below %.2f m" % settings.fall_pelvis_height
        else:
            body = biped.non_foot_ground_contact()
            if body is not None:
                reason = f"{body} touched the ground"
        if reason is not None or not np.all(np.isfinite(d.qpos)):
            fell, fall_time, fall_reason = True, float(t + tick), reason or "non-finite state"
            break
    wall = time.perf_counter() - start
    summary = walk_summary(walker, dist, log, rows, fell=fell, fall_time=fall_time, fall_reason=fall_reason,
                           max_dcm_error=max_err, zmp_outside_ticks=zmp_out, cmp_outside_ticks=cmp_out,
                           first_cmp_outside_time=first_cmp_out, plant="mujoco full body", model="gazelle_like.xml",
                           debris_count=settings.debris_count, debris_seed=settings.debris_seed,
                           **touchdowns.summary())
    return Result(sc, controller.name, log[:rows].copy(), channels, walker.footholds(), walker.nominal_footholds(),
                  walker.nominal_phase_start_times(), summary, wall)


def _yaw_of(R) -> float:
    """Heading of a body from its row-major rotation matrix (Z-Y-X yaw)."""
    return float(np.arctan2(R[3], R[0]))


def _fill_row(r, ch, ix, out, push, com, vel, theta, rate, zmp_meas, forces, wb, biped, d):
    for n in COPY_CHANNELS:
        r[ch[n]] = out[ix[n]]
    r[ch["push_force_x"]], r[ch["push_force_y"]] = push[0], push[1]
    r[ch["com_x"]], r[ch["com_y"]] = com[0], com[1]
    r[ch["com_velocity_x"]], r[ch["com_velocity_y"]] = vel[0], vel[1]
    r[ch["zmp_ref_x"]], r[ch["zmp_ref_y"]] = out[ix["support_foothold_x"]], out[ix["support_foothold_y"]]
    r[ch["torso_roll"]], r[ch["torso_pitch"]] = d.qpos[biped.waist_qpos[0]], d.qpos[biped.waist_qpos[1]]
    r[ch["torso_rate_roll"]], r[ch["torso_rate_pitch"]] = d.qvel[biped.waist_dof[0]], d.qvel[biped.waist_dof[1]]
    r[ch["com_z"]] = com[2]
    r[ch["pelvis_z"]] = d.xpos[biped.pelvis][2]
    r[ch["measured_zmp_x"]], r[ch["measured_zmp_y"]] = zmp_meas
    r[ch["foot_force_left"]], r[ch["foot_force_right"]] = forces[0, 0], forces[1, 0]
    r[ch["com_des_x"]], r[ch["com_des_y"]] = wb.c_d
    R = d.xmat[biped.pelvis]  # row-major 3x3: roll = atan2(R21, R22), pitch = -asin(R20)
    r[ch["pelvis_roll"]] = np.arctan2(R[7], R[8])
    r[ch["pelvis_pitch"]] = -np.arcsin(max(-1.0, min(1.0, R[6])))
    for s, name in (("l", "left"), ("r", "right")):
        p = d.xpos[biped.feet[s]]
        r[ch[f"{name}_sole_x"]], r[ch[f"{name}_sole_y"]] = p[0], p[1]
        r[ch[f"{name}_sole_z"]] = p[2] - biped.ankle_height
        r[ch[f"{name}_sole_yaw"]] = _yaw_of(d.xmat[biped.feet[s]])
        r[ch[f"{name}_foot_yaw"]] = out[ix[f"{name}_foot_yaw"]]
    r[ch["pelvis_yaw"]] = _yaw_of(R)
    r[ch["frame_yaw"]] = out[ix["frame_yaw"]]
