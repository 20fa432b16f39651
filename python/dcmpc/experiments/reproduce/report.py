"""``results.md``: the paper's numbers beside ours (with the difference), the Fig. 4 map beside
the ceiling, the attribution shares — built from the ``results.json`` dict only."""
from __future__ import annotations

from typing import Any, Dict, List, Optional

from ...plots.robustness_map import ceiling_fractions, common_timings
from .paper import PAPER, value


def _max(results: Dict[str, Any], controller: str, direction: str, time_s: float) -> Optional[Dict[str, Any]]:
    for r in results["fig4"]["controllers"]:
        if r["controller"] == controller and r["direction"] == direction and abs(r["time_s"] - time_s) < 1e-9:
            return r
    return None


def _row(quantity: str, paper_key: Optional[str], ours: Optional[float], unit: str, note: str = "",
         paper: Optional[float] = None) -> Dict[str, Any]:
    ref = value(paper_key) if paper_key else paper
    diff = None if ours is None or ref is None else ours - ref
    # a quantity that is itself a percentage differs in percentage points, not in percent of it
    pct = None if diff is None or not ref or unit == "%" else 100.0 * diff / abs(ref)
    if unit == "%" and diff is not None:
        note = "; ".join(filter(None, [note, "ours − paper in percentage points"]))
    return {"quantity": quantity, "paper": ref, "ours": ours, "difference": diff, "difference_pct": pct,
            "unit": unit, "paper_source": PAPER[paper_key][2] if paper_key else "", "note": note}


def comparisons(results: Dict[str, Any]) -> List[Dict[str, Any]]:
    """Rows: quantity, paper, ours, difference (ours - paper), percent, unit, source, note."""
    rows = []
    for variant, label in (("nmpc", "consistent"), ("nmpc-reference", "reference")):
        fwd = _max(results, variant, "+x", 0.0)
        rows.append(_row(f"max forward push, 2nd step start ({label})", "forward_push_Ns",
                         fwd and fwd["nominal_impulse_Ns"], "N s", "paper: the Fig. 3(a) push, used as the maximum in Sec. IV-B"))
        for d in ("+y", "-y"):
            side = _max(results, variant, d, 0.0)
            rows.append(_row(f"max side push {d}, 2nd step start ({label})", "side_push_Ns",
                             side and side["nominal_impulse_Ns"], "N s", "paper: the Fig. 3(b) push (direction not stated)"))
        no_dt = _max(results, f"{variant} no step-timing", "+x", 0.0)
        rows.append(_row(f"max forward push without step timing ({label})", "no_step_timing_Ns",
                         no_dt and no_dt["nominal_impulse_Ns"], "N s"))
        change = (100.0 * (no_dt["nominal_impulse_Ns"] - fwd["nominal_impulse_Ns"]) / fwd["nominal_impulse_Ns"]
                  if fwd and no_dt and fwd["nominal_impulse_Ns"] else None)
        rows.append(_row(f"loss without step timing ({label})", "no_step_timing_change_pct", change, "%"))
    pf = [r for r in results.get("point_foot", []) if abs(r["time_s"] - 0.4) < 1e-9]
    rows.append(_row("point foot: max push at 0.4 s of the 2nd step", "point_foot_Ns",
                     pf[0]["nominal_impulse_Ns"] if pf else None, "N s", "paper: the Fig. 6 push (stated as recovered)"))
    walks = results.get("walks", {})
    for name, note in (("fig8", "experiment preset, H = 10, this machine, LIPFM simulation"),
                       ("fig3a", "flat-foot preset, H = 15, this machine, LIPFM simulation")):
        if name in walks and "solve_time_mean_us" in walks[name]:
            rows.append(_row(f"mean NMPC solve time ({name} walk)", "solve_time_mean_us",
                             walks[name]["solve_time_mean_us"], "us", note))
    return rows


def _fmt(x: Any, digits: int = 1) -> str:
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, (int, float)):
        return f"{x:+.{digits}f}" if digits < 0 else f"{x:.{digits}f}"
    return str(x)


def _signed(x: Optional[float], digits: int = 1) -> str:
    if x is None:
        return "—"
    return f"{x:+.{digits}f}" if round(x, digits) != 0 else f"{0:.{digits}f}"


def _percent(share: Optional[float]) -> str:
    """A share as a whole percent; a value that rounds to zero is "0 %" (never "−0 %")."""
    if share is None:
        return ""
    value = round(100.0 * share)
    return f"{value + 0:.0f} %"


