"""max-push: the grid search, the API and the CLI (JSON fields, progress, one-line errors)."""
import json

import pytest

from dcmpc import ScenarioError, max_push, simulate
from dcmpc.experiments.max_push import search_grid, unit_direction

from conftest import run_cli


@pytest.mark.parametrize("threshold", [0, 1, 2, 7, 8, 9, 31, 47, 63, 64, 65, 499, 500])
def test_search_finds_the_largest_recovered_grid_point(threshold):
    calls = []

    def recovers(k):
        calls.append(k)
        return k <= threshold

    out = search_grid(recovers, start=8, cap=500)
    assert len(calls) == len(set(calls))  # no point twice
    assert [k for k, _ in out.trace] == calls
    if threshold >= 500:
        assert out.capped and out.largest_recovered == 500 and out.first_failing is None
    else:
        assert not out.capped and out.largest_recovered == threshold and out.first_failing == threshold + 1
    assert len(calls) <= 2 * 7 + 2  # doubling to 500 from 8, then bisection


@pytest.mark.parametrize("width", [2, 3, 5])
def test_wider_rounds_find_the_same_point_in_fewer_rounds(width):
    for threshold in [0, 1, 5, 8, 9, 63, 64, 200, 499, 500]:
        rounds = []

        def evaluate(points):
            rounds.append(points)
            assert len(points) <= width and len(set(points)) == len(points)
            return [k <= threshold for k in points]

        out = search_grid(None, start=8, cap=500, width=width, evaluate=evaluate)
        one = search_grid(lambda k: k <= threshold, start=8, cap=500)
        assert (out.largest_recovered, out.first_failing, out.capped) == (one.largest_recovered, one.first_failing,
                                                                          one.capped)
        assert len(rounds) <= len(one.trace)
        seen = [k for r in rounds for k in r]
        assert len(seen) == len(set(seen))


def test_search_rejects_a_bad_bracket():
    with pytest.raises(ValueError):
        search_grid(lambda k: True, start=0, cap=10)
    with pytest.raises(ValueError):
        search_grid(lambda k: True, start=1, cap=10, width=0)


def test_parallel_walks_give_the_same_maximum(ankle_forward):
    out = max_push(controller="ankle", direction=(1.0, 0.0), step=2, time_s=0.1, jobs=2)
    assert out["max_force_N"] == ankle_forward[0]["max_force_N"] and out["jobs"] == 2


def test_direction_is_normalised_and_must_be_nonzero():
    assert unit_direction([3.0, -4.0]) == pytest.approx((0.6, -0.8))
    with pytest.raises(ScenarioError, match=r"max_push.direction: must be a nonzero, finite vector"):
        unit_direction([0.0, 0.0])
    with pytest.raises(ScenarioError, match="max_push.direction"):
        unit_direction([float("nan"), 1.0])


@pytest.fixture(scope="module")
def ankle_forward():
    lines = []
    return max_push(controller="ankle", direction=(2.0, 0.0), step=2, time_s=0.1, progress=lines.append), lines


def test_api_result_is_the_edge_of_recovery(ankle_forward):
    out, lines = ankle_forward
    best = out["max_force_N"]
    assert best > 0 and best % 10 == 0 and out["first_failing_force_N"] == best + 10
    assert out["direction"] == [1.0, 0.0] and out["duration_s"] == 0.05 and out["resolution_N"] == 10.0
    assert out["nominal_impulse_Ns"] == pytest.approx(best * 0.05)
    assert out["applied_impulse_Ns"] == pytest.approx(best * 0.051)  # 51 ticks
    assert out["monotone_check"] == {"forces_N": [best + 10, best + 20], "fail": [True, True], "passed": True}
    assert out["evaluations"] == len(out["trace"]) == len(lines) and out["evaluations"] <= 12
    push = {"step": 2, "time": 0.1, "duration": 0.05}
    ankle = {"controller": {"type": "ankle"}}
    assert simulate({**ankle, "push": {**push, "force": [best, 0.0]}}).recovered
    assert not simulate({**ankle, "push": {**push, "force": [best + 10, 0.0]}}).recovered
    assert lines[0].startswith("max-push: walk 1: 80 N -> ")


