"""The theoretical ceiling: closed-form cases, monotonicity, the controllers below it, bad input."""
import json
import math

import numpy as np
import pytest

from dcmpc import ScenarioError, simulate
from dcmpc.experiments.ceiling import ceiling_max_push, hip_tail_bound
from dcmpc.experiments.max_push import max_push

MASS, G, ZC, DT = 44.04, 9.81, 0.74, 0.001
OMEGA = math.sqrt(G / ZC)
LEVER = 2.0 / (MASS * G)  # J / (m g), both axes
PUSH_TICKS = 51  # 0.05 s: the loop applies floor(d / tick) + 1 ticks

NMPC = {"controller": {"type": "nmpc"}}
# no stepping at all: step position and timing fixed, hip off
FROZEN = {"controller.limits.step_position_change_max": [0.0, 0.0], "controller.limits.step_time_change_min": 0.0,
          "controller.limits.step_time_change_max": 0.0, "controller.limits.hip_accel_max": [0.0, 0.0]}


def push_gain():
    """DCM change at the push tick per newton: the plant adds (F/m)(1.5 dt^2 + dt/omega) before tick k."""
    return (1.5 * DT * DT + DT / OMEGA) / MASS * sum(math.exp(-OMEGA * k * DT) for k in range(PUSH_TICKS))


def state_at_push(overrides, step, time_s):
    """DCM and support foot (x, y) of the unpushed walk at the push tick; the remaining time of the step."""
    walk = simulate(NMPC, {**overrides, "push.force": [0.0, 0.0]})
    phase, tis = walk["phase"], walk["time_in_phase"]
    i0 = int(np.flatnonzero((phase == step + 1) & (tis >= time_s - 1e-9))[0])
    start = int(np.flatnonzero(phase == step + 1)[0])
    return walk, i0, start, np.array([walk["dcm_x"][i0], walk["dcm_y"][i0]]), walk.footholds[step + 1]


def test_standing_on_a_flat_foot_the_dcm_may_just_reach_the_toe():
    # step length 0 and no stepping: in x the robot stands on a 0.18 m foot for the whole walk; the best
    # any controller can do is the CMP at the toe, so xi0 + gain F = toe (independent of the time left)
    ov = {**FROZEN, "gait.step_length": 0.0}
    out = ceiling_max_push(NMPC, ov, direction=(1.0, 0.0), step=2, time_s=0.1, duration=0.05)
    _, _, _, xi0, foot = state_at_push(ov, 2, 0.1)
    expected = (foot[0] + 0.09 - xi0[0]) / push_gain()
    assert out["optimal"]["feasible"] and out["optimal"]["binding_axis"] == "x"
    assert out["max_force_N"] == pytest.approx(expected, rel=1e-9)
    assert out["nominal_impulse_Ns"] == pytest.approx(out["max_force_N"] * 0.05)
    assert 100.0 < expected < 400.0  # a real push, not a degenerate case


def test_point_foot_one_step_capture():
    # the model alone (the point-foot NMPC cannot walk without its hip and step timing, so no walk gives
    # this state): LIPM on a point foot at u = 0 with DCM xi0, one step left that lands on the final
    # double-support centre c moved by at most min(du_max, foot speed x time left), no hip. Capture:
    # the DCM at touchdown is exactly on the new centre, u + (xi0 + gain F - u) e^{omega tau} = c + du.
    from dcmpc.experiments.ceiling import Axis, Problem, evaluate_timing

    def axis(xi0, refs, direction, du_max, speed):
        return Axis(xi0=xi0, zb=0.0, z_final=0.0, du_max=du_max, foot_speed=speed, du_prev=0.0, hip_lever=LEVER, accel_max=0.0,
                    velocity_max=1.0, angle_min=-1.0, angle_max=1.0, q0=0.0, v0=0.0, refs=np.array(refs),
                    direction=direction)

    for xi0, c, du_max, speed, elapsed in [(0.05, 0.0, 0.3, 0.7, 300), (0.02, 0.1, 0.3, 0.4, 100),
                                           (-0.01, 0.05, 0.1, 0.7, 600)]:
        prob = Problem(omega=OMEGA, tick=DT, mass=MASS, p0=1, last=2, elapsed_ticks=elapsed, nominal_ticks=[700] * 3,
                       push_ticks=PUSH_TICKS, terminal_margin=0.0, sample_ticks=10,
                       axes=(axis(xi0, [0.0, 0.0, c], 1.0, du_max, speed), axis(0.0, [0.0, 0.0, 0.0], 0.0, 0.2, 0.6)))
        out = evaluate_timing(prob, [700, 700], lambda a, n: (0.0, 0.0))
        tau = (700 - elapsed) * DT
        du = min(du_max, speed * tau)
        expected = ((c + du) * math.exp(-OMEGA * tau) - xi0) / push_gain()
        assert out["F"] == pytest.approx(expected, rel=1e-12, abs=1e-9)
        # a step one tick longer: the DCM grows for one more tick, the foot may reach one tick further
        later = evaluate_timing(prob, [701, 700], lambda a, n: (0.0, 0.0))["F"]
        du = min(du_max, speed * (tau + DT))
        assert later == pytest.approx(((c + du) * math.exp(-OMEGA * (tau + DT)) - xi0) / push_gain(), rel=1e-12)


def greedy_hip(v0, accel, vmax, ticks):
    """Discounted DCM shift of the best flywheel motion when only the rate limit binds: full
    acceleration until v_max, then coasting (later accelerations weigh less: e^{-omega t})."""
    total, v = 0.0, v0
    for k in range(ticks):
        a = min(accel, (vmax - v) / DT)
        v += a * DT
        total += LEVER * math.expm1(OMEGA * DT) * math.exp(-OMEGA * (k + 1) * DT) * a
    return total


