"""The nmpc controller type: builder, variants, strategy ablations, CLI run, Python API."""
import json
import math

import numpy as np
import pytest

import dcmpc
from dcmpc import NMPC, ScenarioError, _core, load_scenario, record_problems, simulate
from dcmpc.controllers.nmpc import config

from conftest import run_cli

SHORT = {"gait": {"number_of_steps": 3}, "push": {"force": [200.0, 0.0], "step": 1, "time": 0.0, "duration": 0.05}}


def _params(raw):
    sc = load_scenario(raw)
    core = sc.core_parameters()
    return config.parameters(sc.controller, core.robot, core.settings)


def test_builder_takes_the_model_from_the_robot_and_the_loop():
    p = _params({"robot": {"mass": 50.0, "com_height": 0.8, "inertia_roll": 3.0, "inertia_pitch": 1.5},
                 "simulation": {"horizon_stage_time": 0.02}, "controller": {"type": "nmpc"}})
    assert p.omega == pytest.approx(math.sqrt(9.81 / 0.8))
    np.testing.assert_allclose(p.cmp_per_hip_accel, [3.0 / (50 * 9.81), 1.5 / (50 * 9.81)])
    np.testing.assert_allclose(p.limits.zmp_offset_max, [0.09, 0.065])
    assert p.stage_time == 0.02 and p.horizon == 15 and p.variant == _core.NmpcVariant.consistent
    assert (p.max_sqp_iterations, p.sqp_tolerance, p.warm_start) == (3, 1e-5, True)


def test_explicit_overrides_and_sub_tables():
    p = _params({"controller": {"type": "nmpc", "horizon": 7, "max_sqp_iterations": 9, "sqp_tolerance": 1e-8,
                                "weights": {"hip": [2.0, 3.0], "step_time": 5.0},
                                "limits": {"zmp_offset_max": [0.05, 0.04], "step_time_change_min": -0.1}}})
    assert (p.horizon, p.max_sqp_iterations, p.sqp_tolerance) == (7, 9, 1e-8)
    np.testing.assert_array_equal(p.weights.hip, [2.0, 3.0])
    assert p.weights.step_time == 5.0
    np.testing.assert_array_equal(p.weights.zmp_offset, [10.0, 50.0])  # the preset's
    np.testing.assert_array_equal(p.limits.zmp_offset_max, [0.05, 0.04])
    assert p.limits.step_time_change_min == -0.1


def test_terminal_capture_keys_reach_the_parameters_and_are_off_by_default():
    p = _params({"controller": {"type": "nmpc"}})
    assert (p.terminal_capture, p.terminal_capture_weight, p.terminal_capture_steps, p.terminal_capture_stages) == \
        (False, 1e5, 100, 1)
    p = _params({"controller": {"type": "nmpc", "terminal_capture": True, "terminal_capture_weight": 1e6,
                                "terminal_capture_steps": 2, "terminal_capture_stages": 4}})
    assert (p.terminal_capture, p.terminal_capture_weight, p.terminal_capture_steps, p.terminal_capture_stages) == \
        (True, 1e6, 2, 4)
    assert config.describe(p)["terminal_capture"] is True
    # the C++ validation names the field too (parameters set directly)
    q = _core.NmpcParameters()
    q.terminal_capture_stages = 65
    assert q.validate() == "controller.terminal_capture_stages: must be in [1, 64], got 65"


