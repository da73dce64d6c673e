/*
 * config.h - mdcd's configuration: one table drives the file parser, the flags, --help,
 * range checks and --print-config.
 *
 *   srv_config_t cfg;
 *   srv_config_defaults(&cfg);
 *   char why[256];
 *   if (srv_config_load_file(&cfg, "/etc/mdcd/mdcd.conf", why, sizeof why) < 0) ...
 *   if (srv_config_parse_args(&cfg, argc, argv, &action, why, sizeof why) < 0) ...
 *   srv_config_print(&cfg, stdout);          // "key = value" lines, loadable again
 *
 * File format: one `key = value` per line, `#` starts a comment, blank lines ignored, values
 * may be double-quoted. Flags: `--key value` or `--key=value` (dashes or underscores), plus
 * `--config PATH` (read before the other flags, whatever its position), `--help`,
 * `--print-config`. Unknown keys and out-of-range values are errors naming the line or flag.
 *
 * Strings are owned by the struct (srv_config_close frees them). Not thread-safe: parse once
 * at start-up on the main thread, then treat as read-only.
 */
#ifndef MDC_SERVER_CONFIG_H
#define MDC_SERVER_CONFIG_H

#include <stdio.h>

typedef struct srv_config {
    char *listen;          /* address to bind */
    int port;              /* TCP port, 0 = any free port */
    char *model;           /* safetensors model path */
    int workers;           /* compute worker threads */
    int threads;           /* OpenBLAS threads per worker (0 = cores / workers) */
    int max_batch;         /* rows per batched network evaluation */
    int queue_size;        /* accepted requests waiting for a worker */
    int max_message_bytes; /* largest client message */
    int max_frames;        /* frames per input clip */
    int max_gap;           /* generated frames per request */
    int max_samples;       /* samples per request */
    int max_steps;         /* sampler steps per request */
    int max_output_bytes;  /* bytes queued to one connection before it is closed */
    int max_connections;   /* open WebSocket connections */
    int max_inflight;      /* requests in flight per connection */
    int default_steps;     /* sampler steps when a request gives none */
    int progress_every;    /* sampler steps between progress messages */
    int latency_rows;      /* rows per step while a request waits for its early frames or its
                            * deadline is near (sched.h, latency scheduling); 0 = off */
    int frames_per_chunk;  /* frames per `frames` message */
    int ping_interval;     /* seconds idle before a ping */
    int ping_timeout;      /* seconds after the ping before hanging up */
    char *log_level;       /* debug, info, warn, error */
    char *web_root;        /* static files served at / */
    double drain_timeout;  /* seconds to finish accepted requests on SIGTERM */
    /* security (docs/SERVER.md, "Security") */
    int max_sensors;       /* IMU sensors per request */
    int max_clips;         /* clips per `compose` request */
    double max_rate;       /* clip and IMU sample rate, Hz */
    int max_chunk;         /* frames per reply message a client may ask for */
    double max_deadline_ms; /* largest deadline_ms a request may carry */
    int max_header_bytes;  /* HTTP request headers (the handshake) */
    char *token_file;      /* file holding the bearer token; "" = no token */
    char *allowed_origins; /* comma list of Origin values; "" = any */
    int max_connections_per_address; /* open WebSocket connections per peer; 0 = no cap */
    char *trusted_proxies; /* comma list of proxy addresses whose X-Real-IP is believed */
    char *tls_cert;        /* PEM certificate chain; "" = plain ws:// */
    char *tls_key;         /* PEM private key */
    char *tls_ca;          /* PEM CA bundle: when set, clients must present a cert it signed */
    /* quality (docs/SERVER.md, "Quality"): real motion's 95th percentiles (`mdc quality`) */
    double quality_p95_seam_pos;    /* m */
    double quality_p95_seam_vel;    /* m/s */
    double quality_p95_seam_acc;    /* m/s^2 */
    double quality_p95_floor_depth; /* m */
    double quality_p95_floor_below; /* share of generated frames */
    double quality_p95_skating;     /* share of frame steps */
    int quality_generations;        /* model generations whose quality series /metrics keeps */
} srv_config_t;

typedef enum srv_config_action {
    SRV_CONFIG_RUN = 0,
    SRV_CONFIG_HELP = 1,
    SRV_CONFIG_PRINT = 2,
    SRV_CONFIG_MAN = 3, /* --man: not in --help; the build writes mdcd.8 with it */
} srv_config_action_t;

void srv_config_defaults(srv_config_t *cfg);
void srv_config_close(srv_config_t *cfg);

/* Sets one key from text; 0, or -1 with why[] filled ("unknown key", "must be in [1, 64]"). */
int srv_config_set(srv_config_t *cfg, const char *key, const char *value, char *why, size_t n);
/* Reads a key = value file; -1 with "PATH:LINE: ..." in why. */
int srv_config_load_file(srv_config_t *cfg, const char *path, char *why, size_t n);
/* Applies argv (argv[0] skipped); --config files first, then the flags in order. */
int srv_config_parse_args(srv_config_t *cfg, int argc, char **argv, int *action, char *why,
                          size_t n);
/* Cross-field checks (e.g. max_samples <= max_batch); -1 with why. */
int srv_config_check(const srv_config_t *cfg, char *why, size_t n);

void srv_config_help(FILE *f, const char *prog);
void srv_config_print(const srv_config_t *cfg, FILE *f);
/* The manual page mdcd.8 (roff) from the same table as --help, so the two cannot drift. */
void srv_config_man(FILE *f);

#endif
