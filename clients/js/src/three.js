// three.js - mdcd rigs and three.js skeletons (PROTOCOL.md "Rigs and rotations", minor 3).
//
//   import { rigFromSkeleton, RigDriver } from 'mdcd-client/three';
//   const rig = rigFromSkeleton(mesh.skeleton, { units: 'm' });   // in a standing pose
//   const reply = await client.declareRig(rig);
//   const drv = new RigDriver(mesh.skeleton, reply);
//   const clipA = drv.record(n, (i) => mixer.setTime(i / 50), 50);   // a rotation clip
//   ... for each output frame f:  drv.apply(result.rotations[0], result.stride, f);
//
// The protocol's local rotation and offset are what three.js keeps in bone.quaternion and
// bone.position: world = parent world * T(position) * R(quaternion) (unit scale), and BVH
// composes the same way, so no conversion happens here except the quaternion order (the wire
// is w, x, y, z; three.js stores x, y, z, w). The rig's rest pose on the wire is every
// rotation the identity, which in most three.js rigs (glTF bind poses) does not stand upright,
// so the declaration also sends the skeleton's current pose as the reference `pose`: declare
// while the character stands.
//
// three.js is a peer dependency: nothing here imports it. Bones are used through
// bone.name, bone.parent, bone.position.{x,y,z,set} and bone.quaternion.{x,y,z,w,set}.

import { MdcError } from './errors.js';

const NAME_RE = /^[\x21-\x7e]{1,63}$/;

function bonesOf(skel) {
  const bones = Array.isArray(skel) ? skel : skel?.bones;
  if (!Array.isArray(bones) || !bones.length) throw new MdcError('bad_request', 'rigFromSkeleton: pass a THREE.Skeleton (or an array of bones) with at least one bone');
  return bones;
}

/**
 * A `rig` declaration (joints form) from a THREE.Skeleton in its current, standing pose.
 * @param {{bones: object[]} | object[]} skeleton
 * @param {{rootJoint?: string, units?: 'm'|'cm'|'mm'|'in', pose?: boolean}} [opts]
 *   rootJoint: the bone whose position is the clip's root translation (default: the root bone);
 *   pose: send the current pose as the reference pose (default true)
 */
