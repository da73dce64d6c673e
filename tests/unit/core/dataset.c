/* Tests core/dataset.c: features (both layouts, canonical frame), augmentation (yaw
 * invariance of the canonical layout, mirror with left/right swap), the padded condition,
 * window counting and sampling, the clip-key split, and loading the shared BVH data
 * (skipped when ../shared/data is absent). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dataset.h"
#include "dct.h"
#include "diffusion.h"
#include "model.h"
#include "rng.h"
#include "skeleton.h"
#include "testutil.h"
#include "transition.h"

#define J MDC_H36M_JOINTS

/* A walking-ish synthetic clip: a rest skeleton translated along a curved path, turning,
 * with swinging limbs; every joint distinct so a swap shows. */
static mdc_motion_t *synth_clip(int n, double rate, uint64_t seed) {
    mdc_motion_t *m = mdc_motion_new(n, J, rate);
    mdc_rng_t r;
    mdc_rng_seed(&r, seed);
    double rest[J][3];
    for (int j = 0; j < J; j++)
        for (int a = 0; a < 3; a++) rest[j][a] = 0.3 * mdc_rng_normal(&r);
    rest[MDC_J_L_HIP][0] = 0.12, rest[MDC_J_L_HIP][1] = 0, rest[MDC_J_L_HIP][2] = 0;
    rest[MDC_J_R_HIP][0] = -0.12, rest[MDC_J_R_HIP][1] = 0, rest[MDC_J_R_HIP][2] = 0;
    rest[0][0] = rest[0][1] = rest[0][2] = 0;
    for (int f = 0; f < n; f++) {
        double t = f / rate, head = 0.3 * t, c = cos(head), s = sin(head);
        double px = 0.8 * t * sin(head) + 1.0, pz = 0.8 * t * cos(head) - 2.0, py = 0.9;
        for (int j = 0; j < J; j++) {
            double x = rest[j][0] + 0.05 * sin(3 * t + j), y = rest[j][1], z = rest[j][2];
            if (j == 0) x = 0, z = 0;
            float *p = mdc_motion_at(m, f, j);
            p[0] = (float) (px + c * x + s * z);
            p[1] = (float) (py + y);
            p[2] = (float) (pz - s * x + c * z);
        }
    }
    return m;
}

static mdc_model_config_t cfg_for(int layout) {
    mdc_model_config_t c = mdc_model_config_paper();
    c.layout = layout;
    c.n_feat = layout == MDC_LAYOUT_TRAJ51 ? 51 : 48;
    return c;
}

static void test_features(void) {
    mdc_motion_t *m = synth_clip(125, 50, 1);
    float *f48 = malloc(125 * 51 * 4), *f51 = malloc(125 * 51 * 4);
    mdc_dataset_features(m->pos, 125, MDC_LAYOUT_ROOTREL48, 19, f48);
    mdc_dataset_features(m->pos, 125, MDC_LAYOUT_TRAJ51, 19, f51);
    double e48 = 0;
    for (int f = 0; f < 125; f++)
        for (int j = 1; j < J; j++)
            for (int a = 0; a < 3; a++)
                e48 = fmax(e48, fabs(f48[f * 48 + 3 * (j - 1) + a] -
                                     (mdc_motion_at(m, f, j)[a] - mdc_motion_at(m, f, 0)[a])));
    T_CHECK(e48 < 1e-6, "ROOTREL48 features off by %g", e48);
    /* canonical frame at frame 19: pelvis on the origin (ground), hips' left vector on +X */
    const float *a = f51 + 19 * 51;
    printf("  TRAJ51 at the anchor: pelvis (%.2e, %.3f, %.2e), l_hip-r_hip z %.2e\n", a[48],
           a[49], a[50], a[3 * 3 + 2] - a[0 * 3 + 2]);
    T_CLOSE(a[48], 0, 1e-6);
    T_CLOSE(a[50], 0, 1e-6);
    T_CLOSE(a[49], 0.9, 1e-5);
    T_CLOSE(a[3 * (MDC_J_L_HIP - 1) + 2] - a[3 * (MDC_J_R_HIP - 1) + 2], 0, 1e-6);
    T_CHECK(a[3 * (MDC_J_L_HIP - 1)] - a[3 * (MDC_J_R_HIP - 1)] > 0.05, "left hip not on +X");
    /* distances are preserved by the canonical rotation */
    double ed = 0;
    for (int f = 0; f < 125; f++)
        for (int j = 0; j < 16; j++) {
            double d1 = 0, d2 = 0;
            for (int k = 0; k < 3; k++) {
                d1 += f48[f * 48 + 3 * j + k] * f48[f * 48 + 3 * j + k];
                d2 += f51[f * 51 + 3 * j + k] * f51[f * 51 + 3 * j + k];
            }
            ed = fmax(ed, fabs(sqrt(d1) - sqrt(d2)));
        }
    T_CHECK(ed < 1e-5, "canonical rotation changed a length by %g", ed);
    free(f48), free(f51);
    mdc_motion_free(m);
}

