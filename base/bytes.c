/* Byte serialization: the growable writer and the bounds-checked reader
 * (bytes.h). */
#include "base/bytes.h"

#include <stdlib.h>
#include <string.h>

/* ---- writer ---------------------------------------------------------------- */

/* Room for n more bytes: doubling from 4 KiB keeps a checkpoint of any size
 * at O(log size) reallocations. */
static bool reserve(dx_bytes_writer *w, size_t n) {
  if (w->nomem) return false;
  if (n <= w->cap - w->n) return true;
  if (n > SIZE_MAX / 2 - w->n) {
    w->nomem = true;
    return false;
  }
  size_t cap = w->cap ? w->cap : 4096;
  while (cap < w->n + n) cap *= 2;
  unsigned char *q = realloc(w->p, cap);
  if (!q) {
    w->nomem = true;
    return false;
  }
  w->p = q, w->cap = cap;
  return true;
}

void dx_bytes_put(dx_bytes_writer *w, const void *data, size_t n) {
  if (!n || !reserve(w, n)) return;
  memcpy(w->p + w->n, data, n);
  w->n += n;
}

void dx_bytes_put_zeros(dx_bytes_writer *w, size_t n) {
  if (!n || !reserve(w, n)) return;
  memset(w->p + w->n, 0, n);
  w->n += n;
}

void dx_bytes_put_u32(dx_bytes_writer *w, uint32_t v) { dx_bytes_put(w, &v, sizeof v); }
void dx_bytes_put_u64(dx_bytes_writer *w, uint64_t v) { dx_bytes_put(w, &v, sizeof v); }
void dx_bytes_put_i64(dx_bytes_writer *w, int64_t v) { dx_bytes_put(w, &v, sizeof v); }
void dx_bytes_put_f64(dx_bytes_writer *w, double v) { dx_bytes_put(w, &v, sizeof v); }

void dx_bytes_patch(dx_bytes_writer *w, size_t at, const void *data, size_t n) {
  if (w->nomem || at > w->n || n > w->n - at) return;
  if (n) memcpy(w->p + at, data, n);
}

void dx_bytes_writer_free(dx_bytes_writer *w) {
  free(w->p);
  *w = (dx_bytes_writer){0};
}

/* ---- reader ---------------------------------------------------------------- */

dx_bytes_reader dx_bytes_reader_of(const void *data, size_t n) {
  return (dx_bytes_reader){data, n, 0, false};
}

const void *dx_bytes_take(dx_bytes_reader *r, size_t n) {
  if (r->short_read || n > r->n - r->at) {
    r->short_read = true;
    return NULL;
  }
  const void *q = r->p ? r->p + r->at : NULL; /* (no arithmetic on a NULL buffer of 0 bytes) */
  r->at += n;
  return q;
}

const void *dx_bytes_take_array(dx_bytes_reader *r, uint64_t count, size_t size) {
  if (count > (r->n - r->at) / (size ? size : 1)) {
    r->short_read = true;
    return NULL;
  }
  return dx_bytes_take(r, (size_t)count * size);
}

bool dx_bytes_get(dx_bytes_reader *r, void *dst, size_t n) {
  const void *q = dx_bytes_take(r, n);
  if (!n) return !r->short_read;
  if (q) memcpy(dst, q, n);
  else memset(dst, 0, n);
  return q != NULL;
}

/* (v is always written: dx_bytes_get zero-fills past the end) */
uint32_t dx_bytes_get_u32(dx_bytes_reader *r) { uint32_t v; dx_bytes_get(r, &v, sizeof v); return v; }
uint64_t dx_bytes_get_u64(dx_bytes_reader *r) { uint64_t v; dx_bytes_get(r, &v, sizeof v); return v; }
int64_t dx_bytes_get_i64(dx_bytes_reader *r) { int64_t v; dx_bytes_get(r, &v, sizeof v); return v; }
double dx_bytes_get_f64(dx_bytes_reader *r) { double v; dx_bytes_get(r, &v, sizeof v); return v; }

size_t dx_bytes_remaining(const dx_bytes_reader *r) { return r->short_read ? 0 : r->n - r->at; }
