"""The reaction-delay (information-limited) bound of docs/ceiling.md §8: the certified ceiling with every input
of the first D ticks after the push start fixed to the unpushed walk's. Checked against an independent
construction (the ceiling's problem restarted at tick D from the unpushed walk's logged state), for
monotonicity and the clairvoyant case, and against a controller that really cannot react for D ticks."""
import dataclasses
import itertools
import math

import numpy as np
import pytest

from dcmpc.errors import ScenarioError
from dcmpc.experiments import ceiling
from dcmpc.experiments.ceiling_bound import axis_maximum, causal_ceiling, certified_ceiling
from dcmpc.experiments.max_push import max_push
from dcmpc.simulation import simulate

NMPC = {"controller": {"type": "nmpc"}}
SMALL = {"controller.limits.step_time_change_min": -0.03, "controller.limits.step_time_change_max": 0.03}


def restarted(st, delay):
    """The ceiling's problem of ``st`` started at tick ``delay`` instead of the push tick: the unpushed walk's
    logged DCM, torso state and step change there, the push's first ``delay`` increments propagated into the
    DCM (the plant adds (F/m)(1.5 dt^2 + dt/w) at a push tick and then multiplies by e^{w dt} per tick)."""
    prob = st.prob
    dt, w = prob.tick, prob.omega
    walk = simulate(st.scenario.replace({"push.force": [0.0, 0.0]}))
    i0 = int(np.flatnonzero(np.isclose(walk.t, st.info["push_tick_time_s"]))[0])
    unit = (1.5 * dt * dt + dt / w) / prob.mass  # DCM per N of one push tick
    rest = prob.push_ticks - delay
    later = unit * float(np.sum(np.exp(-w * dt * np.arange(rest))))  # the restarted problem's push unit
    before = unit * float(np.sum(np.exp(w * dt * (delay - np.arange(delay)))))  # the first increments at tick D
    axes = []
    for a, name in enumerate("xy"):
        ax = prob.axes[a]
        hip = "pitch" if a == 0 else "roll"
        axes.append(dataclasses.replace(
            ax, xi0=float(walk["dcm_" + name][i0 + delay]), du_prev=float(walk["step_position_change_" + name][i0 + delay - 1]),
            q0=float(walk["torso_" + hip][i0 + delay]), v0=float(walk["torso_rate_" + hip][i0 + delay]),
            # evaluate_timing's gain is push_unit * direction: the earlier increments enter with the same F
            direction=ax.direction * (later + before) / later))
    return dataclasses.replace(prob, elapsed_ticks=prob.elapsed_ticks + delay, push_ticks=rest, axes=tuple(axes))


@pytest.mark.parametrize("direction,time_s,delay", [((0.0, 1.0), 0.5, 20), ((1.0, 0.0), 0.1, 7), ((0.0, -1.0), 0.3, 3)])
def test_the_delayed_bound_is_the_restarted_problems_brute_force_maximum(direction, time_s, delay):
    st = ceiling.setup(NMPC, SMALL, direction=direction, step=2, time_s=time_s, duration=0.05, timing_steps=2)
    prob2 = restarted(st, delay)
    fine = int(round(st.options["hip_fine_window"] / prob2.tick))
    horizon = int(round(st.options["hip_horizon"] / prob2.tick))

    def hip(a, total):  # the setup's hip of the restarted problem
        ticks = min(total, horizon)
        ticks -= ticks % (5 * prob2.sample_ticks)
        lo, hi, _ = ceiling.hip_range(prob2.axes[a], prob2.omega, prob2.tick,
                                      ceiling.hip_samples(ticks, prob2.sample_ticks, fine))
        tail = ceiling.hip_tail_bound(prob2.axes[a], prob2.omega, prob2.tick, ticks, total) if total > ticks else 0.0
        return lo - tail, hi + tail

    cache = {}

    def hip_cached(a, total):
        if (a, total) not in cache:
            cache[(a, total)] = hip(a, total)
        return cache[(a, total)]

    (lo0, hi0), (lo1, hi1) = st.ranges
    lo0 = max(lo0, prob2.elapsed_ticks + 1)  # the restarted step ends one tick after its first input at the earliest
    nominal = st.nominal[2:]
    brute = -math.inf
    for c in itertools.product(range(lo0, hi0 + 1), range(lo1, hi1 + 1)):
        f = ceiling.evaluate_timing(prob2, list(c) + nominal, hip_cached)["F"]
        if f is not None:
            brute = max(brute, f)
    a = 0 if direction[0] != 0.0 else 1
    f, ticks = axis_maximum(st, a, delay)
    assert f == pytest.approx(brute, abs=1e-7)
    assert ticks[0] - st.prob.elapsed_ticks >= delay + 1
    assert f < axis_maximum(st, a)[0]  # the delay costs something at these points


