/*
 * config_fuzz.c - libFuzzer entry for mdcd's config file parser and flag parser
 * (server/config.c).
 *
 * Design: srv_config_load_file() takes a path, so the input goes into a memfd and is read as
 * /proc/self/fd/N. When a file loads, the --print-config contract is checked: printing the
 * config, loading that text into fresh defaults and printing again gives the same text
 * ("key = value lines, loadable again"), and srv_config_check() answers either way. The same
 * bytes, split at newlines, are then given to srv_config_parse_args() as argv (arguments
 * starting with --config are dropped, so no input makes the parser open a file of its choosing).
 * Any broken contract aborts, so libFuzzer keeps the input.
 *
 *   scripts/fuzz.sh config 60
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"
#include "fuzz_util.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char *print_to_string(const srv_config_t *cfg, size_t *len) {
    char *buf = NULL;
    FILE *f = open_memstream(&buf, len);
    FUZZ_REQUIRE(f != NULL);
    srv_config_print(cfg, f);
    fclose(f);
    return buf;
}

static void file_round_trip(const uint8_t *data, size_t size) {
    srv_config_t cfg;
    srv_config_defaults(&cfg);
    char why[512] = "";
    int fd = fuzz_memfd();
    int rc = srv_config_load_file(&cfg, fuzz_memfd_put(fd, data, size), why, sizeof why);
    if (rc < 0) {
        FUZZ_REQUIRE(why[0] != 0);
        srv_config_close(&cfg);
        return;
    }
    char why2[512];
    (void) srv_config_check(&cfg, why2, sizeof why2);
    size_t n1 = 0, n2 = 0;
    char *t1 = print_to_string(&cfg, &n1);
    srv_config_t back;
    srv_config_defaults(&back);
    rc = srv_config_load_file(&back, fuzz_memfd_put(fd, t1, n1), why, sizeof why);
    if (rc < 0) fprintf(stderr, "--print-config output does not load again: %s\n", why);
    FUZZ_REQUIRE(rc == 0);
    char *t2 = print_to_string(&back, &n2);
    if (n1 != n2 || memcmp(t1, t2, n1) != 0)
        fprintf(stderr, "print/load/print differs:\n%s---\n%s", t1, t2);
    FUZZ_REQUIRE(n1 == n2 && memcmp(t1, t2, n1) == 0);
    free(t1);
    free(t2);
    srv_config_close(&back);
    srv_config_close(&cfg);
}

static void args(const uint8_t *data, size_t size) {
    enum { MAX_ARGS = 64 };
    char *copy = malloc(size + 1);
    FUZZ_REQUIRE(copy != NULL);
    memcpy(copy, data, size);
    copy[size] = 0;
    char *argv[MAX_ARGS + 2];
    int argc = 0;
    argv[argc++] = "mdcd";
    for (char *s = copy, *e; s && argc < MAX_ARGS + 1; s = e ? e + 1 : NULL) {
        e = strchr(s, '\n');
        if (e) *e = 0;
        if (strncmp(s, "--config", 8) == 0) continue;
        argv[argc++] = s;
    }
    argv[argc] = NULL;
    srv_config_t cfg;
    srv_config_defaults(&cfg);
    char why[512] = "";
    int action = -1;
    int rc = srv_config_parse_args(&cfg, argc, argv, &action, why, sizeof why);
    if (rc < 0) FUZZ_REQUIRE(why[0] != 0);
    else FUZZ_REQUIRE(action == SRV_CONFIG_RUN || action == SRV_CONFIG_HELP ||
                      action == SRV_CONFIG_PRINT || action == SRV_CONFIG_MAN);
    srv_config_close(&cfg);
    free(copy);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size > 65536) return 0;
    file_round_trip(data, size);
    args(data, size);
    return 0;
}
