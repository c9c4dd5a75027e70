#!/usr/bin/env bash
# `motion cca` against an independent NumPy reference (QR/SVD correlations, Cholesky-whitened
# projections, per-window Pearson loop), and its errors on bad input.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy/scipy "$MOTION_PYTHON" -c "import numpy, scipy"

# Data: 2000 frames, X 5 columns, Y 3 columns with a time-varying coupling.
"$MOTION_PYTHON" - <<'PY'
import numpy as np
rng = np.random.default_rng(5)
n = 2000
x = rng.standard_normal((n, 5))
y = rng.standard_normal((n, 3))
w = 0.6 + 0.5 * np.sin(np.arange(n) / 150.0)[:, None]
y += w * (x[:, :3] @ rng.standard_normal((3, 3)))
x = x @ rng.standard_normal((5, 5))
np.savetxt("x.csv", x, delimiter=",", header="a,b,c,d,e", comments="", fmt="%.17g")
np.savetxt("y.csv", y, delimiter=",", header="rx,ry,rz", comments="", fmt="%.17g")
np.savetxt("short.csv", y[:1999], delimiter=",", header="rx,ry,rz", comments="", fmt="%.17g")
PY

out1=$("$MOTION" cca --x x.csv --y y.csv)
out2=$("$MOTION" cca --x x.csv --y y.csv --k 2 --window 200 --hop 75)
out3=$("$MOTION" cca --x x.csv --y y.csv --reg 1)
grep -q '"windows": 12' <<<"$out1" || fail "expected 12 windows of 300 at hop 150 in 2000 frames: $out1"
# One Python run checks all three outputs against the reference.
"$MOTION_PYTHON" - "$out1" "$out2" "$out3" <<'PY' || fail "outputs differ from the NumPy reference"
import json, sys
import numpy as np
from scipy.linalg import solve_triangular
x = np.loadtxt("x.csv", delimiter=",", skiprows=1)
y = np.loadtxt("y.csv", delimiter=",", skiprows=1)
cx, cy = x - x.mean(0), y - y.mean(0)
q1, _ = np.linalg.qr(cx); q2, _ = np.linalg.qr(cy)
rho = np.linalg.svd(q1.T @ q2, compute_uv=False)
l1 = np.linalg.cholesky(cx.T @ cx); l2 = np.linalg.cholesky(cy.T @ cy)
t = solve_triangular(l1, solve_triangular(l2, (cx.T @ cy).T, lower=True).T, lower=True)
u, s, vt = np.linalg.svd(t)

def check(out, window, hop, k):
    assert np.allclose(out["canonical_correlations"], rho[:k], atol=1e-8, rtol=0), (out, rho)
    a = solve_triangular(l1.T, u[:, :k], lower=False)
    b = solve_triangular(l2.T, vt.T[:, :k], lower=False)
    px, py = cx @ a, cy @ b
    starts = range(0, len(x) - window + 1, hop)
    vals = [np.corrcoef(px[s0:s0 + window, i], py[s0:s0 + window, i])[0, 1]
            for s0 in starts for i in range(k)]
    assert out["windows"] == len(starts), (out, len(starts))
    assert abs(out["local_cca"] - np.mean(vals)) < 1e-9, (out, np.mean(vals))

out1, out2, out3 = (json.loads(a) for a in sys.argv[1:4])
check(out1, 300, 150, 3)
check(out2, 200, 75, 2)
# Regularised analysis: correlations shrink below the plain ones.
assert all(q < p for p, q in zip(out1["canonical_correlations"], out3["canonical_correlations"])), (out1, out3)
PY

# Errors: one line, exit 1 (bad data) or 2 (bad usage), naming file and line or both counts.
expect_error() {  # $1 = expected status, $2 = pattern, then the command's arguments
  local status=$1 pattern=$2; shift 2
  set +e
  "$MOTION" cca "$@" >out.txt 2>err.txt; local rc=$?
  set -e
  [ "$rc" -eq "$status" ] || fail "cca $*: exit $rc, expected $status ($(cat err.txt))"
  [ ! -s out.txt ] || fail "cca $*: printed output despite the error"
  [ "$(wc -l <err.txt)" -eq 1 ] || fail "cca $*: expected one error line, got: $(cat err.txt)"
  grep -q -- "$pattern" err.txt || fail "cca $*: error '$(cat err.txt)' lacks '$pattern'"
}
expect_error 1 "x.csv has 2000 rows.*short.csv has 1999" --x x.csv --y short.csv
{ head -5 y.csv; echo "0.1,nan,0.3"; tail -n +7 y.csv; } >nan.csv
expect_error 1 "nan.csv:6" --x x.csv --y nan.csv
{ head -3 y.csv; echo "0.1,,0.3"; tail -n +5 y.csv; } >empty_cell.csv
expect_error 1 "empty_cell.csv:4" --x x.csv --y empty_cell.csv
{ head -8 x.csv; echo "1,2,abc,4,5"; tail -n +10 x.csv; } >text.csv
expect_error 1 "text.csv:9" --x text.csv --y y.csv
head -1 y.csv >header_only.csv
expect_error 1 "header_only.csv" --x x.csv --y header_only.csv
: >empty.csv
expect_error 1 "empty.csv" --x empty.csv --y y.csv
expect_error 1 "missing.csv" --x missing.csv --y y.csv
head -201 x.csv >x200.csv; head -201 y.csv >y200.csv
expect_error 1 "fewer than one window of 300" --x x200.csv --y y200.csv
head -5 x.csv >x4.csv; head -5 y.csv >y4.csv
expect_error 1 "too few" --x x4.csv --y y4.csv --window 2
expect_error 2 "exceeds" --x x.csv --y y.csv --k 4
expect_error 2 "hop must be" --x x.csv --y y.csv --hop 0
expect_error 2 "reg must be" --x x.csv --y y.csv --reg -1
expect_error 2 "k must be" --x x.csv --y y.csv --k -1
expect_error 2 "window must be" --x x.csv --y y.csv --window 1
finish "cca CLI: ok"