@pytest.mark.parametrize("options", [{}, {"sample_ticks": 1, "hip_horizon": 10.0}])
def test_the_hip_adds_the_flywheel_contribution(options):
    # as the standing case, with the hip on: rate limit 0.2 rad/s, pitch range up to 90 deg (never reached)
    ov = {**FROZEN, "gait.step_length": 0.0, "controller.limits.hip_accel_max": [17.4533, 17.4533],
          "robot.torso.velocity_max": [0.2, 0.2], "robot.torso.angle_max": [0.7, math.pi / 2]}
    out = ceiling_max_push(NMPC, ov, direction=(1.0, 0.0), step=2, time_s=0.1, duration=0.05, **options)
    walk, i0, _, xi0, foot = state_at_push(ov, 2, 0.1)
    ticks = int(round(out["optimal"]["horizon_s"] / DT))
    hip = greedy_hip(walk["torso_rate_pitch"][i0], 17.4533, 0.2, ticks)
    expected = (foot[0] + 0.09 - xi0[0] + hip) / push_gain()
    without = (foot[0] + 0.09 - xi0[0]) / push_gain()
    assert expected - without > 5.0  # the hip is worth several newtons here
    # the LP is a relaxation of the per-tick torso model: never below the exact value, and tight
    assert expected * (1 - 1e-9) <= out["max_force_N"] <= expected + (1e-6 if options else 0.2)


def test_hip_tail_bound_holds():
    class Ax:
        accel_max, hip_lever, velocity_max = 17.45, LEVER, 3.49
    bound = hip_tail_bound(Ax, OMEGA, DT, 100)
    # the worst tail: +a_max to v_max at once, nothing else (its discounted value is below the bound)
    worst = LEVER * math.expm1(OMEGA * DT) * math.exp(-OMEGA * 101 * DT) * 2 * 3.49 / DT
    assert 0.0 < bound and worst <= bound * (1 + 1e-12)


@pytest.fixture(scope="module")
def forward_default():
    return ceiling_max_push(NMPC, direction=(1.0, 0.0), step=2, time_s=0.4, duration=0.05)


@pytest.mark.parametrize("overrides", [
    {"controller.limits.step_position_change_max": [0.2, 0.2]},
    {"controller.limits.foot_speed_max": [0.3, 0.6]},
    {"controller.limits.step_time_change_min": -0.1},
    {"controller.disable": ["hip"]},
    {"controller.limits.zmp_offset_max": [0.05, 0.065]},
])
def test_smaller_limits_never_raise_the_ceiling(forward_default, overrides):
    smaller = ceiling_max_push(NMPC, overrides, direction=(1.0, 0.0), step=2, time_s=0.4, duration=0.05)
    assert smaller["max_force_N"] < forward_default["max_force_N"]


def test_a_larger_final_region_never_lowers_the_ceiling(forward_default):
    # 1 m = the loop's fall threshold: at the walk's end it is worth e^{-omega T} m at the push, i.e. nothing
    out = ceiling_max_push(NMPC, direction=(1.0, 0.0), step=2, time_s=0.4, duration=0.05, terminal_margin=1.0)
    assert forward_default["max_force_N"] < out["max_force_N"] <= forward_default["max_force_N"] + 0.05
    assert json.loads(json.dumps(out)) == out


def test_no_controller_exceeds_the_ceiling(forward_default):
    coarse = max_push(controller="nmpc", direction=(1.0, 0.0), step=2, time_s=0.4, resolution=50.0,
                      check_monotone=False)
    assert 0.0 < coarse["max_force_N"] <= forward_default["max_force_N"]
    # above the ceiling every controller must fall
    above = 1.01 * forward_default["max_force_N"]
    for controller in ("nmpc", "baseline"):
        walk = simulate({"controller": {"type": controller}},
                        {"push.force": [above, 0.0], "push.step": 2, "push.time": 0.4, "push.duration": 0.05})
        assert not walk.recovered, controller


def test_lateral_directions_are_bounded_by_their_own_axis():
    out = ceiling_max_push(NMPC, direction=(0.0, -2.0), step=2, time_s=0.0)
    assert out["direction"] == [0.0, -1.0] and out["optimal"]["binding_axis"] == "y"
    assert out["duration_s"] == 0.05 and out["step"] == 2 and out["time_s"] == 0.0
    assert out["limits_from"] == "nmpc preset flat-foot"


@pytest.mark.parametrize("kwargs, key", [
    ({"direction": (0.0, 0.0)}, "ceiling.direction"),
    ({"direction": (1.0, float("nan"))}, "ceiling.direction"),
    ({"duration": -0.1}, "push.duration"),
    ({"step": 99}, "push.step"),
    ({"time_s": 0.7}, "push.time"),
    ({"sample_ticks": 0}, "ceiling.sample_ticks"),
    ({"time_grid": 2.0}, "ceiling.time_grid"),
    ({"terminal_margin": -1.0}, "ceiling.terminal_margin"),
    ({"timing_steps": 1.5}, "ceiling.timing_steps"),
    ({"grid": 0.1}, "ceiling.grid"),
])
def test_bad_input_names_the_field(kwargs, key):
    with pytest.raises(ScenarioError) as err:
        ceiling_max_push(NMPC, **kwargs)
    assert err.value.key == key and "\n" not in str(err.value)


def test_a_profile_push_is_refused(push_csv):
    with pytest.raises(ScenarioError) as err:
        ceiling_max_push(NMPC, {"push.profile": push_csv})
    assert err.value.key == "push.profile"
