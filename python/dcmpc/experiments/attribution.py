"""Strategy attribution: how much of a push's DCM error each strategy corrected.

Decomposition (per horizontal axis; derivation in ``docs/attribution.md``). The plant integrates
the DCM exactly under the CMP held over one tick h (docs/formulation.md §1), and the loop logs,
for tick k, the DCM ξ_k after that tick's push increment, the CMP p_k it then applies, the
support foot u_k and the control ZMP p_c,k. With a = e^{ωh}:

    ξ_{k+1}     = a ξ_k − (a − 1) p_k + κ_{k+1},            κ = F/m (1.5 h² + h/ω)  (push kick)
    ξ^ref_{k+1} = a ξ^ref_k − (a − 1) z_k + δu_{k+1}        (z_k: the pattern's CMP over the tick,
                                                              δu: the step-position shift of the
                                                              reference at a touchdown)

so the DCM error e = ξ − ξ^ref obeys (eq. (5) of the paper, discretised exactly, plus the terms
the paper's "the pattern does not violate the LIPFM" removes)

    e_{k+1} = a e_k + κ_{k+1} − (a − 1) [p_c,k + (p_k − u_k − p_c,k) + (u_k − z_k)] − δu_{k+1}.
                                          ankle    hip (J θ''/(m g))   support foot vs pattern

Multiplying by the discount e^{−ω(t_{k+1} − t_0)} (t_0: the push start) turns the unstable
recursion into a telescoping sum: over a window [t_0, t_1]

    e(t_0) + Σ push kicks  =  A + H + S + T + P + R,

    A = Σ (1 − e^{−ωh}) e^{−ω(t_k − t_0)} p_c,k                  ankle (control ZMP)
    H = Σ (1 − e^{−ωh}) e^{−ω(t_k − t_0)} (p_k − zmp_k)          hip (CMP shift J θ''/(m g), as applied)
    F = Σ_touchdowns e^{−ω(t_td − t_0)} δu  (the footholds), split as
        S = Σ_touchdowns e^{−ω(t_td^nom − t_0)} δu                step position: δu as if it
                                                                   landed on the nominal schedule
        L = F − S                                                 the step time's leverage on δu
    M = Σ (1 − e^{−ωh}) e^{−ω(t_k − t_0)} (u_k − z_k),  split as
        P = the same sum with (u − z) of the unpushed walk at the same (phase, time in phase)
        T = M − P + L                                             step timing (δT)
    R = e^{−ω(t_1 − t_0)} e(t_1)                                  residual: error left at t_1 (≈ δb)

(t_td^nom: when the same step starts in the unpushed walk). A touchdown that comes earlier than
planned makes its δu act sooner, i.e. with a larger discount factor: that gain is the step time's
doing, so it is credited to step timing. Walking in place the footholds do not move with the step
time at all, and this is the only way an earlier step helps; with δT ≡ 0 every touchdown is on the
nominal schedule and L = 0 exactly.

Every term is in metres of DCM error referred to the push start (what an instantaneous DCM shift
at t_0 would have to be to have the same effect); the left side is the disturbance to correct.
A strategy's share is its term divided by the disturbance, so the shares (with P and R) sum to 1
exactly; ``abs_shares`` divide |term| by Σ|terms|. The identity is exact for the logged
trajectory (the test checks closure to 1e-9 m on real pushes). T contains the earlier/later
CMP switch and the pattern's catch-up after the phase clock jumped (the reference DCM is produced
by preview control on the phase clock). With δT ≡ 0 the pattern's u − z is the same function of
(phase, time in phase) as in the unpushed walk except for one small effect: the preview pattern is
not exactly invariant to the step-position shift of foot and reference at a touchdown (its
truncated preview gains do not cancel the state's position gain), so T is then not 0 but tiny
(2.9e-7 m, 3e-6 of the disturbance, for a 300 N forward push with step timing disabled). P (the preview pattern's own
CMP ripple around the support foot, which the paper's eq. (5) assumes zero) is not a strategy;
it is reported so that nothing is hidden.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Dict, Optional

import numpy as np

from ..errors import ScenarioError

if TYPE_CHECKING:  # pragma: no cover
    from ..result import Result

#: Strategy terms in report order (``pattern`` is not a strategy; see the module doc).
STRATEGIES = ("ankle", "hip", "step_position", "step_timing", "residual")
TERMS = STRATEGIES + ("pattern",)
#: |disturbance| below this [m] gives shares None (an unpushed walk has nothing to attribute).
MIN_DISTURBANCE = 1e-6
#: Default window: from the push start to the second touchdown after it (the pushed step and the next).
DEFAULT_TOUCHDOWNS = 2
AXES = ("x", "y")


def _omega(result: "Result") -> float:
    rb = result.scenario.robot
    return math.sqrt(rb["gravity"] / rb["com_height"])


def _pattern_mismatch(result: "Result", omega: float, h: float) -> Dict[str, np.ndarray]:
    """u_k − z_k per tick (last tick: 0): support foot minus the pattern's CMP over the tick."""
    a = math.exp(omega * h)
    phase = result["phase"]
    touchdown = np.flatnonzero(np.diff(phase) != 0) + 1
    out = {}
    for ax in AXES:
        ref = result["dcm_ref_" + ax]
        jump = np.zeros_like(ref)
        jump[touchdown] = result["step_position_change_" + ax][touchdown - 1]
        z = np.zeros_like(ref)
        z[:-1] = (a * ref[:-1] - ref[1:] + jump[1:]) / (a - 1.0)
        mis = result["zmp_ref_" + ax] - z
        mis[-1] = 0.0
        out[ax] = mis
    return out


