/*
 * token_subprotocol.c - the browser form of the bearer token (proto/PROTOCOL.md, "Browser
 * authentication"): the token as a second Sec-WebSocket-Protocol value
 * "base64url.bearer.mdcd.<base64url token>", next to the header form. Right value: 101, the
 * selected subprotocol is mdc.v1 and never the token value, a request completes; a wrong
 * value, a wrong encoding, or padding: 401; the value without mdc.v1: 400 with the token
 * redacted; /metrics refuses the subprotocol form and takes the header. The token, plain or
 * encoded, never appears in the log.
 */
#include <ctype.h>

#include "itest.h"
#include "testutil.h"

#define TOKEN "s3cret-token-0123456789abcdef"

static char g_dir[256], g_model[512];

static void b64url(const char *in, char *out) {
    static const char a[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
    size_t n = strlen(in), o = 0;
    for (size_t i = 0; i < n; i += 3) {
        unsigned v = (unsigned char) in[i] << 16;
        if (i + 1 < n) v |= (unsigned char) in[i + 1] << 8;
        if (i + 2 < n) v |= (unsigned char) in[i + 2];
        out[o++] = a[(v >> 18) & 63];
        out[o++] = a[(v >> 12) & 63];
        if (i + 1 < n) out[o++] = a[(v >> 6) & 63];
        if (i + 2 < n) out[o++] = a[v & 63];
    }
    out[o] = 0;
}

/* A raw upgrade: the HTTP status and the Sec-WebSocket-Protocol the server selected. */
static int handshake(int port, const char *protocols, const char *extra, char *selected, size_t n) {
    selected[0] = 0;
    int fd = itest_dial(port, 2000);
    if (fd < 0) return -1;
    char req[4096];
    int len = snprintf(req, sizeof req,
                       "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                       "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                       "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: %s\r\n%s\r\n",
                       protocols, extra ? extra : "");
    char head[4096];
    size_t got = 0;
    if (itest_write_all(fd, req, (size_t) len) == 0) {
        double end = itest_now() + 5;
        while (got < sizeof head - 1 && itest_read_exact(fd, head + got, 1, end) == 0) {
            got++;
            head[got] = 0;
            if (got >= 4 && !memcmp(head + got - 4, "\r\n\r\n", 4)) break;
        }
    }
    close(fd);
    head[got] = 0;
    int status = 0;
    sscanf(head, "HTTP/1.%*d %d", &status);
    for (char *q = head; *q; q++) *q = (char) tolower((unsigned char) *q);
    const char *p = strstr(head, "\nsec-websocket-protocol:");
    if (p) {
        p += 24;
        while (*p == ' ') p++;
        size_t k = strcspn(p, "\r\n");
        snprintf(selected, n, "%.*s", (int) k, p);
    }
    return status;
}

static int metrics_status(int port, const char *header) {
    int fd = itest_dial(port, 2000);
    char rq[1024], head[16] = "";
    snprintf(rq, sizeof rq,
             "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\n%sConnection: close\r\n\r\n", header);
    if (fd >= 0 && itest_write_all(fd, rq, strlen(rq)) == 0)
        itest_read_exact(fd, head, 12, itest_now() + 5);
    if (fd >= 0) close(fd);
    int st = 0;
    sscanf(head, "HTTP/1.%*d %d", &st);
    return st;
}

static void test_subprotocol_token(void) {
    char tok[300];
    snprintf(tok, sizeof tok, "%s/token", g_dir);
    FILE *f = fopen(tok, "w");
    if (f) fputs(TOKEN "\n", f), fclose(f);
    chmod(tok, 0600);
    mdcd_t d;
    const char *extra[] = {"--token_file", tok, NULL};
    if (mdcd_start(&d, g_dir, g_model, extra) < 0) {
        T_CHECK(0, "daemon start with a token");
        return;
    }
    char enc[128], wrong_enc[128], list[512], sel[256];
    b64url(TOKEN, enc);
    b64url(TOKEN "X", wrong_enc);

    int st = handshake(d.port, "mdc.v1", "Authorization: Bearer " TOKEN "\r\n", sel, sizeof sel);
    printf("  header form, right token      -> %d, selected '%s'\n", st, sel);
    T_CHECK(st == 101 && !strcmp(sel, "mdc.v1"), "header: %d '%s'", st, sel);
    snprintf(list, sizeof list, "mdc.v1, base64url.bearer.mdcd.%s", enc);
    st = handshake(d.port, list, NULL, sel, sizeof sel);
    printf("  subprotocol form, right token -> %d, selected '%s'\n", st, sel);
    T_CHECK(st == 101 && !strcmp(sel, "mdc.v1"), "subprotocol: %d, selected '%s' (want mdc.v1)", st,
            sel);
    snprintf(list, sizeof list, "base64url.bearer.mdcd.%s, mdc.v1", enc);
    st = handshake(d.port, list, NULL, sel, sizeof sel);
    printf("  token value first in the list -> %d, selected '%s'\n", st, sel);
    T_CHECK(st == 101 && !strcmp(sel, "mdc.v1"), "token first: %d '%s'", st, sel);
    snprintf(list, sizeof list, "mdc.v1, base64url.bearer.mdcd.%s", wrong_enc);
    st = handshake(d.port, list, NULL, sel, sizeof sel);
    printf("  subprotocol form, wrong token -> %d\n", st);
    T_CHECK(st == 401, "wrong token: %d (want 401)", st);
    snprintf(list, sizeof list, "mdc.v1, base64url.bearer.mdcd.%s==", enc);
    st = handshake(d.port, list, NULL, sel, sizeof sel);
    printf("  padded (= is not base64url)   -> %d\n", st);
    T_CHECK(st == 401, "padded: %d (want 401)", st);
    snprintf(list, sizeof list, "mdc.v1, base64url.bearer.mdcd." TOKEN);
    st = handshake(d.port, list, NULL, sel, sizeof sel);
    printf("  the token not encoded         -> %d\n", st);
    T_CHECK(st == 401, "plain token: %d (want 401)", st);
    st = handshake(d.port, "mdc.v1", NULL, sel, sizeof sel);
    T_CHECK(st == 401, "no token at all: %d (want 401)", st);
    snprintf(list, sizeof list, "base64url.bearer.mdcd.%s", enc);
    st = handshake(d.port, list, NULL, sel, sizeof sel);
    printf("  token value without mdc.v1    -> %d\n", st);
    T_CHECK(st == 400, "no mdc.v1: %d (want 400)", st);

    /* a request over a connection authorised by the subprotocol value */
    wsc_t c;
    snprintf(list, sizeof list, "mdc.v1, base64url.bearer.mdcd.%s", enc);
    int rc = wsc_connect_ex(&c, d.port, list, NULL, 3000, &st);
    T_CHECK(rc == 0 && st == 101, "connect with the subprotocol token: rc %d, %d", rc, st);
    if (rc == 0) {
        itest_opt_t o = itest_default_opt();
        char *j = itest_request_json("sub-1", &o);
        wsc_send_text(&c, j, -1);
        free(j);
        itest_result_t res;
        itest_collect(&c, "sub-1", 30000, &res);
        printf("  a request on it               -> done %d, %d frames\n", res.done,
               res.done_frames);
        T_CHECK(res.done && res.frames_ok, "request on the subprotocol-authorised connection");
        itest_result_free(&res);
        wsc_close(&c);
    }

    /* /metrics: the header only */
    char h[512];
    snprintf(h, sizeof h, "Sec-WebSocket-Protocol: mdc.v1, base64url.bearer.mdcd.%s\r\n", enc);
    int m1 = metrics_status(d.port, h);
    int m2 = metrics_status(d.port, "Authorization: Bearer " TOKEN "\r\n");
    printf("  /metrics with the subprotocol form -> %d, with the header -> %d\n", m1, m2);
    T_CHECK(m1 == 401 && m2 == 200, "/metrics: subprotocol %d (want 401), header %d (want 200)", m1,
            m2);

    T_CHECK(mdcd_log_count(&d, TOKEN) == 0 && mdcd_log_count(&d, enc) == 0,
            "the token (plain %d, encoded %d times) is not in the log", mdcd_log_count(&d, TOKEN),
            mdcd_log_count(&d, enc));
    T_CHECK(mdcd_log_count(&d, "base64url.bearer.mdcd.<token>") >= 1,
            "the 400 refusal names the value redacted");
    int code = -1;
    T_CHECK(mdcd_stop(&d, SIGTERM, 15000, &code) == 0 && code == 0, "exit code %d", code);
}

int main(void) {
    if (itest_tmpdir(g_dir, sizeof g_dir) < 0) return 1;
    if (itest_make_model(g_dir, "tiny", 1, "tiny.safetensors", g_model, sizeof g_model) < 0)
        return 1;
    T_RUN(test_subprotocol_token);
    return T_DONE();
}
