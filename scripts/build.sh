#!/usr/bin/env bash
# Configures and builds libmotion into ./build (or $MOTION_BUILD_DIR) with Ninja and ccache
# (everything, or the targets in $MOTION_TARGETS), then checks that the built binary really
# loads OpenBLAS.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${MOTION_BUILD_DIR:-$root/build}
export CCACHE_DIR=${CCACHE_DIR:-$HOME/.cache/ccache}
export CCACHE_BASEDIR=$root
export CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
export CCACHE_MAXSIZE=${CCACHE_MAXSIZE:-5G}
jobs=${MOTION_JOBS:-$(nproc)}
# Configured every time (seconds when nothing changed): tools installed since the last run,
# such as the reference Python after the main job's lighter set-up, are then found.
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >&2
else
  cmake -S "$root" -B "$build" "$@" > /dev/null
fi
# MOTION_TARGETS: build only these targets (the main job needs only the CLI and one recipe).
targets=()
for t in ${MOTION_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build" -j "$jobs" "${targets[@]}" >&2
blas=$("$build/bin/motion" info | sed -n 's/.*"blas": "\([^"]*\)".*/\1/p')
case "$blas" in
  openblas*) ;;
  *) echo "build: ERROR: motion runs on BLAS '$blas', not OpenBLAS (run scripts/setup.sh)" >&2; exit 1 ;;
esac
