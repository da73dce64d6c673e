/*
 * config.c - the configuration table and everything generated from it.
 *
 * Design: each option is one row (name, type, bounds, default, help, offset into
 * srv_config_t), as redis's config.c does it. Defaults, the file parser, the flag parser,
 * --help and --print-config all walk the same rows, so an option added here is documented,
 * range-checked and printable at once. Values are parsed strictly: trailing garbage, overflow
 * and out-of-range numbers are refused with the bounds in the message.
 */
#include "config.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "log.h"

enum opt_type { OPT_INT, OPT_DOUBLE, OPT_STRING };

typedef struct opt {
    const char *name;
    int type;
    double min, max; /* bounds for numbers */
    const char *def; /* default as text, parsed by the same code as user input */
    size_t off;
    const char *help;
} opt_t;

#define OFF(f) offsetof(srv_config_t, f)

static const opt_t opts[] = {
    {"listen", OPT_STRING, 0, 0, "127.0.0.1", OFF(listen), "address to bind (0.0.0.0 for all)"},
    {"port", OPT_INT, 0, 65535, "8700", OFF(port), "TCP port for WebSocket and HTTP; 0 = any free"},
    {"model", OPT_STRING, 0, 0, "models/default.safetensors", OFF(model),
     "model weights (safetensors); SIGHUP reloads it"},
    {"workers", OPT_INT, 1, 256, "1", OFF(workers), "compute worker threads"},
    {"threads", OPT_INT, 0, 256, "0", OFF(threads),
     "OpenBLAS threads per worker; 0 = cores / workers (workers x threads is clamped to cores)"},
    {"max_batch", OPT_INT, 1, 4096, "32", OFF(max_batch),
     "rows (samples) per batched network evaluation"},
    {"queue_size", OPT_INT, 1, 1000000, "256", OFF(queue_size),
     "accepted requests waiting for a worker; beyond it clients get `busy`"},
    {"max_message_bytes", OPT_INT, 1024, 1 << 30, "1048576", OFF(max_message_bytes),
     "largest client message in bytes (larger ones are answered `too_large`); parsing may "
     "take about 70x this in memory"},
    {"max_frames", OPT_INT, 1, 1000000, "1000", OFF(max_frames), "frames per input clip"},
    {"max_gap", OPT_INT, 1, 1000000, "1000", OFF(max_gap), "generated frames per request"},
    {"max_samples", OPT_INT, 1, 4096, "8", OFF(max_samples), "samples per request (<= max_batch)"},
    {"max_steps", OPT_INT, 1, 1000, "1000", OFF(max_steps), "sampler steps per request"},
    {"max_output_bytes", OPT_INT, 65536, 1 << 30, "33554432", OFF(max_output_bytes),
     "bytes queued to one connection; a client that stops reading past this is closed"},
    {"max_connections", OPT_INT, 1, 1000000, "4096", OFF(max_connections),
     "open WebSocket connections; more are refused"},
    {"max_inflight", OPT_INT, 1, 100000, "16", OFF(max_inflight),
     "requests queued or running per connection (more are answered `busy`)"},
    {"default_steps", OPT_INT, 1, 1000, "50", OFF(default_steps),
     "DDIM sampler steps when a request names none"},
    {"latency_rows", OPT_INT, 0, 4096, "0", OFF(latency_rows),
     "latency scheduling: while a request waits for its early frames or nears its deadline, a "
     "step takes those first and at most this many rows in all (the others wait a step or a "
     "few); 0 = off: every running request steps every time"},
    {"progress_every", OPT_INT, 1, 1000, "10", OFF(progress_every),
     "sampler steps between `progress` messages"},
    {"frames_per_chunk", OPT_INT, 1, 100000, "32", OFF(frames_per_chunk),
     "frames (and IMU samples) per streamed chunk"},
    {"ping_interval", OPT_INT, 1, 3600, "20", OFF(ping_interval),
     "seconds a connection may be idle before the server pings it"},
    {"ping_timeout", OPT_INT, 1, 3600, "20", OFF(ping_timeout),
     "seconds after the ping before an unresponsive connection is dropped"},
    {"log_level", OPT_STRING, 0, 0, "info", OFF(log_level), "debug, info, warn or error"},
    {"web_root", OPT_STRING, 0, 0, "clients/web", OFF(web_root),
     "folder served at / (404 when absent)"},
    {"drain_timeout", OPT_DOUBLE, 0.1, 3600, "30", OFF(drain_timeout),
     "seconds SIGTERM waits for accepted requests before ending them with `shutting_down`"},
    {"max_sensors", OPT_INT, 0, 16, "16", OFF(max_sensors), "IMU sensors per request"},
    {"max_clips", OPT_INT, 2, 1024, "64", OFF(max_clips),
     "clips per `compose` request (each junction between two is generated)"},
    {"max_rate", OPT_DOUBLE, 1, 1000, "1000", OFF(max_rate),
     "largest clip or IMU sample rate in Hz a request may give"},
    {"max_chunk", OPT_INT, 1, 100000, "1000", OFF(max_chunk),
     "frames per reply message a request may ask for (`chunk`)"},
    {"max_deadline_ms", OPT_DOUBLE, 1, 86400000, "600000", OFF(max_deadline_ms),
     "largest `deadline_ms` a request may carry"},
    {"max_header_bytes", OPT_INT, 1024, 65536, "4096", OFF(max_header_bytes),
     "bytes of HTTP request headers (the WebSocket handshake included); more is refused"},
    {"token_file", OPT_STRING, 0, 0, "", OFF(token_file),
     "file holding a bearer token (e.g. $CREDENTIALS_DIRECTORY/token); when set, WebSocket "
     "upgrades and /metrics need `Authorization: Bearer TOKEN` (401 otherwise); \"\" = off"},
    {"allowed_origins", OPT_STRING, 0, 0, "", OFF(allowed_origins),
     "comma list of Origin values allowed to open WebSockets (403 otherwise; requests without "
     "Origin are allowed); \"\" = any"},
    {"max_connections_per_address", OPT_INT, 0, 1000000, "0", OFF(max_connections_per_address),
     "open WebSocket connections per client address (429 beyond it); 0 = no cap"},
    {"trusted_proxies", OPT_STRING, 0, 0, "", OFF(trusted_proxies),
     "comma list of proxy addresses (numeric, exact) whose X-Real-IP header names the client "
     "for max_connections_per_address; from any other peer the header is ignored"},
    {"tls_cert", OPT_STRING, 0, 0, "", OFF(tls_cert),
     "PEM certificate (chain) for TLS: the port then speaks wss:// and https:// only; \"\" = off"},
    {"tls_key", OPT_STRING, 0, 0, "", OFF(tls_key), "PEM private key of tls_cert"},
    {"tls_ca", OPT_STRING, 0, 0, "", OFF(tls_ca),
     "PEM CA bundle; when set, clients must present a certificate it signed (mutual TLS)"},
    /* The defaults are `mdc quality` on ../shared/data (CMU and Bandai, 2283 windows of the
     * bundled model's layout): docs/SERVER.md, "Quality", has the command and the table. */
    {"quality_p95_seam_pos", OPT_DOUBLE, 0, 100, "0.09534", OFF(quality_p95_seam_pos),
     "real motion's 95th percentile of a transition's seam position jump (m); transitions "
     "above it count in mdcd_transition_above_p95_total"},
    {"quality_p95_seam_vel", OPT_DOUBLE, 0, 100000, "1.474", OFF(quality_p95_seam_vel),
     "the same for the seam velocity jump (m/s)"},
    {"quality_p95_seam_acc", OPT_DOUBLE, 0, 1e7, "70.71", OFF(quality_p95_seam_acc),
     "the same for the seam acceleration jump (m/s^2)"},
    {"quality_p95_floor_depth", OPT_DOUBLE, 0, 100, "0.0021", OFF(quality_p95_floor_depth),
     "the same for the deepest ankle under the known frames' floor (m)"},
    {"quality_p95_floor_below", OPT_DOUBLE, 0, 1, "0", OFF(quality_p95_floor_below),
     "the same for the share of generated frames with an ankle more than 1 cm under it"},
    {"quality_p95_skating", OPT_DOUBLE, 0, 1, "0.4615", OFF(quality_p95_skating),
     "the same for the share of frame steps with a skating ankle"},
    {"quality_generations", OPT_INT, 1, 16, "3", OFF(quality_generations),
     "model generations (the current one and the ones before it) whose quality series "
     "/metrics keeps"},
};
#define N_OPTS (sizeof opts / sizeof opts[0])