def test_lookahead_slack_and_capture_keys_reach_the_parameters_and_are_off_by_default():
    p = _params({"controller": {"type": "nmpc"}})
    assert (p.lookahead_slack_at_end, p.lookahead_slack_normalised, p.lookahead_capture,
            p.lookahead_capture_ankles) == (False, False, False, True)
    p = _params({"controller": {"type": "nmpc", "lookahead_steps": 1, "lookahead_slack_at_end": True,
                                "lookahead_slack_normalised": True, "lookahead_capture": True,
                                "lookahead_capture_ankles": False}})
    assert (p.lookahead_slack_at_end, p.lookahead_slack_normalised, p.lookahead_capture,
            p.lookahead_capture_ankles) == (True, True, True, False)
    assert p.validate() == ""
    assert config.describe(p)["lookahead_capture"] is True
    q = _core.NmpcParameters()
    q.lookahead_slack_at_end = True  # without the lookahead: a clear error naming the field
    assert q.validate() == ("controller.lookahead_slack_at_end: needs lookahead_steps in [1, 2] (an option of the "
                            "multi-step lookahead), got lookahead_steps = 0")


@pytest.mark.parametrize("raw, message", [
    ({"variant": "paper"}, "controller.variant: must be one of \"consistent\", \"reference\", got 'paper'"),
    ({"disable": ["hips"]}, "controller.disable[0]: must be one of \"ankle\", \"hip\", \"step-position\", "
                            "\"step-timing\", got 'hips'; did you mean 'hip'?"),
    ({"disable": "hip"}, "controller.disable: must be an array"),
    ({"qp_backend": "qpswift"}, "controller.qp_backend: must be one of \"active-set\", \"riccati\", \"proxqp\""),
    ({"horizon": 0}, "controller.horizon: must be in [1, 64], got 0"),
    ({"weights": {"zmp_offset": [0.0, 1.0]}}, "controller.weights.zmp_offset: must be [x, y] in 1/m^2, each in [1e-08, "
                                              "1e8], got [0.0, 1.0]"),
    ({"weights": {"zmp_ofset": [1.0, 1.0]}}, "controller.weights.zmp_ofset: unknown key; did you mean 'zmp_offset'?"),
    ({"limits": {"hip_accel_max": [1.0, 2000.0]}}, "controller.limits.hip_accel_max: must be [roll, pitch] in "
                                                   "rad/s^2, each in [0, 1000]"),
    ({"sqp_tolerance": 0.0}, "controller.sqp_tolerance: must be in [1e-12, 10], got 0.0"),
    ({"terminal_capture": 1}, "controller.terminal_capture: must be true or false, got integer 1"),
    ({"terminal_capture_weight": 0.0}, "controller.terminal_capture_weight: must be in [1e-08, 1e8]"),
    ({"terminal_capture_steps": 101}, "controller.terminal_capture_steps: must be in [0, 100], got 101"),
    ({"terminal_capture_stages": 0}, "controller.terminal_capture_stages: must be in [1, 64], got 0"),
])
def test_bad_controller_values_name_the_key(raw, message):
    with pytest.raises(ScenarioError) as info:
        load_scenario({"controller": {"type": "nmpc", **raw}})
    assert message in str(info.value)


def test_variant_reference_is_the_released_code_and_sets_its_loop_settings():
    sc = load_scenario({"controller": {"type": "nmpc", "variant": "reference"}})
    sim = sc.simulation
    assert sim["carry_step_change_over_touchdown"] is True and sim["integrator_scale"] == 1.0
    assert sim["torso_return_pd"] is True
    core = sc.core_parameters()
    assert core.settings.carry_step_change_over_touchdown and core.settings.integrator_scale == 1.0
    p = config.parameters(sc.controller, core.robot, core.settings)
    assert p.variant == _core.NmpcVariant.reference
    assert (p.horizon, p.max_sqp_iterations, p.sqp_tolerance, p.warm_start) == (20, 101, 1.0, False)
    np.testing.assert_array_equal(p.weights.zmp_offset, [10.0, 50.0])
    # explicit settings win; the consistent variant (the default) keeps the loop defaults
    own = load_scenario({"controller": {"type": "nmpc", "variant": "reference", "horizon": 15},
                         "simulation": {"integrator_scale": -1.0, "carry_step_change_over_touchdown": False}})
    assert own.simulation["integrator_scale"] == -1.0 and own.simulation["carry_step_change_over_touchdown"] is False
    assert own.controller["horizon"] == 15
    default = load_scenario({"controller": {"type": "nmpc"}})
    assert default.controller["variant"] == "consistent"
    assert default.simulation["carry_step_change_over_touchdown"] is False
    assert default.simulation["integrator_scale"] == -1.0


