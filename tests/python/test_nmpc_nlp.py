"""Agreement of the NMPC with an independent NLP solve (CasADi + IPOPT) on recorded problems.

The NLP is written in Python from the equations documented in
``include/dcmpc/controllers/nmpc/formulation.hpp`` (``dcmpc.controllers.nmpc.casadi_nlp``), with E_i, r_i,
alpha and beta computed from the problem dict, and the bounds of eqs. (8)-(12) computed from the
problem dict by the documented rules (``casadi_nlp.bounds``); each is checked against the
controller's, and IPOPT solves the NLP with the independent ones.
"""
import math

import numpy as np
import pytest

import dcmpc
from dcmpc import NMPC, record_problems
from dcmpc.controllers.nmpc.casadi_nlp import COMMAND, STEP, bounds, known_cmp_shift, levers, nlp, parameters
from dcmpc.controllers.nmpc.problem import hip_command_interval

ca = pytest.importorskip("casadi", reason="casadi is not installed (pip install 'dcmpc[test]'); the independent "
                         "NLP check needs CasADi + IPOPT")

GAIT = {"number_of_steps": 3}
#: (variant, push force [N], push time in step 1 [s], keep every n-th controller call)
WALKS = [
    ("consistent", [0.0, 0.0], 0.0, 40),
    ("consistent", [300.0, 0.0], 0.1, 15),
    ("consistent", [0.0, -220.0], 0.3, 30),
    ("reference", [300.0, 0.0], 0.0, 30),
    ("reference", [0.0, 200.0], 0.2, 30),
]


def build_nlp(H, omega, w):
    """IPOPT solver over v (11H) with parameters (xi_0, r (H x 2), E (H), alpha, beta, k_roll, k_pitch, d (H x 2))."""
    opts = {"ipopt.tol": 1e-12, "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.bound_relax_factor": 0.0}  # exact bounds (IPOPT relaxes them by 1e-8 by default)
    return ca.nlpsol("nmpc_nlp", "ipopt", nlp(H, omega, w), opts)


def check_bounds_by_hand(problem, sol, variant, p):
    lim = p["limits"]
    half = np.array(lim["zmp_offset_max"])
    np.testing.assert_allclose(half, [0.09, 0.065])  # half of the 0.18 x 0.13 m foot
    lo, hi = sol.lower, sol.upper
    # consistent, double support: the stages in the current phase span the support region between the feet
    region = (problem["horizon_phase"] == problem["phase"]) if variant == "consistent" and problem["double_support"] \
        else np.zeros(len(lo.zmp_offset), dtype=bool)
    assert np.all(lo.zmp_offset[~region] >= -half - 1e-15) and np.all(hi.zmp_offset[~region] <= half + 1e-15)
    for bound, edge in ((lo, "zmp_offset_min"), (hi, "zmp_offset_max")):
        np.testing.assert_array_equal(bound.zmp_offset[region], np.tile(problem[edge], (int(region.sum()), 1)))
    assert np.all(lo.step_time_change >= -0.2) and np.all(hi.step_time_change <= 0.0)
    assert np.all(lo.step_time_change <= hi.step_time_change)
    for bound in (lo, hi):
        assert np.all(np.abs(bound.step_position_change) <= [0.3, 0.2])
    assert np.all(np.abs(lo.hip_acceleration) <= math.radians(1000) + 1e-9)
    assert np.all(np.abs(hi.hip_acceleration) <= math.radians(1000) + 1e-9)
    prev, reach = problem["previous_step_position_change"], np.array(lim["foot_speed_max"]) * problem["control_period"]
    if problem["step_adjustable"]:  # eq. (11): one control period of foot speed around the previous delta u
        assert np.all(lo.step_position_change[0] >= prev - reach - 1e-12)
        assert np.all(hi.step_position_change[0] <= prev + reach + 1e-12)
    if variant == "consistent":
        # the torso's interval minus the return PD the loop adds (the controller's return_kp/kd)
        cmd_lo, cmd_hi = hip_command_interval(problem, p["return_kp"], p["return_kd"])
        assert np.all(lo.hip_acceleration[0] >= cmd_lo - 1e-12)
        assert np.all(hi.hip_acceleration[0] <= cmd_hi + 1e-12)
        tau_minus_T = problem["horizon_time_in_phase"] - problem["horizon_step_duration"]
        assert np.all(lo.step_time_change >= np.minimum(tau_minus_T, 0.0) - 1e-12)


