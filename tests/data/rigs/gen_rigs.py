#!/usr/bin/env python3
"""Writes the synthetic rig files of tests/data/rigs (see README.md there).

Each file is one exporter family's naming and topology (joint names, nesting, extra helper
joints, units, up axis, channel order) on the same body: about 1.65 m, walking 1 m/s
for 40 frames with swinging legs and arms. Offsets and motion are ours; the names and the
way the joints nest are the family's conventions. The body is built in a canonical frame
(metres, +Y up, facing +Z, left +X) and written in the family's frame and units.

    python3 tests/data/rigs/gen_rigs.py        # rewrites the .bvh files next to this script
"""
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))

# Canonical bone offsets (metres), left side; the right side mirrors x.
HIP_Y = 0.99
LEG = {"hip": (0.09, -0.06, 0.0), "knee": (0.0, -0.43, 0.0), "ankle": (0.0, -0.42, 0.0),
       "toe": (0.0, -0.06, 0.13), "toe_end": (0.0, -0.02, 0.05)}
ARM = {"clav": (0.02, 0.0, 0.0), "shoulder": (0.15, 0.0, 0.0), "elbow": (0.28, 0.0, 0.0),
       "wrist": (0.26, 0.0, 0.0), "hand_end": (0.08, 0.0, 0.0)}


def node(name, off, kids=(), channels=3):
    return {"name": name, "off": off, "kids": list(kids), "ch": channels}


def end(off):
    return {"name": None, "off": off, "kids": [], "ch": 0}


def mirror(o, s):
    return (o[0] * s, o[1], o[2])


def leg(n, s, link=None, twist=None, toe_names=True):
    """n: dict role -> name for this side; s = +1 left, -1 right."""
    toe = node(n["toe"], mirror(LEG["toe"], s), [end(mirror(LEG["toe_end"], s))]) if toe_names \
        else node(n["toe"], mirror(LEG["toe"], s), [end(mirror(LEG["toe_end"], s))])
    ankle = node(n["ankle"], mirror(LEG["ankle"], s), [toe])
    knee_kids = [ankle]
    knee = node(n["knee"], mirror(LEG["knee"], s), knee_kids)
    hip_kids = [knee]
    if twist:
        hip_kids.append(node(twist, (0, -0.2, 0), [end((0, -0.05, 0))]))
    hip = node(n["hip"], mirror(LEG["hip"], s), hip_kids)
    if link:
        hip["off"] = mirror(LEG["hip"], s)
        return node(link, (0, 0, 0), [hip])
    return hip


def arm(n, s, chest_to_clav, fingers=None, twist=None, clav=True):
    hand_kids = []
    if fingers:
        for k, f in enumerate(fingers):
            z = 0.02 * (k - 1)
            hand_kids.append(node(f[0], mirror((0.09, 0, z), s),
                                  [node(f[1], mirror((0.04, 0, 0), s), [end(mirror((0.03, 0, 0), s))])]))
    else:
        hand_kids.append(end(mirror(ARM["hand_end"], s)))
    wrist = node(n["wrist"], mirror(ARM["wrist"], s), hand_kids)
    elbow = node(n["elbow"], mirror(ARM["elbow"], s), [wrist])
    sh_kids = [elbow]
    if twist:
        sh_kids.append(node(twist, mirror((0.12, 0, 0), s), [end(mirror((0.05, 0, 0), s))]))
    if clav:
        sh = node(n["shoulder"], mirror(ARM["shoulder"], s), sh_kids)
        return node(n["clav"], mirror(chest_to_clav, s), [sh])
    off = mirror((chest_to_clav[0] + ARM["shoulder"][0], chest_to_clav[1], chest_to_clav[2]), s)
    return node(n["shoulder"], off, sh_kids)


def side_names(tmpl, side):
    return {k: v.format(S=side) for k, v in tmpl.items()}


