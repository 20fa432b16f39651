#!/usr/bin/env python3
"""The real-time table of the second real-time pass in one command (docs/benchmarks.md, "The real-time table").

Builds the C++ replay driver (benchmarks/build_tools.sh: benchmarks/nmpc_replay_profile.cpp against this
tree, Release, portable), then runs it pinned to one core (``taskset -c CORE``) for every horizon and both
recorded sets of benchmarks/replay_sets.hpp (reference: the 1522-problem replay set of ``dcmpc bench``;
ceiling: the walks pushed near the ceiling), each problem REPEATS times, and writes per call and per sub-QP
the median, p90, p99, p99.9, max and ``max_of_min`` (the largest over problems, resp. sub-QPs, of the
fastest of the repeats: the worst case without preemption), the sub-QP iteration counts, the sub-QPs that
reached the QP budget (capped) or were finished by the QP fallback, and the worst call and sub-QP, with
the machine, the load average before and after each run and the commit, to
``benchmarks/results/realtime_table.{md,json}`` (or --out PREFIX). The per-sub-QP time is the solver's
(prepare + solve of the Riccati active set), not the filling of the stage data.

    python benchmarks/realtime_table.py [--horizons 10 15 20 30 40] [--sets reference ceiling]
                                        [--repeats 5] [--core 1] [--build-dir DIR] [--out PREFIX]

About 10-20 s per (H, set) on a quiet core, plus the build (a few minutes the first time). Rerun it
on a quiet machine for the closing numbers; under load the wall times move (see the load columns).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def git(*args: str) -> str:
    try:
        return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        return ""


def machine() -> dict:
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"platform": platform.platform(), "cpu": cpu, "cores": os.cpu_count(), "python": sys.version.split()[0]}


def load() -> list:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def run(exe: Path, horizon: int, repeats: int, the_set: str, core: int | None) -> dict:
    cmd = [str(exe), str(horizon), str(repeats), "-", "1", "riccati", the_set]
    if core is not None and shutil.which("taskset"):
        cmd = ["taskset", "-c", str(core), *cmd]
    before = load()
    out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    j = json.loads(out)
    j["load_before"], j["load_after"] = before, load()
    j["command"] = " ".join(Path(c).name if c == str(exe) else c for c in cmd)
    return j


def fmt(x: float) -> str:
    return f"{x:.1f}" if x < 1000 else f"{x:.0f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--horizons", type=int, nargs="+", default=[10, 15, 20, 30, 40])
    ap.add_argument("--sets", nargs="+", default=["reference", "ceiling"], choices=["reference", "ceiling"])
    ap.add_argument("--repeats", type=int, default=5, help="repeats per problem (>= 5 for max_of_min)")
    ap.add_argument("--core", type=int, default=1, help="CPU to pin to (taskset -c); -1: not pinned")
    ap.add_argument("--build-dir", type=Path, default=None, help="reuse or create the benchmark build here")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "realtime_table",
                    help="output prefix (.md and .json are written)")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error(f"--repeats: must be >= 1, got {a.repeats}")
    build = a.build_dir or Path(os.environ.get("TMPDIR", "/tmp")) / f"dcmpc_realtime_table_{os.getuid()}"
    env = dict(os.environ)
    env.setdefault("PYTHON", sys.executable)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")  # cmake / ninja of a venv
    print(f"building the replay driver in {build} ...", flush=True)
    bdir = Path(subprocess.run([str(HERE / "build_tools.sh"), str(build)], capture_output=True, text=True, check=True,
                               env=env).stdout.strip().splitlines()[-1])
    exe = bdir / "nmpc_replay_profile"
    core = None if a.core < 0 else a.core
    commit = git("rev-parse", "--short", "HEAD")
    dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    rows = []
    for s in a.sets:
        for h in a.horizons:
            j = run(exe, h, a.repeats, s, core)
            rows.append(j)
            r, q = j["replay"], j.get("subqp", {})
            print(f"{s:9s} H = {h:2d}: call median {r['median_us']:.1f} p99 {r['p99_us']:.1f} max_of_min {r['max_of_min_us']:.1f} us;"
                  f" sub-QP median {q.get('median_us', float('nan')):.1f} max_of_min {q.get('max_of_min_us', float('nan')):.1f} us,"
                  f" iterations max {q.get('iterations_max', -1)}; load {j['load_before']} -> {j['load_after']}", flush=True)
    meta = {"date_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M"), "commit": commit,
            "dirty": dirty, "machine": machine(), "core": core, "repeats": a.repeats,
            "command": "python benchmarks/realtime_table.py " + " ".join(argv if argv is not None else sys.argv[1:])}
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.with_suffix(".json").write_text(json.dumps({"meta": meta, "runs": rows}, indent=1) + "\n")
    lines = [f"# Real-time table ({meta['date_utc']} UTC, commit {commit}{' + local changes' if dirty else ''})", "",
             f"Machine: {meta['machine']['cpu']} ({meta['machine']['cores']} cores), {meta['machine']['platform']}; "
             f"pinned to core {core}; {a.repeats} repeats per problem. Command: `{meta['command']}`", "",
             "Times in µs (steady_clock). Per call: `NmpcController::compute()`; per sub-QP: the Riccati solver's "
             "prepare + solve. max_of_min: the largest over problems (sub-QPs) of the fastest repeat.", "",
             "| set | H | problems | call median | p90 | p99 | p99.9 | max | max_of_min | sub-QPs | sub-QP median | p90 | p99 | p99.9 | max | max_of_min | QP it. max | capped | fallback | load before → after |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for j in rows:
        r, q = j["replay"], j.get("subqp", {})
        g = lambda k: fmt(q[k]) if k in q else "–"
        lines.append(f"| {j['set']} | {j['horizon']} | {j['problems']} | {fmt(r['median_us'])} | {fmt(r['p90_us'])} | {fmt(r['p99_us'])} | "
                     f"{fmt(r['p999_us'])} | {fmt(r['max_us'])} | {fmt(r['max_of_min_us'])} | {q.get('count', '–')} | {g('median_us')} | "
                     f"{g('p90_us')} | {g('p99_us')} | {g('p999_us')} | {g('max_us')} | {g('max_of_min_us')} | "
                     f"{q.get('iterations_max', '–')} | {r['subqp_capped']} | {q.get('fallback', '–')} | "
                     f"{' '.join(map(str, j['load_before']))} → {' '.join(map(str, j['load_after']))} |")
    lines += ["", "Worst cases (the problem / sub-QP that sets max_of_min):", ""]
    for j in rows:
        w, q = j.get("worst_call", {}), j.get("subqp", {}).get("worst", {})
        lines.append(f"- {j['set']} H = {j['horizon']}: call {w.get('problem')} ({w.get('min_us', 0):.1f} µs, {w.get('sqp')} SQP, "
                     f"{w.get('qp')} QP iterations, largest sub-QP {w.get('qp_max')}); sub-QP {q.get('index')} of call "
                     f"{q.get('problem')} ({q.get('iterations')} iterations, {q.get('projected')} projected steps, "
                     f"{q.get('rejected')} rejected, {q.get('cost_evaluations')} cost evaluations)")
    a.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print(f"wrote {a.out.with_suffix('.md')} and {a.out.with_suffix('.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
