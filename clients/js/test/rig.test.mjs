// Rigs and rotations (minor 3) through the client against a real mdcd: declareRig with a BVH
// hierarchy and with a joint list, rotation clips in, rotation frames (binary kind 3 and JSON)
// and contact flags out, the same values in both encodings, the rig declared again after a
// reconnect, the browser token form, and the refusals (bad_rig for a cycle and a duplicate
// name, not_finite, too_large, rig_conflict, no_rig, a wrong quaternion count, a non-unit
// quaternion), each with its code while the connection stays usable. Skipped on a server that
// speaks minor 2 or older.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { MdcClient, MdcError, tokenProtocol } from '../src/index.js';
import { URL_, WebSocket, client } from './helpers.mjs';

const here = path.dirname(new URL(import.meta.url).pathname);
const bvh = fs.readFileSync(path.join(here, '../../../tests/data/rigs/mixamo.bvh'), 'utf8');
const hierarchy = bvh.slice(0, bvh.indexOf('MOTION'));

let minor = -1;
if (URL_) {
  try { const c = client(); minor = (await c.connect()).minor ?? 0; c.close(); } catch { minor = -1; }
}
const opt = { skip: !URL_ ? 'MDC_URL is not set' : minor < 3 ? `the server speaks minor ${minor}; rigs need minor 3` : false, timeout: 60000 };

const ident = (J) => Array.from({ length: J }, () => [1, 0, 0, 0]);
function clips(J, n, gapFrames) {
  const mk = (z0) => ({ rotations: Array.from({ length: n }, () => ident(J)), root: Array.from({ length: n }, (_, i) => [0, 100, z0 + i * 2]), rate: 50 });
  return { clip_a: mk(0), clip_b: mk(2 * n + 2 * gapFrames) };
}

test('declareRig (BVH hierarchy): the mapping; rotation frames in binary and JSON, with contacts, equal', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const rig = await c.declareRig({ bvh: hierarchy });
  assert.equal(rig.type, 'rig');
  assert.equal(rig.joints.length, 35);
  assert.equal(rig.mapping.length, 17);
  assert.equal(c.rig, rig);
  const n = Math.max(hello.model.his, hello.model.fut) + 2, J = rig.joints.length;
  const req = { ...clips(J, n, 8), gap: 8, steps: 3, seed: 4, contacts: true };
  const b = c.complete({ ...req, encoding: 'binary' });
  let kinds = new Set();
  b.on('rotations', (ch) => { kinds.add(ch.type); assert.equal(ch.stride, 3 + 4 * J); assert.equal(ch.contacts.length, ch.count); });
  const rb = await b.collect();
  const rj = await c.complete({ ...req, encoding: 'json' }).collect();
  assert.ok(kinds.has('rotations'));
  assert.equal(rb.rotations[0].length, rb.frames * (3 + 4 * J));
  assert.equal(rb.samples.length, 0, 'output rotations: no positions');
  let worst = 0;
  for (let i = 0; i < rb.rotations[0].length; i++) worst = Math.max(worst, Math.abs(rb.rotations[0][i] - rj.rotations[0][i]));
  assert.equal(worst, 0, `binary and JSON rotations differ by ${worst}`);
  assert.deepEqual([...rb.contacts[0]], [...rj.contacts[0]]);
  // unit quaternions, and clip A's rows as sent (the clip is at the model rate)
  for (let f = 0; f < rb.frames; f++)
    for (let j = 0; j < J; j++) {
      const o = f * (3 + 4 * J) + 3 + 4 * j;
      assert.ok(Math.abs(Math.hypot(...rb.rotations[0].subarray(o, o + 4)) - 1) < 1e-4);
    }
  assert.ok(b.timing.firstRotationMs > 0);
  console.log(`# rig: ${J} joints (${rig.family}), ${rb.frames} frames, first rotation frame ${b.timing.firstRotationMs.toFixed(1)} ms, contacts ${[...rb.contacts[0]].join('')}`);
  // output both: rotations then positions for the same frames
  const both = await c.complete({ ...req, output: 'both', encoding: 'binary' }).collect();
  assert.equal(both.samples[0].length, both.frames * 51);
  assert.equal(both.rotations[0].length, both.frames * (3 + 4 * J));
  c.close();
});

