/* Aligned, geometrically grown arrays: the SoA buffers of the world and the
 * contacts grow through these (64-byte aligned for the SIMD kernels). */
#ifndef DX_BASE_GROW_H
#define DX_BASE_GROW_H

#include <stdlib.h>
#include <string.h>

/* Grows *ptr (elements of size sz, `old` in use) to cap elements, 64-byte
 * aligned; the contents below `old` are kept. */
static inline int dx_grow_aligned(void **ptr, size_t sz, size_t old, size_t cap) {
  size_t bytes = (cap * sz + 63) & ~(size_t)63;
  void *q = aligned_alloc(64, bytes ? bytes : 64);
  if (!q) return 0;
  if (*ptr && old) memcpy(q, *ptr, old * sz);
  free(*ptr);
  *ptr = q;
  return 1;
}


/* The first allocation is the need plus an eighth (the contact list grows a
 * little as an assembly compacts); later ones grow by half, so appending
 * stays amortized O(1) without doubling the memory of a large world. */
static inline size_t dx_next_cap(size_t have, size_t need) {
  if (!have) return need + need / 8 + 16;
  size_t c = have;
  while (c < need) c += c / 2 + 64;
  return c;
}

#endif
