// motion.js - motion clips in the browser: BVH uploads mapped by core (mdcd's POST /v1/bvh,
// server/bvhmap.c: the built-in tables and the automatic mapping every mdc command uses, so
// the page recognises exactly the rigs core does and has no mapper of its own), mdc motion
// JSON, and the exports (17-joint BVH, CSV, IMU CSV) in the formats `mdc convert` / `mdc imu`
// write.
//
// A clip is {rate, n, frames: Float32Array(n * 51), name}: 17 Human3.6M joints x [x, y, z]
// in metres, +Y up, frame-major (same layout as core's mdc_motion_t and the wire).
//
// The BVH parser here reads a hierarchy and its channels (parseBVH) for the rig export
// (bvhRig, rigFramesToBVH); Euler channels are in the file's order (R = R1 R2 R3 for
// "Zrotation Xrotation Yrotation", intrinsic, degrees).

export const JOINTS = ['pelvis', 'r_hip', 'r_knee', 'r_ankle', 'l_hip', 'l_knee', 'l_ankle',
  'spine', 'thorax', 'neck', 'head', 'l_shoulder', 'l_elbow', 'l_wrist', 'r_shoulder',
  'r_elbow', 'r_wrist'];
export const PARENTS = [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 9, 8, 11, 12, 8, 14, 15];

function rotAxis(axis, deg) {
  const a = (deg * Math.PI) / 180, c = Math.cos(a), s = Math.sin(a);
  if (axis === 'X') return [1, 0, 0, 0, c, -s, 0, s, c];
  if (axis === 'Y') return [c, 0, s, 0, 1, 0, -s, 0, c];
  return [c, -s, 0, s, c, 0, 0, 0, 1];
}
function mul(a, b) {
  const o = new Array(9);
  for (let i = 0; i < 3; i++)
    for (let j = 0; j < 3; j++)
      o[i * 3 + j] = a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  return o;
}
const I3 = [1, 0, 0, 0, 1, 0, 0, 0, 1];

// Parses BVH text into {joints: [{name, parent, offset, channels, first}], n, frameTime, data}.
export function parseBVH(text) {
  const tok = text.split(/\s+/).filter((t) => t.length);
  let p = 0;
  const next = () => { if (p >= tok.length) throw new Error('BVH: unexpected end of file'); return tok[p++]; };
  const expect = (w) => { const t = next(); if (t !== w) throw new Error(`BVH: expected '${w}', got '${t}'`); };
  expect('HIERARCHY');
  const joints = [];
  let nch = 0;
  function joint(parent, isEnd) {
    const name = isEnd ? `${joints[parent].name}_end` : next();
    expect('{');
    const j = { name, parent, offset: [0, 0, 0], channels: [], first: nch, end: isEnd };
    const idx = joints.length;
    joints.push(j);
    for (;;) {
      const t = next();
      if (t === 'OFFSET') j.offset = [+next(), +next(), +next()];
      else if (t === 'CHANNELS') {
        const k = +next();
        for (let i = 0; i < k; i++) j.channels.push(next());
        nch += k;
      } else if (t === 'JOINT') joint(idx, false);
      else if (t === 'End') { expect('Site'); joint(idx, true); }
      else if (t === '}') break;
      else throw new Error(`BVH: unexpected '${t}' in joint ${name}`);
    }
  }
  const root = next();
  if (root !== 'ROOT') throw new Error(`BVH: expected 'ROOT', got '${root}'`);
  joint(-1, false);
  expect('MOTION');
  expect('Frames:');
  const n = parseInt(next(), 10);
  expect('Frame'); expect('Time:');
  const frameTime = +next();
  if (!(n > 0) || !(frameTime > 0)) throw new Error('BVH: bad Frames or Frame Time');
  const data = new Float64Array(n * nch);
  for (let i = 0; i < n * nch; i++) {
    const v = +next();
    if (!Number.isFinite(v)) throw new Error(`BVH: frame ${Math.floor(i / nch)}: not a number`);
    data[i] = v;
  }
  return { joints, n, nch, frameTime, data };
}

