"""Per-step double support in footstep plans (``[[gait.steps]]`` ``double_support``, the CSV's optional
``double_support`` column, ``gait.double_support``): the ZMP reference waits at the centre between the
feet for the given time, later phases move by it, pushes keep their step numbering, bad values name the
field and the range."""
from __future__ import annotations

import numpy as np
import pytest

import dcmpc
from dcmpc import _core, footsteps
from dcmpc.errors import ScenarioError

DS, STEP = 0.5, 3  # a 0.5 s double support before step 3


def straight_steps():
    g = _core.GaitParameters()
    plan = _core.straight_walk(g, 0.22)
    return [{"foot": s.foot.name, "position": (float(s.position[0]), float(s.position[1])), "yaw": float(s.yaw),
             "duration": float(s.duration)} for s in plan.steps]


def walk(steps, **over):
    sc = {"gait": {"steps": steps, **over}, "controller": {"type": "ankle"}, "push": {"force": [0.0, 0.0]}}
    return dcmpc.simulate(sc)


def test_one_long_double_support_delays_the_zmp_reference_by_its_duration():
    base = walk(straight_steps())
    steps = straight_steps()
    steps[STEP]["double_support"] = DS
    ds = walk(steps)
    nb, nd = base.nominal_phase_start_times, ds.nominal_phase_start_times
    assert len(nd) == len(nb) + 1
    np.testing.assert_allclose(nd[:STEP + 2], nb[:STEP + 2], atol=1e-12)   # up to the double support's start
    np.testing.assert_allclose(nd[STEP + 2:], nb[STEP + 1:] + DS, atol=1e-12)  # everything after: DS later
    # the ankle controller does not change step timing: the logged ZMP reference switches on time
    t0 = nb[STEP + 1]  # 2.8 s: step 2 lands, both feet stand
    centre = ds.nominal_footholds[STEP + 1]
    fx, fy = ds["zmp_ref_x"], ds["zmp_ref_y"]
    during = (ds.t > t0 + 0.002) & (ds.t < t0 + DS - 0.002)
    assert during.sum() > 490
    np.testing.assert_allclose(fx[during], centre[0], atol=1e-12)
    np.testing.assert_allclose(fy[during], centre[1], atol=1e-12)
    assert np.all(ds["phase"][during] == STEP + 1) and np.all(ds["step"][during] == STEP)
    # before: the same reference as without; after: the same, DS later
    before = ds.t < t0 - 0.002
    np.testing.assert_array_equal(fx[before], base["zmp_ref_x"][: before.sum()])
    after_d = (ds.t > t0 + DS + 0.002) & (ds.t < nd[-2] - 0.002)
    after_b = (base.t > t0 + 0.002) & (base.t < nb[-2] - 0.002)
    n = min(after_d.sum(), after_b.sum())
    np.testing.assert_allclose(fy[after_d][:n], base["zmp_ref_y"][after_b][:n], atol=1e-12)
    assert ds.recovered and ds.summary()["phase_start_times_s"] == pytest.approx(list(nd[:-1]), abs=1e-9)


def test_pushes_count_steps_not_phases():
    steps = straight_steps()
    steps[STEP]["double_support"] = DS
    sc = {"gait": {"steps": steps}, "controller": {"type": "nmpc"},
          "push": {"force": [150.0, 0.0], "step": STEP + 1, "time": 0.1, "duration": 0.05}}
    r = dcmpc.simulate(sc)
    s = r.summary()
    starts = s["phase_start_times_s"]
    assert r.recovered
    assert s["push_start_time_s"] == pytest.approx(starts[STEP + 3] + 0.1, abs=1e-9)  # step 4 = phase 6 here


def test_csv_column_and_gait_default(tmp_path):
    rows = ["foot,x,y,yaw,duration,double_support"]
    for k, st in enumerate(straight_steps()):
        ds = "0.3" if k == STEP else ""
        rows.append(f"{st['foot']},{st['position'][0]},{st['position'][1]},0,,{ds}")
    path = tmp_path / "plan.csv"
    path.write_text("\n".join(rows) + "\n")
    parsed = footsteps.read_steps_csv(str(path), 0.7)
    assert parsed[STEP]["double_support"] == 0.3 and "double_support" not in parsed[STEP + 1]
    r = dcmpc.simulate({"gait": {"steps_file": str(path), "double_support": 0.1}, "controller": {"type": "ankle"},
                        "push": {"force": [0.0, 0.0]}})
    durations = np.diff(r.nominal_phase_start_times)
    n = len(parsed)
    assert len(durations) == 2 * n + 1  # initial, (ds, ss) per step but the first, ss of step 0, final
    assert durations[STEP * 2] == pytest.approx(0.3) and durations[(STEP + 1) * 2] == pytest.approx(0.1)
    assert r.recovered
    # the straight walk of [gait] takes gait.double_support too
    r = dcmpc.simulate({"gait": {"double_support": 0.2}, "controller": {"type": "ankle"}, "push": {"force": [0, 0]}})
    assert len(r.nominal_phase_start_times) - 1 == 2 * (r.scenario.gait["number_of_steps"] + 1) + 1 and r.recovered