static void fail(char *why, size_t n, const char *fmt, const char *a, const char *b) {
    if (why && n) snprintf(why, n, fmt, a, b);
}

static const opt_t *find(const char *key) {
    char norm[64];
    size_t i = 0;
    for (; key[i] && i < sizeof norm - 1; i++) norm[i] = key[i] == '-' ? '_' : key[i];
    norm[i] = 0;
    for (size_t k = 0; k < N_OPTS; k++)
        if (strcmp(opts[k].name, norm) == 0) return &opts[k];
    return NULL;
}

static int set_opt(srv_config_t *cfg, const opt_t *o, const char *value, char *why, size_t n) {
    char *base = (char *) cfg;
    if (o->type == OPT_STRING) {
        char **dst = (char **) (base + o->off);
        char *s = strdup(value);
        if (!s) return -1;
        free(*dst);
        *dst = s;
        if (strcmp(o->name, "log_level") == 0 && srv_log_level_parse(s) < 0) {
            fail(why, n, "%s: '%s' is not one of debug, info, warn, error", o->name, value);
            return -1;
        }
        return 0;
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(value, &end);
    if (end == value || errno == ERANGE || !isfinite(v)) {
        fail(why, n, "%s: '%s' is not a number", o->name, value);
        return -1;
    }
    while (*end && isspace((unsigned char) *end)) end++;
    if (*end) {
        fail(why, n, "%s: '%s' has trailing characters", o->name, value);
        return -1;
    }
    if (v < o->min || v > o->max) {
        char range[96];
        snprintf(range, sizeof range, "%s must be in [%g, %g]", value, o->min, o->max);
        fail(why, n, "%s: %s", o->name, range);
        return -1;
    }
    if (o->type == OPT_INT) {
        if (v != floor(v)) {
            fail(why, n, "%s: '%s' is not an integer", o->name, value);
            return -1;
        }
        *(int *) (base + o->off) = (int) v;
    } else {
        *(double *) (base + o->off) = v;
    }
    return 0;
}

void srv_config_defaults(srv_config_t *cfg) {
    memset(cfg, 0, sizeof *cfg);
    for (size_t k = 0; k < N_OPTS; k++) {
        int rc = set_opt(cfg, &opts[k], opts[k].def, NULL, 0);
        (void) rc; /* defaults are in range by construction; checked by the unit test */
    }
}

void srv_config_close(srv_config_t *cfg) {
    for (size_t k = 0; k < N_OPTS; k++)
        if (opts[k].type == OPT_STRING) {
            char **p = (char **) ((char *) cfg + opts[k].off);
            free(*p);
            *p = NULL;
        }
}

int srv_config_set(srv_config_t *cfg, const char *key, const char *value, char *why, size_t n) {
    const opt_t *o = find(key);
    if (!o) {
        fail(why, n, "unknown option '%s'%s", key, " (see --help)");
        return -1;
    }
    return set_opt(cfg, o, value, why, n);
}

static char *trim(char *s) {
    while (isspace((unsigned char) *s)) s++;
    char *e = s + strlen(s);
    while (e > s && isspace((unsigned char) e[-1])) *--e = 0;
    return s;
}

int srv_config_load_file(srv_config_t *cfg, const char *path, char *why, size_t n) {
    FILE *f = fopen(path, "r");
    if (!f) {
        fail(why, n, "%s: %s", path, strerror(errno));
        return -1;
    }
    char line[4096];
    int lineno = 0, rc = 0;
    while (fgets(line, sizeof line, f)) {
        lineno++;
        if (!strchr(line, '\n') && !feof(f)) {
            snprintf(why, n, "%s:%d: line longer than %zu bytes", path, lineno, sizeof line - 2);
            rc = -1;
            break;
        }
        char *hash = strchr(line, '#');
        if (hash) *hash = 0;
        char *s = trim(line);
        if (!*s) continue;
        char *eq = strchr(s, '=');
        if (!eq) {
            snprintf(why, n, "%s:%d: expected 'key = value', got '%.80s'", path, lineno, s);
            rc = -1;
            break;
        }
        *eq = 0;
        char *key = trim(s), *val = trim(eq + 1);
        size_t vl = strlen(val);
        if (vl >= 2 && val[0] == '"' && val[vl - 1] == '"') {
            val[vl - 1] = 0;
            val++;
        }
        char sub[256];
        if (srv_config_set(cfg, key, val, sub, sizeof sub) < 0) {
            snprintf(why, n, "%s:%d: %s", path, lineno, sub);
            rc = -1;
            break;
        }
    }
    fclose(f);
    return rc;
}

int srv_config_parse_args(srv_config_t *cfg, int argc, char **argv, int *action, char *why,
                          size_t n) {
    *action = SRV_CONFIG_RUN;
    /* Pass 1: config files, so flags override them wherever they appear. */
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--config") == 0 || strncmp(argv[i], "--config=", 9) == 0) {
            const char *path = argv[i][8] == '=' ? argv[i] + 9 : (i + 1 < argc ? argv[++i] : NULL);
            if (!path) {
                fail(why, n, "%s needs a value%s", "--config", "");
                return -1;
            }
            if (srv_config_load_file(cfg, path, why, n) < 0) return -1;
        }
    }
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            *action = SRV_CONFIG_HELP;
            continue;
        }
        if (strcmp(a, "--print-config") == 0) {
            *action = SRV_CONFIG_PRINT;
            continue;
        }
        if (strcmp(a, "--man") == 0) {
            *action = SRV_CONFIG_MAN;
            continue;
        }
        if (strcmp(a, "--config") == 0) {
            i++;
            continue;
        }
        if (strncmp(a, "--config=", 9) == 0) continue;
        if (strncmp(a, "--", 2) != 0) {
            fail(why, n, "unexpected argument '%s'%s", a, " (options are --key value)");
            return -1;
        }
        char key[64];
        const char *val = NULL, *eq = strchr(a + 2, '=');
        size_t kl = eq ? (size_t) (eq - (a + 2)) : strlen(a + 2);
        if (kl >= sizeof key) kl = sizeof key - 1;
        memcpy(key, a + 2, kl);
        key[kl] = 0;
        if (eq) {
            val = eq + 1;
        } else if (i + 1 < argc) {
            val = argv[++i];
        } else {
            fail(why, n, "--%s needs a value%s", key, "");
            return -1;
        }
        if (srv_config_set(cfg, key, val, why, n) < 0) return -1;
    }
    return 0;
}

