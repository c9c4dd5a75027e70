#!/usr/bin/env bash
# Installs dependencies, builds, and runs the whole default test suite with CTest. A test tagged
# [slow] would get its own entry (label slow) left to `ctest -L slow`; none is tagged at present.
# --no-tests=error: a selection (extra arguments such as -R) that matches no entry fails.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/setup.sh"
"$root/scripts/build.sh"
build=${MOTION_BUILD_DIR:-$root/build}
cd "$build"
ctest --output-on-failure --no-tests=error -j "${MOTION_TEST_JOBS:-2}" -LE slow "$@"