/* With a clip exactly W long there is one window: augmented training samples of the
 * canonical layout must equal the plain window (yaw cancels) or its mirror image
 * (x -> -x with left/right partners swapped, in the canonical frame). */
static void test_augmentation(void) {
    mdc_model_config_t c = cfg_for(MDC_LAYOUT_TRAJ51);
    mdc_dataset_params_t p = mdc_dataset_default_params(&c);
    p.val_fraction = 0;
    mdc_dataset_t *ds = NULL;
    mdc_error_t err = {0};
    T_CHECK(mdc_dataset_new(&p, &ds, &err) == 0, "%s", err.msg);
    mdc_motion_t *m = synth_clip(125, 50, 2);
    T_CHECK(mdc_dataset_add_motion(ds, m, "one", MDC_SPLIT_AUTO, &err) == 0, "%s", err.msg);
    T_CHECK(mdc_dataset_n_windows(ds, MDC_SPLIT_TRAIN) == 1, "windows %ld",
            mdc_dataset_n_windows(ds, MDC_SPLIT_TRAIN));
    const int W = 125, F = 51, K = 20;
    float *plain = malloc(W * F * 4), *x0p = malloc(K * F * 4), *mir = malloc(W * F * 4),
          *x0m = malloc(K * F * 4), *poses = malloc(W * J * 3 * 4), *x0 = malloc(8 * K * F * 4);
    mdc_dataset_window(ds, MDC_SPLIT_TRAIN, 0, plain, x0p, NULL, &err);
    /* mirror image built here from the poses */
    for (int f = 0; f < W; f++)
        for (int j = 0; j < J; j++) {
            const float *s = mdc_motion_at(m, f, mdc_h36m_mirror[j]);
            float *o = poses + (f * J + j) * 3;
            o[0] = -s[0], o[1] = s[1], o[2] = s[2];
        }
    mdc_dataset_features(poses, W, MDC_LAYOUT_TRAJ51, 19, mir);
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_dct_forward(&dct, x0m, mir, F);
    /* the mirror in canonical coordinates is x -> -x of the partner joint */
    double emir = 0;
    for (int f = 0; f < W; f++)
        for (int j = 1; j < J; j++)
            for (int a = 0; a < 3; a++) {
                float want = plain[f * F + 3 * (mdc_h36m_mirror[j] - 1) + a] * (a == 0 ? -1 : 1);
                emir = fmax(emir, fabs(mir[f * F + 3 * (j - 1) + a] - want));
            }
    T_CHECK(emir < 1e-5, "mirror is not x -> -x with partners swapped (%g)", emir);
    mdc_rng_t r;
    mdc_rng_seed(&r, 3);
    int n_plain = 0, n_mir = 0;
    for (int rep = 0; rep < 4; rep++) {
        mdc_dataset_sample(ds, MDC_SPLIT_TRAIN, 8, &r, x0, NULL, &err);
        for (int b = 0; b < 8; b++) {
            double dp = 0, dm = 0;
            for (int k = 0; k < K * F; k++) {
                dp = fmax(dp, fabs(x0[b * K * F + k] - x0p[k]));
                dm = fmax(dm, fabs(x0[b * K * F + k] - x0m[k]));
            }
            n_plain += dp < 1e-4;
            n_mir += dm < 1e-4;
            T_CHECK(dp < 1e-4 || dm < 1e-4, "sample %d is neither the window nor its mirror "
                    "(%g, %g)", b, dp, dm);
        }
    }
    printf("  32 augmented samples: %d plain, %d mirrored (yaw cancelled by the canonical "
           "frame)\n", n_plain, n_mir);
    T_CHECK(n_plain > 4 && n_mir > 4, "mirror probability off: %d/%d", n_plain, n_mir);
    mdc_dct_close(&dct);
    free(plain), free(x0p), free(mir), free(x0m), free(poses), free(x0);
    mdc_motion_free(m);
    mdc_dataset_free(ds);
}

