/* clients/mdc-load/options.c - usage, the option table (clients/common/opts.h), --mix
 * (load.h). */
#include "load.h"
#include "opts.h"

static void print_options(FILE *f); /* the option rows, from the table below */

/* ------------------------------------------------------------------ usage */

static void usage(FILE *f) {
    fprintf(
        f, "usage: mdc-load [options]\n"
           "\n"
           "Load generator for mdcd. Opens N WebSocket connections (subprotocol mdc.v1), sends\n"
           "`complete` requests, checks every reply, and reports throughput, latency percentiles\n"
           "and errors. It stops by itself after --requests or --duration.\n"
           "\n");
    print_options(f);
    fprintf(
        f, "\n"
           "What is checked per request: `accepted` before data; frames of each sample in index\n"
           "order with no gaps or overlaps; the frame count promised by accepted and done; finite\n"
           "values (proto's decoders refuse others); IMU rows per sensor equal across samples;\n"
           "done's counters equal to what arrived; exactly one terminal message (done or error);\n"
           "no message for an id after it ended. Any failure is a violation (exit 1).\n"
           "\n"
           "Report: requests ok/errors/violations, throughput (requests/s, frames/s), latency\n"
           "percentiles p50/p90/p99/p99.9/max in ms for queue wait (server-reported), first frame\n"
           "and total (measured here), errors by code, and the client's own CPU and loop lag. A\n"
           "warning says when the client, not the server, was the bottleneck (CPU > 80%% of a\n"
           "core, loop lag p99 > 20 ms, sends late by > 10 ms, or an open-loop backlog).\n"
           "\n"
           "exit codes: 0 all requests checked and within --max-error-rate; 1 violations, too\n"
           "many errors or lost requests; 2 usage; 3 unreadable motion or mix file; 4 no\n"
           "connection could be opened (server down)\n");
}

/* ------------------------------------------------------------------ command line */

static int parse_server(const char *s, opts_t *o) {
    return mdcc_parse_server("mdc-load", s, o->host, sizeof o->host, &o->port);
}

static int add_sensor(mix_entry_t *e, const char *joint, const char *where) {
    if (mdc_proto_joint_index(joint) < 0) {
        fprintf(stderr, "mdc-load: %s: unknown joint '%s'\n", where, joint);
        return -1;
    }
    if (e->n_sensors == MAX_SENSORS) {
        fprintf(stderr, "mdc-load: %s: at most %d sensors\n", where, MAX_SENSORS);
        return -1;
    }
    for (int i = 0; i < e->n_sensors; i++)
        if (!strcmp(e->sensors[i], joint)) {
            fprintf(stderr, "mdc-load: %s: sensor '%s' twice\n", where, joint);
            return -1;
        }
    snprintf(e->sensors[e->n_sensors++], MDC_PROTO_SENSOR_MAX + 1, "%s", joint);
    return 0;
}

/* {"requests":[{...}, ...]}: every key checked, so a typo is an error, not a default. */
static int opt_early(const char *v, void *user);

