/*
 * rigmap.c - automatic mapping of a humanoid BVH skeleton onto the 17 joints
 * (mdc_skelmap_auto in skelmap.h), and the per-process cache that lets mdc_skelmap_detect
 * fall back to it.
 *
 * Design. The result is an ordinary mdc_skelmap_t (joint / lerp / offset rules, scale, axes,
 * drop, translation), so everything downstream works on it exactly as on a hand-written
 * table, and `mdc convert --print-skeleton` style tooling can show it. It is built in four
 * steps, each stated in the explanation:
 *
 *   1. Names. Each joint name (namespace "mixamorig:" etc. removed) gets a side (Left/Right,
 *      _l/_r, L_/R_, lThigh, LThigh, Bip01 L Thigh, ...) and a body part from a vocabulary
 *      that covers the exporter families of docs/RIGS.md (UpLeg/UpperLeg/Thigh/Hip,
 *      Leg/LowerLeg/Shin/Calf/Knee, Foot/Ankle, Arm/UpperArm/Shldr/UArm, ForeArm/LowerArm/
 *      Elbow/FArm, Hand/Wrist, Shoulder/Collar/Clavicle, ...). A limb is taken from names when
 *      its three joints exist in parent-to-child order; the shallowest match wins, so twist,
 *      roll and IK helper bones (children or siblings) are passed over.
 *   2. Topology, for limbs the names do not give: the hips are the shallowest joint with three
 *      long branches; the spine branch is the one holding another three-way branch (the upper
 *      chest: two arms and the neck); a limb's joints are the ends of the two longest
 *      consecutive bones along its deepest chain (collinear pieces merged).
 *   3. Geometry from the motion itself (a few frames spread over the clip): units from the leg
 *      length (the candidate m, cm, mm, inch or CMU ASF unit giving the most plausible
 *      stature), the up axis from where the head is relative to the feet, facing from the
 *      toes (or the hips when a rig has no toes), and a mirrored file (names' left on the
 *      geometric right) from the two disagreeing. Rest poses are not trusted for this: some
 *      rigs rest lying along +X and stand only through their root rotation.
 *   4. Leading synthetic frames (a rest pose frame with every non-root rotation zero,
 *      followed by blend frames at impossible speeds, as in CMU's conversions) are dropped.
 *
 * Known limits: a clip that never stands (lying, crawling throughout) can get the wrong up
 * axis; a rig with neither names nor toes cannot tell left from right (refused).
 */
#include <ctype.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "motion_internal.h"
#include "skelmap.h"

/* ======================================================================== name parts ===== */

enum part {
    P_NONE = 0,
    P_IGNORE, /* ik, twist, roll, helper, face */
    P_ROOT,   /* root, reference, trajectory */
    P_HIPS,   /* centre hips / pelvis */
    P_HIPSIDE,
    P_HIPLINK, /* LHipJoint, rButtock: a link from the hips to the thigh */
    P_THIGH,
    P_SHIN,
    P_FOOT,
    P_TOE,
    P_SPINE,
    P_NECK,
    P_HEAD,
    P_HEADTOP,
    P_CLAVICLE,
    P_SHOULDER, /* clavicle in most rigs, the upper arm in some (3ds Max) */
    P_UPPERARM,
    P_FOREARM,
    P_HAND,
    P_FINGER,
    P_EYE,
    P_END,
};

static const char *const part_words[] = {
    "", "helper", "root", "hips", "hip", "hip link", "thigh", "shin", "foot", "toe",
    "spine", "neck", "head", "head top", "clavicle", "shoulder", "upper arm", "forearm",
    "hand", "finger", "eye", "end",
};

enum { SIDE_NONE = 0, SIDE_L = 1, SIDE_R = 2 };

static int has(const char *s, const char *w) {
    return strstr(s, w) != NULL;
}

static int ends(const char *s, const char *w) {
    size_t a = strlen(s), b = strlen(w);
    return a >= b && !strcmp(s + a - b, w);
}

/* Lower-case alphanumerics of s into out. */
static void squash(const char *s, char *out, size_t cap) {
    size_t n = 0;
    for (; *s && n + 1 < cap; s++)
        if (isalnum((unsigned char) *s)) out[n++] = (char) tolower((unsigned char) *s);
    out[n] = 0;
}

/* Words that may follow a one-letter side prefix written in lower case (CMU ASF-style
 * "lfemur", "rhipjoint"): without them "lowerback" would be a left "owerback". */
static const char *const after_side[] = {
    "femur", "tibia", "humerus", "radius", "wrist", "hand", "foot", "toe", "clavicle",
    "hip", "thumb", "finger", "shoulder", "elbow", "knee", "ankle", "collar", "thigh",
    "shin", "shldr", "forearm", "uparm", "loarm", "upleg", "leg", "arm", "buttock", "eye",
    "index", "mid", "ring", "pinky", "calf", "ball", "uarm", "farm", "upperarm", "lowerarm",
    "upperleg", "lowerleg", "heel",
};

/* Side of a (namespace-free) name and the name with the side marker removed. */
static int side_of(const char *name, char *rest, size_t cap) {
    char low[MDC_BVH_NAME_MAX];
    size_t n = strlen(name);
    for (size_t i = 0; i <= n; i++) low[i] = (char) tolower((unsigned char) name[i]);
    snprintf(rest, cap, "%s", name);
    const char *w;
    if ((w = strstr(low, "left")) || (w = strstr(low, "right"))) {
        int side = w[0] == 'l' ? SIDE_L : SIDE_R;
        size_t at = (size_t) (w - low), len = side == SIDE_L ? 4 : 5;
        snprintf(rest, cap, "%.*s%s", (int) at, name, name + at + len);
        return side;
    }
    /* A separated one-letter token: thigh_l, UpperLeg_L, J_Bip_L_UpperLeg, Bip01 L Thigh,
     * Hip.L, L_Hip. */
    for (size_t i = 0; i < n; i++) {
        char c = low[i];
        if (c != 'l' && c != 'r') continue;
        int sep_before = i == 0 || strchr("_ .-:|", name[i - 1]);
        int sep_after = i + 1 == n || strchr("_ .-:|", name[i + 1]);
        if (sep_before && sep_after && (i > 0 || i + 1 < n)) {
            snprintf(rest, cap, "%.*s%s", (int) i, name, name + i + 1);
            return c == 'l' ? SIDE_L : SIDE_R;
        }
    }
    /* A leading side letter: LThigh, LUArm, RHipJoint (upper + upper), lThigh, rShldr
     * (lower + upper), lfemur (lower + a known word). */
    if (n >= 3 && (low[0] == 'l' || low[0] == 'r')) {
        int ok = isupper((unsigned char) name[1]);
        if (!ok && islower((unsigned char) name[1]))
            for (size_t k = 0; !ok && k < sizeof after_side / sizeof *after_side; k++)
                ok = !strncmp(low + 1, after_side[k], strlen(after_side[k]));
        if (ok) {
            snprintf(rest, cap, "%s", name + 1);
            return low[0] == 'l' ? SIDE_L : SIDE_R;
        }
    }
    /* A trailing side letter after a lower-case one: HandL, FootR. */
    if (n >= 4 && (name[n - 1] == 'L' || name[n - 1] == 'R') &&
        islower((unsigned char) name[n - 2])) {
        snprintf(rest, cap, "%.*s", (int) n - 1, name);
        return name[n - 1] == 'L' ? SIDE_L : SIDE_R;
    }
    return SIDE_NONE;
}

