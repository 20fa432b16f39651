"""The NMPC's NLP written independently in CasADi, for checks and benchmarks (needs ``casadi``,
an extra of the ``test`` set; not used by the controller).

Written from the equations documented in ``include/dcmpc/controllers/nmpc/formulation.hpp``
(stage i = 0..H-1, 11 variables each, ``[xi_{i+1} (2) | p_c (2) | du (2) | db (2) | dT | hip_roll | hip_pitch]``):

* cost  sum_i xi_{i+1}' Q xi_{i+1} + v_i' R v_i  (Table I weights, no factor 1/2);
* dynamics  xi_{i+1} = alpha xi_i - beta c_i,  c_i = p_c,i + (k_pitch hip_pitch, k_roll hip_roll) + d_i
  (d_i: the loop's return PD along the torso's free motion, consistent variant; :func:`known_cmp_shift`);
* end of step  du + db = r_i E_i (e^{omega dT} - 1) + (xi_i - c_i) E_i e^{omega dT} + c_i;
* consistent: alpha = e^{omega Delta}, beta = alpha - 1, r_i = xi_ref,i - u_i,
  E_i = e^{omega max(T_i - tau_i, 0)}; reference: alpha = 1 + omega Delta, beta = omega Delta,
  r_i = xi_ref,i, E_i = e^{omega (T_i - t_s)}.

and the bounds of eqs. (8)-(12) as documented there and in docs/formulation.md §5 (:func:`bounds`).
With the multi-step lookahead (``lookahead_steps`` = N, docs/formulation.md §10) :func:`nlp` takes N and
:func:`lookahead` gives the later steps' data and bounds from the problem's phase table.
Used by ``tests/python/test_nmpc_nlp.py`` (IPOPT agreement) and ``benchmarks/casadi_compare.py``.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Mapping, Tuple

import numpy as np

from .problem import hip_command_interval

STEP = 11                          #: variables per stage
COMMAND = [2, 3, 4, 5, 8, 9, 10]   #: p_c, du, dT, hip (roll, pitch) within a stage


LATER = 5                          #: variables per later step: du (2), dT, db (2)


def nlp(H: int, omega: float, w: Mapping[str, Any], N: int = 0, disturbance: bool = False,
        adapted: int = 0) -> Dict[str, Any]:
    """CasADi NLP dict over v (11 H, then 5 N H later-step variables) with parameters (xi_0, r (H x 2), E (H),
    alpha, beta, k_roll, k_pitch, d (H x 2)[, rho (H N x 2), E_later (H N), planned (H N), W_b (H x 2),
    W_later (H N x 2)]).

    Later step j of stage i (block N i + j): du^j + db^j = du^{j-1} + rho^j E^j (e^{omega dT^j} - 1)
    + db^{j-1} E^j e^{omega dT^j} (du^{-1}, db^{-1}: the stage's own, du in the input's axes), weights
    w_du, w_dT; a step not planned: db^j = 0. With N > 0 the delta b weights are parameters (W_b for the
    stages' own, W_later for the later steps'; :func:`offset_weights`), without the lookahead w_db.

    ``disturbance`` (the disturbance feedforward, ``disturbance_stages`` = K, docs/formulation.md §11): two
    more parameters last, S (H x 2) and S_rel (H x 2) (:func:`disturbance_terms`): the dynamics
    xi_{i+1} = alpha xi_i - beta (c_i + S_i) and the relation's (xi_i - c_i - S_rel,i) E_i e^{omega dT}.

    ``adapted`` (``adapted_offset`` = 1 or 2, docs/formulation.md §12): two more parameters last, the strides
    L (H x 2) and the phases' nominal durations T (H) (:func:`adapted_strides`): the relation's right-hand side
    less b(T + dT) - b(T) of the periodic gait (:func:`adapted_term`)."""
    import casadi as ca

    v = ca.SX.sym("v", (STEP + LATER * N) * H)
    rho, EL, planned = ca.SX.sym("rho", H * N, 2), ca.SX.sym("EL", H * N), ca.SX.sym("planned", H * N)
    WB, WL = ca.SX.sym("WB", H, 2), ca.SX.sym("WL", H * N, 2)
    xi0, r, E = ca.SX.sym("xi0", 2), ca.SX.sym("r", H, 2), ca.SX.sym("E", H)
    alpha, beta, k, d = ca.SX.sym("alpha"), ca.SX.sym("beta"), ca.SX.sym("k", 2), ca.SX.sym("d", H, 2)
    S, SR = ca.SX.sym("S", H, 2), ca.SX.sym("SR", H, 2)
    LS, TN = ca.SX.sym("LS", H, 2), ca.SX.sym("TN", H)
    cost, g, xi_prev = 0, [], xi0
    for i in range(H):
        s = v[STEP * i: STEP * (i + 1)]
        xi, pc, du, db, dT, roll, pitch = s[0:2], s[2:4], s[4:6], s[6:8], s[8], s[9], s[10]
        c = ca.vertcat(pc[0] + k[1] * pitch + d[i, 0], pc[1] + k[0] * roll + d[i, 1])
        sd = ca.vertcat(S[i, 0], S[i, 1]) if disturbance else 0
        g.append(xi - (alpha * xi_prev - beta * (c + sd)))
        e = ca.exp(omega * dT)
        for a in range(2):
            sr = SR[i, a] if disturbance else 0
            ad = adapted_term(ca.exp, adapted, a, LS[i, a], TN[i], dT, omega) if adapted else 0
            g.append(du[a] + db[a] - (r[i, a] * E[i] * (e - 1) + (xi_prev[a] - c[a] - sr) * E[i] * e + c[a] - ad))
        q = [w["dcm_error"], w["zmp_offset"], w["step_position"], [WB[i, 0], WB[i, 1]] if N else w["dcm_offset"]]
        for weight, x in zip(q, (xi, pc, du, db)):
            cost += weight[0] * x[0] ** 2 + weight[1] * x[1] ** 2
        cost += w["step_time"] * dT ** 2 + w["hip"][0] * roll ** 2 + w["hip"][1] * pitch ** 2
        du_prev, db_prev = du, db
        for j in range(N):
            b = STEP * H + LATER * (N * i + j)
            duj, dTj, dbj = v[b:b + 2], v[b + 2], v[b + 3:b + 5]
            q = N * i + j
            ej = EL[q] * ca.exp(omega * dTj)
            for a in range(2):
                chain = duj[a] + dbj[a] - du_prev[a] - rho[q, a] * (ej - EL[q]) - db_prev[a] * ej
                g.append(planned[q] * chain + (1 - planned[q]) * dbj[a])
            cost += w["step_position"][0] * duj[0] ** 2 + w["step_position"][1] * duj[1] ** 2
            cost += w["step_time"] * dTj ** 2 + WL[q, 0] * dbj[0] ** 2 + WL[q, 1] * dbj[1] ** 2
            du_prev, db_prev = duj, dbj
        xi_prev = xi
    p = [xi0, ca.vec(r), E, alpha, beta, k, ca.vec(d)] + ([ca.vec(rho), EL, planned, ca.vec(WB), ca.vec(WL)]
                                                         if N else []) + ([ca.vec(S), ca.vec(SR)] if disturbance else []) \
        + ([ca.vec(LS), TN] if adapted else [])
    return {"x": v, "p": ca.vertcat(*p), "f": cost, "g": ca.vertcat(*g)}


def lookahead(problem: Mapping[str, Any], limits: Mapping[str, Any], H: int, N: int, omega: float,
              disabled: Tuple[str, ...] = ()) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(rho (H N, 2), E_later (H N,), planned (H N,), lower (5 N H,), upper (5 N H,)) of the later steps, from
    the problem's phase table by the documented rules (docs/formulation.md §10): stage i in phase p plans the
    steps q = p + 1 .. p + N while each is a single support (not an intermediate double support) before the
    final phase and in the table; rho^1 = u_p + r_i E_i - u_{p+1} (r_i, E_i the consistent variant's),
    rho^{j+1} = u_q + rho^j E^j - u_{q+1}, E^j = e^{omega T_q}; delta u^j within +-step_position_change_max and
    foot_speed_max (T_q + step_time_change_min), delta T^j within [step_time_change_min, max]; not planned: 0."""
    T, tau = np.asarray(problem["horizon_step_duration"]), np.asarray(problem["horizon_time_in_phase"])
    E = np.exp(omega * np.maximum(T - tau, 0.0))
    r = np.asarray(problem["horizon_dcm"]) - np.asarray(problem["horizon_foothold"])
    foot_table = np.asarray(problem.get("horizon_phase_foothold", np.zeros((0, 2))), float)
    dur_table = np.asarray(problem.get("horizon_phase_duration", np.zeros(0)), float)
    ds_table = np.asarray(problem.get("horizon_phase_double_support", np.zeros(len(dur_table), bool)), bool)
    phases = np.asarray(problem["horizon_phase"])
    last = problem["phase_count"] - 1
    shorten = 0.0 if "step-timing" in disabled else limits["step_time_change_min"]
    du_max, speed = np.array(limits["step_position_change_max"], float), np.array(limits["foot_speed_max"], float)
    rho, EL, planned = np.zeros((H * N, 2)), np.ones(H * N), np.zeros(H * N)
    lo, hi = np.zeros(LATER * N * H), np.zeros(LATER * N * H)
    for i in range(H):
        k0 = int(phases[i] - phases[0])
        start = np.asarray(problem["horizon_foothold"][i], float) + r[i] * E[i]
        for j in range(N):
            q, kq, b = int(phases[i]) + j + 1, k0 + j + 1, LATER * (N * i + j)
            lo[b + 3:b + 5], hi[b + 3:b + 5] = -FREE, FREE
            ok = 0 <= k0 and kq < len(dur_table) and 1 <= q < last and not ds_table[kq] and \
                (j == 0 or planned[N * i + j - 1])
            if not ok:
                continue
            planned[N * i + j] = 1.0
            rho[N * i + j] = start - foot_table[kq]
            EL[N * i + j] = math.exp(omega * dur_table[kq])
            start = foot_table[kq] + rho[N * i + j] * EL[N * i + j]
            if "step-position" not in disabled:
                reach = np.minimum(du_max, speed * max(dur_table[kq] + shorten, 0.0))
                lo[b:b + 2], hi[b:b + 2] = -reach, reach
            if "step-timing" not in disabled:
                lo[b + 2], hi[b + 2] = limits["step_time_change_min"], limits["step_time_change_max"]
    return rho, EL, planned, lo, hi


