"""Scenario loading and validation at the API level (no simulation)."""
import math

import numpy as np
import pytest

import dcmpc
from dcmpc import ScenarioError, _core, load_scenario


def test_defaults_match_the_cpp_structs():
    core = load_scenario().core_parameters()
    ref_robot, ref_gait, ref_push, ref_settings = (_core.RobotParameters(), _core.GaitParameters(),
                                                   _core.PushParameters(), _core.LoopSettings())
    for k in ("mass", "com_height", "gravity", "inertia_roll", "inertia_pitch", "foot_length", "foot_width",
              "pelvis_width"):
        assert getattr(core.robot, k) == pytest.approx(getattr(ref_robot, k)), k
    for k in ("angle_min", "angle_max", "velocity_max", "accel_max"):
        np.testing.assert_allclose(getattr(core.robot.torso, k), getattr(ref_robot.torso, k), err_msg=k)
    assert (core.robot.torso.return_kp, core.robot.torso.return_kd) == (ref_robot.torso.return_kp,
                                                                        ref_robot.torso.return_kd)
    for k in ("number_of_steps", "step_length", "step_width", "step_duration", "first_swing_left"):
        assert getattr(core.gait, k) == getattr(ref_gait, k), k
    np.testing.assert_array_equal(core.gait.origin, ref_gait.origin)
    (push,) = core.pushes
    np.testing.assert_array_equal(push.force, ref_push.force)
    assert (push.step, push.time_in_phase, push.duration) == (ref_push.step, ref_push.time_in_phase, ref_push.duration)
    for k in ("tick", "control_period", "horizon_stage_time", "preview_time", "preview_error_weight",
              "preview_jerk_weight", "integrator_scale", "carry_step_change_over_touchdown", "torso_return_pd",
              "fall_dcm_error", "final_stance_over_feet", "retimed_reference"):
        assert getattr(core.settings, k) == getattr(ref_settings, k), k
    assert core.robot.validate() == "" and core.gait.validate() == "" and core.settings.validate() == ""


def test_retimed_reference_reaches_the_loop_settings():
    assert load_scenario().core_parameters().settings.retimed_reference is False
    core = load_scenario({"simulation": {"retimed_reference": True}}).core_parameters()
    assert core.settings.retimed_reference is True
    with pytest.raises(ScenarioError, match="retimed_reference"):
        load_scenario({"simulation": {"retimed_reference": 1.5}})


def test_default_controller_is_the_nmpc_with_the_flat_foot_preset():
    sc = load_scenario()
    flat_foot = load_scenario({"controller": {"type": "nmpc", "preset": "flat-foot"}})
    assert sc.controller == flat_foot.controller
    assert (sc.controller["type"], sc.controller["preset"], sc.controller["variant"]) == ("nmpc", "flat-foot",
                                                                                          "consistent")
    ref = _core.AnkleParameters()  # the ankle controller still takes the C++ defaults
    assert load_scenario({"controller": {"type": "ankle"}}).controller == {
        "type": "ankle", "law": "deadbeat", "gain": ref.gain, "min_remaining_time": ref.min_remaining_time}


def test_resolved_dict_round_trips_and_is_plain_data():
    sc = load_scenario({"gait": {"origin": [1.0, 0.5]}, "push": {"force": [0, 120]}})
    resolved = sc.to_dict()
    assert list(resolved) == ["robot", "gait", "push", "controller", "simulation"]
    assert resolved["gait"]["origin"] == [1.0, 0.5]
    assert resolved["robot"]["torso"]["accel_max"] == pytest.approx([math.radians(1000)] * 2)
    assert load_scenario(resolved) == sc


def test_toml_file_and_dict_give_the_same_scenario(write):
    path = write("s.toml", """
        [robot]
        mass = 50
        [robot.torso]
        return_kp = 8.0
        [gait]
        first_swing = "right"
        [push]
        force = [0.0, -150.0]
        step = 3
        time = 0.2
        [controller]
        type = "ankle"
        law = "proportional"
        gain = 4
    """)
    from_file = load_scenario(path)
    from_dict = load_scenario({"robot": {"mass": 50, "torso": {"return_kp": 8.0}}, "gait": {"first_swing": "right"},
                               "push": {"force": [0.0, -150.0], "step": 3, "time": 0.2},
                               "controller": {"type": "ankle", "law": "proportional", "gain": 4}})
    assert from_file.to_dict() == from_dict.to_dict()
    assert from_file.source == path
    assert from_file.robot["mass"] == 50.0 and isinstance(from_file.robot["mass"], float)