// mdc motion JSON: {"rate": R, "joints": [...], "frames": [[[x,y,z] x 17] x N]}.
export function jsonToClip(text, name) {
  const d = JSON.parse(text);
  if (!(d.rate > 0) || !Array.isArray(d.frames) || !d.frames.length)
    throw new Error(`${name}: expected {"rate": R, "frames": [...]}`);
  const n = d.frames.length, frames = new Float32Array(n * 51);
  d.frames.forEach((fr, f) => {
    if (!Array.isArray(fr) || fr.length !== 17) throw new Error(`${name}: frame ${f}: expected 17 joints`);
    fr.forEach((p, j) => { for (let a = 0; a < 3; a++) frames[f * 51 + j * 3 + a] = +p[a]; });
  });
  return { name, rate: d.rate, n, frames, source: 'JSON' };
}

// What the page loads (async). BVH: mapped by core, served by mdcd at POST /v1/bvh
// (server/bvhmap.c, docs/RIGS.md): the built-in tables first, then the automatic mapping, so
// the page recognises exactly the rigs every mdc command does. Motion JSON as below.
// base: origin of the daemon ('' = the page's own).
export async function loadClip(text, name, base = '') {
  const t = text.trimStart();
  if (!t.startsWith('HIERARCHY')) return fileToClip(text, name);
  const convert = `mdc convert --in ${name} --out clip.json, then load clip.json`;
  let r;
  try {
    r = await fetch(`${base}/v1/bvh`, { method: 'POST', body: text,
      headers: { 'Content-Type': 'text/plain' } });
  } catch (e) {
    throw new Error(`${name}: BVH files are mapped by mdcd, which did not answer ` +
      `(${e.message}); open this page from a running mdcd (http://HOST:PORT/), ` +
      `or convert the file: ${convert}`);
  }
  if (r.status === 404 || r.status === 405) {
    throw new Error(`${name}: this mdcd does not map BVH files (no /v1/bvh); convert the ` +
      `file: ${convert}`);
  }
  if (!r.ok) {
    const msg = (await r.text()).trim();
    /* core's parse errors start "bvh line N:": the file itself is broken, no table helps */
    if (/^bvh line \d+/.test(msg)) throw new Error(`${name}: not a valid BVH file: ${msg}`);
    throw new Error(`${name}: ${msg}. In the viewer: write a table (docs/RIGS.md), then ` +
      `mdc convert --in ${name} --skeleton TABLE.map --out clip.json and load clip.json`);
  }
  const d = await r.json();
  const clip = jsonToClip(JSON.stringify({ rate: d.rate, frames: d.frames }), name);
  clip.source = `BVH (${d.name}${d.explain && d.explain.naming ? `: ${d.explain.naming}` : ''})`;
  clip.explain = d.explain;
  return clip;
}

// Motion JSON -> clip (synchronous). BVH needs core's mapping: loadClip.
export function fileToClip(text, name) {
  const t = text.trimStart();
  if (t.startsWith('HIERARCHY'))
    throw new Error(`${name}: a BVH file is mapped by mdcd (loadClip, POST /v1/bvh)`);
  if (t.startsWith('{')) return jsonToClip(text, name);
  throw new Error(`${name}: not BVH (HIERARCHY ...) or motion JSON ({"rate": ...})`);
}

// ---------------------------------------------------------------- synthetic clips

const REST = [[0, 0.92, 0], [-0.12, 0.92, 0], [-0.12, 0.5, 0], [-0.12, 0.08, 0], [0.12, 0.92, 0],
  [0.12, 0.5, 0], [0.12, 0.08, 0], [0, 1.15, 0], [0, 1.4, 0], [0, 1.52, 0.04], [0, 1.66, 0.02],
  [0.17, 1.38, 0], [0.19, 1.12, 0], [0.21, 0.88, 0.02], [-0.17, 1.38, 0], [-0.19, 1.12, 0],
  [-0.21, 0.88, 0.02]];

