/*
 * cmd_complete.c - `mdc complete`: generate the frames that join clip A to clip B.
 *
 * Reads both clips (BVH through the skeleton mapping table, 17-joint JSON/CSV, or the video
 * pose formats of core/pose_input.h with the shared input flags), resamples
 * them to the model rate, places B after A (--place, as mdc compose does: clips from two
 * recordings stand anywhere in their own worlds), runs the masked-completion sampler and
 * writes A's tail (or all of A with --whole), the generated transition and B's head (or all
 * of B) in the format of the output's extension, with the frame layout beside it
 * (NAME_layout.json, layout.h) and, with --report, the report as JSON. With several
 * samples, sample k > 0 goes to NAME_sK.EXT beside OUT.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cmd.h"
#include "compose.h"
#include "diffusion.h"
#include "layout.h"
#include "motion.h"
#include "readopts.h"
#include "rigout.h"
#include "sampleopts.h"
#include "transition.h"

static int quiet;

/* The command line: rows point into opt (filled by parse_args); usage() lists them. */
static struct {
    const char *model, *from, *to, *out, *rig_spec, *rig_joints, *report;
    int place, whole, threads;
    long gap;
    mdc_transition_params_t p;
    mdc_read_opts_t ro;
    mdc_cli_read_rows_t rr;
    mdc_cli_sample_rows_t sr;
} opt;

static int opt_place(const char *v, void *user) {
    (void) user;
    if ((opt.place = mdc_place_parse(v)) < 0) {
        fprintf(stderr, "mdc complete: --place %s: expected align, translate or none\n", v);
        return -1;
    }
    return 0;
}

static const mdcc_opt_t options[] = {
    MDCC_STRING("--model", "--model FILE", "model weights (.safetensors)", &opt.model),
    MDCC_STRING("--from", "--from FILE", "clip A (.bvh, .json, .csv); its last frames lead in",
                &opt.from),
    MDCC_STRING("--to", "--to FILE", "clip B; its first frames lead out", &opt.to),
    MDCC_INT64("--gap", "--gap N", "frames to generate at the model rate", &opt.gap, 1, 100000),
    MDCC_STRING("--out", "--out FILE",
                "result: .bvh, .json or .csv (A tail + transition + B head);\n"
                "the frame layout goes beside it as NAME_layout.json",
                &opt.out),
    MDCC_TEXT(NULL, "options:"),
    MDCC_FN("--place", "--place MODE",
            "where clip B stands: align (default: moved on the ground and\n"
            "turned so it continues A's last heading and motion, as mdc\n"
            "compose does), translate (moved, not turned), none (where its\n"
            "recording put it; a warning when that is far from A's end)",
            opt_place, NULL),
    MDCC_FLAG("--whole", "--whole",
              "write all of A and B around the transition, not only the\n"
              "context frames",
              &opt.whole),
    MDCC_STRING("--report", "--report F.json", "also the report (placement, layout, seams) as JSON",
                &opt.report),
    MDCC_TEXT("--samples K", "independent samples (default 1)"),
    MDC_CLI_SAMPLE_GROUP(opt.sr),
    MDCC_TEXT("", "(--his / --fut: also the frames of A / B in the output)"),
    MDCC_STRING("--rig", MDC_CLI_RIG_LABEL,
                MDC_CLI_RIG_HELP "\n(default: a when A and OUT are .bvh, else none)",
                &opt.rig_spec),
    MDCC_STRING("--rig-joints", MDC_CLI_RIG_JOINTS_LABEL, MDC_CLI_RIG_JOINTS_HELP, &opt.rig_joints),
    MDCC_INT("--threads", "--threads T", "BLAS threads (default: all cores)", &opt.threads, 1, 256),
    MDCC_FLAG("--quiet", "--quiet", "no progress line", &quiet),
    MDC_CLI_READ_GROUPS(opt.rr),
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc complete --model M --from A --to B --gap N --out OUT [options]\n");
    mdcc_opt_help(f, options, MDCC_N(options), 17);
}

static const mdcc_opt_style_t style = {
    .prog = "mdc complete",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s needs a value\n",
    .unknown = "%s: unknown option %s\n",
    .unknown_last_missing = 1,
    .usage = usage,
};

/* 0 parsed, 1 --help printed, -1 usage error (printed). */
static int parse_args(int argc, char **argv) {
    opt.place = MDC_PLACE_ALIGN;
    opt.gap = -1;
    opt.p = mdc_transition_default_params();
    opt.ro = mdc_read_opts_default();
    mdc_cli_read_rows(&opt.rr, &opt.ro);
    mdc_cli_sample_rows(&opt.sr, &opt.p, 1024);
    for (int i = 1; i < argc; i++) {
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 1;
        }
        if (rc != 0) return -1;
    }
    if (!opt.model || !opt.from || !opt.to || !opt.out || opt.gap < 0) {
        fprintf(stderr, "mdc complete: --model, --from, --to, --gap and --out are required\n");
        usage(stderr);
        return -1;
    }
    return 0;
}

