// avatar.js - a live avatar driven by mdcd through the JavaScript client library
// (clients/js, served here as ./mdc/): a skinned character built in the page from its own rig,
// clip A plays, the transition to clip B is asked for as rotations on that rig
// (PROTOCOL.md "Rigs and rotations", minor 3) and plays on the skinned mesh, then clip B.
//
// The rig: 23 joints with common (Mixamo-style) names, metres, +Y up, facing +Z, rest pose a
// T-pose, so the server's mapper finds legs, arms and head by name. The mesh: one capsule per
// bone, its vertices skinned to the bone, blended into the child bone over the last quarter of
// the capsule (and the parent over the first), so joints bend without gaps.
//
// Clips are made in the page in rotation space (walk, run, idle, wave: sinusoidal joint
// angles) at the model rate. The output's first frames are clip A's own last frames and its
// last frames clip B's first frames (the server copies the rows at the model rate), so the
// playback A -> transition -> B has no pop: the page measures it (seam jump: the largest bone
// rotation change between two shown frames at each junction, against clip A's own per-frame
// changes) and shows it.
//
// window.mdcAvatar exposes the state for tests (tests/e2e/avatar.test.mjs).

import * as THREE from './vendor/three/three.module.js';
import { MdcClient, MdcError } from './mdc/index.js';
import { rigFromSkeleton, RigDriver } from './mdc/three.js';

const $ = (id) => document.getElementById(id);

// ---------------------------------------------------------------- the rig

// name, parent, offset (metres, parent frame, T-pose), capsule radius (0: no capsule)
const RIG = [
  ['Hips', null, [0, 0.95, 0], 0.11],
  ['Spine', 'Hips', [0, 0.1, 0], 0.12], ['Spine1', 'Spine', [0, 0.12, 0], 0.13],
  ['Spine2', 'Spine1', [0, 0.12, 0], 0.12], ['Neck', 'Spine2', [0, 0.14, 0], 0.05],
  ['Head', 'Neck', [0, 0.08, 0], 0.1], ['HeadTop_End', 'Head', [0, 0.2, 0], 0],
  ['LeftShoulder', 'Spine2', [0.04, 0.1, 0], 0.05], ['LeftArm', 'LeftShoulder', [0.13, 0, 0], 0.05],
  ['LeftForeArm', 'LeftArm', [0.27, 0, 0], 0.04], ['LeftHand', 'LeftForeArm', [0.25, 0, 0], 0.035],
  ['RightShoulder', 'Spine2', [-0.04, 0.1, 0], 0.05], ['RightArm', 'RightShoulder', [-0.13, 0, 0], 0.05],
  ['RightForeArm', 'RightArm', [-0.27, 0, 0], 0.04], ['RightHand', 'RightForeArm', [-0.25, 0, 0], 0.035],
  ['LeftUpLeg', 'Hips', [0.09, -0.05, 0], 0.075], ['LeftLeg', 'LeftUpLeg', [0, -0.42, 0], 0.06],
  ['LeftFoot', 'LeftLeg', [0, -0.42, 0], 0.045], ['LeftToeBase', 'LeftFoot', [0, -0.06, 0.13], 0.035],
  ['RightUpLeg', 'Hips', [-0.09, -0.05, 0], 0.075], ['RightLeg', 'RightUpLeg', [0, -0.42, 0], 0.06],
  ['RightFoot', 'RightLeg', [0, -0.42, 0], 0.045], ['RightToeBase', 'RightFoot', [0, -0.06, 0.13], 0.035],
];
const IDX = Object.fromEntries(RIG.map((r, i) => [r[0], i]));
const HAND_SIZE = 0.08; // capsules for leaf bones (hands, toes) extend this far

function buildSkeleton() {
  const bones = RIG.map(([name, , off]) => { const b = new THREE.Bone(); b.name = name; b.position.set(...off); return b; });
  RIG.forEach(([, parent], i) => { if (parent) bones[IDX[parent]].add(bones[i]); });
  return new THREE.Skeleton(bones);
}

