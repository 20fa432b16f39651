"""Why a lateral push fails on a humanoid: one pushed walk with per-tick diagnostics and a figure.

    python benchmarks/humanoid_push_analysis.py OUT_DIR --robot g1 --force 0 70 --push-time 0 [--steps 4]

Runs ``walk_humanoid`` (the whole-body torque QP) with the push at the 2nd step and records, besides
the walk's own log, what the body does each tick: the QP's status, the joints at their torque limit,
the number of sole contact points touching per foot, the stance soles' tilt, the measured CoP
relative to the stance sole's edges, the swing foot's height and its lateral distance to the stance
foot, the hip roll angles against their limits (G1 or Talos). Writes ``diagnostics.npz``, ``summary.json`` and
``analysis.png`` into OUT_DIR. The recording wraps the QP and the foot force read-out (nothing of
the walk changes).
"""
from __future__ import annotations

import argparse
import json
import os
import sys

import numpy as np


#: per robot: the (left, right) hip roll joints and knee links
LEG_NAMES = {"g1": (("left_hip_roll_joint", "right_hip_roll_joint"), ("left_knee_link", "right_knee_link")),
             "talos": (("leg_left_2_joint", "leg_right_2_joint"), ("leg_left_4_link", "leg_right_4_link"))}


def run(out_dir: str, robot: str, force, push_time: float, steps: int, duration: float = 0.05,
        gains=None, qp_settings=None, overrides=None):
    import mujoco
    import pinocchio as pin

    from dcmpc.fullbody import humanoid_walk as hw

    rec = {"ok": [], "sat": [], "stance": [], "q": [], "contacts": [], "tau": []}
    state = {"h": None}

    class RecordingQp(hw.TorqueQp):
        def __init__(self, h, s=None):
            super().__init__(h, s)
            state["h"] = h

        def solve(self, q, v, stance, t):
            tau, vdot, f, ok = super().solve(q, v, stance, t)
            h = self.h
            rec["ok"].append(ok)
            rec["sat"].append(np.abs(tau) >= 0.999 * h.tau_max)
            rec["stance"].append(tuple(stance))
            rec["q"].append(q.copy())
            rec["tau"].append(tau.copy())
            return tau, vdot, f, ok

    orig_ff = hw.foot_forces

    def counting_foot_forces(h, out):
        r = orig_ff(h, out)
        m, d = h.model, h.data
        n = [0, 0]
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2]
            body = b2 if b1 == 0 else (b1 if b2 == 0 else -1)
            if body in h.foot_bodies:
                n[h.foot_bodies.index(body)] += 1
        rec["contacts"].append(n)
        return r

    hw.TorqueQp, hw.foot_forces = RecordingQp, counting_foot_forces
    try:
        ov = {"controller.type": "nmpc", "gait.number_of_steps": steps, "push.force": list(force),
              "push.step": 2, "push.time": push_time, "push.duration": duration}
        ov.update(overrides or {})
        res = hw.walk_humanoid(robot, None, ov, gains=gains, qp_settings=qp_settings)
    finally:
        hw.TorqueQp, hw.foot_forces = RecordingQp.__mro__[1], orig_ff
    h = state["h"]
    rows = len(res.log)
    # the walk's ticks are the last `rows` QP calls (the settling comes first); foot_forces is called
    # once before the walk and once per tick after the QP
    ok = np.array(rec["ok"][-rows:])
    sat = np.array(rec["sat"][-rows:])
    stance = np.array(rec["stance"][-rows:])
    qs = np.array(rec["q"][-rows:])
    contacts = np.array(rec["contacts"][-rows:])
    pm, pd = h.pin_model, h.pin_data
    ch = {n: i for i, n in enumerate(res.channels)}
    L = res.log
    tilt = np.zeros((rows, 2))       # roll of each sole [rad]
    cop_rel = np.full((rows, 2), np.nan)   # measured CoP in the stance foot frame (y: lateral) [m]
    lat_gap = np.full(rows, np.nan)  # lateral distance of the swing ankle from the stance ankle, swing side + [m]
    knee_gap = np.full(rows, np.nan)  # lateral distance between the knees (left - right) [m]
    hip_roll = np.zeros((rows, 2))
    names = h.pin_joint_names
    hip_joints, knee_links = LEG_NAMES[robot]
    jr = [names.index(n) for n in hip_joints]
    knees = [pm.getFrameId(n) for n in knee_links]
    for k in range(rows):
        q = qs[k]
        pin.framesForwardKinematics(pm, pd, q)
        R = [pd.oMf[f].rotation for f in h.foot_frames]
        o = [pd.oMf[f].translation for f in h.foot_frames]
        for s in (0, 1):
            tilt[k, s] = np.arctan2(R[s][2, 1], R[s][2, 2])
        hip_roll[k] = q[7 + jr[0]], q[7 + jr[1]]
        knee_gap[k] = pd.oMf[knees[0]].translation[1] - pd.oMf[knees[1]].translation[1]
        sup = int(L[k, ch["support"]])
        if sup in (1, 2):
            st = 0 if sup == 1 else 1
            zm = np.array((L[k, ch["measured_zmp_x"]], L[k, ch["measured_zmp_y"]], 0.0))
            if np.all(np.isfinite(zm)):
                rel = R[st].T @ (zm - o[st])
                cop_rel[k] = rel[:2]
            sw = 1 - st
            gap = o[sw][1] - o[st][1]
            lat_gap[k] = gap if sw == 0 else -gap
    os.makedirs(out_dir, exist_ok=True)
    sat_names = [names[i] for i in np.nonzero(sat.any(axis=0))[0]]
    summ = dict(res.summary())
    summ.update({"force": list(force), "push_time": push_time, "steps": steps,
                 "qp_failed_ticks": int((~ok).sum()),
                 "joints_at_torque_limit": {names[i]: int(sat[:, i].sum()) for i in np.nonzero(sat.any(axis=0))[0]},
                 "min_lateral_ankle_gap_m": float(np.nanmin(lat_gap)),
                 "hip_roll_range_rad": [float(hip_roll.min()), float(hip_roll.max())],
                 "hip_roll_limits_rad": {n: [float(h.q_lower[i]), float(h.q_upper[i])] for n, i in
                                         zip(("left", "right"), jr)},
                 "max_sole_tilt_rad": float(np.abs(tilt).max())})
    with open(os.path.join(out_dir, "summary.json"), "w") as f:
        json.dump(summ, f, indent=1, default=float)
    np.savez(os.path.join(out_dir, "diagnostics.npz"), log=L, channels=np.array(res.channels), ok=ok, sat=sat,
             sat_names=np.array(names), stance=stance, contacts=contacts, tilt=tilt, cop_rel=cop_rel,
             lat_gap=lat_gap, knee_gap=knee_gap, hip_roll=hip_roll, q=qs)
    figure(out_dir, res, locals())
    return summ


