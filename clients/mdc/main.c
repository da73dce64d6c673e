/*
 * main.c - the `mdc` command-line tool: dispatch to self-registered subcommands.
 *
 * `mdc` is the offline face of libmdc_core: inspect models, complete transitions, train,
 * evaluate, synthesise IMU, convert motion files and benchmark, without the daemon.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cblas.h>

#include "cmd.h"
#include "opts.h"

#define MAX_CMDS 64
static const mdc_cmd_t *cmds[MAX_CMDS];
static int n_cmds;

void mdc_cli_register(const mdc_cmd_t *cmd) {
    if (n_cmds < MAX_CMDS) cmds[n_cmds++] = cmd;
}

static int cmp_cmd(const void *a, const void *b) {
    return strcmp((*(const mdc_cmd_t *const *) a)->name, (*(const mdc_cmd_t *const *) b)->name);
}

static void usage(FILE *f) {
    fprintf(f, "usage: mdc COMMAND [options]   (mdc COMMAND --help for its options)\n\n"
               "commands:\n");
    for (int i = 0; i < n_cmds; i++) fprintf(f, "  %-10s %s\n", cmds[i]->name, cmds[i]->summary);
    fprintf(f, "\nmdc %s\n", MDC_VERSION);
}

void mdc_cli_json_str(FILE *f, const char *s) {
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char) *s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

/* The option tables' number checks and messages (clients/common/opts.h, MDCC_NUM_MDC). */
int mdc_cli_int(const char *cmd, const char *flag, const char *s, long lo, long hi, long *out) {
    char prog[64];
    snprintf(prog, sizeof prog, "mdc %s", cmd);
    return mdcc_parse_long(prog, flag, s, lo, hi, out);
}

int mdc_cli_double(const char *cmd, const char *flag, const char *s, double lo, double hi,
                   double *out) {
    char prog[64];
    snprintf(prog, sizeof prog, "mdc %s", cmd);
    return mdcc_parse_number(prog, flag, s, lo, hi, out);
}

extern void openblas_set_num_threads(int);
extern int openblas_get_num_procs(void);

int mdc_cli_set_threads(int threads) {
    if (threads <= 0) {
        const char *e = getenv("MDC_THREADS");
        threads = e && atoi(e) > 0 ? atoi(e) : openblas_get_num_procs();
    }
    if (threads < 1) threads = 1;
    openblas_set_num_threads(threads);
    return threads;
}

double mdc_cli_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv) {
    qsort(cmds, n_cmds, sizeof cmds[0], cmp_cmd);
    if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h") ||
        !strcmp(argv[1], "help")) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("mdc %s\n", MDC_VERSION);
        return 0;
    }
    for (int i = 0; i < n_cmds; i++)
        if (!strcmp(argv[1], cmds[i]->name)) return cmds[i]->run(argc - 1, argv + 1);
    fprintf(stderr, "mdc: unknown command '%s'\n\n", argv[1]);
    usage(stderr);
    return 2;
}