// kind: 'walk' (1.2 m/s), 'run' (3 m/s, larger swings), 'idle' (standing, slight sway),
// 'wave' (standing, right hand waving). Same recipe as mdc-load's synthetic walk.
export function syntheticClip(kind, seconds = 3, rate = 50) {
  const n = Math.round(seconds * rate), frames = new Float32Array(n * 51);
  const gait = { walk: [0.9, 0.22, 1.2], run: [1.4, 0.4, 3.0], idle: [0.25, 0.0, 0], wave: [0.25, 0, 0] }[kind];
  for (let f = 0; f < n; f++) {
    const t = f / rate, ph = 2 * Math.PI * gait[0] * t, sw = gait[1] * Math.sin(ph);
    const bob = kind === 'walk' || kind === 'run' ? 0.02 * Math.cos(2 * ph) : 0.005 * Math.sin(ph);
    const sway = kind === 'idle' || kind === 'wave' ? 0.02 * Math.sin(ph) : 0;
    const o = f * 51;
    for (let j = 0; j < 17; j++) {
      frames[o + j * 3] = REST[j][0] + sway * (REST[j][1] / 1.7);
      frames[o + j * 3 + 1] = REST[j][1] + bob;
      frames[o + j * 3 + 2] = REST[j][2] + gait[2] * t;
    }
    const z = (j, dz) => { frames[o + j * 3 + 2] += dz; };
    const y = (j, dy) => { frames[o + j * 3 + 1] += dy; };
    z(2, 0.5 * sw); z(3, sw); z(5, -0.5 * sw); z(6, -sw);
    y(3, sw > 0 ? 0.3 * sw * sw : 0); y(6, sw < 0 ? 0.3 * sw * sw : 0);
    z(12, 0.3 * sw); z(13, 0.6 * sw); z(15, -0.3 * sw); z(16, -0.6 * sw);
    if (kind === 'run') { y(12, 0.1); y(15, 0.1); z(13, 0.15); z(16, 0.15); }
    if (kind === 'wave') {
      const w = Math.sin(2 * Math.PI * 1.5 * t);
      frames[o + 15 * 3] = -0.3; frames[o + 15 * 3 + 1] = 1.45; // elbow out and up
      frames[o + 16 * 3] = -0.3 + 0.12 * w; frames[o + 16 * 3 + 1] = 1.72;
      frames[o + 16 * 3 + 2] = frames[o + 15 * 3 + 2];
    }
  }
  return { name: `synthetic ${kind}`, rate, n, frames, source: 'synthetic' };
}

// ---------------------------------------------------------------- exports

const f6 = (v) => (Math.abs(v) < 5e-7 ? '0' : v.toFixed(6).replace(/\.?0+$/, ''));

// CSV like core's writer: "frame,time,pelvis_x,...", one row per frame.
export function clipToCSV(frames, n, rate) {
  const head = ['frame', 'time'];
  JOINTS.forEach((j) => head.push(`${j}_x`, `${j}_y`, `${j}_z`));
  const rows = [head.join(',')];
  for (let f = 0; f < n; f++) {
    const r = [f, (f / rate).toFixed(6)];
    for (let k = 0; k < 51; k++) r.push(f6(frames[f * 51 + k]));
    rows.push(r.join(','));
  }
  return rows.join('\n') + '\n';
}