// One capsule per bone from the bone to its (first) child, skinned to the bone and blended
// into the neighbours near the ends, merged into one SkinnedMesh.
function buildMesh(skeleton) {
  const bones = skeleton.bones;
  bones[0].updateMatrixWorld(true);
  const pos = [], nrm = [], idx = [], si = [], sw = [];
  const child = (i) => RIG.findIndex((r) => r[1] === RIG[i][0]);
  const a = new THREE.Vector3(), b = new THREE.Vector3(), d = new THREE.Vector3(), up = new THREE.Vector3(0, 1, 0);
  const q = new THREE.Quaternion(), v = new THREE.Vector3(), n = new THREE.Vector3();
  RIG.forEach(([name, parent, , radius], i) => {
    if (!radius) return;
    const c = child(i);
    bones[i].getWorldPosition(a);
    if (c >= 0) bones[c].getWorldPosition(b);
    else b.copy(a).add(new THREE.Vector3(...RIG[i][2]).normalize().multiplyScalar(HAND_SIZE)); // leaf: along its own offset
    if (name === 'Hips') { b.copy(a).add(new THREE.Vector3(0, 0.08, 0)); a.y -= 0.06; }
    d.subVectors(b, a);
    const len = Math.max(d.length(), 1e-3);
    const g = new THREE.CapsuleGeometry(radius, Math.max(len - radius * 0.6, 0.01), 6, 14, 4);
    q.setFromUnitVectors(up, d.clone().divideScalar(len));
    const P = g.attributes.position, N = g.attributes.normal, base = pos.length / 3;
    const pi = parent ? IDX[parent] : i;
    for (let k = 0; k < P.count; k++) {
      v.fromBufferAttribute(P, k); n.fromBufferAttribute(N, k);
      const s = (v.y + len / 2) / len; // 0 at the bone's joint, 1 at the child's
      v.y += len / 2;
      v.applyQuaternion(q).add(a);
      n.applyQuaternion(q);
      pos.push(v.x, v.y, v.z); nrm.push(n.x, n.y, n.z);
      // weights: the bone, the child over the last quarter, the parent over the first
      const wc = c >= 0 ? THREE.MathUtils.smoothstep(s, 0.75, 1.05) * 0.5 : 0;
      const wp = parent ? (1 - THREE.MathUtils.smoothstep(s, -0.05, 0.25)) * 0.5 : 0;
      si.push(i, c >= 0 ? c : i, pi, 0);
      sw.push(1 - wc - wp, wc, wp, 0);
    }
    for (let k = 0; k < g.index.count; k++) idx.push(base + g.index.getX(k));
    g.dispose();
  });
  const geo = new THREE.BufferGeometry();
  geo.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
  geo.setAttribute('normal', new THREE.Float32BufferAttribute(nrm, 3));
  geo.setAttribute('skinIndex', new THREE.Uint16BufferAttribute(si, 4));
  geo.setAttribute('skinWeight', new THREE.Float32BufferAttribute(sw, 4));
  geo.setIndex(idx);
  const mesh = new THREE.SkinnedMesh(geo, new THREE.MeshStandardMaterial({ color: '#e4a672', roughness: 0.55, metalness: 0.05 }));
  mesh.add(bones[0]);
  mesh.bind(skeleton);
  mesh.frustumCulled = false; // the bounds are the bind pose's; the character walks away from them
  return mesh;
}

// ---------------------------------------------------------------- motions in rotation space

const qa = new THREE.Quaternion(), qb = new THREE.Quaternion();
const AX = { x: new THREE.Vector3(1, 0, 0), y: new THREE.Vector3(0, 1, 0), z: new THREE.Vector3(0, 0, 1) };
// q = rot(axis1, a1) * rot(axis2, a2) * ...
function rot(out, ...pairs) {
  out.identity();
  for (let k = 0; k < pairs.length; k += 2) out.multiply(qa.setFromAxisAngle(AX[pairs[k]], pairs[k + 1]));
  return out;
}

