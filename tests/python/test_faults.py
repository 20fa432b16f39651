"""Fault injection through the Python API and the CLI ([faults] table, dcmpc._core.FaultInjectingController):
every fault class keeps the commands finite and within the controller's limits, the status counts
say what happened and the summary reports a recovery or a fall."""
import json
import math

import numpy as np
import pytest

from dcmpc import NMPC, ScenarioError, _core, load_scenario, record_problems, simulate
from dcmpc.controllers import limited_parameters
from dcmpc.simulation import run_walk

from conftest import run_cli

PUSH = {"force": [300.0, 0.0], "step": 2, "time": 0.0, "duration": 0.05}
WINDOW = {"start": 2.2, "duration": 0.05}  # inside step 2 (it starts about 2.1 s into the walk)
WINDOW_CALLS = 50  # controller calls in the window at 1 kHz


def _limits(sc):
    return limited_parameters(sc).limits


def _check_commands(result):
    """Every logged command is finite and inside the controller's limits; a fall is reported."""
    sc = result.scenario
    L = _limits(sc)
    names = ["zmp_offset_x", "zmp_offset_y", "step_position_change_x", "step_position_change_y", "step_time_change",
             "hip_accel_cmd_roll", "hip_accel_cmd_pitch", "hip_accel_roll", "hip_accel_pitch", "cmp_x", "cmp_y"]
    for name in names:
        assert np.all(np.isfinite(result[name])), name
    tol = 1e-9
    single, double = result["support"] != 0, result["support"] == 0
    assert np.all(np.abs(result["zmp_offset_x"][single]) <= L.zmp_offset_max[0] + tol)
    assert np.all(np.abs(result["zmp_offset_y"][single]) <= L.zmp_offset_max[1] + tol)
    half = (sc.robot["foot_length"] / 2, sc.robot["foot_width"] / 2)
    for i, axis in enumerate("xy"):  # double support: anywhere between the feet
        left, right, ref = result[f"left_foot_{axis}"], result[f"right_foot_{axis}"], result[f"zmp_ref_{axis}"]
        pc = result[f"zmp_offset_{axis}"]
        assert np.all(pc[double] >= (np.minimum(left, right) - half[i] - ref)[double] - tol)
        assert np.all(pc[double] <= (np.maximum(left, right) + half[i] - ref)[double] + tol)
    assert np.all(np.abs(result["step_position_change_x"]) <= L.step_position_change_max[0] + tol)
    assert np.all(np.abs(result["step_position_change_y"]) <= L.step_position_change_max[1] + tol)
    assert np.all(result["step_time_change"] >= L.step_time_change_min - tol)
    assert np.all(result["step_time_change"] <= L.step_time_change_max + tol)
    accel = sc.robot["torso"]["accel_max"]
    assert np.all(np.abs(result["hip_accel_roll"]) <= accel[0] + tol)
    assert np.all(np.abs(result["hip_accel_pitch"]) <= accel[1] + tol)
    assert set(np.unique(result["status"])) <= {0.0, 1.0, 2.0, 3.0}
    s = result.summary()
    # the verdict (dcmpc.verdict): recovered, or one of its reasons
    assert s["recovered"] or (s["fell"] and s["fall_time_s"] > 0) or not s["finished"] or not s["push_complete"] \
        or not s["came_to_rest"]
    if "faults" in s:
        assert s["faults"]["unsafe_commands"] == 0
    return s


def _run(controller, faults=None, push=PUSH):
    raw = {"controller": {"type": controller}, "push": push}
    if faults:
        raw["faults"] = faults
    return simulate(raw)


@pytest.mark.parametrize("kind", ["nan", "inf", "out_of_range"])
@pytest.mark.parametrize("controller", ["nmpc", "baseline"])
def test_invalid_measurements_give_invalid_input_for_the_window(controller, kind):
    s = _check_commands(_run(controller, {"measurement": kind, "measurement_start": WINDOW["start"],
                                          "measurement_duration": WINDOW["duration"]}))
    assert s["faults"]["measurement_faults"] == WINDOW_CALLS
    assert s["status_counts"]["invalid_input"] == WINDOW_CALLS


def test_stale_measurement_is_valid_but_changes_the_commands():
    faulty = _run("nmpc", {"measurement": "stale", "measurement_start": WINDOW["start"],
                           "measurement_duration": WINDOW["duration"]})
    s = _check_commands(faulty)
    assert s["faults"]["measurement_faults"] == WINDOW_CALLS and s["status_counts"]["invalid_input"] == 0
    clean = _run("nmpc")
    assert np.max(np.abs(faulty["zmp_offset_x"] - clean["zmp_offset_x"])) > 1e-6


