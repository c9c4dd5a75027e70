#!/usr/bin/env bash
# Smoke tests of the motion executable's frame: version, help, info, exit codes.
set -euo pipefail
: "${MOTION:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch

v=$("$MOTION" --version)
[[ $v =~ ^libmotion\ [0-9]+\.[0-9]+\.[0-9]+$ ]] || fail "--version printed '$v'"

help=$("$MOTION" --help)
grep -q "info" <<<"$help" || fail "--help does not list info"

info=$("$MOTION" info)
"$MOTION_PYTHON" - "$info" <<'PY'
import json, sys
j = json.loads(sys.argv[1])
assert j["libmotion"] and j["torch"].startswith("1.13"), j
assert "openblas" in j["blas"], "BLAS is not OpenBLAS: %s" % j
assert j["threads"]["intra_op"] >= 1 and j["threads"]["inter_op"] >= 1, j
PY
[ "$(MOTION_INTRA_OP_THREADS=2 "$MOTION" info | grep -c '"intra_op": 2')" = 1 ] || fail "env threads"
[ "$(MOTION_ELEMENTWISE_THREADS=1 "$MOTION" info | grep -c '"elementwise": 1')" = 1 ] || fail "env elementwise threads"
[ "$(MOTION_OPTIMIZER_THREADS=3 "$MOTION" info | grep -c '"optimizer": 3')" = 1 ] || fail "env optimizer threads"

set +e
"$MOTION" nosuchcommand 2>err.txt; rc=$?
[ $rc -eq 2 ] || fail "unknown subcommand exit $rc, expected 2"
"$MOTION" 2>err.txt; rc=$?
[ $rc -eq 2 ] || fail "no subcommand exit $rc, expected 2"
MOTION_INTRA_OP_THREADS=x "$MOTION" info >out.txt 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "bad env exit $rc, expected 1"
[ "$(wc -l <err.txt)" -eq 1 ] || fail "expected one error line, got: $(cat err.txt)"
grep -q MOTION_INTRA_OP_THREADS err.txt || fail "error does not name the variable"
finish "core CLI: ok"