def offset_weights(EL: np.ndarray, planned: np.ndarray, H: int, N: int, dcm_offset, at_end: bool = False,
                   normalised: bool = False) -> Tuple[np.ndarray, np.ndarray]:
    """(W_b (H, 2), W_later (H N, 2)): the delta b weights of the lookahead (docs/formulation.md §10) from
    :func:`lookahead`'s E_later and planned: w_db everywhere; ``at_end`` (lookahead_slack_at_end): only on each
    stage's last planned delta b^j (its own delta b keeps w_db when nothing is planned); ``normalised``
    (lookahead_slack_normalised): a planned delta b^j weighted w_db / (E^1 ... E^j)^2."""
    wdb = np.asarray(dcm_offset, float)
    WB, WL = np.tile(wdb, (H, 1)), np.tile(wdb, (H * N, 1))
    for i in range(H):
        count = 0
        while count < N and planned[N * i + count]:
            count += 1
        if at_end and count:
            WB[i] = 0.0
        growth = 1.0
        for j in range(count):
            growth *= EL[N * i + j]
            if normalised:
                WL[N * i + j] = wdb / growth ** 2
            if at_end and j < count - 1:
                WL[N * i + j] = 0.0
    return WB, WL


def known_cmp_shift(problem: Mapping[str, Any], H: int, delta: float, kp: float, kd: float,
                    cmp_per_hip_accel) -> np.ndarray:
    """(H, 2) CMP shift of the loop's return PD -kp theta - kd theta' along the torso's free motion
    under it, sampled at the stage starts (x from pitch, y from roll); zeros without a PD."""
    from scipy.linalg import expm

    step = expm(np.array([[0.0, 1.0], [-kp, -kd]]) * delta)
    state = np.array([problem["torso_angle"], problem["torso_velocity"]], dtype=float)  # columns (roll, pitch)
    out = np.zeros((H, 2))
    for i in range(H):
        pd = -kp * state[0] - kd * state[1]
        out[i] = (cmp_per_hip_accel[1] * pd[1], cmp_per_hip_accel[0] * pd[0])
        state = step @ state
    return out


