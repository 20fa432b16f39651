"""``ceiling_max_push``: the largest push that ANY controller with our limits could recover.

The "theoretical ceiling" of the Fig. 4 map (method, assumptions and validation: ``docs/ceiling.md``).
For the same LIPFM, the same limits (those of the scenario's ``nmpc``/``baseline`` controller, after its
preset, ``[controller.limits]`` and ``disable``) and the same rectangular push as
:func:`dcmpc.experiments.max_push.max_push`, it maximises the push force ``F`` over everything a
controller can choose for the **whole remaining walk**: the CMP offset on every tick, the hip (torso)
acceleration, every later foothold and every later step duration.

* State at the push start: the unpushed walk of the scenario's controller at the push tick (the pushed
  walk is identical until then): DCM, torso angle/rate, the step change already applied, footholds.
* For fixed step durations the problem is a linear program in (CMP offsets, step changes, hip, F). The
  DCM is linear in all of them (exact per-tick propagation, the push as the plant applies it), only the
  DCM at the walk's end is constrained, and every input has its own bounds, so the LP reduces to
  intervals and is solved in closed form (:func:`evaluate_timing`), except the torso motion, whose
  range of DCM shifts is a small LP (:func:`hip_range`, HiGHS, two solves per horizon length).
* Step durations enter nonlinearly: a grid of ``time_grid`` s over the pushed and the next step, then
  coordinate sweeps over every step's duration at ``time_tolerance`` s (1 tick by default).

``nominal_impulse_Ns`` = ``max_force_N`` x ``duration`` (the paper's convention, as max_push).
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

import numpy as np

from ..controllers import limited_parameters, limited_types
from ..errors import ScenarioError
from ..fields import Float, Int, fmt_number
from ..scenario import Source, load_scenario
from ..simulation import simulate
from .max_push import unit_direction as normalised_direction

DURATION = Float(0.05, "push duration", "s", lo=0.0, hi=10.0, lo_open=True)
#: method options (``**method_options``): name -> field (default, doc, unit, range)
OPTIONS = {
    "time_grid": Float(0.05, "coarse grid of the enumerated step durations", "s", lo=0.001, hi=1.0),
    "time_tolerance": Float(0.001, "resolution of the coordinate sweeps over the step durations", "s", lo=0.001,
                            hi=1.0),
    "timing_steps": Int(20, "steps (from the pushed one) whose duration is optimised; later: nominal", "",
                        lo=0, hi=200),
    "sample_ticks": Int(10, "plant ticks per LP sample (1 = every tick, exact hip model)", "", lo=1, hi=100),
    "hip_fine_window": Float(1.0, "time after the push sampled at sample_ticks (later: 5x coarser)", "s",
                             lo=0.0, hi=100.0),
    "hip_horizon": Float(2.5, "hip LP horizon; later torso motion enters through a bound (docs)", "s",
                         lo=0.0, hi=100.0, lo_open=True),
    # default: simulation.rest_dcm_error, the tolerance of the walks' "at rest" (dcmpc.verdict)
    "terminal_margin": Float(None, "slack on the final capture region (per axis, each side)", "m", lo=0.0, hi=100.0),
}


def _option(options: Mapping[str, Any], name: str):
    field = OPTIONS[name]
    value = options.get(name, field.default)
    return None if value is None else field.parse(value, f"ceiling.{name}")


def unit_direction(direction: Sequence[float]) -> Tuple[float, float]:
    """Normalised push direction; zero or non-finite raises ScenarioError (key ``ceiling.direction``)."""
    return normalised_direction(direction, "ceiling.direction")


# ----------------------------------------------------------------------------------- the problem data


@dataclass
class Axis:
    """Per-axis constants (x: pitch hip, y: roll hip)."""

    xi0: float            # DCM at the push tick [m]
    zb: float             # |CMP offset from the phase's reference ZMP| bound (ankle) [m]
    z_final: float        # the same in the final double support: the support region between the feet [m]
    du_max: float         # |step change| bound [m]
    foot_speed: float     # swing-foot speed bound of the step change [m/s]
    du_prev: float        # step change applied on the tick before the push [m]
    hip_lever: float      # CMP shift per rad/s^2 (J/(m g)) [m s^2/rad]
    accel_max: float      # applied torso acceleration bound (0: hip off) [rad/s^2]
    velocity_max: float   # [rad/s]
    angle_min: float      # [rad]
    angle_max: float      # [rad]
    q0: float             # torso angle at the push tick [rad]
    v0: float             # torso rate at the push tick [rad/s]
    refs: np.ndarray      # reference ZMP (support foot / DS centre) per phase at the push time [m]
    direction: float      # push direction component
    # the unpushed walk from the push tick on (row k: tick k), for the reaction-delay bound
    # (dcmpc.experiments.ceiling_bound.causal_ceiling): CMP [m], step change [m], torso angle [rad], rate [rad/s]
    walk_cmp: Optional[np.ndarray] = None
    walk_step_change: Optional[np.ndarray] = None
    walk_torso_angle: Optional[np.ndarray] = None
    walk_torso_rate: Optional[np.ndarray] = None


@dataclass
class Problem:
    omega: float
    tick: float
    mass: float
    p0: int               # pushed phase
    last: int             # final double-support phase
    elapsed_ticks: int    # ticks of the pushed phase before the push tick
    nominal_ticks: List[int]  # nominal duration of every phase in ticks
    push_ticks: int
    axes: Tuple[Axis, Axis]
    terminal_margin: float
    sample_ticks: int
    carry_step_change: bool = False  # simulation.carry_step_change_over_touchdown


def _limits(sc) -> Tuple[Any, str]:
    """The controller parameters whose limits the ceiling uses, and where they came from."""
    return limited_parameters(sc), f"{sc.controller['type']} preset {sc.controller.get('preset')}"


def _build_problem(base, unit: Tuple[float, float], duration: float, terminal_margin: float,
                   sample_ticks: int) -> Tuple[Problem, Dict[str, Any]]:
    params, source = _limits(base)
    lim = base.robot
    torso = lim["torso"]
    settings = base.simulation
    dt = settings["tick"]
    mass = lim["mass"]
    omega = math.sqrt(lim["gravity"] / lim["com_height"])
    if not math.isclose(omega, params.omega, rel_tol=1e-12):  # pragma: no cover - guards a changed builder
        raise RuntimeError("omega of the controller parameters differs from the robot's")

    walk = simulate(base.replace({"push.force": [0.0, 0.0]}))
    if not walk.recovered:
        raise ScenarioError("scenario", f"the walk is not recovered even without a push ({walk.outcome()}); the "
                            "ceiling starts from the unpushed walk's state at the push start")
    p0 = base.push["step"] + 1
    phase = walk["phase"]
    tis = walk["time_in_phase"]
    rows = np.flatnonzero((phase == p0) & (tis >= base.push["time"] - 1e-9))
    in_phase = np.flatnonzero(phase == p0)
    if rows.size == 0:
        raise ScenarioError("push.time", f"the unpushed walk's step {base.push['step']} ends before "
                            f"{fmt_number(base.push['time'])} s (it lasts {len(in_phase) * dt:.3f} s)")
    i0 = int(rows[0])
    elapsed = i0 - int(in_phase[0])
    nominal = walk.nominal_footholds
    last = nominal.shape[0] - 1
    shift = walk.footholds[p0] - nominal[p0]  # every phase >= p0 carries the same shift at the push time
    refs = nominal + shift
    starts = walk.nominal_phase_start_times
    nominal_ticks = [int(round((starts[j + 1] - starts[j]) / dt)) for j in range(last + 1)]

    lims = params.limits
    half = (lim["foot_length"] / 2.0, lim["foot_width"] / 2.0)
    # final double support: the controllers put the ZMP anywhere between the feet
    # (dcmpc::control_zmp_range); around the final centre the feet are +-pelvis_width/2 apart in y and,
    # after the last step's change, up to step_position_change_max apart: a relaxation that covers it
    last_step = [0.0, 0.0] if getattr(params, "disable_step_position", False) else list(lims.step_position_change_max)
    final_region = [half[i] + (0.5 * lim["pelvis_width"] if i == 1 else 0.0) + float(last_step[i]) for i in range(2)]
    pd_bound = [0.0, 0.0]
    if settings["torso_return_pd"]:
        for a in range(2):
            pd_bound[a] = (torso["return_kp"] * max(abs(torso["angle_min"][a]), abs(torso["angle_max"][a])) +
                           torso["return_kd"] * torso["velocity_max"][a])
    axes = []
    disable = lambda flag: bool(getattr(params, flag, False))  # noqa: E731 (baseline has no disable flags)
    # the unpushed walk from the push tick to its pushed phase's end (the reaction-delay bound fixes the
    # first ticks' inputs to these)
    rows_after = slice(i0, int(in_phase[-1]) + 1)
    for i, (name, hip) in enumerate((("x", 1), ("y", 0))):  # x <- pitch (index 1), y <- roll (index 0)
        cmd_max = 0.0 if disable("disable_hip") else float(lims.hip_accel_max[hip])
        accel = 0.0 if cmd_max == 0.0 else min(torso["accel_max"][hip], cmd_max + pd_bound[hip])
        prev = float(walk["step_position_change_" + name][i0 - 1]) if elapsed > 0 else 0.0
        axes.append(Axis(
            xi0=float(walk["dcm_" + name][i0]),
            zb=0.0 if disable("disable_ankle") else min(float(lims.zmp_offset_max[i]), half[i]),
            z_final=0.0 if disable("disable_ankle") else final_region[i],
            du_max=0.0 if disable("disable_step_position") else float(lims.step_position_change_max[i]),
            foot_speed=float(lims.foot_speed_max[i]), du_prev=prev,
            hip_lever=float(params.cmp_per_hip_accel[hip]), accel_max=accel,
            velocity_max=torso["velocity_max"][hip], angle_min=torso["angle_min"][hip],
            angle_max=torso["angle_max"][hip],
            q0=float(walk["torso_" + ("pitch" if hip else "roll")][i0]),
            v0=float(walk["torso_rate_" + ("pitch" if hip else "roll")][i0]),
            refs=refs[:, i].copy(), direction=unit[i],
            walk_cmp=np.asarray(walk["cmp_" + name][rows_after], dtype=float),
            walk_step_change=np.asarray(walk["step_position_change_" + name][rows_after], dtype=float),
            walk_torso_angle=np.asarray(walk["torso_" + ("pitch" if hip else "roll")][rows_after], dtype=float),
            walk_torso_rate=np.asarray(walk["torso_rate_" + ("pitch" if hip else "roll")][rows_after], dtype=float)))
    timing = (0.0, 0.0) if disable("disable_step_timing") else (lims.step_time_change_min,
                                                                 lims.step_time_change_max)
    prob = Problem(omega=omega, tick=dt, mass=mass, p0=p0, last=last, elapsed_ticks=elapsed,
                   nominal_ticks=nominal_ticks, push_ticks=int(math.floor(duration / dt + 1e-9)) + 1,
                   axes=(axes[0], axes[1]), terminal_margin=terminal_margin, sample_ticks=sample_ticks,
                   carry_step_change=bool(settings["carry_step_change_over_touchdown"]))
    info = {"limits_from": source, "push_tick_time_s": float(walk.t[i0]), "timing_range_s": list(timing),
            "limits": {"zmp_offset_max_m": [axes[0].zb, axes[1].zb],
                       "step_position_change_max_m": [axes[0].du_max, axes[1].du_max],
                       "foot_speed_max_m_per_s": [axes[0].foot_speed, axes[1].foot_speed],
                       "torso_accel_max_rad_per_s2": [axes[0].accel_max, axes[1].accel_max],
                       "step_time_change_s": list(timing)}}
    return prob, info


# ----------------------------------------------------------------------------------- hip LP


def _hip_constants(omega: float, dt: float, n: int) -> Dict[str, float]:
    """One sample of n ticks: the hip's DCM term sum_j c_j a_j = (c_last v1 - c0 v0 + W Vb) / dt and the
    bounds of the relaxation (docs/ceiling.md, "hip"); dev_mid and dev_b are in units of accel_max dt."""
    e = math.exp(omega * dt)
    c = (e - 1.0) * np.exp(omega * dt * np.arange(n - 1, -1, -1))  # c_j, j = 0..n-1
    out = {"c0": float(c[0]), "clast": float(c[-1]), "W": float(c[0] - c[-1]), "dev_mid": 0.0, "dev_b": 0.0}
    if n >= 2:
        j = np.arange(1, n)
        out["dev_mid"] = float(np.minimum(j, n - j).sum() / (n - 1))
    if n >= 3:
        wb = (c[:-1] - c[1:]) / (c[0] - c[-1])
        out["dev_b"] = float((n - 2) * 0.5 * np.abs(wb - 1.0 / (n - 1)).sum())
    return out


def hip_samples(total_ticks: int, sample_ticks: int, fine_ticks: int) -> List[int]:
    """Sample lengths [ticks] from the push tick to the walk's end: ``sample_ticks`` over the first
    ``fine_ticks``, 5x longer afterwards (the relaxation is valid for any length, only less tight)."""
    out, k = [], 0
    while k < total_ticks:
        n = min(sample_ticks if k < fine_ticks else 5 * sample_ticks, total_ticks - k)
        out.append(n)
        k += n
    return out


def hip_range(ax: Axis, omega: float, dt: float, samples: Sequence[int]) -> Tuple[float, float, int]:
    """Smallest and largest hip contribution to the DCM, discounted to the push tick:
    lever * sum_i e^{-omega t_{i+1}} sum_j c_j a_j over every torso motion the per-tick clamp allows
    (relaxed per sample, exact for 1-tick samples). Two LPs; returns (lo, hi, number of variables)."""
    if ax.accel_max <= 0.0 or ax.hip_lever <= 0.0:
        return 0.0, 0.0, 0
    from scipy.optimize import linprog
    from scipy.sparse import coo_matrix

    A, vmax = ax.accel_max, ax.velocity_max
    eps = 2.0 * vmax * dt  # the per-tick clamp can overshoot the angle limits by at most two ticks of motion
    lo: List[float] = []
    hi: List[float] = []

    def var(lb: float, ub: float) -> int:
        lo.append(lb)
        hi.append(ub)
        return len(lo) - 1

    M = len(samples)
    v = [var(min(max(ax.v0, -vmax), vmax), min(max(ax.v0, -vmax), vmax))] + [var(-vmax, vmax) for _ in range(M)]
    q0 = min(max(ax.q0, ax.angle_min - eps), ax.angle_max + eps)
    q = [var(q0, q0)] + [var(ax.angle_min - eps, ax.angle_max + eps) for _ in range(M)]
    cost: Dict[int, float] = {}
    eq: List[Tuple[Dict[int, float], float]] = []
    ub: List[Tuple[Dict[int, float], float]] = []
    consts: Dict[int, Dict[str, float]] = {}
    t = 0
    for i, n in enumerate(samples):
        cst = consts.setdefault(n, _hip_constants(omega, dt, n))
        t += n
        w = ax.hip_lever * math.exp(-omega * dt * t) / dt
        cost[v[i + 1]] = cost.get(v[i + 1], 0.0) + w * cst["clast"]
        cost[v[i]] = cost.get(v[i], 0.0) - w * cst["c0"]
        for sg in (1.0, -1.0):  # |v_{i+1} - v_i| <= A n dt
            ub.append(({v[i + 1]: sg, v[i]: -sg}, A * n * dt))
        if n == 1:  # exact: the plant's theta += theta'_old dt
            eq.append(({q[i + 1]: 1.0, q[i]: -1.0, v[i]: -dt}, 0.0))
            continue
        b = var(-vmax, vmax)  # interior velocities, weighted as in the DCM term
        u = var(-vmax, vmax) if n >= 3 else b  # interior velocities, uniform average (the angle)
        cost[b] = cost.get(b, 0.0) + w * cst["W"]
        eq.append(({q[i + 1]: 1.0, q[i]: -1.0, v[i]: -dt, u: -(n - 1) * dt}, 0.0))
        for sg in (1.0, -1.0):
            ub.append(({u: sg, v[i]: -0.5 * sg, v[i + 1]: -0.5 * sg}, A * dt * cst["dev_mid"]))
            for sd in (1.0, -1.0):
                ub.append(({u: sg, v[i]: -0.5 * (sg + sd), v[i + 1]: -0.5 * (sg - sd)}, A * n * dt / 2.0))
            if n >= 3:
                ub.append(({b: sg, u: -sg}, A * dt * cst["dev_b"]))
    nv = len(lo)

    def matrix(rows):
        ri = [r for r, (coef, _) in enumerate(rows) for _ in coef]
        ci = [c for coef, _ in rows for c in coef]
        vals = [x for coef, _ in rows for x in coef.values()]
        return coo_matrix((vals, (ri, ci)), shape=(len(rows), nv)).tocsr(), np.array([r for _, r in rows])

    A_eq, b_eq = matrix(eq)
    A_ub, b_ub = matrix(ub)
    c = np.zeros(nv)
    for k, val in cost.items():
        c[k] = val
    out = []
    for sign in (1.0, -1.0):  # min, then max
        res = linprog(sign * c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=list(zip(lo, hi)),
                      method="highs")
        if res.status != 0:  # pragma: no cover - the torso standing still is always feasible
            raise RuntimeError(f"hip LP failed: {res.message}")
        out.append(float(c @ res.x))
    return out[0], out[1], nv


def hip_tail_bound(ax: Axis, omega: float, dt: float, from_tick: int, to_tick: Optional[int] = None) -> float:
    """Bound on |hip contribution| (discounted) of the ticks from_tick <= k < to_tick, whatever the torso
    does within its limits: the smaller of (summation by parts with |v| <= v_max)
    2 v_max lever (e^{w dt} - 1)/dt e^{-w (from_tick+1) dt} and (|a| <= a_max, the weights telescope)
    a_max lever (e^{-w from_tick dt} - e^{-w to_tick dt})."""
    if ax.accel_max <= 0.0 or ax.hip_lever <= 0.0:
        return 0.0
    by_rate = (2.0 * ax.velocity_max * ax.hip_lever * math.expm1(omega * dt) / dt *
               math.exp(-omega * (from_tick + 1) * dt))
    if to_tick is None:
        return by_rate
    by_accel = ax.accel_max * ax.hip_lever * (math.exp(-omega * from_tick * dt) - math.exp(-omega * to_tick * dt))
    return min(by_rate, by_accel)


# ----------------------------------------------------------------------------------- one timing


def evaluate_timing(prob: Problem, phase_ticks: Sequence[int], hip: Any) -> Dict[str, Any]:
    """Largest F for fixed durations ``phase_ticks`` (ticks of phases p0..last, the first one counted
    from the phase start). ``hip(axis_index, total_ticks) -> (lo, hi)``. The LP over CMP offsets, step
    changes, hip and F is solved in closed form (it reduces to intervals, docs/ceiling.md); only the hip
    range needs an LP. Returns ``{"F": float or None (infeasible), ...}``."""
    dt, w = prob.tick, prob.omega
    p0, last = prob.p0, prob.last
    ticks_in = [n - (prob.elapsed_ticks if j == p0 else 0) for j, n in zip(range(p0, last + 1), phase_ticks)]
    total = int(sum(ticks_in))
    ends = np.cumsum(ticks_in) * dt
    starts = ends - np.array(ticks_in) * dt
    T = float(ends[-1])
    kk = np.arange(min(prob.push_ticks, total))
    # the plant adds (F/m)(1.5 dt^2 + dt/w) to the DCM at the start of tick k, i.e. e^{-w k dt} at the push tick
    push_unit = float(np.sum(np.exp(-w * dt * kk))) * (1.5 * dt * dt + dt / w) / prob.mass
    lo_F, hi_F = 0.0, math.inf
    per_axis = []
    for a, ax in enumerate(prob.axes):
        refs = ax.refs[p0:last + 1]
        # everything discounted to the push tick (divided by e^{w T}): well conditioned
        base = (ax.xi0 - float(np.sum(refs * (np.exp(-w * starts) - np.exp(-w * ends)))) -
                ax.refs[last] * math.exp(-w * T))
        gain = push_unit * ax.direction
        steps_lo = steps_hi = 0.0
        du = []
        for s, j in enumerate(range(p0, last)):
            reach = ax.foot_speed * dt * ticks_in[s]
            if j == p0:
                lb, ub = max(-ax.du_max, ax.du_prev - reach), min(ax.du_max, ax.du_prev + reach)
                if lb > ub:
                    lb = ub = min(max(ax.du_prev, -ax.du_max), ax.du_max)
            else:
                # from 0 at the step start; when the loop carries the last change over the touchdown, the
                # start is the previous step's change: relaxed to the whole range
                lim = ax.du_max if prob.carry_step_change else min(ax.du_max, reach)
                lb, ub = -lim, lim
            e = math.exp(-w * float(ends[s]))
            steps_lo += e * lb
            steps_hi += e * ub
            du.append((lb, ub))
        t_final = float(starts[-1])  # the final double support begins
        ankle = ax.zb * (1.0 - math.exp(-w * t_final)) + ax.z_final * (math.exp(-w * t_final) - math.exp(-w * T))
        hip_lo, hip_hi = hip(a, total)
        region = (ax.z_final + prob.terminal_margin) * math.exp(-w * T)
        upper = steps_hi + ankle + hip_hi + region  # base + gain F <= upper
        lower = steps_lo - ankle + hip_lo - region  # base + gain F >= lower
        if gain > 0.0:
            hi_F = min(hi_F, (upper - base) / gain)
            lo_F = max(lo_F, (lower - base) / gain)
        elif gain < 0.0:
            hi_F = min(hi_F, (lower - base) / gain)
            lo_F = max(lo_F, (upper - base) / gain)
        elif not lower <= base <= upper:
            hi_F = -math.inf
        per_axis.append({"base": base, "gain": gain, "du_range": du, "ankle": ankle, "hip": (hip_lo, hip_hi),
                         "steps": (steps_lo, steps_hi), "region": region})
    feasible = lo_F <= hi_F and hi_F >= 0.0
    return {"F": (hi_F if feasible else None), "per_axis": per_axis, "horizon_s": T, "total_ticks": total}


# ----------------------------------------------------------------------------------- timing search


def _binding_axis(r: Dict[str, Any], force: float) -> Optional[str]:
    """The axis whose bound gives the maximum (None when no axis bounds it)."""
    best, name = math.inf, None
    for label, ax in zip("xy", r["per_axis"]):
        if ax["gain"] != 0.0:
            upper = ax["steps"][1] + ax["ankle"] + ax["hip"][1] + ax["region"]
            lower = ax["steps"][0] - ax["ankle"] + ax["hip"][0] - ax["region"]
            f = ((upper if ax["gain"] > 0 else lower) - ax["base"]) / ax["gain"]
            if abs(f - force) < best:
                best, name = abs(f - force), label
    return name


def _timing_candidates(prob: Problem, timing: Tuple[float, float], steps: int) -> List[Tuple[int, int]]:
    """Allowed tick range (lo, hi) of the durations of the first ``steps`` adjustable phases."""
    dt = prob.tick
    out = []
    for j in range(prob.p0, min(prob.p0 + steps, prob.last)):
        nom = prob.nominal_ticks[j]
        lo = int(round((nom * dt + timing[0]) / dt))
        hi = int(round((nom * dt + timing[1]) / dt))
        if j == prob.p0:  # the step cannot end before the push tick (one tick at least)
            lo = max(lo, prob.elapsed_ticks + 1)
            hi = max(hi, lo)
        out.append((max(lo, 1), max(hi, 1)))
    return out


def _grid(lo: int, hi: int, step: int) -> List[int]:
    pts = list(range(lo, hi + 1, max(step, 1)))
    if pts[-1] != hi:
        pts.append(hi)
    return pts


@dataclass
class Setup:
    """A prepared ceiling problem (:func:`setup`): the problem data, the options, the timing ranges, and
    ``evaluate(free ticks) -> F`` with its caches (shared by the search and the certified bound)."""

    prob: Problem
    info: Dict[str, Any]
    options: Dict[str, Any]
    scenario: Any
    unit: Tuple[float, float]
    duration: float
    ranges: List[Tuple[int, int]]   # tick range of the durations of the timed steps (from the pushed one)
    nominal: List[int]              # nominal ticks of the phases p0..last
    hip: Any                        # (axis index, total ticks) -> (lo, hi)
    cache: Dict[Tuple[int, ...], Dict[str, Any]]
    hips: Dict[Tuple[int, int], Tuple[float, float]]
    hip_vars: List[int]

    def timing(self, free: Sequence[int]) -> Dict[str, Any]:
        """:func:`evaluate_timing` for the timed steps' ticks ``free`` (later phases nominal), cached."""
        key = tuple(int(v) for v in free)
        if key not in self.cache:
            self.cache[key] = evaluate_timing(self.prob, list(key) + self.nominal[len(key):], self.hip)
        return self.cache[key]

    def evaluate(self, free: Sequence[int]) -> float:
        f = self.timing(free)["F"]
        return -math.inf if f is None else f