@pytest.fixture(scope="module")
def recorded():
    out = []
    for variant, force, time_s, every in WALKS:
        scenario = {"gait": GAIT, "push": {"force": force, "step": 1, "time": time_s, "duration": 0.05},
                    "controller": {"type": "nmpc", "variant": variant}}
        problems, result, _ = record_problems(scenario, every=every)
        start = result.summary()["push_start_time_s"]
        pushed = 0 if start is None else sum(start - 1e-9 <= p["time"] < start + 0.051 for p in problems)
        out.append((variant, force, problems, pushed))
    return out


def test_recorded_set_covers_nominal_and_pushed_ticks(recorded):
    assert sum(len(problems) for _, _, problems, _ in recorded) >= 200
    assert {variant for variant, *_ in recorded} == {"consistent", "reference"}
    for variant, force, problems, pushed in recorded:
        if any(force):
            assert pushed >= 1, (variant, force)  # ticks while the push acts are included


def test_stage0_command_matches_ipopt(recorded):
    count, worst, nonlinear = 0, 0.0, 0
    for variant, force, problems, _ in recorded:
        mpc = NMPC("flat-foot", variant=variant, max_sqp_iterations=50, sqp_tolerance=1e-12)
        p = mpc.describe()
        H, omega, delta = p["horizon"], p["omega_per_s"], p["stage_time_s"]
        solver = build_nlp(H, omega, p["weights"])
        for problem in problems:
            mpc.reset()  # cold start
            sol = mpc.solve(problem)
            lev = levers(problem, variant, omega, delta)
            E, r, alpha, beta = lev
            np.testing.assert_allclose(sol.time_lever, E, rtol=1e-13, atol=0)
            np.testing.assert_allclose(sol.dcm_ref_lever, r, rtol=0, atol=1e-14)
            assert sol.alpha == pytest.approx(alpha, abs=1e-15) and sol.beta == pytest.approx(beta, abs=1e-15)
            check_bounds_by_hand(problem, sol, variant, p)
            lower, upper = bounds(problem, variant, p["limits"], H, delta, return_pd=(p["return_kp"], p["return_kd"]))
            np.testing.assert_array_equal(sol.lower_vector, lower)
            np.testing.assert_array_equal(sol.upper_vector, upper)
            shift = known_cmp_shift(problem, H, delta, p["return_kp"], p["return_kd"], p["cmp_per_hip_accel"]) \
                if variant == "consistent" else None
            params = parameters(problem, lev, p["cmp_per_hip_accel"], shift)
            ref = solver(x0=np.zeros(STEP * H), p=params, lbx=lower, ubx=upper, lbg=0, ubg=0)
            assert solver.stats()["return_status"] == "Solve_Succeeded", (variant, problem["time"])
            v = np.asarray(ref["x"]).ravel()
            diff = np.abs(v[COMMAND] - sol.vector[COMMAND]).max()
            assert diff < 1e-5, (variant, force, problem["time"], v[COMMAND], sol.vector[COMMAND])
            # the exported stage-0 command is stage 0 of the solution
            np.testing.assert_array_equal(sol.vector[[2, 3]], sol.zmp_offset)
            assert sol.vector[8] == sol.step_time_change
            worst = max(worst, diff)
            nonlinear += abs(sol.step_time_change) > 1e-3
            count += 1
    assert count >= 200 and nonlinear >= 10, (count, nonlinear)  # delta T active: the nonlinear term matters
    print(f"{count} problems, worst stage-0 difference {worst:.2e}")