def disturbance_terms(shift, K: int, H: int, omega: float, delta: float) -> Tuple[np.ndarray, np.ndarray]:
    """(S, S_rel), each (H, 2), of the disturbance feedforward with estimate ``shift`` [m] (x, y) held over
    the first K stages (docs/formulation.md §11): stage i < K holds it for h_i = (K - i) Delta, so
    S_i = shift in its dynamics and S_rel,i = shift (1 - e^{-omega h_i}) in its end-of-step relation;
    zero on the later stages. Append ``S.T.reshape(-1), S_rel.T.reshape(-1)`` to the parameters of
    :func:`nlp` (``disturbance=True``)."""
    S, SR = np.zeros((H, 2)), np.zeros((H, 2))
    for i in range(min(K, H)):
        S[i] = shift
        SR[i] = np.asarray(shift, dtype=float) * (1.0 - math.exp(-omega * (K - i) * delta))
    return S, SR


def adapted_term(exp, mode: int, axis: int, L, T, dT, omega: float):
    """b(T + dT) - b(T) of the periodic gait with stride L on ``axis`` (docs/formulation.md §12): forward (0)
    b = L / (e^{omega T} - 1) (mode 1, the stride kept) or, mode 2, the stride L T'/T with its foothold change
    L dT / T; lateral (1) b = -L / (1 + e^{omega T}) (alternating strides). ``exp``: math.exp or casadi's."""
    Tp = T + dT
    E0, Ep = exp(omega * T), exp(omega * Tp)
    if axis == 1:
        return -L / (1 + Ep) + L / (1 + E0)
    if mode == 1:
        return L / (Ep - 1) - L / (E0 - 1)
    return L * dT / T + (L * Tp / T) / (Ep - 1) - L / (E0 - 1)


