// joints.js - the 17-joint Human3.6M skeleton of the protocol (proto/PROTOCOL.md, "clip").
export const JOINTS = Object.freeze(['pelvis', 'r_hip', 'r_knee', 'r_ankle', 'l_hip', 'l_knee',
  'l_ankle', 'spine', 'thorax', 'neck', 'head', 'l_shoulder', 'l_elbow', 'l_wrist', 'r_shoulder',
  'r_elbow', 'r_wrist']);
export const PARENTS = Object.freeze([-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 9, 8, 11, 12, 8, 14, 15]);
