/* Reader of the polygon-pair files of ../shared/bench/make_pairs.py
 * (format "dexfem-pairs 1"), used by `dexfem contact` (tools/), `dexfem
 * bench contact` (bench/) and tests/test_narrow.c.  It is library input
 * code, below both of its callers, so it reports through dx_status and
 * dx_error and never prints.  The polygons are returned in the world frame,
 * ready for the narrow phase: pair k is polygons 2k (A, i) and 2k + 1 (B, j). */
#ifndef DX_ENGINE_PAIRS_IO_H
#define DX_ENGINE_PAIRS_IO_H

#include <stddef.h>
#include <stdint.h>

#include "dexfem/dexfem.h"
#include "kernels/kernels.h"

typedef struct dx_pairs_file {
  size_t count;              /* pairs */
  double *x, *y;             /* world-frame vertices (m) */
  int32_t *begin, *nverts;   /* per polygon, 2 * count */
  int32_t *pi, *pj;          /* per pair: 2k, 2k + 1 */
  double *ref_area;          /* the file's reference overlap area (m^2) */
  double *ref_chord;         /* the file's reference chord (m; 0 without crossings) */
} dx_pairs_file;

/* Reads path; a malformed file gives DX_ERR_PARSE with "path:line: what". */
dx_status dx_pairs_file_read(const char *path, dx_pairs_file **out, dx_error *err);
void dx_pairs_file_destroy(dx_pairs_file *pf);
/* The polygon view the kernels take. */
dx_polys dx_pairs_file_polys(const dx_pairs_file *pf);

/* Overlap output arrays for n pairs, one allocation; free with
 * dx_overlap_buf_free. */
dx_status dx_overlap_buf_alloc(dx_overlap *ov, size_t n, dx_error *err);
void dx_overlap_buf_free(dx_overlap *ov);

#endif
