/* How a fast kernel cuts its items into OpenMP work items.  Internal.
 *
 * A fixed chunk size leaves the last thread short by up to a chunk, and a
 * small world by most of its work: 1006 particles in chunks of 256 are 4
 * chunks, but 600 would be 3, two for one thread and one for the other.
 * dx_team_chunk gives chunks of at most `max` items whose count is a
 * multiple of the team's size, so schedule(static) hands every thread the
 * same number of items (to `align`).  Each item's result depends on its
 * own inputs only, so any chunking gives the same bits. */
#ifndef DX_KERNELS_TEAM_H
#define DX_KERNELS_TEAM_H

#include <omp.h>
#include <stddef.h>

static inline size_t dx_team_chunk(size_t n, size_t max, size_t align) {
  size_t t = (size_t)omp_get_max_threads();
  if (t < 1) t = 1;
  size_t nchunk = (n + max - 1) / max;
  nchunk = (nchunk + t - 1) / t * t; /* a multiple of the team */
  if (nchunk == 0) return max;
  size_t c = (n + nchunk - 1) / nchunk;
  c = (c + align - 1) / align * align;
  return c < max ? c : max;
}

#endif
