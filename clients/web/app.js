// app.js - the mdcd viewer: pick two clips, request a transition over WebSocket (mdc.v1),
// watch it arrive in 3D with a timeline, plot the IMU live, export BVH / CSV.
//
// Flow: connect and read the server's hello (model rate, context sizes his/fut, window,
// limits, IMU presets) -> clips come from files (BVH through core's mapping tables, or mdc
// motion JSON), from built-in synthetic motions, or from the model itself (a `complete`
// between two standing poses, whose generated frames become the clip) -> `complete` carries
// A's last and B's first frames at the clip's own rate (the server resamples) -> frames are
// shown as they arrive, coloured by part (A's tail, gap, B's head: done.layout, estimated from
// his/gap/fut until done) -> export.
//
// Before the first transition clip A plays as a preview (in clip A's colour). An error clears
// the transition (skeleton, plots, timeline, status) and names the field as the page labels
// it, not by its wire path (userError). Below 900 px the sidebar folds behind a button.
//
// Both clips uploaded as BVH on one hierarchy, and a server that speaks minor 3: the request
// goes out on the clips' own rig (a second connection through the client library, clients/js,
// served as ./mdc/: the rig is declared once, the clips are sent as local rotations, the reply
// carries rotations and positions), and "Export BVH" writes the transition in the uploaded
// file's own hierarchy and channel order. Otherwise the 17-joint path, as before.
//
// window.mdcViewer exposes the state for tests (tests/e2e): state, counters, last error.

import { MdcClient } from './proto.js';
import { MdcClient as RigClient } from './mdc/index.js';
import { JOINTS, loadClip, syntheticClip, clipToBVH, clipToCSV, imuToCSV, bvhRig, rigFramesToBVH } from './motion.js';
import { createView, COLOURS } from './render.js';
import { ImuPlot } from './plot.js';

const $ = (id) => document.getElementById(id);
const SENSOR_CHOICES = ['pelvis', 'head', 'l_wrist', 'r_wrist', 'l_ankle', 'r_ankle', 'l_elbow', 'r_knee'];

const S = {
  state: 'connecting', client: null, hello: null, clips: { a: null, b: null },
  req: null,     // the transition in flight or last finished
  playing: true, t: 0, lastTs: 0, sample: 0, preview: { on: true, t: 0, snap: true },
  framesReceived: 0, imuRows: 0, progress: 0, lastError: null, errors: [],
};
window.mdcViewer = {
  get state() { return S.state; }, get framesReceived() { return S.framesReceived; },
  get framesExpected() { return S.req ? S.req.total * S.req.samples : 0; },
  get imuRows() { return S.imuRows; }, get lastError() { return S.lastError; },
  get errors() { return S.errors.slice(); }, get hello() { return S.hello; },
  get draws() { return view ? view.draws : 0; }, get renderer() { return view ? view.kind : null; },
  get plotDraws() { return plot.draws; }, get layout() { return S.req ? S.req.layout : null; },
  get previewing() { return !S.req && S.preview.on && !!S.clips.a; }, get playing() { return S.playing; },
  get skeletonShown() { return view ? !!(view.shown || view.pose) : false; },
  get imuSensorsPlotted() { return plot.sensors.map((x) => x.name); }, get imuEmptyText() { return plot.sensors.length ? null : plot.emptyText; },
  get clips() { return { a: S.clips.a && { n: S.clips.a.n, rate: S.clips.a.rate, source: S.clips.a.source }, b: S.clips.b && { n: S.clips.b.n, rate: S.clips.b.rate, source: S.clips.b.source } }; },
  exportText: (kind) => exportText(kind),
  loadClipText: (which, text, name) => loadClip(text, name).then((c) => setClip(which, withText(c, text))),
  get rigMode() { return S.req ? !!S.req.rig : null; }, get rigReply() { return S.rigConn ? S.rigConn.reply : null; },
};

let view = null;
const plot = new ImuPlot($('imu'));

// ---------------------------------------------------------------- UI helpers