/* cond = DCT of the window padded from frames [0, his) and [W - fut, W) (BOTH_ENDS). */
static void test_condition(void) {
    mdc_model_config_t c = cfg_for(MDC_LAYOUT_ROOTREL48);
    mdc_dataset_params_t p = mdc_dataset_default_params(&c);
    p.val_fraction = 1; /* everything in validation */
    mdc_dataset_t *ds = NULL;
    mdc_error_t err = {0};
    mdc_dataset_new(&p, &ds, &err);
    mdc_motion_t *m = synth_clip(300, 100, 4); /* 100 Hz -> resampled to 50 */
    mdc_dataset_add_motion(ds, m, "c", MDC_SPLIT_AUTO, &err);
    long nw = mdc_dataset_n_windows(ds, MDC_SPLIT_VAL), nv = mdc_dataset_n_val_windows(ds, MDC_SPLIT_VAL);
    /* 300 frames at 100 Hz -> floor(299 * 0.5) + 1 = 150 frames at 50 Hz: 26 starts */
    printf("  300 frames at 100 Hz -> %ld windows, %ld at stride 20\n", nw, nv);
    T_CHECK(nw == 26 && nv == 2, "windows %ld, val windows %ld", nw, nv);
    T_CHECK(mdc_dataset_n_windows(ds, MDC_SPLIT_TRAIN) == 0, "train split not empty");
    const int W = 125, F = 48, K = 20;
    float *fr = malloc(W * F * 4), *x0 = malloc(K * F * 4), *cond = malloc(K * F * 4),
          *pad = malloc(W * F * 4), *want = malloc(K * F * 4);
    T_CHECK(mdc_dataset_window(ds, MDC_SPLIT_VAL, 1, fr, x0, cond, &err) == 0, "%s", err.msg);
    for (int f = 0; f < W; f++)
        for (int k = 0; k < F; k++) {
            int src = f < 20 ? f : f >= W - 15 ? f : (f - 19 <= (W - 15) - f ? 19 : W - 15);
            pad[f * F + k] = fr[src * F + k];
        }
    mdc_dct_t dct;
    mdc_dct_init(&dct, W, K);
    mdc_dct_forward(&dct, want, pad, F);
    double e = 0;
    for (int k = 0; k < K * F; k++) e = fmax(e, fabs(cond[k] - want[k]));
    printf("  condition vs independent BOTH_ENDS padding + DCT: max diff %.2e\n", e);
    T_CHECK(e < 1e-5, "condition differs by %g", e);
    T_CHECK(mdc_dataset_window(ds, MDC_SPLIT_VAL, 2, fr, NULL, NULL, &err) == MDC_ERANGE,
            "window 2 of 2 accepted");
    T_CHECK(mdc_dataset_sample(ds, MDC_SPLIT_TRAIN, 1, NULL, x0, NULL, &err) == MDC_ENOTFOUND,
            "sampling an empty split did not fail");
    mdc_dct_close(&dct);
    free(fr), free(x0), free(cond), free(pad), free(want);
    mdc_motion_free(m);
    mdc_dataset_free(ds);
}