int srv_config_check(const srv_config_t *cfg, char *why, size_t n) {
    if (cfg->max_samples > cfg->max_batch) {
        snprintf(why, n, "max_samples (%d) must not exceed max_batch (%d): one request's samples "
                         "share one batch",
                 cfg->max_samples, cfg->max_batch);
        return -1;
    }
    if (!cfg->listen || !*cfg->listen) {
        snprintf(why, n, "listen must not be empty");
        return -1;
    }
    int has_cert = cfg->tls_cert && *cfg->tls_cert, has_key = cfg->tls_key && *cfg->tls_key;
    if (has_cert != has_key) {
        snprintf(why, n, "tls_cert and tls_key go together (%s is set, %s is not)",
                 has_cert ? "tls_cert" : "tls_key", has_cert ? "tls_key" : "tls_cert");
        return -1;
    }
    if (cfg->tls_ca && *cfg->tls_ca && !has_cert) {
        snprintf(why, n, "tls_ca needs tls_cert and tls_key");
        return -1;
    }
    return 0;
}

void srv_config_help(FILE *f, const char *prog) {
    fprintf(f,
            "usage: %s [--config FILE] [--key value ...] [--print-config] [--help]\n\n"
            "mdcd %s: real-time motion-transition daemon (WebSocket + HTTP on one port).\n"
            "Options (also valid as `key = value` lines in the config file):\n\n",
            prog, MDC_VERSION);
    for (size_t k = 0; k < N_OPTS; k++) {
        const opt_t *o = &opts[k];
        char arg[64];
        snprintf(arg, sizeof arg, "--%s %s", o->name,
                 o->type == OPT_STRING ? "TEXT" : o->type == OPT_INT ? "N" : "X");
        fprintf(f, "  %-28s %s\n  %-28s default %s", arg, o->help, "", o->def);
        if (o->type == OPT_INT) fprintf(f, ", range [%.0f, %.0f]", o->min, o->max);
        else if (o->type == OPT_DOUBLE) fprintf(f, ", range [%g, %g]", o->min, o->max);
        fprintf(f, "\n");
    }
    fprintf(f, "\nSignals: SIGTERM/SIGINT drain and exit 0; SIGHUP reloads the model.\n"
               "HTTP: /healthz /readyz /metrics, static files from web_root at /.\n");
}

