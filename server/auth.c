/*
 * auth.c - the bearer token and the subprotocol list of an upgrade (auth.h).
 */
#include "auth.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "log.h"
#include "proto.h"

/* Compares the presented token with the secret in time that depends only on the secret's
 * length, so response timing tells an attacker nothing about how much of a guess matched. */
int srv_token_equal(const char *want, size_t wl, const char *got, size_t gl) {
    unsigned diff = (unsigned) (wl != gl);
    for (size_t i = 0; i < wl; i++)
        diff |= (unsigned char) want[i] ^ (unsigned char) (gl ? got[i % gl] : 0);
    return diff == 0;
}

/* Decodes base64url without padding (RFC 4648 section 5); -1 on a character outside the
 * alphabet, a '=' or an impossible length. */
static long b64url_decode(const char *in, size_t n, char *out, size_t cap) {
    unsigned acc = 0;
    int bits = 0;
    size_t o = 0;
    if (n % 4 == 1) return -1;
    for (size_t i = 0; i < n; i++) {
        char c = in[i];
        int v = c >= 'A' && c <= 'Z'   ? c - 'A'
                : c >= 'a' && c <= 'z' ? c - 'a' + 26
                : c >= '0' && c <= '9' ? c - '0' + 52
                : c == '-'             ? 62
                : c == '_'             ? 63
                                       : -1;
        if (v < 0) return -1;
        acc = (acc << 6) | (unsigned) v;
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            if (o >= cap) return -1;
            out[o++] = (char) ((acc >> bits) & 0xff);
        }
    }
    return (long) o;
}

/* 1 when a Sec-WebSocket-Protocol value of the list carries the right token. Every value
 * with the prefix is compared (in constant time, like the header), so a wrong one can never
 * pass because a later one is right only by position. */
int srv_subprotocol_token_ok(const char *token, size_t token_len, const char *list) {
    const size_t pl = strlen(SRV_TOKEN_SUBPROTOCOL);
    int ok = 0;
    for (const char *p = list; *p;) {
        while (*p == ' ' || *p == '\t' || *p == ',') p++;
        const char *e = p;
        while (*e && *e != ',' && *e != ' ' && *e != '\t') e++;
        if ((size_t) (e - p) > pl && memcmp(p, SRV_TOKEN_SUBPROTOCOL, pl) == 0) {
            char tok[1100];
            long n = b64url_decode(p + pl, (size_t) (e - p) - pl, tok, sizeof tok);
            if (n > 0 && srv_token_equal(token, token_len, tok, (size_t) n)) ok = 1;
            memset(tok, 0, sizeof tok);
        }
        p = e;
    }
    return ok;
}

/* The Sec-WebSocket-Protocol list with every token value replaced, for messages and logs. */
void srv_redact_protocols(const char *list, char *out, size_t n) {
    size_t o = 0;
    const size_t pl = strlen(SRV_TOKEN_SUBPROTOCOL);
    for (const char *p = list; *p && o + 1 < n;) {
        if (strncmp(p, SRV_TOKEN_SUBPROTOCOL, pl) == 0) {
            o += (size_t) snprintf(out + o, n - o, "%s<token>", SRV_TOKEN_SUBPROTOCOL);
            if (o >= n) o = n - 1;
            while (*p && *p != ',' && *p != ' ') p++;
            continue;
        }
        out[o++] = *p++;
    }
    out[o < n ? o : n - 1] = 0;
}

int srv_in_list(const char *list, const char *addr, int nocase) {
    size_t al = strlen(addr);
    for (const char *p = list ? list : ""; *p;) {
        while (*p == ' ' || *p == ',') p++;
        const char *e = p;
        while (*e && *e != ',') e++;
        const char *t = e;
        while (t > p && t[-1] == ' ') t--;
        if ((size_t) (t - p) == al && al &&
            (nocase ? strncasecmp(p, addr, al) : strncmp(p, addr, al)) == 0)
            return 1;
        p = e;
    }
    return 0;
}

/* 1 when the comma-separated Sec-WebSocket-Protocol list offers MDC_PROTO_SUBPROTOCOL. */
int srv_offers_subprotocol(const char *list) {
    const size_t want = strlen(MDC_PROTO_SUBPROTOCOL);
    for (const char *p = list; *p;) {
        while (*p == ' ' || *p == '\t' || *p == ',') p++;
        const char *e = p;
        while (*e && *e != ',' && *e != ' ' && *e != '\t') e++;
        if ((size_t) (e - p) == want && memcmp(p, MDC_PROTO_SUBPROTOCOL, want) == 0) return 1;
        p = e;
    }
    return 0;
}

/* Reads the token file: one line, surrounding whitespace ignored, no spaces or control
 * characters inside. 0, or -1 with why. */
int srv_load_token(const char *path, char **token, size_t *token_len, char *why, size_t n) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(why, n, "token_file %s: %s", path, strerror(errno));
        return -1;
    }
    /* A secret that every local user can read is no secret; say so (the operator may have a
     * reason, e.g. a read-only mount, so this warns rather than refuses). */
    struct stat sb;
    if (fstat(fileno(f), &sb) == 0 && (sb.st_mode & (S_IROTH | S_IWOTH)))
        srv_log(SRV_LOG_WARN, "token file is readable by other users",
                "token_file=\"%s\" mode=%04o hint=\"chmod 600 the file, or use systemd "
                "LoadCredential=\"",
                path, (unsigned) (sb.st_mode & 07777));
    char buf[1026];
    size_t len = fread(buf, 1, sizeof buf - 1, f);
    int big = !feof(f);
    fclose(f);
    if (big) {
        snprintf(why, n, "token_file %s: longer than 1024 bytes", path);
        return -1;
    }
    buf[len] = 0;
    char *t = buf;
    while (*t == ' ' || *t == '\t' || *t == '\r' || *t == '\n') t++;
    size_t tl = strlen(t);
    while (tl && (t[tl - 1] == ' ' || t[tl - 1] == '\t' || t[tl - 1] == '\r' || t[tl - 1] == '\n'))
        tl--;
    t[tl] = 0;
    if (tl < 16) {
        snprintf(why, n, "token_file %s: the token has %zu characters; use at least 16", path, tl);
        return -1;
    }
    for (size_t i = 0; i < tl; i++)
        if ((unsigned char) t[i] <= ' ' || (unsigned char) t[i] >= 127) {
            snprintf(why, n,
                     "token_file %s: the token must be printable ASCII without spaces "
                     "(character %zu is not)",
                     path, i + 1);
            return -1;
        }
    *token = strdup(t);
    *token_len = tl;
    memset(buf, 0, sizeof buf);
    return *token ? 0 : -1;
}

/* Each TLS file must be readable now: a wrong path is a start-up error naming the file. */
int srv_check_readable(const char *key, const char *path, char *why, size_t n) {
    FILE *f = fopen(path, "rb");
    if (!f) {
        snprintf(why, n, "%s %s: %s", key, path, strerror(errno));
        return -1;
    }
    fclose(f);
    return 0;
}
