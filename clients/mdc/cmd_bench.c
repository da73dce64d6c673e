/*
 * cmd_bench.c - `mdc bench`: timing cases, starting with one DDIM step of the network.
 *
 * The "step" case times what a sampler does per step at batch B: one mdc_model_forward
 * over B windows (every row conditioned, mixed timesteps) plus the DDIM eta = 0 update. It
 * reports ms/step (median of the timed reps), the achieved GFLOP/s from
 * mdc_model_forward_flops, and — measured in the same run, on the same GEMM shapes the
 * forward issues (model_prof.h) — the rate cblas_sgemm reaches alone, weighted by each
 * shape's share of the flops: total GEMM flops / sum over shapes of count x time per call.
 * The ratio of the two says how much of the BLAS ceiling the whole forward keeps. The
 * isolated GEMMs run with warm caches (the same operands every call), while the forward
 * streams every weight from memory once per step, so at small batches the ceiling is
 * optimistic; at batch >= 32 both are compute-bound.
 *
 * Cases register themselves (bench.h), so other files add theirs without touching this one.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cblas.h>

#include "bench.h"
#include "cmd.h"
#include "opts.h"
#include "model.h"
#include "model_prof.h"
#include "rng.h"

/* ------------------------------------------------------------------ case registry */

#define MAX_CASES 32
static const mdc_bench_case_t *cases[MAX_CASES];
static int n_cases;

void mdc_bench_register(const mdc_bench_case_t *c) {
    if (n_cases < MAX_CASES) cases[n_cases++] = c;
}

static const mdc_bench_case_t *find_case(const char *name) {
    for (int i = 0; i < n_cases; i++)
        if (!strcmp(cases[i]->name, name)) return cases[i];
    return NULL;
}

void mdc_bench_json(const mdc_bench_opts_t *o, const char *case_name, const char *fields, ...) {
    fprintf(o->json, "{\"case\":\"%s\",\"corename\":\"%s\",\"threads\":%d", case_name,
            o->corename, o->threads);
    if (fields && *fields) {
        fputc(',', o->json);
        va_list ap;
        va_start(ap, fields);
        vfprintf(o->json, fields, ap);
        va_end(ap);
    }
    fputs("}\n", o->json);
    fflush(o->json);
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *) a, y = *(const double *) b;
    return x < y ? -1 : x > y;
}

