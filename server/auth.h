/*
 * auth.h - the bearer token and the subprotocol list of a WebSocket upgrade: the pieces of
 * server.c's security checks that need no connection state (server.c's confirm_upgrade()
 * uses them; SERVER.md, "Authentication").
 *
 * The token is presented either as `Authorization: Bearer <token>` or, from a browser, as a
 * Sec-WebSocket-Protocol value SRV_TOKEN_SUBPROTOCOL<token in base64url without padding>
 * beside MDC_PROTO_SUBPROTOCOL (PROTOCOL.md, "Browser authentication"). Every comparison with
 * the secret takes time that depends only on the secret's length. Nothing here keeps state;
 * srv_load_token logs a warning for a token file other users can read.
 */
#ifndef SRV_AUTH_H
#define SRV_AUTH_H

#include <stddef.h>

/* The prefix of the browser form of the token, after Kubernetes'
 * "base64url.bearer.authorization.k8s.io.". */
#define SRV_TOKEN_SUBPROTOCOL "base64url.bearer.mdcd."

/* 1 when got (gl bytes) equals want (wl bytes); constant time in wl. */
int srv_token_equal(const char *want, size_t wl, const char *got, size_t gl);
/* 1 when a value of the Sec-WebSocket-Protocol list carries token (every value with the
 * prefix is compared, so a wrong one never passes by position). */
int srv_subprotocol_token_ok(const char *token, size_t token_len, const char *list);
/* The list with every token value replaced by "<token>", for messages and logs. */
void srv_redact_protocols(const char *list, char *out, size_t n);
/* 1 when the list offers MDC_PROTO_SUBPROTOCOL. */
int srv_offers_subprotocol(const char *list);
/* 1 when item is one of the comma-separated entries of list (exact; nocase: ASCII case
 * ignored, for origins). */
int srv_in_list(const char *list, const char *item, int nocase);
/* Reads the token file (one line, at least 16 printable characters without spaces): 0 with
 * *token malloc'ed, or -1 with why. */
int srv_load_token(const char *path, char **token, size_t *token_len, char *why, size_t n);
/* 0 when path can be opened for reading now, or -1 with why ("KEY PATH: reason"). */
int srv_check_readable(const char *key, const char *path, char *why, size_t n);

#endif
