/* clients/mdc-load/options.c - usage, the option table, --mix (load.h). */
#include "load.h"

/* ------------------------------------------------------------------ usage */

static void usage(FILE *f) {
    fprintf(
        f, "usage: mdc-load [options]\n"
           "\n"
           "Load generator for mdcd. Opens N WebSocket connections (subprotocol mdc.v1), sends\n"
           "`complete` requests, checks every reply, and reports throughput, latency percentiles\n"
           "and errors. It stops by itself after --requests or --duration.\n"
           "\n"
           "target:\n"
           "  --server HOST:PORT   mdcd address (default $MDC_SERVER or 127.0.0.1:8700)\n"
           "  --connections N      WebSocket connections (default 1)\n"
           "load shape:\n"
           "  (default)            closed loop: each connection keeps --depth requests in flight\n"
           "                       and sends the next one when one ends\n"
           "  --open               open loop: Poisson arrivals at --rate, spread round-robin over\n"
           "                       the connections; latency counts from the scheduled arrival\n"
           "  --rate R             arrivals per second for --open (required there)\n"
           "  --depth D            requests in flight per connection (default 1; open loop: the\n"
           "                       server's max_in_flight); arrivals beyond it wait client-side\n"
           "  --requests N         stop after N requests (default 100 unless --duration)\n"
           "  --duration S         stop sending after S seconds\n"
           "  --warmup N           first N completed requests are not in the latency histograms\n"
           "  --timeout S          a request silent for S seconds is cancelled and counted as a\n"
           "                       client timeout (default 60)\n"
           "  --seed S             seed of the arrival process and the mix choice (default 1)\n"
           "request mix (flags set one entry; --mix FILE gives several with weights):\n"
           "  --gap N              generated frames (default 30, clamped to what the model fits)\n"
           "  --steps S            sampler steps (default 10)\n"
           "  --samples K          samples per request (default 1)\n"
           "  --sensor JOINT       a virtual IMU on JOINT (repeatable, up to 8)\n"
           "  --preset NAME        IMU hardware preset (default ideal)\n"
           "  --imu-rate HZ        IMU rate (default: the frame rate)\n"
           "  --binary             binary frames/IMU replies instead of JSON\n"
           "  --chunk N            frames per reply message (default: the server's)\n"
           "  --mix FILE           JSON: {\"requests\":[{\"weight\":3,\"gap\":60,\"steps\":20,\n"
           "                       \"samples\":1,\"sensors\":[\"l_wrist\"],\"preset\":\"bmi160\",\n"
           "                       \"imu_rate\":100,\"encoding\":\"binary\",\"chunk\":0}, ...]}\n"
           "                       (every field optional; weights are relative)\n"
           "motions:\n"
           "  --from A --to B      clips (.bvh/.json/.csv), read at the model rate; A's tail and\n"
           "                       B's head are the context of every request\n"
           "  --skeleton MAP       BVH mapping table: built-in name, table file or 'auto'\n"
           "                       (default: the built-in that fits, else automatic)\n"
           "  --motion synthetic   (default) a synthetic walk generated here (17 joints, 1.2 m/s,\n"
           "                       0.9 Hz gait), so no files are needed\n"
           "  --motion model       first asks the server for a motion of the model's own (a\n"
           "                       transition between two standing poses over the whole window)\n"
           "                       and takes both contexts from its generated frames\n"
           "output:\n"
           "  --json FILE          also write the report as JSON (\"-\" for stdout)\n"
           "  --progress           a progress line every second on stderr\n"
           "  --quiet              only the report\n"
           "  --max-error-rate F   exit 1 when more than this fraction of requests end in an\n"
           "                       error (default 0: any error fails the run; use 1 when\n"
           "                       overload errors such as busy are expected)\n"
           "  --self-test          check the latency histogram against exact percentiles and the\n"
           "                       response checker against broken reply streams, then exit\n"
           "\n"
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

static int parse_int(const char *flag, const char *s, long lo, long hi, int *out) {
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno || v < lo || v > hi) {
        fprintf(stderr, "mdc-load: %s: expected an integer in [%ld, %ld], got '%s'\n", flag, lo, hi,
                s);
        return -1;
    }
    *out = (int) v;
    return 0;
}

static int parse_double(const char *flag, const char *s, double lo, double hi, double *out) {
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno || !isfinite(v) || v < lo || v > hi) {
        fprintf(stderr, "mdc-load: %s: expected a number in [%g, %g], got '%s'\n", flag, lo, hi, s);
        return -1;
    }
    *out = v;
    return 0;
}

