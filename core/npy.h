/*
 * npy.h - NumPy .npy arrays and .npz archives (zips of .npy members), read from memory.
 *
 * What video pose estimators write: VideoPose3D's --viz-export and MotionBERT's X3D.npy are
 * (frames, 17, 3) float32 .npy files; np.savez / np.savez_compressed put one or more such
 * arrays in a zip (members stored, or deflate-compressed). Only what those files need is
 * read: format versions 1.0, 2.0 and 3.0; numeric dtypes b1/i1..i8/u1..u8/f2/f4/f8 in either
 * byte order are described, but mdc_npy_get() converts floats (f4, f8) and integers only;
 * Fortran order and object (pickled) arrays are refused with a message.
 *
 *   mdc_npy_t a;
 *   if (mdc_npy_parse(buf, len, "pose.npy", &a, &err) < 0) ...   // a.data points into buf
 *   for (size_t i = 0; i < a.count; i++) v = mdc_npy_get(&a, i);
 *
 *   mdc_zip_entry_t *e = NULL; int n = 0;
 *   mdc_zip_list(zbuf, zlen, "x.npz", &e, &n, &err);              // central directory
 *   unsigned char *m; size_t mlen;
 *   mdc_zip_extract(zbuf, zlen, "x.npz", &e[0], MDC_NPZ_MAX_MEMBER, &m, &mlen, &err);
 *   ... mdc_npy_parse(m, mlen, e[0].name, &a, &err) ...; free(m); free(e);
 *
 * Nothing in a file is trusted: header lengths, shapes, member sizes and offsets are checked
 * against the buffer; a member's uncompressed size is capped (zip bombs) and its CRC-32 is
 * verified. The `what` string names the file in messages. Everything is reentrant.
 *
 * Writing (for tests and tools): mdc_npy_write_f32 writes a version 1.0 '<f4' C-order array.
 */
#ifndef MDC_NPY_H
#define MDC_NPY_H

#include <stddef.h>
#include <stdint.h>

#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MDC_NPY_MAX_DIMS 8
/* Largest .npz member accepted once inflated (1 GiB). */
#define MDC_NPZ_MAX_MEMBER ((size_t) 1 << 30)

typedef struct mdc_npy {
    int major, minor;                 /* format version */
    char descr[32];                   /* dtype string as written, e.g. "<f4" */
    char kind;                        /* 'f' float, 'i' signed, 'u' unsigned, 'b' bool */
    int itemsize;                     /* bytes per element */
    int big_endian;                   /* 1 when the data are big-endian */
    int ndim;
    int64_t shape[MDC_NPY_MAX_DIMS];
    size_t count;                     /* product of shape (1 for a 0-d array) */
    const unsigned char *data;        /* count * itemsize bytes, inside the parsed buffer */
} mdc_npy_t;

/* Parses the header of an .npy image and checks that exactly count * itemsize bytes follow.
 * MDC_EFORMAT for a bad magic/version/header, MDC_EUNSUPPORTED for Fortran order, object or
 * structured dtypes, MDC_EPARSE for a truncated file or extra bytes. */
int mdc_npy_parse(const void *buf, size_t len, const char *what, mdc_npy_t *out,
                  mdc_error_t *err);
/* Element i (C order) as a double; floats and integers (kind 'f' with itemsize 4 or 8, 'i',
 * 'u', 'b'). Float32 values convert exactly. */
double mdc_npy_get(const mdc_npy_t *a, size_t i);
/* 1 when mdc_npy_get can read this dtype. */
int mdc_npy_readable(const mdc_npy_t *a);

/* Writes data (shape[0] x ... x shape[ndim-1] floats, C order) as a v1.0 '<f4' .npy file,
 * atomically. */
int mdc_npy_write_f32(const char *path, const float *data, const int64_t *shape, int ndim,
                      mdc_error_t *err);

/* ---------------------------------------------------------------------- zip (.npz) ----- */

typedef struct mdc_zip_entry {
    char name[256];        /* member name as stored ("arr_0.npy") */
    int method;            /* 0 stored, 8 deflate; others are refused on extract */
    int flags;             /* general-purpose bit flags (bit 0: encrypted) */
    uint32_t crc32;
    uint64_t comp_size, size; /* compressed and uncompressed bytes */
    uint64_t local_offset;    /* of the local file header */
} mdc_zip_entry_t;

/* Reads the central directory (ZIP64 included) into a malloc'ed array of *n entries.
 * MDC_EFORMAT when buf is not a zip or the directory is inconsistent with the buffer. */
int mdc_zip_list(const void *buf, size_t len, const char *what, mdc_zip_entry_t **entries,
                 int *n, mdc_error_t *err);
/* Extracts one member into a malloc'ed buffer (*out, *out_len), checking its size against
 * max_size before inflating anything, the inflated length against the directory and the
 * CRC-32. */
int mdc_zip_extract(const void *buf, size_t len, const char *what, const mdc_zip_entry_t *e,
                    size_t max_size, unsigned char **out, size_t *out_len, mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