export function rigFromSkeleton(skeleton, opts = {}) {
  const bones = bonesOf(skeleton);
  const index = new Map(bones.map((b, i) => [b, i]));
  const seen = new Map();
  const joints = bones.map((b, i) => {
    const name = b.name;
    if (typeof name !== 'string' || !NAME_RE.test(name) || /["\\{}]/.test(name))
      throw new MdcError('bad_request', `rigFromSkeleton: bone ${i} has the name '${String(name).slice(0, 40)}'; rig joint names are 1..63 printable ASCII characters without space, quotes, backslash or braces (rename the bone)`);
    if (seen.has(name)) throw new MdcError('bad_request', `rigFromSkeleton: bones ${seen.get(name)} and ${i} are both called '${name}'; rig joint names must be unique`);
    seen.set(name, i);
    const parent = index.has(b.parent) ? index.get(b.parent) : -1;
    const p = b.position;
    return { name, parent, offset: [p.x, p.y, p.z] };
  });
  const roots = joints.filter((j) => j.parent < 0);
  if (roots.length !== 1) throw new MdcError('bad_request', `rigFromSkeleton: ${roots.length} bones have no parent in the skeleton (${roots.slice(0, 4).map((j) => j.name).join(', ')}); a rig has exactly one root`);
  const rig = { joints };
  if (opts.rootJoint) {
    if (!seen.has(opts.rootJoint)) throw new MdcError('bad_request', `rigFromSkeleton: rootJoint '${opts.rootJoint}' is not a bone of the skeleton`);
    rig.root_joint = opts.rootJoint;
  }
  if (opts.units) rig.units = opts.units;
  if (opts.pose !== false) {
    const ri = opts.rootJoint ? seen.get(opts.rootJoint) : joints.indexOf(roots[0]);
    const rp = bones[ri].position;
    rig.pose = { rotations: bones.map((b) => { const q = b.quaternion; return [q.w, q.x, q.y, q.z]; }), root: [rp.x, rp.y, rp.z] };
  }
  return rig;
}

/** Applies rotation frames of the declared rig to a skeleton's bones, and records clips from it. */
export class RigDriver {
  /**
   * @param {{bones: object[]} | object[]} skeleton
   * @param {{joints: string[], root_joint: string}} rigReply the server's `rig` reply (or a
   *   declaration from rigFromSkeleton: its joints and root_joint are used the same way)
   */
  constructor(skeleton, rigReply) {
    const bones = bonesOf(skeleton);
    const byName = new Map(bones.map((b) => [b.name, b]));
    const names = (rigReply.joints ?? []).map((j) => (typeof j === 'string' ? j : j.name));
    const missing = names.filter((n) => !byName.has(n));
    if (missing.length) throw new MdcError('bad_request', `RigDriver: rig joints ${missing.slice(0, 5).join(', ')} are not bones of this skeleton`);
    this.bones = names.map((n) => byName.get(n));
    this.joints = names.length;
    this.stride = 3 + 4 * this.joints;
    const rootName = rigReply.root_joint ?? names[(rigReply.joints ?? []).findIndex((j) => (j.parent ?? j) === -1)] ?? names[0];
    this.root = byName.get(rootName) ?? this.bones[0];
  }

  /** The skeleton's current pose as one frame: {rotation: [[w,x,y,z] per joint], root: [x,y,z]}. */
  capture() {
    const rotation = this.bones.map((b) => { const q = b.quaternion; return [q.w, q.x, q.y, q.z]; });
    const p = this.root.position;
    return { rotation, root: [p.x, p.y, p.z] };
  }

  /**
   * A rotation clip of n frames at `rate`: pose(i) puts the skeleton in frame i's pose (e.g.
   * mixer.setTime(i / rate)), then the bones are read.
   */
  record(n, pose, rate) {
    const rotations = [], root = [];
    for (let i = 0; i < n; i++) {
      pose(i);
      const f = this.capture();
      rotations.push(f.rotation);
      root.push(f.root);
    }
    return { rotations, root, rate };
  }

  /**
   * Sets the bones to frame f of `data` (frames x stride floats: root x, y, z then w, x, y, z
   * per joint, as RotationsChunk.data and collect().rotations hold them). With t in (0, 1) it
   * blends towards frame f + 1 (normalised lerp on the shorter arc), for display rates above
   * the model's.
   */
  apply(data, stride, f, t = 0) {
    if (stride !== this.stride) throw new MdcError('bad_request', `RigDriver.apply: stride ${stride}, this rig needs ${this.stride} (3 + 4 x ${this.joints} joints)`);
    const n = Math.floor(data.length / stride);
    if (!(f >= 0 && f < n)) throw new MdcError('bad_request', `RigDriver.apply: frame ${f} is outside 0..${n - 1}`);
    const o = f * stride, o2 = f + 1 < n && t > 0 ? o + stride : -1;
    const lerp = (k) => (o2 < 0 ? data[o + k] : data[o + k] + (data[o2 + k] - data[o + k]) * t);
    this.root.position.set(lerp(0), lerp(1), lerp(2));
    for (let j = 0; j < this.joints; j++) {
      const a = o + 3 + 4 * j;
      let w = data[a], x = data[a + 1], y = data[a + 2], z = data[a + 3];
      if (o2 >= 0) {
        const b = o2 + 3 + 4 * j;
        const s = w * data[b] + x * data[b + 1] + y * data[b + 2] + z * data[b + 3] < 0 ? -1 : 1;
        w += (s * data[b] - w) * t; x += (s * data[b + 1] - x) * t; y += (s * data[b + 2] - y) * t; z += (s * data[b + 3] - z) * t;
        const len = Math.hypot(w, x, y, z) || 1;
        w /= len; x /= len; y /= len; z /= len;
      }
      this.bones[j].quaternion.set(x, y, z, w); // three.js order
    }
  }
}
