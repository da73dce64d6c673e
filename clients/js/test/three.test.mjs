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