/* Writes s with roff's special characters escaped: backslash, hyphen-minus (so options stay
 * searchable and copyable), and a leading '.' or '\'' that would start a request. */
static void roff(FILE *f, const char *s) {
    if (*s == '.' || *s == '\'') fputs("\\&", f);
    for (; *s; s++) {
        if (*s == '\\') fputs("\\e", f);
        else if (*s == '-') fputs("\\-", f);
        else fputc(*s, f);
    }
}

void srv_config_man(FILE *f) {
    fprintf(f, ".\\\" mdcd.8, written by `mdcd --man` from the option table in server/config.c.\n"
               ".TH MDCD 8 \"\" \"mdcd %s\" \"System Administration\"\n", MDC_VERSION);
    fputs(".SH NAME\nmdcd \\- real\\-time motion\\-transition daemon (WebSocket + HTTP on one port)\n"
          ".SH SYNOPSIS\n.B mdcd\n[\\fB\\-\\-config\\fR \\fIFILE\\fR] [\\fB\\-\\-\\fR\\fIkey\\fR "
          "\\fIvalue\\fR ...] [\\fB\\-\\-print\\-config\\fR] [\\fB\\-\\-help\\fR]\n"
          ".SH DESCRIPTION\n"
          "mdcd keeps an MDC\\-Net diffusion model resident and serves motion transitions over\n"
          "WebSocket (subprotocol mdc.v1): a client sends the end of one clip and the start of\n"
          "another, mdcd generates the frames between them on its compute workers and streams the\n"
          "frames and synthetic IMU signals back. The same port serves /healthz, /readyz,\n"
          "/metrics and the browser viewer (static files from web_root at /).\n"
          ".PP\n"
          "Every option below is also a `key = value' line of the configuration file. Flags\n"
          "override the file wherever they appear; \\fB\\-\\-config\\fR is read first.\n"
          "Unknown keys and out\\-of\\-range values are errors naming the line or flag.\n"
          ".SH OPTIONS\n"
          ".TP\n\\fB\\-\\-config\\fR \\fIFILE\\fR\nread a configuration file of `key = value' lines "
          "(# starts a comment).\n"
          ".TP\n\\fB\\-\\-print\\-config\\fR\nprint the effective configuration as loadable "
          "`key = value' lines and exit.\n"
          ".TP\n\\fB\\-\\-help\\fR, \\fB\\-h\\fR\nprint the option summary and exit.\n",
          f);
    for (size_t k = 0; k < N_OPTS; k++) {
        const opt_t *o = &opts[k];
        fputs(".TP\n\\fB\\-\\-", f);
        roff(f, o->name);
        fprintf(f, "\\fR \\fI%s\\fR\n",
                o->type == OPT_STRING ? "TEXT" : o->type == OPT_INT ? "N" : "X");
        roff(f, o->help);
        fputs("\n.br\ndefault ", f);
        roff(f, *o->def ? o->def : "\"\"");
        if (o->type == OPT_INT) fprintf(f, ", range [%.0f, %.0f]", o->min, o->max);
        else if (o->type == OPT_DOUBLE) fprintf(f, ", range [%g, %g]", o->min, o->max);
        fputs("\n", f);
    }
    fputs(".SH SIGNALS\n"
          ".TP\nSIGTERM, SIGINT\ndrain: new requests are refused with shutting_down, accepted ones\n"
          "run to the end (at most drain_timeout), then mdcd exits 0.\n"
          ".TP\nSIGHUP\nreload the model; running requests finish on the old one.\n"
          ".SH EXIT STATUS\n"
          "0 after a drain, 1 when start\\-up fails (the port cannot be bound, the model does not\n"
          "load), 2 for a usage error (a bad flag or configuration file).\n"
          ".SH FILES\n"
          ".TP\n/etc/mdcd/mdcd.conf\nthe configuration the systemd unit mdcd.service starts with.\n"
          ".TP\n/usr/share/mdcd/models/default.safetensors\nthe bundled model "
          "(non\\-commercial use only, see /usr/share/doc/mdcd/copyright).\n"
          ".TP\n/usr/share/doc/mdcd/\nSERVER.md (the daemon), PROTOCOL.md (the wire protocol), "
          "DEPLOY.md.\n"
          ".SH SEE ALSO\n\\fBmdc\\fR(1), \\fBmdc\\-stream\\fR(1), \\fBmdc\\-load\\fR(1), "
          "\\fBsystemctl\\fR(1)\n",
          f);
}

void srv_config_print(const srv_config_t *cfg, FILE *f) {
    const char *base = (const char *) cfg;
    for (size_t k = 0; k < N_OPTS; k++) {
        const opt_t *o = &opts[k];
        if (o->type == OPT_STRING) {
            const char *s = *(char *const *) (base + o->off);
            fprintf(f, "%s = \"%s\"\n", o->name, s ? s : "");
        } else if (o->type == OPT_INT) {
            fprintf(f, "%s = %d\n", o->name, *(const int *) (base + o->off));
        } else {
            fprintf(f, "%s = %.15g\n", o->name, *(const double *) (base + o->off));
        }
    }
}
