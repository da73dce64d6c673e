#!/usr/bin/env python3
"""Converts VideoPose3D's Human3.6M file data_3d_h36m.npz into motion CSV files for mdc train.

    /usr/bin/python3 scripts/h36m_to_csv.py data_3d_h36m.npz OUT
    mdc train --config paper --data OUT/train --val-data OUT/val --out run

Why a converter: the npz stores `positions_3d` as a pickled Python dict
{subject: {action: (frames, 32, 3) float32}} (as VideoPose3D's prepare_data_h36m.py
writes it), which only Python's pickle can read; a C reader would have to implement pickle.
This script needs numpy only and writes the format core/motion.h reads (.csv):

    frame,time,pelvis_x,pelvis_y,pelvis_z,r_hip_x,...   one row per frame, metres

What it does, per (subject, action):
  - keeps the 17 joints HumanMAC keeps, in their order (32-joint indices
    0,1,2,3,6,7,8,12,13,14,15,17,18,19,25,26,27), which is the mdcd 17-joint layout;
  - converts Human3.6M's world frame (Z up) to mdcd's (+Y up, right-handed):
    (x, y, z) -> (x, z, -y);
  - writes OUT/train/S<n>/<action>.csv for S1, S5, S6, S7, S8 and OUT/val/S<n>/<action>.csv
    for S9, S11 (the split of reference section 5), at 50 Hz (the native rate; the time
    column is frame / 50).
Positions are already metres in the npz (divided by 1000 by VideoPose3D). HumanMAC's root
handling (root-relative joints) happens in the dataset, not here: the pelvis keeps its global
trajectory, which the 51-feature layout uses.
"""

import os
import sys

import numpy as np

KEEP = [0, 1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27]
NAMES = ["pelvis", "r_hip", "r_knee", "r_ankle", "l_hip", "l_knee", "l_ankle", "spine",
         "thorax", "neck", "head", "l_shoulder", "l_elbow", "l_wrist", "r_shoulder",
         "r_elbow", "r_wrist"]
TRAIN = {"S1", "S5", "S6", "S7", "S8"}
VAL = {"S9", "S11"}
RATE = 50.0


def convert(pos):
    """(frames, 32, 3) Z-up -> (frames, 17, 3) Y-up."""
    p = np.asarray(pos, dtype=np.float64)[:, KEEP, :]
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


def write_csv(path, p):
    header = "frame,time," + ",".join(f"{n}_{a}" for n in NAMES for a in "xyz")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(header + "\n")
        for i, frame in enumerate(p):
            f.write(f"{i},{i / RATE:.10g}," + ",".join(f"{v:.9g}" for v in frame.reshape(-1)) + "\n")
    os.replace(tmp, path)


def main():
    if len(sys.argv) != 3:
        sys.stderr.write(__doc__.split("\n\n")[1] + "\n")
        sys.exit(2)
    src, out = sys.argv[1], sys.argv[2]
    data = np.load(src, allow_pickle=True)["positions_3d"].item()
    n = 0
    for subject in sorted(data):
        side = "train" if subject in TRAIN else "val" if subject in VAL else None
        if side is None:
            print(f"skipping subject {subject} (not in the standard split)")
            continue
        d = os.path.join(out, side, subject)
        os.makedirs(d, exist_ok=True)
        for action in sorted(data[subject]):
            p = convert(data[subject][action])
            if not np.all(np.isfinite(p)):
                raise SystemExit(f"{subject}/{action}: non-finite positions")
            write_csv(os.path.join(d, action.replace("/", "_") + ".csv"), p)
            n += 1
    print(f"wrote {n} clips under {out}/train and {out}/val")


if __name__ == "__main__":
    main()