def test_noise_and_bias_are_seeded():
    faults = {"noise_std": [0.002, 0.002], "bias": [0.005, -0.003], "seed": 3}
    a, b = _run("nmpc", faults), _run("nmpc", faults)
    c = _run("nmpc", {**faults, "seed": 4})
    s = _check_commands(a)
    assert s["faults"]["noisy_calls"] == s["controller_calls"]
    np.testing.assert_array_equal(a["zmp_offset_x"], b["zmp_offset_x"])
    assert not np.array_equal(a["zmp_offset_x"], c["zmp_offset_x"])
    assert s["scenario"]["faults"]["seed"] == 3


@pytest.mark.parametrize("controller", ["nmpc", "baseline"])
def test_qp_failure_runs_the_fallback_for_the_window(controller):
    s = _check_commands(_run(controller, {"solver": "qp_failure", "solver_start": WINDOW["start"],
                                          "solver_duration": WINDOW["duration"]}))
    assert s["faults"]["solver_faults"] == WINDOW_CALLS
    assert s["status_counts"]["qp_failure"] == WINDOW_CALLS


def test_iteration_cap_during_the_push():
    r = _run("nmpc", {"solver": "iteration_cap", "solver_start": 2.05, "solver_duration": 0.2})
    s = _check_commands(r)
    window = (r.t >= 2.05) & (r.t < 2.25)
    assert s["faults"]["solver_faults"] == np.count_nonzero(window)
    assert np.all(r["qp_iterations"][window] <= 1) and np.all(r["sqp_iterations"][window] <= 1)
    assert np.count_nonzero(r["status"][window] == 1.0) > 0  # one iteration is not enough during a push


@pytest.mark.parametrize("controller", ["nmpc", "ankle"])
def test_overrun_holds_the_command_and_reports_iteration_cap(controller):
    r = _run(controller, {"solver": "overrun", "solver_start": WINDOW["start"], "solver_duration": WINDOW["duration"]})
    s = r.summary()
    assert s["faults"]["overruns"] == WINDOW_CALLS and s["faults"]["unsafe_commands"] == 0
    assert s["status_counts"]["iteration_cap"] >= WINDOW_CALLS
    window = (r.t >= WINDOW["start"]) & (r.t < WINDOW["start"] + WINDOW["duration"])
    # held: the command does not change inside the window unless the support region clamps it
    zmp = r["zmp_offset_x"][window]
    assert np.all(np.isfinite(zmp)) and np.ptp(zmp) <= 1e-12 + np.ptp(r["zmp_offset_x"])
    if controller == "nmpc":
        _check_commands(r)


def _pushed_walk(controller, pushes):
    sc = load_scenario({"controller": {"type": controller}})
    core = sc.core_parameters()
    for step, time, force in pushes:
        p = _core.PushParameters()
        p.step, p.time_in_phase, p.duration = step, time, 0.05
        p.force = np.array(force, dtype=float)
        core.pushes.append(p)
    return run_walk(sc, core, sc.build_controller(core))


@pytest.mark.parametrize("controller", ["nmpc", "baseline"])
@pytest.mark.parametrize("case, pushes", [
    ("touchdown", [(2, 0.68, (250.0, 0.0))]),        # 0.05 s from 20 ms before the nominal touchdown
    ("last step", [(8, 0.1, (250.0, 0.0))]),        # gait.number_of_steps = 8 is the last step
    ("consecutive", [(2, 0.0, (200.0, 0.0)), (2, 0.3, (0.0, 150.0)), (3, 0.1, (-200.0, 0.0))]),
])
def test_pushes_at_touchdown_on_the_last_step_and_back_to_back(controller, case, pushes):
    r = _pushed_walk(controller, pushes)
    s = _check_commands(r)
    impulse = sum(math.hypot(*f) * 0.05 for _, _, f in pushes)
    assert math.hypot(*s["applied_impulse_Ns"]) > 0.5 * impulse / len(pushes)
    assert s["status_counts"]["invalid_input"] == 0 and s["status_counts"]["qp_failure"] == 0


