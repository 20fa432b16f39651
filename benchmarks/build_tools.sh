#!/usr/bin/env bash
# Builds the C++ benchmark drivers (benchmarks/nmpc_replay_profile.cpp, subqp_agreement.cpp, fallback_cost.cpp)
# against a source tree (Release, portable) into OUT_DIR (kept, so that a later run can reuse it):
#
#   benchmarks/build_tools.sh OUT_DIR [SOURCE_TREE=this repository]
# Env: PYTHON (an interpreter with cmeel-eigen and libproxsuite installed; default: python3).
set -euo pipefail
OUT=$(mkdir -p "$1" && cd "$1" && pwd)
ROOT=$(cd "${2:-$(dirname "$0")/..}" && pwd)
HERE=$(cd "$(dirname "$0")" && pwd)
PY=${PYTHON:-$(command -v python3)}
GEN=(); command -v ninja >/dev/null && GEN=(-G Ninja)
cat > "$OUT/CMakeLists.txt" <<CMK
cmake_minimum_required(VERSION 3.18)
project(dcmpc_benchmark_tools LANGUAGES CXX)
set(DCMPC_BUILD_TESTS OFF CACHE BOOL "" FORCE)
add_subdirectory("$ROOT" dcmpc)
add_executable(nmpc_replay_profile "$HERE/nmpc_replay_profile.cpp")
target_link_libraries(nmpc_replay_profile PRIVATE dcmpc::core)
if(EXISTS "$HERE/subqp_agreement.cpp")
  add_executable(subqp_agreement "$HERE/subqp_agreement.cpp")
  target_link_libraries(subqp_agreement PRIVATE dcmpc::core)
endif()
if(EXISTS "$HERE/fallback_cost.cpp")
  add_executable(fallback_cost "$HERE/fallback_cost.cpp")
  target_link_libraries(fallback_cost PRIVATE dcmpc::core)
  target_include_directories(fallback_cost PRIVATE "$ROOT/src")  # the private solver header
endif()
CMK
cmake -S "$OUT" -B "$OUT/build" "${GEN[@]}" -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE="$PY" >/dev/null
cmake --build "$OUT/build" -j 2 >/dev/null
echo "$OUT/build"
