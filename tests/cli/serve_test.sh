#!/usr/bin/env bash
# motion serve: the executable on loopback (port 0) with the Python client of docs/serve.md and
# the C++ serve_client, both against `motion synth --stream` of the same 16 kHz WAV in 40 ms
# chunks; the resampler delays of the common input rates measured before listening; /health and
# /metrics; SIGTERM mid-session drains it and exits 0; one log line per session; a missing model
# and a port in use fail with one error. Every wait is bounded.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SOURCE_DIR:?}" "${MOTION_SCRATCH:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"; enter_scratch
fail() { echo "FAIL: $*" >&2; [ -f serve.log ] && tail -20 serve.log >&2; exit 1; }
if ! "$MOTION_PYTHON" -c "import numpy, websockets" 2>/dev/null; then
  fail "python3-numpy and python3-websockets are needed (scripts/setup.sh installs them)"
fi
client_bin=$(dirname "$MOTION")/serve_client
wav="$MOTION_SOURCE_DIR/tests/fixtures/audio/speech16k.wav"

"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/export/make_pipeline.py" p lstm > /dev/null
"$MOTION" export --pipeline p/pipeline.yaml --out head.pt > /dev/null
"$MOTION" synth --model head.pt --audio "$wav" --out ref.npy --stream --chunk-ms 40 > /dev/null

server_pid=""
cleanup() { if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; fi; }
trap cleanup EXIT
"$MOTION" serve --model head.pt --port 0 > serve.out 2> serve.log &
server_pid=$!
for _ in $(seq 100); do grep -q listening serve.out 2>/dev/null && break; sleep 0.1; done
port=$("$MOTION_PYTHON" -c "import json; print(json.load(open('serve.out'))['port'])") || fail "no listening line"

# The Python client, extracted from the documentation.
"$MOTION_PYTHON" - "$MOTION_SOURCE_DIR/docs/serve.md" <<'PY'
import re, sys
doc = open(sys.argv[1]).read()
open("client.py", "w").write(re.search(r"<!-- python-client -->\n```python\n(.*?)```", doc, re.S).group(1))
cpp = re.search(r"<!-- cpp-client -->\n```cpp\n(.*?)```", doc, re.S).group(1)
src = open(sys.argv[1].replace("docs/serve.md", "apps/serve_client/main.cpp")).read()
assert cpp == src, "docs/serve.md's C++ client differs from apps/serve_client/main.cpp"
PY
timeout 120 "$MOTION_PYTHON" client.py "ws://127.0.0.1:$port/stream" head "$wav" > py.txt || fail "python client"
timeout 120 "$client_bin" "$port" head "$wav" > cpp.csv || fail "C++ client"
"$MOTION_PYTHON" - <<'PY'
import numpy as np
ref = np.load("ref.npy")
lines = [l for l in open("py.txt") if not l.startswith("#")]
py = np.array([[float(v) for v in l.split()] for l in lines])
cpp = np.loadtxt("cpp.csv", delimiter=",", ndmin=2)
for name, got in (("python", py), ("c++", cpp)):
    assert got.shape == (ref.shape[0], 2 + ref.shape[1]), (name, got.shape, ref.shape)
    assert (got[:, 0] == np.arange(ref.shape[0])).all(), name + ": frame indices"
    assert np.abs(got[:, 1] - np.arange(ref.shape[0]) / 100.0).max() < 1e-6, name + ": times"
    d = np.abs(got[:, 2:] - ref).max()
    assert d <= 1e-6, "%s client differs from motion synth --stream by %g" % (name, d)
    print("%s client: %d frames, max |diff| vs synth --stream %.3g" % (name, ref.shape[0], d))
end = [l for l in open("py.txt") if l.startswith("# {")][0]
assert '"reason": "client"' in end or '"reason":"client"' in end, end
PY

# The resampler delays of the common input rates were measured before listening (one log line
# ahead of "listening"); a session at 16 kHz announces the one measured.
"$MOTION_PYTHON" - "$port" <<'PY'
import asyncio, json, re, sys
import websockets
log = open("serve.log").read()
m = re.search(r"resampler delays measured in ([0-9.]+) s: (.*)", log)
assert m and log.index(m.group(0)) < log.index("listening on"), "no resampler delays logged before listening"
delays = {(float(a), float(b)): float(d) for a, b, d in re.findall(r"([0-9.]+) -> ([0-9.]+) Hz ([0-9.]+) s", m.group(2))}
assert set(delays) == {(r, 4000.0) for r in (16000.0, 22050.0, 44100.0, 48000.0)}, delays
async def ready(rate):
    async with websockets.connect("ws://127.0.0.1:%s/stream" % sys.argv[1]) as ws:
        await ws.send(json.dumps({"type": "start", "sample_rate": rate}))
        r = json.loads(await ws.recv())
        await ws.send(json.dumps({"type": "end"}))
        await ws.recv(); await ws.recv()
        return r
