/*
 * bigbuf.h - large buffers that go straight back to the operating system when freed.
 *
 * The daemon loads a model (file bytes, parameters, per-worker activation scratch) on a
 * thread-pool thread and frees the previous one when its last request ends. Through malloc
 * those buffers land in a thread arena or, once glibc's dynamic mmap threshold has grown past
 * their size, on the main heap; either way a free keeps the pages, and the resident size
 * grew by the model's size at every reload. These helpers map anonymous memory instead, so
 * a free is an munmap and the memory is gone at once.
 *
 *   float *p = mdc_bigbuf_alloc(bytes);   // zeroed, page-aligned (so 64-byte aligned); NULL on
 *                                         // failure (bytes 0 gives a one-page buffer)
 *   mdc_bigbuf_free(p, bytes);            // the same byte count; NULL is fine
 *
 * Thread-safe (mmap/munmap). Use them for buffers of at least a few hundred kilobytes:
 * each one costs whole pages.
 */
#ifndef MDC_BIGBUF_H
#define MDC_BIGBUF_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

void *mdc_bigbuf_alloc(size_t bytes);
void mdc_bigbuf_free(void *p, size_t bytes);

#ifdef __cplusplus
}
#endif

#endif
