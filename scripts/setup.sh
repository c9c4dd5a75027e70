#!/usr/bin/env bash
# Installs every Debian package libmotion needs (idempotent: only what is missing), and makes
# sure LibTorch runs on OpenBLAS rather than the reference BLAS. Called by main.sh, test.sh
# and CI; safe to run again.
set -euo pipefail

# Build and runtime dependencies.
build_pkgs=(
  g++ cmake ninja-build ccache pkg-config
  libtorch-dev libopenblas0-pthread
  libsndfile1-dev libsoxr-dev libyaml-cpp-dev libspdlog-dev libfmt-dev
  catch2 libcli11-dev nlohmann-json3-dev libxxhash-dev libbenchmark-dev
  libjs-three libboost-dev libsqlite3-dev libgloo-dev
)
# Reference tools and data the tests compare against.
test_pkgs=(
  python3 python3-numpy python3-scipy python3-sklearn python3-torch python3-yaml
  sptk espeak-ng alsa-utils sox xxhash
  chromium chromium-driver python3-pil python3-websockets
)
# Blender, for the BVH import checks: large, so MOTION_SETUP_OPTIONAL=0 leaves it out; the
# tests then fail unless they run with MOTION_ALLOW_SKIP=1 (shown as skipped).
optional_pkgs=(blender)
# clang and libFuzzer, for scripts/fuzz.sh only (MOTION_SETUP_FUZZ=1, which fuzz.sh sets).
fuzz_pkgs=(clang-14 libfuzzer-14-dev)

# MOTION_SETUP_TOOLS=0 skips the reference tools (the main job needs none of them);
# MOTION_SETUP_OPTIONAL=0 skips the optional ones.
want=("${build_pkgs[@]}")
if [ "${MOTION_SETUP_TOOLS:-1}" = 1 ]; then want+=("${test_pkgs[@]}"); fi
if [ "${MOTION_SETUP_TOOLS:-1}" = 1 ] && [ "${MOTION_SETUP_OPTIONAL:-1}" = 1 ]; then want+=("${optional_pkgs[@]}"); fi
if [ "${MOTION_SETUP_FUZZ:-0}" = 1 ]; then want+=("${fuzz_pkgs[@]}"); fi

missing=()
for p in "${want[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
fi

# LibTorch links the generic libblas.so.3: point it at OpenBLAS (pthread build).
alt=libblas.so.3-x86_64-linux-gnu
want_blas=/usr/lib/x86_64-linux-gnu/openblas-pthread/libblas.so.3
current=$(update-alternatives --query "$alt" 2>/dev/null | awk '/^Value:/ {print $2}')
if [ "$current" != "$want_blas" ]; then
  echo "setup: switching $alt to $want_blas (was: ${current:-none})" >&2
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
  $SUDO update-alternatives --set "$alt" "$want_blas" >&2
fi
current=$(update-alternatives --query "$alt" 2>/dev/null | awk '/^Value:/ {print $2}')
if [ "$current" != "$want_blas" ]; then
  echo "setup: ERROR: libblas.so.3 is '$current', not OpenBLAS; LibTorch would run ~30x slower" >&2
  exit 1
fi