const MOTIONS = {
  walk: { speed: 1.3, f: 0.9, leg: 0.42, knee: 0.55, arm: 0.35, lean: 0.04, bob: 0.02 },
  run: { speed: 3.0, f: 1.4, leg: 0.7, knee: 1.1, arm: 0.7, lean: 0.18, bob: 0.04, elbow: 1.2 },
  idle: { speed: 0, f: 0.25, leg: 0.02, knee: 0.04, arm: 0.04, lean: 0.0, bob: 0.005 },
  wave: { speed: 0, f: 0.25, leg: 0.02, knee: 0.04, arm: 0.03, lean: 0.0, bob: 0.005, wave: true },
};

// Frame at time t of a motion into out (stride floats: root xyz, then w, x, y, z per joint).
function poseAt(kind, t, z0, out, o) {
  const m = MOTIONS[kind], ph = 2 * Math.PI * m.f * t, s = Math.sin(ph), c = Math.cos(ph);
  const R = new Array(RIG.length).fill(null).map(() => new THREE.Quaternion());
  out[o] = 0; out[o + 1] = 0.95 + m.bob * Math.cos(2 * ph) - (kind === 'run' ? 0.05 : 0); out[o + 2] = z0 + m.speed * t;
  rot(R[IDX.Spine], 'x', m.lean, 'y', 0.08 * s * (m.speed ? 1 : 0.3));
  rot(R[IDX.Spine1], 'x', m.lean * 0.5);
  rot(R[IDX.Neck], 'x', -m.lean);
  rot(R[IDX.Head], 'y', kind === 'idle' || kind === 'wave' ? 0.25 * Math.sin(0.7 * ph) : 0);
  // legs: a positive angle about +X moves the foot backwards
  const kneeL = m.knee * Math.max(0, Math.sin(ph + 1.2)) + 0.08, kneeR = m.knee * Math.max(0, Math.sin(ph + 1.2 + Math.PI)) + 0.08;
  rot(R[IDX.LeftUpLeg], 'x', -m.leg * s);
  rot(R[IDX.RightUpLeg], 'x', m.leg * s);
  rot(R[IDX.LeftLeg], 'x', kneeL);
  rot(R[IDX.RightLeg], 'x', kneeR);
  rot(R[IDX.LeftFoot], 'x', -0.5 * kneeL * 0.5);
  rot(R[IDX.RightFoot], 'x', -0.5 * kneeR * 0.5);
  // arms down from the T-pose (about Z), swinging against the legs (about X)
  const el = m.elbow ?? 0.3;
  rot(R[IDX.LeftArm], 'x', m.arm * s, 'z', -1.3);
  rot(R[IDX.LeftForeArm], 'y', -el);
  if (m.wave) {
    rot(R[IDX.RightArm], 'z', -0.35 + 0.05 * c, 'x', -0.2);
    rot(R[IDX.RightForeArm], 'z', -1.2 + 0.45 * Math.sin(2 * Math.PI * 1.6 * t));
  } else {
    rot(R[IDX.RightArm], 'x', -m.arm * s, 'z', 1.3);
    rot(R[IDX.RightForeArm], 'y', el);
  }
  for (let j = 0; j < RIG.length; j++) {
    const q = R[j], p = o + 3 + 4 * j;
    out[p] = q.w; out[p + 1] = q.x; out[p + 2] = q.y; out[p + 3] = q.z;
  }
}

function makeClip(kind, n, rate, z0, stride) {
  const data = new Float32Array(n * stride);
  for (let f = 0; f < n; f++) poseAt(kind, f / rate, z0, data, f * stride);
  return { kind, n, rate, data };
}

