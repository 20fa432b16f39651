"""Table I presets: packaged data files, validation, precedence, and one short pushed walk each."""
import os

import numpy as np
import pytest

from dcmpc import ScenarioError, _core, load_scenario, presets, simulate
from dcmpc.controllers.nmpc import config

TABLE_I = ["flat-foot", "point-foot", "fig5-ankle", "fig5-hip", "fig5-step-position", "fig5-step-timing", "experiment"]
#: a shortened gait (6 phases, 4.2 s) pushed at step 1, to keep the walks at about 1 s each
SHORT = {"gait": {"number_of_steps": 3}, "push": {"force": [200.0, 0.0], "step": 1, "time": 0.0, "duration": 0.05}}

#: Table I: (w_xi_x, w_xi_y, w_pc_x, w_pc_y, w_du_x, w_du_y, w_db_x, w_db_y, w_dT, w_pitch, w_roll)
TABLE_I_WEIGHTS = {
    "flat-foot": (1, 1, 10, 50, 1, 1e2, 1e3, 1e3, 1e2, 1e-2, 1e-1),
    "point-foot": (10, 10, None, None, 1, 10, 1e5, 1e5, 1e2, 1e-1, 1e-1),
    "fig5-ankle": (10, 1, 1, 50, 10, 1e2, 1e2, 1e3, 10, 10, 1e-1),
    "fig5-hip": (10, 1, 50, 50, 10, 1e2, 1e2, 1e3, 10, 1e-3, 1e-1),
    "fig5-step-position": (10, 1, 5e2, 50, 1e-1, 1e2, 1e2, 1e3, 10, 10, 1e-1),
    "fig5-step-timing": (10, 1, 2e2, 50, 10, 1e2, 1e2, 1e3, 1, 10, 1e-1),
    "experiment": (1, 1, 1, 1, 10, 10, 1e3, 1e3, 1e2, None, None),
}


def _nmpc(preset, **extra):
    return load_scenario({"controller": {"type": "nmpc", "preset": preset, **extra}})


def test_every_table_i_row_is_a_packaged_file():
    assert presets.names()[:len(TABLE_I)] == tuple(TABLE_I)
    # not Table I rows (docs/gap.md)
    assert presets.names()[len(TABLE_I):] == ("flat-foot-capture", "flat-foot-dominant", "flat-foot-tuned")
    for name in TABLE_I:  # the tests import the installed package, so this checks the wheel
        assert os.path.isfile(presets.path(name)), presets.path(name)
        assert config.load_preset(name).description
    assert config.KEYS["preset"].default == "flat-foot"


@pytest.mark.parametrize("name", TABLE_I)
def test_weights_follow_table_i(name):
    p = config.describe(config.parameters(_nmpc(name).controller, _core.RobotParameters(), _core.LoopSettings()))
    w = p["weights"]
    got = (*w["dcm_error"], *w["zmp_offset"], *w["step_position"], *w["dcm_offset"], w["step_time"],
           w["hip"][1], w["hip"][0])  # NmpcWeights.hip is (roll, pitch)
    for value, expected in zip(got, TABLE_I_WEIGHTS[name]):
        if expected is not None:  # "-" in Table I
            assert value == pytest.approx(expected)
    assert all(v > 0 for v in got)


def test_table_i_parameters_and_paper_text():
    flat = _nmpc("flat-foot")
    assert (flat.robot["foot_length"], flat.robot["foot_width"]) == (0.18, 0.13)
    assert flat.controller["horizon"] == 15
    lim = flat.controller["limits"]
    assert lim["step_position_change_max"] == (0.3, 0.2) and lim["foot_speed_max"] == (0.7, 0.6)
    assert (lim["step_time_change_min"], lim["step_time_change_max"]) == (-0.2, 0.0)
    assert lim["hip_accel_max"] == pytest.approx((np.radians(1000),) * 2)
    assert _nmpc("fig5-step-position").controller["limits"]["foot_speed_max"] == (2.0, 0.6)
    point = _nmpc("point-foot")
    assert (point.robot["foot_length"], point.robot["foot_width"]) == (0.0, 0.0)
    assert point.controller["limits"]["zmp_offset_max"] == (0.0, 0.0)
    exp = _nmpc("experiment")
    assert exp.controller["horizon"] == 10 and exp.simulation["control_period"] == 0.002
    assert (exp.robot["foot_length"], exp.robot["foot_width"]) == (0.16, 0.10)
    assert exp.controller["limits"]["hip_accel_max"] == (0.0, 0.0)
    assert (exp.controller["limits"]["step_time_change_min"], exp.controller["limits"]["step_time_change_max"]) \
        == (-0.05, 0.05)


