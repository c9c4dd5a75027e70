// The libmotion browser viewer (docs/viewer.md): head and body motion with its speech.
//
// Motion input is the API `motionViewer` (window.motionViewer):
//   load(data)               data as written by eval::viewer_data_json (libmotion/eval/viewer.h):
//                            {title, fps, layout, speaking, genea_joints, tracks: [{name, kind:
//                            "head", frames: [[rx, ry, rz], ...]} | {name, kind: "body",
//                            joints: [{name, parent, offset, channels, end}], frames: [[...]]}]}
//   setFrames(track, frames) replaces a track's frames; pushFrames(track, frames) appends (a live
//                            source); track is a name or an index
//   seek(t), play(), pause(), setSpeed(s), setLoop(b), setLayout("side" | "overlay")
//   state()                  clock time, the frame shown and the time it was drawn for, ...
//   pose(track)              what the scene shows: body joint world positions and local
//                            rotations, head rotation
// The clock is the audio's currentTime when the page has audio, a wall clock otherwise. At time
// t a track shows frame floor(t * fps), clamped to its frames (the pose at time frame / fps).
(function () {
  'use strict';

  const COLORS = [0x3a6fb0, 0xd0642a, 0x3f9a4f, 0x8a4fb0];
  const GENEA_COLOR = 0xc0392b;
  const AXES = { X: new THREE.Vector3(1, 0, 0), Y: new THREE.Vector3(0, 1, 0), Z: new THREE.Vector3(0, 0, 1) };
  const CHANNELS = ['Xposition', 'Yposition', 'Zposition', 'Xrotation', 'Yrotation', 'Zrotation'];

  const el = (id) => document.getElementById(id);
  const audio = el('audio');
  const canvas = el('canvas');

  let renderer = null, scene = null, camera = null, controls = null;
  let fps = 0, tracks = [], genea = new Set(), speaking = [];
  let playing = false, speed = 1, loop = false, layout = 'side';
  let clockBase = 0, wallBase = 0;  // the wall clock without audio
  let pendingSeek = null;           // a seek before the audio's metadata is known
  let rendered = { time: 0, frames: [], drawnAt: 0 };
  let started = false;

  function showError(message) {
    const e = el('error');
    e.textContent = message;
    e.hidden = false;
    if (!started) el('stage').hidden = true;  // a message rather than a blank canvas
  }

  function hasAudio() { return audio.hasAttribute('src') && audio.getAttribute('src') !== ''; }

  // ---- Data checks: one message naming the track and frame. ----
  function checkFrames(frames, width, where, first) {
    if (!Array.isArray(frames)) throw new Error(where + ': "frames" must be a list of frames');
    for (let k = 0; k < frames.length; ++k) {
      const f = frames[k];
      if (!Array.isArray(f) || f.length !== width)
        throw new Error(where + ': frame ' + (first + k) + ' has ' + (Array.isArray(f) ? f.length : 'no') +
                        ' values, expected ' + width);
      for (let c = 0; c < width; ++c)
        if (f[c] !== null && !Number.isFinite(f[c]))
          throw new Error(where + ': frame ' + (first + k) + ', value ' + c + ' is not a number: ' + JSON.stringify(f[c]));
    }
  }

  function trackWidth(t, where) {
    if (t.kind === 'head') return 3;
    if (t.kind !== 'body') throw new Error(where + ': unknown kind ' + JSON.stringify(t.kind) + ' (expected "head" or "body")');
    if (!Array.isArray(t.joints) || t.joints.length === 0) throw new Error(where + ': "joints" must be a non-empty list');
    let width = 0;
    t.joints.forEach((j, i) => {
      const w = where + ', joint ' + i;
      if (typeof j.name !== 'string') throw new Error(w + ': no name');
      if (!Number.isInteger(j.parent) || j.parent >= i || j.parent < -1) throw new Error(w + ' ("' + j.name + '"): bad parent ' + j.parent);
      if (!Array.isArray(j.offset) || j.offset.length !== 3 || !j.offset.every(Number.isFinite))
        throw new Error(w + ' ("' + j.name + '"): "offset" must be 3 numbers');
      if (!Array.isArray(j.channels) || !j.channels.every((c) => CHANNELS.includes(c)))
        throw new Error(w + ' ("' + j.name + '"): unknown channels ' + JSON.stringify(j.channels));
      width += j.channels.length;
    });
    return width;
  }

  function checkData(d) {
    if (d === null || typeof d !== 'object') throw new Error('the motion data is not an object');
    if (!(typeof d.fps === 'number' && d.fps > 0)) throw new Error('"fps" must be a positive number, got ' + JSON.stringify(d.fps));
    if (!Array.isArray(d.tracks) || d.tracks.length === 0) throw new Error('"tracks" must be a non-empty list');
    d.tracks.forEach((t, i) => {
      const where = 'track ' + i + (t && typeof t.name === 'string' ? ' ("' + t.name + '")' : '');
      if (t === null || typeof t !== 'object') throw new Error(where + ' is not an object');
      checkFrames(t.frames, trackWidth(t, where), where, 0);  // none yet is fine for a live source
    });
    if (d.speaking !== undefined && !(Array.isArray(d.speaking) && d.speaking.every(
        (s) => Array.isArray(s) && s.length === 3 && s.every(Number.isFinite) && s[1] >= s[0])))
      throw new Error('"speaking" must be a list of [start, end, speaker] with end >= start');
  }

  // ---- Models. ----
  function material(color) { return new THREE.MeshLambertMaterial({ color: color, transparent: true, opacity: 1 }); }

  // A head of radius 1 looking along +z: eyes, nose and mouth make pitch (x), yaw (y) and roll (z)
  // each visible; the neck does not turn.
  function buildHead(t, color) {
    const object = new THREE.Group();
    const head = new THREE.Group();
    const skull = new THREE.Mesh(new THREE.SphereBufferGeometry(1, 40, 28), material(color));
    skull.scale.set(0.88, 1.08, 0.98);
    head.add(skull);
    for (const side of [-1, 1]) {
      const eye = new THREE.Mesh(new THREE.SphereBufferGeometry(0.17, 20, 14), material(0xffffff));
      eye.position.set(0.32 * side, 0.22, 0.8);
      const pupil = new THREE.Mesh(new THREE.SphereBufferGeometry(0.08, 16, 12), material(0x111111));
      pupil.position.set(0.32 * side, 0.22, 0.96);
      const ear = new THREE.Mesh(new THREE.SphereBufferGeometry(0.2, 16, 12), material(color));
      ear.scale.set(0.4, 1, 0.7);
      ear.position.set(0.88 * side, 0.05, 0);
      head.add(eye, pupil, ear);
    }
    const nose = new THREE.Mesh(new THREE.ConeBufferGeometry(0.13, 0.42, 20), material(0x9a5b3c));
    nose.rotation.x = Math.PI / 2;  // apex along +z
    nose.position.set(0, -0.02, 1.08);
    const mouth = new THREE.Mesh(new THREE.BoxBufferGeometry(0.42, 0.07, 0.08), material(0x7a1f1f));
    mouth.position.set(0, -0.45, 0.84);
    head.add(nose, mouth);
    const neck = new THREE.Mesh(new THREE.CylinderBufferGeometry(0.32, 0.4, 0.9, 24), material(0x999999));
    neck.position.set(0, -1.25, -0.1);
    object.add(head, neck);
    return { object: object, head: head, radius: 1.6, center: new THREE.Vector3(0, -0.3, 0) };
  }

  // A BVH skeleton as THREE.Bone objects; spheres at the joints and cylinders along the bones,
  // the GENEA upper-body joints and the bones between them larger and coloured.
  function buildBody(t, color) {
    const object = new THREE.Group();
    let first = 0;
    const bones = t.joints.map((j) => {
      const b = new THREE.Bone();
      b.name = j.name;
      b.userData.first = first;
      first += j.channels.length;
      return b;
    });
    t.joints.forEach((j, i) => (j.parent >= 0 ? bones[j.parent] : object).add(bones[i]));
    const segments = [];
    t.joints.forEach((j, i) => {
      if (j.parent >= 0) segments.push([bones[j.parent], bones[i], genea.has(j.name) && genea.has(t.joints[j.parent].name)]);
      if (j.end) {
        const end = new THREE.Object3D();
        end.position.fromArray(j.end);
        bones[i].add(end);
        segments.push([bones[i], end, genea.has(j.name)]);
      }
    });
    const track = { object: object, bones: bones, segments: segments, meshes: [], spheres: [] };
    if (t.frames.length) poseBody(track, t, 0);
    else track.object.updateMatrixWorld(true);
    // Sizes follow the skeleton: its extent in the first frame (or at rest).
    const box = new THREE.Box3();
    const p = new THREE.Vector3();
    for (const b of bones) box.expandByPoint(b.getWorldPosition(p));
    for (const s of segments) box.expandByPoint(s[1].getWorldPosition(p));
    const size = Math.max(box.getSize(new THREE.Vector3()).length(), 1e-6);
    const cylinder = new THREE.CylinderBufferGeometry(1, 1, 1, 10);
    cylinder.translate(0, 0.5, 0);
    for (const s of segments) {
      const m = new THREE.Mesh(cylinder, material(s[2] ? GENEA_COLOR : color));
      m.userData.radius = size * (s[2] ? 0.009 : 0.004);
      object.add(m);
      track.meshes.push(m);
    }
    bones.forEach((b, i) => {
      const emphasised = genea.has(t.joints[i].name);
      const r = size * (emphasised ? 0.02 : 0.009);
      const m = new THREE.Mesh(new THREE.SphereBufferGeometry(r, 14, 10), material(emphasised ? GENEA_COLOR : color));
      b.add(m);
      track.spheres.push(m);
    });
    track.size = size;
    track.radius = size / 2;  // of the bounding sphere
    track.center = box.getCenter(new THREE.Vector3());
    return track;
  }

  const tmpQ = new THREE.Quaternion();
  const tmpA = new THREE.Vector3(), tmpB = new THREE.Vector3(), up = new THREE.Vector3(0, 1, 0);

  // BVH channels (libmotion/motion/bvh.h): position channels replace the offset's components;
  // rotation channels compose in the order listed, intrinsic: L = R_c1 R_c2 R_c3.
  function poseBody(track, t, f) {
    const values = t.frames[f];
    let missing = false;
    t.joints.forEach((j, i) => {
      const b = track.bones[i];
      b.position.fromArray(j.offset);
      b.quaternion.set(0, 0, 0, 1);
      let c = b.userData.first;
      for (const ch of j.channels) {
        const v = values[c++];
        if (v === null) { missing = true; continue; }
        if (ch.endsWith('position')) b.position.setComponent('XYZ'.indexOf(ch[0]), v);
        else b.quaternion.multiply(tmpQ.setFromAxisAngle(AXES[ch[0]], v * Math.PI / 180));
      }
    });
    track.object.updateMatrixWorld(true);
    track.segments.forEach((s, k) => {
      const m = track.meshes[k];
      if (!m) return;
      track.object.worldToLocal(s[0].getWorldPosition(tmpA));
      track.object.worldToLocal(s[1].getWorldPosition(tmpB));
      const len = tmpB.sub(tmpA).length();
      m.position.copy(tmpA);
      if (len > 0) m.quaternion.setFromUnitVectors(up, tmpB.divideScalar(len));
      m.scale.set(m.userData.radius, Math.max(len, 1e-9), m.userData.radius);
    });
    return missing;
  }

  // Rotation vector r = angle * axis (radians) to the head's rotation.
  function poseHead(track, t, f) {
    const r = t.frames[f];
    if (r.some((v) => v === null)) { track.head.quaternion.set(0, 0, 0, 1); return true; }
    const angle = Math.hypot(r[0], r[1], r[2]);
    if (angle < 1e-12) track.head.quaternion.set(0, 0, 0, 1);
    else track.head.quaternion.setFromAxisAngle(tmpA.set(r[0] / angle, r[1] / angle, r[2] / angle), angle);
    track.object.updateMatrixWorld(true);
    return false;
  }

  // -1 while a (live) track has no frames.
  function frameAt(t, track) {
    const f = Math.floor(t * fps + 1e-6);
    return Math.min(track.data.frames.length - 1, Math.max(0, f));
  }

  function motionDuration() { return Math.max(0, ...tracks.map((tr) => tr.data.frames.length)) / (fps || 1); }

  function duration() {
    if (hasAudio() && Number.isFinite(audio.duration) && audio.duration > 0) return audio.duration;
    return motionDuration();
  }

  // ---- Clock. ----
  function now() {
    if (pendingSeek !== null) return pendingSeek;
    if (hasAudio()) return audio.currentTime;
    return playing ? clockBase + (performance.now() - wallBase) / 1000 * speed : clockBase;
  }

  function seek(t) {
    t = Math.min(Math.max(0, Number(t) || 0), duration());
    if (hasAudio()) {
      if (audio.readyState >= 1) { audio.currentTime = t; pendingSeek = null; } else pendingSeek = t;
    } else {
      clockBase = t;
      wallBase = performance.now();
    }
    update();
  }

  function play() {
    if (now() >= duration() - 1e-3) seek(0);
    playing = true;
    if (hasAudio()) {
      audio.playbackRate = speed;
      const p = audio.play();
      if (p && p.catch) p.catch((e) => { playing = false; showError('The audio cannot play: ' + e.message); update(); });
    } else {
      clockBase = now();
      wallBase = performance.now();
    }
    update();
  }

  function pause() {
    if (hasAudio()) audio.pause();
    else clockBase = now();
    playing = false;
    update();
  }

  function setSpeed(s) {
    s = Number(s);
    if (!(s > 0)) return;
    if (!hasAudio()) { clockBase = now(); wallBase = performance.now(); }
    speed = s;
    audio.playbackRate = s;
    el('speed').value = String(s);
  }

  function setLoop(b) { loop = !!b; audio.loop = loop; el('loop').checked = loop; }

  function setLayout(l) {
    layout = l === 'overlay' ? 'overlay' : 'side';
    el('layout').value = layout;
    frameCamera();
    const overlay = layout === 'overlay' && tracks.length > 1;
    tracks.forEach((tr, i) => tr.object.traverse((o) => {
      if (o.material) { o.material.opacity = overlay && i > 0 ? 0.6 : 1; o.material.depthWrite = !(overlay && i > 0); }
    }));
    const labels = el('labels');
    labels.innerHTML = '';
    if (overlay) {
      const d = document.createElement('div');
      tracks.forEach((tr, i) => {
        const s = document.createElement('span');
        s.textContent = (i ? ' · ' : '') + tr.name;
        s.style.color = '#' + COLORS[i % COLORS.length].toString(16).padStart(6, '0');
        d.appendChild(s);
      });
      labels.appendChild(d);
    } else {
      tracks.forEach((tr, i) => {
        const d = document.createElement('div');
        d.textContent = tr.name;
        d.style.color = '#' + COLORS[i % COLORS.length].toString(16).padStart(6, '0');
        labels.appendChild(d);
      });
    }
    update();
  }

  // ---- Drawing. ----
  // The camera sees every track's bounding sphere (first frame, 15 % margin) in one view.
  function frameCamera() {
    const box = new THREE.Box3();
    for (const tr of tracks) {
      box.expandByPoint(tr.center.clone().addScalar(tr.radius));
      box.expandByPoint(tr.center.clone().addScalar(-tr.radius));
    }
    const center = box.getCenter(new THREE.Vector3());
    let radius = 0;
    for (const tr of tracks) radius = Math.max(radius, tr.center.distanceTo(center) + tr.radius);
    radius *= 1.15;
    const views = layout === 'overlay' ? 1 : tracks.length;
    const aspect = Math.max(0.2, (canvas.clientWidth / views) / Math.max(1, canvas.clientHeight));
    const half = camera.fov * Math.PI / 360;
    const fit = Math.min(half, Math.atan(Math.tan(half) * aspect));
    const distance = radius / Math.sin(fit);
    camera.near = distance / 100;
    camera.far = distance * 10;
    camera.position.copy(center).add(new THREE.Vector3(0.25, 0.1, 1).normalize().multiplyScalar(distance));
    controls.target.copy(center);
    controls.update();
  }

  function renderScene() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    if (w === 0 || h === 0) return;
    const size = renderer.getSize(new THREE.Vector2());
    if (size.x !== w || size.y !== h) renderer.setSize(w, h, false);
    if (layout === 'overlay' || tracks.length === 1) {
      tracks.forEach((tr) => { tr.object.visible = tr.data.frames.length > 0; });
      renderer.setScissorTest(false);
      renderer.setViewport(0, 0, w, h);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
      renderer.render(scene, camera);
      return;
    }
    // Views on whole pixels that tile the canvas (fractional ones leave uncleared seams).
    renderer.setScissorTest(false);
    renderer.clear();
    renderer.setScissorTest(true);
    camera.aspect = w / tracks.length / h;
    camera.updateProjectionMatrix();
    tracks.forEach((tr, i) => {
      tracks.forEach((other, k) => { other.object.visible = k === i && other.data.frames.length > 0; });
      const x0 = Math.round(i * w / tracks.length), x1 = Math.round((i + 1) * w / tracks.length);
      renderer.setViewport(x0, 0, x1 - x0, h);
      renderer.setScissor(x0, 0, x1 - x0, h);
      renderer.render(scene, camera);
    });
    renderer.setScissorTest(false);
  }

  function drawTimeline(t) {
    const c = el('timeline');
    const w = c.clientWidth, h = c.clientHeight;
    if (c.width !== w) c.width = w;
    if (c.height !== h) c.height = h;
    const g = c.getContext('2d');
    const d = duration() || 1;
    g.clearRect(0, 0, w, h);
    const rowH = 14;
    for (const [start, end, who] of speaking) {
      g.fillStyle = who === 0 ? '#3a7bd5' : '#e08a2c';
      g.fillRect(start / d * w, who === 0 ? 4 : 4 + rowH + 2, Math.max(1, (end - start) / d * w), rowH);
    }
    g.fillStyle = '#666';
    g.font = '10px sans-serif';
    const step = [0.5, 1, 2, 5, 10, 20, 30, 60, 120, 300].find((s) => d / s <= 12) || 600;
    for (let s = 0; s <= d + 1e-9; s += step) {
      const x = s / d * w;
      g.fillRect(x, h - 10, 1, 4);
      g.fillText(s.toFixed(step < 1 ? 1 : 0) + ' s', Math.min(x + 2, w - 30), h - 1);
    }
    g.fillStyle = '#d00';
    g.fillRect(Math.min(w - 2, t / d * w), 0, 2, h);
  }

  function update() {
    if (!started) return;
    let t = now();
    if (playing && !hasAudio() && t >= duration()) {
      if (loop) { clockBase = 0; wallBase = performance.now(); t = 0; } else { clockBase = duration(); playing = false; t = clockBase; }
    }
    const frames = tracks.map((tr) => {
      const f = frameAt(t, tr);
      if (f !== tr.frame && f >= 0) {
        tr.frame = f;
        tr.missing = tr.kind === 'head' ? poseHead(tr, tr.data, f) : poseBody(tr, tr.data, f);
      }
      return f;
    });
    renderScene();
    rendered = { time: t, frames: frames, drawnAt: performance.now() };
    const last = Math.max(...tracks.map((tr) => tr.data.frames.length)) - 1;
    const shown = Math.max(0, Math.min(Math.floor(t * fps + 1e-6), last));
    el('clock').textContent = t.toFixed(3) + ' s · frame ' + shown + ' / ' + last +
                              (tracks.some((tr) => tr.missing) ? ' · no data in this frame' : '');
    el('play').textContent = playing ? 'Pause' : 'Play';
    const s = el('seek');
    s.max = String(duration());
    if (document.activeElement !== s) s.value = String(t);
    drawTimeline(t);
  }

  function tick() {
    update();
    requestAnimationFrame(tick);
  }

  function hashTime() {
    // Media-fragment time: #t=12.5, #t=12.5s or #t=npt:12.5 (start of a range "t=a,b").
    const m = /(?:^#|&)t=(?:npt:)?([0-9]*\.?[0-9]+)s?(?:,|&|$)/.exec(location.hash);
    return m ? Number(m[1]) : null;
  }

  function openAtHash() {
    const t = hashTime();
    if (t === null) return;
    pause();
    seek(t);
  }

  function trackIndex(track) {
    const i = typeof track === 'number' ? track : tracks.findIndex((tr) => tr.name === track);
    if (!(i >= 0 && i < tracks.length)) throw new Error('no track ' + JSON.stringify(track));
    return i;
  }

  // ---- The API. ----
  function load(d) {
    checkData(d);
    if (!renderer) {
      try {
        renderer = new THREE.WebGLRenderer({ canvas: canvas, antialias: true, preserveDrawingBuffer: true });
      } catch (e) {
        throw new Error('WebGL is not available in this browser (' + e.message + ')');
      }
      renderer.setPixelRatio(window.devicePixelRatio || 1);
      renderer.setClearColor(0xffffff, 1);
      camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
      controls = new THREE.OrbitControls(camera, canvas);
      controls.addEventListener('change', () => { if (!playing) update(); });
    }
    scene = new THREE.Scene();
    scene.add(new THREE.HemisphereLight(0xffffff, 0x888880, 0.75));
    const sun = new THREE.DirectionalLight(0xffffff, 0.55);
    sun.position.set(1, 2, 3);
    scene.add(sun);
    fps = d.fps;
    genea = new Set(d.genea_joints || []);
    speaking = d.speaking || [];
    if (d.title) { el('title').textContent = d.title; document.title = d.title; }
    tracks = d.tracks.map((t, i) => {
      const color = COLORS[i % COLORS.length];
      const tr = t.kind === 'head' ? buildHead(t, color) : buildBody(t, color);
      tr.name = typeof t.name === 'string' ? t.name : 'track ' + i;
      tr.kind = t.kind;
      tr.data = t;
      tr.frame = -1;
      scene.add(tr.object);
      return tr;
    });
    started = true;
    setLayout(d.layout || layout);
  }

  function setFrames(track, frames) {
    const tr = tracks[trackIndex(track)];
    checkFrames(frames, trackWidth(tr.data, 'track "' + tr.name + '"'), 'track "' + tr.name + '"', 0);
    tr.data.frames = frames.slice();
    tr.frame = -1;
    update();
  }

  function pushFrames(track, frames) {
    const tr = tracks[trackIndex(track)];
    checkFrames(frames, trackWidth(tr.data, 'track "' + tr.name + '"'), 'track "' + tr.name + '"', tr.data.frames.length);
    for (const f of frames) tr.data.frames.push(f);
    tr.frame = -1;
    update();
  }

  function state() {
    return {
      time: now(), playing: playing, speed: speed, loop: loop, layout: layout, fps: fps, duration: duration(),
      audio: hasAudio(), renderedTime: rendered.time, renderedFrames: rendered.frames, drawnAt: rendered.drawnAt,
      tracks: tracks.map((tr) => ({ name: tr.name, kind: tr.kind, frames: tr.data.frames.length, frame: tr.frame })),
    };
  }

  // What the scene shows for a track: body joints' world positions and local rotations
  // (quaternions [x, y, z, w]) in file order, the head's rotation as a quaternion.
  function pose(track) {
    const tr = tracks[trackIndex(track)];
    tr.object.updateMatrixWorld(true);
    if (tr.kind === 'head') {
      const q = tr.head.getWorldQuaternion(new THREE.Quaternion());
      return { frame: tr.frame, quaternion: [q.x, q.y, q.z, q.w] };
    }
    const p = new THREE.Vector3();
    return {
      frame: tr.frame, size: tr.size,
      joints: tr.bones.map((b) => b.name),
      positions: tr.bones.map((b) => b.getWorldPosition(p).toArray()),
      rotations: tr.bones.map((b) => b.quaternion.toArray()),  // local, [x, y, z, w]
    };
  }

  // Parses the embedded data, builds the page and wires the controls; any failure is shown on the
  // page instead of a blank canvas.
  function start(text) {
    let d;
    try {
      d = JSON.parse(text);
    } catch (e) {
      showError('Cannot read the motion data: ' + e.message);
      return;
    }
    try {
      load(d);
    } catch (e) {
      showError('Cannot show the motion data: ' + e.message);
      return;
    }
    el('play').addEventListener('click', () => (playing ? pause() : play()));
    el('seek').addEventListener('input', (e) => seek(e.target.value));
    el('speed').addEventListener('change', (e) => setSpeed(e.target.value));
    el('loop').addEventListener('change', (e) => setLoop(e.target.checked));
    el('layout').addEventListener('change', (e) => setLayout(e.target.value));
    el('timeline').addEventListener('click', (e) => {
      const r = e.target.getBoundingClientRect();
      seek((e.clientX - r.left) / r.width * duration());
    });
    document.addEventListener('keydown', (e) => {
      // Not when a control has the focus: a focused button already toggles on space.
      if (e.code === 'Space' && !['INPUT', 'SELECT', 'BUTTON'].includes(e.target.tagName)) {
        e.preventDefault();
        playing ? pause() : play();
      }
    });
    audio.addEventListener('loadedmetadata', () => { if (pendingSeek !== null) seek(pendingSeek); else update(); });
    audio.addEventListener('ended', () => { playing = false; update(); });
    audio.addEventListener('error', () => showError('The embedded audio cannot be decoded'));
    window.addEventListener('hashchange', openAtHash);
    window.addEventListener('resize', update);
    openAtHash();
    requestAnimationFrame(tick);
  }

  window.addEventListener('error', (e) => showError('Viewer error: ' + e.message));

  window.motionViewer = {
    start: start, load: load, setFrames: setFrames, pushFrames: pushFrames, seek: seek, play: play, pause: pause,
    setSpeed: setSpeed, setLoop: setLoop, setLayout: setLayout, state: state, pose: pose,
  };
})();