def body(f):
    """f: a family description (see FAMILIES)."""
    L = f.get("sides", ("Left", "Right"))
    legs = [leg(side_names(f["leg"], L[i]), (1, -1)[i], link=f.get("leg_link", "").format(S=L[i], s=L[i][0]) or None,
                twist=(f.get("leg_twist") or "").format(S=L[i]) or None) for i in range(2)]
    chest_to_clav = (0.03, 0.02, 0.0)
    arms = [arm(side_names(f["arm"], L[i]), (1, -1)[i], chest_to_clav,
                fingers=[(a.format(S=L[i], s=L[i][0]), b.format(S=L[i], s=L[i][0])) for a, b in f.get("fingers", [])] or None,
                twist=(f.get("arm_twist") or "").format(S=L[i]) or None,
                clav=f.get("clav", True)) for i in range(2)]
    # Spine: pelvis -> spine joints (sum 0.40 m) -> neck -> head.
    spine = f["spine"]
    seg = 0.40 / len(spine)
    head_kids = []
    if f.get("eyes"):
        for i in range(2):
            head_kids.append(node(f["eyes"].format(S=L[i]), mirror((0.03, 0.08, 0.08), (1, -1)[i]),
                                  [end((0, 0, 0.02))]))
    top = f.get("headtop")
    if top:
        head_kids.append(node(top, (0, 0.17, 0), [end((0, 0.02, 0))]))
    elif f.get("head_end", True):
        head_kids.append(end((0, 0.17, 0)))
    head = node(f["head"], (0, 0.11, 0.01), head_kids)
    necks = f["neck"]
    neck = head
    for i, nn in enumerate(reversed(necks)):
        neck = node(nn, (0, 0.05 if i == 0 and len(necks) > 1 else 0.04, 0), [neck])
    if len(necks) > 0:
        neck["off"] = (0, seg * 0.5, 0)
    chest = node(spine[-1], (0, seg, 0), [neck] + ([] if f.get("no_arms") else arms))
    cur = chest
    for nm in reversed(spine[:-1]):
        cur = node(nm, (0, seg, 0), [cur])
    spine_root = cur
    spine_root["off"] = (0, 0.06, 0) if not f.get("spine_link") else (0, 0, 0)
    hips_kids = legs + [spine_root]
    if f.get("hips_order") == "spine_first":
        hips_kids = [spine_root] + legs
    hips = node(f["hips"], (0, 0, 0), hips_kids, channels=6)
    root = hips
    if f.get("root"):
        root = node(f["root"], (0, 0, 0), [hips] + [node(n, (0.1, 0, 0), [end((0, 0, 0.05))]) for n in f.get("ik", [])],
                    channels=6)
        hips["ch"] = 6
    return root


ROT = {"ZXY": ("Z", "X", "Y"), "ZYX": ("Z", "Y", "X"), "XYZ": ("X", "Y", "Z"), "YXZ": ("Y", "X", "Z")}


def euler_from_x(theta_deg, order):
    # A rotation about X only: every order gives (0, theta, 0) with theta on the X channel.
    return {a: (theta_deg if a == "X" else 0.0) for a in ROT[order]}