// What the page calls each request field (the labels beside the inputs), for error messages:
// the server names fields by their JSON path (complete.gap), which the user never sees.
const FIELD_LABELS = { gap: ['gap', 'gap (frames)'], steps: ['steps', 'sampler steps'], samples: ['samples', 'samples'],
  seed: ['seed', 'seed'], encoding: ['encoding', 'encoding'] };

function userError(e) {
  const imu = (S.req && S.req.sensors) || chosenSensors();
  let msg = String(e.message || ''), field = null;
  const label = (path) => {
    let m = /^(?:complete|compose)\.([a-z_]+)(.*)$/.exec(path);
    if (!m) return null;
    const [, key, rest] = m;
    if (FIELD_LABELS[key]) { field = FIELD_LABELS[key][0]; return FIELD_LABELS[key][1]; }
    if (key === 'clip_a' || key === 'clip_b') {
      const f = /^\.frames\[(\d+)\](?:\[(\d+)\])?/.exec(rest);
      const clip = key === 'clip_a' ? 'clip A' : 'clip B';
      return f ? `${clip}, frame ${+f[1] + 1}${f[2] !== undefined ? `, joint ${JOINTS[+f[2]] || f[2]}` : ''}` : clip;
    }
    if (key === 'imu') {
      const k = /^\[(\d+)\](?:\.([a-z_]+))?/.exec(rest);
      field = 'imu';
      if (!k) return 'virtual IMU';
      const which = `IMU sensor ${imu[+k[1]] || +k[1] + 1}`;
      return k[2] === 'rate' ? `${which}: rate (Hz)` : k[2] === 'preset' ? `${which}: preset` : which;
    }
    return null;
  };
  const path = e.path || (/^((?:complete|compose)\.[^:\s]+):/.exec(msg) || [])[1];
  if (path) {
    const l = label(path);
    if (l && msg.startsWith(`${path}:`)) msg = `${l}:${msg.slice(path.length + 1)}`;
    else if (l) msg = `${l}: ${msg}`;
  }
  // the rig declared from clip A's BVH (both clips share it)
  if (/^rig[.:]/.test(msg)) msg = `clip A's BVH rig${msg.slice(3)}`;
  msg = msg.replace(/^(?:complete|compose)\.clip_([ab])\.(rotations|root)(\[(\d+)\])?/, (m, c, k, _, f) => `clip ${c.toUpperCase()}${f !== undefined ? `, frame ${+f + 1}` : ''} (${k === 'root' ? 'root position' : 'joint rotations'})`);
  // engine messages name the clips and context by their wire names
  msg = msg.replace(/\bclip_a\b/g, 'clip A').replace(/\bclip_b\b/g, 'clip B')
    .replace(/\(context_a\)/g, "(clip A's context)").replace(/\(context_b\)/g, "(clip B's context)");
  return { text: msg, field };
}

function showError(code, message, raw) {
  S.lastError = { code, message, ...(raw ? { raw } : {}) };
  S.errors.push(S.lastError);
  const e = $('error');
  e.hidden = false;
  e.textContent = `${message} (${code})`;
}
function clearError() {
  $('error').hidden = true;
  S.lastError = null;
  document.querySelectorAll('.invalid').forEach((el) => { el.classList.remove('invalid'); el.removeAttribute('aria-invalid'); });
}
function markField(field) {
  const el = field && $(field === 'imu' ? 'sensors' : field);
  if (el) { el.classList.add('invalid'); el.setAttribute('aria-invalid', 'true'); }
}

// An error makes the last transition stale: its skeleton, plots, timeline and status go.
function clearTransition(statusText) {
  S.req = null;
  S.framesReceived = 0;
  S.imuRows = 0;
  S.preview.on = false; // nothing drawn until a clip is chosen again or a transition runs
  if (view) view.clear();
  plot.emptyText = 'No IMU: the request failed.';
  plot.reset([], [], 1);
  $('scrub').max = 0;
  $('scrub').value = 0;
  $('sample-sel').innerHTML = '<option value="0">sample 0</option>';
  $('frame-label').textContent = '–';
  drawStrip(0);
  setProgress(0, statusText);
}
function setState(s) { S.state = s; document.body.dataset.state = s; }
function setProgress(frac, text) { $('progress').value = frac; $('progress-text').textContent = text; }