r = asyncio.run(asyncio.wait_for(ready(16000), 30))
assert abs(r["resampler_delay_s"] - delays[(16000.0, 4000.0)]) < 1e-5, (r, delays)
print("serve: resampler delays measured before listening in %s s (%s); a 16 kHz session announces %.5f s"
      % (m.group(1), m.group(2), r["resampler_delay_s"]))
PY

# Faults against the server process, its memory read from /proc before and after (VmRSS,
# VmHWM): clients vanishing mid-stream, garbage bytes, an oversize message, a client that never
# reads, a flood of connections; then a correct session still equals synth --stream.
"$MOTION_PYTHON" - "$port" "$wav" "$server_pid" <<'PY'
import asyncio, json, socket, sys, wave
import numpy as np
import websockets
port, wav, pid = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
url = "ws://127.0.0.1:%d/stream" % port

def mem():
    f = dict(l.split(":", 1) for l in open("/proc/%d/status" % pid))
    return int(f["VmRSS"].split()[0]) / 1024, int(f["VmHWM"].split()[0]) / 1024

with wave.open(wav) as w:
    pcm = w.readframes(w.getnframes())

async def vanish():
    ws = await websockets.connect(url)
    await ws.send(json.dumps({"type": "start", "sample_rate": 16000}))
    await asyncio.wait_for(ws.recv(), 10)
    await ws.send(pcm[:6400])
    await asyncio.wait_for(ws.recv(), 10)
    ws.transport.abort()  # gone without a close frame

async def expect_close(send, code):
    async with websockets.connect(url, max_size=None) as ws:
        await ws.send(json.dumps({"type": "start", "sample_rate": 16000}))
        await asyncio.wait_for(ws.recv(), 10)
        try:
            await send(ws)  # the server may close while the message is still being sent
        except websockets.ConnectionClosed as e:
            assert e.code == code, (e.code, code)
            return
        try:
            while True:
                await asyncio.wait_for(ws.recv(), 10)
        except websockets.ConnectionClosed as e:
            assert e.code == code, (e.code, code)

async def never_reads():
    # Sends 1 MiB messages and reads nothing: the server drops it once its unsent output passes
    # the bound (the socket then fails), rather than buffering without end.
    ws = await websockets.connect(url, max_queue=1)
    await ws.send(json.dumps({"type": "start", "sample_rate": 16000}))
    big = (pcm * 40)[:(1 << 20) - 2]
    try:
        for _ in range(400):
            await asyncio.wait_for(ws.send(big), 10)
        raise AssertionError("a client that never reads was not dropped")
    except (websockets.ConnectionClosed, ConnectionError, asyncio.TimeoutError):
        pass
    ws.transport.abort()

def flood(n):
    socks = [socket.create_connection(("127.0.0.1", port), timeout=10) for _ in range(n)]
    for s in socks:
        s.close()

async def good():
    async with websockets.connect(url) as ws:
        await ws.send(json.dumps({"type": "start", "sample_rate": 16000, "output": "binary"}))
        await asyncio.wait_for(ws.recv(), 10)
        out = []
        for pos in range(0, len(pcm), 1280):
            await ws.send(pcm[pos:pos + 1280])
            out.append(await asyncio.wait_for(ws.recv(), 10))
        await ws.send(json.dumps({"type": "end"}))
        out.append(await asyncio.wait_for(ws.recv(), 10))
        await asyncio.wait_for(ws.recv(), 10)
    rows = []
    for m in out:
        k, d = np.frombuffer(m[4:12], "<u4")
        rec = np.frombuffer(m[12:], np.dtype([("i", "<u4"), ("t", "<f4"), ("v", "<f4", (d,))]))
        assert len(rec) == k
        rows += list(rec["v"])
    return np.array(rows)

