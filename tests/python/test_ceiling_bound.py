"""The certified ceiling: the dynamic programme's bound is the exact maximum over the timing box (checked by
brute force over every tick pair on small boxes), never below the search, and met by a feasible plan."""
import itertools

import pytest

from dcmpc.experiments import ceiling
from dcmpc.experiments.ceiling_bound import axis_maximum, certified_ceiling

NMPC = {"controller": {"type": "nmpc"}}
# a small box: +-30 ms on the pushed and the next step (61 x 61 timings), later steps nominal
SMALL = {"controller.limits.step_time_change_min": -0.03, "controller.limits.step_time_change_max": 0.03}


@pytest.mark.parametrize("direction,time_s", [((1.0, 0.0), 0.1), ((0.0, 1.0), 0.3), ((0.0, -1.0), 0.0),
                                               ((1.0, 1.0), 0.4)])
def test_the_bound_is_the_brute_force_maximum_over_every_tick_timing(direction, time_s):
    st = ceiling.setup(NMPC, SMALL, direction=direction, step=2, time_s=time_s, duration=0.05, timing_steps=2)
    brute = max(st.evaluate(c) for c in itertools.product(*(range(lo, hi + 1) for lo, hi in st.ranges)))
    per_axis = {}
    for a in range(2):
        if st.prob.axes[a].direction != 0.0:
            f, ticks = axis_maximum(st, a)
            per_axis[a] = f
            # the argmax timing is one of the box's and the axis alone allows f there
            assert all(lo <= t <= hi for t, (lo, hi) in zip(ticks, st.ranges))
            assert st.evaluate(ticks[:2]) <= f + 1e-9
    upper = min(per_axis.values())
    assert upper >= brute - 1e-9  # a valid bound
    if direction[0] == 0.0 or direction[1] == 0.0:
        assert upper == pytest.approx(brute, abs=1e-9)  # one pushing axis: the programme is exact


def test_a_timing_outside_the_box_is_never_used():
    # with no timing change at all the bound is the nominal timing's force
    frozen = {"controller.limits.step_time_change_min": 0.0, "controller.limits.step_time_change_max": 0.0}
    st = ceiling.setup(NMPC, frozen, direction=(1.0, 0.0), step=2, time_s=0.2, duration=0.05)
    f, ticks = axis_maximum(st, 0)
    assert ticks == [st.prob.nominal_ticks[j] for j in range(st.prob.p0, st.prob.last + 1)]
    assert f == pytest.approx(st.evaluate(ticks[:len(st.ranges)]), abs=1e-9)


def test_certified_ceiling_brackets_the_search_and_a_feasible_plan_meets_it():
    r = certified_ceiling(NMPC, direction=(0.0, -1.0), step=2, time_s=0.3, duration=0.05)
    assert r["upper_bound_N"] >= r["lower_bound_N"] >= r["search_ceiling_N"] - 1e-9
    assert r["upper_bound_N"] >= r["search_ceiling_N"] - 1e-9
    assert 0.0 <= r["gap"] <= 0.01
    # the per-tick plan with the exact torso model: feasible, a little below the relaxed torso's value
    assert r["lower_bound_N"] - 5.0 < r["feasible_plan_N"] <= r["upper_bound_N"] + 1e-9
