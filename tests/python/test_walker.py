"""dcmpc._core.Walker (per-tick pattern/controller API): a Python loop over Walker + Disturbance
with an exact LIPM plant written here reproduces WalkingSimulation (to rounding: the plant's
cosh/sinh are numpy's here), bad input is rejected, the walk ends after the last phase."""
import math

import numpy as np
import pytest

from dcmpc import _core
from dcmpc.simulation import resolve


def _lipm_step(x, v, p, omega, h):
    c, s = math.cosh(omega * h), math.sinh(omega * h)
    return p + (x - p) * c + v / omega * s, omega * (x - p) * s + v * c


def _python_loop(sc):
    core = sc.core_parameters()
    ctl = sc.build_controller(core)
    walker = _core.Walker(core.robot, core.gait, core.settings, ctl)
    dist = _core.Disturbance(core.pushes, core.settings.tick)
    names = list(_core.Walker.target_names)
    ix = {n: i for i, n in enumerate(names)}
    out = np.zeros(len(names))
    h, omega, m = core.settings.tick, core.robot.omega(), core.robot.mass
    com = np.array(core.gait.origin, dtype=float)
    vel = np.zeros(2)
    theta, rate = np.zeros(2), np.zeros(2)
    err_prev = 0.0
    rows = []
    for _ in range(walker.max_ticks):
        if walker.finished:
            break
        # the push needs this tick's phase: peek by ticking with the pushed state (the LIPFM
        # applies the push before the measurement; phase and time_in_phase do not depend on it)
        phase_before, tis_before = walker.phase, walker.time_in_phase
        if err_prev > core.settings.fall_dcm_error:
            break
        # phase end happens inside tick(); a push starting exactly at a phase start is found by
        # asking the disturbance with the post-phase-end values, computed the same way as C++
        t = walker.time
        step_ends = tis_before + 0.5 * h > walker.step_duration
        phase, tis = (phase_before + 1, 0.0) if step_ends else (phase_before, tis_before)
        f = dist.force(t, phase, tis)
        a = f / m
        vel = vel + a * h
        com = com + 1.5 * a * h * h
        if not walker.tick(com + vel / omega, theta, rate, out):
            break
        assert int(out[ix["phase"]]) == phase and out[ix["time_in_phase"]] == tis
        cmp = out[[ix["cmp_x"], ix["cmp_y"]]]
        for k in range(2):
            com[k], vel[k] = _lipm_step(com[k], vel[k], cmp[k], omega, h)
        hip = out[[ix["hip_accel_roll"], ix["hip_accel_pitch"]]]
        theta = theta + rate * h
        rate = rate + hip * h
        err_prev = float(np.hypot(out[ix["dcm_error_x"]], out[ix["dcm_error_y"]]))
        rows.append(out.copy())
    return np.array(rows), ix, walker


@pytest.mark.parametrize("overrides", [
    {"controller.type": "nmpc", "push.force": [300.0, 0.0]},
    {"controller.type": "ankle", "push.force": [0.0, 60.0], "push.time": 0.2},
])
def test_python_walker_loop_matches_walking_simulation(overrides):
    from dcmpc.simulation import simulate

    sc = resolve(None, overrides)
    rows, ix, walker = _python_loop(sc)
    ref = simulate(sc)
    assert len(rows) == len(ref.t)
    for name in ("dcm_x", "dcm_y", "cmp_x", "cmp_y", "next_foothold_x", "next_foothold_y", "step_time_change"):
        np.testing.assert_allclose(rows[:, ix[name]], ref[name], rtol=0, atol=1e-9, err_msg=name)
    assert walker.stats()["phase_start_times_s"] == pytest.approx(ref.summary()["phase_start_times_s"], abs=1e-12)


def test_walker_rejects_a_short_out_array_and_bad_settings():
    core = resolve(None, {"controller.type": "ankle"}).core_parameters()
    w = _core.Walker(core.robot, core.gait, core.settings, _core.NoReactionController())
    with pytest.raises(ValueError, match="target_names"):
        w.tick(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(3))
    s = _core.LoopSettings()
    s.tick = 1.0
    with pytest.raises(ValueError, match="simulation.tick"):
        _core.Walker(core.robot, core.gait, s, _core.NoReactionController())


def test_walker_with_a_perfect_plant_finishes_in_the_nominal_time():
    core = resolve(None, {"controller.type": "ankle"}).core_parameters()
    w = _core.Walker(core.robot, core.gait, core.settings, _core.NoReactionController())
    names = list(_core.Walker.target_names)
    out = np.zeros(len(names))
    dcm = np.zeros(2)
    ticks = 0
    while w.tick(dcm, np.zeros(2), np.zeros(2), out):
        dcm = out[[names.index("dcm_ref_x"), names.index("dcm_ref_y")]].copy()
        ticks += 1
    assert w.finished
    assert ticks * core.settings.tick == pytest.approx(w.nominal_phase_start_times()[-1], abs=1.5e-3)