def test_overrides_win_and_controller_change_drops_other_keys():
    base = load_scenario({"controller": {"type": "ankle", "gain": 5.0}, "push": {"duration": 0.1}})
    same = base.replace({"controller.type": "ankle", "push.force": [50, 0]})
    assert same.controller["gain"] == 5.0 and same.push["force"] == (50.0, 0.0) and same.push["duration"] == 0.1
    other = base.replace({"controller.type": "none"})
    assert other.controller == {"type": "none"}


def test_profile_override_replaces_rectangular_push(push_csv):
    sc = load_scenario({"push": {"force": [10, 0], "duration": 0.2}}, {"push.profile": push_csv})
    assert sc.push == {"step": 2, "time": 0.0, "profile": push_csv}
    back = sc.replace({"push.force": [30, 0]})
    assert back.profile is None and back.push["force"] == (30.0, 0.0) and back.push["duration"] == 0.05


def test_profile_path_is_relative_to_the_toml_file(tmp_path, push_csv, write, monkeypatch):
    path = write("walk.toml", '[push]\nprofile = "push.csv"\n')
    monkeypatch.chdir("/")
    sc = load_scenario(path)
    assert sc.profile.path == push_csv and sc.profile.fx == (0.0, 400.0, 0.0)
    assert sc.profile.impulse() == pytest.approx((10.0, 0.0))


@pytest.mark.parametrize("tables, key, expected", [
    ({"gait": {"step_duration": -1.0}}, "gait.step_duration", "gait.step_duration: must be in [0.2, 5] s, got -1.0"),
    ({"gait": {"step_duration": math.nan}}, "gait.step_duration", "[0.2, 5] s, got nan"),
    ({"gait": {"step_length": math.inf}}, "gait.step_length", "[-1, 1] m, got inf"),
    ({"gait": {"origin": [1.0, math.nan]}}, "gait.origin", "each in [-1e6, 1e6]"),
    ({"gait": {"number_of_steps": 8.0}}, "gait.number_of_steps", "must be an integer in [2, 200], got float 8.0"),
    ({"gait": {"first_swing": "lft"}}, "gait.first_swing", "did you mean 'left'?"),
    ({"robot": {"mass": "44"}}, "robot.mass", "must be a number in [0.1, 1000] kg, got string '44'"),
    ({"robot": {"mass": True}}, "robot.mass", "got boolean"),
    ({"robot": {"torso": {"accel_max": [1.0, 2000.0]}}}, "robot.torso.accel_max", "[roll, pitch] in rad/s^2"),
    ({"robot": {"torso": {"angle_min": [0.1, -0.1]}}}, "robot.torso.angle_min", "each in [-1.5708, 0]"),
    ({"robot": 5}, "robot", "must be a table, got integer"),
    ({"push": {"step": 9}}, "push.step", "must be in [0, 8]"),
    ({"gait": {"number_of_steps": 4}, "push": {"step": 5}}, "push.step", "must be in [0, 4]"),
    ({"push": {"step": -1}}, "push.step", "must be in [0, 8]"),
    ({"push": {"time": -0.1}}, "push.time", "must be in [0, 0.7) s, got -0.1"),
    ({"push": {"time": 0.7}}, "push.time", "must be in [0, 0.7) s, got 0.7"),
    ({"push": {"duration": -0.05}}, "push.duration", "must be in [0, 10] s, got -0.05"),
    ({"push": {"force": [math.inf, 0]}}, "push.force", "magnitude <= 1e5 N"),
    ({"push": {"force": [2e5, 0]}}, "push.force", "magnitude <= 1e5 N"),
    ({"push": {"force": [1, 2, 3]}}, "push.force", "must be an array of 2 numbers"),
    ({"push": {"force": [1, 0], "profile": "p.csv"}}, "push.profile", "cannot be combined with push.force"),
    ({"controller": {"type": "nmpcc"}}, "controller.type", 'must be one of "none", "ankle"'),
    ({"controller": {"law": "deadbeet"}}, "controller.law", "did you mean 'deadbeat'?"),
    ({"controller": {"gain": -1}}, "controller.gain", "must be in [0, 100], got -1.0"),
    ({"controller": {"type": "none", "gain": 3}}, "controller.gain", "not a key of controller type 'none'"),
    ({"simulation": {"tick": 0}}, "simulation.tick", "[0.0001, 0.01] s"),
    ({"simulation": {"control_period": 0.0015}}, "simulation.control_period", "whole multiple of simulation.tick"),
    ({"simulation": {"tick": 0.002, "control_period": 0.001}}, "simulation.control_period", "[0.002, 0.05] s"),
    ({"simulation": {"horizon_stage_time": 0.15}}, "simulation.horizon_stage_time", "[0.001, 0.1] s"),
    ({"simulation": {"preview_time": 0.01}}, "simulation.preview_time", "[0.025, 10] s"),
    ({"simulation": {"integrator_scale": 2.0}}, "simulation.integrator_scale", "-1 (automatic"),
    ({"simulation": {"preview_jerk_weight": 0.0}}, "simulation.preview_jerk_weight", "[1e-08, 1e6]"),
    ({"simulation": {"torso_return_pd": 1}}, "simulation.torso_return_pd", "must be true or false"),
    ({"simulation": {"tick": 1e-4, "control_period": 1e-4}, "gait": {"number_of_steps": 200, "step_duration": 5.0}},
     "simulation.tick", "too fine for this walk"),
])
def test_bad_values_raise_one_line_scenario_errors(tables, key, expected):
    with pytest.raises(ScenarioError) as info:
        load_scenario(tables)
    message = str(info.value)
    assert info.value.key == key
    assert message.startswith(key + ": ")
    assert expected in message
    assert "\n" not in message
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("tables, key, suggestion", [
    ({"gait": {"step_lenght": 0.1}}, "gait.step_lenght", "did you mean 'step_length'?"),
    ({"gaiy": {}}, "gaiy", "did you mean 'gait'?"),
    ({"robot": {"torso": {"acel_max": [1, 1]}}}, "robot.torso.acel_max", "did you mean 'accel_max'?"),
    ({"simulation": {"tik": 0.001}}, "simulation.tik", "did you mean 'tick'?"),
    ({"controller": {"type": "ankle", "min_remaining": 0.1}}, "controller.min_remaining",
     "did you mean 'min_remaining_time'?"),
    ({"controller": {"horizn": 20}}, "controller.horizn", "did you mean 'horizon'?"),
    ({"push": {"zzz": 1}}, "push.zzz", "valid: force, step, time, duration, profile"),
])
def test_unknown_keys_suggest_the_closest_valid_key(tables, key, suggestion):
    with pytest.raises(ScenarioError, match="unknown") as info:
        load_scenario(tables)
    assert info.value.key == key and suggestion in str(info.value)


