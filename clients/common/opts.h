/*
 * clients/common/opts.h - option tables for the clients (mdc-load, mdc-stream and every `mdc`
 * subcommand): one table gives the flags, their parsing with range checks, and the option part
 * of --help, the way server/config.c's table does for mdcd.
 *
 *   static int n; static double eta; static const char *out;
 *   static const mdcc_opt_t table[] = {
 *       MDCC_TEXT(NULL, "options:"),
 *       MDCC_INT("--gap", "--gap N", "frames to generate", &n, 1, 1000000),
 *       MDCC_DOUBLE("--eta", "--eta E", "DDIM eta in [0, 1]", &eta, 0, 1),
 *       MDCC_STRING("--out", "--out FILE", "result\nsecond help line", &out),
 *   };
 *   for (int i = 1; i < argc; i++) {
 *       int rc = mdcc_opt_take("mdc-x", table, MDCC_N(table), argc, argv, &i);
 *       if (rc == MDCC_OPT_HELP) { usage(stdout); exit(0); }
 *       if (rc < 0) return -1;   // the message is printed: "mdc-x: --gap: expected ..."
 *   }
 *   mdcc_opt_help(stdout, table, MDCC_N(table), 19);   // in usage()
 *
 * Rows: an option row has a name ("--gap"); a row without a name (MDCC_TEXT) only prints in
 * the help: with a label it is laid out like an option ("(default)", "--from A --to B"), without
 * one its text is printed as it is (a section heading). An option whose label is NULL is parsed
 * but not listed (its help is on another row). Help text: lines separated by '\n', the first
 * beside the label (padded to `width` after two spaces, or two spaces after a longer label),
 * the others under it.
 *
 * Messages go to stderr in the programs' form "PROG: FLAG: expected ..., got 'VALUE'". A
 * program whose messages have another form (the `mdc` subcommands: "mdc CMD: FLAG: V is out of
 * range [LO, HI]", "mdc CMD: FLAG needs a value") describes it once in an mdcc_opt_style_t and
 * calls mdcc_opt_take_style. Rows several programs share (the sampler flags, the motion-input
 * flags) are a table of their own, placed into a program's table by an MDCC_GROUP row, which
 * may carry the group's own style; the first row whose name matches wins, so a program's own
 * row placed before a group takes that flag from the group. This is client code: it prints,
 * and never exits.
 */
#ifndef MDC_CLIENTS_COMMON_OPTS_H
#define MDC_CLIENTS_COMMON_OPTS_H

#include <stdint.h>
#include <stdio.h>

typedef enum mdcc_opt_kind {
    MDCC_OPT_TEXT,   /* help only */
    MDCC_OPT_FLAG,   /* no value: *(int *) dst = 1 */
    MDCC_OPT_INT,    /* *(int *) dst, an integer in [lo, hi] */
    MDCC_OPT_DOUBLE, /* *(double *) dst, a finite number in [lo, hi] */
    MDCC_OPT_U64,    /* *(uint64_t *) dst, an unsigned decimal integer; *(int *) seen = 1 */
    MDCC_OPT_STRING, /* *(const char **) dst = the argument (borrowed from argv) */
    MDCC_OPT_CHOICE, /* *(int *) dst = values[k] for the k-th of choices (NULL-terminated) */
    MDCC_OPT_FN,     /* fn(value, user): 0, or -1 with its message printed */
    MDCC_OPT_SET,    /* no value: *(int *) dst = (int) lo */
    MDCC_OPT_GROUP,  /* the rows of another table (group), parsed and listed in its place */
} mdcc_opt_kind_t;

/* How numbers are checked and reported. */
typedef enum mdcc_opt_numbers {
    MDCC_NUM_CLIENTS, /* "PROG: FLAG: expected an integer in [LO, HI], got 'S'" (mdcc_parse_int) */
    MDCC_NUM_MDC,     /* "PROG: FLAG: expected an integer, got 'S'" or "PROG: FLAG: V is out of
                         range [LO, HI]" (mdcc_parse_long, mdcc_parse_number) */
} mdcc_opt_numbers_t;

