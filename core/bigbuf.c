/* bigbuf.c - anonymous mappings for large buffers (see bigbuf.h). */
#include "bigbuf.h"

#include <stdint.h>
#include <sys/mman.h>

void *mdc_bigbuf_alloc(size_t bytes) {
    if (bytes == 0) bytes = 1;
    if (bytes > SIZE_MAX / 2) return NULL;
    void *p = mmap(NULL, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    return p == MAP_FAILED ? NULL : p;
}

void mdc_bigbuf_free(void *p, size_t bytes) {
    if (!p) return;
    munmap(p, bytes ? bytes : 1);
}