double mdc_bench_median(double *v, int n) {
    if (n <= 0) return 0;
    qsort(v, (size_t) n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* ------------------------------------------------------------------ the "step" case */

static void fill_uniform(float *p, size_t n, mdc_rng_t *r, float scale) {
    for (size_t i = 0; i < n; i++) p[i] = (float) ((2.0 * mdc_rng_uniform(r) - 1.0) * scale);
}

/* Seconds per call of C (M,N) = A (M,K) W^T on warm operands: best of 3 rounds. */
static double time_gemm(int M, int N, int K) {
    float *A = malloc(sizeof(float) * (size_t) M * K), *W = malloc(sizeof(float) * (size_t) N * K);
    float *C = malloc(sizeof(float) * (size_t) M * N);
    if (!A || !W || !C) {
        free(A), free(W), free(C);
        return -1;
    }
    mdc_rng_t r;
    mdc_rng_seed(&r, 5);
    fill_uniform(A, (size_t) M * K, &r, 1.0f);
    fill_uniform(W, (size_t) N * K, &r, 0.05f);
#define GEMM()                                                                                 \
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, M, N, K, 1.0f, A, K, W, K, 1.0f, C, N)
    memset(C, 0, sizeof(float) * (size_t) M * N);
    GEMM();
    double t0 = mdc_cli_now();
    GEMM();
    double one = mdc_cli_now() - t0;
    int calls = one > 0 ? (int) (0.04 / one) : 1000;
    if (calls < 3) calls = 3;
    if (calls > 2000) calls = 2000;
    double best = 1e30;
    for (int round = 0; round < 3; round++) {
        t0 = mdc_cli_now();
        for (int i = 0; i < calls; i++) GEMM();
        double per = (mdc_cli_now() - t0) / calls;
        if (per < best) best = per;
    }
#undef GEMM
    free(A), free(W), free(C);
    return best;
}

static int run_step(const mdc_bench_opts_t *o) {
    mdc_error_t err = {0};
    mdc_model_t *m = NULL;
    const char *label = o->model_path ? o->model_path : o->config_name;
    if (o->model_path) {
        if (mdc_model_load(o->model_path, &m, &err) < 0) {
            fprintf(stderr, "mdc bench: %s\n", err.msg);
            return 1;
        }
    } else {
        mdc_model_config_t cfg;
        if (mdc_model_config_named(o->config_name, &cfg, &err) < 0 ||
            mdc_model_new(&cfg, &m, &err) < 0) {
            fprintf(stderr, "mdc bench: --config: %s\n", err.msg);
            return 1;
        }
        /* random weights everywhere (a trained model has no zero layers) */
        mdc_model_init(m, 1);
        mdc_rng_t r;
        mdc_rng_seed(&r, 2);
        float *p = mdc_model_params(m);
        for (size_t i = 0; i < mdc_model_n_params(m); i++)
            p[i] += (float) ((2.0 * mdc_rng_uniform(&r) - 1.0) * 0.02);
    }
    const mdc_model_config_t *cfg = mdc_model_get_config(m);
    const size_t KF = (size_t) cfg->n_coef * cfg->n_feat;
    fprintf(o->out,
            "mdc bench step: %s (%zu params, %d blocks, latent %d, gate %d), OpenBLAS %s, "
            "%d thread%s\n",
            label, mdc_model_n_params(m), cfg->n_blocks, cfg->latent, cfg->gate, o->corename,
            o->threads, o->threads == 1 ? "" : "s");
    fprintf(o->out, "%6s %9s %9s %9s %14s %7s %7s %10s\n", "batch", "ms/step", "min ms",
            "GFLOP/s", "sgemm GFLOP/s", "ratio", "best", "windows/s");
    int status = 0;
    for (int bi = 0; bi < o->n_batches; bi++) {
        const int B = o->batches[bi];
        mdc_ctx_t *ctx = mdc_ctx_new(m, B);
        float *x = malloc(sizeof(float) * B * KF), *cond = malloc(sizeof(float) * B * KF);
        float *eps = malloc(sizeof(float) * B * KF), *xn = malloc(sizeof(float) * B * KF);
        int *t = malloc(sizeof(int) * (size_t) B);
        if (!ctx || !x || !cond || !eps || !xn || !t) {
            fprintf(stderr, "mdc bench: out of memory at batch %d\n", B);
            status = 1;
        } else {
            mdc_rng_t r;
            mdc_rng_seed(&r, 3);
            mdc_rng_normal_fill(&r, x, B * KF);
            mdc_rng_normal_fill(&r, cond, B * KF);
            for (int b = 0; b < B; b++) t[b] = 1 + (int) mdc_rng_below(&r, (uint64_t) cfg->n_steps - 1);
            /* DDIM eta = 0 between two fixed levels: x0 = (x - s1 eps)/s0, x' = a x0 + b eps */
            const float s0 = 0.70163f, s1 = 0.71254f, a = 0.73432f, bb = 0.67881f;
            double times[1000];
            int reps = o->reps > 0 ? o->reps : 1000, done = 0;
            double t_start = 0;
            for (int it = 0; it < o->warmup + reps && done < 1000; it++) {
                double t0 = mdc_cli_now();
                if (it == o->warmup) t_start = t0;
                if (mdc_model_forward(m, ctx, B, x, t, cond, NULL, eps) < 0) {
                    fprintf(stderr, "mdc bench: forward failed at batch %d\n", B);
                    status = 1;
                    break;
                }
                for (size_t k = 0; k < B * KF; k++) xn[k] = a * ((x[k] - s1 * eps[k]) / s0) + bb * eps[k];
                double dt = mdc_cli_now() - t0;
                if (it >= o->warmup) times[done++] = dt;
                /* auto reps: about a second, at least 5 */
                if (o->reps <= 0 && done >= 5 && mdc_cli_now() - t_start > 1.0) break;
            }
            if (status == 0 && done > 0) {
                double tmin = times[0];
                for (int i = 1; i < done; i++) tmin = fmin(tmin, times[i]);
                double med = mdc_bench_median(times, done);
                double flops = mdc_model_forward_flops(cfg, B);
                mdc_gemm_shape_t sh[MDC_MODEL_MAX_GEMM_SHAPES];
                int ns = mdc_model_gemm_shapes(cfg, B, sh, MDC_MODEL_MAX_GEMM_SHAPES);
                double gflop = 0, gtime = 0;
                for (int s = 0; s < ns; s++) {
                    double per = time_gemm(sh[s].M, sh[s].N, sh[s].K);
                    gflop += 2.0 * sh[s].M * sh[s].N * sh[s].K * sh[s].count;
                    gtime += per * sh[s].count;
                }
                double rate = flops / med / 1e9, ceil = gflop / gtime / 1e9;
                /* "best": the fastest rep against the best-of-3 ceiling, the fairer pairing
                 * when other processes share the cores */
                double best = flops / tmin / 1e9 / ceil;
                fprintf(o->out, "%6d %9.2f %9.2f %9.1f %14.1f %7.2f %7.2f %10.1f\n", B, med * 1e3,
                        tmin * 1e3, rate, ceil, rate / ceil, best, B / med);
                mdc_bench_json(o, "step",
                               "\"config\":\"%s\",\"params\":%zu,\"batch\":%d,\"reps\":%d,"
                               "\"ms_per_step\":%.4f,\"ms_min\":%.4f,\"gflop_per_step\":%.5f,"
                               "\"gflops\":%.2f,\"sgemm_gflops\":%.2f,\"ratio\":%.3f,"
                               "\"ratio_best\":%.3f,\"windows_per_s\":%.1f",
                               label, mdc_model_n_params(m), B, done, med * 1e3, tmin * 1e3,
                               flops / 1e9, rate, ceil, rate / ceil, best, B / med);
            }
        }
        mdc_ctx_free(ctx);
        free(x), free(cond), free(eps), free(xn), free(t);
        if (status) break;
    }
    mdc_model_free(m);
    return status;
}

MDC_BENCH_CASE(step, "one DDIM step (network forward + update) per batch size", run_step)

/* ------------------------------------------------------------------ the command */

static int parse_batches(const char *s, mdc_bench_opts_t *o) {
    o->n_batches = 0;
    char buf[256];
    snprintf(buf, sizeof buf, "%s", s);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        long v;
        if (o->n_batches == MDC_BENCH_MAX_BATCHES) {
            fprintf(stderr, "mdc bench: --batches: at most %d sizes\n", MDC_BENCH_MAX_BATCHES);
            return -1;
        }
        if (mdc_cli_int("bench", "--batches", tok, 1, 4096, &v) < 0) return -1;
        o->batches[o->n_batches++] = (int) v;
    }
    if (!o->n_batches) {
        fprintf(stderr, "mdc bench: --batches: empty list\n");
        return -1;
    }
    return 0;
}