def _lookup_nominal(result: "Result", nominal: "Result",
                    mismatch_nominal: Dict[str, np.ndarray]) -> Dict[str, np.ndarray]:
    """The unpushed walk's u − z at each tick's (phase, time in phase); 0 past the nominal phase end."""
    h = result.scenario.simulation["tick"]
    n_phase = nominal["phase"].astype(int)
    n_tau = np.rint(nominal["time_in_phase"] / h).astype(np.int64)
    r_phase = result["phase"].astype(int)
    r_tau = np.rint(result["time_in_phase"] / h).astype(np.int64)
    out = {ax: np.zeros(len(result.t)) for ax in AXES}
    for j in np.unique(r_phase):
        rows = np.flatnonzero(n_phase == j)
        mine = np.flatnonzero(r_phase == j)
        if not len(rows):
            continue
        # the nominal phase's ticks in time-in-phase order (its last tick's z is defined: it is not the log end
        # unless this is the walk's last phase)
        index = np.full(int(n_tau[rows].max()) + 1, -1, dtype=np.int64)
        index[n_tau[rows]] = rows
        tau = r_tau[mine]
        ok = tau < len(index)
        found = np.full(len(mine), -1, dtype=np.int64)
        found[ok] = index[tau[ok]]
        hit = found >= 0
        for ax in AXES:
            out[ax][mine[hit]] = mismatch_nominal[ax][found[hit]]
    return out


def unpushed(result: "Result") -> "Result":
    """The same scenario without the push (same controller), simulated."""
    from ..simulation import simulate

    return simulate(result.scenario, {"push.force": [0.0, 0.0], "push.duration": 0.05})


def _check_nominal(result: "Result", nominal: "Result") -> None:
    """The nominal walk must be the same scenario (every table but the push) and must not be pushed."""
    mine, theirs = result.scenario.to_dict(), nominal.scenario.to_dict()
    differ = [t for t in mine if t != "push" and mine[t] != theirs.get(t)]
    if differ:
        raise ScenarioError("nominal", "must be the same scenario without the push; it differs in "
                            + ", ".join(f"[{t}]" for t in differ))
    if nominal.scenario.has_push():
        raise ScenarioError("nominal", "must be the unpushed walk (see attribution.unpushed), but it has a push")