def write(path, f, frames=40):
    scale = f["scale"]  # metres -> file units
    zup = f.get("up") == "z"
    mirrored = f.get("mirrored", False)
    order = f.get("order", "ZXY")
    rest_pose_frame = f.get("tpose_frame", False)
    yaw = f.get("yaw", 0.0)  # degrees, about up, of the whole clip
    dt = f.get("frame_time", "0.0333333")
    tree = body(f)
    lying = f.get("rest_lying", False)  # rest pose along +X; the root rotation stands it up

    def rest_rot(o):
        # Rz(-90 deg): canonical up (+Y) becomes +X, so the rest pose lies along +X.
        return (o[1], -o[0], o[2]) if lying else o

    def to_file(o):
        x, y, z = o
        if mirrored:
            x = -x
        if zup:
            x, y, z = x, -z, y
        return (x * scale, y * scale, z * scale)

    lines = ["HIERARCHY"]
    chans = []  # (node, kind)

    def emit(n, depth, is_root=False):
        pad = "\t" * depth
        if n["name"] is None:
            lines.append(pad + "End Site")
            lines.append(pad + "{")
            o = to_file(rest_rot(n["off"]))
            lines.append(pad + "\tOFFSET %.5f %.5f %.5f" % o)
            lines.append(pad + "}")
            return
        lines.append(pad + ("ROOT " if is_root else "JOINT ") + n["name"])
        lines.append(pad + "{")
        o = to_file(rest_rot(n["off"]))
        lines.append(pad + "\tOFFSET %.5f %.5f %.5f" % o)
        rot = ["%srotation" % a for a in ROT[order]]
        if n["ch"] == 6:
            lines.append(pad + "\tCHANNELS 6 Xposition Yposition Zposition " + " ".join(rot))
        else:
            lines.append(pad + "\tCHANNELS 3 " + " ".join(rot))
        chans.append(n)
        for k in n["kids"]:
            emit(k, depth + 1)
        lines.append(pad + "}")

    emit(tree, 0, True)
    lines.append("MOTION")
    nf = frames + (2 if rest_pose_frame else 0)
    lines.append("Frames: %d" % nf)
    lines.append("Frame Time: %s" % dt)
    roles = f["roles"]  # joint name -> role for the motion
    up_axis = "Z" if zup else "Y"
    rows = []
    for fr in range(nf):
        k = fr - (2 if rest_pose_frame else 0)
        t = max(k, 0) * float(dt)
        ph = 2 * math.pi * 1.0 * t
        vals = []
        for n in chans:
            role = roles.get(n["name"], "")
            side = 1 if role.endswith("_l") else -1 if role.endswith("_r") else 0
            th = 0.0
            if role.startswith("thigh"):
                th = -25 * math.sin(ph) * side
            elif role.startswith("knee"):
                th = 20 + 20 * math.sin(ph + (0 if side > 0 else math.pi))
            elif role.startswith("upperarm"):
                th = 15 * math.sin(ph) * side
            if fr < (2 if rest_pose_frame else 0) or lying:
                th = 0.0
            rot = euler_from_x(th, order)
            if mirrored:
                # A reflection of x keeps rotations about X; about Y and Z they change sign.
                pass
            if n["ch"] == 6:
                if n is tree or roles.get(n["name"]) == "hips":
                    if n is tree and f.get("root"):
                        p = (0.0, 0.0, 0.0)
                    else:
                        fwd = t * 1.0
                        yr = math.radians(yaw)
                        p = (fwd * math.sin(yr), HIP_Y + 0.01 * math.cos(2 * ph), fwd * math.cos(yr))
                        if f.get("root"):
                            p = p
                    pf = to_file(p)
                    if fr < (2 if rest_pose_frame else 0):
                        pf = to_file((0.3 * fr, HIP_Y, 0.0))
                    vals += [pf[0], pf[1], pf[2]]
                    yv = yaw * (-1 if mirrored else 1)
                    for a in ROT[order]:
                        if lying and a == "Z":
                            vals.append(90.0)  # Rz(+90) undoes the rest pose's Rz(-90)
                        elif a == up_axis:
                            vals.append(yv if not (n is tree and f.get("root")) else 0.0)
                        elif a == "X":
                            vals.append(rot["X"])
                        else:
                            vals.append(0.0)
                    continue
                else:
                    pf = to_file(n["off"])
                    vals += [pf[0], pf[1], pf[2]]
            for a in ROT[order]:
                vals.append(rot[a])
        rows.append(" ".join("%.4f" % v for v in vals))
    lines += rows
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def roles_for(f):
    r = {f["hips"]: "hips"}
    L = f.get("sides", ("Left", "Right"))
    for i, sfx in enumerate(("_l", "_r")):
        r[f["leg"]["hip"].format(S=L[i])] = "thigh" + sfx
        r[f["leg"]["knee"].format(S=L[i])] = "knee" + sfx
        r[f["arm"]["shoulder"].format(S=L[i])] = "upperarm" + sfx
    return r


