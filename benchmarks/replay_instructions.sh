#!/usr/bin/env bash
# Instructions per NMPC compute() call (callgrind), which do not depend on what else runs on the
# machine: builds benchmarks/nmpc_replay_profile.cpp against this tree (Release, portable) in a
# temporary directory, runs it once under callgrind with one dump per call and prints the
# median/p90/p99/max/mean of the instruction counts over the replay set of `dcmpc bench`
# (1522 problems at H = 15) and over the default pushed walk, as JSON.
#
#   benchmarks/replay_instructions.sh [H=15] [SOURCE_TREE=this repository]
# Needs valgrind (callgrind) and its header valgrind/callgrind.h; about 1-2 min at H = 15.
# Env: PYTHON (an interpreter with cmeel-eigen and libproxsuite installed; default: python3).
set -euo pipefail
H=${1:-15}
ROOT=$(cd "${2:-$(dirname "$0")/..}" && pwd)
HERE=$(cd "$(dirname "$0")" && pwd)
PY=${PYTHON:-$(command -v python3)}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
GEN=(); command -v ninja >/dev/null && GEN=(-G Ninja)
cat > "$TMP/CMakeLists.txt" <<CMK
cmake_minimum_required(VERSION 3.18)
project(dcmpc_replay_instructions LANGUAGES CXX)
set(DCMPC_BUILD_TESTS OFF CACHE BOOL "" FORCE)
add_subdirectory("$ROOT" dcmpc)
add_executable(nmpc_replay_profile "$HERE/nmpc_replay_profile.cpp")
target_link_libraries(nmpc_replay_profile PRIVATE dcmpc::core)
CMK
cmake -S "$TMP" -B "$TMP/build" "${GEN[@]}" -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE="$PY" >/dev/null
cmake --build "$TMP/build" --target nmpc_replay_profile >/dev/null
DCMPC_NO_SUBQP_TIMES=1 DCMPC_CALLGRIND_PER_CALL=1 valgrind --tool=callgrind --collect-atstart=no --combine-dumps=yes \
  --callgrind-out-file="$TMP/cg.out" "$TMP/build/nmpc_replay_profile" "$H" 1 >"$TMP/run.json" 2>"$TMP/valgrind.log"
"$PY" - "$TMP/cg.out" "$TMP/run.json" "$ROOT" <<'PYEOF'
import json, subprocess, sys
import numpy as np
out, run, root = sys.argv[1:4]
j = json.load(open(run))
tot = [int(line.split()[1]) for line in open(out) if line.startswith("totals:")]
n_replay, n_walk = j["replay"]["calls"], j["walk"]["calls"]
def stats(a):
    a = np.asarray(a, dtype=float)
    return {"median": int(np.median(a)), "p90": int(np.percentile(a, 90)), "p99": int(np.percentile(a, 99)),
            "max": int(a.max()), "mean": int(a.mean())}
try:
    commit = subprocess.run(["git", "-C", root, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
except OSError:
    commit = ""
print(json.dumps({"horizon": j["horizon"], "source": root, "commit": commit,
                  "replay_instructions": stats(tot[:n_replay]), "walk_instructions": stats(tot[n_replay:n_replay + n_walk]),
                  "replay_qp_iterations": {k: j["replay"][k] for k in ("qp_median", "qp_p99", "qp_max")},
                  "replay_sqp_max": j["replay"]["sqp_max"], "walk_recovered": j["walk_recovered"]}))
PYEOF