def setup(scenario: Source = None, overrides: Optional[Mapping[str, Any]] = None, *,
          direction: Sequence[float] = (1.0, 0.0), step: Optional[int] = None, time_s: Optional[float] = None,
          duration: Optional[float] = None, **method_options: Any) -> Setup:
    """The ceiling problem of :func:`ceiling_max_push` (same arguments), before any timing search."""
    unknown = sorted(set(method_options) - set(OPTIONS))
    if unknown:
        raise ScenarioError(f"ceiling.{unknown[0]}", f"unknown option; valid: {', '.join(OPTIONS)}")
    opts = {name: _option(method_options, name) for name in OPTIONS}
    unit = unit_direction(direction)
    ov: Dict[str, Any] = dict(overrides or {})
    for key, value in (("push.step", step), ("push.time", time_s)):
        if value is not None:
            ov[key] = value
    if duration is None:
        duration = ov.get("push.duration")
    if duration is not None:
        ov["push.duration"] = duration = DURATION.parse(duration, "push.duration")
    base = load_scenario(scenario, ov)
    if base.push.get("profile"):
        raise ScenarioError("push.profile", "the ceiling needs a rectangular push (force and duration), not a "
                            "profile")
    if duration is None:
        duration = base.push.get("duration") or DURATION.default
    if base.controller["type"] not in limited_types():
        base = base.replace({"controller.type": "nmpc"})
    base = base.replace({"push.duration": duration, "push.force": [unit[0], unit[1]]})

    margin = opts["terminal_margin"] if opts["terminal_margin"] is not None else base.simulation["rest_dcm_error"]
    prob, info = _build_problem(base, unit, duration, margin, opts["sample_ticks"])
    timing = tuple(info["timing_range_s"])
    ranges = _timing_candidates(prob, timing, opts["timing_steps"])
    nominal = [prob.nominal_ticks[j] for j in range(prob.p0, prob.last + 1)]
    cache: Dict[Tuple[int, ...], Dict[str, Any]] = {}
    hips: Dict[Tuple[int, int], Tuple[float, float]] = {}
    hip_vars = [0]
    fine_ticks = int(round(opts["hip_fine_window"] / prob.tick))

    horizon_ticks = int(round(opts["hip_horizon"] / prob.tick))

    def hip(a: int, total: int) -> Tuple[float, float]:
        # the LP covers [0, ticks) with ticks = min(total, hip_horizon) rounded down to whole coarse
        # samples (few distinct LPs); the rest of the walk enters through hip_tail_bound
        ticks = min(total, horizon_ticks)
        ticks -= ticks % (5 * prob.sample_ticks)
        key = (a, ticks)
        if key not in hips:
            lo_h, hi_h, nv = (hip_range(prob.axes[a], prob.omega, prob.tick,
                                        hip_samples(ticks, prob.sample_ticks, fine_ticks)) if ticks > 0 else (0, 0, 0))
            hips[key] = (lo_h, hi_h)
            hip_vars[0] = max(hip_vars[0], nv)
        lo_h, hi_h = hips[key]
        tail = hip_tail_bound(prob.axes[a], prob.omega, prob.tick, ticks, total) if total > ticks else 0.0
        return lo_h - tail, hi_h + tail

    return Setup(prob=prob, info=info, options=opts, scenario=base, unit=unit, duration=duration, ranges=ranges,
                 nominal=nominal, hip=hip, cache=cache, hips=hips, hip_vars=hip_vars)