function setClip(which, clip) {
  S.clips[which] = clip;
  $(`info-${which}`).textContent = `${clip.name}: ${clip.n} frames at ${+clip.rate.toFixed(3)} Hz (${clip.source})`;
  if (which === 'a') { S.preview.t = 0; S.preview.snap = true; }
  S.preview.on = true;
  updateButtons();
}

// Before a transition (and after choosing a clip), clip A loops in its own colour.
function previewFrame(dt) {
  const A = S.clips.a;
  if (!A || !S.preview.on) return;
  if (S.playing) S.preview.t += dt;
  let f = Math.floor(S.preview.t * A.rate);
  if (f >= A.n) { S.preview.t = 0; f = 0; S.preview.snap = true; } // looped: the camera jumps back
  view.setPose(A.frames.subarray(f * 51, f * 51 + 51), 'a', S.preview.snap);
  S.preview.snap = false;
  $('frame-label').textContent = `clip A preview · frame ${f + 1}/${A.n} · ${(f / A.rate).toFixed(2)} s`;
}

function updateButtons() {
  const ready = S.client && S.client.connected && S.clips.a && S.clips.b;
  $('go').disabled = !ready || S.state === 'generating';
  $('cancel').disabled = S.state !== 'generating';
  const have = S.req && S.req.done;
  $('export-bvh').disabled = $('export-csv').disabled = !have;
  $('export-imu').disabled = !have || !S.req.sensors.length;
}

// ---------------------------------------------------------------- clip sources

async function loadSource(which) {
  const src = $(`src-${which}`).value;
  if (src === 'file') { $(`file-${which}`).click(); return; }
  if (src === 'model') { await modelSample(which); return; }
  setClip(which, syntheticClip(src, 3, 50));
}

async function readFile(which, file) {
  try {
    const text = await file.text();
    setClip(which, withText(await loadClip(text, file.name), text));
    clearError();
  } catch (e) {
    showError('bad_file', e.message);
  }
}

// A motion from the model itself: the transition between two standing poses, with the
// longest gap the window allows; its frames become the clip (no input file needed).
function modelSample(which) {
  return new Promise((resolve) => {
    const h = S.hello;
    if (!h) { resolve(); return; }
    const rate = h.rate, his = Math.max(1, h.model.his), fut = Math.max(1, h.model.fut);
    const gap = Math.max(1, h.model.window - h.model.his - h.model.fut);
    const idle = syntheticClip('idle', (his + gap + fut + 2) / rate, rate);
    const a = frameList(idle, 0, his), b = frameList(idle, his + gap, fut);
    const chunks = [];
    $(`info-${which}`).textContent = 'asking the model for a sample…';
    S.client.complete({ clip_a: { frames: a, rate }, clip_b: { frames: b, rate }, gap, steps: +$('steps').value || 20, encoding: 'binary' }, {
      onFrames: (f) => { if (f.sample === 0) chunks.push(f); },
      onDone: (d) => {
        const frames = new Float32Array(d.frames * 51);
        chunks.forEach((c) => frames.set(c.data, c.first * 51));
        setClip(which, { name: 'model sample', rate: d.rate, n: d.frames, frames, source: `model, ${gap} generated frames` });
        resolve();
      },
      onError: (e) => { showError(e.code, userError(e).text, e.message); $(`info-${which}`).textContent = 'model sample failed'; resolve(); },
    });
  });
}

// Frames [first, first + count) as the wire's nested arrays.
function frameList(clip, first, count) {
  const out = [];
  for (let f = first; f < first + count; f++) {
    const fr = [];
    for (let j = 0; j < 17; j++) {
      const o = f * 51 + j * 3;
      fr.push([+clip.frames[o].toFixed(5), +clip.frames[o + 1].toFixed(5), +clip.frames[o + 2].toFixed(5)]);
    }
    out.push(fr);
  }
  return out;
}

// ---------------------------------------------------------------- the request