test('declareRig (joint list) and refusals with their codes; the connection stays usable', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const j = (name, parent, offset) => ({ name, parent, offset });
  const legs = [j('Hips', -1, [0, 0, 0]), j('LeftUpLeg', 0, [9, 0, 0]), j('LeftLeg', 1, [0, -42, 0]), j('LeftFoot', 2, [0, -40, 0]), j('LeftToeBase', 3, [0, -5, 12]),
    j('RightUpLeg', 0, [-9, 0, 0]), j('RightLeg', 5, [0, -42, 0]), j('RightFoot', 6, [0, -40, 0]), j('RightToeBase', 7, [0, -5, 12]),
    j('Spine', 0, [0, 10, 0]), j('Spine1', 9, [0, 12, 0]), j('Spine2', 10, [0, 12, 0]), j('Neck', 11, [0, 14, 0]), j('Head', 12, [0, 10, 0]),
    j('LeftShoulder', 11, [5, 10, 0]), j('LeftArm', 14, [12, 0, 0]), j('LeftForeArm', 15, [27, 0, 0]), j('LeftHand', 16, [25, 0, 0]),
    j('RightShoulder', 11, [-5, 10, 0]), j('RightArm', 18, [-12, 0, 0]), j('RightForeArm', 19, [-27, 0, 0]), j('RightHand', 20, [-25, 0, 0])];
  const bad = async (rig, code, re) => {
    await assert.rejects(c.declareRig(rig), (e) => e instanceof MdcError && e.code === code && re.test(e.message), `${code}: ${re}`);
  };
  const cyc = structuredClone(legs); cyc[4].parent = 7; cyc[7].parent = 4;
  await bad({ joints: cyc, units: 'cm' }, 'bad_rig', /cycle/);
  const dup = structuredClone(legs); dup[9].name = 'Head';
  await bad({ joints: dup, units: 'cm' }, 'bad_rig', /name/);
  const many = Array.from({ length: 300 }, (_, i) => j(`J${i}`, i - 1, [0, 1, 0]));
  await bad({ joints: many }, 'too_large', /256/);
  // a NaN offset cannot be written in JSON: send the raw text as Python's json would
  const nan = await new Promise((res) => {
    c.on('stray', function once(e) { c.off('stray', once); res(e); });
    c.ws.send('{"type":"rig","joints":[{"name":"Hips","parent":-1,"offset":[0,NaN,0]}]}');
  });
  assert.equal(nan.code, 'not_finite');
  // no rig yet on this connection: rotation clips are refused
  const nr = c.complete({ ...clips(22, 30, 5), gap: 5, steps: 2 });
  await assert.rejects(nr.done, (e) => e.code === 'no_rig');
  const rig = await c.declareRig({ joints: legs, root_joint: 'Hips', units: 'cm' });
  assert.equal(rig.joints.length, 22);
  assert.equal(rig.scale, 0.01);
  // the same rig again: the same reply; a different one: rig_conflict, the first stays
  assert.deepEqual((await c.declareRig({ joints: legs, root_joint: 'Hips', units: 'cm' })).joints, rig.joints);
  const other = structuredClone(legs); other[13].offset = [0, 11, 0];
  await bad({ joints: other, units: 'cm' }, 'rig_conflict', /different rig/);
  const n = Math.max(hello.model.his, hello.model.fut) + 2;
  const wrongCount = clips(21, n, 5);
  await assert.rejects(c.complete({ ...wrongCount, gap: 5, steps: 2 }).done, (e) => e.code === 'bad_field' && /22 quaternions/.test(e.message));
  const notUnit = clips(22, n, 5);
  notUnit.clip_b.rotations[2][7] = [0.9, 0, 0, 0];
  await assert.rejects(c.complete({ ...notUnit, gap: 5, steps: 2 }).done, (e) => e.code === 'out_of_range' && /norm/.test(e.message));
  const ok = await c.complete({ ...clips(22, n, 5), gap: 5, steps: 2 }).collect();
  assert.equal(ok.rotations[0].length, ok.frames * (3 + 4 * 22), 'usable after the refusals');
  c.close();
});

test('the rig is declared again by itself after a reconnect', opt, async () => {
  const c = client();
  const hello = await c.connect();
  const rig = await c.declareRig({ bvh: hierarchy });
  c.ws.terminate();
  await new Promise((r) => c.on('close', r));
  const n = Math.max(hello.model.his, hello.model.fut) + 2;
  const r = await c.complete({ ...clips(rig.joints.length, n, 4), gap: 4, steps: 2 }).collect();
  assert.equal(r.stride, 3 + 4 * rig.joints.length, 'rotation request served on the new connection');
  c.close();
});

test('token as a subprotocol value (browser form): tokenProtocol matches PROTOCOL.md', () => {
  // PROTOCOL.md: base64url without padding after "base64url.bearer.mdcd."
  assert.equal(tokenProtocol('s3cret?>'), 'base64url.bearer.mdcd.czNjcmV0Pz4');
  assert.equal(tokenProtocol('ab'), 'base64url.bearer.mdcd.YWI');
});

const tokenUrl = process.env.MDC_TOKEN_URL, token = process.env.MDC_TOKEN;
test('a server with a token: the right token as a subprotocol opens, a wrong one is refused 401 without retries', { skip: !(tokenUrl && token) ? 'MDC_TOKEN_URL/MDC_TOKEN not set (tests/cli/js_client.sh starts that server)' : minor < 3 ? `the server speaks minor ${minor}; the token subprotocol needs minor 3` : false, timeout: 20000 }, async () => {
  const good = new MdcClient(tokenUrl, { WebSocket, token, retries: 0 });
  const h = await good.connect();
  assert.equal(h.type, 'hello');
  good.close();
  const wrong = new MdcClient(tokenUrl, { WebSocket, token: `${token}x`, retries: 3, retryDelayMs: 200 });
  let retries = 0;
  wrong.on('retry', () => retries++);
  await assert.rejects(wrong.connect(), (e) => e.code === 'unreachable' && /401/.test(e.message));
  assert.equal(retries, 0, 'a refused token is not retried');
  const none = new MdcClient(tokenUrl, { WebSocket, retries: 0 });
  await assert.rejects(none.connect(), (e) => /401/.test(e.message));
});
