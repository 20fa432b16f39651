"""The ``baseline`` controller (Jeong 2019, reconstructed; docs/baseline.md): registry keys and
presets, sequential activation, the step relation, the stage-2 QP against an independent CasADi
solve, and the CLI."""
import json
import math

import numpy as np
import pytest

import dcmpc
from dcmpc import _core, presets
from dcmpc.controllers.baseline import config as bconfig
from dcmpc.controllers.nmpc.problem import hip_command_interval
from dcmpc.errors import ScenarioError
from dcmpc.recording import record_problems
from dcmpc.scenario import load_scenario

from conftest import run_cli

try:
    import casadi as ca
except ImportError:  # pragma: no cover - casadi is a test dependency
    ca = None


def _pushed(force, **sim):
    sc = {"controller": {"type": "baseline"}, "push": {"force": list(force), "step": 2, "time": 0.0}}
    if sim:
        sc["simulation"] = sim
    return sc


# ------------------------------------------------------------------------------------ registry, presets


def test_registered_with_preset_and_summary():
    assert "baseline" in dcmpc.controllers.controller_types()
    assert presets.names("baseline") == ("baseline-flat-foot",)
    assert "baseline-flat-foot" not in presets.names()  # the nmpc list (default) is unchanged
    r = dcmpc.simulate(_pushed((150.0, 0.0)))
    assert r.outcome() == "recovered"
    s = r.summary()
    assert s["baseline_preset"] == "baseline-flat-foot" and s["ankle_law"] == "deadbeat-ref"
    p = s["baseline_parameters"]
    assert p["weights"]["step_position"] == [1.0, 100.0] and p["weights"]["dcm_offset"] == [1000.0, 1000.0]
    assert p["weights"]["step_time"] == 100.0 and p["weights"]["hip"] == [0.1, 0.01]
    omega = p["omega_per_s"]
    assert p["weights"]["step_time_tau"] == pytest.approx(100.0 / (omega * math.exp(omega * 0.7)) ** 2)
    assert p["limits"]["zmp_offset_max"] == [0.09, 0.065]
    assert (p["return_kp"], p["return_kd"]) == (6.0, 4.0)


def test_builder_reads_robot_and_loop_settings():
    sc = load_scenario({"controller": {"type": "baseline", "ankle_law": "proportional", "ankle_gain": 2.5,
                                       "weights": {"step_time": 10.0}, "limits": {"step_time_change_min": -0.1}},
                        "robot": {"foot_length": 0.2}, "simulation": {"torso_return_pd": False}})
    core = sc.core_parameters()
    params = {k: v for k, v in sc.controller.items() if k != "type"}
    p = bconfig.parameters(params, core.robot, core.settings)
    assert p.ankle_law == _core.BaselineAnkleLaw.proportional and p.ankle_gain == 2.5
    assert p.weights.step_time == 10.0 and p.limits.step_time_change_min == -0.1
    assert p.limits.zmp_offset_max[0] == pytest.approx(0.1)
    assert p.return_kp == 0.0 and p.return_kd == 0.0
    assert p.weights.step_position[1] == 100.0  # from the preset


@pytest.mark.parametrize("controller, message", [
    ({"type": "baseline", "preset": "flat-foot"}, "is for controller type 'nmpc', not 'baseline'"),
    ({"type": "nmpc", "preset": "baseline-flat-foot"}, "is for controller type 'baseline', not 'nmpc'"),
    ({"type": "baseline", "ankle_law": "deadbeat"}, "did you mean 'deadbeat-ref'"),
    ({"type": "baseline", "ankle_gian": 1.0}, "did you mean 'ankle_gain'"),
    ({"type": "baseline", "weights": {"step_tme": 1.0}}, "did you mean 'step_time'"),
    ({"type": "baseline", "weights": {"zmp_offset": [1.0, 1.0]}}, "controller.weights.zmp_offset"),
    ({"type": "baseline", "limits": {"step_time_change_min": 0.5}}, "must be 0 (no shorter steps) or in [-5, -0.0001] s"),
    ({"type": "baseline", "variant": "reference"}, "belongs to type 'nmpc'"),
])
def test_bad_keys_are_rejected(controller, message):
    with pytest.raises(ScenarioError) as exc:
        dcmpc.simulate({"controller": controller})
    assert message in str(exc.value)
    assert str(exc.value).startswith("controller.")


# ------------------------------------------------------------------------------------ sequential activation