def test_no_delay_is_the_clairvoyant_ceiling_and_the_bound_falls_with_the_delay():
    kw = dict(direction=(0.0, 1.0), step=2, time_s=0.5, duration=0.05)
    cert = certified_ceiling(NMPC, **kw, search=False, feasible_plan=False)
    r0 = causal_ceiling(NMPC, **kw, reaction_delay=0.0)
    assert r0["upper_bound_N"] == pytest.approx(cert["upper_bound_N"], abs=1e-9)
    bounds = [causal_ceiling(NMPC, **kw, reaction_delay=d)["upper_bound_N"] for d in (0.001, 0.005, 0.02)]
    assert r0["upper_bound_N"] > bounds[0] > bounds[1] > bounds[2] > 0.0
    # the equivalent delay brackets a force between two bounds
    r = causal_ceiling(NMPC, **kw, force=0.5 * (bounds[1] + bounds[2]))
    assert 0.005 <= r["equivalent_delay_s"] < 0.02


@pytest.mark.parametrize("direction,time_s", [((0.0, 1.0), 0.303), ((1.0, 0.0), 0.203)])
def test_a_controller_that_cannot_react_for_d_ticks_stays_below_the_delayed_bound(direction, time_s):
    # the NMPC called every 5 ms, the push starting between two calls: until the next call its commands are
    # the unpushed walk's (checked on the log), so the bound with that delay applies to it
    sc = {"controller": {"type": "nmpc"}, "simulation": {"control_period": 0.005},
          "push": {"step": 2, "time": time_s, "duration": 0.05}}
    st = ceiling.setup(sc, direction=direction)
    free = simulate(st.scenario.replace({"push.force": [0.0, 0.0]}))
    pushed = simulate(st.scenario.replace({"push.force": [300.0 * direction[0], 300.0 * direction[1]]}))
    i0 = int(np.flatnonzero(np.isclose(free.t, st.info["push_tick_time_s"]))[0])
    same = 0
    channels = ("cmp_x", "cmp_y", "step_position_change_x", "step_position_change_y", "phase")
    while all(pushed[c][i0 + same] == free[c][i0 + same] for c in channels):
        same += 1
    assert 1 <= same <= 5
    r = causal_ceiling(sc, direction=direction, reaction_delay=same * 0.001)
    mp = max_push(sc, direction=direction, resolution=20.0)
    assert r["upper_bound_N"] < r["clairvoyant_upper_bound_N"]
    assert mp["max_force_N"] <= r["upper_bound_N"]


def test_bad_reaction_delay_and_force_name_the_field():
    kw = dict(direction=(0.0, 1.0), step=2, time_s=0.5, duration=0.05)
    for bad in (-0.001, 0.6, float("nan"), "x"):
        with pytest.raises(ScenarioError, match="ceiling.reaction_delay"):
            causal_ceiling(NMPC, **kw, reaction_delay=bad)
    with pytest.raises(ScenarioError, match="ceiling.reaction_delay"):  # beyond the pushed step's rest
        causal_ceiling(NMPC, **kw, reaction_delay=0.3)
    with pytest.raises(ScenarioError, match="ceiling.force"):
        causal_ceiling(NMPC, **kw, force=-1.0)


def test_not_knowing_the_push_duration_costs_at_most_what_the_interval_says():
    # +y at 0.5 s: the clairvoyant plan ends the pushed step one tick after the push; the interval of the
    # controllers that do not know when the push stops lies below it; at 0.6 s an explicit causal policy
    # (the clairvoyant plan, corrected once the push stops) attains the clairvoyant value
    out = {}
    for t in (0.5, 0.6):
        r = causal_ceiling(NMPC, direction=(0.0, 1.0), step=2, time_s=t, duration=0.05, push_future=True)
        na = r["nonanticipative"]
        assert na["clairvoyant_N"] == pytest.approx(r["clairvoyant_upper_bound_N"], abs=1e-9)
        assert na["lower_value_N"] is not None
        assert na["lower_value_N"] <= na["upper_bound_N"] + 1e-9 <= na["clairvoyant_N"] + 2e-9
        out[t] = na
    assert out[0.5]["lower_value_N"] < out[0.5]["clairvoyant_N"] and out[0.5]["lower_end_ticks"] > 1
    assert out[0.6]["lower_value_N"] == pytest.approx(out[0.6]["clairvoyant_N"], abs=1e-9)


def test_the_truncation_check_covers_every_stop_tick_of_the_pushing_axis_only():
    from dcmpc.experiments.ceiling_bound import truncation_slack
    st = ceiling.setup(NMPC, direction=(0.0, 1.0), step=2, time_s=0.6, duration=0.05)
    f, ticks = axis_maximum(st, 1)
    r = truncation_slack(st, ticks)
    assert set(r["per_axis"]) == {"y"} and 1 <= r["worst_tau_ticks"] < st.prob.push_ticks
    assert r["force_N"] == pytest.approx(f, abs=1e-9) and r["min_slack_m"] == min(r["per_axis"].values())
    # ending the pushed step later keeps more to take back when the push stops early
    later = list(ticks)
    later[0] += 20
    assert truncation_slack(st, later)["min_slack_m"] > r["min_slack_m"]
