/*
 * Keeps the documentation and the seed corpus honest: every ```json block of proto/PROTOCOL.md
 * that is a message parses (as a client message, or else as a server message), and every file
 * of tests/fuzz/corpus/proto parses with the parser its prefix names (c_ client, s_ server,
 * b_ binary), except x_ files: client messages that must be refused (inputs of earlier
 * faults, kept as fuzz seeds). A doc example that drifts from the code fails here.
 */
#include <dirent.h>
#include <stdio.h>
#include <string.h>

#include "proto.h"
#include "testutil.h"

static char *slurp(const char *path, size_t *len) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *s = malloc((size_t) n + 1);
    size_t got = fread(s, 1, (size_t) n, f);
    fclose(f);
    s[got] = '\0';
    *len = got;
    return s;
}

static int parse_any(const char *s, size_t n, char *why, size_t cap) {
    mdc_proto_msg_t m;
    mdc_proto_smsg_t sm;
    mdc_proto_err_t e1, e2;
    if (mdc_proto_parse_client(s, n, NULL, &m, &e1) == 0) {
        mdc_proto_msg_free(&m);
        return 1;
    }
    if (mdc_proto_parse_server(s, n, NULL, &sm, &e2) == 0) {
        mdc_proto_smsg_free(&sm);
        return 2;
    }
    snprintf(why, cap, "client: %s | server: %s", e1.msg, e2.msg);
    return 0;
}

static void test_protocol_md(void) {
    size_t len;
    char *doc = slurp(t_path(t_source_dir(), "proto/PROTOCOL.md"), &len);
    if (!doc) T_SKIP("proto/PROTOCOL.md not found under %s", t_source_dir());
    int n_client = 0, n_server = 0, n_other = 0;
    for (char *p = doc; (p = strstr(p, "```json\n")) != NULL;) {
        p += 8;
        char *end = strstr(p, "```");
        if (!end) break;
        while (*p == ' ') p++; /* blocks indented inside a list */
        size_t n = (size_t) (end - p);
        if (strncmp(p, "{\"type\"", 7) == 0) {
            char why[1200];
            int k = parse_any(p, n, why, sizeof why);
            T_CHECK(k != 0, "example '%.50s...' does not parse: %s", p, why);
            n_client += k == 1, n_server += k == 2;
        } else {
            n_other++;
        }
        p = end + 3;
    }
    printf("  PROTOCOL.md: %d client and %d server examples parse; %d fragments skipped\n",
           n_client, n_server, n_other);
    T_CHECK(n_client >= 6 && n_server >= 8, "too few examples found");
    free(doc);
}

static void test_corpus(void) {
    const char *dir = t_path(t_source_dir(), "tests/fuzz/corpus/proto");
    DIR *d = opendir(dir);
    if (!d) T_SKIP("%s not found", dir);
    int n = 0;
    char path[1024];
    snprintf(path, sizeof path, "%.1000s", dir);
    for (struct dirent *de; (de = readdir(d)) != NULL;) {
        if (de->d_name[0] == '.') continue;
        char file[1600];
        snprintf(file, sizeof file, "%s/%.256s", path, de->d_name);
        size_t len;
        char *s = slurp(file, &len);
        if (!s) continue;
        mdc_proto_msg_t m;
        mdc_proto_smsg_t sm;
        mdc_proto_err_t e = {0};
        int rc = -100;
        if (de->d_name[0] == 'c')
            rc = mdc_proto_parse_client(s, len, NULL, &m, &e), mdc_proto_msg_free(&m);
        else if (de->d_name[0] == 's')
            rc = mdc_proto_parse_server(s, len, NULL, &sm, &e), mdc_proto_smsg_free(&sm);
        else if (de->d_name[0] == 'b')
            rc = mdc_proto_decode_bin(s, len, NULL, &sm, &e), mdc_proto_smsg_free(&sm);
        if (de->d_name[0] == 'x') { /* client messages that must be refused (earlier faults) */
            rc = mdc_proto_parse_client(s, len, NULL, &m, &e);
            mdc_proto_msg_free(&m);
            T_CHECK(rc < 0, "%s: a message that must be refused parsed", de->d_name);
            rc = 0;
        }
        T_CHECK(rc == 0, "%s: rc %d %s", de->d_name, rc, e.msg);
        mdc_proto_fuzz_one((const uint8_t *) s, len);
        free(s);
        n++;
    }
    closedir(d);
    printf("  %d corpus files parse\n", n);
    T_CHECK(n >= 15, "only %d corpus files", n);
}

int main(void) {
    T_RUN(test_protocol_md);
    T_RUN(test_corpus);
    return T_DONE();
}