def test_file_errors_name_the_file(tmp_path, write):
    with pytest.raises(ScenarioError, match="file not found: .*missing.toml"):
        load_scenario(str(tmp_path / "missing.toml"))
    bad = write("bad.toml", "[gait]\nstep_duration = \n")
    with pytest.raises(ScenarioError, match=r"bad.toml: invalid TOML: .*line 2"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="must be a TOML file path"):
        load_scenario(42)


def test_zero_push_means_no_push_in_cpp():
    assert load_scenario({"push": {"force": [0, 0]}}).core_parameters().pushes == []
    assert load_scenario({"push": {"duration": 0}}).core_parameters().pushes == []


def test_public_api():
    for name in ("simulate", "Result", "Scenario", "load_scenario", "ScenarioError", "__version__"):
        assert hasattr(dcmpc, name)
    assert issubclass(dcmpc.ScenarioError, ValueError)


def test_replace_keeps_a_relative_profile_of_a_dict_source(tmp_path, push_csv, monkeypatch):
    sc = load_scenario({"push": {"profile": "push.csv"}}, base_dir=str(tmp_path))
    monkeypatch.chdir("/")
    moved = sc.replace({"push.step": 3})
    assert moved.push["profile"] == push_csv and moved.push["step"] == 3


def test_unknown_keys_with_newlines_or_huge_names_give_one_short_line():
    for key in ("step_length\nx", "a" * 10**6):
        with pytest.raises(ScenarioError) as info:
            load_scenario({"gait": {key: 1.0}})
        assert "\n" not in str(info.value) and len(str(info.value)) < 600


def test_fullbody_table_names_the_body():
    from dcmpc import ScenarioError, load_scenario

    default = load_scenario(None)
    assert default.fullbody is None and default.fullbody_robot == "gazelle-like" and "fullbody" not in default.to_dict()
    g1 = load_scenario({"fullbody": {"robot": "g1"}})
    assert g1.fullbody_robot == "g1" and load_scenario(g1.to_dict()) == g1
    assert load_scenario(None, {"fullbody.robot": "talos"}).fullbody_robot == "talos"
    assert load_scenario({"fullbody": {"robot": "gazelle-like"}}) == default
    with pytest.raises(ScenarioError, match=r"fullbody\.robot: must be one of .*got 'g2'"):
        load_scenario({"fullbody": {"robot": "g2"}})