function withText(clip, text) {
  if (text.trimStart().startsWith('HIERARCHY')) clip.bvhText = text;
  return clip;
}

// The clips' own rig when both are BVH files with one hierarchy and the server has rigs.
function rigFor(A, B) {
  if (!A.bvhText || !B.bvhText || (S.hello.minor ?? 0) < 3) return null;
  const ra = A.rig || (A.rig = bvhRig(A.bvhText)), rb = B.rig || (B.rig = bvhRig(B.bvhText));
  return ra.hierarchy === rb.hierarchy ? ra : null;
}

// One connection per rig (a connection declares one rig): made again when clip A's file changes.
async function rigConnection(A) {
  if (S.rigConn && S.rigConn.text === A.bvhText) return S.rigConn;
  if (S.rigConn) S.rigConn.client.close();
  const client = new RigClient(S.client.url, { retries: 1, client: 'mdc-viewer/0.2' });
  S.rigConn = { text: A.bvhText, client, reply: null };
  S.rigConn.reply = await client.declareRig({ bvh: A.bvhText });
  return S.rigConn;
}

// Frames [first, first + count) of a BVH rig as a rotation clip.
function rigClip(rig, root, first, count) {
  const rotations = [], rootPos = [];
  for (let f = first; f < first + count; f++) {
    const [p, q] = rig.frame(f, root);
    rotations.push(q.map((x) => x.map((v) => +v.toFixed(7))));
    rootPos.push(p.map((v) => +v.toFixed(5)));
  }
  return { rotations, root: rootPos, rate: rig.rate };
}

// The library's stream, fed to the same handlers as the 17-joint path.
function feed(stream, h, r) {
  stream.on('accepted', h.onAccepted).on('progress', h.onProgress).on('imu', h.onImu);
  stream.on('frames', (c) => h.onFrames(c));
  stream.on('rotations', (c) => {
    if (!r.rot[c.sample]) r.rot[c.sample] = new Float32Array(r.total * c.stride);
    r.stride = c.stride;
    r.rot[c.sample].set(c.data, c.first * c.stride);
  });
  stream.done.then(h.onDone, h.onError);
}

function chosenSensors() {
  return SENSOR_CHOICES.filter((j) => $(`sensor-${j}`).checked);
}