static int load_mix(const char *path, opts_t *o) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "mdc-load: --mix %s: %s\n", path, strerror(errno));
        return -1;
    }
    char buf[65536];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    cJSON *root = cJSON_Parse(buf);
    cJSON *arr = root ? cJSON_GetObjectItemCaseSensitive(root, "requests") : NULL;
    if (!cJSON_IsArray(arr) || cJSON_GetArraySize(arr) < 1 || cJSON_GetArraySize(arr) > MAX_MIX) {
        fprintf(stderr, "mdc-load: --mix %s: expected {\"requests\":[ 1..%d objects ]}\n", path,
                MAX_MIX);
        cJSON_Delete(root);
        return -1;
    }
    mix_entry_t base = o->mix[0];
    o->n_mix = 0;
    int k = 0;
    for (cJSON *it = arr->child; it; it = it->next, k++) {
        mix_entry_t e = base;
        e.n_sensors = 0;
        char where[64];
        snprintf(where, sizeof where, "--mix %s: requests[%d]", path, k);
        if (!cJSON_IsObject(it)) goto bad_entry;
        for (cJSON *f2 = it->child; f2; f2 = f2->next) {
            const char *key = f2->string;
            double v = f2->valuedouble;
            int isnum = cJSON_IsNumber(f2);
            if (!strcmp(key, "weight") && isnum && v > 0)
                e.weight = v;
            else if (!strcmp(key, "gap") && isnum && v >= 1 && v == floor(v))
                e.gap = (int) v;
            else if (!strcmp(key, "steps") && isnum && v >= 1 && v == floor(v))
                e.steps = (int) v;
            else if (!strcmp(key, "samples") && isnum && v >= 1 && v <= MAX_SAMPLES &&
                     v == floor(v))
                e.samples = (int) v;
            else if (!strcmp(key, "chunk") && isnum && v >= 0 && v == floor(v))
                e.chunk = (int) v;
            else if (!strcmp(key, "early") && cJSON_IsString(f2) &&
                     opt_early(f2->valuestring, &e) == 0)
                ;
            else if (!strcmp(key, "imu_rate") && isnum && v >= 0)
                e.imu_rate = v;
            else if (!strcmp(key, "encoding") && cJSON_IsString(f2) &&
                     (!strcmp(f2->valuestring, "json") || !strcmp(f2->valuestring, "binary")))
                e.binary = !strcmp(f2->valuestring, "binary");
            else if (!strcmp(key, "preset") && cJSON_IsString(f2))
                snprintf(e.preset, sizeof e.preset, "%s", f2->valuestring);
            else if (!strcmp(key, "sensors") && cJSON_IsArray(f2)) {
                for (cJSON *s = f2->child; s; s = s->next)
                    if (!cJSON_IsString(s) || add_sensor(&e, s->valuestring, where) < 0)
                        goto bad_entry;
            } else {
                fprintf(stderr, "%s: field '%s' unknown or its value not allowed\n", where, key);
                cJSON_Delete(root);
                return -1;
            }
        }
        o->mix[o->n_mix++] = e;
        continue;
    bad_entry:
        fprintf(stderr,
                "%s: expected an object of gap, steps, samples, sensors, preset, "
                "imu_rate, encoding, chunk, weight\n",
                where);
        cJSON_Delete(root);
        return -1;
    }
    cJSON_Delete(root);
    return 0;
}

static int opt_server(const char *v, void *user) {
    return parse_server(v, user);
}
static int opt_sensor(const char *v, void *user) {
    return add_sensor(user, v, "--sensor");
}

/* --early K:E ("10:30"), or --early on: the server's defaults ("early": true) */
static int opt_early(const char *v, void *user) {
    mix_entry_t *e = user;
    long k = 0, n = 0;
    char tail = 0;
    if (!strcmp(v, "on")) {
        e->early_steps = e->early_frames = -1;
        return 0;
    }
    if (sscanf(v, "%ld:%ld%c", &k, &n, &tail) != 2 || k < 1 || n < 1 || k > 100000 || n > 1000000) {
        fprintf(stderr, "mdc-load: --early: expected STEPS:FRAMES such as 10:30, or on, got '%s'\n",
                v);
        return -1;
    }
    e->early_steps = (int) k;
    e->early_frames = (int) n;
    return 0;
}

static int opt_preset(const char *v, void *user) {
    mix_entry_t *e = user;
    snprintf(e->preset, sizeof e->preset, "%s", v);
    return 0;
}

static const char *const motion_names[] = {"synthetic", "model", NULL};

/* The command line: parsing, ranges and the option rows of --help. The flags of the request
 * mix set its first entry (g.o.mix[0]); --mix replaces the entries after parsing. */