CHANNELS = {"ankle": ("zmp_offset_x", "zmp_offset_y"), "hip": ("hip_accel_cmd_roll", "hip_accel_cmd_pitch"),
            "step-position": ("step_position_change_x", "step_position_change_y"),
            "step-timing": ("step_time_change",)}


@pytest.fixture(scope="module")
def all_strategies():
    return simulate({**SHORT, "controller": {"type": "nmpc"}})


@pytest.mark.parametrize("strategy", list(CHANNELS))
def test_disable_zeroes_the_strategy_command(all_strategies, strategy):
    r = simulate({**SHORT, "controller": {"type": "nmpc", "disable": [strategy]}})
    s = r.summary()
    assert s["disabled"] == [strategy] and s["nmpc_parameters"]["disabled"] == [strategy]
    for ch in CHANNELS[strategy]:
        assert np.all(r[ch] == 0.0), ch
    used = max(np.abs(all_strategies[ch]).max() for ch in CHANNELS[strategy])
    assert used > 1e-3, f"{strategy} unused without disable: the check could not fail"
    others = [ch for k, chs in CHANNELS.items() if k != strategy for ch in chs]
    assert any(np.abs(r[ch]).max() > 0 for ch in others)


def test_cli_default_470N_forward_push_is_recovered(tmp_path):
    proc = run_cli("simulate", "--controller", "nmpc", "--push-force", "470", "0", "--push-duration", "0.05",
                   "--push-step", "2", "--push-time", "0", "--out", tmp_path, "--no-figure")
    assert proc.returncode == 0, proc.stderr
    assert "recovered" in proc.stdout and "preset flat-foot, variant consistent" in proc.stdout
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert s["recovered"] is True and s["controller"] == "nmpc"
    assert (s["preset"], s["variant"], s["disabled"], s["qp_backend"]) == ("flat-foot", "consistent", [], "riccati")
    assert s["applied_impulse_Ns"][0] == pytest.approx(470 * 0.051)
    t = s["solve_time_us"]
    assert 0 < t["median"] <= t["p99"] <= t["max"] == pytest.approx(s["max_solve_time_us"])
    assert 1 <= s["max_sqp_iterations"] <= 3 and s["max_qp_iterations"] >= 1
    assert sum(s["status_counts"].values()) == s["controller_calls"]
    with np.load(tmp_path / "log.npz") as log:
        for ch in ("solve_time_us", "sqp_iterations", "qp_iterations", "status"):
            assert log[ch].shape == (s["ticks"],)
        assert log["sqp_iterations"].max() == s["max_sqp_iterations"]


def test_cli_nmpc_flags_and_their_errors(tmp_path):
    # (a ProxQP walk takes minutes, see test_proxqp_backend_agrees_on_single_problems)
    proc = run_cli("simulate", "--controller", "nmpc", "--preset", "experiment", "--variant", "reference",
                   "--disable", "hip", "step-timing", "--qp-backend", "active-set", "--push-force", "0", "0",
                   "--out", tmp_path, "--no-figure")
    assert proc.returncode == 0, proc.stderr
    with open(tmp_path / "summary.json") as f:
        s = json.load(f)
    assert (s["preset"], s["variant"], s["disabled"], s["qp_backend"]) == ("experiment", "reference",
                                                                            ["hip", "step-timing"], "active-set")
    assert s["scenario"]["simulation"]["control_period"] == 0.002
    assert s["nmpc_parameters"]["horizon"] == 20  # reference variant: the released code's H
    for args, expected in [
        (["--controller", "nmpc", "--preset", "flat-fot"], "did you mean 'flat-foot'? (from --preset)"),
        (["--controller", "nmpc", "--variant", "paper"], "controller.variant: must be one of"),
        (["--controller", "nmpc", "--disable", "hips"], "did you mean 'hip'? (from --disable)"),
        (["--controller", "nmpc", "--qp-backend", "qpswift"], "controller.qp_backend: must be one of \"active-set\", "
                                                              "\"riccati\", \"proxqp\", got 'qpswift' (from "
                                                              "--qp-backend)"),
        (["--controller", "ankle", "--preset", "flat-foot"],
         "not a key of controller type 'ankle' (it belongs to type 'nmpc')"),
    ]:
        proc = run_cli("simulate", *args, "--out", tmp_path / "bad", "--no-figure")
        lines = proc.stderr.strip().splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and expected in lines[0], proc.stderr