/* The command line: rows point into opt (filled by parse_args); usage() lists them. */
static struct {
    mdc_bench_opts_t o;
    const char *json_path;
    const mdc_bench_case_t *sel[MAX_CASES];
    int n_sel, list;
    long threads;
} opt;

static int opt_batches(const char *val, void *user) {
    (void) user;
    return parse_batches(val, &opt.o);
}

static int opt_case(const char *val, void *user) {
    (void) user;
    char buf[256];
    snprintf(buf, sizeof buf, "%s", val);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        const mdc_bench_case_t *c = find_case(tok);
        if (!c) {
            fprintf(stderr, "mdc bench: unknown case '%s' (mdc bench --list)\n", tok);
            return -1;
        }
        if (opt.n_sel < MAX_CASES) opt.sel[opt.n_sel++] = c;
    }
    return 0;
}

static const mdcc_opt_t options[] = {
    MDCC_STRING("--config", "--config NAME", "paper (default), humanmac, default, tiny",
                &opt.o.config_name),
    MDCC_INT64("--threads", "--threads N", "OpenBLAS threads (default $MDC_THREADS or all cores)",
               &opt.threads, 1, 1024),
    MDCC_INT("--reps", "--reps R", "timed reps per batch (default: about 1 s, at least 5)",
             &opt.o.reps, 1, 1000),
    /* in the usage line */
    MDCC_STRING("--model", NULL, NULL, &opt.o.model_path),
    MDCC_FN("--batches", NULL, NULL, opt_batches, NULL),
    MDCC_INT("--warmup", NULL, NULL, &opt.o.warmup, 0, 1000),
    MDCC_STRING("--json", NULL, NULL, &opt.json_path),
    MDCC_FN("--case", NULL, NULL, opt_case, NULL),
    MDCC_FLAG("--list", NULL, NULL, &opt.list),
    MDCC_TEXT(NULL, "cases:"),
};