/* The shared BVH sets: every clip key on one side, both splits non-empty, finite windows. */
static void test_shared_data(void) {
    char cmu[1024], bandai[1024];
    snprintf(cmu, sizeof cmu, "%s/data/cmu/train", t_shared_dir());
    snprintf(bandai, sizeof bandai, "%s/data/bandai/Bandai-Namco-Research-Motiondataset-1",
             t_shared_dir());
    struct stat st;
    if (stat(cmu, &st) != 0) {
        T_SKIP_CASE("%s absent (shared data not installed)", cmu);
        return;
    }
    mdc_model_config_t c = cfg_for(MDC_LAYOUT_TRAJ51);
    mdc_dataset_params_t p = mdc_dataset_default_params(&c);
    mdc_dataset_t *ds = NULL;
    mdc_error_t err = {0};
    mdc_dataset_new(&p, &ds, &err);
    T_CHECK(mdc_dataset_add_path(ds, cmu, MDC_SPLIT_AUTO, &err) == 0, "%s", err.msg);
    if (stat(bandai, &st) == 0)
        T_CHECK(mdc_dataset_add_path(ds, bandai, MDC_SPLIT_AUTO, &err) == 0, "%s", err.msg);
    for (int s = 0; s < 2; s++)
        printf("  %s: %d clips, %ld frames at 50 Hz, %ld windows\n", s ? "val  " : "train",
               mdc_dataset_n_clips(ds, s), mdc_dataset_n_frames(ds, s),
               mdc_dataset_n_windows(ds, s));
    printf("  %d clips shorter than the window\n", mdc_dataset_n_short(ds));
    T_CHECK(mdc_dataset_n_clips(ds, 0) > 0 && mdc_dataset_n_clips(ds, 1) > 0, "a split is empty");
    /* no key on both sides */
    int crossed = 0;
    for (int i = 0; i < mdc_dataset_n_clips(ds, 0); i++)
        for (int k = 0; k < mdc_dataset_n_clips(ds, 1); k++)
            crossed += !strcmp(mdc_dataset_clip_key(ds, 0, i), mdc_dataset_clip_key(ds, 1, k));
    T_CHECK(crossed == 0, "%d clip keys on both sides of the split", crossed);
    int cmu_val = 0;
    for (int k = 0; k < mdc_dataset_n_clips(ds, 1); k++)
        cmu_val += !strncmp(mdc_dataset_clip_key(ds, 1, k), "cmu:", 4);
    printf("  validation holds %d CMU clips (whole subjects)\n", cmu_val);
    const int B = 16, K = 20, F = 51;
    float *x0 = malloc(B * K * F * 4), *cond = malloc(B * K * F * 4), *fr = malloc(125 * F * 4);
    mdc_rng_t r;
    mdc_rng_seed(&r, 5);
    T_CHECK(mdc_dataset_sample(ds, MDC_SPLIT_TRAIN, B, &r, x0, cond, &err) == 0, "%s", err.msg);
    int finite = 1;
    for (int k = 0; k < B * K * F; k++) finite &= isfinite(x0[k]) && isfinite(cond[k]);
    T_CHECK(finite, "non-finite window");
    mdc_dataset_window(ds, MDC_SPLIT_VAL, 0, fr, NULL, NULL, &err);
    double hmin = 1e9, hmax = -1e9;
    for (int f = 0; f < 125; f++) hmin = fmin(hmin, fr[f * F + 49]), hmax = fmax(hmax, fr[f * F + 49]);
    printf("  first validation window: pelvis height %.3f .. %.3f m\n", hmin, hmax);
    T_CHECK(hmin > 0.3 && hmax < 1.5, "pelvis height %.3f..%.3f m is not human", hmin, hmax);
    free(x0), free(cond), free(fr);
    mdc_dataset_free(ds);
}