LOOKAHEAD_WALKS = [  # (lookahead_steps, push force [N], push time in step 1 [s], keep every n-th call, slack options)
    (1, [0.0, 0.0], 0.0, 120, {}),
    (1, [0.0, 300.0], 0.3, 40, {}),
    (2, [350.0, 0.0], 0.1, 40, {}),
    (2, [0.0, -250.0], 0.4, 40, {}),
    (1, [0.0, 320.0], 0.3, 80, {"lookahead_slack_at_end": True}),
    (2, [380.0, 0.0], 0.1, 80, {"lookahead_slack_at_end": True, "lookahead_slack_normalised": True}),
    (1, [0.0, -260.0], 0.4, 80, {"lookahead_slack_normalised": True}),
]


@pytest.fixture(scope="module")
def recorded_lookahead():
    out = []
    for N, force, time_s, every, slack in LOOKAHEAD_WALKS:
        scenario = {"gait": GAIT, "push": {"force": force, "step": 1, "time": time_s, "duration": 0.05},
                    "controller": {"type": "nmpc", "lookahead_steps": N, **slack}}
        problems, _, _ = record_problems(scenario, every=every)
        out.append((N, force, slack, problems))
    return out


def test_lookahead_stage0_command_and_later_steps_match_ipopt(recorded_lookahead):
    """The multi-step lookahead (docs/formulation.md §10) against IPOPT on the NLP written from the documented
    equations: the stage-0 command and stage 0's later steps (delta u^j, delta T^j) to 1e-5, the later steps'
    data and bounds computed from the problem dict (casadi_nlp.lookahead) equal to the controller's."""
    from dcmpc.controllers.nmpc.casadi_nlp import LATER, lookahead, offset_weights
    count, worst, planned_total, later_active, slack_count = 0, 0.0, 0, 0, 0
    for N, force, slack, problems in recorded_lookahead:
        mpc = NMPC("flat-foot", lookahead_steps=N, max_sqp_iterations=50, sqp_tolerance=1e-12, **slack)
        p = mpc.describe()
        assert p["lookahead_steps"] == N
        assert p["lookahead_slack_at_end"] == slack.get("lookahead_slack_at_end", False)
        assert p["lookahead_slack_normalised"] == slack.get("lookahead_slack_normalised", False)
        H, omega, delta = p["horizon"], p["omega_per_s"], p["stage_time_s"]
        opts = {"ipopt.tol": 1e-12, "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.bound_relax_factor": 0.0}
        solver = ca.nlpsol("nmpc_nlp_lookahead", "ipopt", nlp(H, omega, p["weights"], N), opts)
        for problem in problems:
            assert "horizon_phase_foothold" in problem and "horizon_phase_duration" in problem
            mpc.reset()
            sol = mpc.solve(problem)
            lev = levers(problem, "consistent", omega, delta)
            lower, upper = bounds(problem, "consistent", p["limits"], H, delta, return_pd=(p["return_kp"], p["return_kd"]))
            rho, EL, planned, llo, lhi = lookahead(problem, p["limits"], H, N, omega)
            lower, upper = np.concatenate([lower, llo]), np.concatenate([upper, lhi])
            np.testing.assert_array_equal(sol.lower_vector, lower)
            np.testing.assert_array_equal(sol.upper_vector, upper)
            shift = known_cmp_shift(problem, H, delta, p["return_kp"], p["return_kd"], p["cmp_per_hip_accel"])
            WB, WL = offset_weights(EL, planned, H, N, p["weights"]["dcm_offset"],
                                    p["lookahead_slack_at_end"], p["lookahead_slack_normalised"])
            params = np.concatenate([parameters(problem, lev, p["cmp_per_hip_accel"], shift), rho.T.reshape(-1), EL,
                                     planned, WB.T.reshape(-1), WL.T.reshape(-1)])
            ref = solver(x0=np.zeros(len(lower)), p=params, lbx=lower, ubx=upper, lbg=0, ubg=0)
            assert solver.stats()["return_status"] == "Solve_Succeeded", (N, problem["time"])
            v = np.asarray(ref["x"]).ravel()
            later0 = [STEP * H + LATER * j + k for j in range(N) for k in range(3)]  # stage 0's du^j, dT^j
            idx = COMMAND + later0
            diff = np.abs(v[idx] - sol.vector[idx]).max()
            assert diff < 1e-5, (N, force, problem["time"], v[idx], sol.vector[idx])
            worst = max(worst, diff)
            planned_total += int(planned[:N].sum())
            at_bound = (np.abs(v[later0] - lower[later0]) < 1e-9) | (np.abs(v[later0] - upper[later0]) < 1e-9)
            later_active += int(np.sum(at_bound & (lower[later0] < upper[later0])))
            count += 1
            slack_count += bool(slack)
    print(f"{count} problems ({slack_count} with a slack option), worst difference (stage-0 command and later "
          f"steps) {worst:.2e}, {planned_total} later steps planned at stage 0, {later_active} of their bounds active")
    assert slack_count >= 100, slack_count
    assert count >= 200, count
    assert planned_total >= count // 2  # the later steps are part of the comparison (not only unplanned ones)