/* The messages of one program (or one group of rows). Formats take (prog, flag or argument).
 * A NULL format means the clients' default, except where said. */
typedef struct mdcc_opt_style {
    const char *prog; /* "mdc compose" */
    mdcc_opt_numbers_t numbers;
    int equals;               /* value rows also accept --flag=VALUE */
    const char *missing;      /* a value row last on the line: "%s: %s needs a value\n" */
    const char *unknown;      /* "%s: unknown option %s\n"; NULL: nothing is printed and
                                 mdcc_opt_take_style returns MDCC_OPT_UNKNOWN */
    const char *stray;        /* an argument not starting with "--"; NULL: as an unknown one */
    int unknown_last_missing; /* an unknown option last on the line gets `missing` (the `mdc`
                                 commands read the value before they look at the name) */
    void (*usage)(FILE *);    /* printed to stderr after `unknown` when set */
    int usage_on_missing;     /* and after `missing` too */
} mdcc_opt_style_t;

typedef struct mdcc_opt {
    mdcc_opt_kind_t kind;
    const char *name;  /* "--gap"; NULL for a help-only row */
    const char *label; /* help column: "--gap N"; NULL: not listed */
    const char *help;  /* '\n'-separated lines */
    void *dst;
    double lo, hi;                            /* INT, DOUBLE */
    const char *const *choices;               /* CHOICE */
    const int *values;                        /* CHOICE: NULL means the index itself */
    int (*fn)(const char *value, void *user); /* FN */
    void *user;                               /* FN; U64: int *seen */
    int size;                                 /* INT: sizeof *dst (0: int; 8: int64_t) */
    const struct mdcc_opt *group;             /* GROUP: its rows */
    int n_group;                              /* GROUP */
    const mdcc_opt_style_t *style;            /* GROUP: its messages; NULL: the caller's */
} mdcc_opt_t;

#define MDCC_N(table) ((int) (sizeof(table) / sizeof *(table)))
/* A numeric macro as a string, for help text: MDCC_STR(MDC_TRANSITION_MAX_GAP) is "3000". */
#define MDCC_STR_(x) #x
#define MDCC_STR(x)  MDCC_STR_(x)
/* One row each; fields not named stay zero. */
#define MDCC_TEXT(label_, help_)                                                                   \
    { .kind = MDCC_OPT_TEXT, .label = label_, .help = help_ }
#define MDCC_FLAG(name_, label_, help_, dst_)                                                      \
    { .kind = MDCC_OPT_FLAG, .name = name_, .label = label_, .help = help_, .dst = dst_ }
#define MDCC_INT(name_, label_, help_, dst_, lo_, hi_)                                             \
    {                                                                                              \
        .kind = MDCC_OPT_INT, .name = name_, .label = label_, .help = help_, .dst = dst_,          \
        .lo = lo_, .hi = hi_                                                                       \
    }
/* An integer into a long, int64_t or uint64_t (a range within int64_t). */
#define MDCC_INT64(name_, label_, help_, dst_, lo_, hi_)                                           \
    {                                                                                              \
        .kind = MDCC_OPT_INT, .name = name_, .label = label_, .help = help_, .dst = dst_,          \
        .lo = lo_, .hi = hi_, .size = (int) sizeof *(dst_)                                         \
    }
#define MDCC_DOUBLE(name_, label_, help_, dst_, lo_, hi_)                                          \
    {                                                                                              \
        .kind = MDCC_OPT_DOUBLE, .name = name_, .label = label_, .help = help_, .dst = dst_,       \
        .lo = lo_, .hi = hi_                                                                       \
    }
#define MDCC_U64(name_, label_, help_, dst_, seen_)                                                \
    {                                                                                              \
        .kind = MDCC_OPT_U64, .name = name_, .label = label_, .help = help_, .dst = dst_,          \
        .user = seen_                                                                              \
    }