/* Body part of a squashed side-free name. */
static int part_of(const char *s, int side, int is_end) {
    if (!strncmp(s, "ik", 2) || has(s, "twist") || has(s, "roll") || has(s, "helper") ||
        has(s, "pole") || has(s, "target") || has(s, "prop") || has(s, "weapon"))
        return P_IGNORE;
    if (has(s, "head") && (has(s, "top") || has(s, "end") || has(s, "nub") || has(s, "tip") ||
                           has(s, "site")))
        return P_HEADTOP;
    if (is_end || ends(s, "end") || ends(s, "nub")) return P_END;
    if (has(s, "eye")) return P_EYE;
    /* "ear" and "lip" only at the end: "forearm" holds an "ear". */
    if (has(s, "jaw") || has(s, "tongue") || ends(s, "ear") || has(s, "hair") ||
        has(s, "brow") || ends(s, "lip") || has(s, "cheek") || has(s, "teeth") || has(s, "nose"))
        return P_IGNORE;
    if (has(s, "thumb") || has(s, "index") || has(s, "middle") || has(s, "ring") ||
        has(s, "pinky") || has(s, "little") || has(s, "finger") || has(s, "carpal"))
        return P_FINGER;
    if (has(s, "toe") || has(s, "ball")) return P_TOE;
    if (has(s, "foot") || has(s, "ankle") || has(s, "heel")) return P_FOOT;
    if (has(s, "upleg") || has(s, "upperleg") || has(s, "thigh") || has(s, "femur"))
        return P_THIGH;
    if (has(s, "shin") || has(s, "calf") || has(s, "knee") || has(s, "tibia") ||
        has(s, "lowerleg") || has(s, "loleg") || has(s, "shank") || ends(s, "leg"))
        return P_SHIN;
    if (has(s, "hipjoint") || has(s, "buttock")) return P_HIPLINK;
    if (has(s, "hip") || has(s, "pelvis")) return side ? P_HIPSIDE : P_HIPS;
    if (has(s, "forearm") || has(s, "lowerarm") || has(s, "loarm") || has(s, "lowarm") || has(s, "elbow") ||
        has(s, "radius") || ends(s, "farm"))
        return P_FOREARM;
    if (has(s, "upperarm") || has(s, "uparm") || has(s, "humerus") || has(s, "shldr") ||
        ends(s, "uarm") || ends(s, "arm"))
        return P_UPPERARM;
    if (has(s, "hand") || has(s, "wrist") || has(s, "palm")) return P_HAND;
    if (has(s, "clavicle") || has(s, "collar") || has(s, "scapula")) return P_CLAVICLE;
    if (has(s, "shoulder")) return P_SHOULDER;
    if (has(s, "neck")) return P_NECK;
    if (has(s, "head") || has(s, "skull")) return P_HEAD;
    if (has(s, "spine") || has(s, "chest") || has(s, "abdomen") || has(s, "torso") ||
        has(s, "back") || has(s, "waist") || has(s, "belly") || has(s, "thorax") ||
        !strcmp(s, "ab") || ends(s, "ab"))
        return P_SPINE;
    /* Xsens MVN's vertebrae: L5, L3, T12, T8. */
    if ((s[0] == 'l' || s[0] == 't') && s[1] && strspn(s + 1, "0123456789") == strlen(s + 1))
        return P_SPINE;
    if (has(s, "root") || has(s, "reference") || has(s, "master") || has(s, "trajectory"))
        return P_ROOT;
    return P_NONE;
}

/* ========================================================================= families ===== */

/* Naming families, for the explanation only (the mapping itself is generic). A family is
 * recognised when every one of its names exists (exact case, namespaces removed: VRM and
 * Unity differ only in case). The first match wins, so specific families come first. */
typedef struct family {
    const char *name;
    const char *names[12];
} family_t;