static const mdcc_opt_t options[] = {
    MDCC_TEXT(NULL, "target:"),
    MDCC_FN("--server", "--server HOST:PORT",
            "mdcd address (default $MDC_SERVER or 127.0.0.1:8700)", opt_server, &g.o),
    MDCC_INT("--connections", "--connections N", "WebSocket connections (default 1)",
             &g.o.connections, 1, 100000),
    MDCC_TEXT(NULL, "load shape:"),
    MDCC_TEXT("(default)", "closed loop: each connection keeps --depth requests in flight\n"
                           "and sends the next one when one ends"),
    MDCC_FLAG("--open", "--open",
              "open loop: Poisson arrivals at --rate, spread round-robin over\n"
              "the connections; latency counts from the scheduled arrival",
              &g.o.open_loop),
    MDCC_DOUBLE("--rate", "--rate R", "arrivals per second for --open (required there)", &g.o.rate,
                0.001, 1e6),
    MDCC_INT("--depth", "--depth D",
             "requests in flight per connection (default 1; open loop: the\n"
             "server's max_in_flight); arrivals beyond it wait client-side",
             &g.o.depth, 1, 4096),
    MDCC_INT("--requests", "--requests N", "stop after N requests (default 100 unless --duration)",
             &g.o.requests, 1, 1000000000),
    MDCC_DOUBLE("--duration", "--duration S", "stop sending after S seconds", &g.o.duration, 0.01,
                1e7),
    MDCC_INT("--warmup", "--warmup N",
             "first N completed requests are not in the latency histograms", &g.o.warmup, 0,
             1000000000),
    MDCC_DOUBLE("--timeout", "--timeout S",
                "a request silent for S seconds is cancelled and counted as a\n"
                "client timeout (default 60)",
                &g.o.timeout_s, 0.1, 1e6),
    MDCC_U64("--seed", "--seed S", "seed of the arrival process and the mix choice (default 1)",
             &g.o.seed, NULL),
    MDCC_TEXT(NULL, "request mix (flags set one entry; --mix FILE gives several with weights):"),
    MDCC_INT("--gap", "--gap N", "generated frames (default 30, clamped to what the model fits)",
             &g.o.mix[0].gap, 1, 1000000),
    MDCC_INT("--steps", "--steps S", "sampler steps (default 10)", &g.o.mix[0].steps, 1, 100000),
    MDCC_INT("--samples", "--samples K", "samples per request (default 1)", &g.o.mix[0].samples, 1,
             MAX_SAMPLES),
    MDCC_FN("--sensor", "--sensor JOINT", "a virtual IMU on JOINT (repeatable, up to 8)",
            opt_sensor, &g.o.mix[0]),
    MDCC_FN("--preset", "--preset NAME", "IMU hardware preset (default ideal)", opt_preset,
            &g.o.mix[0]),
    MDCC_DOUBLE("--imu-rate", "--imu-rate HZ", "IMU rate (default: the frame rate)",
                &g.o.mix[0].imu_rate, 1, 100000),
    MDCC_FLAG("--binary", "--binary", "binary frames/IMU replies instead of JSON",
              &g.o.mix[0].binary),
    MDCC_INT("--chunk", "--chunk N", "frames per reply message (default: the server's)",
             &g.o.mix[0].chunk, 1, 1000000),
    MDCC_FN("--early", "--early K:E",
            "early frames: the first E generated frames after K steps (\"on\": the server's "
            "defaults; PROTOCOL.md)",
            opt_early, &g.o.mix[0]),
    MDCC_STRING("--mix", "--mix FILE",
                "JSON: {\"requests\":[{\"weight\":3,\"gap\":60,\"steps\":20,\n"
                "\"samples\":1,\"sensors\":[\"l_wrist\"],\"preset\":\"bmi160\",\n"
                "\"imu_rate\":100,\"encoding\":\"binary\",\"chunk\":0}, ...]}\n"
                "(every field optional; weights are relative)",
                &g.o.mix_file),
    MDCC_TEXT(NULL, "motions:"),
    MDCC_TEXT("--from A --to B", "clips (.bvh/.json/.csv), read at the model rate; A's tail and\n"
                                 "B's head are the context of every request"),
    MDCC_STRING("--from", NULL, NULL, &g.o.from),
    MDCC_STRING("--to", NULL, NULL, &g.o.to),
    MDCC_FN("--skeleton", "--skeleton MAP",
            "BVH mapping table: built-in name, table file or 'auto'\n"
            "(default: the built-in that fits, else automatic)",
            mdcc_opt_skeleton, "mdc-load"),
    MDCC_CHOICE("--motion", "--motion synthetic",
                "(default) a synthetic walk generated here (17 joints, 1.2 m/s,\n"
                "0.9 Hz gait), so no files are needed",
                &g.o.motion_model, motion_names, NULL),
    MDCC_TEXT("--motion model", "first asks the server for a motion of the model's own (a\n"
                                "transition between two standing poses over the whole window)\n"
                                "and takes both contexts from its generated frames"),
    MDCC_TEXT(NULL, "output:"),
    MDCC_STRING("--json", "--json FILE", "also write the report as JSON (\"-\" for stdout)",
                &g.o.json_out),
    MDCC_FLAG("--progress", "--progress", "a progress line every second on stderr", &g.o.progress),
    MDCC_FLAG("--quiet", "--quiet", "only the report", &g.o.quiet),
    MDCC_DOUBLE("--max-error-rate", "--max-error-rate F",
                "exit 1 when more than this fraction of requests end in an\n"
                "error (default 0: any error fails the run; use 1 when\n"
                "overload errors such as busy are expected)",
                &g.o.max_error_rate, 0, 1),
    MDCC_TEXT("--self-test", "check the latency histogram against exact percentiles and the\n"
                             "response checker against broken reply streams, then exit"),
};