def test_presets_command_and_list_flag():
    proc = run_cli("presets")
    assert proc.returncode == 0
    lines = proc.stdout.strip().splitlines()
    assert [line.split()[0] for line in lines] == list(dcmpc.presets.names())
    assert "(default)" in lines[0] and "Table I" in lines[0]
    assert run_cli("simulate", "--list-presets").stdout == proc.stdout
    shown = run_cli("presets", "point-foot")
    assert shown.returncode == 0 and "foot_length = 0.0" in shown.stdout


# ------------------------------------------------------------------------------ Python API


@pytest.fixture(scope="module")
def recording():
    return record_problems({**SHORT, "controller": {"type": "nmpc"}}, every=50)


def test_record_problems_returns_solvable_problems(recording):
    problems, result, outputs = recording
    assert result.recovered and len(problems) == len(outputs) == math.ceil(result.summary()["controller_calls"] / 50)
    p = problems[0]
    assert p["horizon_dcm"].shape == (15, 2) and p["horizon_phase"].shape == (15,)
    assert {"dcm_error", "time_in_phase", "previous_step_position_change"} <= set(p)


def test_nmpc_solve_reproduces_the_walk_from_a_cold_start(recording):
    problems, result, outputs = recording
    mpc = NMPC("flat-foot", variant="reference")  # cold start every call, like the loop does for this variant
    assert mpc.horizon == 20 and mpc.variant == "reference" and "reference" in repr(mpc)
    rec = record_problems({**SHORT, "controller": {"type": "nmpc", "variant": "reference"}}, every=97)
    for problem, out in zip(rec.problems, rec.outputs):
        sol = mpc.solve(problem)
        np.testing.assert_allclose(sol.zmp_offset, out["zmp_offset"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(sol.step_position_change, out["step_position_change"], rtol=0, atol=1e-12)
        assert sol.step_time_change == pytest.approx(out["step_time_change"], abs=1e-12)
        assert sol.sqp_iterations == out["sqp_iterations"] and sol.status == out["status"]


def test_solution_fields_and_stage_arrays(recording):
    problems, _, _ = recording
    mpc = NMPC()
    mpc.reset()
    sol = mpc.solve(problems[len(problems) // 2])
    H = mpc.horizon
    assert sol.stages.dcm_error.shape == (H, 2) and sol.stages.step_time_change.shape == (H,)
    np.testing.assert_array_equal(sol.stages.to_vector(), sol.vector)
    np.testing.assert_array_equal(sol.stages.zmp_offset[0], sol.zmp_offset)
    np.testing.assert_array_equal(sol.stages.hip_acceleration[0], sol.hip_acceleration)
    np.testing.assert_array_equal(sol.lower.to_vector(), sol.lower_vector)
    assert np.all(sol.lower_vector <= sol.vector + 1e-12) and np.all(sol.vector <= sol.upper_vector + 1e-12)
    assert sol.time_lever.shape == (H,) and sol.dcm_ref_lever.shape == (H, 2)
    assert sol.status in ("ok", "iteration_cap") and sol.sqp_iterations >= 1
    # lists are accepted as well as numpy arrays
    listed = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in problems[0].items()}
    mpc.reset()
    a = mpc.solve(listed).vector
    mpc.reset()
    np.testing.assert_array_equal(a, mpc.solve(problems[0]).vector)


def test_nmpc_constructor_variants():
    point = NMPC("point-foot", disable=["hip"])
    np.testing.assert_array_equal(point.parameters.limits.zmp_offset_max, [0.0, 0.0])
    assert point.parameters.disable_hip and point.describe()["disabled"] == ["hip"]
    big = NMPC("flat-foot", robot={"foot_length": 0.3}, horizon=5)
    assert big.horizon == 5 and big.parameters.limits.zmp_offset_max[0] == pytest.approx(0.15)
    raw = NMPC(_core.NmpcParameters(), variant="reference", disable=["ankle"])
    assert raw.variant == "reference" and raw.parameters.disable_ankle
    with pytest.raises(ScenarioError, match="controller.preset: .*did you mean 'point-foot'"):
        NMPC("point-fot")
    with pytest.raises(ScenarioError, match="controller.weights.hip"):
        NMPC(weights={"hip": [-1.0, 1.0]})
    with pytest.raises(TypeError):
        NMPC(_core.NmpcParameters(), horizon=4)


@pytest.mark.parametrize("backend", ["riccati", "proxqp"])
def test_other_backends_agree_on_single_problems(recording, backend):
    problems, _, _ = recording
    active = NMPC(max_sqp_iterations=30, sqp_tolerance=1e-10)
    other = NMPC(max_sqp_iterations=30, sqp_tolerance=1e-10, qp_backend=backend)
    for problem in problems[::4]:
        active.reset()
        other.reset()
        a, b = active.solve(problem), other.solve(problem)
        assert a.status == b.status == "ok"
        np.testing.assert_allclose(a.vector, b.vector, rtol=0, atol=1e-7)


def test_riccati_backend_walk_matches_the_default(all_strategies):
    r = simulate({**SHORT, "controller": {"type": "nmpc", "qp_backend": "riccati"}})
    assert r.summary()["qp_backend"] == "riccati"
    for ch in ("zmp_offset_x", "step_position_change_x", "step_time_change", "hip_accel_cmd_pitch"):
        np.testing.assert_allclose(r[ch], all_strategies[ch], rtol=0, atol=1e-8, err_msg=ch)


def test_time_budget_key_and_status(recording):
    """controller.time_budget: 0 (off) by default, validated, and a 1 ns budget (smaller than one QP)
    gives time_budget_exceeded with a command inside its bounds on a cold pushed problem."""
    assert _params({"controller": {"type": "nmpc"}}).time_budget == 0.0
    assert _params({"controller": {"type": "nmpc", "time_budget": 2e-4}}).time_budget == 2e-4
    with pytest.raises(ScenarioError, match=r"controller.time_budget: must be in \[0, 1\] s"):
        _params({"controller": {"type": "nmpc", "time_budget": 2.0}})
    problems, _, _ = recording
    budget, free = NMPC(time_budget=1e-9), NMPC()
    statuses = set()
    for problem in problems[::10]:
        budget.reset()
        free.reset()
        a, b = budget.solve(problem), free.solve(problem)
        statuses.add(a.status)
        assert a.status in ("ok", "time_budget_exceeded")
        assert a.sqp_iterations == 1 and a.qp_iterations == 1
        assert np.all(a.lower_vector <= a.vector + 1e-12) and np.all(a.vector <= a.upper_vector + 1e-12)
        assert np.all(np.isfinite(a.vector))
        assert b.status in ("ok", "iteration_cap")
    assert "time_budget_exceeded" in statuses
    assert NMPC(time_budget=1e-9).describe()["time_budget_s"] == 1e-9


def test_predictive_prepare_key_walks_and_recovers():
    """controller.predictive_prepare (opt-in) is a TOML key; the pushed short walk is recovered."""
    assert _params({"controller": {"type": "nmpc"}}).predictive_prepare is False
    with pytest.raises(ScenarioError, match="controller.predictive_prepare: must be true or false"):
        _params({"controller": {"type": "nmpc", "predictive_prepare": 1}})
    r = simulate({**SHORT, "controller": {"type": "nmpc", "predictive_prepare": True}})
    assert r.recovered
    assert NMPC(predictive_prepare=True).describe()["predictive_prepare"] is True


def test_disturbance_feedforward_keys_reach_the_parameters_and_are_off_by_default():
    p = _params({"controller": {"type": "nmpc"}})
    assert (p.disturbance_stages, p.disturbance_filter_time) == (0, 0.0)
    p = _params({"controller": {"type": "nmpc", "disturbance_stages": 1, "disturbance_filter_time": 0.02}})
    assert (p.disturbance_stages, p.disturbance_filter_time) == (1, 0.02)
    assert p.validate() == ""
    assert config.describe(p)["disturbance_filter_time"] == 0.02
    q = _core.NmpcParameters()
    q.disturbance_filter_time = 1.5
    assert q.validate() == "controller.disturbance_filter_time: must be in [0, 1] s, got 1.5"
    with pytest.raises(dcmpc.ScenarioError, match="disturbance_filter_time"):
        _params({"controller": {"type": "nmpc", "disturbance_filter_time": -0.1}})


def test_adapted_offset_key_reaches_the_parameters_is_off_by_default_and_is_validated():
    assert _params({"controller": {"type": "nmpc"}}).adapted_offset == 0
    p = _params({"controller": {"type": "nmpc", "adapted_offset": 2}})
    assert p.adapted_offset == 2 and p.validate() == ""
    assert config.describe(p)["adapted_offset"] == 2
    q = _core.NmpcParameters()
    q.adapted_offset = 3
    assert q.validate().startswith("controller.adapted_offset: must be in [0, 2]")
    q.adapted_offset, q.lookahead_steps = 1, 1
    assert q.validate().startswith("controller.adapted_offset: needs lookahead_steps = 0")
    with pytest.raises(dcmpc.ScenarioError, match="adapted_offset"):
        _params({"controller": {"type": "nmpc", "adapted_offset": -1}})
    assert _params({"controller": {"type": "nmpc", "adapted_offset": 1, "lookahead_steps": 1}}).validate().startswith(
        "controller.adapted_offset: needs lookahead_steps = 0")
    r = simulate({**SHORT, "controller": {"type": "nmpc", "adapted_offset": 1}})
    assert r.recovered


def test_recorded_problems_carry_the_disturbance_estimate_and_solve_plans_with_it():
    """record_problems keeps the NMPC's disturbance estimate (disturbance_stages > 0) with each problem;
    NMPC.solve plans with it (the plan's first-stage command differs from the same problem without it)."""
    from dcmpc import NMPC, record_problems
    scenario = {"controller": {"type": "nmpc", "disturbance_stages": 1},
                "push": {"force": [0.0, 320.0], "step": 2, "time": 0.1, "duration": 0.05}}
    problems = record_problems(scenario, every=1).problems
    assert all("disturbance_estimate" in q for q in problems)
    pushed = [q for q in problems if np.abs(q["disturbance_estimate"]).max() > 1e-2]
    assert len(pushed) >= 40  # the pushed ticks
    mpc = NMPC("flat-foot", disturbance_stages=1)
    q = pushed[len(pushed) // 2]
    with_estimate = mpc.solve(q)
    mpc.reset()
    without = mpc.solve({k: v for k, v in q.items() if k != "disturbance_estimate"})
    assert np.abs(with_estimate.vector[:11] - without.vector[:11]).max() > 1e-3
    assert "disturbance_estimate" not in record_problems({"controller": {"type": "nmpc"}}, every=500).problems[0]
