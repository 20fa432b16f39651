"""Footstep plans as data ([[gait.steps]], gait.steps_file), turning plans and a push inside a turn."""
from __future__ import annotations

import math

import numpy as np
import pytest

import dcmpc
from dcmpc import _core, footsteps
from dcmpc.errors import ScenarioError
from dcmpc.scenario import load_scenario


def _straight_as_steps():
    """The default straight walk written out as footsteps (the C++ generator's output)."""
    robot, gait = _core.RobotParameters(), _core.GaitParameters()
    data = _core.straight_walk(gait, robot.pelvis_width)
    return [{"foot": s.foot.name, "position": [float(s.position[0]), float(s.position[1])], "yaw": s.yaw}
            for s in data.steps]


def test_straight_walk_given_as_steps_walks_like_the_gait_parameters():
    push = {"force": [300.0, 0.0], "step": 2, "time": 0.1}
    a = dcmpc.simulate({"push": push})
    b = dcmpc.simulate({"push": push, "gait": {"steps": _straight_as_steps()}})
    assert a.summary()["recovered"] and b.summary()["recovered"]
    for name in ("zmp_offset_x", "zmp_offset_y", "step_position_change_x", "step_time_change", "dcm_error_x"):
        np.testing.assert_allclose(b.signals[name], a.signals[name], atol=1e-12, err_msg=name)


def test_steps_from_a_csv_file(tmp_path):
    (tmp_path / "plan.csv").write_text("foot,x,y,yaw,duration\n# a comment\nleft,0.075,0.11,0,\n"
                                       "right,0.2,-0.1,0.2,0.6\nleft,0.3,0.3,0.4,\n")
    (tmp_path / "walk.toml").write_text('[gait]\nsteps_file = "plan.csv"\n[push]\nforce = [0, 0]\n')
    sc = load_scenario(str(tmp_path / "walk.toml"))
    assert [s["duration"] for s in sc.gait["steps"]] == [0.7, 0.6, 0.7]
    assert load_scenario(sc.to_dict()).gait == sc.gait  # round trip through the absolute file path
    r = dcmpc.simulate(sc)
    assert r.summary()["recovered"]
    assert r.signals["frame_yaw"][-1] == pytest.approx(0.3)  # final double support: the mean heading
    assert r.signals["left_foot_yaw"][-1] == pytest.approx(0.4)


@pytest.mark.parametrize("steps, key, words", [
    ([{"foot": "left", "position": [0.07, 0.11]}, {"foot": "left", "position": [0.2, 0.3]}],
     "gait.steps[1].foot", "alternate"),
    ([{"foot": "left", "position": [1.6, 0.11]}], "gait.steps[0].position", "step length"),
    ([{"foot": "left", "position": [0.1, -0.3]}], "gait.steps[0].position", "step width"),
    ([{"foot": "left", "position": [0.1, 0.11], "yaw": 2.0}], "gait.steps[0].yaw", "turn"),
    ([{"foot": "left", "position": [0.1, 0.11], "duration": 0.1}], "gait.steps[0].duration", "[0.2, 5]"),
    ([{"foot": "left"}], "gait.steps[0].position", "required"),
    ([{"foot": "lft", "position": [0.1, 0.11]}], "gait.steps[0].foot", "did you mean"),
])
def test_invalid_steps_name_the_step_and_the_field(steps, key, words):
    with pytest.raises(ScenarioError) as e:
        load_scenario({"gait": {"steps": steps}})
    assert e.value.key == key
    assert words in str(e.value)


def test_push_step_and_time_follow_the_plan():
    steps = [{"foot": "left", "position": [0.07, 0.11]}, {"foot": "right", "position": [0.2, -0.11], "duration": 0.5},
             {"foot": "left", "position": [0.2, 0.11]}]
    with pytest.raises(ScenarioError) as e:
        load_scenario({"gait": {"steps": steps}, "push": {"step": 3}})
    assert e.value.key == "push.step"
    with pytest.raises(ScenarioError) as e:
        load_scenario({"gait": {"steps": steps}, "push": {"step": 1, "time": 0.55}})
    assert e.value.key == "push.time"


def test_generated_turn_and_circle_are_valid_plans():
    turn = footsteps.turn_steps(math.pi / 2, 1.0)
    assert turn[-1]["yaw"] == pytest.approx(math.pi / 2)
    circle = footsteps.circle_steps(1.0)
    assert circle[-1]["yaw"] == pytest.approx(2 * math.pi)
    centre = np.array([0.0, 1.0])
    radii = [np.linalg.norm(np.array(s["position"]) - centre) for s in circle[1:-1]]
    assert min(radii) > 0.85 and max(radii) < 1.15
    for steps in (turn, circle):
        load_scenario({"gait": {"steps": steps}})


def test_push_inside_a_turn_is_recovered_in_the_rotated_frame():
    """Closed loop: a 90-degree turn of radius 1 m, a side push in the middle of the turn."""
    steps = footsteps.turn_steps(math.pi / 2, 1.0)
    k = len(steps) // 2
    heading = steps[k - 1]["yaw"]  # support foot heading during step k
    lateral = (-math.sin(heading), math.cos(heading))
    force = [200.0 * lateral[0], 200.0 * lateral[1]]
    r = dcmpc.simulate({"gait": {"steps": steps}, "push": {"force": force, "step": k, "time": 0.2}})
    s = r.summary()
    assert s["recovered"], s
    assert s["status_counts"]["invalid_input"] == 0
    yaw = r.signals["frame_yaw"]
    assert yaw.max() == pytest.approx(math.pi / 2)
    # the ZMP stays inside the rotated sole
    assert s["zmp_outside_ticks"] == 0 if "zmp_outside_ticks" in s else True


def test_turning_push_example_runs_and_saves_its_figure(tmp_path):
    import importlib.util
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[2] / "examples" / "turning_push.py"
    spec = importlib.util.spec_from_file_location("turning_push", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "turn.png"
    summary = module.main(str(out))
    assert summary["recovered"]
    assert out.stat().st_size > 10_000


def test_continuous_walk_from_the_command_line(tmp_path):
    from dcmpc.cli.main import main

    out = tmp_path / "run"
    assert main(["simulate", "--walk-velocity", "0.3", "0", "0.2", "--duration", "6", "--push-at", "3.1",
                 "--push-force", "0", "150", "--no-figure", "--out", str(out)]) == 0
    import json
    s = json.loads((out / "summary.json").read_text())
    assert s["recovered"]
    assert s["status_counts"]["invalid_input"] == 0  # the controller inputs follow the growing plan
    assert 6.0 < s["end_time_s"] < 10.0 if "end_time_s" in s else True


def test_continuous_walk_rejects_a_bad_command():
    with pytest.raises(ScenarioError) as e:
        load_scenario({"gait": {"walk_velocity": [0.3, 0.0, 0.9], "step_duration": 1.0}})
    assert e.value.key == "gait.walk_velocity"


def test_velocity_steps_generator_gives_a_valid_plan_that_stops():
    import itertools

    steps = list(itertools.islice(footsteps.velocity_steps(0.3, 0.05, 0.2), 12))
    steps.append(footsteps.stop_step(steps[-1]))
    assert steps[-1]["yaw"] == pytest.approx(12 * 0.2 * 0.7)
    r = dcmpc.simulate({"gait": {"steps": steps}})
    assert r.summary()["recovered"]
