#!/usr/bin/env bash
# Portable vs -march=native build of the core: the same C++ timing (benchmarks/nmpc_walk_timing.cpp,
# per-tick NMPC solve time over the default pushed walk) against each build, ROUNDS times
# alternately, and the speed-up of the medians written to benchmarks/results/native_build.json.
#
#   benchmarks/native_build.sh [H=15] [ROUNDS=3] [WALKS=3]
# Env: PYTHON (an interpreter with cmeel-eigen and libproxsuite installed; default: python3).
set -euo pipefail
H=${1:-15}; ROUNDS=${2:-3}; WALKS=${3:-3}
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PY=${PYTHON:-$(command -v python3)}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
GEN=(); command -v ninja >/dev/null && GEN=(-G Ninja)

for kind in portable native; do
  flag=OFF; [ "$kind" = native ] && flag=ON
  mkdir -p "$TMP/$kind"
  # a tiny wrapper project: the core (add_subdirectory of the repo) + the timing driver
  cat > "$TMP/$kind/CMakeLists.txt" <<CMK
cmake_minimum_required(VERSION 3.18)
project(dcmpc_native_bench LANGUAGES CXX)
set(DCMPC_BUILD_TESTS OFF CACHE BOOL "" FORCE)
add_subdirectory("$ROOT" dcmpc)
add_executable(nmpc_walk_timing "$ROOT/benchmarks/nmpc_walk_timing.cpp")
target_link_libraries(nmpc_walk_timing PRIVATE dcmpc::core)
CMK
  cmake -S "$TMP/$kind" -B "$TMP/$kind/build" "${GEN[@]}" -DCMAKE_BUILD_TYPE=Release -DDCMPC_NATIVE=$flag \
    -DPython_EXECUTABLE="$PY" >/dev/null
  cmake --build "$TMP/$kind/build" --target nmpc_walk_timing >/dev/null
done

RESULTS="$TMP/results.txt"; : > "$RESULTS"
for r in $(seq "$ROUNDS"); do
  for kind in portable native; do
    echo "$kind $("$TMP/$kind/build/nmpc_walk_timing" "$H" "$WALKS")" | tee -a "$RESULTS"
  done
done

mkdir -p "$ROOT/benchmarks/results"
"$PY" - "$RESULTS" "$ROOT/benchmarks/results/native_build.json" "$H" <<'PYEOF'
import json, os, platform, sys
import numpy as np
rows = {"portable": [], "native": []}
for line in open(sys.argv[1]):
    kind, js = line.split(" ", 1)
    rows[kind].append(json.loads(js))
def agg(rs, key):
    return float(np.median([r[key] for r in rs]))
out = {"horizon": int(sys.argv[3]), "rounds": len(rows["portable"]), "walks_per_round": rows["portable"][0]["walks"],
       "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "load_average_1_5_15": list(os.getloadavg()),
                   "pinned": False},
       "cpu_flags_native": "-march=native (DCMPC_NATIVE=ON)", "runs": rows}
for kind in rows:
    out[kind] = {k: agg(rows[kind], k) for k in ("median_us", "p90_us", "p99_us", "max_us")}
    out[kind]["round_medians_us"] = [r["median_us"] for r in rows[kind]]
out["speedup_median"] = out["portable"]["median_us"] / out["native"]["median_us"]
out["speedup_p99"] = out["portable"]["p99_us"] / out["native"]["p99_us"]
json.dump(out, open(sys.argv[2], "w"), indent=2)
print(f"H = {out['horizon']}: portable median {out['portable']['median_us']:.1f} us p99 {out['portable']['p99_us']:.1f}; "
      f"native median {out['native']['median_us']:.1f} us p99 {out['native']['p99_us']:.1f}; "
      f"speed-up median x{out['speedup_median']:.2f}, p99 x{out['speedup_p99']:.2f}")
print("wrote", sys.argv[2])
PYEOF
