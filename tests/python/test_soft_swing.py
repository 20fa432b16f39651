"""The humanoids' swing-foot trajectory that lands at rest (dcmpc.fullbody.humanoid_walk.SoftSwing): numpy only."""
import numpy as np

from dcmpc.fullbody.humanoid_walk import SoftSwing

TICK = 0.001


def fly(swing, start, targets, duration, floor=0.035):
    """One swing: targets(k) is the landing point at tick k, duration(k) the adapted step duration."""
    rows, k = [], 0
    while k * TICK < duration(k) - TICK + 1e-12:
        p, v, a = swing.update(0, start, targets(k), floor, k * TICK, duration(k), TICK)
        rows.append(np.concatenate((p, v, a)))
        k += 1
    return np.array(rows)


def test_lands_on_the_target_at_rest_at_the_walkers_last_swing_tick():
    s = SoftSwing(0.09)
    start, target = np.array((0.0, 0.1, 0.035)), np.array((0.4, 0.05, 0.0))
    r = fly(s, start, lambda k: target, lambda k: 0.4)
    assert len(r) == 400  # ticks 0 .. T - tick (the walker's swing ticks)
    np.testing.assert_allclose(r[-1, :2], target[:2], atol=1e-12)
    assert abs(r[-1, 2] - 0.035) < 1e-12
    np.testing.assert_allclose(r[-1, 3:], 0.0, atol=1e-9)  # velocity and acceleration 0 at touchdown
    assert abs(r[:, 2].max() - (0.035 + 0.09)) < 1e-5  # the apex, at rest, at half the swing
    assert abs(np.argmax(r[:, 2]) - 199) <= 1
    # a plain quintic: peak speed 1.875 D / T (the walker's Bezier lands at 1.5 D / T)
    d = np.hypot(0.4, 0.05)
    assert abs(np.hypot(r[:, 3], r[:, 4]).max() - 1.875 * d / 0.399) < 0.01


def test_stays_continuous_when_the_foothold_and_the_touchdown_time_move():
    s = SoftSwing(0.09)
    start = np.array((0.0, 0.1, 0.035))
    # at 50 ms the NMPC moves the foothold 0.25 m forward and shortens the step from 0.6 to 0.4 s
    tgt = lambda k: np.array((0.2, 0.1, 0.0)) if k < 50 else np.array((0.45, 0.06, 0.0))
    dur = lambda k: 0.6 if k < 50 else 0.4
    r = fly(s, start, tgt, dur)
    assert len(r) == 400
    np.testing.assert_allclose(r[-1, :2], (0.45, 0.06), atol=1e-12)
    np.testing.assert_allclose(r[-1, 3:], 0.0, atol=1e-9)
    # position and velocity continuous (no jump of the commanded point when the target moves)
    dp = np.abs(np.diff(r[:, :3], axis=0)).max()
    dv = np.abs(np.diff(r[:, 3:6], axis=0)).max()
    assert dp < 3.0 * TICK and dv < 0.5, (dp, dv)  # (the walker's Bezier jumps 5 cm there)
    assert r[:, 2].min() >= 0.035 - 1e-9  # never below the floor


def test_reset_starts_the_next_swing_from_its_lift_off_point():
    s = SoftSwing(0.09)
    fly(s, np.zeros(3), lambda k: np.array((0.3, 0.0, 0.0)), lambda k: 0.4, floor=0.0)
    s.reset(0)
    p, v, a = s.update(0, np.array((0.3, 0.0, 0.0)), np.array((0.6, 0.0, 0.0)), 0.0, 0.0, 0.4, TICK)
    assert abs(p[0] - 0.3) < 1e-6 and abs(v[0]) < 0.01


def test_target_feedforward_gives_the_velocity_of_a_moving_landing_point():
    # the NMPC moves the landing point at 0.7 m/s (its foot_speed_max) from 0.1 s to the end of a 0.4 s step
    tgt = lambda k: np.array((0.3 + 0.7 * TICK * max(0, k - 100), 0.0, 0.0))
    errors = {}
    for ff in (False, True):
        r = fly(SoftSwing(0.09, target_feedforward=ff), np.array((0.0, 0.0, 0.035)), tgt, lambda k: 0.4)
        fd = np.diff(r[:, 0]) / TICK  # the commanded point's own velocity
        errors[ff] = np.abs(r[:-1, 3] - fd)[300:].max()  # the last 100 ms
        if ff:
            assert abs(r[-1, 3] - 0.7) < 0.01  # lands moving with the landing point (m(1) = 1)
            np.testing.assert_allclose(r[-1, 0], tgt(len(r) - 1)[0], atol=1e-12)
        else:
            assert abs(r[-1, 3]) < 1e-9  # the profile's own velocity only: 0 at s = 1
    assert errors[False] > 0.5 and errors[True] < 0.02, errors
    # a jump of the landing point is not fed forward beyond TARGET_RATE_MAX
    from dcmpc.fullbody.humanoid_walk import TARGET_RATE_MAX
    jump = lambda k: np.array((0.2, 0.0, 0.0)) if k < 50 else np.array((0.45, 0.0, 0.0))
    r = fly(SoftSwing(0.09, target_feedforward=True), np.array((0.0, 0.0, 0.035)), jump, lambda k: 0.4)
    assert np.abs(r[:, 3]).max() < 1.875 * 0.45 / 0.399 + TARGET_RATE_MAX


def test_landing_options_defaults_and_their_checks():
    import pytest

    from dcmpc.errors import ScenarioError
    from dcmpc.fullbody.humanoid_walk import WalkGains, landing_options

    assert landing_options(WalkGains(), "g1") == (False, False)  # off by default (docs/fullbody.md: measured)
    assert landing_options(WalkGains(), "talos") == (False, False)
    assert landing_options(WalkGains(measured_landing=True, event_touchdown=True), "g1") == (True, True)
    with pytest.raises(ScenarioError, match=r"event_touchdown_force: must be in \(0, 2\]"):
        landing_options(WalkGains(event_touchdown=True, event_touchdown_force=0.0), "g1")
    with pytest.raises(ScenarioError, match=r"event_touchdown_min_share: must be in \[0, 1\]"):
        landing_options(WalkGains(event_touchdown=True, event_touchdown_min_share=1.5), "g1")
    # an option off is not checked
    assert landing_options(WalkGains(measured_landing=True, event_touchdown_force=-1.0), "g1") == (True, False)


def test_walker_binding_rejects_bad_landing_input():
    import math

    import pytest

    from dcmpc import _core

    w = _core.Walker(_core.RobotParameters(), _core.GaitParameters(), _core.LoopSettings(), _core.NoReactionController())
    out = np.zeros(len(_core.Walker.target_names))
    assert w.tick(np.zeros(2), np.zeros(2), np.zeros(2), out)
    assert not w.set_landed_foothold(np.zeros(2))  # the initial double support: not applicable
    assert not w.touch_down()
    with pytest.raises(ValueError, match="foothold must be finite"):
        w.set_landed_foothold(np.array((math.nan, 0.0)))
    with pytest.raises(ValueError, match=r"min_share must be in \[0, 1\]"):
        w.touch_down(2.0)
