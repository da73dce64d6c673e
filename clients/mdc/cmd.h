/*
 * cmd.h - subcommand registry of the `mdc` CLI.
 *
 * Each subcommand lives in its own file and registers itself at load time:
 *
 *   static int run(int argc, char **argv) { ... return 0; }   // argv[0] is the command name
 *   MDC_COMMAND(info, "print a model's configuration and parameter count", run)
 *
 * main.c dispatches `mdc NAME args...` to the command, and lists all of them for --help.
 * Exit codes: 0 success, 1 runtime failure (bad file, I/O), 2 usage error.
 */
#ifndef MDC_CLI_CMD_H
#define MDC_CLI_CMD_H

#include <stdio.h>

typedef int (*mdc_cmd_fn)(int argc, char **argv);

typedef struct mdc_cmd {
    const char *name;
    const char *summary;
    mdc_cmd_fn run;
} mdc_cmd_t;

void mdc_cli_register(const mdc_cmd_t *cmd);

#define MDC_COMMAND(name_, summary_, fn_)                                                          \
    static const mdc_cmd_t mdc_cmd_def_##name_ = {#name_, summary_, fn_};                          \
    __attribute__((constructor)) static void mdc_cmd_reg_##name_(void) {                           \
        mdc_cli_register(&mdc_cmd_def_##name_);                                                    \
    }

/* Shared helpers for commands (defined in main.c). */
/* Parses a base-10 int in [lo, hi]; prints "mdc NAME: --flag: ..." and returns -1 on error
 * (mdcc_parse_long / mdcc_parse_number with the program "mdc NAME"), for values inside a
 * flag's value (a list) and the FN rows of the option tables. */
int mdc_cli_int(const char *cmd, const char *flag, const char *s, long lo, long hi, long *out);
int mdc_cli_double(const char *cmd, const char *flag, const char *s, double lo, double hi,
                   double *out);
/* Sets OpenBLAS threads from --threads or $MDC_THREADS, default: all cores. Returns count. */
int mdc_cli_set_threads(int threads);
/* Monotonic seconds. */
double mdc_cli_now(void);
/* Writes s as a JSON string (quotes, backslash and control characters escaped). */
void mdc_cli_json_str(FILE *f, const char *s);

#endif