static void test_keys(void) {
    /* keys through add_path on files written here: CMU names group by subject */
    char dir[256];
    snprintf(dir, sizeof dir, "/tmp/mdc_ds_test_%d", (int) getpid());
    char sub[300];
    snprintf(sub, sizeof sub, "%s/S9", dir);
    mkdir(dir, 0755);
    mkdir(sub, 0755);
    mdc_motion_t *m = synth_clip(130, 50, 6);
    const char *names[] = {"05_01.csv", "05_02.csv", "S9/Walking.csv", "dance_x_001.csv"};
    mdc_error_t err = {0};
    for (int i = 0; i < 4; i++) {
        char path[400];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        T_CHECK(mdc_motion_write(m, path, &err) == 0, "%s", err.msg);
    }
    mdc_model_config_t c = cfg_for(MDC_LAYOUT_ROOTREL48);
    mdc_dataset_params_t p = mdc_dataset_default_params(&c);
    p.val_fraction = 0;
    mdc_dataset_t *ds = NULL;
    mdc_dataset_new(&p, &ds, &err);
    T_CHECK(mdc_dataset_add_path(ds, dir, MDC_SPLIT_AUTO, &err) == 0, "%s", err.msg);
    const char *want[] = {"cmu:05", "cmu:05", "h36m:S9", "dance_x_001"}; /* sorted walk */
    T_CHECK(mdc_dataset_n_clips(ds, 0) == 4, "clips %d", mdc_dataset_n_clips(ds, 0));
    for (int i = 0; i < 4 && i < mdc_dataset_n_clips(ds, 0); i++) {
        const char *k = mdc_dataset_clip_key(ds, 0, i);
        printf("  key %d: %s\n", i, k);
        T_CHECK(!strcmp(k, want[i]), "key %s, want %s", k, want[i]);
    }
    mdc_dataset_free(ds);
    /* forced split */
    mdc_dataset_new(&p, &ds, &err);
    mdc_dataset_add_path(ds, sub, MDC_SPLIT_VAL, &err);
    T_CHECK(mdc_dataset_n_clips(ds, 1) == 1 && mdc_dataset_n_clips(ds, 0) == 0,
            "forced validation split ignored");
    mdc_dataset_free(ds);
    for (int i = 0; i < 4; i++) {
        char path[400];
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        remove(path);
    }
    rmdir(sub);
    rmdir(dir);
    mdc_motion_free(m);
}

/* The stratified split: about 10% of each action/style stratum held out, small strata merged
 * upwards, CMU subjects as one stratum, independent of load order; the hash scheme keeps the
 * old rule (one ranking over every plain key). */
static int val_names(int scheme, int reverse, char names[][64], int *n_val) {
    mdc_model_config_t c = cfg_for(MDC_LAYOUT_ROOTREL48);
    mdc_dataset_params_t p = mdc_dataset_default_params(&c);
    p.scheme = scheme;
    mdc_dataset_t *ds = NULL;
    mdc_error_t err = {0};
    if (mdc_dataset_new(&p, &ds, &err) < 0) return -1;
    char keys[51][64];
    int n = 0;
    for (int i = 0; i < 20; i++) snprintf(keys[n++], 64, "dataset-2_walk_normal_%03d", 2 * i + 1);
    for (int i = 0; i < 12; i++) snprintf(keys[n++], 64, "dataset-2_run_active_%03d", i + 1);
    for (int i = 0; i < 3; i++) snprintf(keys[n++], 64, "dataset-2_kick_old_%03d", i + 1);
    for (int i = 0; i < 16; i++) snprintf(keys[n++], 64, "cmu:%02d", i / 2 + 1);
    mdc_motion_t *m = synth_clip(130, 50, 9);
    for (int k = 0; k < n; k++)
        if (mdc_dataset_add_motion(ds, m, keys[reverse ? n - 1 - k : k], MDC_SPLIT_AUTO, &err) < 0)
            return -1;
    mdc_motion_free(m);
    *n_val = mdc_dataset_n_clips(ds, MDC_SPLIT_VAL);
    for (int i = 0; i < *n_val && i < 51; i++)
        snprintf(names[i], 64, "%s|%s", mdc_dataset_clip_key(ds, MDC_SPLIT_VAL, i),
                 mdc_dataset_clip_stratum(ds, MDC_SPLIT_VAL, i));
    qsort(names, (size_t) *n_val, 64, (int (*)(const void *, const void *)) strcmp);
    mdc_dataset_free(ds);
    return 0;
}