@pytest.mark.parametrize("gait, key, why", [
    ({"double_support": 0.01}, "gait.double_support", "must be 0 (none) or in [0.05, 5] s, got 0.01"),
    ({"double_support": -1.0}, "gait.double_support", "must be in [0, 5] s, got -1.0"),
    ({"steps": "bad2"}, "gait.steps[2].double_support", "must be 0 (none) or in [0.05, 5] s"),
    ({"steps": "bad0"}, "gait.steps[0].double_support", "the first step follows the initial double support"),
    ({"double_support": 0.02, "walk_velocity": [0.2, 0.0, 0.0]}, "gait.double_support",
     "must be 0 (none) or in [0.05, 5] s, got 0.02"),
])
def test_bad_double_support_names_the_field(gait, key, why):
    if gait.get("steps") == "bad2":
        steps = straight_steps()
        steps[2]["double_support"] = 0.01
        gait = {"steps": steps}
    elif gait.get("steps") == "bad0":
        steps = straight_steps()
        steps[0]["double_support"] = 0.3
        gait = {"steps": steps}
    with pytest.raises(ScenarioError) as e:
        dcmpc.load_scenario({"gait": gait})
    assert e.value.key == key and why in str(e.value), str(e.value)


def test_bad_csv_double_support(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("foot,x,y,yaw,duration,double_support\nleft,0,0.11,0,,0.01\n")
    with pytest.raises(ScenarioError, match=r"row 2: double_support must be 0 \(none\) or in \[0.05, 5\] s, got 0.01"):
        footsteps.read_steps_csv(str(path), 0.7)


def test_nmpc_recovers_a_push_inside_the_double_support():
    steps = straight_steps()
    steps[STEP]["double_support"] = DS
    t_ds = 2.8  # step 2 lands and the double support begins (nominal time)
    r = dcmpc.simulate({"gait": {"steps": steps}, "controller": {"type": "nmpc"},
                        "push": {"force": [400.0, 0.0], "at": t_ds + 0.2, "duration": 0.05}})
    s = r.summary()
    i = int(np.searchsorted(r.t, s["push_start_time_s"]))
    assert r["phase"][i] == STEP + 1 and r["support"][i] == 0  # the push lands in the double support
    assert r.recovered


def test_recorded_double_support_problems_have_the_documented_bounds():
    """The written-from-the-rules bounds (casadi_nlp.bounds) agree with the C++ NMPC's on problems whose
    horizon reaches into the double support: no step change for those stages."""
    from dcmpc.controllers.nmpc.casadi_nlp import bounds

    steps = straight_steps()
    steps[STEP]["double_support"] = DS
    problems, result, _ = dcmpc.record_problems({"gait": {"steps": steps}, "controller": {"type": "nmpc"},
                                                 "push": {"force": [0.0, 0.0]}}, every=20)
    assert len(problems) == -(-result.summary()["controller_calls"] // 20)  # the whole walk (capacity from the plan)
    mpc = dcmpc.NMPC("flat-foot")
    p = mpc.describe()
    flagged = [q for q in problems if q["horizon_double_support"].any()]
    assert len(flagged) >= 20
    for q in flagged:
        sol = mpc.solve(q)
        lower, upper = bounds(q, "consistent", p["limits"], p["horizon"], p["stage_time_s"],
                              return_pd=(p["return_kp"], p["return_kd"]))
        np.testing.assert_array_equal(sol.lower_vector, lower)
        np.testing.assert_array_equal(sol.upper_vector, upper)
        ds = q["horizon_double_support"][: p["horizon"]]
        step = np.asarray(upper).reshape(-1, 11)[:, 4:6]
        assert np.all(step[ds] == 0.0) and np.all(np.asarray(lower).reshape(-1, 11)[:, 4:6][ds] == 0.0)


def test_walker_maps_steps_and_phases():
    steps = straight_steps()
    steps[STEP]["double_support"] = DS
    sc = dcmpc.load_scenario({"gait": {"steps": steps}, "controller": {"type": "ankle"}})
    core = sc.core_parameters()
    assert core.plan is not None and np.isnan(core.plan.steps[0].double_support)
    assert core.plan.steps[STEP].double_support == DS
    w = _core.Walker(core.robot, core.plan, core.settings, sc.build_controller(core))
    assert w.phase_count == len(steps) + 3
    assert [w.phase_of_step(k) for k in range(len(steps))] == [k + 1 if k < STEP else k + 2 for k in range(len(steps))]
    assert w.push_phase(STEP + 1) == -1 and w.push_phase(STEP + 2) == STEP + 1 and w.support(STEP + 1) == 0


def test_continuous_walk_takes_the_gait_double_support():
    # --walk-velocity with gait.double_support: every step but the first follows it, the walk stops at rest
    r = dcmpc.simulate({"gait": {"walk_velocity": [0.3, 0.0, 0.2], "walk_duration": 6.0, "double_support": 0.1},
                        "controller": {"type": "nmpc"}, "push": {"force": [0.0, 0.0]}})
    s = r.summary()
    assert s["recovered"] and s["came_to_rest"], s
    support = r.signals["support"]
    entered = np.flatnonzero((support[1:] == 0) & (support[:-1] != 0)) + 1  # a double support begins
    lengths = [np.argmax(support[i:] != 0) for i in entered[:-1]]  # ticks until the next single support
    # 0.1 s each, give or take the step-time change the NMPC may make there (measured 0.097-0.098 s)
    assert len(lengths) >= 6 and all(abs(n * 0.001 - 0.1) <= 0.01 for n in lengths), lengths
    assert support[-1] == 0  # it ends in double support
