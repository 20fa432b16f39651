#!/usr/bin/env bash
# Installs a dcmpc build to a temporary prefix, builds tests/consumer against it with
# find_package(dcmpc) and runs it.
#   usage: run.sh <dcmpc build dir> [python executable (for the cmeel Eigen prefix)]
# Exit code: 0 iff install, configure, build and the consumer's walk all succeed.
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 ]]; then
  echo "usage: $0 <dcmpc build dir> [python executable]" >&2
  exit 64
fi
build_dir=$(cd "$1" && pwd)
python=${2:-python3}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
cmake_bin=${CMAKE_COMMAND:-cmake}

work=$(mktemp -d "${TMPDIR:-/tmp}/dcmpc-consumer.XXXXXX")
cleanup() { rm -rf -- "$work"; }
trap cleanup EXIT
prefix="$work/prefix"

echo "== install $build_dir -> $prefix"
"$cmake_bin" --install "$build_dir" --prefix "$prefix" >"$work/install.log" 2>&1 || {
  cat "$work/install.log" >&2
  exit 1
}
if [[ ! -f "$prefix/lib/cmake/dcmpc/dcmpcConfig.cmake" && ! -f "$prefix/lib64/cmake/dcmpc/dcmpcConfig.cmake" ]]; then
  echo "no dcmpcConfig.cmake under $prefix" >&2
  find "$prefix" -maxdepth 4 >&2
  exit 1
fi

# Eigen from the venv's cmeel-eigen (as in the main build); harmless if unavailable.
eigen_prefix=$("$python" -m cmeel cmake 2>/dev/null || true)

generator=()
if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi

echo "== configure consumer"
"$cmake_bin" -S "$here" -B "$work/build" "${generator[@]}" \
  -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix;$eigen_prefix" \
  -DDCMPC_EXPECTED_PREFIX="$prefix"
echo "== build consumer"
"$cmake_bin" --build "$work/build"
echo "== run consumer"
"$work/build/dcmpc_consumer"
