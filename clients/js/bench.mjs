// bench.mjs - the client library's own figures (docs/INTEGRATION.md, "Measured"):
//
//   node bench.mjs                       bundle size (gzip) and binary decode rate
//   node bench.mjs --url ws://HOST:PORT/ also the time from `complete` to the first frame, as
//                                        the library times it (MdcStream.timing), at 20 and 100
//                                        steps, for positions and (minor 3) rotations on a rig
//   options: --reps N (5) --gap N (60) --bvh FILE (the rig for rotations; default
//            tests/data/rigs/mixamo.bvh) --json (one JSON line per figure)
//
// Decode rate: decodeBinary over a 90-frame positions chunk and a 40-frame 22-joint rotation
// chunk for about a second each, with a plain copy of the same bytes into a Float32Array
// (what any decoder must at least do) timed in the same run as the reference, so the figure
// reads as a ratio on a loaded machine. Bundle: the modules a browser loads for the main
// export (index, client, errors, decode, joints) gzip'd together at level 9, and the three.js
// helper alone.
import fs from 'node:fs';
import path from 'node:path';
import zlib from 'node:zlib';
import { decodeBinary, encodeBinary, MdcClient } from './src/index.js';

const here = path.dirname(new URL(import.meta.url).pathname);
const args = process.argv.slice(2);
const opt = (k, d) => { const i = args.indexOf(k); return i >= 0 ? args[i + 1] : d; };
const asJson = args.includes('--json');
const out = (name, fields, text) => { if (asJson) console.log(JSON.stringify({ bench: name, ...fields })); else console.log(text); };

// ------------------------------------------------------------------ bundle size
const main = ['index.js', 'client.js', 'errors.js', 'decode.js', 'joints.js'].map((f) => fs.readFileSync(path.join(here, 'src', f)));
const raw = Buffer.concat(main), gz = zlib.gzipSync(raw, { level: 9 });
const helper = fs.readFileSync(path.join(here, 'src', 'three.js')), hgz = zlib.gzipSync(helper, { level: 9 });
out('bundle', { raw_bytes: raw.length, gzip_bytes: gz.length, three_raw_bytes: helper.length, three_gzip_bytes: hgz.length },
  `bundle: main export ${raw.length} bytes, ${gz.length} gzip; three.js helper ${helper.length} bytes, ${hgz.length} gzip (not minified)`);

// ------------------------------------------------------------------ decode rate
function rate(fn, frames) {
  let n = 0;
  const t0 = performance.now();
  while (performance.now() - t0 < 1000) { for (let k = 0; k < 50; k++) fn(); n += 50; }
  return (n * frames) / ((performance.now() - t0) / 1000);
}
const pos = encodeBinary({ type: 'frames', handle: 1, sample: 0, first: 0, count: 90, dim1: 17, dim2: 3, rate: 50, data: Float32Array.from({ length: 90 * 51 }, (_, i) => Math.sin(i)) });
const rot = encodeBinary({ type: 'rotations', handle: 1, sample: 0, first: 0, count: 40, dim1: 22, dim2: 4, rate: 50, data: Float32Array.from({ length: 40 * 91 }, (_, i) => Math.cos(i)), contacts: new Uint8Array(40) });
for (const [name, buf, frames] of [['positions 90x17', pos, 90], ['rotations 40x22 + contacts', rot, 40]]) {
  const dec = rate(() => decodeBinary(buf), frames);
  const copy = rate(() => new Float32Array(buf.slice(32, 32 + Math.floor((buf.byteLength - 32) / 4) * 4)), frames);
  out('decode', { chunk: name, bytes: buf.byteLength, frames_per_s: Math.round(dec), copy_frames_per_s: Math.round(copy), ratio: +(dec / copy).toFixed(3) },
    `decode ${name} (${buf.byteLength} bytes): ${(dec / 1e6).toFixed(2)} M frames/s; plain copy ${(copy / 1e6).toFixed(2)} M frames/s; ratio ${(dec / copy).toFixed(2)}`);
}