// A clip's frames [first, first + count) as the wire's rotation clip.
function wireClip(clip, first, count, stride) {
  const rotations = [], root = [];
  for (let f = first; f < first + count; f++) {
    const o = f * stride, r = [];
    for (let j = 0; j < RIG.length; j++) {
      const p = o + 3 + 4 * j;
      const q = [clip.data[p], clip.data[p + 1], clip.data[p + 2], clip.data[p + 3]];
      const len = Math.hypot(...q);
      r.push(q.map((x) => +(x / len).toFixed(6)));
    }
    rotations.push(r);
    root.push([+clip.data[o].toFixed(5), +clip.data[o + 1].toFixed(5), +clip.data[o + 2].toFixed(5)]);
  }
  return { rotations, root, rate: clip.rate };
}

// Largest rotation angle (radians) of any joint between frame f of a and frame g of b.
function jump(a, f, b, g, stride) {
  let worst = 0;
  for (let j = 0; j < RIG.length; j++) {
    const p = f * stride + 3 + 4 * j, q = g * stride + 3 + 4 * j;
    const dot = Math.abs(a[p] * b[q] + a[p + 1] * b[q + 1] + a[p + 2] * b[q + 2] + a[p + 3] * b[q + 3]);
    worst = Math.max(worst, 2 * Math.acos(Math.min(1, dot)));
  }
  return worst;
}

// ---------------------------------------------------------------- the page

const S = {
  state: 'connecting', hello: null, rig: null, client: null, drv: null, stride: 0,
  clipA: null, clipB: null, out: null, contacts: null, playlist: null, t: 0, playing: false,
  phase: 'idle', shown: -1, seams: null, lastError: null, draws: 0, timing: null, requests: 0,
};
const rest = [];
window.mdcAvatar = {
  get state() { return S.state; }, get phase() { return S.phase; }, get rig() { return S.rig; },
  get lastError() { return S.lastError; }, get draws() { return S.draws; }, get seams() { return S.seams; },
  get timing() { return S.timing; }, get hello() { return S.hello; }, get frames() { return S.out ? S.out.n : 0; },
  get layout() { return S.out ? S.out.layout : null; },
  // the largest angle (radians) between any bone's current rotation and its rest rotation
  boneChange() { return S.skeleton ? Math.max(...S.skeleton.bones.map((b, i) => b.quaternion.angleTo(rest[i]))) : 0; },
  pose() { return S.skeleton ? S.skeleton.bones.map((b) => b.quaternion.toArray()) : []; },
  bonesChanged(tol = 0.01) { return S.skeleton ? S.skeleton.bones.filter((b, i) => b.quaternion.angleTo(rest[i]) > tol).length : 0; },
  play: () => start(),
};

function setState(s) { S.state = s; document.body.dataset.state = s; }
function status(text) { $('status').textContent = text; }
function showError(e) {
  const code = e.code || 'error';
  const labels = { 'complete.gap': 'gap (frames)', 'complete.steps': 'sampler steps' };
  let msg = String(e.message || e);
  if (e.path && labels[e.path]) msg = msg.replace(`${e.path}:`, `${labels[e.path]}:`);
  S.lastError = { code, message: msg };
  $('error').hidden = false;
  $('error').textContent = `${msg} (${code})`;
  setState('error');
}
function clearError() { $('error').hidden = true; S.lastError = null; }

let renderer, scene, camera, mesh, feet;
const camTarget = new THREE.Vector3(0, 1, 0);

