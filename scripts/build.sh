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
# MOTION_TARGETS: build only these targets (the main job needs only one recipe).
targets=()
for t in ${MOTION_TARGETS:-}; do targets+=(--target "$t"); done
cmake --build "$build" -j "$jobs" "${targets[@]}" >&2
# The BLAS the built programs load: `motion info` reads it from the process maps; without the
# CLI (the main job builds only the recipe), the library the dynamic loader resolves.
if [ -z "${MOTION_TARGETS:-}" ]; then
  blas=$("$build/bin/motion" info | sed -n 's/.*"blas": "\([^"]*\)".*/\1/p')
else
  first=${MOTION_TARGETS%% *}
  [ "$first" = motion_cli ] && first=motion
  lib=$(ldd "$build/bin/$first" | sed -n 's/.*libblas\.so\.3 => \([^ ]*\).*/\1/p')
  real=$(readlink -f "$lib" 2>/dev/null || true)
  case "$real" in
    *openblas-pthread*) blas=openblas-pthread ;;
    *openblas*) blas=openblas ;;
    *) blas=${real:-unknown} ;;
  esac
fi
case "$blas" in
  openblas*) ;;
  *) echo "build: ERROR: the programs load BLAS '$blas', not OpenBLAS (run scripts/setup.sh)" >&2; exit 1 ;;
esac