LEG_MIXAMO = {"hip": "{S}UpLeg", "knee": "{S}Leg", "ankle": "{S}Foot", "toe": "{S}ToeBase"}
ARM_MIXAMO = {"clav": "{S}Shoulder", "shoulder": "{S}Arm", "elbow": "{S}ForeArm", "wrist": "{S}Hand"}


def mixamo():
    p = "mixamorig:"
    return {"hips": p + "Hips", "spine": [p + "Spine", p + "Spine1", p + "Spine2"], "neck": [p + "Neck"],
            "head": p + "Head", "headtop": p + "HeadTop_End",
            "leg": {k: p + v for k, v in LEG_MIXAMO.items()}, "arm": {k: p + v for k, v in ARM_MIXAMO.items()},
            "fingers": [(p + "{S}HandIndex1", p + "{S}HandIndex2"), (p + "{S}HandMiddle1", p + "{S}HandMiddle2"),
                        (p + "{S}HandThumb1", p + "{S}HandThumb2")],
            "scale": 100, "hips_order": "spine_first"}


FAMILIES = {
    "mixamo": mixamo(),
    "cmu_motionbuilder": {
        "hips": "Hips", "spine": ["LowerBack", "Spine", "Spine1"], "neck": ["Neck", "Neck1"], "head": "Head",
        "leg": LEG_MIXAMO, "leg_link": "{s}HipJoint", "sides": ("Left", "Right"),
        "arm": ARM_MIXAMO, "fingers": [("{S}FingerBase", "{S}HandIndex1"), ("{s}Thumb", "{s}Thumb_")],
        "scale": 1 / 0.056444, "order": "ZYX", "tpose_frame": True, "frame_time": ".0083333"},
    "cmu_3dsmax": {
        "hips": "Hips", "spine": ["Chest", "Chest2"], "neck": ["Neck"], "head": "Head",
        "leg": {"hip": "{S}Hip", "knee": "{S}Knee", "ankle": "{S}Ankle", "toe": "{S}Toe"},
        "arm": {"clav": "{S}Collar", "shoulder": "{S}Shoulder", "elbow": "{S}Elbow", "wrist": "{S}Wrist"},
        "scale": 100, "order": "ZYX", "tpose_frame": True, "frame_time": "0.0083333"},
    "lafan1": {
        "hips": "Hips", "spine": ["Spine", "Spine1", "Spine2"], "neck": ["Neck"], "head": "Head",
        "leg": {"hip": "{S}UpLeg", "knee": "{S}Leg", "ankle": "{S}Foot", "toe": "{S}Toe"},
        "arm": ARM_MIXAMO, "scale": 100, "order": "ZYX", "yaw": 90},
    "sfu": {
        "hips": "Hips", "spine": ["Spine", "Spine1"], "neck": ["Neck"], "head": "Head",
        "leg": LEG_MIXAMO, "arm": ARM_MIXAMO, "scale": 1 / 0.0254, "order": "ZXY", "frame_time": "0.008333"},
    "rokoko": {
        "hips": "Hips", "spine": ["Spine1", "Spine2", "Spine3", "Spine4"], "neck": ["Neck"], "head": "Head",
        "leg": {"hip": "{S}Thigh", "knee": "{S}Shin", "ankle": "{S}Foot", "toe": "{S}Toe"},
        "arm": ARM_MIXAMO, "scale": 100, "frame_time": "0.0333330"},
    "perception_neuron": {
        "hips": "Hips", "spine": ["Spine", "Spine1", "Spine2", "Spine3"], "neck": ["Neck"], "head": "Head",
        "leg": LEG_MIXAMO, "arm": ARM_MIXAMO,
        "fingers": [("{S}HandThumb1", "{S}HandThumb2"), ("{S}InHandIndex", "{S}HandIndex1")],
        "scale": 100, "order": "YXZ", "yaw": -120},
    "optitrack_motive": {
        "hips": "Hip", "spine": ["Ab", "Chest"], "neck": ["Neck"], "head": "Head",
        "leg": {"hip": "{S}Thigh", "knee": "{S}Shin", "ankle": "{S}Foot", "toe": "{S}Toe"},
        "arm": {"clav": "{S}Shoulder", "shoulder": "{S}UArm", "elbow": "{S}FArm", "wrist": "{S}Hand"},
        "sides": ("L", "R"), "scale": 1, "order": "YXZ", "frame_time": "0.008333"},
    "xsens_mvn": {
        "hips": "Pelvis", "spine": ["L5", "L3", "T12", "T8"], "neck": ["Neck"], "head": "Head",
        "leg": {"hip": "{S}UpperLeg", "knee": "{S}LowerLeg", "ankle": "{S}Foot", "toe": "{S}Toe"},
        "arm": {"clav": "{S}Shoulder", "shoulder": "{S}UpperArm", "elbow": "{S}ForeArm", "wrist": "{S}Hand"},
        "scale": 100, "up": "z", "frame_time": "0.016667"},
    "vrm_vroid": {
        "hips": "J_Bip_C_Hips", "spine": ["J_Bip_C_Spine", "J_Bip_C_Chest", "J_Bip_C_UpperChest"],
        "neck": ["J_Bip_C_Neck"], "head": "J_Bip_C_Head", "sides": ("L", "R"),
        "leg": {"hip": "J_Bip_{S}_UpperLeg", "knee": "J_Bip_{S}_LowerLeg", "ankle": "J_Bip_{S}_Foot",
                "toe": "J_Bip_{S}_ToeBase"},
        "arm": {"clav": "J_Bip_{S}_Shoulder", "shoulder": "J_Bip_{S}_UpperArm", "elbow": "J_Bip_{S}_LowerArm",
                "wrist": "J_Bip_{S}_Hand"}, "scale": 1},
    "unity_humanoid": {
        "hips": "Hips", "spine": ["Spine", "Chest", "UpperChest"], "neck": ["Neck"], "head": "Head",
        "leg": {"hip": "{S}UpperLeg", "knee": "{S}LowerLeg", "ankle": "{S}Foot", "toe": "{S}Toes"},
        "arm": {"clav": "{S}Shoulder", "shoulder": "{S}UpperArm", "elbow": "{S}LowerArm", "wrist": "{S}Hand"},
        "scale": 1, "mirrored": True, "yaw": 180},
    "unreal_mannequin": {
        "root": "root", "ik": ["ik_foot_root", "ik_hand_root"],
        "hips": "pelvis", "spine": ["spine_01", "spine_02", "spine_03"], "neck": ["neck_01"], "head": "head",
        "sides": ("l", "r"),
        "leg": {"hip": "thigh_{S}", "knee": "calf_{S}", "ankle": "foot_{S}", "toe": "ball_{S}"},
        "leg_twist": "thigh_twist_01_{S}", "arm_twist": "upperarm_twist_01_{S}",
        "arm": {"clav": "clavicle_{S}", "shoulder": "upperarm_{S}", "elbow": "lowerarm_{S}", "wrist": "hand_{S}"},
        "fingers": [("index_01_{S}", "index_02_{S}"), ("thumb_01_{S}", "thumb_02_{S}")],
        "scale": 100, "up": "z"},
    "blender_rigify_like": {
        "hips": "hips", "spine": ["spine", "chest"], "neck": ["neck"], "head": "head",
        "sides": ("L", "R"),
        "leg": {"hip": "thigh.{S}", "knee": "shin.{S}", "ankle": "foot.{S}", "toe": "toe.{S}"},
        "arm": {"clav": "shoulder.{S}", "shoulder": "upper_arm.{S}", "elbow": "forearm.{S}", "wrist": "hand.{S}"},
        "scale": 1, "up": "z", "yaw": 30},
    "lying_rest": {
        "hips": "Hips", "spine": ["Spine", "Spine1", "Spine2"], "neck": ["Neck"], "head": "Head",
        "leg": {"hip": "{S}UpLeg", "knee": "{S}Leg", "ankle": "{S}Foot", "toe": "{S}Toe"},
        "arm": ARM_MIXAMO, "scale": 100, "rest_lying": True},
    "unnamed_topology": {
        "hips": "j00", "spine": ["j09", "j10", "j11"], "neck": ["j12"], "head": "j13",
        "sides": ("a", "b"),
        "leg": {"hip": "j01{S}", "knee": "j02{S}", "ankle": "j03{S}", "toe": "j04{S}"},
        "arm": {"clav": "j05{S}", "shoulder": "j06{S}", "elbow": "j07{S}", "wrist": "j08{S}"},
        "scale": 1000, "yaw": 45, "frame_time": "0.04"},
}