def adapted_strides(problem: Mapping[str, Any], H: int) -> Tuple[np.ndarray, np.ndarray]:
    """(L (H, 2), T (H,)) of ``adapted_offset`` from a problem dict by the documented rule: stage i's stride
    u_next - u_i when its phase p is a single support (1 <= p, p + 1 < the final phase, not an intermediate double
    support) and the phase table's next phase is not an intermediate double support; else 0. T: the stage's
    ``horizon_step_duration``."""
    phases = np.asarray(problem["horizon_phase"])
    feet = np.asarray(problem["horizon_foothold"], float)
    table = np.asarray(problem.get("horizon_phase_foothold", np.zeros((0, 2))), float)
    ds_table = np.asarray(problem.get("horizon_phase_double_support", np.zeros(len(table), bool)), bool)
    ds = np.asarray(problem.get("horizon_double_support", np.zeros(H, bool)), bool)
    last = problem["phase_count"] - 1
    L = np.zeros((H, 2))
    for i in range(H):
        p = int(phases[i])
        if p < 1 or p + 1 >= last or ds[i]:
            continue
        k = p - int(phases[0]) + 1
        if len(table):
            if 1 <= k < len(table) and not ds_table[k]:
                L[i] = table[k] - feet[i]
        elif p == problem["phase"] and not problem["double_support"]:
            L[i] = np.asarray(problem["next_foothold"], float) - np.asarray(problem["support_foot"], float)
    return L, np.asarray(problem["horizon_step_duration"], float)[:H]


def levers(problem: Mapping[str, Any], variant: str, omega: float, delta: float
           ) -> Tuple[np.ndarray, np.ndarray, float, float]:
    """(E (H,), r (H, 2), alpha, beta) from a problem dict (formulation.hpp)."""
    T, tau = problem["horizon_step_duration"], problem["horizon_time_in_phase"]
    if variant == "consistent":
        alpha = math.exp(omega * delta)
        return (np.exp(omega * np.maximum(T - tau, 0.0)), problem["horizon_dcm"] - problem["horizon_foothold"],
                alpha, alpha - 1.0)
    return (np.exp(omega * (T - problem["time_in_phase"])), np.array(problem["horizon_dcm"]), 1.0 + omega * delta,
            omega * delta)


def parameters(problem: Mapping[str, Any], levers_: Tuple[np.ndarray, np.ndarray, float, float],
               cmp_per_hip_accel, shift=None) -> np.ndarray:
    """The NLP's parameter vector for one problem (``shift``: :func:`known_cmp_shift`, default none)."""
    E, r, alpha, beta = levers_
    d = np.zeros((len(E), 2)) if shift is None else np.asarray(shift)
    return np.concatenate([problem["dcm_error"], r.T.reshape(-1), E, [alpha, beta], cmp_per_hip_accel,
                           d.T.reshape(-1)])


#: magnitude used as "unbounded" for the states and delta_b (formulation.hpp, nmpc::kFree)
FREE = 1e3


