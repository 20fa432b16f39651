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
    s = SoftSwing(0.09, target_speed_max=(0.7, 0.6))  # the walk's clip of the target velocity (WalkGains)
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


def test_feeds_the_moving_targets_velocity_forward():
    """A target moving at 0.6 m/s (the NMPC moving delta u at its foot speed bound): the commanded velocity
    is the commanded point's rate of change, m(s) dP3/dt included; without that term the two differ by up
    to the target's speed at touchdown (the PD then lags kd v / kp behind)."""
    start = np.array((0.0, 0.1, 0.035))
    target = lambda k: np.array((0.3 + 0.6 * k * TICK, 0.05, 0.0))
    for with_ff, worst in ((True, 0.01), (False, 0.55)):
        r = fly(SoftSwing(0.09, target_speed_max=(0.7, 0.6), target_velocity=with_ff), start, target, lambda k: 0.4)
        rate = np.diff(r[:, 0]) / TICK  # the commanded point's x rate between ticks
        gap = np.abs(rate - 0.5 * (r[1:, 3] + r[:-1, 3])).max()
        if with_ff:
            assert gap < worst, gap
            assert abs(r[-1, 3] - 0.6) < 1e-6  # lands moving with the target (m(1) = 1)
        else:
            assert gap > worst, gap
        np.testing.assert_allclose(r[-1, 0], target(len(r) - 1)[0], atol=1e-12)  # on the target at the end


def test_clips_a_jump_of_the_target():
    """A target that jumps 0.1 m in one tick (e.g. the walker's step interval): the fed-forward velocity
    takes at most m(s) times the clip, not 100 m/s."""
    start = np.array((0.0, 0.1, 0.035))
    tgt = lambda k: np.array((0.2, 0.1, 0.0)) if k < 300 else np.array((0.3, 0.0, 0.0))
    jumps = []
    for clip in ((0.7, 0.6), (np.inf, np.inf)):
        r = fly(SoftSwing(0.09, target_speed_max=clip), start, tgt, lambda k: 0.4)
        jumps.append(np.abs(r[300, 3:5] - r[299, 3:5]).max())
    # the clip times m(0.75) = 0.9 (0.63 m/s) plus the profile's own change with the moved target (0.1 m x m'(s) x rate: 0.26 m/s)
    assert jumps[0] < 1.0, jumps
    assert jumps[1] > 50.0, jumps  # unclipped: m(0.75) x 100 m/s
