// Types of mdcd-client/three (three.js is a peer dependency; bones are used structurally).
import type { RigDeclaration, RigReply, RotationClip, Vec3 } from './index.js';

export interface BoneLike {
  name: string;
  parent: unknown;
  position: { x: number; y: number; z: number; set(x: number, y: number, z: number): unknown };
  quaternion: { x: number; y: number; z: number; w: number; set(x: number, y: number, z: number, w: number): unknown };
}
export type SkeletonLike = { bones: BoneLike[] } | BoneLike[];

/** A `rig` declaration (joints form) from a THREE.Skeleton in its current, standing pose. */
export declare function rigFromSkeleton(skeleton: SkeletonLike, opts?: { rootJoint?: string; units?: 'm' | 'cm' | 'mm' | 'in'; pose?: boolean }): RigDeclaration;

export declare class RigDriver {
  constructor(skeleton: SkeletonLike, rig: RigReply | RigDeclaration);
  /** bones in rig order */
  readonly bones: BoneLike[];
  readonly joints: number;
  /** 3 + 4 x joints */
  readonly stride: number;
  readonly root: BoneLike;
  capture(): { rotation: [number, number, number, number][]; root: Vec3 };
  record(n: number, pose: (i: number) => void, rate: number): RotationClip;
  /** frame f of frames x stride data (root + w, x, y, z per joint); t in [0, 1) blends to f + 1 */
  apply(data: Float32Array | ArrayLike<number>, stride: number, f: number, t?: number): void;
}