function setupScene() {
  const canvas = $('view');
  renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
  scene = new THREE.Scene();
  scene.background = new THREE.Color('#111827');
  camera = new THREE.PerspectiveCamera(40, 1, 0.05, 200);
  scene.add(new THREE.HemisphereLight('#ffffff', '#334155', 2.0));
  const sun = new THREE.DirectionalLight('#ffffff', 2.0);
  sun.position.set(2, 5, 3);
  scene.add(sun);
  const floor = new THREE.Mesh(new THREE.PlaneGeometry(200, 200), new THREE.MeshStandardMaterial({ color: '#1e293b', roughness: 1 }));
  floor.rotation.x = -Math.PI / 2;
  scene.add(floor, new THREE.GridHelper(200, 200, '#475569', '#334155'));
  S.skeleton = buildSkeleton();
  S.skeleton.bones.forEach((b) => rest.push(b.quaternion.clone()));
  mesh = buildMesh(S.skeleton);
  scene.add(mesh);
  // foot-contact markers: a disc under each foot, lit while the server says it is planted
  feet = ['LeftFoot', 'RightFoot'].map(() => {
    const m = new THREE.Mesh(new THREE.CircleGeometry(0.09, 24), new THREE.MeshBasicMaterial({ color: '#22c55e', transparent: true, opacity: 0.8 }));
    m.rotation.x = -Math.PI / 2;
    m.visible = false;
    scene.add(m);
    return m;
  });
  resize();
  window.addEventListener('resize', resize);
}

function resize() {
  const c = $('view'), w = c.clientWidth || 800, h = c.clientHeight || 500;
  renderer.setSize(w, h, false);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}

// The playlist: clip A up to where the output starts, the output (A's tail, the transition,
// B's head), then the rest of B. Each entry: [data, first frame, last frame + 1, phase name].
function buildPlaylist() {
  const [la, lg, lb] = S.out.layout;
  const a0 = S.clipA.n - la, b0 = lb;
  return [
    [S.clipA.data, 0, a0, 'clip A'],
    [S.out.data, 0, la, 'clip A (output)'],
    [S.out.data, la, la + lg, 'transition'],
    [S.out.data, la + lg, la + lg + lb, 'clip B (output)'],
    [S.clipB.data, b0, S.clipB.n, 'clip B'],
  ];
}

function seamFigures() {
  const st = S.stride, A = S.clipA.data, B = S.clipB.data, O = S.out.data;
  const [la, lg, lb] = S.out.layout;
  const a0 = S.clipA.n - la, per = [];
  for (let f = 1; f < S.clipA.n; f++) per.push(jump(A, f - 1, A, f, st));
  for (let f = 1; f < S.clipB.n; f++) per.push(jump(B, f - 1, B, f, st));
  per.sort((x, y) => x - y);
  const p95 = per[Math.floor(0.95 * (per.length - 1))];
  const deg = (r) => (r * 180) / Math.PI;
  const s = {
    clipToOutput: deg(jump(A, a0 - 1, O, 0, st)),  // last frame of A shown before the output, the output's first
    entry: deg(jump(O, la - 1, O, la, st)),        // A's tail -> first generated frame
    exit: deg(jump(O, la + lg - 1, O, la + lg, st)),
    outputToClip: deg(jump(O, la + lg + lb - 1, B, lb, st)),
    clipP95: deg(p95), // of both clips' own frame-to-frame changes
  };
  s.handover = Math.max(s.clipToOutput, s.outputToClip); // where the page switches arrays
  s.worst = Math.max(s.handover, s.entry, s.exit);
  return s;
}