def _window(result: "Result", window_s: Optional[float]) -> Dict[str, Any]:
    t = result.t
    h = result.scenario.simulation["tick"]
    push_start = result.core_summary.get("push_start_time_s")
    if push_start is None or push_start < 0:
        push_start = None
        # unpushed: start where the scenario's push would have started (nominal schedule)
        p = result.scenario.push
        nps = result.nominal_phase_start_times
        j = min(int(p["step"]) + 1, len(nps) - 1)
        t0 = float(nps[j] + p["time"])
    else:
        t0 = float(push_start)
    k0 = min(int(np.searchsorted(t, t0 - 0.5 * h)), len(t) - 1)
    if window_s is not None:
        if not (isinstance(window_s, (int, float)) and math.isfinite(window_s) and window_s > 0):
            raise ScenarioError("window_s", f"must be a number > 0 s, got {window_s!r}")
        k1 = int(np.searchsorted(t, t[k0] + window_s - 0.5 * h))
        rule = f"push start + {window_s:g} s"
    else:
        touchdowns = np.flatnonzero(np.diff(result["phase"]) != 0) + 1
        later = touchdowns[touchdowns > k0]
        k1 = int(later[DEFAULT_TOUCHDOWNS - 1]) if len(later) >= DEFAULT_TOUCHDOWNS else len(t) - 1
        rule = f"push start to the {DEFAULT_TOUCHDOWNS}nd touchdown after it"
    truncated = k1 > len(t) - 1
    k1 = min(k1, len(t) - 1)
    if truncated or (window_s is None and k1 == len(t) - 1):
        rule += " (cut at the end of the log: " + result.outcome() + ")"
    return {"k0": k0, "k1": k1, "start_s": float(t[k0]), "end_s": float(t[k1]), "rule": rule,
            "pushed": push_start is not None}


def _terms(result: "Result", k0: int, k1: int, omega: float, nominal_mismatch: Dict[str, np.ndarray],
           mismatch: Dict[str, np.ndarray], nominal_starts: np.ndarray) -> Dict[str, Dict[str, float]]:
    h = result.scenario.simulation["tick"]
    m = result.scenario.robot["mass"]
    t = result.t
    phase = result["phase"]
    disc = np.exp(-omega * (t - t[k0]))
    ks = np.arange(k0, k1)
    lever = (1.0 - math.exp(-omega * h)) * disc[ks]
    td = np.flatnonzero(np.diff(phase) != 0) + 1
    td = td[(td > k0) & (td <= k1)]
    # the discount each touchdown would have had on the unpushed walk's schedule (same phase)
    td_phase = phase[td].astype(int)
    t_nom = np.where(td_phase < len(nominal_starts), nominal_starts[np.minimum(td_phase, len(nominal_starts) - 1)],
                     t[td])
    disc_nom = np.exp(-omega * (t_nom - t[k0]))
    out = {}
    for ax in AXES:
        pc = result["zmp_offset_" + ax]
        zmp = result["zmp_" + ax]
        cmp = result["cmp_" + ax]
        err = result["dcm_error_" + ax]
        kick = result["push_force_" + ax] / m * (1.5 * h * h + h / omega)
        mis = float(np.sum(lever * mismatch[ax][ks]))
        du = result["step_position_change_" + ax][td - 1]
        pattern = float(np.sum(lever * nominal_mismatch[ax][ks]))
        d = {
            "ankle": float(np.sum(lever * pc[ks])),
            "hip": float(np.sum(lever * (cmp[ks] - zmp[ks]))),
            "step_position": float(np.sum(disc_nom * du)),
            "step_timing": mis - pattern + float(np.sum((disc[td] - disc_nom) * du)),
            "residual": float(disc[k1] * err[k1]),
            "pattern": pattern,
        }
        initial = float(err[k0] - kick[k0])
        pushes = float(np.sum(disc[k0:k1 + 1] * kick[k0:k1 + 1]))
        d["_initial"] = initial
        d["_push"] = pushes
        out[ax] = d
    return out