def bounds(problem: Mapping[str, Any], variant: str, limits: Mapping[str, Any], H: int, delta: float,
           disabled: Tuple[str, ...] = (), return_pd: Tuple[float, float] = (0.0, 0.0)) -> Tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of v (11 H) for one problem dict, written from the documented rules:

    * control ZMP within the foot (eq. (8)); consistent, current phase: in double support the
      support region between the feet (``zmp_offset_min/max``), in single support the foot
      within the support region, a region that misses the foot giving the foot's nearest edge;
    * delta u within +-step_position_change_max (eq. (9)); consistent: only where the next
      foothold can still move (the current phase if ``step_adjustable``, later phases 1 ..
      last-1), else 0; foot speed (eqs. (11)-(12)) around the previous delta u over the stage's
      look-ahead time (consistent: one control period at stage 0, i Delta after; reference:
      min(control period, Delta) at stage 0, (i + 1) Delta after), only in the current phase for
      the consistent variant; an empty interval collapses to the previous value, clamped;
    * delta T within [step_time_change_min, max] (eq. (10)); consistent: 0 in the final phase
      and never below tau - T (the step cannot end before the stage's own time);
    * hip within +-hip_accel_max (eq. (9)); consistent stage 0 also within the hip command
      interval (the torso's interval minus the return PD with ``return_pd`` = (kp, kd), the
      controller's return_kp/kd: ``problem.hip_command_interval``), an empty intersection giving
      the interval's midpoint, clamped;
    * states and delta_b: +-FREE.
    """
    consistent = variant == "consistent"
    zmax = np.zeros(2) if "ankle" in disabled else np.array(limits["zmp_offset_max"], float)
    du_max = np.array(limits["step_position_change_max"], float)
    speed = np.array(limits["foot_speed_max"], float)
    hip_max = np.zeros(2) if "hip" in disabled else np.array(limits["hip_accel_max"], float)
    t_lo0 = 0.0 if "step-timing" in disabled else limits["step_time_change_min"]
    t_hi0 = 0.0 if "step-timing" in disabled else limits["step_time_change_max"]
    last = problem["phase_count"] - 1
    prev = np.array(problem["previous_step_position_change"], float)
    lo, hi = np.empty(STEP * H), np.empty(STEP * H)
    for i in range(H):
        phase = int(problem["horizon_phase"][i])
        tau, T = problem["horizon_time_in_phase"][i], problem["horizon_step_duration"][i]
        current = phase == problem["phase"]
        o = STEP * i
        lo[o:o + 2], hi[o:o + 2] = -FREE, FREE      # xi_{i+1}
        lo[o + 6:o + 8], hi[o + 6:o + 8] = -FREE, FREE  # delta b
        zl, zh = -zmax, zmax.copy()
        if consistent and current and problem["double_support"] and "ankle" not in disabled:
            zl, zh = np.array(problem["zmp_offset_min"], float), np.array(problem["zmp_offset_max"], float)
        elif consistent and current:
            zl = np.maximum(zl, problem["zmp_offset_min"])
            zh = np.maximum(np.minimum(zh, problem["zmp_offset_max"]), zl)
            zl, zh = np.minimum(zl, zmax), np.minimum(zh, zmax)
        lo[o + 2:o + 4], hi[o + 2:o + 4] = zl, zh
        ul, uh = -du_max, du_max.copy()
        adjustable = "step-position" not in disabled
        if consistent:
            later_double = bool(problem.get("horizon_double_support", np.zeros(H, bool))[i])  # no foot lands
            adjustable = adjustable and (problem["step_adjustable"] if current else 1 <= phase < last and not later_double)
        if not adjustable:
            ul, uh = np.zeros(2), np.zeros(2)
        elif not consistent or current:
            if consistent:
                look = problem["control_period"] if i == 0 else i * delta
            else:
                look = min(problem["control_period"], delta) if i == 0 else (i + 1) * delta
            ul, uh = np.maximum(ul, prev - speed * look), np.minimum(uh, prev + speed * look)
            empty = ul > uh
            ul[empty] = uh[empty] = np.clip(prev, -du_max, du_max)[empty]
        lo[o + 4:o + 6], hi[o + 4:o + 6] = ul, uh
        tl, th = t_lo0, t_hi0
        if consistent:
            if phase >= last:
                tl = th = 0.0
            tl = min(max(tl, tau - T), th)
        lo[o + 8], hi[o + 8] = tl, th
        hl, hh = -hip_max, hip_max.copy()
        if consistent and i == 0:
            cmd_lo, cmd_hi = hip_command_interval(problem, *return_pd)
            hl = np.maximum(hl, cmd_lo)
            hh = np.minimum(hh, cmd_hi)
            empty = hl > hh
            mid = np.clip(0.5 * (cmd_lo + cmd_hi), -hip_max, hip_max)
            hl[empty] = hh[empty] = mid[empty]
        lo[o + 9:o + 11], hi[o + 9:o + 11] = hl, hh
    return lo, hi
