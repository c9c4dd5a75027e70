#!/usr/bin/env bash
# Installed programs stand alone: `cmake --install` into a fresh prefix P, then, with the source
# tree and the build folder hidden (empty tmpfs mounts over them in a private mount namespace,
# as if both had been moved away), P/bin/ch3_head_waveform runs its installed tiny.yaml and
# writes its report; `P/bin/motion info` runs too.
# usage: standalone.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
source=$(cd "$2" && pwd)
. "$source/tests/cli/common.sh"
need unshare unshare -rm true
work=$(mktemp -d "${TMPDIR:-/tmp}/motion_install.XXXXXX")
trap 'rm -rf "$work"' EXIT
case "$work/" in "$source/"* | "$build/"*) fail "scratch folder $work is inside the tree it hides" ;; esac
prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" > "$work/install.log"
recipe=$prefix/bin/ch3_head_waveform
cfg=$prefix/share/libmotion/recipes/ch3_head_waveform/tiny.yaml
[ -x "$recipe" ] || fail "the recipe was not installed"
[ -f "$cfg" ] || fail "tiny.yaml was not installed"
[ -f "$prefix/share/libmotion/models/cccae.yaml" ] || fail "models/ was not installed"
status=0
unshare -rm bash -c '
  set -e
  mount -t tmpfs none "$1"
  mount -t tmpfs none "$2"
  [ -z "$(ls -A "$2")" ] || { echo "the source tree is still visible" >&2; exit 1; }
  cd "$3"
  "$4/bin/motion" info > info.json
  "$4/bin/ch3_head_waveform" --config "$5" --out run > out.txt 2> log.txt
' standalone "$build" "$source" "$work" "$prefix" "$cfg" || status=$?
[ $status = 0 ] || { tail -20 "$work/log.txt" >&2 || true; fail "the installed recipe failed (status $status)"; }
grep -q '"libmotion"' "$work/info.json" || fail "motion info: $(cat "$work/info.json")"
for f in results.json results.md; do
  [ -s "$work/run/$f" ] || fail "run/$f missing"
done
grep -q "Table 3.3" "$work/run/results.md" || fail "results.md lacks Table 3.3"
finish "installed ch3 recipe without the source tree: ok"
