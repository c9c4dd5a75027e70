// The viewer's live mode (docs/serve.md, "Live page"), served by `motion serve` at /live: the
// microphone (getUserMedia) streams float32 PCM at the audio context's own rate over the protocol
// of docs/serve.md to ws://<this host>/stream; the server resamples it to the model's rate and
// answers every chunk with the frames it released. Each frames message is appended to the page's
// track (motionViewer.pushFrames, docs/viewer.md) and the page shows its newest frame.
//
// A head model (channels rx, ry, rz) turns the viewer's head. A body model (channels
// <joint>_rx, _ry, _rz: rotation vectors of joints) needs the skeleton its file records, which
// GET /model?name=NAME hands over (docs/serve.md): the page builds it as the viewer builds a BVH
// body, and each frame becomes BVH channel values — the skeleton's own frame, with every driven
// joint's rotation vector written as Euler angles in that joint's channel order.
//
//   /live?model=NAME         the model to drive (default: the server's only model)
//   motionLive.state()       {status: "starting" | "streaming" | "ending" | "ended" | "error",
//                            ready (the server's ready message), sent (samples), frames (every
//                            frame received: {index, time, values}), poses (what the page showed
//                            after each message that held frames: {index, frame, and for a head
//                            quaternion [x, y, z, w], for a body rotations {joint: local
//                            quaternion [x, y, z, w]} of every joint}), end (the end message),
//                            error}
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

  // The joints of body channels <joint>_rx, _ry, _rz; null for other channels.
  function rotvecJoints(channels) {
    if (channels.length === 0 || channels.length % 3 !== 0) return null;
    const joints = [];
    for (let k = 0; k < channels.length; k += 3) {
      const j = channels[k].slice(0, -3);
      if (!j || channels[k] !== j + '_rx' || channels[k + 1] !== j + '_ry' || channels[k + 2] !== j + '_rz') return null;
      joints.push(j);
    }
    return joints;
  }

  // A body track from the skeleton of GET /model and the frame converter: driven joint k takes
  // values 3k..3k+2 (a rotation vector, radians), written into its rotation channels as the
  // intrinsic Euler angles (degrees) of its channel order; every other channel keeps the
  // skeleton's frame.
  let toChannels = null;
  function bodyTrack(msg, viewer, joints) {
    const track = viewer.tracks[0];
    const rest = track.frames[0];
    let first = 0;
    const slots = track.joints.map((j) => { const f = first; first += j.channels.length; return f; });
    const driven = joints.map((name) => {
      const i = track.joints.findIndex((j) => j.name === name);
      if (i < 0) throw new Error('the skeleton has no joint ' + name);
      const rot = [];
      track.joints[i].channels.forEach((c, k) => { if (c.endsWith('rotation')) rot.push({ axis: c[0], slot: slots[i] + k }); });
      if (rot.length !== 3) throw new Error('joint ' + name + ' has ' + rot.length + ' rotation channels, not 3');
      return { order: rot.map((r) => r.axis).join(''), rot: rot };
    });
    const q = new THREE.Quaternion(), axis = new THREE.Vector3(), euler = new THREE.Euler();
    toChannels = (values) => {
      const out = rest.slice();
      driven.forEach((d, k) => {
        const x = values[3 * k], y = values[3 * k + 1], z = values[3 * k + 2];
        const angle = Math.hypot(x, y, z);
        if (angle < 1e-12) q.set(0, 0, 0, 1);
        else q.setFromAxisAngle(axis.set(x / angle, y / angle, z / angle), angle);
        euler.setFromQuaternion(q, d.order);
        for (const r of d.rot) out[r.slot] = euler[r.axis.toLowerCase()] * 180 / Math.PI;
      });
      return out;
    };
    track.name = msg.model;
    track.frames = [];
    return track;
  }

  function onReady(msg) {
    live.ready = msg;
    fps = msg.fps;
    const head = msg.representation === 'rotvec' && msg.channels.length === 3 && !msg.channels[0].includes('_');
    const joints = msg.representation === 'rotvec' && !head ? rotvecJoints(msg.channels) : null;
    if (!head && !joints) {
      fail('model "' + msg.model + '" gives ' + msg.representation + ' channels ' + msg.channels.join(' ') +
           '; the live page shows rotation vectors of a head (rx ry rz) or of body joints (<joint>_rx _ry _rz)');
      return ws.close();
    }
    if (head) {
      motionViewer.load({ title: 'live: ' + msg.model, fps: fps, tracks: [{ name: msg.model, kind: 'head', frames: [] }] });
      return listen(msg);
    }
    fetch('/model?name=' + encodeURIComponent(msg.model)).then((r) => r.json()).then((d) => {
      if (!d.skeleton) {
        fail('model "' + msg.model + '" is a body model whose file records no skeleton; export it with one ' +
             '(motion export --skeleton REF.bvh, docs/export.md) to see it move here');
        return ws.close();
      }
      const viewer = d.skeleton.viewer;
      viewer.title = 'live: ' + msg.model;
      viewer.fps = fps;
      viewer.tracks = [bodyTrack(msg, viewer, joints)];
      motionViewer.load(viewer);
      listen(msg);
    }).catch((err) => { fail('the skeleton of model "' + msg.model + '": ' + err.message); ws.close(); });
  }

  // Starts sending the microphone once the page can show the model.
  function listen(msg) {
    if (live.status !== 'starting') return;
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
    motionViewer.pushFrames(0, msg.frames.map((f) => (toChannels ? toChannels(f.values) : f.values)));
    for (const f of msg.frames) live.frames.push(f);
    const last = msg.frames[msg.frames.length - 1];
    motionViewer.seek(last.index / fps);  // frame floor(t * fps) = last.index
    const p = motionViewer.pose(0);
    if (p.quaternion) {
      live.poses.push({ index: last.index, frame: p.frame, quaternion: p.quaternion });
    } else {
      const rotations = {};
      p.joints.forEach((name, i) => { rotations[name] = p.rotations[i]; });
      live.poses.push({ index: last.index, frame: p.frame, rotations: rotations });
    }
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