static int parse_server(const char *s, opts_t *o) {
    if (strncmp(s, "ws://", 5) == 0) s += 5;
    const char *colon = strrchr(s, ':');
    size_t hl = colon ? (size_t) (colon - s) : strlen(s);
    if (hl == 0 || hl >= sizeof o->host) {
        fprintf(stderr, "mdc-load: --server: expected HOST:PORT, got '%s'\n", s);
        return -1;
    }
    memcpy(o->host, s, hl);
    o->host[hl] = 0;
    o->port = 8700;
    if (colon) {
        char port[16];
        const char *slash = strchr(colon, '/');
        size_t pl = slash ? (size_t) (slash - colon - 1) : strlen(colon + 1);
        if (pl == 0 || pl >= sizeof port) {
            fprintf(stderr, "mdc-load: --server: expected HOST:PORT, got '%s'\n", s);
            return -1;
        }
        memcpy(port, colon + 1, pl);
        port[pl] = 0;
        return parse_int("--server", port, 1, 65535, &o->port);
    }
    return 0;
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
    int depth_set = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            exit(0);
        }
        if (!strcmp(a, "--open")) {
            o->open_loop = 1;
            continue;
        }
        if (!strcmp(a, "--binary")) {
            e->binary = 1;
            continue;
        }
        if (!strcmp(a, "--quiet")) {
            o->quiet = 1;
            continue;
        }
        if (!strcmp(a, "--progress")) {
            o->progress = 1;
            continue;
        }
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
        if (strncmp(a, "--", 2) != 0 || i + 1 >= argc) {
            fprintf(stderr, "mdc-load: %s: %s (see --help)\n", a,
                    strncmp(a, "--", 2) ? "unexpected argument" : "needs a value or is unknown");
            return -1;
        }
        const char *v = argv[++i];
        int rc = 0;
        if (!strcmp(a, "--skeleton")) { /* every BVH this process reads (core/skelmap.h) */
            mdc_error_t serr = {{0}};
            if (mdc_skelmap_set_preferred(v, &serr) < 0) {
                fprintf(stderr, "mdc-load: --skeleton: %s\n", serr.msg);
                return -1;
            }
            continue;
        }
        if (!strcmp(a, "--server"))
            rc = parse_server(v, o);
        else if (!strcmp(a, "--connections"))
            rc = parse_int(a, v, 1, 100000, &o->connections);
        else if (!strcmp(a, "--depth"))
            rc = parse_int(a, v, 1, 4096, &o->depth), depth_set = 1;
        else if (!strcmp(a, "--requests"))
            rc = parse_int(a, v, 1, 1000000000, &o->requests);
        else if (!strcmp(a, "--warmup"))
            rc = parse_int(a, v, 0, 1000000000, &o->warmup);
        else if (!strcmp(a, "--rate"))
            rc = parse_double(a, v, 0.001, 1e6, &o->rate);
        else if (!strcmp(a, "--duration"))
            rc = parse_double(a, v, 0.01, 1e7, &o->duration);
        else if (!strcmp(a, "--timeout"))
            rc = parse_double(a, v, 0.1, 1e6, &o->timeout_s);
        else if (!strcmp(a, "--max-error-rate"))
            rc = parse_double(a, v, 0, 1, &o->max_error_rate);
        else if (!strcmp(a, "--gap"))
            rc = parse_int(a, v, 1, 1000000, &e->gap);
        else if (!strcmp(a, "--steps"))
            rc = parse_int(a, v, 1, 100000, &e->steps);
        else if (!strcmp(a, "--samples"))
            rc = parse_int(a, v, 1, MAX_SAMPLES, &e->samples);
        else if (!strcmp(a, "--chunk"))
            rc = parse_int(a, v, 1, 1000000, &e->chunk);
        else if (!strcmp(a, "--imu-rate"))
            rc = parse_double(a, v, 1, 100000, &e->imu_rate);
        else if (!strcmp(a, "--sensor"))
            rc = add_sensor(e, v, "--sensor");
        else if (!strcmp(a, "--preset"))
            snprintf(e->preset, sizeof e->preset, "%s", v);
        else if (!strcmp(a, "--from"))
            o->from = v;
        else if (!strcmp(a, "--motion")) {
            if (!strcmp(v, "model"))
                o->motion_model = 1;
            else if (strcmp(v, "synthetic")) {
                fprintf(stderr, "mdc-load: --motion: expected synthetic or model, got '%s'\n", v);
                return -1;
            }
        } else if (!strcmp(a, "--to"))
            o->to = v;
        else if (!strcmp(a, "--mix"))
            o->mix_file = v;
        else if (!strcmp(a, "--json"))
            o->json_out = v;
        else if (!strcmp(a, "--seed")) {
            char *end;
            o->seed = strtoull(v, &end, 10);
            if (end == v || *end) {
                fprintf(stderr, "mdc-load: --seed: expected an unsigned integer, got '%s'\n", v);
                return -1;
            }
        } else {
            fprintf(stderr, "mdc-load: unknown option %s (see --help)\n", a);
            return -1;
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
    if (!depth_set) o->depth = o->open_loop ? 0 : 1; /* open loop: the server's max_in_flight */
    if (o->mix_file && load_mix(o->mix_file, o) < 0) return -2;
    for (int k = 0; k < o->n_mix; k++) g.mix_total += o->mix[k].weight;
    return 0;
}
