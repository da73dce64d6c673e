// The three.js helper with real three.js bones (the vendored build when present, else skipped):
// a skeleton's rig declaration (names, parents, offsets, the standing pose), recording a clip,
// applying frames (wire order w, x, y, z into three.js's x, y, z, w), blending, refusals.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { rigFromSkeleton, RigDriver } from '../src/three.js';

const vend = path.resolve(path.dirname(new URL(import.meta.url).pathname), '../../web/vendor/three/three.module.js');
const have = fs.existsSync(vend);
const T = have ? await import(vend) : null;

function skeleton() {
  const hips = new T.Bone(); hips.name = 'Hips'; hips.position.set(0, 0.9, 0);
  const spine = new T.Bone(); spine.name = 'Spine'; spine.position.set(0, 0.1, 0);
  const leg = new T.Bone(); leg.name = 'LeftUpLeg'; leg.position.set(0.1, -0.05, 0);
  leg.quaternion.setFromAxisAngle(new T.Vector3(0, 0, 1), 0.3);
  hips.add(spine, leg);
  return new T.Skeleton([hips, spine, leg]);
}

test('rigFromSkeleton: joints, parents, offsets and the current pose', { skip: have ? false : 'three.js is not vendored (bash scripts/fetch-web-deps.sh)' }, () => {
  const sk = skeleton();
  const rig = rigFromSkeleton(sk, { units: 'm' });
  assert.deepEqual(rig.joints.map((j) => [j.name, j.parent]), [['Hips', -1], ['Spine', 0], ['LeftUpLeg', 0]]);
  assert.deepEqual(rig.joints[2].offset.map((v) => +v.toFixed(6)), [0.1, -0.05, 0]);
  assert.equal(rig.units, 'm');
  const q = rig.pose.rotations[2];
  assert.ok(Math.abs(q[0] - Math.cos(0.15)) < 1e-6 && Math.abs(q[3] - Math.sin(0.15)) < 1e-6, `w first: ${q}`);
  assert.deepEqual(rig.pose.root, [0, 0.9, 0]);
  JSON.stringify(rig); // plain data
  sk.bones[1].name = 'Left Leg';
  assert.throws(() => rigFromSkeleton(sk), (e) => e.code === 'bad_request' && /bone 1/.test(e.message));
  sk.bones[1].name = 'Hips';
  assert.throws(() => rigFromSkeleton(sk), (e) => /both called 'Hips'/.test(e.message));
  assert.throws(() => rigFromSkeleton(sk.bones.slice(1)), (e) => /2 bones have no parent/.test(e.message));
});

test('RigDriver: record, apply, blend, in the rig reply order', { skip: have ? false : 'three.js is not vendored' }, () => {
  const sk = skeleton();
  // a reply that orders the joints differently from the skeleton
  const drv = new RigDriver(sk, { joints: ['Hips', 'LeftUpLeg', 'Spine'], root_joint: 'Hips' });
  assert.equal(drv.stride, 15);
  const clip = drv.record(3, (i) => { sk.bones[0].position.z = i * 0.02; }, 50);
  assert.deepEqual(clip.root.map((r) => +r[2].toFixed(6)), [0, 0.02, 0.04]);
  assert.equal(clip.rotations[0].length, 3);
  const data = new Float32Array(2 * 15);
  const a = Math.SQRT1_2;
  data.set([1, 2, 3, 1, 0, 0, 0, a, 0, a, 0, 1, 0, 0, 0], 0);        // frame 0: LeftUpLeg 90 deg about +Y
  data.set([3, 2, 1, 1, 0, 0, 0, 1, 0, 0, 0, a, a, 0, 0], 15);       // frame 1: Spine 90 deg about +X
  drv.apply(data, 15, 0);
  assert.deepEqual(sk.bones[0].position.toArray(), [1, 2, 3]);
  const v = new T.Vector3(0, 0, 1).applyQuaternion(sk.bones[2].quaternion);
  assert.ok(v.distanceTo(new T.Vector3(1, 0, 0)) < 1e-6, `LeftUpLeg turned +Z to +X: ${v.toArray()}`);
  drv.apply(data, 15, 0, 0.5);
  assert.deepEqual(sk.bones[0].position.toArray(), [2, 2, 2]);
  const half = sk.bones[2].quaternion; // halfway back to identity: 45 deg about +Y
  assert.ok(Math.abs(2 * Math.acos(half.w) - Math.PI / 4) < 1e-6, `blend: ${half.toArray()}`);
  assert.throws(() => drv.apply(data, 11, 0), (e) => /stride 11/.test(e.message));
  assert.throws(() => drv.apply(data, 15, 2), (e) => /frame 2/.test(e.message));
  assert.throws(() => new RigDriver(sk, { joints: ['Hips', 'Tail'] }), (e) => /Tail/.test(e.message));
});