static const family_t families[] = {
    {"Mixamo", {"Hips", "LeftUpLeg", "LeftLeg", "LeftToeBase", "Spine2", "LeftShoulder",
                "LeftArm", "LeftForeArm", "HeadTop_End"}},
    {"CMU cgspeed MotionBuilder-friendly",
     {"Hips", "LHipJoint", "LeftUpLeg", "LowerBack", "Spine1", "Neck1"}},
    {"Xsens MVN (BVH export)",
     {"Hips", "Chest", "Chest2", "Chest3", "Chest4", "LeftCollar", "LeftShoulder",
      "LeftElbow", "LeftWrist", "LeftHip", "LeftKnee", "LeftAnkle"}},
    {"CMU cgspeed 3ds Max-friendly",
     {"Hips", "LeftHip", "LeftKnee", "LeftAnkle", "Chest2", "LeftCollar", "LeftElbow",
      "LeftWrist"}},
    {"Perception Neuron (Axis)",
     {"Hips", "RightUpLeg", "Spine3", "RightArm", "RightHandThumb1", "RightInHandIndex"}},
    {"Perception Neuron (Axis)",
     {"Hips", "RightUpLeg", "Spine2", "Neck1", "RightArm", "RightHandThumb1",
      "RightInHandIndex"}},
    {"Xsens MVN", {"Pelvis", "L5", "L3", "T12", "T8", "RightUpperLeg", "RightLowerLeg",
                   "RightUpperArm", "RightForeArm"}},
    {"OptiTrack Motive", {"Ab", "Chest", "LShoulder", "LUArm", "LFArm", "LThigh", "LShin"}},
    {"Rokoko", {"Hips", "LeftThigh", "LeftShin", "LeftFoot", "LeftToe", "LeftArm",
                "LeftForeArm", "Spine4"}},
    {"Rokoko", {"Hips", "LeftThigh", "LeftShin", "LeftFoot", "LeftToe", "LeftArm",
                "LeftForeArm"}},
    {"VRM humanoid (VRoid J_Bip)", {"J_Bip_C_Hips", "J_Bip_L_UpperLeg", "J_Bip_L_LowerLeg",
                                    "J_Bip_L_UpperArm", "J_Bip_L_LowerArm"}},
    {"VRM humanoid", {"hips", "leftUpperLeg", "leftLowerLeg", "leftUpperArm", "leftLowerArm",
                      "upperChest"}},
    {"Unity Humanoid", {"Hips", "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftUpperArm",
                        "LeftLowerArm", "LeftHand"}},
    {"Unreal mannequin", {"pelvis", "spine_01", "thigh_l", "calf_l", "foot_l", "upperarm_l",
                          "lowerarm_l", "clavicle_l"}},
    {"3ds Max Biped", {"Bip01 Pelvis", "Bip01 L Thigh", "Bip01 L Calf", "Bip01 L UpperArm"}},
    {"3ds Max Biped", {"Bip001 Pelvis", "Bip001 L Thigh", "Bip001 L Calf",
                       "Bip001 L UpperArm"}},
    {"SFU / CMU-style (Hips, LeftUpLeg, LeftLeg, Spine, Spine1)",
     {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "Spine1", "LeftArm"}},
    {"Ubisoft LaFAN1", {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToe", "Spine2",
                        "LeftArm", "LeftForeArm"}},
    {"Biovision (Chest, LeftUpArm, LeftLowArm, LeftUpLeg, LeftLowLeg)",
     {"Hips", "Chest", "LeftCollar", "LeftUpArm", "LeftLowArm", "LeftUpLeg", "LeftLowLeg"}},
    {"Poser / Daz (hip, abdomen, chest, lshldr, lthigh, lshin)",
     {"hip", "abdomen", "chest", "lcollar", "lshldr", "lforearm", "lthigh", "lshin"}},
    {"Mixamo-style names without namespace (Hips, LeftUpLeg, LeftArm)",
     {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftArm", "LeftForeArm", "LeftHand"}},
    {"Xia / CMU ASF names", {"lhipjoint", "lfemur", "ltibia", "lfoot", "lowerback", "lhumerus",
                             "lradius"}},
};

/* ====================================================================== the analysis ===== */

typedef struct rig {
    const mdc_bvh_t *b;
    int J;
    char (*bare)[MDC_BVH_NAME_MAX]; /* name without namespace */
    int *side, *part, *depth;
    double *rest;  /* (J, 3) rest-pose world positions (offsets only), file units */
    double *reach; /* longest path length from the joint down to a leaf */
    double *frames; /* (S, J, 3) world positions of sampled frames, file units */
    int S;
} rig_t;

static int is_desc(const rig_t *r, int j, int anc) {
    for (int p = j; p >= 0; p = r->b->joints[p].parent)
        if (p == anc) return 1;
    return 0;
}

static int lca(const rig_t *r, int a, int b) {
    for (int p = a; p >= 0; p = r->b->joints[p].parent)
        if (is_desc(r, b, p)) return p;
    return -1;
}

static double dist3(const double *a, const double *b) {
    double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return mdc__norm3(d);
}

/* Shallowest joint of a part and side that descends from `under` (-1: anywhere). */
static int find_part(const rig_t *r, int part, int side, int under) {
    int best = -1;
    for (int j = 0; j < r->J; j++) {
        if (r->part[j] != part || r->side[j] != side) continue;
        if (under >= 0 && (j == under || !is_desc(r, j, under))) continue;
        if (best < 0 || r->depth[j] < r->depth[best]) best = j;
    }
    return best;
}

static int n_children_sig(const rig_t *r, int j, double thr, int *kids, int cap) {
    int n = 0;
    for (int c = j + 1; c < r->J; c++)
        if (r->b->joints[c].parent == j &&
            mdc__norm3(r->b->joints[c].offset) + r->reach[c] >= thr) {
            if (n < cap) kids[n] = c;
            n++;
        }
    return n;
}

/* The deepest chain below (and including) j: follows the child with the longest reach. */
static int deepest_chain(const rig_t *r, int j, int *chain, int cap) {
    int n = 0;
    while (j >= 0 && n < cap) {
        chain[n++] = j;
        int best = -1;
        double bl = -1;
        for (int c = j + 1; c < r->J; c++)
            if (r->b->joints[c].parent == j) {
                double l = mdc__norm3(r->b->joints[c].offset) + r->reach[c];
                if (l > bl) bl = l, best = c;
            }
        j = best;
    }
    return n;
}

/* Limb joints from a chain: the ends of the two longest consecutive bones, after skipping
 * near-zero links (a zero-length joint stands for the one below it). 0 on success. Twist
 * joints split a bone in two only when they sit in the chain (most rigs hang them beside
 * it); the longer pair then still spans the bone and the next one. */
static int limb_from_chain(const rig_t *r, const int *chain, int n, double tiny, int out[3]) {
    int node[64], m = 0;
    node[m++] = chain[0];
    for (int i = 1; i < n && m < 64; i++) {
        if (dist3(r->rest + 3 * node[m - 1], r->rest + 3 * chain[i]) < tiny) {
            node[m - 1] = chain[i];
            continue;
        }
        node[m++] = chain[i];
    }
    if (m < 3) return -1;
    int best = -1;
    double bl = 0;
    for (int i = 0; i + 2 < m; i++) {
        double l = dist3(r->rest + 3 * node[i], r->rest + 3 * node[i + 1]) +
                   dist3(r->rest + 3 * node[i + 1], r->rest + 3 * node[i + 2]);
        if (l > bl) bl = l, best = i;
    }
    out[0] = node[best], out[1] = node[best + 1], out[2] = node[best + 2];
    return 0;
}

/* Limb indices. */
enum { LEG = 0, ARM = 1 };

typedef struct found {
    int pelvis, thorax, head, headtop;
    int limb[2][2][3]; /* [LEG|ARM][L|R][joint] */
    int toe[2];
    int by_name[2][2];
    int chest;
} found_t;

static void rest_pose(rig_t *r) {
    for (int j = 0; j < r->J; j++) {
        int p = r->b->joints[j].parent;
        for (int k = 0; k < 3; k++)
            r->rest[3 * j + k] = (p >= 0 ? r->rest[3 * p + k] : 0) + r->b->joints[j].offset[k];
    }
    for (int j = r->J - 1; j >= 0; j--) {
        int p = r->b->joints[j].parent;
        if (p >= 0) {
            double l = mdc__norm3(r->b->joints[j].offset) + r->reach[j];
            if (l > r->reach[p]) r->reach[p] = l;
        }
    }
}

/* 1 when frame 0 looks like a converter's rest frame: every non-root rotation zero while
 * later frames are not. */
static int synthetic_first_frame(const mdc_bvh_t *b) {
    if (b->n_frames < 3) return 0;
    int zero0 = 1, moving_later = 0;
    for (int j = 0; j < b->n_joints; j++) {
        const mdc_bvh_joint_t *jt = &b->joints[j];
        if (jt->parent < 0) continue;
        for (int c = 0; c < jt->n_channels; c++) {
            if (jt->channel[c] < MDC_BVH_XROT) continue;
            int col = jt->first_channel + c;
            if (b->values[col] != 0) zero0 = 0;
            if (b->values[(size_t) (b->n_frames / 2) * b->n_channels + col] != 0) moving_later = 1;
        }
    }
    return zero0 && moving_later;
}

static int translation_mode(const mdc_bvh_t *b) {
    /* Non-root joints with position channels: values equal to the OFFSET mean "replace"
     * (MotionBuilder, Bandai); values near zero with a non-zero OFFSET mean "add". */
    double d_rep = 0, d_add = 0;
    int n = 0;
    for (int j = 0; j < b->n_joints; j++) {
        const mdc_bvh_joint_t *jt = &b->joints[j];
        if (jt->parent < 0) continue;
        for (int c = 0; c < jt->n_channels; c++) {
            int k = jt->channel[c];
            if (k > MDC_BVH_ZPOS) continue;
            double v = b->values[jt->first_channel + c];
            d_rep += fabs(v - jt->offset[k]);
            d_add += fabs(v);
            n++;
        }
    }
    return n && d_add < 0.1 * d_rep ? MDC_BVH_TRANSLATION_ADD : MDC_BVH_TRANSLATION_REPLACE;
}

static void sample_frames(rig_t *r, int translation, int drop, int S) {
    const mdc_bvh_t *b = r->b;
    int avail = b->n_frames - drop;
    if (S > avail) S = avail;
    r->S = S;
    for (int s = 0; s < S; s++) {
        int f = drop + (S > 1 ? (int) ((long) s * (avail - 1) / (S - 1)) : 0);
        mdc_bvh_fk_frame(b, b->values + (size_t) f * b->n_channels, translation,
                         r->frames + (size_t) s * r->J * 3, NULL);
    }
}

/* ======================================================================= the mapper ===== */

static void setj(mdc_skelmap_t *m, int h, const rig_t *r, int j) {
    m->rule[h].kind = MDC_SKELMAP_JOINT;
    m->rule[h].n_src = 1;
    snprintf(m->rule[h].src[0], MDC_BVH_NAME_MAX, "%s", r->b->joints[j].name);
}

static const char *jname(const rig_t *r, int j) {
    return r->b->joints[j].name;
}

static const char *side_word(int s) {
    return s == 0 ? "left" : "right";
}

int mdc_skelmap_auto(const mdc_bvh_t *b, mdc_skelmap_t **out, mdc_skelmap_explain_t *ex_out,
                     mdc_error_t *err) {
    if (!out) return mdc_error_set(err, MDC_EINVAL, "skelmap auto: no output pointer");
    *out = NULL;
    if (!b || b->n_joints < 1 || !b->joints || !b->values)
        return mdc_error_set(err, MDC_EINVAL, "skelmap auto: no bvh");
    const int J = b->n_joints;
    const char *hint = "write a table and pass it with --skeleton FILE (docs/RIGS.md)";
    if (J < 9)
        return mdc_error_set(err, MDC_ENOTFOUND,
                             "not a humanoid skeleton: %d joint(s), a body needs at least hips, "
                             "two legs, a spine and two arms; %s",
                             J, hint);
    mdc_skelmap_explain_t exl, *ex = ex_out ? ex_out : &exl;
    memset(ex, 0, sizeof *ex);
    rig_t r = {0};
    r.b = b, r.J = J;
    const int S_MAX = 24;
    r.bare = calloc((size_t) J, sizeof *r.bare);
    r.side = calloc((size_t) J * 3, sizeof(int));
    r.rest = calloc((size_t) J * 5, sizeof(double));
    r.frames = malloc((size_t) S_MAX * J * 3 * sizeof(double));
    mdc_skelmap_t *m = calloc(1, sizeof *m);
    int rc = MDC_OK;
    if (!r.bare || !r.side || !r.rest || !r.frames || !m) {
        rc = mdc_error_set(err, MDC_ENOMEM, "skelmap auto: out of memory");
        goto done;
    }
    r.part = r.side + J, r.depth = r.side + 2 * J;
    r.reach = r.rest + 3 * J;

    /* ---- 1. names */
    for (int j = 0; j < J; j++) {
        const mdc_bvh_joint_t *jt = &b->joints[j];
        const char *nm = jt->name, *cut = NULL;
        for (const char *s = nm; *s; s++)
            if (*s == ':' || *s == '|') cut = s + 1;
        snprintf(r.bare[j], MDC_BVH_NAME_MAX, "%s", cut && *cut ? cut : nm);
        char rest[MDC_BVH_NAME_MAX], sq[MDC_BVH_NAME_MAX];
        r.side[j] = side_of(r.bare[j], rest, sizeof rest);
        squash(rest, sq, sizeof sq);
        int p = part_of(sq, r.side[j], jt->is_end_site);
        /* Limb parts need a side; a sided centre part is a helper. */
        if (!r.side[j] && (p == P_THIGH || p == P_SHIN || p == P_FOOT || p == P_TOE ||
                           p == P_UPPERARM || p == P_FOREARM || p == P_HAND ||
                           p == P_CLAVICLE || p == P_SHOULDER || p == P_EYE || p == P_HIPLINK))
            p = P_NONE;
        if (jt->is_end_site && p != P_HEADTOP) p = P_END;
        r.part[j] = p;
        r.depth[j] = jt->parent >= 0 ? r.depth[jt->parent] + 1 : 0;
    }
    rest_pose(&r);
    snprintf(ex->family, sizeof ex->family, "unknown naming (topology and names of parts)");
    for (size_t f = 0; f < sizeof families / sizeof *families; f++) {
        int all = 1;
        for (int k = 0; all && k < 12 && families[f].names[k]; k++) {
            int hit = 0;
            for (int j = 0; !hit && j < J; j++) hit = !strcmp(r.bare[j], families[f].names[k]);
            all = hit;
        }
        if (all) {
            snprintf(ex->family, sizeof ex->family, "%s", families[f].name);
            break;
        }
    }

    found_t F;
    memset(&F, -1, sizeof F); /* joint indices: -1 = none */
    memset(F.by_name, 0, sizeof F.by_name);
    for (int s = 0; s < 2; s++) {
        int side = s == 0 ? SIDE_L : SIDE_R;
        /* Legs: thigh (or a sided "hip" when no thigh is named), shin, foot. */
        int hip = find_part(&r, P_THIGH, side, -1);
        if (hip < 0) hip = find_part(&r, P_HIPSIDE, side, -1);
        int knee = hip >= 0 ? find_part(&r, P_SHIN, side, hip) : -1;
        int ank = knee >= 0 ? find_part(&r, P_FOOT, side, knee) : -1;
        if (ank >= 0) {
            F.limb[LEG][s][0] = hip, F.limb[LEG][s][1] = knee, F.limb[LEG][s][2] = ank;
            F.by_name[LEG][s] = 1;
            F.toe[s] = find_part(&r, P_TOE, side, ank);
        }
        /* Arms: upper arm (or "shoulder" when no upper arm is named), forearm, hand. */
        int sh = find_part(&r, P_UPPERARM, side, -1);
        if (sh < 0) sh = find_part(&r, P_SHOULDER, side, -1);
        int el = sh >= 0 ? find_part(&r, P_FOREARM, side, sh) : -1;
        int wr = el >= 0 ? find_part(&r, P_HAND, side, el) : -1;
        if (wr >= 0) {
            F.limb[ARM][s][0] = sh, F.limb[ARM][s][1] = el, F.limb[ARM][s][2] = wr;
            F.by_name[ARM][s] = 1;
        }
    }

    /* ---- 2. topology: hips, spine branch, chest, limbs the names did not give */
    double U = 0;
    for (int j = 0; j < J; j++)
        if (b->joints[j].parent < 0 && r.reach[j] > U) U = r.reach[j];
    if (!(U > 0)) {
        rc = mdc_error_set(err, MDC_ENOTFOUND,
                           "not a humanoid skeleton: every OFFSET is zero, no bone has a length; "
                           "%s",
                           hint);
        goto done;
    }
    int legs_named = F.by_name[LEG][0] && F.by_name[LEG][1];
    if (legs_named) {
        F.pelvis = lca(&r, F.limb[LEG][0][0], F.limb[LEG][1][0]);
    } else {
        int named = find_part(&r, P_HIPS, SIDE_NONE, -1), hk[8];
        if (named >= 0 && n_children_sig(&r, named, 0.1 * U, hk, 8) < 3 &&
            find_part(&r, P_THIGH, SIDE_L, -1) < 0 && find_part(&r, P_THIGH, SIDE_R, -1) < 0) {
            rc = mdc_error_set(err, MDC_ENOTFOUND,
                               "not a humanoid skeleton: no legs found: the hips '%s' have %d "
                               "long branch(es), a body needs two legs and a spine (joints named "
                               "like LeftUpLeg/LeftLeg/LeftFoot or thigh_l/calf_l/foot_l); %s",
                               jname(&r, named), n_children_sig(&r, named, 0.1 * U, hk, 8), hint);
            goto done;
        }
        for (int j = 0; j < J && F.pelvis < 0; j++) {
            int kids[8];
            if (n_children_sig(&r, j, 0.1 * U, kids, 8) >= 3) F.pelvis = j;
        }
        if (named >= 0 && (F.pelvis < 0 || is_desc(&r, F.pelvis, named))) {
            int kids[8];
            if (n_children_sig(&r, named, 0.1 * U, kids, 8) >= 3) F.pelvis = named;
        }
    }
    if (F.pelvis < 0 && find_part(&r, P_HIPS, SIDE_NONE, -1) >= 0) {
        int h = find_part(&r, P_HIPS, SIDE_NONE, -1), kids[8];
        rc = mdc_error_set(err, MDC_ENOTFOUND,
                           "not a humanoid skeleton: no legs found: the hips '%s' have %d long "
                           "branch(es), a body needs two legs and a spine (joints named like "
                           "LeftUpLeg/LeftLeg/LeftFoot or thigh_l/calf_l/foot_l); %s",
                           jname(&r, h), n_children_sig(&r, h, 0.1 * U, kids, 8), hint);
        goto done;
    }
    if (F.pelvis < 0) {
        rc = mdc_error_set(err, MDC_ENOTFOUND,
                           "not a humanoid skeleton: found no hips (a joint where two legs and a "
                           "spine branch off, or joints named like LeftUpLeg/thigh_l with a "
                           "knee and foot below); %s",
                           hint);
        goto done;
    }
    /* The pelvis' long branches: the spine holds a three-way branch (arms and neck). */
    int pk[8], npk = n_children_sig(&r, F.pelvis, 0.1 * U, pk, 8);
    if (npk > 8) npk = 8;
    int spine_child = -1;
    for (int k = 0; k < npk && spine_child < 0; k++) {
        for (int j = pk[k]; j < J; j++) {
            if (!is_desc(&r, j, pk[k])) continue;
            int kids[8];
            if (n_children_sig(&r, j, 0.08 * U, kids, 8) >= 3) {
                spine_child = pk[k], F.chest = j;
                break;
            }
        }
    }
    if (spine_child < 0) {
        int named_neck = find_part(&r, P_NECK, SIDE_NONE, F.pelvis);
        rc = mdc_error_set(err, MDC_ENOTFOUND,
                           "not a humanoid skeleton: below the hips '%s' no spine branches into "
                           "two arms and a neck%s; %s",
                           jname(&r, F.pelvis), named_neck >= 0 ? "" : " (no joint named like Neck)",
                           hint);
        goto done;
    }
    /* Chest's branches: head (named, else the shortest) and two arms. */
    int ck[8], nck = n_children_sig(&r, F.chest, 0.08 * U, ck, 8);
    if (nck > 8) nck = 8;
    int head_branch = -1;
    int named_head = find_part(&r, P_HEAD, SIDE_NONE, F.chest);
    if (named_head < 0) named_head = find_part(&r, P_NECK, SIDE_NONE, F.chest);
    for (int k = 0; k < nck; k++)
        if (named_head >= 0 && (named_head == ck[k] || is_desc(&r, named_head, ck[k])))
            head_branch = ck[k];
    if (head_branch < 0)
        for (int k = 0; k < nck; k++)
            if (head_branch < 0 || r.reach[ck[k]] < r.reach[head_branch]) head_branch = ck[k];
    int arm_branch[2] = {-1, -1}, na = 0, leg_branch[2] = {-1, -1}, nl = 0;
    for (int k = 0; k < nck; k++)
        if (ck[k] != head_branch && na < 2) arm_branch[na++] = ck[k];
    for (int k = 0; k < npk; k++)
        if (pk[k] != spine_child && nl < 2) leg_branch[nl++] = pk[k];

    /* Topology limbs (side decided later from geometry). */
    int topo[2][2][3], chain[256];
    for (int l = 0; l < 2; l++)
        for (int k = 0; k < 2; k++) {
            int root = l == LEG ? leg_branch[k] : arm_branch[k];
            topo[l][k][0] = -1;
            if (root < 0) continue;
            int n = deepest_chain(&r, root, chain, 256);
            if (limb_from_chain(&r, chain, n, 0.01 * U, topo[l][k]) < 0) topo[l][k][0] = -1;
        }
    for (int l = 0; l < 2; l++) {
        if (F.by_name[l][0] && F.by_name[l][1]) continue;
        if (topo[l][0][0] < 0 || topo[l][1][0] < 0) {
            const char *what = l == LEG ? "legs" : "arms";
            const char *names = l == LEG ? "LeftUpLeg/LeftLeg/LeftFoot or thigh_l/calf_l/foot_l"
                                         : "LeftArm/LeftForeArm/LeftHand or upperarm_l/"
                                           "lowerarm_l/hand_l";
            char which[96] = "";
            for (int s = 0; s < 2; s++)
                if (!F.by_name[l][s])
                    snprintf(which + strlen(which), sizeof which - strlen(which), "%s%s",
                             which[0] ? " and " : "", side_word(s));
            rc = mdc_error_set(err, MDC_ENOTFOUND,
                               "not a humanoid skeleton: no %s %s found (no joints named like "
                               "%s, and %s below '%s' two chains of two long bones); %s",
                               which, l == LEG ? "leg" : "arm", names,
                               l == LEG ? "no" : "no", jname(&r, l == LEG ? F.pelvis : F.chest),
                               hint);
            (void) what;
            goto done;
        }
    }

    /* ---- 3. frames: translation, drop, samples */
    m->translation = translation_mode(b);
    int drop = 0;
    double scale_guess = 0;
    {
        /* Units first (rest lengths do not depend on frames): legs from names or topology. */
        double leg = 0;
        int nleg = 0;
        for (int s = 0; s < 2; s++) {
            const int *L = F.by_name[LEG][s] ? F.limb[LEG][s] : topo[LEG][s];
            if (L[0] < 0) continue;
            leg += dist3(r.rest + 3 * L[0], r.rest + 3 * L[1]) +
                   dist3(r.rest + 3 * L[1], r.rest + 3 * L[2]);
            nleg++;
        }
        leg /= nleg;
        /* Hip-joint centre to ankle is about 0.49 of the stature (Drillis and Contini). */
        static const struct {
            double s;
            const char *name;
        } units[] = {{1.0, "metres"},
                     {0.01, "centimetres"},
                     {0.001, "millimetres"},
                     {0.0254, "inches"},
                     {0.056444, "CMU ASF units (0.056444 m)"}};
        double best = 1e9;
        int bi = 0;
        for (int u = 0; u < 5; u++) {
            double st = leg * units[u].s / 0.49;
            double d = fabs(log(st / 1.70));
            if (d < best) best = d, bi = u;
        }
        scale_guess = units[bi].s;
        ex->stature_m = leg * scale_guess / 0.49;
        snprintf(ex->units, sizeof ex->units,
                 "%s (legs %.2f m hip to ankle, so a stature of about %.2f m)", units[bi].name,
                 leg * scale_guess, ex->stature_m);
        if (ex->stature_m < 0.5 || ex->stature_m > 2.8) {
            rc = mdc_error_set(err, MDC_ENOTFOUND,
                               "not a humanoid skeleton: legs of %.3g file units fit no unit "
                               "(m, cm, mm, inch) as a person 0.5-2.8 m tall; %s",
                               leg, hint);
            goto done;
        }
    }
    m->scale = scale_guess;
    {
        /* A converter's rest frame 0 (CMU's T-pose), and the blend frames after it, move
         * faster than any person between frames (CMU: 15-29 m/s): drop while a joint does. */
        int lim = b->n_frames - 2 < 12 ? b->n_frames - 2 : 12;
        double *p0 = malloc((size_t) J * 6 * sizeof(double));
        if (!p0) {
            rc = mdc_error_set(err, MDC_ENOMEM, "skelmap auto: out of memory");
            goto done;
        }
        double rate = mdc_bvh_rate(b), vfirst = 0;
        while (drop < lim) {
            mdc_bvh_fk_frame(b, b->values + (size_t) drop * b->n_channels, m->translation, p0,
                             NULL);
            mdc_bvh_fk_frame(b, b->values + (size_t) (drop + 1) * b->n_channels,
                             m->translation, p0 + 3 * J, NULL);
            double vmax = 0;
            for (int j = 0; j < J; j++) {
                double v = dist3(p0 + 3 * j, p0 + 3 * J + 3 * j) * m->scale * rate;
                if (v > vmax) vmax = v;
            }
            if (drop == 0) vfirst = vmax;
            if (vmax < 8.0) break;
            drop++;
        }
        free(p0);
        if (drop)
            snprintf(ex->frames, sizeof ex->frames,
                     "dropped %d leading frame(s)%s: joints move %.0f m/s out of frame 0", drop,
                     synthetic_first_frame(b) ? " (frame 0 is a rest pose)" : "", vfirst);
        else
            snprintf(ex->frames, sizeof ex->frames, "no frames dropped");
    }
    m->drop_frames = drop;
    {
        size_t u = strlen(ex->frames);
        snprintf(ex->frames + u, sizeof ex->frames - u, "; position channels %s the OFFSET",
                 m->translation == MDC_BVH_TRANSLATION_ADD ? "add to" : "replace");
    }
    sample_frames(&r, m->translation, drop, S_MAX);

    /* Up axis: head relative to the feet, over the samples. */
    int head_j = named_head >= 0 && r.part[named_head] == P_HEAD ? named_head : -1;
    {
        int hc[256];
        int n = deepest_chain(&r, head_branch, hc, 256);
        if (head_j < 0) {
            /* Unnamed: the last real joint of the neck chain. */
            head_j = hc[n - 1];
            if (b->joints[head_j].is_end_site && n >= 2) head_j = hc[n - 2];
        }
    }
    int feet[2];
    for (int s = 0; s < 2; s++)
        feet[s] = F.by_name[LEG][s] ? F.limb[LEG][s][2] : topo[LEG][s][2];
    double up_sum[3] = {0, 0, 0};
    for (int s = 0; s < r.S; s++) {
        const double *P = r.frames + (size_t) s * J * 3;
        for (int k = 0; k < 3; k++)
            up_sum[k] += P[3 * head_j + k] - 0.5 * (P[3 * feet[0] + k] + P[3 * feet[1] + k]);
    }
    int ua = 0;
    for (int k = 1; k < 3; k++)
        if (fabs(up_sum[k]) > fabs(up_sum[ua])) ua = k;
    int us = up_sum[ua] >= 0 ? 1 : -1;
    int agree = 0;
    for (int s = 0; s < r.S; s++) {
        const double *P = r.frames + (size_t) s * J * 3;
        double h = P[3 * head_j + ua] - 0.5 * (P[3 * feet[0] + ua] + P[3 * feet[1] + ua]);
        agree += h * us > 0;
    }
    snprintf(ex->up, sizeof ex->up, "%c%c (the head is above the feet along it in %d of %d "
             "sampled frames)",
             us > 0 ? '+' : '-', 'X' + ua, agree, r.S);
    double upv[3] = {0, 0, 0};
    upv[ua] = us;

    /* Sides of topology limbs, and facing. Horizontal part of v: v - (v.up) up. */
#define HORIZ(v)                                                                               \
    do {                                                                                       \
        double d_ = mdc__dot3(v, upv);                                                         \
        for (int k_ = 0; k_ < 3; k_++) (v)[k_] -= d_ * upv[k_];                                \
    } while (0)
    /* Forward from the toes: ankle -> toe, both feet (topology: the bone after the ankle). */
    double fwd_toe[3] = {0, 0, 0}, toe_shin_cos = 0;
    int have_toe = 0, toe_samples = 0;
    for (int s = 0; s < 2; s++) {
        int ank = feet[s], toe = F.by_name[LEG][s] ? F.toe[s] : -1;
        if (toe < 0) {
            int c[64], n = deepest_chain(&r, ank, c, 64);
            if (n >= 2) toe = c[1];
        }
        if (toe < 0) continue;
        have_toe = 1;
        for (int i = 0; i < r.S; i++) {
            const double *P = r.frames + (size_t) i * J * 3;
            double v[3];
            for (int k = 0; k < 3; k++) v[k] = P[3 * toe + k] - P[3 * ank + k];
            int knee = r.b->joints[ank].parent;
            if (knee >= 0) {
                double sh[3];
                for (int k = 0; k < 3; k++) sh[k] = P[3 * ank + k] - P[3 * knee + k];
                double nn = mdc__norm3(v) * mdc__norm3(sh);
                if (nn > 1e-12) toe_shin_cos += mdc__dot3(v, sh) / nn, toe_samples++;
            }
            HORIZ(v);
            for (int k = 0; k < 3; k++) fwd_toe[k] += v[k];
        }
    }
    /* Toes say where the body faces only when the foot bone turns forward off the shin. A
     * foot whose End Site carries on along the shin (Biovision's example file: straight down
     * in the rest pose) points backwards whenever the knee bends, so it is no toe: on
     * average within 45 degrees of the shin's direction, it is not used. */
    double ft = mdc__norm3(fwd_toe);
    have_toe = have_toe && ft > 1e-9 && !(toe_samples && toe_shin_cos / toe_samples > 0.707);
    /* Left from the names (hips of named legs): left = l_hip - r_hip. */
    double left_named[3] = {0, 0, 0};
    if (legs_named) {
        for (int i = 0; i < r.S; i++) {
            const double *P = r.frames + (size_t) i * J * 3;
            double v[3];
            for (int k = 0; k < 3; k++)
                v[k] = P[3 * F.limb[LEG][0][0] + k] - P[3 * F.limb[LEG][1][0] + k];
            HORIZ(v);
            for (int k = 0; k < 3; k++) left_named[k] += v[k];
        }
    }
    double fwd[3];
    const char *facing_from;
    if (legs_named) {
        /* With +Y up, +Z forward, +X left: forward = left x up. */
        mdc__cross3(fwd, left_named, upv);
        facing_from = "the hips (left thigh minus right thigh, crossed with up)";
        if (have_toe) {
            double c = mdc__dot3(fwd, fwd_toe) / (mdc__norm3(fwd) * ft + 1e-300);
            if (c < -0.5) {
                /* The toes are the truth about facing; the names about sides. */
                ex->mirrored = 1;
                memcpy(fwd, fwd_toe, sizeof fwd);
            }
            facing_from = ex->mirrored ? "the toes, which point against the named sides: the file "
                                         "is mirrored (left-handed)"
                                       : "the hips, confirmed by the toes";
        }
    } else if (have_toe) {
        memcpy(fwd, fwd_toe, sizeof fwd);
        facing_from = "the toes (ankle to toe)";
    } else {
        rc = mdc_error_set(err, MDC_ENOTFOUND,
                           "cannot tell left from right: the legs are not named left/right and "
                           "have no toe joints; %s",
                           hint);
        goto done;
    }
    double leftv[3];
    mdc__cross3(leftv, upv, fwd);
    for (int l = 0; l < 2; l++) {
        if (F.by_name[l][0] && F.by_name[l][1]) continue;
        /* The topology limb whose root lies further to the left is the left one. */
        double d[2] = {0, 0};
        for (int k = 0; k < 2; k++)
            for (int i = 0; i < r.S; i++) {
                const double *P = r.frames + (size_t) i * J * 3;
                double v[3];
                for (int c = 0; c < 3; c++)
                    v[c] = P[3 * topo[l][k][1] + c] - P[3 * (l == LEG ? F.pelvis : F.chest) + c];
                d[k] += mdc__dot3(v, leftv);
            }
        int lk = d[0] >= d[1] ? 0 : 1;
        for (int s = 0; s < 2; s++)
            memcpy(F.limb[l][s], topo[l][s == 0 ? lk : 1 - lk], sizeof F.limb[l][s]);
    }
    if (!legs_named) {
        for (int s = 0; s < 2; s++) feet[s] = F.limb[LEG][s][2];
    }

    /* ---- axes: up -> +Y, the lowest other file axis -> +X, the third keeps handedness
     * (or flips it for a mirrored file). */
    {
        int ox = ua == 0 ? 1 : 0;
        int oz = 3 - ua - ox;
        m->axes[0] = ox + 1;
        m->axes[1] = us * (ua + 1);
        /* det of rows e_ox, us e_ua, e_oz; choose the sign of row 3. */
        double M[3][3] = {{0}};
        M[0][ox] = 1, M[1][ua] = us, M[2][oz] = 1;
        double det = M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
                     M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                     M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
        int want = ex->mirrored ? -1 : 1;
        m->axes[2] = (det * want > 0 ? 1 : -1) * (oz + 1);
        double fo[3];
        for (int k = 0; k < 3; k++) {
            int a = m->axes[k];
            fo[k] = (a < 0 ? -1 : 1) * fwd[abs(a) - 1];
        }
        double yaw = atan2(fo[0], fo[2]) * 180.0 / MDC__PI;
        char ax[3][4];
        for (int k = 0; k < 3; k++)
            snprintf(ax[k], sizeof ax[k], "%s%c", m->axes[k] < 0 ? "-" : "", 'X' + abs(m->axes[k]) - 1);
        snprintf(ex->facing, sizeof ex->facing,
                 "yaw %.0f deg from +Z over the sampled frames, from %s; axes %s %s %s", yaw,
                 facing_from, ax[0], ax[1], ax[2]);
    }

    /* ---- 4. rules */
    snprintf(m->name, sizeof m->name, "auto");
    snprintf(m->describe, sizeof m->describe, "automatic mapping (%s)", ex->family);
    /* Pelvis: the hips' midpoint, as the built-in tables define it; the joint above both
     * thighs (F.pelvis) is what carries it. */
    {
        mdc_skelmap_rule_t *ru = &m->rule[MDC_J_PELVIS];
        ru->kind = MDC_SKELMAP_MEAN, ru->n_src = 2;
        snprintf(ru->src[0], MDC_BVH_NAME_MAX, "%s", jname(&r, F.limb[LEG][0][0]));
        snprintf(ru->src[1], MDC_BVH_NAME_MAX, "%s", jname(&r, F.limb[LEG][1][0]));
        snprintf(ex->joint[MDC_J_PELVIS], sizeof ex->joint[0],
                 "mean %s %s: the hips' midpoint (carried by %s, %s)", jname(&r, F.limb[LEG][0][0]),
                 jname(&r, F.limb[LEG][1][0]), jname(&r, F.pelvis),
                 legs_named ? "the nearest common parent of the two thighs"
                            : "the shallowest joint with three long branches (two legs, spine)");
    }
    static const int H[2][2][3] = {
        {{MDC_J_L_HIP, MDC_J_L_KNEE, MDC_J_L_ANKLE}, {MDC_J_R_HIP, MDC_J_R_KNEE, MDC_J_R_ANKLE}},
        {{MDC_J_L_SHOULDER, MDC_J_L_ELBOW, MDC_J_L_WRIST},
         {MDC_J_R_SHOULDER, MDC_J_R_ELBOW, MDC_J_R_WRIST}}};
    for (int l = 0; l < 2; l++)
        for (int s = 0; s < 2; s++)
            for (int k = 0; k < 3; k++) {
                int j = F.limb[l][s][k], h = H[l][s][k];
                setj(m, h, &r, j);
                if (F.by_name[l][s] && F.by_name[l][1 - s])
                    snprintf(ex->joint[h], sizeof ex->joint[0],
                             "joint %s: its name says %s %s", jname(&r, j), side_word(s),
                             part_words[r.part[j]]);
                else
                    snprintf(ex->joint[h], sizeof ex->joint[0],
                             "joint %s: %s end of the two longest bones of the %s %s chain "
                             "(side from the geometry)",
                             jname(&r, j), k == 0 ? "first" : k == 1 ? "middle" : "last",
                             side_word(s), l == LEG ? "leg" : "arm");
            }
    /* Thorax: the neck's root (named Neck, else the head branch's first joint). */
    int neck_j = find_part(&r, P_NECK, SIDE_NONE, F.chest);
    if (neck_j >= 0 && !is_desc(&r, head_j, neck_j)) neck_j = -1;
    F.thorax = neck_j >= 0 ? neck_j : head_branch;
    if (F.thorax == head_j) F.thorax = F.chest;
    setj(m, MDC_J_THORAX, &r, F.thorax);
    snprintf(ex->joint[MDC_J_THORAX], sizeof ex->joint[0], "joint %s: %s", jname(&r, F.thorax),
             neck_j >= 0 ? "the first joint named neck (the neck's base)"
                         : "the base of the neck branch");
    /* Spine: halfway along the chain pelvis .. thorax (rest lengths). */
    {
        int path[256], n = 0;
        for (int p = F.thorax; p >= 0 && n < 256; p = b->joints[p].parent) {
            path[n++] = p;
            if (p == F.pelvis) break;
        }
        /* path[n-1] = pelvis ... path[0] = thorax */
        double total = 0;
        for (int i = n - 1; i > 0; i--)
            total += dist3(r.rest + 3 * path[i], r.rest + 3 * path[i - 1]);
        double acc = 0, half = 0.5 * total;
        int a = path[n - 1], c = path[0];
        double t = 0.5;
        for (int i = n - 1; i > 0; i--) {
            double l = dist3(r.rest + 3 * path[i], r.rest + 3 * path[i - 1]);
            if (acc + l >= half && l > 0) {
                a = path[i], c = path[i - 1], t = (half - acc) / l;
                break;
            }
            acc += l;
        }
        mdc_skelmap_rule_t *ru = &m->rule[MDC_J_SPINE];
        ru->kind = MDC_SKELMAP_LERP, ru->n_src = 2, ru->vec[0] = t;
        snprintf(ru->src[0], MDC_BVH_NAME_MAX, "%s", jname(&r, a));
        snprintf(ru->src[1], MDC_BVH_NAME_MAX, "%s", jname(&r, c));
        snprintf(ex->joint[MDC_J_SPINE], sizeof ex->joint[0],
                 "lerp %s %s %.3f: halfway along the %d-joint spine chain %s .. %s", jname(&r, a),
                 jname(&r, c), t, n, jname(&r, F.pelvis), jname(&r, F.thorax));
    }
    /* Neck: the skull base (the head joint), as the built-in tables define it: a joint of
     * the chain, which a rig always reaches (eyes, where a rig has them, are left out). */
    setj(m, MDC_J_NECK, &r, head_j);
    snprintf(ex->joint[MDC_J_NECK], sizeof ex->joint[0], "joint %s: the skull base",
             jname(&r, head_j));
    /* Head top: a named head-top joint or the head's End Site when it is long enough, else a
     * point 0.1 stature along the neck bone's direction in the head's frame. */
    {
        double minlen = 0.04 * ex->stature_m / m->scale;
        int top = -1;
        for (int j = head_j + 1; j < J; j++) {
            if (!is_desc(&r, j, head_j)) continue;
            int ok = r.part[j] == P_HEADTOP ||
                     (b->joints[j].is_end_site && b->joints[j].parent == head_j);
            if (ok && dist3(r.rest + 3 * j, r.rest + 3 * head_j) >= minlen &&
                (top < 0 || r.depth[j] < r.depth[top]))
                top = j;
        }
        if (top >= 0) {
            setj(m, MDC_J_HEAD, &r, top);
            snprintf(ex->joint[MDC_J_HEAD], sizeof ex->joint[0], "joint %s: %s", jname(&r, top),
                     r.part[top] == P_HEADTOP ? "named as the head top"
                                              : "the head's End Site (head top)");
        } else {
            const double *o = b->joints[head_j].offset;
            double len = mdc__norm3(o), want = 0.1 * ex->stature_m / m->scale;
            mdc_skelmap_rule_t *ru = &m->rule[MDC_J_HEAD];
            ru->kind = MDC_SKELMAP_OFFSET, ru->n_src = 1;
            snprintf(ru->src[0], MDC_BVH_NAME_MAX, "%s", jname(&r, head_j));
            if (len > 1e-9) {
                for (int k = 0; k < 3; k++) ru->vec[k] = o[k] / len * want;
            } else {
                for (int k = 0; k < 3; k++) ru->vec[k] = 0;
                ru->vec[abs(m->axes[1]) - 1] = (m->axes[1] < 0 ? -1 : 1) * want;
            }
            snprintf(ex->joint[MDC_J_HEAD], sizeof ex->joint[0],
                     "offset %s %.4g %.4g %.4g: no head-top joint; %.0f cm on along the neck "
                     "bone",
                     jname(&r, head_j), ru->vec[0], ru->vec[1], ru->vec[2], 100 * want * m->scale);
        }
    }
    /* Every source must be findable by its name (BVH names can repeat). */
    for (int h = 0; h < MDC_H36M_JOINTS; h++)
        for (int k = 0; k < m->rule[h].n_src; k++) {
            const char *nm = m->rule[h].src[k];
            int first = mdc_bvh_find(b, nm), again = 0;
            for (int j = first + 1; j < J; j++) again |= !strcmp(b->joints[j].name, nm);
            if (again) {
                rc = mdc_error_set(err, MDC_ENOTFOUND,
                                   "joint name '%s' occurs more than once in this BVH, so a table "
                                   "cannot name it; rename it or %s",
                                   nm, hint);
                goto done;
            }
        }
    /* Plausibility: two long leg bones, knees between hips and ankles. */
    for (int s = 0; s < 2; s++) {
        const int *L = F.limb[LEG][s];
        double a = dist3(r.rest + 3 * L[0], r.rest + 3 * L[1]) * m->scale,
               c = dist3(r.rest + 3 * L[1], r.rest + 3 * L[2]) * m->scale;
        if (a < 0.08 * ex->stature_m || c < 0.08 * ex->stature_m) {
            rc = mdc_error_set(err, MDC_ENOTFOUND,
                               "not a humanoid skeleton: the %s leg %s -> %s -> %s has bones of "
                               "%.2f and %.2f m, too short for a %.2f m body; %s",
                               side_word(s), jname(&r, L[0]), jname(&r, L[1]), jname(&r, L[2]), a, c,
                               ex->stature_m, hint);
            goto done;
        }
    }
done:
#undef HORIZ
    free(r.bare), free(r.side), free(r.rest), free(r.frames);
    if (rc < 0) {
        free(m);
        return rc;
    }
    *out = m;
    return MDC_OK;
}

/* ====================================================================== interned maps ===== */

#define INTERN_MAX 256

static struct {
    pthread_mutex_t mu;
    int n;
    uint64_t key[INTERN_MAX];
    mdc_skelmap_t *map[INTERN_MAX];
} interned = {PTHREAD_MUTEX_INITIALIZER, 0, {0}, {0}};

/* FNV-1a over the hierarchy: names, parents, offsets and channel layout. */
static uint64_t hierarchy_key(const mdc_bvh_t *b) {
    uint64_t h = 1469598103934665603ull;
#define MIX(p, n)                                                                              \
    for (size_t i_ = 0; i_ < (n); i_++) h = (h ^ ((const unsigned char *) (p))[i_]) * 1099511628211ull
    MIX(&b->n_joints, sizeof b->n_joints);
    for (int j = 0; j < b->n_joints; j++) {
        const mdc_bvh_joint_t *jt = &b->joints[j];
        MIX(jt->name, strlen(jt->name) + 1);
        MIX(&jt->parent, sizeof jt->parent);
        MIX(jt->offset, sizeof jt->offset);
        MIX(&jt->n_channels, sizeof jt->n_channels);
        MIX(jt->channel, (size_t) jt->n_channels);
    }
#undef MIX
    return h;
}

int mdc_skelmap_auto_interned(const mdc_bvh_t *bvh, const mdc_skelmap_t **out,
                              mdc_error_t *err) {
    if (!bvh || !out) return mdc_error_set(err, MDC_EINVAL, "skelmap auto: no bvh or output");
    *out = NULL;
    uint64_t key = hierarchy_key(bvh);
    pthread_mutex_lock(&interned.mu);
    for (int i = 0; i < interned.n; i++)
        if (interned.key[i] == key) {
            *out = interned.map[i];
            pthread_mutex_unlock(&interned.mu);
            return MDC_OK;
        }
    pthread_mutex_unlock(&interned.mu);
    mdc_skelmap_t *m = NULL;
    int rc = mdc_skelmap_auto(bvh, &m, NULL, err);
    if (rc < 0) return rc;
    pthread_mutex_lock(&interned.mu);
    for (int i = 0; i < interned.n; i++)
        if (interned.key[i] == key) { /* another thread was quicker */
            *out = interned.map[i];
            pthread_mutex_unlock(&interned.mu);
            mdc_skelmap_free(m);
            return MDC_OK;
        }
    if (interned.n >= INTERN_MAX) {
        pthread_mutex_unlock(&interned.mu);
        mdc_skelmap_free(m);
        return mdc_error_set(err, MDC_ERANGE,
                             "more than %d different skeletons mapped automatically in this "
                             "process; pass a table with --skeleton FILE (docs/RIGS.md)",
                             INTERN_MAX);
    }
    interned.key[interned.n] = key;
    interned.map[interned.n++] = m;
    *out = m;
    pthread_mutex_unlock(&interned.mu);
    return MDC_OK;
}