// ------------------------------------------------------------------ first frame
const url = opt('--url');
if (url) {
  const { default: WebSocket } = await import('ws');
  const reps = +opt('--reps', 5), gap = +opt('--gap', 60);
  const c = new MdcClient(url, { WebSocket });
  const hello = await c.connect();
  const his = hello.model.his, fut = hello.model.fut, n = Math.max(his, fut) + 4;
  const median = (v) => { const s = [...v].sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };
  let rig = null, rc = null, clipsRot = null, clipsPos = null;
  if ((hello.minor ?? 0) >= 3) {
    const bvh = fs.readFileSync(opt('--bvh', path.join(here, '../../tests/data/rigs/mixamo.bvh')), 'utf8');
    rc = new MdcClient(url, { WebSocket });
    rig = await rc.declareRig({ bvh: bvh.slice(0, bvh.indexOf('MOTION')) });
    const J = rig.joints.length;
    // the rig's rest pose, walking forward: identity rotations, the root moving along +Z
    const mk = (z0) => ({ rotations: Array.from({ length: n }, () => Array.from({ length: J }, () => [1, 0, 0, 0])),
      root: Array.from({ length: n }, (_, i) => [0, 100, z0 + i * 2]), rate: hello.rate });
    clipsRot = { clip_a: mk(0), clip_b: mk(2 * n + 2 * gap) };
    // the same clips as 17 positions, from the server's own forward kinematics
    const p = await rc.complete({ ...clipsRot, gap, steps: 1, output: 'positions', encoding: 'binary' }).collect();
    const fr = (from, cnt) => Array.from({ length: cnt }, (_, f) => Array.from({ length: 17 }, (_, j) => [0, 1, 2].map((k) => p.samples[0][(from + f) * 51 + j * 3 + k])));
    clipsPos = { clip_a: { frames: fr(0, p.layout[0]), rate: hello.rate }, clip_b: { frames: fr(p.layout[0] + p.layout[1], p.layout[2]), rate: hello.rate } };
  } else {
    const walk = (z0) => ({ frames: Array.from({ length: n }, (_, i) => Array.from({ length: 17 }, (_, j) => [0.1 * (j % 3), 0.1 * j, z0 + i * 0.02])), rate: hello.rate });
    clipsPos = { clip_a: walk(0), clip_b: walk(1) };
  }
  // positions and rotations interleaved request by request, so load drifting on a shared
  // machine hits both alike; medians and minima over the repetitions
  for (const steps of [20, 100]) {
    const base = { gap, steps, encoding: 'binary' };
    const pv = [], rv = [], ps = [], rs = [];
    for (let r = 0; r < reps; r++) {
      const sp = (rc ?? c).complete({ ...clipsPos, ...base, seed: r + 1 });
      ps.push((await sp.done).timings.first_frame_ms);
      pv.push(sp.timing.firstPositionMs);
      if (rig) {
        const sr = rc.complete({ ...clipsRot, ...base, seed: r + 1 });
        rs.push((await sr.done).timings.first_frame_ms);
        rv.push(sr.timing.firstRotationMs);
      }
    }
    const pm = median(pv), pmin = Math.min(...pv);
    out('first_frame', { path: 'positions', steps, gap, reps, median_ms: +pm.toFixed(1), min_ms: +pmin.toFixed(1), server_median_ms: +median(ps).toFixed(1), all_ms: pv.map((x) => +x.toFixed(1)), model: hello.model.name },
      `first position frame, ${steps} steps, gap ${gap}: median ${pm.toFixed(1)} ms, min ${pmin.toFixed(1)} over ${reps} (server's first_frame_ms median ${median(ps).toFixed(1)}); ${pv.map((x) => x.toFixed(0)).join(' ')}`);
    if (rig) {
      const rm = median(rv), rmin = Math.min(...rv);
      out('first_frame', { path: 'rotations', steps, gap, reps, median_ms: +rm.toFixed(1), min_ms: +rmin.toFixed(1), server_median_ms: +median(rs).toFixed(1), all_ms: rv.map((x) => +x.toFixed(1)), over_positions_median: +(rm / pm).toFixed(3), over_positions_min: +(rmin / pmin).toFixed(3), rig_joints: rig.joints.length },
        `first rotation frame, ${steps} steps, gap ${gap}, ${rig.joints.length}-joint rig: median ${rm.toFixed(1)} ms, min ${rmin.toFixed(1)} (server median ${median(rs).toFixed(1)}); over positions: median ${(100 * (rm / pm - 1)).toFixed(1)}%, min ${(100 * (rmin / pmin - 1)).toFixed(1)}%; ${rv.map((x) => x.toFixed(0)).join(' ')}`);
    } else {
      out('first_frame', { path: 'rotations', skipped: `server minor ${hello.minor}` }, `first rotation frame: skipped (the server speaks minor ${hello.minor}; rotations need minor 3)`);
    }
  }
  c.close();
  rc?.close();
}