def test_other_strategies_wait_for_the_ankle_to_saturate():
    # exact with the torso return off (y = y_ref is then feasible at zero cost while the ankle is
    # unsaturated) and while more than the dead-beat law's 25 ms floor remains of the step
    r = dcmpc.simulate(_pushed((280.0, 0.0), torso_return_pd=False))
    assert r.outcome() == "recovered"
    phase, ts = r["phase"], r["time_in_phase"]
    sat = (np.abs(r["unsaturated_zmp_offset_x"]) >= 0.09 - 1e-12) | (np.abs(r["unsaturated_zmp_offset_y"]) >= 0.065 - 1e-12)
    rows = np.flatnonzero((phase == 3) & (ts <= 0.7 - 0.025 - 1e-9))
    first = rows[np.argmax(sat[rows])] if sat[rows].any() else rows[-1] + 1
    before = rows[rows < first]
    assert len(before) > 20, "the push must leave a stretch of unsaturated ankle control"
    assert r["push_force_x"][before].max() > 0, "the push falls inside the checked stretch"
    for ch in ("step_position_change_x", "step_position_change_y", "step_time_change", "hip_accel_cmd_pitch",
               "hip_accel_cmd_roll"):
        assert np.max(np.abs(r[ch][before])) < 1e-9, ch
    after = rows[rows >= first]
    assert np.max(np.abs(r["step_position_change_x"][after])) > 1e-3, "stepping takes over after saturation"


# ------------------------------------------------------------------------------------ QP


@pytest.fixture(scope="module")
def recorded():
    """Every call of two pushed walks with their commands, and the controller's frozen tau_prev."""
    out = []
    for force in ((420.0, 0.0), (0.0, 330.0)):
        rec = record_problems(_pushed(force), every=1)
        prev_phase = None
        for i, (prob, cmd) in enumerate(zip(rec.problems, rec.outputs)):
            new_step = prob["phase"] != prev_phase
            prev_phase = prob["phase"]
            if i % 12 == 0 and cmd["status"] == "ok":
                out.append((prob, cmd, new_step))
    return out


def _params():
    return dcmpc.controllers.baseline.config.parameters(
        {"ankle_law": "deadbeat-ref", "ankle_gain": 3.0, "weights": {}, "limits": {}},
        _core.RobotParameters(), _core.LoopSettings())


def test_relation_residual_is_round_off_for_a_large_push(recorded):
    ctl = _core.BaselineController(_params())
    n = 0
    for prob, _, _ in recorded:
        ctl.reset()
        d = ctl.solve(prob)
        if d["status"] != "ok":
            continue
        n += 1
        assert np.max(np.abs(d["relation_residual"])) < 1e-9
        assert np.all(np.abs(d["zmp_offset"]) <= np.abs(d["stage1_zmp_offset"]) + 1e-15)
    assert n >= 200


def _independent_qp(prob, p, tau_prev):
    """Stage 1 and the stage-2 QP of docs/baseline.md in the variables
    y = (du_x, du_y, db_x, db_y, tau, hip_roll, hip_pitch), solved with CasADi (qpOASES)."""
    w = p.omega
    T_ref, t = prob["step_duration_ref"], prob["time_in_phase"]
    tau_ref = math.exp(w * T_ref)
    a = math.exp(-w * t)
    # stage 1: dead-beat to the planned touchdown, remaining time floored at 25 ms, saturated
    e = math.exp(w * max(T_ref - t, 0.025))
    raw = prob["dcm_error"] * e / (e - 1.0)
    zlo = np.maximum(-p.limits.zmp_offset_max, prob["zmp_offset_min"])
    zhi = np.maximum(np.minimum(p.limits.zmp_offset_max, prob["zmp_offset_max"]), zlo)
    pc = np.clip(raw, zlo, zhi)
    # stage 2
    W = p.weights
    w_tau = W.step_time / (w * tau_ref) ** 2
    ret = -p.return_kp * prob["torso_angle"] - p.return_kd * prob["torso_velocity"]  # (roll, pitch)
    yref = np.array([0, 0, 0, 0, tau_ref, ret[0], ret[1]], float)
    wdiag = np.array([*W.step_position, *W.dcm_offset, w_tau, *W.hip], float)
    r = prob["dcm_ref"] - prob["support_foot"]
    xi = prob["dcm_error"]
    kx, ky = p.cmp_per_hip_accel[1], p.cmp_per_hip_accel[0]  # x: pitch (J_y), y: roll (J_x)
    # du + db + (pc - xi_err - r) a tau - (1 - a tau_prev) k hip - pc + r a tau_ref = 0
    A = np.zeros((2, 7))
    b = np.zeros(2)
    for ax, (k, hip) in enumerate(((kx, 6), (ky, 5))):
        A[ax, ax] = 1.0
        A[ax, 2 + ax] = 1.0
        A[ax, 4] = (pc[ax] - xi[ax] - r[ax]) * a
        A[ax, hip] = -(1.0 - a * tau_prev) * k
        b[ax] = pc[ax] - r[ax] * a * tau_ref
    lim = p.limits
    lo, hi = np.full(7, -np.inf), np.full(7, np.inf)
    prev = prob["previous_step_position_change"]
    for ax in range(2):
        l_ = max(-lim.step_position_change_max[ax], prev[ax] - lim.foot_speed_max[ax] * prob["control_period"])
        h_ = min(lim.step_position_change_max[ax], prev[ax] + lim.foot_speed_max[ax] * prob["control_period"])
        if l_ > h_:
            l_ = h_ = float(np.clip(prev[ax], -lim.step_position_change_max[ax], lim.step_position_change_max[ax]))
        if not prob["step_adjustable"]:
            l_ = h_ = 0.0
        lo[ax], hi[ax] = l_, h_
    last = prob["phase_count"] > 0 and prob["phase"] >= prob["phase_count"] - 1
    tlo = math.exp(w * max(T_ref + lim.step_time_change_min, t))  # the step cannot end in the past
    thi = math.exp(w * (T_ref + lim.step_time_change_max))
    if last:
        tlo = thi = tau_ref
    lo[4], hi[4] = min(tlo, thi), thi
    # hip: the total acceleration (the loop adds the return PD to the command)
    cmd_lo, cmd_hi = hip_command_interval(prob, p.return_kp, p.return_kd)  # the torso's interval minus ret
    hlo = np.maximum(cmd_lo + ret, -lim.hip_accel_max)
    hhi = np.maximum(np.minimum(cmd_hi + ret, lim.hip_accel_max), hlo)
    lo[5:], hi[5:] = hlo, hhi
    # scale tau (O(10)) so the QP is well conditioned: tau = tau_ref (1 + s)
    S = np.ones(7)
    S[4] = tau_ref
    H = 2.0 * np.diag(wdiag * S * S)
    g = -2.0 * wdiag * yref * S
    As = A * S
    solver = _qp_solver()
    sol = solver(h=H, g=g, a=As, lba=b, uba=b, lbx=lo / S, ubx=hi / S)
    y = np.array(sol["x"]).ravel() * S
    T = math.log(min(max(y[4], lo[4]), hi[4])) / w
    dT = 0.0 if last else T - T_ref
    hip_cmd = np.clip(y[5:] - ret, cmd_lo, cmd_hi)
    return {"pc": pc, "du": y[:2], "db": y[2:4], "dT": dT, "hip": hip_cmd}