static void test_stratified(void) {
    char st[96];
    mdc_dataset_key_stratum("dataset-2_walk-turn-left_normal_001", 2, st, sizeof st);
    T_CHECK(!strcmp(st, "bandai2:walk-turn-left:normal"), "stratum %s", st);
    mdc_dataset_key_stratum("dataset-1_bow_not-confident_001", 1, st, sizeof st);
    T_CHECK(!strcmp(st, "bandai1:bow"), "stratum %s", st);
    mdc_dataset_key_stratum("cmu:07", 2, st, sizeof st);
    T_CHECK(!strcmp(st, "cmu"), "stratum %s", st);
    mdc_dataset_key_stratum("dance_x_001", 2, st, sizeof st);
    T_CHECK(!strcmp(st, "other"), "stratum %s", st);
    T_CHECK(mdc_split_scheme_parse("stratified") == MDC_SCHEME_STRATIFIED &&
                mdc_split_scheme_parse("hash") == MDC_SCHEME_HASH &&
                mdc_split_scheme_parse("random") == -1 && !mdc_split_scheme_name(7),
            "scheme names");
    /* The rank spreads neighbouring take numbers: of 100 names differing in their last digits,
     * the 10 ranked first come from at least 5 of the 10 decades (FNV-1a alone took them from
     * 1: all ten were takes 80-89, names alike up to their last digits ranked by those). */
    {
        int decades[10] = {0}, n_dec = 0;
        uint64_t r[100];
        char nm[64];
        for (int i = 0; i < 100; i++) {
            snprintf(nm, sizeof nm, "dataset-2_walk_active_%03d", i);
            r[i] = mdc_dataset_key_rank(nm);
        }
        for (int k = 0; k < 10; k++) {
            int best = -1;
            for (int i = 0; i < 100; i++)
                if (r[i] != 0 && (best < 0 || r[i] < r[best])) best = i;
            decades[best / 10] = 1;
            r[best] = 0;
        }
        for (int d = 0; d < 10; d++) n_dec += decades[d];
        printf("  the 10 first-ranked of 100 takes come from %d of 10 decades\n", n_dec);
        T_CHECK(n_dec >= 5, "first-ranked takes from only %d decades", n_dec);
    }
    static char a[51][64], b[51][64];
    int na = 0, nb = 0;
    T_CHECK(val_names(MDC_SCHEME_STRATIFIED, 0, a, &na) == 0, "stratified split failed");
    T_CHECK(val_names(MDC_SCHEME_STRATIFIED, 1, b, &nb) == 0, "stratified split failed");
    int walk = 0, run = 0, left = 0, cmu = 0;
    for (int i = 0; i < na; i++) {
        printf("  val: %s\n", a[i]);
        walk += strstr(a[i], "|bandai2:walk:normal") != NULL;
        run += strstr(a[i], "|bandai2:run:active") != NULL;
        left += strstr(a[i], "_kick_old_") && strstr(a[i], "|bandai2") && !strchr(strchr(a[i], '|') + 1, ':');
        cmu += !strncmp(a[i], "cmu:", 4);
    }
    /* walk 20 keys -> 2, run 12 -> 1, the 3 kick keys merge into "bandai2" -> 1, 8 CMU
     * subjects -> 1 subject (its 2 clips) */
    T_CHECK(walk == 2 && run == 1 && left == 1 && cmu == 2 && na == 6,
            "held out walk %d run %d kick %d cmu %d of %d", walk, run, left, cmu, na);
    int same = na == nb;
    for (int i = 0; same && i < na; i++) same = !strcmp(a[i], b[i]);
    T_CHECK(same, "the split depends on load order (%d vs %d clips)", na, nb);
    /* hash: 35 plain keys -> round(3.5) = 4 of them, whatever their action; 1 CMU subject */
    T_CHECK(val_names(MDC_SCHEME_HASH, 0, a, &na) == 0, "hash split failed");
    int plain = 0;
    for (int i = 0; i < na; i++) plain += !strncmp(a[i], "dataset-2", 9) && strstr(a[i], "|plain");
    printf("  hash scheme: %d validation clips, %d of them Bandai\n", na, plain);
    T_CHECK(plain == 4 && na == 6, "hash scheme held out %d plain of %d", plain, na);
}