def figure(out_dir, res, v):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    L, ch = res.log, {n: i for i, n in enumerate(res.channels)}
    t = L[:, ch["t"]]
    fig, ax = plt.subplots(6, 1, figsize=(9, 13), sharex=True)
    push = np.hypot(L[:, ch["push_force_x"]], L[:, ch["push_force_y"]]) > 0
    for a in ax:
        if push.any():
            a.axvspan(t[push][0], t[push][-1], color="orange", alpha=0.3)
        for s in np.nonzero(np.diff(L[:, ch["support"]]))[0]:
            a.axvline(t[s + 1], color="0.8", lw=0.7)
    ax[0].plot(t, L[:, ch["dcm_error_y"]], label="DCM error y")
    ax[0].plot(t, L[:, ch["step_position_change_y"]], label="δu_y")
    ax[0].plot(t, L[:, ch["step_time_change"]], label="δT [s]")
    ax[0].legend(fontsize=7); ax[0].set_ylabel("NMPC [m, s]")
    ax[1].plot(t, L[:, ch["zmp_y"]], label="ZMP cmd y")
    ax[1].plot(t, L[:, ch["cmp_y"]], label="CMP cmd y")
    ax[1].plot(t, L[:, ch["measured_zmp_y"]], label="CoP measured y")
    ax[1].plot(t, L[:, ch["com_y"]], "k", lw=0.8, label="COM y")
    ax[1].plot(t, L[:, ch["left_sole_y"]], ":", label="left sole y")
    ax[1].plot(t, L[:, ch["right_sole_y"]], ":", label="right sole y")
    ax[1].legend(fontsize=7, ncol=3); ax[1].set_ylabel("y [m]")
    ax[2].plot(t, v["cop_rel"][:, 1], label="CoP y in the stance sole frame")
    half = {"g1": 0.025, "talos": 0.062}.get(v["robot"])
    if half:
        ax[2].axhline(half, color="r", lw=0.7); ax[2].axhline(-half, color="r", lw=0.7)
    ax[2].plot(t, v["tilt"][:, 0], label="left sole roll [rad]")
    ax[2].plot(t, v["tilt"][:, 1], label="right sole roll [rad]")
    ax[2].legend(fontsize=7); ax[2].set_ylabel("[m], [rad]")
    ax[3].plot(t, L[:, ch["left_sole_z"]], label="left sole z")
    ax[3].plot(t, L[:, ch["right_sole_z"]], label="right sole z")
    ax[3].plot(t, v["lat_gap"] / 5, label="lateral ankle gap / 5")
    ax[3].plot(t, v["knee_gap"] / 5, label="knee gap / 5")
    ax[3].legend(fontsize=7); ax[3].set_ylabel("[m]")
    ax[4].plot(t, L[:, ch["foot_force_left"]], label="F left")
    ax[4].plot(t, L[:, ch["foot_force_right"]], label="F right")
    ax[4].legend(fontsize=7); ax[4].set_ylabel("N")
    ax[5].plot(t, v["sat"].sum(axis=1), label="joints at torque limit")
    ax[5].plot(t, (~v["ok"]).astype(float), label="QP failed")
    ax[5].plot(t, v["contacts"][:, 0] + 0.05, label="left contacts")
    ax[5].plot(t, v["contacts"][:, 1] - 0.05, label="right contacts")
    ax[5].legend(fontsize=7); ax[5].set_xlabel("t [s]")
    s = res.summary()
    fig.suptitle(f"{v['robot']} push {v['force']} N at step 2 + {v['push_time']} s: "
                 f"{'recovered' if s['recovered'] else 'fell ' + str(s.get('fall_time'))}", fontsize=10)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "analysis.png"), dpi=90)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("out")
    p.add_argument("--robot", default="g1")
    p.add_argument("--force", nargs=2, type=float, default=(0.0, 70.0))
    p.add_argument("--push-time", type=float, default=0.0)
    p.add_argument("--steps", type=int, default=4)
    p.add_argument("--gain", action="append", default=[], metavar="NAME=VALUE", help="a WalkGains field")
    p.add_argument("--qp", action="append", default=[], metavar="NAME=VALUE", help="a TorqueQpSettings field")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="a scenario override (JSON value)")
    a = p.parse_args(argv)
    from dcmpc.fullbody.humanoid_walk import WalkGains
    from dcmpc.fullbody.torque_qp import TorqueQpSettings
    gains = WalkGains(**{k: float(v) for k, v in (g.split("=", 1) for g in a.gain)})
    qps = TorqueQpSettings(**{k: float(v) for k, v in (g.split("=", 1) for g in a.qp)})
    ov = {k: json.loads(v) for k, v in (g.split("=", 1) for g in a.set)}
    s = run(a.out, a.robot, a.force, a.push_time, a.steps, gains=gains, qp_settings=qps, overrides=ov)
    json.dump({k: s[k] for k in ("recovered", "fall_time", "fall_reason", "qp_failed_ticks",
                                 "joints_at_torque_limit", "min_lateral_ankle_gap_m", "hip_roll_range_rad",
                                 "max_sole_tilt_rad") if k in s}, sys.stdout, indent=1, default=float)
    print()


