/* Byte serialization for saved state (checkpoints, the protocol's and the
 * breakage's sections): a growable writer and a bounds-checked reader.
 * Values are copied as they lie in memory (host byte order); the checkpoint
 * header records the byte order, so the formats built on these need no
 * conversion.  Neither side allocates per item or reports per call: errors
 * are sticky flags, checked once when the whole thing is written or read. */
#ifndef DX_BASE_BYTES_H
#define DX_BASE_BYTES_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* ---- writer ----------------------------------------------------------------
 * Zero-initialize ({0}); p grows as bytes are put and belongs to the writer
 * until dx_bytes_writer_free.  After an allocation failure nomem stays set
 * and later puts are ignored, so a long serialization checks it once at the
 * end. */
typedef struct dx_bytes_writer {
  unsigned char *p; /* the bytes written so far (NULL before the first) */
  size_t n, cap;    /* bytes written, bytes allocated */
  bool nomem;       /* an allocation failed: the contents are incomplete */
} dx_bytes_writer;

/* Appends n bytes of data (data may be NULL when n is 0). */
void dx_bytes_put(dx_bytes_writer *w, const void *data, size_t n);
/* Appends n zero bytes (an absent array written as zeros, padding). */
void dx_bytes_put_zeros(dx_bytes_writer *w, size_t n);
/* Appends count items of array a, each sizeof *a bytes. */
#define DX_BYTES_PUT_ARRAY(w, a, count) dx_bytes_put((w), (a), (size_t)(count) * sizeof *(a))
void dx_bytes_put_u32(dx_bytes_writer *w, uint32_t v);
void dx_bytes_put_u64(dx_bytes_writer *w, uint64_t v);
void dx_bytes_put_i64(dx_bytes_writer *w, int64_t v);
void dx_bytes_put_f64(dx_bytes_writer *w, double v);
/* Overwrites n bytes at offset at, already written (a length field whose
 * value is known only once what it counts is written); ignored after a
 * failure. */
void dx_bytes_patch(dx_bytes_writer *w, size_t at, const void *data, size_t n);
/* Frees the bytes and leaves an empty writer. */
void dx_bytes_writer_free(dx_bytes_writer *w);

/* ---- reader ----------------------------------------------------------------
 * Reads a buffer it does not own, front to back.  A read past the end
 * returns NULL (or zeros) and sets short_read, after which every read
 * fails: a parser reads all its fields, then checks the flag once. */
typedef struct dx_bytes_reader {
  const unsigned char *p; /* the buffer */
  size_t n, at;           /* its length, bytes consumed */
  bool short_read;        /* a read ran past the end */
} dx_bytes_reader;

/* A reader over n bytes at data. */
dx_bytes_reader dx_bytes_reader_of(const void *data, size_t n);
/* The next n bytes, in place (not aligned for any type: copy out with
 * memcpy), or NULL past the end. */
const void *dx_bytes_take(dx_bytes_reader *r, size_t n);
/* The next count items of size bytes each, in place, or NULL when they do
 * not fit (count is checked before it is multiplied, so a damaged count
 * cannot overflow). */
const void *dx_bytes_take_array(dx_bytes_reader *r, uint64_t count, size_t size);
/* Copies the next n bytes to dst; past the end dst gets zeros and the
 * result is false. */
bool dx_bytes_get(dx_bytes_reader *r, void *dst, size_t n);
/* The next value (0 past the end). */
uint32_t dx_bytes_get_u32(dx_bytes_reader *r);
uint64_t dx_bytes_get_u64(dx_bytes_reader *r);
int64_t dx_bytes_get_i64(dx_bytes_reader *r);
double dx_bytes_get_f64(dx_bytes_reader *r);
/* Bytes not yet read (0 after a short read). */
size_t dx_bytes_remaining(const dx_bytes_reader *r);

#endif