/* Training and sampling must agree on the features: for clip A = frames [0, 20) and clip B =
 * frames [110, ...) of one motion with a 90-frame gap, the transition's window is frames
 * 0..124, and the condition the sampler feeds the network (transition.c's canonical frame
 * and padding) must equal the dataset's condition for that window. Both layouts. */
static void test_matches_transition(void) {
    for (int layout = 0; layout < 2; layout++) {
        mdc_model_config_t c = mdc_model_config_paper();
        c.latent = 32, c.ffn = 64, c.heads = 4; /* small: only the condition is compared */
        c.layout = layout;
        c.n_feat = layout == MDC_LAYOUT_TRAJ51 ? 51 : 48;
        mdc_error_t err = {0};
        mdc_model_t *m = NULL;
        T_CHECK(mdc_model_new(&c, &m, &err) == 0, "%s", err.msg);
        if (!m) return;
        mdc_engine_t *eng = NULL;
        T_CHECK(mdc_engine_from_model(m, &eng, &err) == 0, "%s", err.msg);
        mdc_motion_t *mo = synth_clip(200, 50, 9);
        mdc_motion_t *a = mdc_motion_slice(mo, 0, 20), *b = mdc_motion_slice(mo, 110, 90);
        mdc_transition_params_t tp = mdc_transition_default_params();
        tp.gap = 90;
        mdc_transition_t *tr = NULL;
        T_CHECK(mdc_transition_new(eng, a, b, &tp, &tr, &err) == 0, "%s", err.msg);
        mdc_job_t **jobs = NULL;
        int nj = tr ? mdc_transition_jobs(tr, &jobs) : 0;
        const float *tcond = nj > 0 ? mdc_job_cond(jobs[0]) : NULL;
        T_CHECK(tcond != NULL, "transition job has no condition");

        mdc_dataset_params_t dp = mdc_dataset_default_params(&c);
        mdc_dataset_t *ds = NULL;
        mdc_dataset_new(&dp, &ds, &err);
        mdc_dataset_add_motion(ds, mo, "m", MDC_SPLIT_TRAIN, &err);
        const int K = c.n_coef, F = c.n_feat;
        float *cond = malloc((size_t) K * F * 4);
        T_CHECK(mdc_dataset_window(ds, MDC_SPLIT_TRAIN, 0, NULL, NULL, cond, &err) == 0, "%s",
                err.msg);
        double e = 0, mag = 0;
        for (int k = 0; tcond && k < K * F; k++) {
            e = fmax(e, fabs(cond[k] - tcond[k]));
            mag = fmax(mag, fabs(tcond[k]));
        }
        printf("  %s: dataset condition vs transition job's: max diff %.2e (max |cond| %.2f)\n",
               layout ? "TRAJ51" : "ROOTREL48", e, mag);
        T_CHECK(tcond && e < 1e-4, "training and sampling conditions differ by %g", e);
        /* control: the window one stride later must not match */
        mdc_dataset_window(ds, MDC_SPLIT_TRAIN, 1, NULL, NULL, cond, &err);
        double e1 = 0;
        for (int k = 0; tcond && k < K * F; k++) e1 = fmax(e1, fabs(cond[k] - tcond[k]));
        T_CHECK(e1 > 1e-2, "control: a shifted window matched too (%g)", e1);
        free(cond);
        mdc_dataset_free(ds);
        mdc_transition_free(tr);
        mdc_motion_free(a), mdc_motion_free(b), mdc_motion_free(mo);
        mdc_engine_free(eng); /* frees the model */
    }
}

int main(void) {
    T_RUN(test_matches_transition);
    T_RUN(test_features);
    T_RUN(test_augmentation);
    T_RUN(test_condition);
    T_RUN(test_keys);
    T_RUN(test_stratified);
    T_RUN(test_shared_data);
    return T_DONE();
}