/* A live step counter on a terminal; on a pipe or file, one line per 25% so logs stay short. */
static void on_progress(void *user, int done, int total) {
    (void) user;
    if (quiet || total <= 0) return;
    if (isatty(STDERR_FILENO)) {
        fprintf(stderr, "\rmdc complete: step %d/%d", done, total);
        if (done == total) fputc('\n', stderr);
    } else if (done == total || (done * 4 / total) != ((done - 1) * 4 / total)) {
        fprintf(stderr, "mdc complete: step %d/%d\n", done, total);
    }
}

static void sample_path(const char *out, int k, char *buf, size_t n) {
    if (k == 0) {
        snprintf(buf, n, "%s", out);
        return;
    }
    const char *dot = strrchr(out, '.');
    const char *slash = strrchr(out, '/');
    if (!dot || (slash && dot < slash)) dot = out + strlen(out);
    snprintf(buf, n, "%.*s_s%d%s", (int) (dot - out), out, k, dot);
}

/* Apart beyond this at the junction, B is reported as far from A's end: farther than a run
 * covers in the gap (with half a metre of slack), or turned more than a quarter turn. */
#define APART_SPEED 3.0 /* m/s */
#define APART_TURN  90  /* degrees */

static int run(int argc, char **argv) {
    int pr = parse_args(argc, argv);
    if (pr != 0) return pr > 0 ? 0 : 2;
    const char *model = opt.model, *from = opt.from, *to = opt.to, *out = opt.out,
               *rig_spec = opt.rig_spec, *rig_joints = opt.rig_joints, *report = opt.report;
    int place = opt.place, whole = opt.whole, threads = opt.threads;
    long gap = opt.gap;
    mdc_transition_params_t p = opt.p;
    mdc_read_opts_t ro = opt.ro;
    p.gap = (int) gap;
    if (report && access(report, F_OK) != 0) {
        /* the folder must exist: checked before sampling, so nothing is written on a typo */
        FILE *probe = fopen(report, "w");
        if (!probe) {
            fprintf(stderr, "mdc complete: --report %s: cannot write there\n", report);
            return 2;
        }
        fclose(probe);
        remove(report);
    }
    threads = mdc_cli_set_threads(threads);

    mdc_error_t err = {{0}};
    mdc_engine_t *eng = NULL;
    mdc_motion_t *a = NULL, *b = NULL;
    mdc_transition_t *tr = NULL;
    mdc_ctx_t *ctx = NULL;
    mdc_cli_bvh_t clip[2] = {{0}};
    mdc_cli_rig_t rig = {0};
    int status = 1;
    double t0 = mdc_cli_now();
    if (mdc_engine_load(model, &eng, &err) < 0) {
        fprintf(stderr, "mdc complete: %s: %s\n", model, err.msg);
        goto done;
    }
    int rd = mdc_motion_read_opts(from, &ro, mdc_model_get_config(eng->model)->rate_hz, &a, &err);
    if (rd >= 0)
        rd = mdc_motion_read_opts(to, &ro, mdc_model_get_config(eng->model)->rate_hz, &b, &err);
    if (rd < 0) {
        fprintf(stderr, "mdc complete: %s\n", err.msg);
        if (rd == MDC_ENOTFOUND) status = 2; /* a skeleton nothing maps: input error */
        goto done;
    }
    /* Placement of B after A (core/compose.h), and how far apart the clips are then. */
    mdc_placement_t how = {0};
    if (mdc_compose_place(a, b, p.gap, place, &how, &err) < 0) {
        fprintf(stderr, "mdc complete: %s\n", err.msg);
        goto done;
    }
    double apart = 0, turn = 0, gap_s = (p.gap + 1) / a->rate;
    mdc_compose_apart(a, b, &apart, &turn);
    char warning[512] = "";
    if (apart > APART_SPEED * gap_s + 0.5 || turn > APART_TURN)
        snprintf(warning, sizeof warning,
                 "clip B starts %.2f m from where A ends and faces %.0f degrees away, for a "
                 "transition of %.2f s%s",
                 apart, turn, gap_s,
                 place == MDC_PLACE_ALIGN ? ""
                                          : "; --place align (the default) puts B where "
                                            "A's motion carries it");
    if (warning[0]) fprintf(stderr, "mdc complete: warning: %s\n", warning);
    if (mdc_transition_new(eng, a, b, &p, &tr, &err) < 0) {
        fprintf(stderr, "mdc complete: %s\n", err.msg);
        goto done;
    }
    /* The output rig, checked before sampling (docs/RIGS.md, "Output on a rig"). */
    if (rig_spec && strcmp(rig_spec, "none") && !mdc_cli_is_bvh(out)) {
        fprintf(stderr,
                "mdc complete: --rig %s needs a .bvh --out (got %s); pass --rig none "
                "for JSON or CSV\n",
                rig_spec, out);
        status = 2;
        goto done;
    }
    if (!rig_spec && mdc_cli_is_bvh(out) && mdc_cli_is_bvh(from)) rig_spec = "a";
    if (rig_spec && strcmp(rig_spec, "none")) {
        const char *paths[2] = {from, to};
        for (int k = 0; k < 2; k++)
            if (mdc_cli_bvh_open(paths[k], &clip[k], &err) < 0) {
                fprintf(stderr, "mdc complete: %s: %s\n", paths[k], err.msg);
                goto done;
            }
        if (mdc_cli_rig_open("complete", rig_spec, paths, clip, 2, &rig) != 0) {
            status = 2;
            goto done;
        }
    }
    ctx = mdc_ctx_new(eng->model, p.n_samples < 64 ? p.n_samples : 64);
    if (!ctx) {
        fprintf(stderr, "mdc complete: out of memory for the network context\n");
        goto done;
    }
    double t1 = mdc_cli_now();
    if (mdc_transition_run(eng, ctx, tr, on_progress, NULL, NULL, &err) < 0) {
        fprintf(stderr, "mdc complete: sampling failed: %s\n", err.msg);
        goto done;
    }
    double t2 = mdc_cli_now();
    int his, g, fut;
    mdc_transition_layout(tr, &his, &g, &fut);
    FILE *rf = NULL;
    if (report) {
        rf = fopen(report, "w");
        if (!rf) {
            fprintf(stderr, "mdc complete: cannot write %s\n", report);
            goto done;
        }
        fprintf(rf, "{\"command\": \"complete\", \"model\": ");
        mdc_cli_json_str(rf, model);
        fprintf(rf, ", \"from\": ");
        mdc_cli_json_str(rf, from);
        fprintf(rf, ", \"to\": ");
        mdc_cli_json_str(rf, to);
        fprintf(rf,
                ",\n \"gap\": %d, \"model_rate\": %g, \"steps\": %d, \"whole\": %s,\n"
                " \"place\": \"%s\", \"placement\": {\"yaw_deg\": %.3f, \"dx_m\": %.4f, "
                "\"dz_m\": %.4f},\n \"apart\": {\"distance_m\": %.4f, \"turn_deg\": %.2f}, "
                "\"warning\": ",
                g, a->rate, mdc_transition_steps_total(tr), whole ? "true" : "false",
                mdc_place_name(place), how.yaw * 180 / 3.14159265358979323846, how.dx, how.dz,
                apart, turn);
        if (warning[0])
            mdc_cli_json_str(rf, warning);
        else
            fprintf(rf, "null");
        fprintf(rf, ",\n \"samples\": [");
    }
    int ok = 1;
    for (int k = 0; k < p.n_samples && ok; k++) {
        mdc_motion_t *res = NULL, *full = NULL;
        char path[4096];
        sample_path(out, k, path, sizeof path);
        ok = 0;
        if (mdc_transition_result(tr, k, &res, &err) < 0) {
            fprintf(stderr, "mdc complete: %s: %s\n", path, err.msg);
            break;
        }
        /* The written sequence: A's tail (all of A with --whole), the gap, B's head (or all of
         * B, placed). The transition's own A and B frames are the input frames bit for bit. */
        int na = whole ? a->n_frames : his, nb = whole ? b->n_frames : fut;
        const mdc_motion_t *seq = res;
        if (whole) {
            mdc_motion_t *pre = mdc_motion_slice(a, 0, a->n_frames - his),
                         *post = mdc_motion_slice(b, fut, b->n_frames - fut), *tmp = NULL;
            if (pre && post && (tmp = mdc_motion_concat(pre, res)))
                full = mdc_motion_concat(tmp, post);
            mdc_motion_free(pre), mdc_motion_free(post), mdc_motion_free(tmp);
            if (!full) {
                fprintf(stderr, "mdc complete: out of memory\n");
                mdc_motion_free(res);
                break;
            }
            seq = full;
        }
        int counts[3] = {na, g, nb};
        const char *names[2] = {from, to};
        mdc_cli_rig_report_t rrep = {0};
        if (!rig.rig && (mdc_motion_write(seq, path, &err) < 0 ||
                         mdc_cli_layout_write(path, seq->rate, counts, 3, names, &err) < 0)) {
            fprintf(stderr, "mdc complete: %s: %s\n", path, err.msg);
            mdc_motion_free(res), mdc_motion_free(full);
            break;
        }
        if (rig.rig) {
            double mr = seq->rate;
            mdc_motion_t *pa = mdc_motion_slice(seq, 0, na), *pg = mdc_motion_slice(seq, na, g),
                         *pb = mdc_motion_slice(seq, na + g, nb);
            mdc_rig_part_t parts[3] = {
                {.pos = pa, .bvh = clip[0].bvh, .map = clip[0].map, .t0 = (a->n_frames - na) / mr},
                {.pos = pg},
                {.pos = pb,
                 .bvh = clip[1].bvh,
                 .map = clip[1].map,
                 .yaw = how.yaw,
                 .dx = how.dx,
                 .dz = how.dz},
            };
            int bad = !pa || !pg || !pb ||
                      mdc_cli_rig_write("complete", &rig, parts, 3, mr, path, k ? NULL : rig_joints,
                                        clip, 2, !quiet, &rrep);
            mdc_motion_free(pa), mdc_motion_free(pg), mdc_motion_free(pb);
            if (bad) {
                mdc_motion_free(res), mdc_motion_free(full);
                break;
            }
        }
        mdc_seam_stats_t seams;
        mdc_transition_seams(res, his, g, &seams);
        printf("%s %s: %d frames at %g Hz (A %d + generated %d + B %d); seam jumps "
               "pos %.3f/%.3f m, vel %.2f/%.2f m/s, acc %.1f/%.1f m/s^2\n",
               rig.rig ? "17-joint motion of" : "wrote", path, seq->n_frames, seq->rate, na, g, nb,
               seams.pos_jump[0], seams.pos_jump[1], seams.vel_jump[0], seams.vel_jump[1],
               seams.acc_jump[0], seams.acc_jump[1]);
        if (rf) {
            fprintf(rf, "%s\n  {\"path\": ", k ? "," : "");
            mdc_cli_json_str(rf, path);
            fprintf(rf,
                    ", \"frames\": %d, \"rate\": %g, \"layout\": [%d, %d, %d],\n"
                    "   \"seams\": {\"pos_m\": [%.5f, %.5f], \"vel_m_s\": [%.4f, %.4f], "
                    "\"acc_m_s2\": [%.3f, %.3f]}",
                    seq->n_frames, seq->rate, na, g, nb, seams.pos_jump[0], seams.pos_jump[1],
                    seams.vel_jump[0], seams.vel_jump[1], seams.acc_jump[0], seams.acc_jump[1]);
            if (rig.rig) {
                fprintf(rf,
                        ",\n   \"rig\": {\"frames\": %d, \"rate\": %g, \"seam_vel_deg_s\": "
                        "%.2f, \"seam_acc_deg_s2\": %.1f, \"clip_vel_p95_deg_s\": %.2f, "
                        "\"clip_acc_p95_deg_s2\": %.1f, \"worst_joint\": ",
                        rrep.frames, rrep.rate, rrep.vel, rrep.acc, rrep.vel95, rrep.acc95);
                mdc_cli_json_str(rf, rrep.worst_joint);
                fprintf(rf, ", \"worst_ratio\": %.3f}", rrep.worst_ratio);
            }
            fprintf(rf, "}");
        }
        mdc_motion_free(res), mdc_motion_free(full);
        ok = 1;
    }
    if (rf) {
        fprintf(rf, "],\n \"sampling_s\": %.4f, \"load_s\": %.4f}\n", t2 - t1, t1 - t0);
        if (fclose(rf) != 0) {
            fprintf(stderr, "mdc complete: cannot write %s\n", report);
            ok = 0;
        }
    }
    if (!ok) goto done;
    printf("sampling: %d steps x %d sample(s) in %.3f s (%d BLAS threads); load %.3f s\n",
           mdc_transition_steps_total(tr), p.n_samples, t2 - t1, threads, t1 - t0);
    status = 0;
done:
    mdc_cli_rig_close(&rig);
    mdc_cli_bvh_close(&clip[0]);
    mdc_cli_bvh_close(&clip[1]);
    mdc_ctx_free(ctx);
    mdc_transition_free(tr);
    mdc_motion_free(a);
    mdc_motion_free(b);
    mdc_engine_free(eng);
    return status;
}

MDC_COMMAND(complete, "generate the transition between two clips", run)