_SOLVER = []


def _qp_solver():
    if not _SOLVER:
        opts = {"printLevel": "none", "terminationTolerance": 1e-13, "error_on_fail": True}
        _SOLVER.append(ca.conic("baseline_qp", "qpoases", {"h": ca.Sparsity.dense(7, 7),
                                                         "a": ca.Sparsity.dense(2, 7)}, opts))
    return _SOLVER[0]


@pytest.mark.skipif(ca is None, reason="needs casadi (pip install dcmpc[test])")
def test_qp_agrees_with_an_independent_casadi_solve(recorded):
    p = _params()
    assert len(recorded) >= 200
    active = 0
    for prob, cmd, new_step in recorded:
        tau_ref = math.exp(p.omega * prob["step_duration_ref"])
        # the controller freezes tau_prev: tau_ref at a new step, else e^{omega (T_ref + previous dT)}
        tau_prev = tau_ref if new_step else math.exp(p.omega * (prob["step_duration_ref"]
                                                                + prob["previous_step_time_change"]))
        ref = _independent_qp(prob, p, tau_prev)
        where = f"t={prob['time']:.3f}"
        np.testing.assert_allclose(cmd["zmp_offset"], ref["pc"], atol=1e-12, err_msg=where)
        np.testing.assert_allclose(cmd["step_position_change"], ref["du"], atol=1e-6, err_msg=where)
        assert abs(cmd["step_time_change"] - ref["dT"]) < 1e-6, where
        np.testing.assert_allclose(cmd["hip_acceleration"], ref["hip"], atol=1e-6, err_msg=where)
        np.testing.assert_allclose(cmd["dcm_offset_change"], ref["db"], atol=1e-6, err_msg=where)
        active += abs(ref["dT"]) > 1e-3 or np.max(np.abs(ref["du"])) > 1e-2
    assert active > 20, "the recorded problems must include real reactions"


# ------------------------------------------------------------------------------------ CLI


def test_cli_simulate_baseline(tmp_path):
    proc = run_cli("simulate", "--controller", "baseline", "--push-force", "300", "0", "--out", tmp_path,
                   "--no-figure")
    assert proc.returncode == 0, proc.stderr
    assert "recovered" in proc.stdout
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["controller"] == "baseline" and s["baseline_preset"] == "baseline-flat-foot"
    assert s["ankle_law"] == "deadbeat-ref" and s["baseline_parameters"]["weights"]["step_time"] == 100.0


def test_cli_max_push_baseline():
    proc = run_cli("max-push", "--controller", "baseline", "--direction", "1", "0", "--step", "2", "--time", "0",
                   "--quiet")
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["controller"] == "baseline" and 300.0 < d["max_force_N"] < 1000.0


def test_cli_rejects_an_nmpc_preset_for_the_baseline(tmp_path):
    proc = run_cli("simulate", "--controller", "baseline", "--preset", "flat-foot", "--out", tmp_path, "--no-figure")
    assert proc.returncode != 0
    assert "controller.preset" in proc.stderr and "'nmpc', not 'baseline'" in proc.stderr
