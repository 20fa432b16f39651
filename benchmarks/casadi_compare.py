"""Our NMPC against CasADi on the same recorded problems (a benchmark, not a test).

The problems are ``--problems`` (default 300) evenly spaced ones of the set that ``dcmpc bench``
replays (every 20th controller call of a nominal walk and of 470 N forward, 320 N +y and 320 N -y
pushed walks; python/dcmpc/experiments/bench.py), kept in walk order. Each method solves them as a
warm-started sequence in the same run, and every solve is timed:

* ``ours (3 SQP)``   the NMPC as on the robot (riccati backend, at most 3 SQP iterations),
                     ``_core.bench_controller`` (C++ timing of compute(), no Python);
* ``ours (converged)`` the same with up to 50 SQP iterations and tolerance 1e-10;
* ``ipopt``          CasADi ``nlpsol('ipopt')``, warm-started from the previous solution (x0);
* ``sqp+qrqp``       CasADi ``sqpmethod`` (exact Hessian) with the ``qrqp`` QP solver, warm start
                     x0 + multipliers;
* ``sqp+qpoases``    the same with ``qpoases``.

The NLP is written from include/dcmpc/controllers/nmpc/formulation.hpp (11 variables per stage,
cost, dynamics, end-of-step relation; the same as tests/python/test_nmpc_nlp.py), with the bounds
the controller reports (``NmpcController.solve(problem)['lower'/'upper']``). CasADi times are
measured two ways: ``wall`` around the Python call (what a caller pays), and ``internal`` =
``solver.stats()['t_wall_total']`` (CasADi's own timer, without the Python call overhead).
The stage-0 command (p_c, delta_u, delta_T, hip) of each method is compared with ours (3 SQP and
converged). Writes benchmarks/results/casadi_compare.{md,json}.

    python benchmarks/casadi_compare.py [--problems 300] [--horizon 15] [--repeats 3]
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np
import casadi as ca

from dcmpc import NMPC, _core
from dcmpc.experiments import bench
from dcmpc.controllers.nmpc.casadi_nlp import COMMAND, STEP, known_cmp_shift, levers, nlp, parameters

GROUPS = {"pc_du_m": [2, 3, 4, 5], "dT_s": [8], "hip_rad_s2": [9, 10]}  # stage-0 command, by unit


def solvers(problem):
    quiet_sqp = {"print_header": False, "print_iteration": False, "print_status": False, "print_time": False,
                 "max_iter": 50, "tol_pr": 1e-10, "tol_du": 1e-10, "error_on_fail": False,
                 "record_time": True}
    return {
        "ipopt": ca.nlpsol("ipopt", "ipopt", problem, {"ipopt.tol": 1e-10, "ipopt.print_level": 0, "print_time": False,
                                                       "ipopt.sb": "yes", "ipopt.bound_relax_factor": 0.0,
                                                       "record_time": True}),
        "sqp+qrqp": ca.nlpsol("sqp_qrqp", "sqpmethod", problem, {
            **quiet_sqp, "qpsol": "qrqp", "qpsol_options": {"print_iter": False, "print_header": False,
                                                            "error_on_fail": False}}),
        "sqp+qpoases": ca.nlpsol("sqp_qpoases", "sqpmethod", problem, {
            **quiet_sqp, "qpsol": "qpoases", "qpsol_options": {"printLevel": "none", "error_on_fail": False}}),
    }


def stats(t):
    t = np.asarray(t)
    return {"median_us": float(np.median(t)), "p90_us": float(np.percentile(t, 90)),
            "p99_us": float(np.percentile(t, 99)), "max_us": float(np.max(t))}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--problems", type=int, default=300)
    ap.add_argument("--horizon", type=int, default=15)
    ap.add_argument("--repeats", type=int, default=3, help="replays of our solver (CasADi: one pass)")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "results",
                                                  "casadi_compare"))
    args = ap.parse_args()
    H = args.horizon

    full = bench.record_set(H)
    pick = np.unique(np.linspace(0, len(full) - 1, min(args.problems, len(full))).round().astype(int))
    problems = [full[i] for i in pick]

    ours = NMPC(horizon=H)
    conv = NMPC(horizon=H, max_sqp_iterations=50, sqp_tolerance=1e-10)
    p = ours.describe()
    omega, delta = p["omega_per_s"], p["stage_time_s"]
    rows = {}
    for name, mpc in (("ours (3 SQP)", ours), ("ours (converged)", conv)):
        r = _core.bench_controller(mpc.controller, problems, args.repeats)
        mpc.controller.reset()
        sols = [mpc.controller.solve(q) for q in problems]  # the same warm-started sequence, for the commands
        rows[name] = {**stats(np.asarray(r["time_us"]).ravel()), "internal": None,
                      "sqp_iterations_max": int(np.max(r["sqp_iterations"])), "failures": 0,
                      "_v": np.array([s["solution"] for s in sols])}
    bounds = [(s["lower"], s["upper"]) for s in (conv.controller.solve(q) for q in problems)]

    problem = nlp(H, omega, p["weights"])
    for name, solver in solvers(problem).items():
        wall, internal, vs, failures, iters = [], [], [], 0, []
        x0 = lam_x = lam_g = None
        for q, (lb, ub) in zip(problems, bounds):
            shift = known_cmp_shift(q, H, delta, p["return_kp"], p["return_kd"], p["cmp_per_hip_accel"])
            par = parameters(q, levers(q, "consistent", omega, delta), p["cmp_per_hip_accel"], shift)
            kw = {"x0": np.zeros(STEP * H) if x0 is None else x0, "p": par, "lbx": lb, "ubx": ub, "lbg": 0, "ubg": 0}
            if name != "ipopt" and lam_x is not None:
                kw.update(lam_x0=lam_x, lam_g0=lam_g)
            t0 = time.perf_counter()
            out = solver(**kw)
            wall.append(1e6 * (time.perf_counter() - t0))
            st = solver.stats()
            internal.append(1e6 * st.get("t_wall_total", float("nan")))
            failures += not st.get("success", False)
            iters.append(st.get("iter_count", -1))
            x0, lam_x, lam_g = out["x"], out["lam_x"], out["lam_g"]
            vs.append(np.asarray(out["x"]).ravel())
        rows[name] = {**stats(wall), "internal": stats(internal), "sqp_iterations_max": int(max(iters)),
                      "failures": int(failures), "_v": np.array(vs)}

    base = rows["ours (3 SQP)"]["median_us"]
    vs = {name: row.pop("_v") for name, row in rows.items()}
    table = []
    for name, row in rows.items():
        row["ratio_median_vs_ours"] = row["median_us"] / base
        for ref in ("3 SQP", "converged"):
            d = np.abs(vs[name] - vs[f"ours ({ref})"])
            row[f"stage0_max_diff_vs_ours_{ref.replace(' ', '').lower()}"] = {
                g: float(d[:, idx].max()) for g, idx in GROUPS.items()}
        row["problems_differing_from_ours_converged"] = int(
            (np.abs(vs[name][:, COMMAND] - vs["ours (converged)"][:, COMMAND]).max(axis=1) > 1e-3).sum())
        table.append({"method": name, **row})
    out = {"horizon": H, "problems": len(problems), "our_repeats": args.repeats, "casadi_version": ca.__version__,
           "machine": bench.machine(), "methods": table}
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out + ".json", "w") as f:
        json.dump(out, f, indent=2)
    m = out["machine"]
    lines = [f"# NMPC vs CasADi, H = {H}, {len(problems)} recorded problems (warm-started sequence)", "",
             f"Machine: {m['cpus']} cores, {m['processor']}, load average {m['load_average_1_5_15']}; "
             f"CasADi {ca.__version__}. Times in µs per solve; CasADi `wall` includes the Python call, "
             "`internal` is CasADi's t_wall_total.", "",
             "| method | median | p90 | p99 | max | internal median | internal p90 | median / ours | max iter | "
             "failures | stage-0 Δ vs ours (3 SQP): p_c,δu [m] / δT [s] / hip [rad/s²] | Δ vs ours (converged) | "
             "problems with Δ > 1e-3 vs converged |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]

    def delta(d):
        return " / ".join(f"{d[g]:.1e}" for g in GROUPS)

    for r in table:
        i = r["internal"]
        internal = f"{i['median_us']:.1f} | {i['p90_us']:.1f}" if i else "– | –"
        lines.append(f"| {r['method']} | {r['median_us']:.1f} | {r['p90_us']:.1f} | {r['p99_us']:.1f} | "
                     f"{r['max_us']:.1f} | {internal} | {r['ratio_median_vs_ours']:.1f} | {r['sqp_iterations_max']} | "
                     f"{r['failures']} | {delta(r['stage0_max_diff_vs_ours_3sqp'])} | "
                     f"{delta(r['stage0_max_diff_vs_ours_converged'])} | {r['problems_differing_from_ours_converged']} |")
    lines += ["", "failures: solves whose CasADi stats report success = False (qrqp / qpOASES sub-QP failures or "
              "the 50-iteration cap); max iter: SQP / IPOPT iterations."]
    with open(args.out + ".md", "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    print("wrote", args.out + ".{md,json}")


if __name__ == "__main__":
    main()