def ceiling_max_push(scenario: Source = None, overrides: Optional[Mapping[str, Any]] = None, *,
                     direction: Sequence[float] = (1.0, 0.0), step: Optional[int] = None,
                     time_s: Optional[float] = None, duration: Optional[float] = None,
                     **method_options: Any) -> Dict[str, Any]:
    """Largest push force along ``direction`` that any controller with the scenario's limits could recover.

    Args:
        scenario, overrides: the walk, as for :func:`dcmpc.experiments.max_push.max_push` (``controller.*``,
            ``push.step``, ... overrides; the push force is replaced). The limits are those of the
            scenario's ``nmpc`` or ``baseline`` controller; any other controller type is replaced by
            ``nmpc`` with its default preset (``flat-foot``).
        direction: push direction [dx, dy] (normalised; zero is an error).
        step, time_s: push start (step index, s since that step began); default: the scenario's.
        duration: push duration [s] in (0, 10]; default: the scenario's rectangular push's, else 0.05 s.
        method_options: ``time_grid`` (s, default 0.05, [0.001, 1]): coarse grid of the pushed and the
            next step's durations; ``time_tolerance`` (s, 0.001, [0.001, 1]): resolution of the
            coordinate sweeps that refine them; ``timing_steps`` (0..200, default 20): steps whose
            duration is optimised (later ones: nominal); ``sample_ticks`` (1..100, default 10): plant
            ticks per hip-LP sample (1: the exact per-tick torso model); ``hip_fine_window`` (s, 1.0,
            [0, 100]): time after the push sampled that finely (later: 5x coarser); ``hip_horizon``
            (s, 2.5, (0, 100]): hip-LP length, later torso motion enters through a bound;
            ``terminal_margin`` (m, default ``simulation.rest_dcm_error``, [0, 100]): slack on the final
            capture region.

    Returns:
        JSON-ready dict: ``max_force_N``, ``nominal_impulse_Ns``, ``direction``, ``step``, ``time_s``,
        ``duration_s``, ``method``, ``wall_time_s``, ``optimal`` (``feasible``, ``step_durations_s``,
        ``step_time_changes_s``, ``binding_axis``, ``capacity_m`` per axis, ``step_position_change_range_m``,
        ``horizon_s``), ``timings_evaluated``, ``coordinate_sweeps``, ``hip_lp_pairs``, ``limits_from``,
        ``limits``, ``push_tick_time_s``, ``options``, ``scenario_file``.

    Raises:
        ScenarioError: invalid scenario, direction, push or method option (one line, naming the key).
    """
    t0 = time.perf_counter()
    st = setup(scenario, overrides, direction=direction, step=step, time_s=time_s, duration=duration,
               **method_options)
    prob, info, opts, base, duration = st.prob, st.info, st.options, st.scenario, st.duration
    ranges, nominal, cache, hips, hip_vars = st.ranges, st.nominal, st.cache, st.hips, st.hip_vars
    unit, hip = st.unit, st.hip

    def evaluate(free: Tuple[int, ...]) -> float:
        return st.evaluate(free)

    grid = max(1, int(round(opts["time_grid"] / prob.tick)))
    tol = max(1, int(round(opts["time_tolerance"] / prob.tick)))
    # 1. coarse grid over the first two timed steps (later ones start at nominal, clipped into range)
    start = [min(max(nominal[i], lo), hi) for i, (lo, hi) in enumerate(ranges)]
    axes_grid = [_grid(lo, hi, grid) for lo, hi in ranges[:2]]
    best, best_f = tuple(start), evaluate(tuple(start))
    for combo in itertools.product(*axes_grid):
        cand = tuple(combo) + tuple(start[len(axes_grid):])
        f = evaluate(cand)
        if f > best_f + 1e-9:
            best, best_f = cand, f
    # 2. coordinate sweeps: each timed step over its whole range at time_tolerance, until a sweep
    #    changes nothing
    sweeps = 0
    for sweeps in range(1, 51):
        improved = False
        for d, (lo, hi) in enumerate(ranges):
            for value in _grid(lo, hi, tol):
                c = best[:d] + (value,) + best[d + 1:]
                f = evaluate(c)
                if f > best_f + 1e-9:
                    best, best_f, improved = c, f, True
        if not improved:
            break
    r = cache[best]
    if r["F"] is None:
        force, opt = 0.0, {"feasible": False}
    else:
        ticks = list(best) + nominal[len(best):]
        durations = [t * prob.tick for t in ticks]
        force = r["F"]
        opt = {"feasible": True,
               "step_durations_s": durations[:-1],
               "step_time_changes_s": [d - n * prob.tick for d, n in zip(durations[:-1], nominal[:-1])],
               "binding_axis": _binding_axis(r, force),
               # capacities in DCM metres discounted to the push tick (docs/ceiling.md): what each
               # strategy can absorb at most, and what the push at max_force_N puts in
               "capacity_m": [{"ankle": ax["ankle"], "hip": list(ax["hip"]), "steps": list(ax["steps"]),
                               "final_region": ax["region"], "push": ax["gain"] * force,
                               "start_offset": ax["base"]} for ax in r["per_axis"]],
               "step_position_change_range_m": [[list(x) for x in ax["du_range"]] for ax in r["per_axis"]],
               "horizon_s": r["horizon_s"], "hip_lp_variables": hip_vars[0]}
    return {
        "max_force_N": float(force),
        "nominal_impulse_Ns": float(force * duration),
        "direction": [unit[0], unit[1]],
        "step": base.push["step"],
        "time_s": base.push["time"],
        "duration_s": duration,
        "method": "interval-lp (closed form + hip LP, HiGHS) over a step-time grid and pattern search",
        "optimal": opt,
        "timings_evaluated": len(cache),
        "coordinate_sweeps": sweeps,
        "hip_lp_pairs": len(hips),
        "limits_from": info["limits_from"],
        "limits": info["limits"],
        "push_tick_time_s": info["push_tick_time_s"],
        "options": opts,
        "wall_time_s": time.perf_counter() - t0,
        "scenario_file": base.source,
    }