async function generate() {
  clearError();
  plot.emptyText = sensorsEmptyText();
  const h = S.hello, A = S.clips.a, B = S.clips.b;
  let rig = null;
  try { rig = rigFor(A, B); } catch (e) { showError('bad_file', e.message); return; }
  const his = Math.max(1, h.model.his), fut = Math.max(1, h.model.fut);
  // enough frames at the clip's rate to cover the model's context after resampling
  const na = Math.min(A.n, Math.ceil((his * A.rate) / h.rate) + 2, h.limits.max_frames);
  const nb = Math.min(B.n, Math.ceil((fut * B.rate) / h.rate) + 2, h.limits.max_frames);
  const gap = Math.max(1, Math.round(+$('gap').value || 1));
  const samples = Math.max(1, Math.round(+$('samples').value || 1));
  const sensors = chosenSensors();
  const preset = $('preset').value, imuRate = +$('imu-rate').value || 0;
  const req = {
    clip_a: { frames: frameList(A, A.n - na, na), rate: A.rate },
    clip_b: { frames: frameList(B, 0, nb), rate: B.rate },
    gap, samples, steps: Math.max(1, Math.round(+$('steps').value || 20)),
    encoding: $('encoding').value,
  };
  const seed = $('seed').value.trim();
  if (seed) req.seed = /^\d+$/.test(seed) && seed.length > 15 ? seed : +seed;
  if (sensors.length) req.imu = sensors.map((joint) => ({ joint, preset, ...(imuRate ? { rate: imuRate } : {}) }));
  S.req = {
    id: null, total: h.model.his + gap + h.model.fut, rate: h.rate, samples,
    layout: [h.model.his, gap, h.model.fut], frames: [], got: [], done: false,
    sensors, preset, step: 0, steps: req.steps, rig: null, rot: [], stride: 0,
  };
  S.framesReceived = 0;
  S.imuRows = 0;
  S.t = 0;
  S.sample = 0;
  S.playing = true;
  $('sample-sel').innerHTML = Array.from({ length: samples }, (_, i) => `<option value="${i}">sample ${i}</option>`).join('');
  plot.reset(sensors, sensors.map(() => preset), S.req.total / h.rate);
  setState('generating');
  setProgress(0, 'sent, waiting for the server…');
  updateButtons();
  const r = S.req;
  const handlers = {
    onAccepted: (m) => {
      if (m.frames > 0) r.total = m.frames;
      r.rate = m.rate || r.rate;
      for (let s = 0; s < samples; s++) { r.frames.push(new Float32Array(r.total * 51)); r.got.push(0); }
      plot.reset(sensors, sensors.map(() => preset), r.total / r.rate);
      plot.setShade(r.layout[0] / r.rate, (r.layout[0] + r.layout[1]) / r.rate);
      $('scrub').max = Math.max(0, r.total - 1);
      setProgress(0, `accepted (queue position ${m.position}, seed ${m.seed})`);
    },
    onProgress: (m) => { r.step = m.step; r.steps = m.total; status(); },
    onFrames: (f) => {
      if (!r.frames[f.sample]) return;
      r.frames[f.sample].set(f.data, f.first * 51);
      r.got[f.sample] = f.first + f.count;
      S.framesReceived += f.count;
      status();
    },
    onImu: (c) => { if (c.sample === S.sample) plot.add(c); S.imuRows += c.count; status(); },
    onDone: (d) => {
      r.done = true;
      r.layout = d.layout && d.layout.length === 3 ? d.layout : r.layout;
      plot.setShade(r.layout[0] / r.rate, (r.layout[0] + r.layout[1]) / r.rate);
      r.timings = d.timings;
      r.seams = d.quality && d.quality.seams;
      setState('done');
      const sj = r.seams && r.seams[0] ? ` · seam jumps ${r.seams[0].map((x) => `${(x.pos * 100).toFixed(1)} cm`).join(' / ')}` : '';
      const onRig = r.rig ? ` · on the clips' own rig (${r.rig.joints} joints, ${r.rig.family}): Export BVH writes that hierarchy` : '';
      setProgress(1, `done: ${d.samples} × ${d.frames} frames in ${d.timings.total_ms.toFixed(0)} ms (first frame ${d.timings.first_frame_ms.toFixed(0)} ms)${sj}${onRig}`);
      updateButtons();
    },
    onError: (e) => {
      if (S.req !== r) return; // a newer request replaced this one
      const u = userError(e);
      clearTransition(`failed: ${u.text}`);
      setState('error');
      showError(e.code, u.text, e.message);
      markField(u.field);
      updateButtons();
    },
  };
  if (!rig) { r.id = S.client.complete(req, handlers); return; }
  // on the clips' own rig: rotations in, rotations and positions out
  try {
    const conn = await rigConnection(A);
    const root = conn.reply.joints.indexOf(conn.reply.root_joint);
    const ra = Math.min(rig.n, Math.ceil((his * rig.rate) / h.rate) + 2), rb = Math.min(B.rig.n, Math.ceil((fut * B.rig.rate) / h.rate) + 2);
    r.rig = { rig, root, first: rig.n - ra, joints: conn.reply.joints.length, family: conn.reply.family };
    const rreq = { ...req, clip_a: rigClip(rig, root, rig.n - ra, ra), clip_b: rigClip(B.rig, root, 0, rb), output: 'both' };
    const stream = conn.client.complete(rreq);
    r.id = stream.id;
    r.stream = stream;
    feed(stream, handlers, r);
  } catch (e) {
    handlers.onError(e);
  }
}

function sensorsEmptyText() {
  return chosenSensors().length ? 'No IMU in this transition: the sensors were ticked after it was requested. Generate again.' : 'No IMU sensors chosen.';
}

// The IMU panel follows the ticks until a transition has its own sensors.
function sensorsChanged() {
  plot.emptyText = sensorsEmptyText();
  if (!S.req) {
    const s = chosenSensors();
    plot.reset(s, s.map(() => $('preset').value), 1);
  } else plot.draw();
}

