#!/usr/bin/env bash
# Installs the built libmotion into a private prefix, then configures, builds and runs the
# consumer project against it with find_package(libmotion).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bash "$here/install_and_build.sh" "$here" "$1" "$2"
"$2/build/consumer" "$2/out.csv"
