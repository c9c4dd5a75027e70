// The viewer's live mode (docs/serve.md, "Live page"), served by `motion serve` at /live: the
// microphone (getUserMedia) streams float32 PCM at the audio context's own rate over the protocol
// of docs/serve.md to ws://<this host>/stream; the server resamples it to the model's rate and
// answers every chunk with the frames it released. Each frames message is appended to the page's
// head track (motionViewer.pushFrames, docs/viewer.md) and the page shows its newest frame.
//
//   /live?model=NAME         the model to drive (default: the server's only model)
//   motionLive.state()       {status: "starting" | "streaming" | "ending" | "ended" | "error",
//                            ready (the server's ready message), sent (samples), frames (every
//                            frame received: {index, time, values}), poses ({index, frame,
//                            quaternion [x, y, z, w]}: what the page showed after each message
//                            that held frames), end (the end message), error}
//   motionLive.samples(a, b) the samples sent, a..b (floats), for checks against the server
//   motionLive.stop()        stops the microphone and sends {"type":"end"}: the rest of the
//                            frames and the end message follow
// Audio goes out in the byte order of the machine, which is little-endian on every platform a
// browser runs on (the protocol's order).
(function () {
  'use strict';

  const params = new URLSearchParams(location.search);
  const live = { status: 'starting', ready: null, sent: 0, frames: [], poses: [], end: null, error: null };
  const sent = [];  // Float32Array chunks, in order
  let ws = null, ctx = null, stream = null, source = null, node = null, fps = 0;

  function stopAudio() {
    if (node) { node.onaudioprocess = null; node.disconnect(); }
    if (source) source.disconnect();
    if (stream) stream.getTracks().forEach((t) => t.stop());
    node = source = stream = null;
  }

  function fail(message) {
    if (live.status === 'error') return;
    live.error = message;
    live.status = 'error';
    stopAudio();
    const e = document.getElementById('error');
    e.textContent = 'Live: ' + message;
    e.hidden = false;
  }

  function onReady(msg) {
    const head = msg.channels.length === 3 && msg.representation === 'rotvec';
    if (!head) {
      fail('model "' + msg.model + '" is a body model; the live page shows head models (rotation vectors)');
      ws.close();
      return;
    }
    live.ready = msg;
    fps = msg.fps;
    motionViewer.load({ title: 'live: ' + msg.model, fps: fps, tracks: [{ name: msg.model, kind: 'head', frames: [] }] });
    motionViewer.pause();
    document.getElementById('clock').textContent = 'latency ' + msg.latency_s.toFixed(3) + ' s';
    source = ctx.createMediaStreamSource(stream);
    node = ctx.createScriptProcessor(2048, 1, 1);
    node.onaudioprocess = (e) => {
      if (live.status !== 'streaming') return;
      const x = new Float32Array(e.inputBuffer.getChannelData(0));  // a copy: the buffer is reused
      sent.push(x);
      live.sent += x.length;
      ws.send(x.buffer);
    };
    source.connect(node);
    node.connect(ctx.destination);  // a processor runs only while connected; it outputs silence
    live.status = 'streaming';
  }

  function onFrames(msg) {
    if (msg.frames.length === 0) return;
    motionViewer.pushFrames(0, msg.frames.map((f) => f.values));
    for (const f of msg.frames) live.frames.push(f);
    const last = msg.frames[msg.frames.length - 1];
    motionViewer.seek(last.index / fps);  // frame floor(t * fps) = last.index
    const p = motionViewer.pose(0);
    live.poses.push({ index: last.index, frame: p.frame, quaternion: p.quaternion });
  }

  function onMessage(e) {
    let msg;
    try {
      msg = JSON.parse(e.data);
    } catch (err) {
      return fail('the server sent a message that is not JSON');
    }
    if (msg.type === 'ready') return onReady(msg);
    if (msg.type === 'frames') return onFrames(msg);
    if (msg.type === 'end') {
      live.end = msg;
      live.status = 'ended';
      return;
    }
    if (msg.type === 'error') return fail(msg.message);
    fail('unknown message type ' + JSON.stringify(msg.type));
  }

  async function start() {
    try {
      stream = await navigator.mediaDevices.getUserMedia(
          { audio: { channelCount: 1, echoCancellation: false, noiseSuppression: false, autoGainControl: false } });
    } catch (err) {
      return fail('no microphone: ' + err.message);
    }
    ctx = new AudioContext();
    if (ctx.state !== 'running') await ctx.resume();
    ws = new WebSocket((location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/stream');
    ws.binaryType = 'arraybuffer';
    ws.onopen = () => {
      const start = { type: 'start', format: 'float32', sample_rate: ctx.sampleRate, output: 'json', fixed_latency: true };
      if (params.get('model')) start.model = params.get('model');
      ws.send(JSON.stringify(start));
    };
    ws.onmessage = onMessage;
    ws.onerror = () => fail('the connection to the server failed');
    ws.onclose = (e) => {
      stopAudio();
      if (live.status !== 'ended' && live.status !== 'error') fail('the server closed the session (' + e.code + ' ' + e.reason + ')');
    };
  }

  function stop() {
    if (live.status !== 'streaming') return;
    stopAudio();
    live.status = 'ending';
    ws.send(JSON.stringify({ type: 'end' }));
  }

  function samples(a, b) {
    const all = new Float32Array(live.sent);
    let pos = 0;
    for (const x of sent) { all.set(x, pos); pos += x.length; }
    return Array.from(all.subarray(a || 0, b === undefined ? all.length : b));
  }

  window.motionLive = { state: () => live, samples: samples, stop: stop };
  start();
})();
