#!/usr/bin/env bash
# motion study (docs/study.md): a study built and served on loopback; two raters complete it in
# headless Chromium (the database equals what they entered); the server's refusals; SIGKILL in
# the middle of a session loses no submitted page; SIGTERM exits 0; export and analysis, the
# analysis against scipy.stats to 1e-9 on the exported answers and on a larger answers file.
set -euo pipefail
source "$(dirname "$0")/common.sh"
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SOURCE_DIR:?}" "${MOTION_SCRATCH:?}"
need scipy "$MOTION_PYTHON" -c "import scipy.stats, yaml, numpy"
need chromium test -x /usr/bin/chromium
need chromedriver test -x /usr/bin/chromedriver
check="$MOTION_PYTHON $MOTION_SOURCE_DIR/tests/cli/study_check.py"
S=$MOTION_SCRATCH
enter_scratch
$check fixtures study

# A broken study: one error naming the file, line and key; nothing built.
sed 's/duplicate: ground_truth/duplicate: nobody/' study/study.yaml > study/bad.yaml
rc=0
"$MOTION" study build --study study/bad.yaml > /dev/null 2> bad.err || rc=$?
[ $rc -ne 0 ] && grep -q "bad.yaml:[0-9]*: mushra.duplicate" bad.err || fail "bad study: rc $rc, $(cat bad.err)"
[ ! -d study/pages ] || fail "a broken study wrote pages"

"$MOTION" study build --study study/study.yaml > build.json 2> build.err
grep -q '"pages_written": 15' build.json || fail "build: $(cat build.json)"

pid=""
start() {
  "$MOTION" study serve --study "${1:-study}/study.yaml" --port 0 > serve.out 2>> serve.err &
  pid=$!
  for _ in $(seq 1 200); do
    grep -q "^listening on " serve.out 2> /dev/null && break
    kill -0 $pid 2> /dev/null || fail "server exited: $(cat serve.err)"
    sleep 0.05
  done
  url=$(sed -n 's|^listening on \(http://[^ ]*\)/$|\1|p' serve.out)
  [ -n "$url" ] || fail "no listening line"
}
trap '[ -n "$pid" ] && kill -9 $pid 2> /dev/null || true' EXIT
start
timeout 600 $check browser "$url" study/answers.sqlite entered.json
timeout 120 $check security "$url" study
timeout 120 $check half "$url" half.json
kill -9 $pid
wait $pid 2> /dev/null || true
start
timeout 120 $check resumed "$url" study/answers.sqlite half.json
kill -TERM $pid
rc=0
wait $pid || rc=$?
pid=""
[ $rc -eq 0 ] || fail "SIGTERM: exit $rc"

"$MOTION" study export --study study/study.yaml --out answers.csv > export.json
"$MOTION" study analyse answers.csv --study study/study.yaml --out analysis > analyse.json
for f in results.md results.json mushra.svg ab.svg; do [ -s analysis/$f ] || fail "no analysis/$f"; done
$check scipy answers.csv study/study.yaml analysis/results.json

$check synth big.csv study/study.yaml study/strict.yaml
"$MOTION" study analyse big.csv --study study/strict.yaml --out big > /dev/null
$check scipy big.csv study/strict.yaml big/results.json
"$MOTION_PYTHON" -c "import json, sys; e = json.load(open('big/results.json'))['excluded']; sys.exit(e != ['r00'])" \
  || fail "excluded: $(grep -A3 '"excluded"' big/results.json), expected only the inattentive r00"

# serve builds the pages of a study that has none yet (a recipe's study serves at once).
$check fixtures fresh
start fresh
[ "$(ls fresh/pages | wc -l)" -eq 15 ] || fail "serve did not build the missing pages: $(ls fresh/pages | wc -l)"
kill -TERM $pid
wait $pid || fail "SIGTERM after serving the fresh study"
pid=""

# A malformed answers file: one error naming the file and line, no results.
printf 'rater,kind,page,clip,condition,score,condition_b,left,choice\nr1,mushra,0,clip0,sysA,150,,,\n' > bad.csv
rc=0
"$MOTION" study analyse bad.csv --study study/study.yaml --out badout > /dev/null 2> badcsv.err || rc=$?
[ $rc -ne 0 ] && grep -q "bad.csv:2:" badcsv.err || fail "bad CSV: rc $rc, $(cat badcsv.err)"
[ ! -e badout/results.json ] || fail "results written for a bad CSV"
finish "study: served, completed by two raters, SIGKILL-safe, refusals, analysis = scipy"
