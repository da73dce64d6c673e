/*
 * outq.h - encoded messages on their way from compute workers to the loop thread.
 *
 *   srv_msg_t *m = srv_msg_new(len);            // LWS_PRE bytes of headroom before m->data
 *   memcpy(m->data, bytes, len); m->conn_id = c; m->flags = SRV_MSG_BINARY;
 *   srv_outq_push(&q, m);                        // any thread; wakes the loop (uv_async_send)
 *   ...on the loop thread, in the async callback:
 *   srv_msg_t *all = srv_outq_take(&q);          // the whole queue, in push order
 *
 * A message belongs to the queue once pushed and to the taker afterwards; srv_msg_free frees
 * one message. The queue is a mutex-protected singly linked list: pushes are O(1) and the
 * loop takes everything at once, so the lock is held for a few pointer moves only.
 */
#ifndef MDC_SERVER_OUTQ_H
#define MDC_SERVER_OUTQ_H

#include <libwebsockets.h>
#include <pthread.h>
#include <stdint.h>
#include <uv.h>

enum {
    SRV_MSG_BINARY = 1 << 0, /* send as a binary WebSocket message */
    SRV_MSG_FINAL = 1 << 1,  /* last message of a request (done or error) */
};

/* What a message is, so the loop can keep its per-request bookkeeping (status replies,
 * in-flight counts) without parsing what it sends. */
enum {
    SRV_KIND_OTHER = 0,
    SRV_KIND_PROGRESS,
    SRV_KIND_FRAMES,
    SRV_KIND_IMU,
    SRV_KIND_DONE,
    SRV_KIND_ERROR,
};

typedef struct srv_msg {
    struct srv_msg *next;
    uint64_t conn_id;
    uint32_t flags;
    int kind;             /* SRV_KIND_* */
    uint32_t handle;      /* request handle on its connection, 0 if none */
    int step, total;      /* progress: sampler steps done / total */
    int rows;             /* frames: frames carried (for metrics and status) */
    size_t len;
    unsigned char *data;  /* the payload; LWS_PRE writable bytes precede it */
    void *alloc;          /* what to free (data - LWS_PRE) */
} srv_msg_t;

/* A message with len bytes of room after LWS_PRE headroom. */
srv_msg_t *srv_msg_new(size_t len);
srv_msg_t *srv_msg_from(const void *bytes, size_t len, uint64_t conn_id, uint32_t flags);
/* Adopts an allocation with the payload at alloc + LWS_PRE (mdc_proto_buf_take's result). */
srv_msg_t *srv_msg_adopt(void *alloc, size_t len, uint64_t conn_id, uint32_t flags);
void srv_msg_free(srv_msg_t *m);
void srv_msg_free_list(srv_msg_t *m);

typedef struct srv_outq {
    pthread_mutex_t lock;
    srv_msg_t *head, *tail;
    uv_async_t *wake; /* may be NULL in tests */
} srv_outq_t;

void srv_outq_init(srv_outq_t *q, uv_async_t *wake);
void srv_outq_close(srv_outq_t *q); /* frees what is left */
void srv_outq_push(srv_outq_t *q, srv_msg_t *m);
srv_msg_t *srv_outq_take(srv_outq_t *q);

#endif
