#!/usr/bin/env bash
# The main job: installs dependencies, builds the chapter-3 recipe (the library and the recipe
# only: the `motion` CLI and the tests are built by scripts/test.sh), and runs the
# recipe on its embedded default (a small synthetic UoE-style corpus generated on the fly).
# Prints the results table and the paths of the report, the exported model and a motion file
# synthesised by that model from held-out audio.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
# The main job needs only the build dependencies: the reference tools (Python, SPTK, Blender,
# ...) are for the tests.
MOTION_SETUP_TOOLS=${MOTION_SETUP_TOOLS:-0} "$root/scripts/setup.sh"
MOTION_TARGETS="ch3_head_waveform" "$root/scripts/build.sh"
build=${MOTION_BUILD_DIR:-$root/build}
cd "$root"
exec "$build/bin/ch3_head_waveform" --config recipes/ch3_head_waveform/demo.yaml \
  --out "${MOTION_DEMO_OUT:-runs/ch3-demo}" "$@"
