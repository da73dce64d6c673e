/*
 * wsclient.c - the test WebSocket client's reads (wsclient.h): a read that times out part-way
 * through a message keeps the bytes it has, so the next read returns the whole message; pings
 * inside a fragmented message are answered once; frames after it are untouched.
 *
 * The "server" here is one end of a socketpair that writes frames by hand, in pieces, with
 * pauses longer than the client's timeout. No daemon runs.
 */
#include "itest.h"
#include "testutil.h"

/* An unmasked server frame: fin, opcode, payload. Returns its length in out. */
static size_t frame(unsigned char *out, int fin, int op, const char *p, size_t n) {
    size_t h = 0;
    out[h++] = (unsigned char) ((fin ? 0x80 : 0) | op);
    if (n < 126) {
        out[h++] = (unsigned char) n;
    } else {
        out[h++] = 126;
        out[h++] = (unsigned char) (n >> 8);
        out[h++] = (unsigned char) n;
    }
    memcpy(out + h, p, n);
    return h + n;
}

static int pair(wsc_t *c, int *srv) {
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_STREAM, 0, sv) < 0) return -1;
    memset(c, 0, sizeof *c);
    c->fd = sv[0];
    *srv = sv[1];
    return 0;
}

static void test_timeout_mid_message(void) {
    wsc_t c;
    int srv;
    T_CHECK(pair(&c, &srv) == 0, "socketpair");
    char payload[1000];
    for (size_t i = 0; i < sizeof payload; i++) payload[i] = (char) ('a' + i % 26);
    unsigned char buf[2200];
    size_t n = frame(buf, 1, WSC_TEXT, payload, sizeof payload);
    n += frame(buf + n, 1, WSC_TEXT, "next", 4);
    /* every cut: header split, inside the extended length, inside the payload */
    size_t cuts[] = {1, 3, 4, 500, 1003};
    int all = 1;
    for (size_t k = 0; k < sizeof cuts / sizeof cuts[0]; k++) {
        T_CHECK(write(srv, buf, cuts[k]) == (ssize_t) cuts[k], "write first part");
        wsc_msg_t m;
        int rc = wsc_recv(&c, 30, &m);
        T_CHECK(rc == -2, "cut at %zu: a timeout, not %d", cuts[k], rc);
        T_CHECK(write(srv, buf + cuts[k], n - cuts[k]) == (ssize_t) (n - cuts[k]), "write rest");
        rc = wsc_recv(&c, 1000, &m);
        int ok = rc == 0 && m.opcode == WSC_TEXT && m.len == sizeof payload &&
                 memcmp(m.data, payload, sizeof payload) == 0;
        T_CHECK(ok, "cut at %zu: the whole message after the timeout (rc %d, %zu bytes)", cuts[k],
                rc, m.len);
        wsc_msg_free(&m);
        rc = wsc_recv(&c, 1000, &m);
        T_CHECK(rc == 0 && m.len == 4 && memcmp(m.data, "next", 4) == 0,
                "cut at %zu: the frame after it intact", cuts[k]);
        all &= ok;
        wsc_msg_free(&m);
    }
    printf("  a 1000-byte message cut at 1, 3, 4, 500, 1003 bytes and read with 30 ms timeouts: "
           "%s\n",
           all ? "every one whole" : "broken");
    close(srv);
    wsc_abort(&c);
}

static void test_ping_inside_fragments(void) {
    wsc_t c;
    int srv;
    T_CHECK(pair(&c, &srv) == 0, "socketpair");
    unsigned char buf[256];
    size_t n = frame(buf, 0, WSC_TEXT, "hello ", 6);
    size_t ping_end = n + frame(buf + n, 1, WSC_PING, "p", 1);
    n = ping_end + frame(buf + ping_end, 1, 0, "world", 5);
    T_CHECK(write(srv, buf, ping_end) == (ssize_t) ping_end, "write");
    wsc_msg_t m;
    T_CHECK(wsc_recv(&c, 30, &m) == -2, "the message is not whole yet");
    T_CHECK(c.pings == 1, "the ping was answered (%d)", c.pings);
    T_CHECK(write(srv, buf + ping_end, n - ping_end) == (ssize_t) (n - ping_end), "write");
    int rc = wsc_recv(&c, 1000, &m);
    T_CHECK(rc == 0 && m.len == 11 && strcmp(m.data, "hello world") == 0, "fragments joined: '%s'",
            rc == 0 ? m.data : "");
    T_CHECK(c.pings == 1, "the ping answered once (%d)", c.pings);
    wsc_msg_free(&m);
    /* the pong went back to the server, masked */
    unsigned char pong[16];
    ssize_t k = read(srv, pong, sizeof pong);
    T_CHECK(k == 2 + 4 + 1 && (pong[0] & 0x0f) == WSC_PONG && (pong[1] & 0x80),
            "one pong (%zd bytes)", k);
    close(srv);
    wsc_abort(&c);
}

int main(void) {
    signal(SIGPIPE, SIG_IGN);
    T_RUN(test_timeout_mid_message);
    T_RUN(test_ping_inside_fragments);
    return T_DONE();
}
