/*
 * rxcheck.h - checks that WebSocket clients mask their frames (RFC 6455 section 5.1).
 *
 * A server must close a connection whose client sends an unmasked frame (status 1002).
 * libwebsockets 4.1.6, the version Debian 12 packages, unmasks when the mask bit is set and
 * otherwise delivers the payload as it is, with no way for the callback to tell the two
 * apart. So mdcd watches the bytes lws reads: this file defines recv() and SSL_read(), which
 * the dynamic linker binds lws's calls to (the executable's definitions come first), passes
 * each call to the next definition (libc's, or a sanitizer's, or libssl's), and runs a tiny
 * frame-header parser over what was read on the connections it tracks: the HTTP request up to
 * its blank line, then, after an Upgrade request, frame headers, skipping payloads. Only the
 * mask bit is judged; everything else stays lws's job. Plain connections are parsed in recv,
 * TLS connections in SSL_read (recv sees ciphertext there). Remove this file once the
 * packaged libwebsockets checks the mask bit itself.
 *
 *   srv_rxcheck_init();                   // on the event-loop thread, before lws starts
 *   srv_rxcheck_track(fd, tls);           // at accept (LWS_CALLBACK_FILTER_NETWORK_CONNECTION)
 *   if (srv_rxcheck_unmasked(fd)) ...;    // close with 1002
 *   srv_rxcheck_active();                 // 1 once a tracked read went through the hooks
 *
 * Threads: all calls and the parsing happen on the loop thread (lws reads only there); a
 * recv() on another thread is passed through untouched.
 */
#ifndef MDC_SERVER_RXCHECK_H
#define MDC_SERVER_RXCHECK_H

void srv_rxcheck_init(void);
void srv_rxcheck_track(int fd, int tls);
int srv_rxcheck_unmasked(int fd);
int srv_rxcheck_active(void);
void srv_rxcheck_free(void);

#endif
