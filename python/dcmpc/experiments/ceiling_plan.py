"""The ceiling's plan per tick: what the optimum of :mod:`dcmpc.experiments.ceiling` does, as signals.

For fixed step durations the ceiling's LP reduces, per axis, to one equation (docs/ceiling.md, §2)

    base + gain F = sum_s e^{-w t_s} du_s + sum_k w_k p_k + H + e^{-w T} e_end,

every term with its own interval [lo_i, hi_i]. At a force F <= the maximum for that timing, the plan
puts every input at the same fraction of its range, u_i = lo_i + alpha (hi_i - lo_i) with
alpha = (base + gain F - sum lo)/(sum hi - sum lo), which solves the equation (at the maximum the binding
axis has alpha = 1 or 0: every strategy at its limit). The torso motion is the convex combination of the
two extreme motions of a per-tick torso LP (:func:`torso_extremes`, the exact plant model with the angle
limits as given and the torso at rest at its end, zero acceleration afterwards: feasible), so the plan is
one input sequence of the plant. Its DCM is then propagated tick by tick exactly as the plant does.
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Sequence, Tuple

import numpy as np

from .ceiling import Axis, Problem, Setup, evaluate_timing


def torso_extremes(ax: Axis, omega: float, dt: float, ticks: int) -> Tuple[np.ndarray, np.ndarray]:
    """Per-tick torso accelerations [rad/s^2] (two arrays of ``ticks``) that minimise and maximise the
    hip's discounted DCM term lever sum_k (e^{-w k dt} - e^{-w (k+1) dt}) a_k under the plant's torso
    model (theta'_{k+1} = theta'_k + a_k dt, theta_{k+1} = theta_k + theta'_k dt, |a| <= accel_max,
    |theta'| <= velocity_max, angle in [angle_min, angle_max]) with the torso at rest at the end (so that
    zero acceleration afterwards stays feasible). HiGHS, sparse; zeros when the hip is off."""
    if ticks <= 0 or ax.accel_max <= 0.0 or ax.hip_lever <= 0.0:
        return np.zeros(max(ticks, 0)), np.zeros(max(ticks, 0))
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    n = ticks
    k = np.arange(n)
    # variables: a_0..a_{n-1}, v_0..v_n, q_0..q_n
    ia, iv, iq = 0, n, 2 * n + 1
    nv = 3 * n + 2
    rows, cols, vals = [], [], []
    for j in range(n):
        # v_{j+1} - v_j - dt a_j = 0 ; q_{j+1} - q_j - dt v_j = 0
        rows += [2 * j] * 3 + [2 * j + 1] * 3
        cols += [iv + j + 1, iv + j, ia + j, iq + j + 1, iq + j, iv + j]
        vals += [1.0, -1.0, -dt, 1.0, -1.0, -dt]
    A_eq = coo_matrix((vals, (rows, cols)), shape=(2 * n, nv)).tocsr()
    v0 = min(max(ax.v0, -ax.velocity_max), ax.velocity_max)
    q0 = min(max(ax.q0, ax.angle_min), ax.angle_max)
    bounds = ([(-ax.accel_max, ax.accel_max)] * n + [(v0, v0)] + [(-ax.velocity_max, ax.velocity_max)] * (n - 1)
              + [(0.0, 0.0)] + [(q0, q0)] + [(ax.angle_min, ax.angle_max)] * n)
    cost = np.zeros(nv)
    cost[:n] = ax.hip_lever * (np.exp(-omega * dt * k) - np.exp(-omega * dt * (k + 1)))
    out = []
    for sign in (1.0, -1.0):  # min, then max
        res = linprog(sign * cost, A_eq=A_eq, b_eq=np.zeros(2 * n), bounds=bounds, method="highs")
        if res.status != 0:  # pragma: no cover - braking to rest is feasible from any state within the limits
            raise RuntimeError(f"torso LP failed: {res.message}")
        out.append(np.asarray(res.x[:n], dtype=float))
    return out[0], out[1]


def _durations(prob: Problem, phase_ticks: Sequence[int]) -> List[int]:
    return [n - (prob.elapsed_ticks if j == prob.p0 else 0) for j, n in zip(range(prob.p0, prob.last + 1),
                                                                            phase_ticks)]


def plan(st: Setup, phase_ticks: Sequence[int], force: float, torso_ticks: int = 1500) -> Dict[str, Any]:
    """The ceiling's plan at push force ``force`` [N] for the phase durations ``phase_ticks`` (ticks of the
    phases p0..last, the pushed one counted from its start). ``torso_ticks``: length of the torso LP
    (the torso at rest at its end, zero acceleration afterwards; 1.5 s: later torso motion weighs
    less than e^{-w 1.5 s}, about 1 %).

    Returns per-tick arrays from the push tick (``t_s`` since the push start; ``cmp``, ``zmp_offset``,
    ``hip_cmp``, ``torso_accel``, ``reference_zmp``, ``dcm``: (ticks x 2) [m, rad/s^2]), ``footholds``
    ((steps + 1) x 2 world [m], phases p0..last), ``step_change`` (steps x 2 [m]),
    ``touchdown_s`` (since the push start), ``durations_s`` (phases p0..last-1, whole phases),
    ``alpha`` (per axis, the fraction of every range used), ``max_force_N`` (this timing, with the torso
    LP above), ``final_dcm_error_m`` (|xi_end - final centre| per axis) and ``final_region_m``."""
    prob = st.prob
    dt, w = prob.tick, prob.omega
    ticks_in = _durations(prob, phase_ticks)
    total = int(sum(ticks_in))
    ends = np.cumsum(ticks_in)
    T = total * dt
    nt = min(torso_ticks, total)

    extremes = [torso_extremes(ax, w, dt, nt) for ax in prob.axes]
    kk = np.arange(nt)
    tw = np.exp(-w * dt * kk) - np.exp(-w * dt * (kk + 1))
    hip_vals = [(float(ax.hip_lever * tw @ lo), float(ax.hip_lever * tw @ hi)) for ax, (lo, hi) in
                zip(prob.axes, extremes)]
    r = evaluate_timing(prob, list(phase_ticks), lambda a, _total: hip_vals[a])
    if r["F"] is None:
        raise ValueError("no plan: the timing is infeasible at any force")
    force = min(float(force), float(r["F"]))
    phase_of_tick = np.repeat(np.arange(len(ticks_in)), ticks_in)
    cmp = np.zeros((total, 2))
    offs = np.zeros((total, 2))
    hipc = np.zeros((total, 2))
    acc = np.zeros((total, 2))
    refz = np.zeros((total, 2))
    dcm = np.zeros((total + 1, 2))
    steps = len(ticks_in) - 1
    change = np.zeros((steps, 2))
    feet = np.zeros((steps + 1, 2))
    alphas, final_err, regions = [], [], []
    push_unit = (1.5 * dt * dt + dt / w) / prob.mass
    for a, (ax, pa) in enumerate(zip(prob.axes, r["per_axis"])):
        lo_sum = pa["steps"][0] - pa["ankle"] + pa["hip"][0] - pa["region"]
        hi_sum = pa["steps"][1] + pa["ankle"] + pa["hip"][1] + pa["region"]
        target = pa["base"] + pa["gain"] * force
        alpha = 0.5 if hi_sum <= lo_sum else min(max((target - lo_sum) / (hi_sum - lo_sum), 0.0), 1.0)
        alphas.append(alpha)
        du = np.array([lb + alpha * (ub - lb) for lb, ub in pa["du_range"]])
        change[:, a] = du
        shifts = np.concatenate([[0.0], np.cumsum(du)])  # every later phase moves with the earlier changes
        refs = ax.refs[prob.p0:prob.last + 1] + shifts
        feet[:, a] = refs
        lim = np.where(phase_of_tick == len(ticks_in) - 1, ax.z_final, ax.zb)
        offs[:, a] = (2.0 * alpha - 1.0) * lim
        lo_a, hi_a = extremes[a]
        acc[:nt, a] = lo_a + alpha * (hi_a - lo_a)
        hipc[:, a] = ax.hip_lever * acc[:, a]
        refz[:, a] = refs[phase_of_tick]
        cmp[:, a] = refz[:, a] + offs[:, a] + hipc[:, a]
        # the plant: push increment at the start of each push tick, then exact propagation with the CMP held
        x = ax.xi0
        e = math.exp(w * dt)
        dcm[0, a] = x
        for k in range(total):
            if k < prob.push_ticks:
                x += force * ax.direction * push_unit
            x = cmp[k, a] + (x - cmp[k, a]) * e
            dcm[k + 1, a] = x
        final_err.append(float(abs(x - refs[-1])))
        regions.append(ax.z_final + prob.terminal_margin)
    return {"t_s": np.arange(total) * dt, "cmp": cmp, "zmp_offset": offs, "hip_cmp": hipc, "torso_accel": acc,
            "reference_zmp": refz, "dcm": dcm[:-1], "dcm_end": dcm[-1], "footholds": feet, "step_change": change,
            "touchdown_s": ends[:-1] * dt, "durations_s": [n * dt for n in phase_ticks[:-1]],
            "horizon_s": T, "alpha": alphas, "force_N": force, "max_force_N": float(r["F"]),
            "final_dcm_error_m": final_err, "final_region_m": regions}