def test_api_cap_is_reported():
    out = max_push(controller="ankle", direction=(1, 0), start=20, cap=40, check_monotone=False)
    assert out["capped"] and out["max_force_N"] == 40 and out["first_failing_force_N"] is None
    assert out["monotone_check"] is None


def test_cli_json_fields_for_nmpc(tmp_path, write):
    path = write("short.toml", """
        [gait]
        number_of_steps = 3
        [controller]
        type = "nmpc"
    """)
    proc = run_cli("max-push", path, "--direction", "0", "-1", "--step", "1", "--time", "0.2", "--duration", "0.04",
                   "--resolution", "40", "--start", "160", "--disable", "step-timing")
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    for key in ("max_force_N", "nominal_impulse_Ns", "applied_impulse_Ns", "controller", "preset", "variant", "disabled",
                "resolution_N", "direction", "step", "time_s", "duration_s", "evaluations", "wall_time_s",
                "first_failing_force_N", "monotone_check"):
        assert key in out, key
    assert (out["controller"], out["preset"], out["variant"], out["disabled"]) == ("nmpc", "flat-foot", "consistent",
                                                                                   ["step-timing"])
    assert (out["step"], out["time_s"], out["duration_s"], out["resolution_N"]) == (1, 0.2, 0.04, 40.0)
    assert out["direction"] == [0.0, -1.0] and out["max_force_N"] % 40 == 0 and out["max_force_N"] > 0
    assert out["nominal_impulse_Ns"] == pytest.approx(out["max_force_N"] * 0.04)
    assert out["applied_impulse_Ns"] == pytest.approx(out["max_force_N"] * 0.041)  # 41 ticks for 0.04 s
    assert out["scenario_file"] == path
    progress = proc.stderr.strip().splitlines()
    assert len(progress) == out["evaluations"] and all(line.startswith("max-push: walk ") for line in progress)
    quiet = run_cli("max-push", "--controller", "ankle", "--quiet", "--start", "200", "--cap", "200")
    assert quiet.returncode == 0 and quiet.stderr == "" and json.loads(quiet.stdout)["capped"] is True


BAD = [
    (["--controller", "nmpc", "--preset", "flat-fot"], "did you mean 'flat-foot'? (from --preset)"),
    (["--controller", "nmpc", "--variant", "paper"], "controller.variant: must be one of \"consistent\", "
                                                     "\"reference\""),
    (["--controller", "nmpc", "--disable", "ankel"], "controller.disable[0]: must be one of"),
    (["--push-direction", "0", "0"], "max_push.direction: must be a nonzero, finite vector [dx, dy] (it is normalised), "
                                     "got [0.0, 0.0] (from --push-direction)"),
    (["--direction", "0", "0"], "(from --push-direction)"),  # the old spelling, a hidden alias
    (["--resolution", "-10"], "max_push.resolution: must be in [0.01, 1000] N, got -10.0 (from --resolution)"),
    (["--resolution", "abc"], "max_push.resolution: must be a number"),
    (["--step", "99"], "push.step: must be in [0, 8]"),
    (["--push-duration", "0"], "push.duration: must be in (0, 10] s, got 0.0 (from --push-duration)"),
    (["--start", "100", "--cap", "50"], "max_push.cap: must be at least max_push.start"),
    (["--direction", "1"], "--direction: expected 2 arguments"),
    (["--jobs", "0"], "max_push.jobs: must be an integer in [1, 64], got 0 (from --jobs)"),
]


@pytest.mark.parametrize("args, expected", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_inputs_exit_2_with_one_line(args, expected):
    proc = run_cli("max-push", *args, "--quiet")
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert expected in lines[0], lines[0]
    assert proc.stdout == ""


def test_a_profile_push_in_the_scenario_is_replaced_by_the_rectangular_push(push_csv):
    out = max_push({"push": {"profile": push_csv, "step": 2}}, controller="ankle", start=20, cap=40,
                   check_monotone=False)
    assert out["duration_s"] == 0.05 and out["capped"] and out["applied_impulse_Ns"] == pytest.approx(40 * 0.051)