DISTURBANCE_WALKS = [  # (disturbance_stages K, push force [N], push time in step 1 [s])
    (1, [300.0, 0.0], 0.1),
    (1, [0.0, -220.0], 0.3),
    (1, [0.0, 300.0], 0.2),
]


@pytest.fixture(scope="module")
def recorded_disturbance():
    """Every call of each walk recorded; kept: every 3rd call with a non-zero disturbance estimate (the
    pushed ticks) and every 60th of the others."""
    out = []
    for K, force, time_s in DISTURBANCE_WALKS:
        scenario = {"gait": GAIT, "push": {"force": force, "step": 1, "time": time_s, "duration": 0.05},
                    "controller": {"type": "nmpc", "disturbance_stages": K}}
        problems, result, _ = record_problems(scenario, every=1)
        assert result.recovered
        pushed = [p for p in problems if np.abs(p["disturbance_estimate"]).max() > 1e-4]
        others = [p for p in problems if np.abs(p["disturbance_estimate"]).max() <= 1e-4]
        out.append((K, force, pushed[::3] + others[::60]))
    return out


def test_disturbance_feedforward_stage0_command_matches_ipopt(recorded_disturbance):
    """The disturbance feedforward (docs/formulation.md §11) against IPOPT on the NLP written from the documented
    equations (casadi_nlp.nlp(disturbance=True), casadi_nlp.disturbance_terms): each recorded problem solved with
    the recording controller's disturbance estimate (the problem's ``disturbance_estimate``), the stage-0 command
    to 1e-5."""
    from dcmpc.controllers.nmpc.casadi_nlp import disturbance_terms
    count, worst, nonzero, nonlinear = 0, 0.0, 0, 0
    for K, force, problems in recorded_disturbance:
        mpc = NMPC("flat-foot", disturbance_stages=K, max_sqp_iterations=50, sqp_tolerance=1e-12)
        p = mpc.describe()
        assert p["disturbance_stages"] == K
        H, omega, delta = p["horizon"], p["omega_per_s"], p["stage_time_s"]
        opts = {"ipopt.tol": 1e-12, "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                "ipopt.bound_relax_factor": 0.0}
        solver = ca.nlpsol("nmpc_nlp_disturbance", "ipopt", nlp(H, omega, p["weights"], disturbance=True), opts)
        for problem in problems:
            mpc.reset()
            sol = mpc.solve(problem)  # plans with problem["disturbance_estimate"]
            lev = levers(problem, "consistent", omega, delta)
            lower, upper = bounds(problem, "consistent", p["limits"], H, delta, return_pd=(p["return_kp"], p["return_kd"]))
            np.testing.assert_array_equal(sol.lower_vector, lower)
            np.testing.assert_array_equal(sol.upper_vector, upper)
            shift = known_cmp_shift(problem, H, delta, p["return_kp"], p["return_kd"], p["cmp_per_hip_accel"])
            S, SR = disturbance_terms(problem["disturbance_estimate"], K, H, omega, delta)
            params = np.concatenate([parameters(problem, lev, p["cmp_per_hip_accel"], shift), S.T.reshape(-1),
                                     SR.T.reshape(-1)])
            ref = solver(x0=np.zeros(STEP * H), p=params, lbx=lower, ubx=upper, lbg=0, ubg=0)
            assert solver.stats()["return_status"] == "Solve_Succeeded", (K, problem["time"])
            v = np.asarray(ref["x"]).ravel()
            diff = np.abs(v[COMMAND] - sol.vector[COMMAND]).max()
            assert diff < 1e-5, (K, force, problem["time"], problem["disturbance_estimate"], v[COMMAND],
                                 sol.vector[COMMAND])
            worst = max(worst, diff)
            nonzero += np.abs(problem["disturbance_estimate"]).max() > 1e-2
            nonlinear += abs(sol.step_time_change) > 1e-3
            count += 1
    print(f"{count} problems ({nonzero} with |disturbance estimate| > 1 cm), worst stage-0 difference {worst:.2e}")
    assert count >= 200 and nonzero >= 45 and nonlinear >= 10, (count, nonzero, nonlinear)


def test_disturbance_terms_change_the_nlp_solution(recorded_disturbance):
    """The comparison above can fail: the same problem solved by IPOPT without the disturbance terms differs from
    the controller's plan by more than the tolerance (the estimate matters)."""
    K, _, problems = recorded_disturbance[0]
    problem = max(problems, key=lambda q: np.abs(q["disturbance_estimate"]).max())
    mpc = NMPC("flat-foot", disturbance_stages=K, max_sqp_iterations=50, sqp_tolerance=1e-12)
    p = mpc.describe()
    H, omega, delta = p["horizon"], p["omega_per_s"], p["stage_time_s"]
    opts = {"ipopt.tol": 1e-12, "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.bound_relax_factor": 0.0}
    solver = ca.nlpsol("nmpc_nlp_disturbance0", "ipopt", nlp(H, omega, p["weights"], disturbance=True), opts)
    sol = mpc.solve(problem)
    lev = levers(problem, "consistent", omega, delta)
    lower, upper = bounds(problem, "consistent", p["limits"], H, delta, return_pd=(p["return_kp"], p["return_kd"]))
    shift = known_cmp_shift(problem, H, delta, p["return_kp"], p["return_kd"], p["cmp_per_hip_accel"])
    zero = np.zeros(4 * H)
    ref = solver(x0=np.zeros(STEP * H), p=np.concatenate([parameters(problem, lev, p["cmp_per_hip_accel"], shift), zero]),
                 lbx=lower, ubx=upper, lbg=0, ubg=0)
    assert np.abs(np.asarray(ref["x"]).ravel()[COMMAND] - sol.vector[COMMAND]).max() > 1e-3


ADAPTED_WALKS = [  # (adapted_offset, disturbance_stages K, push force [N], push time in step 1 [s])
    (1, 0, [0.0, 300.0], 0.3),
    (2, 0, [300.0, 0.0], 0.1),
    (2, 1, [0.0, -220.0], 0.3),
    (1, 1, [0.0, 300.0], 0.2),
]


@pytest.fixture(scope="module")
def recorded_adapted():
    """Every call of each walk recorded; kept: every 8th call in the 0.4 s from the push start and every 80th
    of the others."""
    out = []
    for mode, K, force, time_s in ADAPTED_WALKS:
        scenario = {"gait": GAIT, "push": {"force": force, "step": 1, "time": time_s, "duration": 0.05},
                    "controller": {"type": "nmpc", "adapted_offset": mode, "disturbance_stages": K}}
        problems, result, _ = record_problems(scenario, every=1)
        assert result.recovered
        start = result.summary()["push_start_time_s"]
        near = [p for p in problems if start - 1e-9 <= p["time"] < start + 0.4]
        others = [p for p in problems if not start - 1e-9 <= p["time"] < start + 0.4]
        out.append((mode, K, force, near[::8] + others[::80]))
    return out


def test_adapted_offset_stage0_command_matches_ipopt(recorded_adapted):
    """The adapted nominal offset (adapted_offset, docs/formulation.md §12) against IPOPT on the NLP written from
    the documented equations (casadi_nlp.nlp(adapted=mode), the strides by casadi_nlp.adapted_strides from the
    problem dict), with the disturbance feedforward's terms where K = 1: the stage-0 command to 1e-5."""
    from dcmpc.controllers.nmpc.casadi_nlp import adapted_strides, adapted_term, disturbance_terms
    count, worst, active = 0, 0.0, 0
    opts = {"ipopt.tol": 1e-12, "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.bound_relax_factor": 0.0}
    for mode, K, force, problems in recorded_adapted:
        mpc = NMPC("flat-foot", adapted_offset=mode, disturbance_stages=K, max_sqp_iterations=50,
                   sqp_tolerance=1e-12)
        p = mpc.describe()
        assert p["adapted_offset"] == mode
        H, omega, delta = p["horizon"], p["omega_per_s"], p["stage_time_s"]
        solver = ca.nlpsol(f"nmpc_nlp_adapted{mode}{K}", "ipopt",
                           nlp(H, omega, p["weights"], disturbance=K > 0, adapted=mode), opts)
        for problem in problems:
            mpc.reset()
            sol = mpc.solve(problem)
            lev = levers(problem, "consistent", omega, delta)
            lower, upper = bounds(problem, "consistent", p["limits"], H, delta, return_pd=(p["return_kp"], p["return_kd"]))
            np.testing.assert_array_equal(sol.lower_vector, lower)
            np.testing.assert_array_equal(sol.upper_vector, upper)
            shift = known_cmp_shift(problem, H, delta, p["return_kp"], p["return_kd"], p["cmp_per_hip_accel"])
            extra = []
            if K:
                S, SR = disturbance_terms(problem["disturbance_estimate"], K, H, omega, delta)
                extra += [S.T.reshape(-1), SR.T.reshape(-1)]
            L, T = adapted_strides(problem, H)
            params = np.concatenate([parameters(problem, lev, p["cmp_per_hip_accel"], shift), *extra,
                                     L.T.reshape(-1), T])
            ref = solver(x0=np.zeros(STEP * H), p=params, lbx=lower, ubx=upper, lbg=0, ubg=0)
            assert solver.stats()["return_status"] == "Solve_Succeeded", (mode, K, problem["time"])
            v = np.asarray(ref["x"]).ravel()
            diff = np.abs(v[COMMAND] - sol.vector[COMMAND]).max()
            assert diff < 1e-5, (mode, K, force, problem["time"], v[COMMAND], sol.vector[COMMAND])
            worst = max(worst, diff)
            # the term matters in this problem: stage 0 has a stride and a delta T away from 0 (> 1 mm of offset)
            dT = sol.step_time_change
            term = max(abs(adapted_term(math.exp, mode, a, L[0, a], T[0], dT, omega)) for a in range(2))
            active += term > 1e-3
            count += 1
    print(f"{count} problems ({active} with |b(T + dT) - b(T)| > 1 mm at stage 0), worst stage-0 difference "
          f"{worst:.2e}")
    assert count >= 200 and active >= 20, (count, active)