// The 17-joint skeleton with per-joint position channels in centimetres: each joint's
// position is its offset from the parent, every rotation 0. Position-replacing readers
// (`mdc convert`, mdc-stream --from, this page) read it back exactly; rotation-only importers
// need `mdc-stream`'s BVH, which solves rotations (core's writer).
export function clipToBVH(frames, n, rate) {
  const kids = JOINTS.map((_, i) => PARENTS.map((p, k) => (p === i ? k : -1)).filter((k) => k >= 0));
  const off = (j, f) => {
    const p = PARENTS[j];
    return [0, 1, 2].map((a) => (frames[f * 51 + j * 3 + a] - (p < 0 ? 0 : frames[f * 51 + p * 3 + a])) * 100);
  };
  const lines = ['HIERARCHY'];
  const order = [];
  function emit(j, depth) {
    const pad = '  '.repeat(depth);
    order.push(j);
    const o = off(j, 0).map(f6).join(' ');
    lines.push(`${pad}${j === 0 ? 'ROOT' : 'JOINT'} ${JOINTS[j]}`, `${pad}{`, `${pad}  OFFSET ${o}`,
      `${pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation`);
    if (kids[j].length) kids[j].forEach((k) => emit(k, depth + 1));
    else lines.push(`${pad}  End Site`, `${pad}  {`, `${pad}    OFFSET 0 0 0`, `${pad}  }`);
    lines.push(`${pad}}`);
  }
  emit(0, 0);
  lines.push('MOTION', `Frames: ${n}`, `Frame Time: ${(1 / rate).toFixed(7)}`);
  for (let f = 0; f < n; f++) {
    const r = [];
    order.forEach((j) => { r.push(...off(j, f).map(f6), '0', '0', '0'); });
    lines.push(r.join(' '));
  }
  return lines.join('\n') + '\n';
}

// IMU CSV like core's mdc_imu_write_csv: '#' comments, then "time,NAME_ax,...".
export function imuToCSV(sensors) {
  if (!sensors.length) return '';
  const ch = ['ax', 'ay', 'az', 'gx', 'gy', 'gz', 'mx', 'my', 'mz'];
  const rate = sensors[0].rate, rows = Math.min(...sensors.map((s) => s.rows));
  const out = ['# mdc viewer: virtual IMU readings from mdcd (definitions in docs/IMU.md)',
    `# rate_hz=${rate} samples=${rows} sensors=${sensors.length}`,
    '# units: time s; *_a m/s^2 (sensor frame, R^T (a - g)); *_g rad/s (body frame)'];
  sensors.forEach((s) => out.push(`# sensor ${s.name} preset=${s.preset}`));
  const head = ['time'];
  sensors.forEach((s) => { for (let c = 0; c < s.channels; c++) head.push(`${s.name}_${ch[c]}`); });
  out.push(head.join(','));
  for (let k = 0; k < rows; k++) {
    const r = [(k / rate).toFixed(6)];
    sensors.forEach((s) => { for (let c = 0; c < s.channels; c++) r.push(s.data[k * s.channels + c].toPrecision(7)); });
    out.push(r.join(','));
  }
  return out.join('\n') + '\n';
}

// ---------------------------------------------------------------- a BVH's own rig (minor 3)
//
// For requests on the uploaded clip's own rig (PROTOCOL.md "Rigs and rotations"): the rig
// joints are the ROOT and JOINT entries in file order (End Sites carry no rotation), each
// frame's local rotation is the product of its rotation channels in file order (R = R1 R2 R3,
// degrees), as a quaternion [w, x, y, z]; the root translation is the position channels of the
// rig's root joint. rigFramesToBVH writes frames back in the file's own HIERARCHY and channel
// order, decomposing each quaternion into the joint's Euler order.

const matToQuat = (m) => {
  const [a, b, c, d, e, f, g, h, i] = m, t = a + e + i;
  let q;
  if (t > 0) { const s = 0.5 / Math.sqrt(t + 1); q = [0.25 / s, (h - f) * s, (c - g) * s, (d - b) * s]; }
  else if (a > e && a > i) { const s = 2 * Math.sqrt(1 + a - e - i); q = [(h - f) / s, 0.25 * s, (b + d) / s, (c + g) / s]; }
  else if (e > i) { const s = 2 * Math.sqrt(1 + e - a - i); q = [(c - g) / s, (b + d) / s, 0.25 * s, (f + h) / s]; }
  else { const s = 2 * Math.sqrt(1 + i - a - e); q = [(d - b) / s, (c + g) / s, (f + h) / s, 0.25 * s]; }
  const n = Math.hypot(...q);
  return q.map((x) => x / n);
};
export const quatToMat = ([w, x, y, z]) => [
  1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
  2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
  2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)];