// docs/INTEGRATION.md section 2, end to end in Node: a three.js skeleton declared as the rig,
// clips recorded from it, the transition applied back to its bones.
import WebSocket from 'ws';
import { MdcClient } from '../src/index.js';
const url = process.env.MDC_URL;
let minor = -1;
if (url && have) { try { const c = new MdcClient(url, { WebSocket, retries: 0 }); minor = (await c.connect()).minor; c.close(); } catch { /* below */ } }
test('INTEGRATION.md: skeleton -> declareRig -> record -> complete -> apply', { skip: !have ? 'three.js is not vendored' : !url ? 'MDC_URL is not set' : minor < 3 ? `server minor ${minor}; rigs need minor 3` : false, timeout: 60000 }, async () => {
  const J = [['Hips', -1, [0, 0.95, 0]], ['LeftUpLeg', 0, [0.09, 0, 0]], ['LeftLeg', 1, [0, -0.42, 0]], ['LeftFoot', 2, [0, -0.4, 0]], ['LeftToeBase', 3, [0, -0.05, 0.12]],
    ['RightUpLeg', 0, [-0.09, 0, 0]], ['RightLeg', 5, [0, -0.42, 0]], ['RightFoot', 6, [0, -0.4, 0]], ['RightToeBase', 7, [0, -0.05, 0.12]],
    ['Spine', 0, [0, 0.1, 0]], ['Spine1', 9, [0, 0.12, 0]], ['Spine2', 10, [0, 0.12, 0]], ['Neck', 11, [0, 0.14, 0]], ['Head', 12, [0, 0.1, 0]],
    ['LeftShoulder', 11, [0.05, 0.1, 0]], ['LeftArm', 14, [0.12, 0, 0]], ['LeftForeArm', 15, [0.27, 0, 0]], ['LeftHand', 16, [0.25, 0, 0]],
    ['RightShoulder', 11, [-0.05, 0.1, 0]], ['RightArm', 18, [-0.12, 0, 0]], ['RightForeArm', 19, [-0.27, 0, 0]], ['RightHand', 20, [-0.25, 0, 0]]];
  const bones = J.map(([n, , o]) => { const b = new T.Bone(); b.name = n; b.position.set(...o); return b; });
  J.forEach(([, p], i) => { if (p >= 0) bones[p].add(bones[i]); });
  const skeleton = new T.Skeleton(bones);
  const client = new MdcClient(url, { WebSocket });
  const { rate, model } = await client.connect();
  const rig = await client.declareRig(rigFromSkeleton(skeleton, { units: 'm' }));
  const drv = new RigDriver(skeleton, rig);
  const swing = (t, amp) => { bones[1].quaternion.setFromAxisAngle(new T.Vector3(1, 0, 0), amp * Math.sin(6 * t)); bones[5].quaternion.setFromAxisAngle(new T.Vector3(1, 0, 0), -amp * Math.sin(6 * t)); bones[0].position.z = 1.2 * t; };
  const clip_a = drv.record(model.his + 2, (i) => swing(i / rate, 0.4), rate);
  const clip_b = drv.record(model.fut + 2, (i) => { swing(2 + i / rate, 0.7); bones[0].position.z += 1; }, rate);
  const out = await client.complete({ clip_a, clip_b, gap: 20, steps: 4, encoding: 'binary' }).collect();
  assert.equal(out.rotations[0].length, out.frames * drv.stride);
  // the first output frame is clip A's row layout[0] frames before its end, applied to the bones
  drv.apply(out.rotations[0], out.stride, 0);
  const a0 = clip_a.rotations[clip_a.rotations.length - out.layout[0]][1];
  const q = bones[1].quaternion;
  const dot = Math.abs(q.w * a0[0] + q.x * a0[1] + q.y * a0[2] + q.z * a0[3]);
  assert.ok(dot > 0.99999, `LeftUpLeg at output frame 0 is clip A's rotation (|dot| ${dot})`);
  drv.apply(out.rotations[0], out.stride, out.layout[0] + 10);
  assert.ok(bones[0].position.z > 0, 'the root moved on');
  client.close();
});