def markdown(results: Dict[str, Any]) -> str:
    out: List[str] = []
    w = out.append
    w(f"# dcmpc reproduce — results ({'quick grid' if results['quick'] else 'full grid'})\n")
    w(f"dcmpc {results['dcmpc_version']}; pushes of {results['plan']['duration_s']} s; force grid "
      f"{results['plan']['resolution_N']:.0f} N; LIPFM simulation at 1 kHz. 'ours − paper' is signed.\n")
    if results.get("failed_points"):
        w(f"**{len(results['failed_points'])} sweep points failed** (rerun with `--resume`): "
          f"{', '.join(results['failed_points'])}\n")
    w("## The paper's numbers beside ours\n")
    w("| quantity | paper | ours | ours − paper | % | note |")
    w("|---|---:|---:|---:|---:|---|")
    for r in results["comparisons"]:
        w(f"| {r['quantity']} | {_fmt(r['paper'])} {r['unit']} | {_fmt(r['ours'])} {r['unit']} | "
          f"{_signed(r['difference'])} | {_signed(r['difference_pct'])} | {r['note']} |")
    w("\n## Is the paper's own push recovered?\n")
    w("| push | recovered | max DCM error (m) |")
    w("|---|---|---:|")
    for c in results["paper_force_checks"]:
        w(f"| {c['check']} | {_fmt(c['recovered'])} | {c['max_dcm_error_m']:.3f} |")
    w(_map_tables(results))
    w(_per_point_table(results))
    w(_attribution_tables(results))
    w(_walk_tables(results))
    if results.get("figures"):
        w("\n## Figures\n")
        for name, path in results["figures"].items():
            w(f"- {name}: `{path}`")
    if "wall_time_s" in results:
        load = results.get("machine", {}).get("load_average_1min")
        w(f"\nWall time of this run: {results['wall_time_s']:.0f} s"
          + (f" (load average at the start / end: {load[0]:.1f} / {load[1]:.1f} on "
             f"{results['machine']['cpus']} CPUs; solve times are wall-clock on this shared machine)" if load else "")
          + ".")
    return "\n".join(out) + "\n"


def _map_tables(results: Dict[str, Any]) -> str:
    out: List[str] = ["\n## Fig. 4: maximum recoverable push (N s) vs push timing, and the ceiling\n",
                      "Each cell: nominal impulse F × duration in N s (force N). The ceiling is the largest push any controller could "
                      "recover in the same LIPFM with the same limits (docs/ceiling.md); 'share' is the "
                      "controller's mean fraction of it over the timings every row of the table has (named in "
                      "the column head; the same shares as below the Fig. 4 panels), so that the shares compare "
                      "the same pushes. '+' after a value: the search reached "
                      "its force cap (the true maximum is higher); '—': no result at that point (not in this grid, "
                      "or the point failed: see the failed points above).\n"]
    times = results["plan"]["times_s"]
    ctrls = results["fig4"]["controllers"]
    ceil = {(r["direction"], r["time_s"]): r for r in results["fig4"]["ceiling"]}
    labels: List[str] = []
    for r in ctrls:
        if r["controller"] not in labels:
            labels.append(r["controller"])
    fractions = ceiling_fractions(ctrls, results["fig4"]["ceiling"])
    for d in ("+x", "+y", "-y"):
        common = common_timings(ctrls, results["fig4"]["ceiling"], d)
        out.append(f"\n### push {d}\n")
        out.append("| controller | " + " | ".join(f"t = {t:.1f} s" for t in times)
                   + f" | share of ceiling (t = {', '.join(f'{t:g}' for t in common)} s) |")
        out.append("|---|" + "---:|" * (len(times) + 1))
        for label in labels + ["ceiling"]:
            cells = []
            for t in times:
                rec = ceil.get((d, t)) if label == "ceiling" else next(
                    (r for r in ctrls if r["controller"] == label and r["direction"] == d and abs(r["time_s"] - t) < 1e-9),
                    None)
                if rec is None:
                    cells.append("—")
                    continue
                cap = "+" if rec.get("capped") else ""
                cells.append(f"{rec['nominal_impulse_Ns']:.1f}{cap} ({rec['max_force_N']:.0f})")
            if all(c == "—" for c in cells):
                continue
            share = _percent(fractions.get(label, {}).get(d)) if label != "ceiling" else ""
            out.append(f"| {label} | " + " | ".join(cells) + f" | {share} |")
        above = [(r["controller"], r["time_s"]) for r in ctrls if r["direction"] == d
                 and (d, r["time_s"]) in ceil and r["nominal_impulse_Ns"] > ceil[(d, r["time_s"])]["nominal_impulse_Ns"] + 1e-9]
        if above:
            out.append(f"\n**Above the ceiling** (the ceiling's assumptions are violated there): {above}")
    return "\n".join(out)


#: the controllers the per-point table judges, and what each is compared with at every point
PER_POINT = (("nmpc-dominant", "flat-foot-dominant, not Table I", "baseline-retimed"), ("nmpc", "Table I flat foot", "baseline"))
REFERENCE = "nmpc-reference"


