/*
 * main.c - mdcd's entry point: configuration, CPU budget, the loop, exit status.
 *
 * Design: main owns the libuv loop and everything lives on it (server.c). Before starting it
 * fixes the CPU budget: compute workers x OpenBLAS threads must not exceed the cores this
 * process may run on (sched_getaffinity, so containers and taskset are honoured), because
 * oversubscribed BLAS threads spin against each other and every request gets slower. The
 * config is clamped, and the clamp logged, rather than refused, so a config written for a
 * big machine still starts on a small one.
 *
 * Exit status: 0 after a drain (SIGTERM/SIGINT), 1 when start-up fails (bad bind, the model
 * does not load), 2 for a usage error (bad flag or config file).
 */
#define _GNU_SOURCE
#include <cblas.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <uv.h>

#include "config.h"
#include "log.h"
#include "server.h"

static int usable_cores(void) {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0) {
        int n = CPU_COUNT(&set);
        if (n > 0) return n;
    }
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (int) n : 1;
}

/* Clamps workers and threads so workers * threads <= cores; logs what changed. */
static void budget_cpus(srv_config_t *cfg) {
    int cores = usable_cores();
    int w = cfg->workers, t = cfg->threads;
    if (w > cores) w = cores;
    if (t == 0) t = cores / w > 0 ? cores / w : 1;
    if (w * t > cores) t = cores / w > 0 ? cores / w : 1;
    if (w != cfg->workers || (cfg->threads != 0 && t != cfg->threads))
        srv_log(SRV_LOG_WARN, "clamped workers x threads to the cores",
                "cores=%d workers=%d->%d threads=%d->%d", cores, cfg->workers, w, cfg->threads, t);
    cfg->workers = w;
    cfg->threads = t;
    openblas_set_num_threads(t);
    srv_log(SRV_LOG_INFO, "cpu budget", "cores=%d workers=%d blas_threads=%d blas_core=%s",
            cores, w, t, openblas_get_corename());
}

int main(int argc, char **argv) {
    srv_config_t cfg;
    srv_config_defaults(&cfg);
    char why[512] = "";
    int action = 0;
    if (srv_config_parse_args(&cfg, argc, argv, &action, why, sizeof why) < 0) {
        fprintf(stderr, "mdcd: %s\n", why);
        srv_config_close(&cfg);
        return 2;
    }
    if (action == SRV_CONFIG_HELP) {
        srv_config_help(stdout, "mdcd");
        srv_config_close(&cfg);
        return 0;
    }
    if (action == SRV_CONFIG_MAN) {
        srv_config_man(stdout);
        srv_config_close(&cfg);
        return 0;
    }
    if (srv_config_check(&cfg, why, sizeof why) < 0) {
        fprintf(stderr, "mdcd: %s\n", why);
        srv_config_close(&cfg);
        return 2;
    }
    if (action == SRV_CONFIG_PRINT) {
        srv_config_print(&cfg, stdout);
        srv_config_close(&cfg);
        return 0;
    }
    srv_log_set_level(srv_log_level_parse(cfg.log_level));
    srv_log(SRV_LOG_INFO, "starting", "version=%s pid=%d model=\"%s\"", MDC_VERSION,
            (int) getpid(), cfg.model);
    budget_cpus(&cfg);

    uv_loop_t loop;
    uv_loop_init(&loop);
    srv_t *srv = NULL;
    int code = 1;
    if (srv_start(&cfg, &loop, &srv) == 0) {
        uv_run(&loop, UV_RUN_DEFAULT);
        code = srv_exit_code(srv);
        srv_free(srv);
    }
    int rc = uv_loop_close(&loop);
    if (rc != 0) srv_log(SRV_LOG_WARN, "loop closed with handles open", "status=%s", uv_err_name(rc));
    srv_log(SRV_LOG_INFO, "exit", "code=%d", code);
    srv_config_close(&cfg);
    return code;
}