if __name__ == "__main__":
    main()


def compare(out_png: str, runs, labels):
    """One figure of the channels that tell the +y failure apart, for runs (OUT_DIRs of ``run``) side by side."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pinocchio as pin

    from dcmpc.fullbody.humanoid_model import Humanoid

    h = Humanoid("g1")
    pm, pd = h.pin_model, h.pin_data
    wr = h.pin_joint_names.index("waist_roll_joint")
    fig, ax = plt.subplots(3, len(runs), figsize=(5 * len(runs), 7.5), sharex=True, squeeze=False)
    for col, (run_dir, label) in enumerate(zip(runs, labels)):
        d = np.load(os.path.join(run_dir, "diagnostics.npz"))
        L, ch = d["log"], {n: i for i, n in enumerate(d["channels"])}
        t = L[:, ch["t"]]
        roll = np.zeros((len(t), 2))
        for k, q in enumerate(d["q"]):
            pin.framesForwardKinematics(pm, pd, q)
            for j, f in enumerate((h.root_frame, h.torso_frame)):
                R = pd.oMf[f].rotation
                roll[k, j] = np.arctan2(R[2, 1], R[2, 2])
        push = np.hypot(L[:, ch["push_force_x"]], L[:, ch["push_force_y"]]) > 0
        for a in ax[:, col]:
            a.axvspan(t[push][0], t[push][-1], color="orange", alpha=0.3)
            for s in np.nonzero(np.diff(L[:, ch["support"]]))[0]:
                a.axvline(t[s + 1], color="0.8", lw=0.7)
        a = ax[0, col]
        a.plot(t, L[:, ch["dcm_error_y"]], label="DCM error y [m]")
        a.plot(t, L[:, ch["step_position_change_y"]], label="δu_y [m]")
        a.plot(t, L[:, ch["step_time_change"]], label="δT [s]")
        a.set_title(label, fontsize=9)
        a = ax[1, col]
        a.plot(t, roll[:, 0], label="pelvis roll")
        a.plot(t, roll[:, 1], label="torso roll")
        a.plot(t, d["q"][:, 7 + wr], label="waist roll joint")
        a.axhline(h.q_upper[wr], color="r", lw=0.7, ls="--")
        a.axhline(h.q_lower[wr], color="r", lw=0.7, ls="--", label="waist roll stop")
        a.set_ylim(-0.8, 0.8)
        a = ax[2, col]
        sup = L[:, ch["support"]].astype(int)
        stance_pts = np.where(sup == 1, d["contacts"][:, 0], np.where(sup == 2, d["contacts"][:, 1], np.nan))
        a.plot(t, stance_pts, label="stance sole points in contact (of 4)")
        a.plot(t, d["sat"].sum(axis=1), lw=0.6, label="joints at the torque limit")
        a.set_xlabel("t [s]")
        a.set_xlim(1.5, t[-1])
        if col == 0:
            for a, yl in zip(ax[:, 0], ("NMPC", "[rad]", "count")):
                a.set_ylabel(yl)
                a.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(out_png, dpi=80)
    plt.close(fig)
