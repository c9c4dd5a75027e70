#!/usr/bin/env bash
# motion serve's live page (/live) end to end in headless Chromium with a fake microphone playing
# tests/fixtures/audio/speech16k.wav (tests/cli/serve_live_browser.py), for a head model and for a
# body model whose file records its skeleton (motion export --skeleton): the frames the page
# receives equal `motion synth --stream` of the samples it sent, and the head or skeleton it shows
# is each frame's; a body model without a skeleton is a clear message on the page. Also: /live is
# a self-contained HTML page, /model hands over the skeleton. Every wait is bounded.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SOURCE_DIR:?}" "${MOTION_SCRATCH:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"; enter_scratch
fail() { echo "FAIL: $*" >&2; [ -f serve.log ] && tail -20 serve.log >&2; exit 1; }
for tool in /usr/bin/chromium /usr/bin/chromedriver; do
  [ -x "$tool" ] || fail "$tool is needed (scripts/setup.sh installs chromium and chromium-driver)"
done
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/export/make_pipeline.py" p lstm > /dev/null
"$MOTION" export --pipeline p/pipeline.yaml --out head.pt > /dev/null
# A body model: rotation vectors of Spine, LeftArm and RightForeArm, in the walk's skeleton.
skeleton="$MOTION_SOURCE_DIR/tests/fixtures/motion/pymo_walk_120fps.bvh"
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/export/make_pipeline.py" b lstm body > /dev/null
"$MOTION" export --pipeline b/pipeline.yaml --skeleton "$skeleton" --out body.pt > body.json
grep -q '"skeleton": true' body.json || fail "motion export --skeleton: no skeleton recorded"
"$MOTION" export --pipeline b/pipeline.yaml --out bare.pt > /dev/null

server_pid=""
cleanup() { if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; wait "$server_pid" 2>/dev/null || true; fi; }
trap cleanup EXIT
"$MOTION" serve --model head.pt --model body.pt --model bare.pt --port 0 > serve.out 2> serve.log &
server_pid=$!
for _ in $(seq 100); do grep -q listening serve.out 2>/dev/null && break; sleep 0.1; done
port=$("$MOTION_PYTHON" -c "import json; print(json.load(open('serve.out'))['port'])") || fail "no listening line"

"$MOTION_PYTHON" - "$port" <<'PY'
import sys, urllib.request
r = urllib.request.urlopen("http://127.0.0.1:%s/live" % sys.argv[1], timeout=30)
page = r.read().decode()
assert r.headers["Content-Type"].startswith("text/html"), r.headers["Content-Type"]
assert "window.motionLive" in page and "window.motionViewer" in page and "src=\"http" not in page
print("live: /live is a self-contained page of %d bytes" % len(page))
PY
timeout 600 "$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/serve_live_browser.py" "$MOTION_SCRATCH" "$port" \
  "$MOTION_SOURCE_DIR/tests/fixtures/audio/speech16k.wav" "$MOTION" "$skeleton" || fail "live page"
[ "$(grep -c "model head .*end: end" serve.log)" -eq 1 ] || fail "no session log line of head ending with the client's end"
[ "$(grep -c "model body .*end: end" serve.log)" -eq 1 ] || fail "no session log line of body ending with the client's end"
"$MOTION_PYTHON" -c "import json, sys, urllib.request as u; sys.exit(json.load(u.urlopen('http://127.0.0.1:$port/health', timeout=30))['status'] != 'ok')" \
  || fail "the server is not healthy after the sessions"
kill -TERM "$server_pid"
rc=0; wait "$server_pid" || rc=$?
server_pid=""
[ "$rc" -eq 0 ] || fail "exit status $rc after SIGTERM"
echo "serve_live_test: ok"