def test_precedence_defaults_preset_file_flags(write):
    assert load_scenario({"controller": {"type": "nmpc", "preset": "experiment"}}).robot["foot_length"] == 0.16
    path = write("walk.toml", """
        [robot]
        foot_length = 0.2
        [controller]
        type = "nmpc"
        preset = "experiment"
        horizon = 12
    """)
    sc = load_scenario(path)
    assert sc.robot["foot_length"] == 0.2          # file > preset
    assert sc.robot["foot_width"] == 0.10          # preset > defaults
    assert sc.controller["horizon"] == 12
    assert sc.simulation["control_period"] == 0.002
    flags = load_scenario(path, {"controller.horizon": 8, "controller.preset": "flat-foot"})
    assert flags.controller["horizon"] == 8        # flags > file
    assert flags.robot["foot_width"] == 0.13 and flags.simulation["control_period"] == 0.001
    # replace() starts from the given tables, so a new preset brings its own values
    assert sc.replace({"controller.preset": "point-foot"}).robot["foot_width"] == 0.0
    assert load_scenario(sc.to_dict()).to_dict() == sc.to_dict()


def test_zmp_limit_comes_from_the_robot_unless_the_preset_says_otherwise():
    sc = load_scenario({"robot": {"foot_length": 0.2, "foot_width": 0.1}, "controller": {"type": "nmpc"}})
    core = sc.core_parameters()
    p = config.parameters(sc.controller, core.robot, core.settings)
    np.testing.assert_allclose(p.limits.zmp_offset_max, [0.1, 0.05])
    sc = load_scenario({"robot": {"foot_length": 0.2}, "controller": {"type": "nmpc", "preset": "point-foot"}})
    core = sc.core_parameters()
    np.testing.assert_array_equal(config.parameters(sc.controller, core.robot, core.settings).limits.zmp_offset_max,
                                  [0.0, 0.0])


def test_a_bad_preset_file_is_rejected_with_the_schema_messages(tmp_path, monkeypatch):
    monkeypatch.setattr(presets, "PRESET_DIR", str(tmp_path))
    config.load_preset.cache_clear()
    try:
        (tmp_path / "typo.toml").write_text('description = "x"\n[controller.weights]\nzmp_ofset = [1.0, 1.0]\n')
        with pytest.raises(ScenarioError, match=r"controller.weights.zmp_ofset: unknown key; did you mean "
                                                r"'zmp_offset'\? \(in preset 'typo'"):
            config.load_preset("typo")
        (tmp_path / "range.toml").write_text("[controller.limits]\nstep_time_change_max = -1.0\n")
        with pytest.raises(ScenarioError, match=r"controller.limits.step_time_change_max: must be 0 \(no longer steps\) or in \[0.0001, 5\] s"):
            config.load_preset("range")
        (tmp_path / "push.toml").write_text("[push]\nforce = [100.0, 0.0]\n")
        with pytest.raises(ScenarioError, match=r"a preset may only contain .*\(the push belongs to the scenario\)"):
            config.load_preset("push")
        (tmp_path / "gait.toml").write_text("[gait]\nstep_lenght = 0.1\n")  # [gait] is allowed, checked by its schema
        with pytest.raises(ScenarioError, match=r"gait.step_lenght: unknown key; did you mean 'step_length'\?"):
            config.load_preset("gait")
        (tmp_path / "type.toml").write_text('[controller]\ntype = "ankle"\n')
        with pytest.raises(ScenarioError, match="controller.type: cannot be set by a preset"):
            config.load_preset("type")
    finally:
        config.load_preset.cache_clear()


def test_unknown_preset_gets_a_suggestion():
    with pytest.raises(ScenarioError, match=r"controller.preset: must be one of .*got 'flat-fot'; did you mean "
                                            r"'flat-foot'\?"):
        load_scenario({"controller": {"type": "nmpc", "preset": "flat-fot"}})


# ------------------------------------------------------------------------------ closed loop


#: The point foot gets half the push: 200 N at step 1 of this 3-step walk needs a large change of its
#: last step, and the final stance's reference ZMP moves with the whole change (the plan shifts every
#: later foothold), i.e. onto the front foot: with no foot around it the DCM sits on the edge of the
#: support region and diverges while the robot stands (not at rest: not recovered, dcmpc.verdict).
SHORT_PUSH_N = {"point-foot": 100.0}


@pytest.fixture(scope="module")
def preset_walks():
    return {name: simulate({**SHORT, "push": {**SHORT["push"], "force": [SHORT_PUSH_N.get(name, 200.0), 0.0]},
                            "controller": {"type": "nmpc", "preset": name}}) for name in TABLE_I}