async def main():
    # Under AddressSanitizer (scripts/sanitize.sh) freed blocks wait in its quarantine (256 MB by
    # default) before reuse, so the first round's frees raise resident memory by up to that much:
    # growth is then counted from the end of the first round.
    asan = "libasan" in open("/proc/%d/maps" % pid).read()
    rounds = [mem()]
    for _ in range(3):
        for _ in range(5):
            await vanish()
        s = socket.create_connection(("127.0.0.1", port), timeout=10)
        s.sendall(bytes((i * 7919) & 0xff for i in range(3000)))
        s.settimeout(10)
        try:
            while s.recv(4096):
                pass
        except ConnectionResetError:
            pass
        s.close()
        await expect_close(lambda ws: ws.send(b"\0" * ((1 << 20) + 2)), 1009)
        await expect_close(lambda ws: ws.send("garbage"), 1008)
        await never_reads()
        flood(60)
        rounds.append(mem())
    await asyncio.sleep(0.5)
    got = await good()
    ref = np.load("ref.npy")
    assert got.shape == ref.shape and np.abs(got - ref).max() <= 1e-6, (got.shape, ref.shape)
    rss1, hwm1 = mem()
    print("server memory through 3 rounds of faults: VmRSS %s -> %.1f MB, VmHWM %s -> %.1f MB%s"
          % (" -> ".join("%.1f" % m[0] for m in rounds), rss1,
             " -> ".join("%.1f" % m[1] for m in rounds), hwm1,
             " (AddressSanitizer: counted from the first round)" if asan else ""))
    rss0, hwm0 = rounds[1] if asan else rounds[0]
    assert rss1 - rss0 < 64 and hwm1 - hwm0 < 64, "the server's memory grew by more than 64 MB"

asyncio.run(main())
PY

# /health and /metrics; then SIGTERM while a session is open.
"$MOTION_PYTHON" - "$port" "$wav" "$server_pid" <<'PY'
import asyncio, json, os, signal, sys, urllib.request, wave
import websockets
port, wav, pid = int(sys.argv[1]), sys.argv[2], int(sys.argv[3])
get = lambda p: json.load(urllib.request.urlopen("http://127.0.0.1:%d%s" % (port, p), timeout=10))
h = get("/health")
assert h["status"] == "ok" and h["models"] == ["head"] and h["sessions"] == 0, h
m = get("/metrics")
assert m["sessions"]["total"] >= 2 and m["errors"] >= 9 and m["chunks_total"] > 0 and m["chunk_compute_ms"]["p99"] > 0, m
print("metrics:", json.dumps(m))
with wave.open(wav) as w:
    pcm = w.readframes(16000)  # the first second

async def drained():
    async with websockets.connect("ws://127.0.0.1:%d/stream" % port) as ws:
        await ws.send(json.dumps({"type": "start", "sample_rate": 16000}))
        json.loads(await asyncio.wait_for(ws.recv(), 10))
        frames = 0
        for pos in range(0, len(pcm), 1280):
            await ws.send(pcm[pos:pos + 1280])
            frames += len(json.loads(await asyncio.wait_for(ws.recv(), 10))["frames"])
        assert get("/health")["sessions"] == 1
        os.kill(pid, signal.SIGTERM)
        frames += len(json.loads(await asyncio.wait_for(ws.recv(), 10))["frames"])
        end = json.loads(await asyncio.wait_for(ws.recv(), 10))
        assert end["type"] == "end" and end["reason"] == "shutdown", end
        assert frames == end["frames"] == 100, (frames, end)  # 1 s at 100 fps, all of it
        try:
            await asyncio.wait_for(ws.recv(), 10)
            raise AssertionError("no close after the end message")
        except websockets.ConnectionClosed as e:
            assert e.code == 1001, e.code

asyncio.run(drained())
PY
rc=0
for _ in $(seq 150); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
wait "$server_pid" || rc=$?
server_pid=""
[ "$rc" -eq 0 ] || fail "exit status $rc after SIGTERM"
[ "$(grep -c 'info: session [0-9]' serve.log)" -eq "$(( 4 + 3 * 8 + 1 ))" ] || fail "expected one log line per session: $(grep session serve.log)"
grep -q "end: shutdown" serve.log || fail "no drained session in the log"
grep -q "p99 compute" serve.log || fail "no p99 in the session log line"

# Errors: a missing model; a port in use.
rc=0; "$MOTION" serve --model missing.pt --port 0 > /dev/null 2> err.txt || rc=$?
[ "$rc" -ne 0 ] && grep -q "missing.pt" err.txt || fail "missing model: rc $rc $(cat err.txt)"
"$MOTION_PYTHON" - "$MOTION" <<'PY'
import socket, subprocess, sys
s = socket.socket(); s.bind(("127.0.0.1", 0)); s.listen(1)
port = s.getsockname()[1]
r = subprocess.run([sys.argv[1], "serve", "--model", "head.pt", "--port", str(port)], capture_output=True, text=True, timeout=60)
assert r.returncode != 0 and ("127.0.0.1:%d" % port) in r.stderr and "cannot listen" in r.stderr, (r.returncode, r.stderr)
PY
echo "serve_test: ok"