#define MDCC_STRING(name_, label_, help_, dst_)                                                    \
    { .kind = MDCC_OPT_STRING, .name = name_, .label = label_, .help = help_, .dst = dst_ }
#define MDCC_CHOICE(name_, label_, help_, dst_, choices_, values_)                                 \
    {                                                                                              \
        .kind = MDCC_OPT_CHOICE, .name = name_, .label = label_, .help = help_, .dst = dst_,       \
        .choices = choices_, .values = values_                                                     \
    }
#define MDCC_FN(name_, label_, help_, fn_, user_)                                                  \
    { .kind = MDCC_OPT_FN, .name = name_, .label = label_, .help = help_, .fn = fn_, .user = user_ }

/* No value: *(int *) dst = value (a --no-X flag that clears, --ground / --no-ground). */
#define MDCC_SET(name_, label_, help_, dst_, value_)                                               \
    {                                                                                              \
        .kind = MDCC_OPT_SET, .name = name_, .label = label_, .help = help_, .dst = dst_,          \
        .lo = value_                                                                               \
    }
#define MDCC_GROUP(rows_, n_, style_)                                                              \
    { .kind = MDCC_OPT_GROUP, .group = rows_, .n_group = n_, .style = style_ }

enum { MDCC_OPT_HELP = 1, MDCC_OPT_UNKNOWN = 2 };

/* Takes argv[*i] (and its value, advancing *i): 0 done; MDCC_OPT_HELP for --help or -h (the
 * program prints its usage to stdout and exits 0); -1 with the message printed for an
 * unknown option ("PROG: unknown option --x (see --help)"), a non-option argument, a missing
 * value or a bad one. */
int mdcc_opt_take(const char *prog, const mdcc_opt_t *t, int n, int argc, char **argv, int *i);
/* The same with a program's messages (see mdcc_opt_style_t); returns MDCC_OPT_UNKNOWN, with
 * nothing printed and *i unchanged, for an unknown option when style->unknown is NULL. */
int mdcc_opt_take_style(const mdcc_opt_style_t *style, const mdcc_opt_t *t, int n, int argc,
                        char **argv, int *i);

/* The option rows of a usage text. */
void mdcc_opt_help(FILE *f, const mdcc_opt_t *t, int n, int width);

/* Number parsers with the clients' messages: 0, or -1 with
 * "PROG: FLAG: expected an integer in [LO, HI], got 'S'" (or "a number") on stderr. */
int mdcc_parse_int(const char *prog, const char *flag, const char *s, long lo, long hi, int *out);
int mdcc_parse_double(const char *prog, const char *flag, const char *s, double lo, double hi,
                      double *out);
/* The same with the `mdc` commands' messages (MDCC_NUM_MDC): 0, or -1 with
 * "PROG: FLAG: expected an integer, got 'S'" (or "a number"; NaN is not one) or
 * "PROG: FLAG: V is out of range [LO, HI]" on stderr. */
int mdcc_parse_long(const char *prog, const char *flag, const char *s, long lo, long hi, long *out);
int mdcc_parse_number(const char *prog, const char *flag, const char *s, double lo, double hi,
                      double *out);
/* "PROG: FLAG: expected an unsigned integer, got 'S'": no sign, no overflow. */
int mdcc_parse_u64(const char *prog, const char *flag, const char *s, uint64_t *out);

/* --server HOST:PORT, HOST (port 8700), ws://HOST:PORT/ or [IPv6]:PORT: 0, or -1 with
 * "PROG: --server: expected HOST:PORT or ws://HOST:PORT/, got 'S'" printed. */
int mdcc_parse_server(const char *prog, const char *s, char *host, size_t host_cap, int *port);

/* An FN row for --skeleton MAP (user: the program's name): the table every BVH this process
 * reads goes through (core/skelmap.h); 0, or -1 with "PROG: --skeleton: why" printed. */
int mdcc_opt_skeleton(const char *value, void *prog);

#endif
