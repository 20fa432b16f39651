#!/usr/bin/env python3
"""Compare two builds' NMPC plans on the replay set (benchmarks/nmpc_replay_profile.cpp).

Each FILE is written by ``DCMPC_REPLAY_SOLUTIONS=FILE nmpc_replay_profile H 1``: one line per replayed
call, the full plan (every stage, NmpcController::solution()). Prints the max |difference| over all
calls and entries, and the call where it occurs; exits 1 when it exceeds --tol (default 1e-9) or
when the files do not have the same shape.

    python benchmarks/compare_replay_solutions.py BASE.txt NEW.txt [--tol 1e-9]
"""
import argparse
import sys

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("--tol", type=float, default=1e-9)
    a = ap.parse_args()
    base, new = np.loadtxt(a.base, ndmin=2), np.loadtxt(a.new, ndmin=2)
    if base.shape != new.shape:
        print(f"shape differs: {base.shape} vs {new.shape}")
        return 1
    d = np.abs(base - new)
    worst = float(np.nanmax(d)) if d.size else 0.0
    nan_mismatch = int(np.sum(np.isnan(base) != np.isnan(new)))
    call = int(np.unravel_index(np.nanargmax(d), d.shape)[0]) if d.size else -1
    print(f"calls {base.shape[0]}, entries per call {base.shape[1]}, max |diff| {worst:.3e} (call {call}), "
          f"calls with diff > tol {int(np.sum(d.max(axis=1) > a.tol))}, NaN mismatches {nan_mismatch}")
    return 0 if worst <= a.tol and nan_mismatch == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
