# Sourced by tests/cli/*_test.sh: the scratch folder, failure and skip helpers.
# A reference tool (numpy, python3-torch, Blender, ...) that is missing fails the test: scripts/
# setup.sh installs every one. With MOTION_ALLOW_SKIP=1 the check is left out instead and the
# script ends with exit 77, which CTest (SKIP_RETURN_CODE 77) shows as "skipped", never "passed".
fail() { echo "FAIL: $*" >&2; exit 1; }
# enter_scratch: every test writes under its own folder, $MOTION_SCRATCH (tests/CMakeLists.txt
# gives each script its own): empties it and makes it the working folder.
enter_scratch() {
  [ -n "${MOTION_SCRATCH:-}" ] || fail "MOTION_SCRATCH is not set (tests/CMakeLists.txt sets it)"
  rm -rf "$MOTION_SCRATCH"
  mkdir -p "$MOTION_SCRATCH" && cd "$MOTION_SCRATCH" || fail "cannot make $MOTION_SCRATCH"
}
motion_skipped=""
# have TOOL CMD...: runs CMD quietly; true when it succeeds. Otherwise fails the script, or with
# MOTION_ALLOW_SKIP=1 records TOOL as skipped and returns false (the caller leaves its check out).
have() {
  local tool=$1
  shift
  if "$@" > /dev/null 2>&1; then return 0; fi
  [ "${MOTION_ALLOW_SKIP:-0}" = 1 ] \
    || fail "$tool is not available (scripts/setup.sh installs it; MOTION_ALLOW_SKIP=1 skips)"
  echo "skipped: $tool is not available (MOTION_ALLOW_SKIP=1)" >&2
  motion_skipped="$motion_skipped $tool"
  return 1
}
# need TOOL CMD...: as have, but the whole script depends on TOOL: exits 77 at once when skipped.
need() { have "$@" || exit 77; }
# finish MESSAGE: the script's last line: exit 77 when a check was skipped, else print MESSAGE.
finish() {
  if [ -n "$motion_skipped" ]; then
    echo "skipped checks:$motion_skipped" >&2
    exit 77
  fi
  echo "$*"
}
# free_port: a TCP port on 127.0.0.1 that nothing listens on now (for a rendezvous store).
free_port() {
  "$MOTION_PYTHON" -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])"
}
