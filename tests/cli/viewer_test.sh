#!/usr/bin/env bash
# motion view: its errors (no output file on any of them), then the pages in headless Chromium
# (tests/cli/viewer_browser.py): the head's rotation against the rotation vectors (scipy), the
# body's joints against libmotion's forward kinematics (`motion bvh positions`), screenshots,
# #t=, playback on the audio clock at 1x and 2x, the in-page error on malformed data.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SOURCE_DIR:?}" "${MOTION_SCRATCH:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"
need chromium test -x /usr/bin/chromium
need chromedriver test -x /usr/bin/chromedriver
here=$MOTION_SOURCE_DIR/tests/cli
wav=$MOTION_SOURCE_DIR/tests/fixtures/audio/speech16k.wav
"$MOTION_PYTHON" "$here/viewer_fixtures.py" .

# expect_error STATUS TEXT ARGS...: exits with STATUS, one stderr line containing TEXT, no v.html.
expect_error() {
  local want=$1 text=$2
  shift 2
  rm -f v.html
  set +e
  "$MOTION" view "$@" --out v.html >out.txt 2>err.txt
  local got=$?
  set -e
  [ "$got" = "$want" ] || fail "motion view $*: exit $got, expected $want ($(cat err.txt))"
  grep -qF -- "$text" err.txt || fail "motion view $*: no '$text' in: $(cat err.txt)"
  [ "$(wc -l <err.txt)" = 1 ] || fail "motion view $*: more than one error line: $(cat err.txt)"
  [ ! -e v.html ] || fail "motion view $*: wrote v.html"
  ls -A | grep -q '\.tmp-' && fail "motion view $*: left a temporary file: $(ls -A)"
  return 0
}
expect_error 2 "mismatched frame rates" --motion head_pred.csv --ref head_25fps.csv
expect_error 2 "not the 25" --motion head.npy --fps 25 --ref head_ref.csv
expect_error 1 "layout.csv:1: unknown column layout" --motion layout.csv
expect_error 2 "carries no frame rate" --motion head.npy
expect_error 1 "nothere.bvh: no such file" --motion nothere.bvh
cp turns.csv turns.txt
expect_error 2 "unknown motion file type" --motion turns.txt
head -c 3000 body_ref.bvh >cut.bvh
expect_error 1 "cut.bvh:" --motion cut.bvh
expect_error 2 "separate pages" --motion body_pred.bvh --ref head_ref.csv
expect_error 1 "turns.csv" --motion head_pred.csv --audio turns.csv
expect_error 1 "nothere.wav" --motion head_pred.csv --audio nothere.wav
set +e
"$MOTION" view --motion head_pred.csv --out nodir/v.html 2>err.txt
got=$?
set -e
[ "$got" = 1 ] && grep -q "nodir/v.html" err.txt || fail "unwritable output: exit $got, $(cat err.txt)"
[ ! -e nodir ] || fail "created nodir"
# No output named: a usage error naming --out.
set +e
"$MOTION" view --motion head_pred.csv >out.txt 2>err.txt
got=$?
set -e
[ "$got" = 2 ] && grep -qF -- "--out" err.txt || fail "no --out: exit $got, $(cat err.txt)"
ls -A | grep -q -e '\.html' -e '\.tmp-' && fail "no --out: wrote $(ls -A)"

# The pages.
"$MOTION" view --motion head_pred.csv --ref head_ref.csv --audio "$wav" --speaking turns.csv \
  --title "head test" --out head.html >head.json
"$MOTION" view --motion body_pred.bvh --ref body_ref.bvh --audio "$wav" --speaking turns.csv \
  --out body.html >body.json
"$MOTION" view --motion head.npy --fps 20 --overlay --out npy.html >/dev/null
"$MOTION_PYTHON" - head.json body.json <<'PY'
import json, sys
h, b = (json.load(open(p)) for p in sys.argv[1:])
assert [t["name"] for t in h["tracks"]] == ["reference", "prediction"], h
assert all(t["kind"] == "head" and t["frames"] == 118 and t["fps"] == 20 for t in h["tracks"]), h
assert all(t["kind"] == "body" and t["frames"] == 118 for t in b["tracks"]), b
assert h["speaking_turns"] == 3, h
PY
"$MOTION" bvh positions body_pred.bvh --out fk_pred.csv
"$MOTION" bvh positions body_ref.bvh --out fk_ref.csv

# Malformed page data: broken JSON, and a frame of the wrong width.
"$MOTION_PYTHON" - <<'PY'
html = open("head.html").read()
key = '<script id="motion-data" type="application/json">'
a = html.index(key) + len(key)
open("bad_json.html", "w").write(html[:a] + html[a:].replace('"fps":', '"fps":,', 1))
frames = html.index('"frames":[[', a) + 10  # frame 0 of the first track
rows = html[frames:].split("],[", 4)
rows[3] = ",".join(rows[3].split(",")[:2])
open("bad_frame.html", "w").write(html[:frames] + "],[".join(rows))
PY

"$MOTION_PYTHON" "$here/viewer_browser.py" "$MOTION_SCRATCH"