def _per_point_table(results: Dict[str, Any]) -> str:
    """Per map point: (max + grid) / ceiling of the default and the Table I NMPC, and whether each is
    >= the baseline and the reference variant there (the criterion of docs/gap.md)."""
    ctrls = results["fig4"]["controllers"]
    ceil = {(r["direction"], r["time_s"]): r["max_force_N"] for r in results["fig4"]["ceiling"]}
    grid = results["plan"]["resolution_N"]

    def force(label: str, d: str, t: float) -> Optional[float]:
        rec = next((r for r in ctrls if r["controller"] == label and r["direction"] == d
                    and abs(r["time_s"] - t) < 1e-9), None)
        return None if rec is None else rec["max_force_N"]

    out = ["\n## Per point: share of the ceiling (max push + grid) / ceiling, and the other controllers\n",
           "A cell: the share, then `≥ b` / `< b` against the baseline in the same walker (flat-foot-dominant: "
           "`baseline-retimed`; Table I: `baseline`) and `≥ r` / `< r` against the reference variant (the released "
           "code) at the same point.\n"]
    for label, name, baseline in PER_POINT:
        rows, worst, below = [], None, []
        for d in ("+x", "+y", "-y"):
            cells = []
            for t in results["plan"]["times_s"]:
                f, c = force(label, d, t), ceil.get((d, t))
                if f is None or not c:
                    cells.append("—")
                    continue
                share = (f + grid) / c
                worst = share if worst is None else min(worst, share)
                marks = []
                for other, tag in ((baseline, "b"), (REFERENCE, "r")):
                    g = force(other, d, t)
                    if g is not None:
                        marks.append(f"≥ {tag}" if f >= g else f"< {tag}")
                        if f < g:
                            below.append(f"{other} at {d} t = {t:g} s")
                cells.append(f"{100 * share:.1f} % " + " ".join(marks))
            rows.append(f"| {d} | " + " | ".join(cells) + " |")
        if worst is None:
            continue
        out.append(f"\n### {label} ({name}): worst point {100 * worst:.1f} %"
                   + (f"; below {', '.join(below)}" if below else "; ≥ the baseline and the reference variant everywhere")
                   + "\n")
        out.append("| push | " + " | ".join(f"t = {t:.1f} s" for t in results["plan"]["times_s"]) + " |")
        out.append("|---|" + "---|" * len(results["plan"]["times_s"]))
        out.extend(rows)
    return "\n".join(out)


def _attribution_tables(results: Dict[str, Any]) -> str:
    rows = results.get("attribution") or []
    if not rows:
        return ""
    from ..attribution import TERMS
    strategies = [s for s in TERMS if any(s in r["attribution"]["shares"] for r in rows)]
    out = ["\n## Strategy attribution (share of the DCM-error correction, docs/attribution.md)\n",
           f"Each run pushes at {100 * results['plan']['attribution_fraction']:.0f} % of that point's max push.\n",
           "| controller | push | t (s) | force (N) | recovered | " + " | ".join(strategies) + " |",
           "|---|---|---:|---:|---|" + "---:|" * len(strategies)]
    for r in rows:
        sh = {k: (v or 0.0) for k, v in r["attribution"]["shares"].items()}
        out.append(f"| {r['controller']} | {r['direction']} | {r['time_s']:.1f} | {r['force_N']:.0f} | "
                   f"{_fmt(r['recovered'])} | " + " | ".join(_percent(sh.get(s, 0.0)) for s in strategies) + " |")
    return "\n".join(out)


def _walk_tables(results: Dict[str, Any]) -> str:
    from ..attribution import TERMS

    walks = results.get("walks") or {}
    out = ["\n## Single walks (Figs. 3, 5, 6, 8)\n",
           "Attribution shares over the push start to the 2nd touchdown after it (docs/attribution.md: a foothold "
           "change counts as step position at the nominal touchdown time; what landing earlier or later adds to it "
           "is credited to step timing, which is how an earlier step helps when walking in place). Solve times "
           "are wall-clock in this run: the median is the controller's cost, the max on a shared machine is "
           "mostly preemption (the process descheduled mid-solve); pinned on a quiet core the worst solve is "
           "0.17 ms at H = 15 (docs/benchmarks.md).\n",
           "| walk | recovered | max DCM error (m) | solve time median / p99 / max (us) | "
           + " | ".join(TERMS) + " |",
           "|---|---|---:|---|" + "---:|" * len(TERMS)]
    for name, r in walks.items():
        st = r.get("solve_time_us") or {}
        shares = (r.get("attribution") or {}).get("shares") or {}
        times = f"{st['median']:.0f} / {st['p99']:.0f} / {st['max']:.0f}" if st else ""
        cells = " | ".join(_percent(shares.get(k)) for k in TERMS)
        out.append(f"| {name} | {_fmt(r['recovered'])} | {r['max_dcm_error_m']:.3f} | {times} | {cells} |")
    return "\n".join(out)
