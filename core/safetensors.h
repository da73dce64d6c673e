/*
 * safetensors.h - reader and writer of the safetensors tensor file format.
 *
 * The format (huggingface/safetensors, the same bytes Python's `safetensors` package reads
 * and writes):
 *
 *   bytes 0..8      N, the header length, unsigned 64-bit little-endian
 *   bytes 8..8+N    a JSON object, UTF-8, possibly padded at the end with spaces:
 *                     {"__metadata__": {"key": "value", ...},           (optional)
 *                      "NAME": {"dtype": "F32", "shape": [20, 512],
 *                               "data_offsets": [BEGIN, END]}, ...}
 *   bytes 8+N..     the data buffer; a tensor's bytes are [BEGIN, END) relative to its start,
 *                   row-major (C order), little-endian.
 *
 * What the reader enforces (everything else is refused with a message naming the tensor):
 * N fits in the file and is below MDC_ST_MAX_HEADER; the header is one JSON object in the
 * schema above (a small strict parser: no duplicate keys, no unknown fields in a tensor
 * entry, integers only for shapes and offsets, metadata values strings only); dtypes are
 * known names; END - BEGIN equals the element count times the dtype size; and the tensors
 * tile the data buffer exactly — sorted by BEGIN they start at 0, each begins where the
 * previous ends and the last ends at the file's end (no overlap, no hole, nothing out of
 * range, no trailing bytes). The writer emits F32/any dtype tensors in the given order,
 * pads the header so the data starts on an 8-byte boundary, and replaces the target file
 * atomically (temp file in the same folder, fsync, rename, fsync of the folder).
 *
 *   mdc_safetensors_t *st = NULL;
 *   if (mdc_safetensors_open(path, &st, &err) < 0) ...;     // reads the whole file
 *   const mdc_st_tensor_t *t = mdc_safetensors_find(st, "out.weight");
 *   const char *v = mdc_safetensors_meta(st, "mdc.latent");
 *   mdc_safetensors_read_f32(st, t, dst);                    // LE -> host floats
 *   mdc_safetensors_free(st);
 *
 * A parsed file owns its bytes and is immutable: any thread may read it.
 */
#ifndef MDC_SAFETENSORS_H
#define MDC_SAFETENSORS_H

#include <stddef.h>
#include <stdint.h>

#include "status.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MDC_ST_MAX_HEADER (100u << 20) /* 100 MB, the reference implementation's limit */
#define MDC_ST_MAX_DIMS 8

typedef enum mdc_st_dtype {
    MDC_ST_BOOL, MDC_ST_U8, MDC_ST_I8, MDC_ST_I16, MDC_ST_U16, MDC_ST_F16, MDC_ST_BF16,
    MDC_ST_I32, MDC_ST_U32, MDC_ST_F32, MDC_ST_F64, MDC_ST_I64, MDC_ST_U64,
    MDC_ST_F8_E4M3, MDC_ST_F8_E5M2,
    MDC_ST_N_DTYPES
} mdc_st_dtype_t;

/* "F32" for MDC_ST_F32; NULL when out of range. */
const char *mdc_st_dtype_name(int dtype);
/* Bytes per element. */
size_t mdc_st_dtype_size(int dtype);

typedef struct mdc_st_tensor {
    char *name;
    int dtype;                          /* mdc_st_dtype_t */
    int ndim;                           /* 0 (scalar) .. MDC_ST_MAX_DIMS */
    uint64_t shape[MDC_ST_MAX_DIMS];
    uint64_t numel;                     /* product of shape (1 for a scalar) */
    uint64_t begin, end;                /* byte range in the data buffer */
} mdc_st_tensor_t;

typedef struct mdc_safetensors {
    uint8_t *bytes;        /* whole file */
    size_t size;
    size_t data_start;     /* 8 + N */
    int n_tensors;
    mdc_st_tensor_t *tensors; /* in header order */
    int n_meta;
    char **meta_keys, **meta_values;
    int bytes_big;         /* bytes came from mdc_bigbuf_alloc (files), else malloc */
} mdc_safetensors_t;

/* Reads and validates a file. MDC_EIO (cannot read), MDC_EFORMAT (any violation above, with
 * a message that names the tensor or header position), MDC_ENOMEM. */
int mdc_safetensors_open(const char *path, mdc_safetensors_t **out, mdc_error_t *err);
/* Same from memory (copied), for tests and fuzzing. */
int mdc_safetensors_parse(const void *bytes, size_t size, mdc_safetensors_t **out,
                          mdc_error_t *err);
void mdc_safetensors_free(mdc_safetensors_t *st);

const mdc_st_tensor_t *mdc_safetensors_find(const mdc_safetensors_t *st, const char *name);
/* Metadata value, or NULL when the key is absent. */
const char *mdc_safetensors_meta(const mdc_safetensors_t *st, const char *key);
/* The tensor's raw little-endian bytes (end - begin of them). */
const void *mdc_safetensors_data(const mdc_safetensors_t *st, const mdc_st_tensor_t *t);
/* Copies an F32 tensor into host floats (numel of them); MDC_EFORMAT if it is not F32. */
int mdc_safetensors_read_f32(const mdc_safetensors_t *st, const mdc_st_tensor_t *t, float *dst);

/* One tensor to write. data holds numel * dtype_size bytes in host order; F32/F64/16-bit
 * and wider integer types are converted to little-endian on big-endian hosts. */
typedef struct mdc_st_entry {
    const char *name;
    int dtype;
    int ndim;
    const uint64_t *shape; /* (ndim) */
    const void *data;
} mdc_st_entry_t;

/* Writes tensors (in this order) and metadata pairs meta[2i] = key, meta[2i+1] = value to
 * path atomically. Names and keys must be unique (MDC_EINVAL otherwise). MDC_EIO with the
 * failing step on write errors; the target is untouched on failure. */
int mdc_safetensors_write(const char *path, const mdc_st_entry_t *tensors, int n_tensors,
                          const char *const *meta, int n_meta, mdc_error_t *err);

#ifdef __cplusplus
}
#endif
#endif