async function connect() {
  const params = new URLSearchParams(location.search);
  const url = params.get('ws') || `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/`;
  const token = params.get('token') || undefined;
  setState('connecting');
  try {
    S.client = new MdcClient(url, { retries: 2, token, client: 'mdc-avatar/0.1' });
    S.client.on('close', () => { $('conn').textContent = 'disconnected'; $('conn').className = 'badge bad'; });
    S.hello = await S.client.connect();
    $('conn').textContent = 'connected';
    $('conn').className = 'badge ok';
    const h = S.hello;
    $('server-info').textContent = `${h.server} · model ${h.model.name} · ${h.rate} Hz · protocol minor ${h.minor}`;
    if ((h.minor ?? 0) < 3) throw new MdcError('unsupported', `this server speaks mdc.v1 minor ${h.minor ?? 0}; the avatar sends rotations on its own rig, which needs minor 3 (a newer mdcd)`);
    S.rig = await S.client.declareRig(S.rigDecl);
    S.drv = new RigDriver(S.skeleton, S.rig);
    S.stride = S.drv.stride;
    $('rig-info').textContent = `rig: ${S.rig.joints.length} joints, ${S.rig.family}, ${S.rig.unmapped.length} unmapped (move by interpolation)`;
    const maxGap = Math.max(1, h.model.window - h.model.his - h.model.fut);
    $('gap').max = h.limits.max_gap;
    $('gap').value = Math.min(+$('gap').value, maxGap);
    makeClips();
    setState('ready');
    status('ready: clip A plays; press "Play transition"');
    $('go').disabled = false;
  } catch (e) {
    $('conn').textContent = S.hello ? 'connected' : 'no server';
    $('conn').className = S.hello ? 'badge ok' : 'badge bad';
    showError(e);
    status(`failed: ${e.message}`);
  }
}

function makeClips() {
  const h = S.hello || { rate: 50, model: { his: 25, fut: 25 } }; // before the hello: a preview at 50 Hz
  const rate = h.rate, gap = Math.max(1, Math.round(+$('gap').value || 1));
  const na = Math.max(h.model.his + 2, Math.round(2.5 * rate)), nb = Math.max(h.model.fut + 2, Math.round(3 * rate));
  S.clipA = makeClip($('clip-a').value, na, rate, 0, S.stride);
  // B starts where A's last speed carries the character over the gap
  const lastA = (na - 1) * S.stride + 2, vA = (S.clipA.data[lastA] - S.clipA.data[lastA - S.stride]) * rate;
  const z0 = S.clipA.data[lastA] + (vA * (gap + 1)) / rate;
  S.clipB = makeClip($('clip-b').value, nb, rate, z0, S.stride);
  S.out = null;
  S.playlist = [[S.clipA.data, 0, S.clipA.n, 'clip A (preview)']];
  S.t = 0;
  S.playing = true;
  S.loop = true;
}

async function start() {
  if (!S.rig) return;
  clearError();
  makeClips();
  S.loop = false;
  S.seams = null;
  const h = S.hello, gap = Math.max(1, Math.round(+$('gap').value || 1)), steps = Math.max(1, Math.round(+$('steps').value || 20));
  const his = h.model.his, fut = h.model.fut;
  setState('generating');
  $('go').disabled = true;
  status('clip A plays; the transition is being generated…');
  const req = {
    clip_a: wireClip(S.clipA, S.clipA.n - his - 2, his + 2, S.stride),
    clip_b: wireClip(S.clipB, 0, fut + 2, S.stride),
    gap, steps, seed: +$('seed').value || undefined, encoding: 'binary', contacts: true,
  };
  S.requests++;
  const s = S.client.complete(req);
  s.on('progress', (p) => status(`clip A plays; transition step ${p.step}/${p.total}`));
  try {
    const r = await s.collect();
    S.timing = { ...s.timing };
    if (!r.rotations[0]) throw new MdcError('bad_reply', 'the server sent no rotation frames');
    S.out = { data: r.rotations[0], n: r.frames, layout: r.layout, contacts: r.contacts[0] || null };
    S.seams = seamFigures();
    S.playlist = buildPlaylist();
    setState('playing');
    status(`transition ready: ${r.frames} frames (${r.layout.join(' + ')}), first rotation frame after ${s.timing.firstRotationMs.toFixed(0)} ms; ` +
      `hand-over jumps ${S.seams.handover.toFixed(1)}°, generated seams ${S.seams.entry.toFixed(1)}° / ${S.seams.exit.toFixed(1)}° (the clips' own frame-to-frame 95th percentile ${S.seams.clipP95.toFixed(1)}°)`);
  } catch (e) {
    // the stale character pose stays clip A's; the error names the field as labelled here
    S.playlist = [[S.clipA.data, 0, S.clipA.n, 'clip A (preview)']];
    S.loop = true;
    showError(e);
    status(`failed: ${S.lastError.message}`);
  }
  $('go').disabled = false;
}