def _shares(contrib: Dict[str, float], disturbance: float) -> Dict[str, Any]:
    total_abs = sum(abs(contrib[k]) for k in TERMS)
    shares = {k: (contrib[k] / disturbance if abs(disturbance) >= MIN_DISTURBANCE else None) for k in TERMS}
    abs_shares = {k: (abs(contrib[k]) / total_abs if total_abs >= MIN_DISTURBANCE else None) for k in TERMS}
    return {"shares": shares, "abs_shares": abs_shares}


def attribute(result: "Result", *, window_s: Optional[float] = None, axis: Optional[str] = None,
              nominal: Optional["Result"] = None) -> Dict[str, Any]:
    """Attribute the DCM-error correction of a pushed walk to the strategies (see the module doc).

    Args:
        result: the pushed walk.
        window_s: window length from the push start [s] (> 0); None: to the 2nd touchdown after the
            push start (the pushed step and the next), or the end of the log if it comes first.
        axis: ``"x"``, ``"y"`` or None (along the push direction: the applied impulse's unit vector;
            x for an unpushed walk).
        nominal: the same scenario without the push (for the pattern term P); None: simulated here
            (one more walk, typically < 1 s).

    Returns a JSON-ready dict: ``contributions_m`` (term -> m, referred to the push start),
    ``shares`` (term / disturbance; None when |disturbance| < 1e-6 m), ``abs_shares``,
    ``disturbance_m`` (= initial error + discounted push kicks), ``total_m`` (sum of the terms),
    ``closure_error_m`` (total − disturbance), ``per_axis`` (the same for x and y), ``window``,
    ``direction``, ``omega``, ``recovered``.
    """
    if axis not in (None, "x", "y"):
        raise ScenarioError("axis", f"must be 'x', 'y' or None (push direction), got {axis!r}")
    omega = _omega(result)
    h = result.scenario.simulation["tick"]
    win = _window(result, window_s)
    if nominal is None:
        nominal = unpushed(result) if win["pushed"] else result
    else:
        _check_nominal(result, nominal)
    mismatch = _pattern_mismatch(result, omega, h)
    nominal_mismatch = _lookup_nominal(result, nominal, _pattern_mismatch(nominal, omega, h))
    nominal_starts = np.asarray(nominal.core_summary["phase_start_times_s"], dtype=float)
    per_axis = _terms(result, win["k0"], win["k1"], omega, nominal_mismatch, mismatch, nominal_starts)

    if axis is None:
        ix, iy = result.core_summary.get("applied_impulse_Ns", (0.0, 0.0))
        norm = math.hypot(ix, iy)
        direction = (ix / norm, iy / norm) if norm > 0 else (1.0, 0.0)
        along = "push direction" if norm > 0 else "x (no push)"
    else:
        direction = (1.0, 0.0) if axis == "x" else (0.0, 1.0)
        along = axis

    def project(key: str) -> float:
        return direction[0] * per_axis["x"][key] + direction[1] * per_axis["y"][key]

    def report(get) -> Dict[str, Any]:
        contrib = {k: get(k) for k in TERMS}
        initial, pushes = get("_initial"), get("_push")
        disturbance = initial + pushes
        total = sum(contrib.values())
        out = {"contributions_m": contrib, "initial_error_m": initial, "push_m": pushes,
               "disturbance_m": disturbance, "total_m": total, "closure_error_m": total - disturbance}
        out.update(_shares(contrib, disturbance))
        return out

    out = {"along": along, "direction": list(direction), "omega": omega,
           "window": {"start_s": win["start_s"], "end_s": win["end_s"], "rule": win["rule"]},
           "recovered": result.recovered, "reference": "metres of DCM error referred to the window start"}
    out.update(report(project))
    out["per_axis"] = {ax: report(lambda key, ax=ax: per_axis[ax][key]) for ax in AXES}
    return out
