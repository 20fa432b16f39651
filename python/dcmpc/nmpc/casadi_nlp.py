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

Used by ``tests/python/test_nmpc_nlp.py`` (IPOPT agreement) and ``benchmarks/casadi_compare.py``.
"""
from __future__ import annotations

import math
from typing import Any, Dict, Mapping, Tuple

import numpy as np

STEP = 11                          #: variables per stage
COMMAND = [2, 3, 4, 5, 8, 9, 10]   #: p_c, du, dT, hip (roll, pitch) within a stage


def nlp(H: int, omega: float, w: Mapping[str, Any]) -> Dict[str, Any]:
    """CasADi NLP dict over v (11 H) with parameters (xi_0, r (H x 2), E (H), alpha, beta, k_roll, k_pitch,
    d (H x 2))."""
    import casadi as ca

    v = ca.SX.sym("v", STEP * H)
    xi0, r, E = ca.SX.sym("xi0", 2), ca.SX.sym("r", H, 2), ca.SX.sym("E", H)
    alpha, beta, k, d = ca.SX.sym("alpha"), ca.SX.sym("beta"), ca.SX.sym("k", 2), ca.SX.sym("d", H, 2)
    cost, g, xi_prev = 0, [], xi0
    for i in range(H):
        s = v[STEP * i: STEP * (i + 1)]
        xi, pc, du, db, dT, roll, pitch = s[0:2], s[2:4], s[4:6], s[6:8], s[8], s[9], s[10]
        c = ca.vertcat(pc[0] + k[1] * pitch + d[i, 0], pc[1] + k[0] * roll + d[i, 1])
        g.append(xi - (alpha * xi_prev - beta * c))
        e = ca.exp(omega * dT)
        for a in range(2):
            g.append(du[a] + db[a] - (r[i, a] * E[i] * (e - 1) + (xi_prev[a] - c[a]) * E[i] * e + c[a]))
        q = [w["dcm_error"], w["zmp_offset"], w["step_position"], w["dcm_offset"]]
        for weight, x in zip(q, (xi, pc, du, db)):
            cost += weight[0] * x[0] ** 2 + weight[1] * x[1] ** 2
        cost += w["step_time"] * dT ** 2 + w["hip"][0] * roll ** 2 + w["hip"][1] * pitch ** 2
        xi_prev = xi
    return {"x": v, "p": ca.vertcat(xi0, ca.vec(r), E, alpha, beta, k, ca.vec(d)), "f": cost, "g": ca.vertcat(*g)}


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


def levers(problem: Mapping[str, Any], variant: str, omega: float, delta: float
           ) -> Tuple[np.ndarray, np.ndarray, float, float]:
    """(E (H,), r (H, 2), alpha, beta) from a problem dict (formulation.hpp)."""
    T, tau = problem["horizon_step_duration"], problem["horizon_time_in_phase"]
    if variant == "consistent":
        alpha = math.exp(omega * delta)
        return (np.exp(omega * np.maximum(T - tau, 0.0)), problem["horizon_dcm"] - problem["horizon_foothold"],
                alpha, alpha - 1.0)
    return (np.exp(omega * (T - problem["time_in_step"])), np.array(problem["horizon_dcm"]), 1.0 + omega * delta,
            omega * delta)


def parameters(problem: Mapping[str, Any], levers_: Tuple[np.ndarray, np.ndarray, float, float],
               cmp_per_hip_accel, shift=None) -> np.ndarray:
    """The NLP's parameter vector for one problem (``shift``: :func:`known_cmp_shift`, default none)."""
    E, r, alpha, beta = levers_
    d = np.zeros((len(E), 2)) if shift is None else np.asarray(shift)
    return np.concatenate([problem["dcm_error"], r.T.reshape(-1), E, [alpha, beta], cmp_per_hip_accel,
                           d.T.reshape(-1)])