function status() {
  const r = S.req;
  const got = r.got.reduce((a, b) => a + b, 0), want = r.total * r.samples;
  const frac = r.steps ? Math.min(1, (r.step / r.steps) * 0.8 + (got / Math.max(1, want)) * 0.2) : got / Math.max(1, want);
  setProgress(frac, `step ${r.step}/${r.steps} · frames ${got}/${want}${S.imuRows ? ` · IMU rows ${S.imuRows}` : ''}`);
}

function partOf(f) {
  const [a, g] = S.req.layout;
  return f < a ? 'a' : f < a + g ? 'gap' : 'b';
}

// ---------------------------------------------------------------- export

function exportText(kind) {
  const r = S.req;
  if (!r || !r.done) return null;
  const fr = r.frames[S.sample];
  if (kind === 'bvh' && r.rig && r.rot[S.sample]) {
    return rigFramesToBVH(r.rig.rig, r.rig.root, r.rot[S.sample], r.stride, r.total, r.rate, r.rig.first);
  }
  if (kind === 'bvh') return clipToBVH(fr, r.total, r.rate);
  if (kind === 'csv') return clipToCSV(fr, r.total, r.rate);
  if (kind === 'imu') return imuToCSV(plot.sensors);
  return null;
}

function download(kind, ext) {
  const text = exportText(kind);
  if (!text) return;
  const a = document.createElement('a');
  a.href = URL.createObjectURL(new Blob([text], { type: 'text/plain' }));
  a.download = `transition_s${S.sample}${ext}`;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

// ---------------------------------------------------------------- timeline and playback

function drawStrip(cur) {
  const c = $('strip'), ctx = c.getContext('2d');
  c.width = c.clientWidth || 400;
  c.height = 12;
  ctx.fillStyle = '#1f2937';
  ctx.fillRect(0, 0, c.width, c.height);
  const r = S.req;
  if (!r) return;
  const got = r.got[S.sample] || 0, W = c.width / Math.max(1, r.total);
  let x = 0;
  r.layout.forEach((n, i) => {
    ctx.globalAlpha = 0.35;
    ctx.fillStyle = [COLOURS.a, COLOURS.gap, COLOURS.b][i];
    ctx.fillRect(x * W, 0, n * W, c.height);
    ctx.globalAlpha = 1;
    const upto = Math.min(x + n, got);
    if (upto > x) ctx.fillRect(x * W, 3, (upto - x) * W, c.height - 6);
    x += n;
  });
  ctx.fillStyle = '#fff';
  ctx.fillRect(cur * W, 0, 2, c.height);
}

function frame(ts) {
  const dt = S.lastTs ? (ts - S.lastTs) / 1000 : 0;
  S.lastTs = ts;
  const r = S.req;
  if (view && !r) previewFrame(dt);
  if (view && r && r.frames.length) {
    const got = r.got[S.sample] || 0;
    if (got > 0) {
      if (S.playing) S.t += dt;
      let f = Math.floor(S.t * r.rate);
      if (f >= got) {
        if (r.done) { S.t = 0; f = 0; } else { f = got - 1; S.t = f / r.rate; } // live: wait at the edge
      }
      view.setPose(r.frames[S.sample].subarray(f * 51, f * 51 + 51), partOf(f), !S.playing);
      $('scrub').value = f;
      const part = { a: 'clip A tail', gap: 'transition', b: 'clip B head' }[partOf(f)];
      $('frame-label').textContent = `frame ${f + 1}/${r.total} · ${(f / r.rate).toFixed(2)} s · ${part}`;
      if (plot.sensors.length && Math.abs(plot.cursor - f / r.rate) > 1e-9) { plot.cursor = f / r.rate; if (S.playing) plot.draw(); }
      drawStrip(f);
    }
  }
  if (view) view.render();
  requestAnimationFrame(frame);
}

// The button shows what the player is doing and says what a click does.
function setPlaying(on) {
  S.playing = on;
  const b = $('play');
  b.textContent = on ? '❚❚ Pause' : '▶ Play';
  b.title = on ? 'playing: click to pause' : 'paused: click to play';
  b.dataset.state = on ? 'playing' : 'paused';
  b.setAttribute('aria-pressed', String(on));
}

// ---------------------------------------------------------------- start-up

function buildSensorList() {
  $('sensors').innerHTML = SENSOR_CHOICES.map((j) =>
    `<label><input type="checkbox" id="sensor-${j}" ${j === 'l_wrist' || j === 'pelvis' ? 'checked' : ''}>${j}</label>`).join('');
}

async function connect() {
  const params = new URLSearchParams(location.search);
  const url = params.get('ws') || `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/`;
  setState('connecting');
  const c = new MdcClient(url);
  c.onStray = (e) => showError(e.code, userError(e).text, e.message);
  c.onClose = () => {
    $('conn').textContent = 'disconnected';
    $('conn').className = 'badge bad';
    if (S.state !== 'error') setState('disconnected');
    updateButtons();
  };
  try {
    const h = await c.open();
    S.client = c;
    S.hello = h;
    $('conn').textContent = 'connected';
    $('conn').className = 'badge ok';
    $('server-info').textContent = `${h.server} · model ${h.model.name} (${h.model.features} features, ` +
      `${(h.model.params / 1e6).toFixed(2)} M params, window ${h.model.window}, context ${h.model.his}+${h.model.fut}) at ${h.rate} Hz`;
    const maxGap = Math.max(1, h.model.window - h.model.his - h.model.fut);
    $('gap').max = h.limits.max_gap;
    $('gap').value = Math.min(+$('gap').value, maxGap);
    $('samples').max = h.limits.max_samples;
    $('steps').max = h.limits.max_steps;
    $('preset').innerHTML = (h.imu_presets || ['ideal']).map((p) => `<option>${p}</option>`).join('');
    setState('ready');
  } catch (e) {
    $('conn').textContent = 'no server';
    $('conn').className = 'badge bad';
    setState('error');
    showError('connection', `${e.message}. Is mdcd running? (bash scripts/run.sh)`);
  }
  updateButtons();
}

async function main() {
  buildSensorList();
  view = await createView($('view'));
  $('renderer-kind').textContent = view.kind === 'three' ? 'three.js (WebGL)' : '2D fallback (no three.js or WebGL)';
  $('renderer-kind').title = view.fallbackReason || '';
  window.addEventListener('resize', () => { view.resize(); plot.draw(); });
  ['a', 'b'].forEach((w) => {
    $(`src-${w}`).addEventListener('change', () => loadSource(w));
    $(`file-${w}`).addEventListener('change', (e) => { if (e.target.files[0]) readFile(w, e.target.files[0]); });
  });
  $('go').addEventListener('click', generate);
  $('cancel').addEventListener('click', () => {
    if (S.req && S.req.stream) S.req.stream.cancel();
    else if (S.req && S.req.id) S.client.cancel(S.req.id);
  });
  $('export-bvh').addEventListener('click', () => download('bvh', '.bvh'));
  $('export-csv').addEventListener('click', () => download('csv', '.csv'));
  $('export-imu').addEventListener('click', () => download('imu', '_imu.csv'));
  $('play').addEventListener('click', () => setPlaying(!S.playing));
  setPlaying(true);
  $('sidebar-toggle').addEventListener('click', () => {
    const open = document.body.classList.toggle('sidebar-open');
    $('sidebar-toggle').setAttribute('aria-expanded', String(open));
    view.resize();
  });
  $('sensors').addEventListener('change', sensorsChanged);
  $('scrub').addEventListener('input', (e) => {
    setPlaying(false);
    if (S.req) S.t = (+e.target.value + 0.5) / S.req.rate;
    plot.draw();
  });
  $('sample-sel').addEventListener('change', (e) => { S.sample = +e.target.value; });
  sensorsChanged();
  setClip('a', syntheticClip('walk', 3, 50));
  setClip('b', syntheticClip('run', 3, 50));
  requestAnimationFrame(frame);
  await connect();
}

main();
