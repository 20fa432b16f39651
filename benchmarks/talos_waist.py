"""Where Talos' pelvis and waist go in a walk: one walk per variant, the pelvis pitch, the waist pitch
joint against its stops, and the walk's tracking numbers.

    python benchmarks/talos_waist.py OUT.json [--variant NAME JSON] ... [--scenario FILE.toml]
        [--force FX FY --push-time T]

Each ``--variant NAME JSON`` runs one ``walk_humanoid("talos", ...)``; JSON holds ``gains``
(:class:`dcmpc.fullbody.humanoid_walk.WalkGains` fields), ``qp``
(:class:`dcmpc.fullbody.torque_qp.TorqueQpSettings` fields; ``joint_limit_horizon`` defaults to
Talos' own, ``humanoid_walk.JOINT_LIMIT_HORIZON``) and ``overrides`` (scenario keys). Without a
variant: the default walk (``{}``). Unpushed unless ``--force`` is given (0.05 s at the 2nd step,
``--push-time`` s into it). The default scenario is the nominal 8-step straight walk, NMPC.

Per walk (one JSON line on stdout, all of them in OUT.json): finished / fell (time, reason), foothold
error at touchdown (RMS), single-support ZMP error (RMS), max DCM error, QP failures and fallback
ticks, the root link's (pelvis) pitch and roll range, the torso link's pitch range, the waist pitch
joint's range and the share of ticks within 0.02 rad of its lower (back) stop. Pitch angles are
atan2(R_xz, R_zz) of the link's rotation (positive: leaning forward). The state is read after every
physics step through ``walk_humanoid``'s frame callback (nothing of the walk changes).
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

NEAR_STOP = 0.02  # [rad] "on the stop": within this of the joint's range end


def run(variant: dict, scenario=None, force=(0.0, 0.0), push_time: float = 0.0) -> dict:
    from dcmpc.fullbody.humanoid_walk import JOINT_LIMIT_HORIZON, WalkGains, walk_humanoid
    from dcmpc.fullbody.torque_qp import TorqueQpSettings

    rec = []
    state = {}

    def record(h, t, push):
        d, m = h.data, h.model
        if not state:
            jid = m.joint(h.spec.waist_pitch).id
            state.update(root=m.body(h.spec.root).id, torso=m.body(h.spec.torso).id,
                         adr=int(m.jnt_qposadr[jid]), range=tuple(m.jnt_range[jid]))
        R = d.xmat[state["root"]].reshape(3, 3)
        Rt = d.xmat[state["torso"]].reshape(3, 3)
        rec.append((t, np.arctan2(R[0, 2], R[2, 2]), np.arctan2(-R[1, 2], R[2, 2]), np.arctan2(Rt[0, 2], Rt[2, 2]),
                    d.qpos[state["adr"]]))

    ov = {"controller.type": "nmpc", "push.force": [float(force[0]), float(force[1])]}
    if force[0] or force[1]:
        ov.update({"push.step": 2, "push.time": push_time, "push.duration": 0.05})
    ov.update(variant.get("overrides", {}))
    qp = TorqueQpSettings(**{"joint_limit_horizon": JOINT_LIMIT_HORIZON["talos"], **variant.get("qp", {})})
    r = walk_humanoid("talos", scenario, ov, gains=WalkGains(**variant.get("gains", {})), qp_settings=qp,
                      frame_callback=record, frame_every=1)
    s = r.summary()
    a = np.array(rec)
    lo = state["range"][0]

    def span(col):
        return [round(float(a[:, col].min()), 3), round(float(a[:, col].max()), 3)]

    def mm(key):
        return None if s.get(key) is None else round(1e3 * s[key], 1)

    return {"finished": s["finished"], "fell": s["fell"], "fall_time_s": s.get("fall_time_s"),
            "fall_reason": s.get("fall_reason"), "recovered": s.get("recovered"),
            "foothold_error_rms_mm": mm("foothold_error_rms_m"),
            "zmp_error_single_support_rms_mm": mm("zmp_error_single_support_rms_m"),
            "max_dcm_error_mm": mm("max_dcm_error_m"), "qp_failures": s.get("qp_failures"),
            "qp_soft_ticks": s.get("qp_soft_ticks"), "pelvis_pitch_rad": span(1), "pelvis_roll_rad": span(2),
            "torso_pitch_rad": span(3), "waist_pitch_rad": span(4),
            "waist_pitch_range_rad": [round(float(x), 4) for x in state["range"]],
            "waist_on_back_stop_share": round(float(np.mean(a[:, 4] < lo + NEAR_STOP)), 3)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", help="JSON file written with every walk's numbers")
    p.add_argument("--variant", nargs=2, action="append", metavar=("NAME", "JSON"),
                   help='e.g. pelvis \'{"gains": {"kp_pelvis": 100}}\' (repeatable; default: the default walk)')
    p.add_argument("--scenario", default=None, help="scenario TOML (default: the nominal 8-step walk)")
    p.add_argument("--force", nargs=2, type=float, default=(0.0, 0.0), metavar=("FX", "FY"),
                   help="push [N] at the 2nd step, 0.05 s (default: none)")
    p.add_argument("--push-time", type=float, default=0.0, help="push start [s] into the 2nd step")
    args = p.parse_args(argv)
    results = {}
    for name, text in args.variant or [("default", "{}")]:
        results[name] = run(json.loads(text), args.scenario, args.force, args.push_time)
        print(json.dumps({"variant": name, **results[name]}), flush=True)
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump({"scenario": args.scenario, "force_N": list(args.force), "push_time_s": args.push_time,
                   "walks": results}, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
