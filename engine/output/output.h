/* The results writers (engine/output/output_*.c): the series, the VTK
 * snapshots and their collections, and the atomic file helpers.  They read
 * the world and the breakage state and know nothing of the run driver. */
#ifndef DX_ENGINE_OUTPUT_H
#define DX_ENGINE_OUTPUT_H

#include <stdbool.h>

#include "engine/breakage/breakage.h"
#include "engine/dem/world.h"

typedef struct dx_series dx_series;
dx_status dx_series_open(const char *path, dx_series **out, dx_error *err);
/* Opens an existing series for appending after dropping its rows of a
 * step greater than last_step (a resumed run repeats those). */
dx_status dx_series_reopen(const char *path, int64_t last_step, dx_series **out, dx_error *err);
/* One row; values in the column order of docs/output-format.md. */
dx_status dx_series_row(dx_series *s, const double *values, dx_error *err);
void dx_series_close(dx_series *s);
extern const char *const dx_series_columns[];
int dx_series_ncolumns(void);

/* Writes snapshots/particles_<k>.vtp and contacts_<k>.vtp under dir. */
dx_status dx_vtk_snapshot(const dx_world *w, const dx_breakage_state *bk, const char *dir, int k,
                          dx_error *err);
/* (Re)writes the .pvd collections for snapshots 0..n-1 with their times. */
dx_status dx_vtk_collections(const char *dir, int n, const double *times, bool cracks,
                             dx_error *err);

/* mkdir -p */
dx_status dx_mkdirs(const char *path, dx_error *err);
/* Writes text to path atomically (path.tmp, fsync, rename). */
dx_status dx_write_atomic(const char *path, const char *text, size_t n, dx_error *err);

#endif
