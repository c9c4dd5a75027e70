#!/usr/bin/env bash
# Installs dependencies, builds, and runs the whole test suite with CTest (long fuzzing,
# sanitizer and benchmark runs have their own scripts: scripts/fuzz.sh, scripts/sanitize.sh, bench/).
# --no-tests=error: a selection (extra arguments such as -R) that matches no entry fails.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
build=${MOTION_BUILD_DIR:-$root/build}
cd "$build"
ctest --output-on-failure --no-tests=error -j "${MOTION_TEST_JOBS:-2}" "$@"