@pytest.mark.parametrize("name", TABLE_I)
def test_each_preset_recovers_a_short_pushed_walk(preset_walks, name):
    r = preset_walks[name]
    s = r.summary()
    assert s["recovered"], (name, r.outcome())
    assert s["preset"] == name and s["controller"] == "nmpc"
    assert s["push_start_time_s"] is not None and s["applied_impulse_Ns"][0] > 0.045 * SHORT_PUSH_N.get(name, 200.0)
    assert s["status_counts"]["qp_failure"] == 0 and s["status_counts"]["invalid_input"] == 0
    assert s["nmpc_parameters"]["horizon"] == (10 if name == "experiment" else 15)


def test_point_foot_never_commands_a_control_zmp_in_single_support(preset_walks):
    r = preset_walks["point-foot"]
    single = r.support != 0
    assert np.all(r.zmp_offset_x[single] == 0.0) and np.all(r.zmp_offset_y[single] == 0.0)
    # in double support the centre of pressure moves between the two point feet, nowhere else
    double = ~single
    assert np.abs(r.zmp_offset_y[double]).max() > 0.01
    assert np.all(np.abs(r.zmp_offset_y[double]) <= 0.5 * r.scenario.robot["pelvis_width"] + 1e-9)
    # ... and recovers with the other strategies instead
    assert np.abs(r.hip_accel_cmd_pitch).max() > 1.0 and np.abs(r.step_position_change_x).max() > 0.05
    assert np.abs(preset_walks["flat-foot"].zmp_offset_x).max() > 0.01  # the check can fail


def test_fig5_presets_select_their_strategy(preset_walks):
    """Fig. 5: the weights pick the strategy (same push for all)."""
    hip = {n: np.abs(r.hip_accel_cmd_pitch).max() for n, r in preset_walks.items()}
    step = {n: np.abs(r.step_position_change_x).max() for n, r in preset_walks.items()}
    timing = {n: -r.step_time_change.min() for n, r in preset_walks.items()}
    assert hip["fig5-hip"] > 10.0 > 1.0 > hip["fig5-ankle"]
    assert step["fig5-step-position"] > 0.2 > 0.05 > step["fig5-ankle"]
    assert timing["fig5-step-timing"] > 0.1 > 0.02 > timing["fig5-ankle"]
    assert hip["experiment"] == 0.0  # hip bounds 0 on the robot


def test_the_capture_preset_is_the_tuned_weights_with_the_terminal_capture_condition():
    tuned, capture = _nmpc("flat-foot-tuned").controller, _nmpc("flat-foot-capture").controller
    assert capture["weights"] == tuned["weights"] and capture["limits"] == tuned["limits"]
    assert _nmpc("flat-foot-capture").robot == _nmpc("flat-foot").robot  # same robot: the same ceiling
    assert (capture["terminal_capture"], capture["terminal_capture_stages"]) == (True, 15)
    assert (tuned["terminal_capture"], _nmpc("flat-foot").controller["terminal_capture"]) == (False, False)


def test_the_tuned_preset_changes_only_two_weights_of_flat_foot():
    flat, tuned = _nmpc("flat-foot").controller, _nmpc("flat-foot-tuned").controller
    assert tuned["limits"] == flat["limits"] and tuned["horizon"] == flat["horizon"]
    assert _nmpc("flat-foot-tuned").robot == _nmpc("flat-foot").robot  # same robot: the same ceiling
    changed = {k for k in flat["weights"] if flat["weights"][k] != tuned["weights"][k]}
    assert changed == {"step_position", "dcm_offset"}
    assert tuned["weights"]["step_position"] == (1.0, 1.0) and tuned["weights"]["dcm_offset"] == (1e4, 1e4)


def test_the_dominant_preset_is_flat_foot_with_the_feedforward_and_the_retimed_reference():
    """flat-foot-dominant (docs/gap.md) differs from the Table I flat-foot preset in exactly two keys;
    flat-foot states the paper's values of both, so the Table I preset does not follow the defaults."""
    flat, dominant = _nmpc("flat-foot"), _nmpc("flat-foot-dominant")
    a, b = dict(flat.controller), dict(dominant.controller)
    assert a.pop("preset") == "flat-foot" and b.pop("preset") == "flat-foot-dominant"
    assert (a.pop("disturbance_stages"), b.pop("disturbance_stages")) == (0, 1)
    assert a == b
    assert flat.robot == dominant.robot and flat.gait == dominant.gait
    sa, sb = dict(flat.simulation), dict(dominant.simulation)
    assert (sa.pop("retimed_reference"), sb.pop("retimed_reference")) == (False, True)
    assert sa == sb