static void print_options(FILE *f) {
    mdcc_opt_help(f, options, MDCC_N(options), 21);
}

int parse_args(int argc, char **argv, opts_t *o) {
    memset(o, 0, sizeof *o);
    o->connections = 1;
    o->timeout_s = 60;
    o->seed = 1;
    o->n_mix = 1;
    mix_entry_t *e = &o->mix[0];
    e->weight = 1;
    e->steps = 10;
    e->samples = 1;
    const char *env = getenv("MDC_SERVER");
    if (parse_server(env && *env ? env : "127.0.0.1:8700", o) < 0) return -1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--self-test")) {
            char why[256] = "";
            double w = mdc_hist_self_test(200000, 7, why, sizeof why);
            if (w < 0) {
                printf("histogram self-test FAILED: %s\n", why);
                exit(1);
            }
            printf("histogram self-test: %d buckets contiguous and invertible; 200000 log-uniform "
                   "values (1 us .. 100 s): worst relative error of p0..p100 %.5f (bound 1/%u = "
                   "%.5f)\n",
                   MDC_HIST_BUCKETS, w, MDC_HIST_SUB, 1.0 / MDC_HIST_SUB);
            int bad = checker_self_test();
            exit(w <= 1.0 / MDC_HIST_SUB && !bad ? 0 : 1);
        }
        int rc = mdcc_opt_take("mdc-load", options, MDCC_N(options), argc, argv, &i);
        if (rc == MDCC_OPT_HELP) {
            usage(stdout);
            exit(0);
        }
        if (rc < 0) return -1;
    }
    if (o->open_loop && o->rate <= 0) {
        fprintf(stderr, "mdc-load: --open needs --rate R (arrivals per second)\n");
        return -1;
    }
    if (!o->open_loop && o->rate > 0) {
        fprintf(stderr, "mdc-load: --rate applies to --open only\n");
        return -1;
    }
    if (o->motion_model && o->from) {
        fprintf(stderr, "mdc-load: --motion model and --from/--to exclude each other\n");
        return -1;
    }
    if (!!o->from != !!o->to) {
        fprintf(stderr, "mdc-load: --from and --to go together\n");
        return -1;
    }
    if (!o->requests && !o->duration) o->requests = 100;
    if (!o->depth) o->depth = o->open_loop ? 0 : 1; /* open loop: the server's max_in_flight */
    if (o->mix_file && load_mix(o->mix_file, o) < 0) return -2;
    for (int k = 0; k < o->n_mix; k++) g.mix_total += o->mix[k].weight;
    return 0;
}
