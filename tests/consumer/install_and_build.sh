#!/usr/bin/env bash
# Installs the built libmotion (BUILD_DIR) into WORK/prefix, then configures and builds the CMake
# project in SOURCE_DIR against it with find_package(libmotion) into WORK/build.
#   install_and_build.sh SOURCE_DIR BUILD_DIR WORK
set -euo pipefail
src=$1
build_dir=$2
work=$3
rm -rf "$work"
mkdir -p "$work"
cmake --install "$build_dir" --prefix "$work/prefix" > "$work/install.log"
cmake -S "$src" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/configure.log"
cmake --build "$work/build" > "$work/build.log"