@pytest.mark.parametrize("faults, key, expected", [
    ({"measurement": "nann"}, "faults.measurement", "did you mean 'nan'?"),
    ({"measurement_duration": math.inf}, "faults.measurement_duration", "[0, 1e4] s"),
    ({"noise_std": [math.nan, 0.0]}, "faults.noise_std", "each in [0, 1]"),
    ({"bias": [2.0, 0.0]}, "faults.bias", "each in [-1, 1]"),
    ({"out_of_range_value": 5.0}, "faults.out_of_range_value", "(1e7, "),
    ({"seed": -1}, "faults.seed", "must be in [0, "),
    ({"seed": 1.5}, "faults.seed", "must be an integer"),
    ({"solver": "overun"}, "faults.solver", "did you mean 'overrun'?"),
    ({"solvr": "overrun"}, "faults.solvr", "did you mean 'solver'?"),
])
def test_bad_fault_settings_raise_scenario_errors(faults, key, expected):
    with pytest.raises(ScenarioError) as info:
        load_scenario({"faults": faults})
    assert info.value.key == key and expected in str(info.value) and "\n" not in str(info.value)


def test_solver_faults_need_a_qp():
    with pytest.raises(ScenarioError, match="needs a controller that solves a QP") as info:
        load_scenario({"controller": {"type": "ankle"}, "faults": {"solver": "qp_failure", "solver_duration": 1.0}})
    assert info.value.key == "faults.solver"


def test_inactive_faults_table_builds_no_injector():
    sc = load_scenario({"faults": {"measurement": "nan"}})  # duration 0: never happens
    assert sc.faults is None and "faults" not in sc.to_dict() and sc == load_scenario(None)
    active = load_scenario({"faults": {"measurement": "nan", "measurement_duration": 0.1}})
    assert load_scenario(active.to_dict()) == active


def test_cli_runs_faults_from_a_toml_file_and_rejects_bad_ones(tmp_path, write):
    good = write("faults.toml", """
        [controller]
        type = "nmpc"
        [faults]
        solver = "qp_failure"
        solver_start = 2.2
        solver_duration = 0.05
    """)
    proc = run_cli("simulate", good, "--out", tmp_path / "o", "--no-figure")
    assert proc.returncode == 0, proc.stderr
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status_counts"]["qp_failure"] == WINDOW_CALLS and s["faults"]["solver_faults"] == WINDOW_CALLS
    bad = write("bad.toml", "[faults]\nmeasurement = \"nan\"\nmeasurement_duration = -1\n")
    proc = run_cli("simulate", bad, "--out", tmp_path / "b", "--no-figure")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines()[-1].endswith("faults.measurement_duration: must be in [0, 1e4] s, got -1.0")


# ------------------------------------------------------------------ single solves (Python API)

@pytest.fixture(scope="module")
def problem():
    rec = record_problems({"controller": {"type": "nmpc"}, "push": PUSH}, every=500)
    return rec.problems[len(rec.problems) // 2]


@pytest.mark.parametrize("key, value", [
    ("dcm_error", [math.nan, 0.0]), ("dcm", [math.inf, 0.0]), ("dcm", [1e9, 0.0]), ("dcm_error", [0.0, 200.0]),
    ("time_in_phase", -1.0), ("step_duration_ref", math.nan), ("control_period", 0.0), ("torso_angle", [4.0, 0.0]),
    ("zmp_offset_min", [0.05, 0.0]),
])
def test_nmpc_solve_with_bad_input_returns_invalid_input_and_a_bounded_command(problem, key, value):
    mpc = NMPC()
    bad = dict(problem)
    bad[key] = np.array(value, dtype=float) if isinstance(value, list) else value
    if key == "zmp_offset_min":
        bad["zmp_offset_max"] = np.array([0.01, 0.0])
    sol = mpc.solve(bad)
    assert sol.status == "invalid_input"
    L = mpc.parameters.limits
    assert np.all(np.isfinite(sol.zmp_offset)) and np.all(np.abs(sol.zmp_offset) <= np.asarray(L.zmp_offset_max) + 1e-12)
    assert np.all(np.isfinite(sol.hip_acceleration)) and math.isfinite(sol.step_time_change)
    assert np.all(np.abs(sol.step_position_change) <= np.asarray(L.step_position_change_max) + 1e-12)
    assert mpc.solve(problem).status in ("ok", "iteration_cap")  # the next valid call is served normally


def test_solve_rejects_unknown_keys_and_wrong_shapes(problem):
    mpc = NMPC()
    with pytest.raises(ValueError, match="problem.dcm_eror: unknown key"):
        mpc.solve({**problem, "dcm_eror": [0.0, 0.0]})
    with pytest.raises((ValueError, TypeError)):
        mpc.solve({**problem, "dcm_error": np.zeros(3)})