// Which entry of the playlist and which frame in it at time t (seconds at the model rate).
function locate(t) {
  const rate = S.clipA.rate;
  let f = t * rate;
  for (let i = 0; i < S.playlist.length; i++) {
    const [data, a, b, name] = S.playlist[i];
    if (f < b - a) return { data, f: a + Math.floor(f), frac: f - Math.floor(f), last: b - 1, name, i };
    f -= b - a;
  }
  return null;
}

let lastTs = 0;
function frame(ts) {
  const dt = lastTs ? Math.min(0.1, (ts - lastTs) / 1000) : 0;
  lastTs = ts;
  if (S.playlist && S.drv) {
    if (S.playing) S.t += dt;
    let at = locate(S.t);
    if (!at) {
      if (S.loop || S.state === 'playing') { S.t = 0; at = locate(0); if (S.state === 'playing') setState('played'); S.loop = true; }
      if (!S.out) S.playlist = [[S.clipA.data, 0, S.clipA.n, 'clip A (preview)']];
      at = at || locate(0);
    }
    if (S.state === 'generating' && at.i === 0 && at.f >= at.last - 1) {
      // the transition is not back yet: hold clip A's last frame before the output starts
      at.f = at.last; at.frac = 0;
      S.t = (at.last) / S.clipA.rate;
    }
    const blend = at.f < at.last ? at.frac : 0;
    S.drv.apply(at.data, S.stride, at.f, blend);
    S.phase = at.name;
    const hips = S.skeleton.bones[0];
    hips.updateMatrixWorld(true);
    // foot contacts while the output plays
    const inOut = at.data === (S.out && S.out.data);
    feet.forEach((m, k) => {
      const on = inOut && S.out.contacts ? (S.out.contacts[at.f] >> k) & 1 : 0;
      const foot = S.skeleton.bones[IDX[k ? 'RightFoot' : 'LeftFoot']];
      const p = foot.getWorldPosition(new THREE.Vector3());
      m.position.set(p.x, 0.003, p.z);
      m.visible = !!on;
    });
    $('phase').textContent = `${at.name} · frame ${at.f + 1}`;
    // follow the hips with a 0.12 s time constant, whatever the frame rate
    camTarget.lerp(new THREE.Vector3(hips.position.x, 0.95, hips.position.z), S.draws ? 1 - Math.exp(-dt / 0.12) : 1);
    S.draws++;
  }
  const az = 0.75, el = 0.18, dist = 4.2;
  camera.position.set(camTarget.x + dist * Math.cos(el) * Math.sin(az), camTarget.y + dist * Math.sin(el), camTarget.z + dist * Math.cos(el) * Math.cos(az));
  camera.lookAt(camTarget);
  renderer.render(scene, camera);
  requestAnimationFrame(frame);
}

async function main() {
  setupScene();
  // clip A previews on the page's own rig before (and without) a server
  S.rigDecl = rigFromSkeleton(S.skeleton, { units: 'm', rootJoint: 'Hips' });
  S.drv = new RigDriver(S.skeleton, S.rigDecl);
  S.stride = S.drv.stride;
  makeClips();
  $('go').addEventListener('click', start);
  $('sidebar-toggle').addEventListener('click', () => {
    const open = document.body.classList.toggle('sidebar-open');
    $('sidebar-toggle').setAttribute('aria-expanded', String(open));
    resize();
  });
  ['clip-a', 'clip-b', 'gap'].forEach((id) => $(id).addEventListener('change', () => { if (S.drv && S.state !== 'generating') { makeClips(); if (S.rig) setState('ready'); } }));
  requestAnimationFrame(frame);
  await connect();
}

main();