// R = R_a(t1) R_b(t2) R_c(t3) (intrinsic, axes a, b, c a permutation of X, Y, Z) -> degrees.
export function matToEuler(m, order) {
  const ax = [...order].map((c) => 'XYZ'.indexOf(c)), [a, b, c] = ax;
  const even = (b - a + 3) % 3 === 1 ? 1 : -1; // XYZ, YZX, ZXY
  const R = (r, k) => m[r * 3 + k];
  const s2 = Math.max(-1, Math.min(1, even * R(a, c)));
  const t2 = Math.asin(s2);
  let t1, t3;
  if (Math.abs(s2) < 0.9999999) {
    t1 = Math.atan2(-even * R(b, c), R(c, c));
    t3 = Math.atan2(-even * R(a, b), R(a, a));
  } else { // gimbal lock: put the whole turn on the first axis
    t1 = Math.atan2(even * R(c, b), R(b, b));
    t3 = 0;
  }
  const deg = 180 / Math.PI;
  return [t1 * deg, t2 * deg, t3 * deg];
}
export function eulerToMat(angles, order) {
  return [...order].reduce((r, axis, k) => mul(r, rotAxis(axis, angles[k])), I3);
}

export function bvhRig(text) {
  const b = parseBVH(text);
  const hierarchy = text.slice(text.indexOf('HIERARCHY'), text.search(/\bMOTION\b/));
  const keep = b.joints.map((j, i) => (j.end ? -1 : i)).filter((i) => i >= 0);
  const rigIndex = new Map(keep.map((k, r) => [k, r]));
  const joints = keep.map((k) => {
    const j = b.joints[k];
    const rotCh = j.channels.filter((c) => c.endsWith('rotation')).map((c) => c[0]).join('');
    return { name: j.name, parent: j.parent < 0 ? -1 : rigIndex.get(j.parent), offset: j.offset, channels: j.channels, first: j.first, order: rotCh };
  });
  const rate = 1 / b.frameTime;
  // rotation frames: per frame [root xyz, then w x y z per joint] (the wire's kind-3 layout)
  const frame = (f, rootJoint) => {
    const row = f * b.nch, out = [];
    const rj = joints[rootJoint];
    const pos = rj.offset.slice();
    rj.channels.forEach((c, i) => { if (c.endsWith('position')) pos['XYZ'.indexOf(c[0])] = b.data[row + rj.first + i]; });
    const quats = joints.map((j) => {
      let r = I3;
      j.channels.forEach((c, i) => { if (c.endsWith('rotation')) r = mul(r, rotAxis(c[0], b.data[row + j.first + i])); });
      return matToQuat(r);
    });
    out.push(pos, quats);
    return out;
  };
  return { hierarchy, joints, n: b.n, rate, nch: b.nch, data: b.data, frame };
}

// Rotation frames (frames x (3 + 4 J): root, then w x y z per rig joint) back to BVH text in
// the uploaded file's hierarchy. Joints other than the root joint keep their position channels
// at the values of `template` frame (a frame of the upload), since the rig moves them by
// rotation only.
export function rigFramesToBVH(rig, rootJoint, rot, stride, n, rate, templateFrame = 0) {
  const lines = [rig.hierarchy.trimEnd(), 'MOTION', `Frames: ${n}`, `Frame Time: ${(1 / rate).toFixed(7)}`];
  const trow = templateFrame * rig.nch;
  for (let f = 0; f < n; f++) {
    const o = f * stride, vals = new Array(rig.nch);
    rig.joints.forEach((j, r) => {
      const e = matToEuler(quatToMat([rot[o + 3 + 4 * r], rot[o + 4 + 4 * r], rot[o + 5 + 4 * r], rot[o + 6 + 4 * r]]), j.order || 'ZXY');
      let k = 0;
      j.channels.forEach((c, i) => {
        if (c.endsWith('rotation')) vals[j.first + i] = e[k++];
        else if (r === rootJoint) vals[j.first + i] = rot[o + 'XYZ'.indexOf(c[0])];
        else vals[j.first + i] = rig.data[trow + j.first + i];
      });
    });
    lines.push(vals.map((v) => (Math.abs(v) < 5e-7 ? 0 : v).toFixed(6)).join(' '));
  }
  return `${lines.join('\n')}\n`;
}