def main():
    for name, f in FAMILIES.items():
        f["roles"] = roles_for(f)
        write(os.path.join(HERE, name + ".bvh"), f)
    # Bad input: a four-legged creature (no arms) and a torso without legs.
    bad = {
        "hips": "Hips", "spine": ["Spine", "Spine1"], "neck": ["Neck"], "head": "Head",
        "leg": LEG_MIXAMO, "arm": ARM_MIXAMO, "no_arms": True, "scale": 100}
    bad["roles"] = roles_for(bad)
    write(os.path.join(HERE, "bad_no_arms.bvh"), bad, frames=5)
    write_torso(os.path.join(HERE, "bad_no_legs.bvh"))
    write_snake(os.path.join(HERE, "bad_snake.bvh"))


def write_snake(path):
    lines = ["HIERARCHY", "ROOT seg00", "{", "\tOFFSET 0 0 0",
             "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for i in range(1, 12):
        pad = "\t" * i
        lines += [pad + "JOINT seg%02d" % i, pad + "{", pad + "\tOFFSET 0 0 10",
                  pad + "\tCHANNELS 3 Zrotation Xrotation Yrotation"]
    pad = "\t" * 12
    lines += [pad + "End Site", pad + "{", pad + "\tOFFSET 0 0 5", pad + "}"]
    for i in range(11, -1, -1):
        lines.append("\t" * i + "}")
    lines += ["MOTION", "Frames: 2", "Frame Time: 0.0333333"]
    lines += [" ".join(["0"] * (6 + 33))] * 2
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def write_torso(path):
    lines = """HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tJOINT Chest
\t\t{
\t\t\tOFFSET 0 25 0
\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\tJOINT Neck
\t\t\t{
\t\t\t\tOFFSET 0 15 0
\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\t\tJOINT Head
\t\t\t\t{
\t\t\t\t\tOFFSET 0 10 0
\t\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\t\t\tEnd Site
\t\t\t\t\t{
\t\t\t\t\t\tOFFSET 0 17 0
\t\t\t\t\t}
\t\t\t\t}
\t\t\t}
"""
    for s, x in (("Left", 1), ("Right", -1)):
        lines += """\t\t\tJOINT {S}Shoulder
\t\t\t{{
\t\t\t\tOFFSET {a} 12 0
\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\t\tJOINT {S}Arm
\t\t\t\t{{
\t\t\t\t\tOFFSET {b} 0 0
\t\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\t\t\tJOINT {S}ForeArm
\t\t\t\t\t{{
\t\t\t\t\t\tOFFSET {c} 0 0
\t\t\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\t\t\t\tJOINT {S}Hand
\t\t\t\t\t\t{{
\t\t\t\t\t\t\tOFFSET {d} 0 0
\t\t\t\t\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\t\t\t\t\t\tEnd Site
\t\t\t\t\t\t\t{{
\t\t\t\t\t\t\t\tOFFSET {e} 0 0
\t\t\t\t\t\t\t}}
\t\t\t\t\t\t}}
\t\t\t\t\t}}
\t\t\t\t}}
\t\t\t}}
""".format(S=s, a=3 * x, b=15 * x, c=28 * x, d=26 * x, e=8 * x)
    lines += "\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0333333\n"
    n = 6 + 3 * 4 + 2 * 3 * 4
    lines += (" ".join(["0"] * n) + "\n") * 2
    with open(path, "w") as fh:
        fh.write(lines)


if __name__ == "__main__":
    main()