static void usage(FILE *f) {
    fprintf(f, "usage: mdc bench [--case NAME[,NAME...] | --NAME] [--config NAME | --model FILE]\n"
               "                 [--batches 1,8,32,64] [--threads N] [--reps R] [--warmup W]\n"
               "                 [--json FILE] [--list]\n\n"
               "Times benchmark cases and writes one JSON line per measurement to stdout (the\n"
               "table then goes to stderr) or to --json FILE (the table goes to stdout).\n");
    mdcc_opt_help(f, options, MDCC_N(options), 16);
    for (int i = 0; i < n_cases; i++) fprintf(f, "  %-10s %s\n", cases[i]->name, cases[i]->summary);
}

/* Unknown options come back (MDCC_OPT_UNKNOWN): --NAME selects a case. */
static const mdcc_opt_style_t style = {
    .prog = "mdc bench",
    .numbers = MDCC_NUM_MDC,
    .missing = "%s: %s needs a value\n",
};

/* 0 parsed, 1 done (--help or --list printed), -1 usage error (printed). */
static int parse_args(int argc, char **argv) {
    opt.o = (mdc_bench_opts_t){
        .config_name = "paper", .batches = {1, 8, 32, 64}, .n_batches = 4, .warmup = 3};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int rc = mdcc_opt_take_style(&style, options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            return 1;
        }
        if (rc == MDCC_OPT_UNKNOWN) {
            if (strncmp(a, "--", 2) || !find_case(a + 2)) {
                fprintf(stderr, "mdc bench: unknown option '%s'\n\n", a);
                usage(stderr);
                return -1;
            }
            if (opt.n_sel < MAX_CASES) opt.sel[opt.n_sel++] = find_case(a + 2);
        } else if (rc != 0) {
            return -1;
        }
        if (opt.list) {
            for (int k = 0; k < n_cases; k++) printf("%s\t%s\n", cases[k]->name, cases[k]->summary);
            return 1;
        }
    }
    return 0;
}

static int run(int argc, char **argv) {
    int pr = parse_args(argc, argv);
    if (pr != 0) return pr > 0 ? 0 : 2;
    mdc_bench_opts_t o = opt.o;
    const char *json_path = opt.json_path;
    const mdc_bench_case_t **sel = opt.sel;
    int n_sel = opt.n_sel;
    long threads = opt.threads;
    if (!n_sel) sel[n_sel++] = find_case("step");
    o.threads = mdc_cli_set_threads((int) threads);
    o.corename = openblas_get_corename();
    if (!o.corename) o.corename = "unknown";
    FILE *jf = NULL;
    if (json_path) {
        jf = fopen(json_path, "w");
        if (!jf) {
            perror(json_path);
            return 1;
        }
        o.json = jf;
        o.out = stdout;
    } else {
        o.json = stdout;
        o.out = stderr;
    }
    int rc = 0;
    for (int i = 0; i < n_sel && !rc; i++) rc = sel[i]->run(&o);
    if (jf && fclose(jf) != 0) {
        perror(json_path);
        rc = 1;
    }
    return rc;
}

MDC_COMMAND(bench, "time the network and other cases (ms/step, GFLOP/s vs sgemm)", run)
