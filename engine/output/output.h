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
 * step greater than last_step (a resumed run repeats those); *kept (may be
 * NULL) gets the number of rows left. */
dx_status dx_series_reopen(const char *path, int64_t last_step, size_t *kept, dx_series **out,
                           dx_error *err);
/* One row; values in the column order of docs/output-format.md. */
dx_status dx_series_row(dx_series *s, const double *values, dx_error *err);
void dx_series_close(dx_series *s);
/* breaks.csv (docs/output-format.md): a series of one row per split, the
 * step first so dx_series_reopen drops those after a checkpoint. */
dx_status dx_breaks_open(const char *path, dx_series **out, dx_error *err);
/* The split e, at relative lateral displacement rld (fraction; NaN: none). */
dx_status dx_breaks_row(dx_series *s, const dx_break_event *e, double rld, dx_error *err);
extern const char *const dx_series_columns[];
int dx_series_ncolumns(void);

/* Writes snapshots/particles_<k>.vtp and contacts_<k>.vtp (and, with bk,
 * cracks_<k>.vtp) of the whole world w under dir; removes a .pvtp of the
 * same k (an earlier run's on other ranks). */
dx_status dx_vtk_snapshot(const dx_world *w, const dx_breakage_state *bk, const char *dir, int k,
                          dx_error *err);
/* Over MPI ranks: this rank r's pieces of snapshot k, snapshots/
 * particles_<k>_<r>.vtp (its owned particles; rank 0's also every wall),
 * contacts_<k>_<r>.vtp (the contacts it computes) and, with bk (every
 * rank's, alike), cracks_<k>_<r>.vtp (its particles' cracks), from its
 * share alone: each field has the one-rank snapshot's value for the same
 * particle or contact (the means and walls' sums reduced over the ranks).
 * Collective. */
typedef struct dx_dist dx_dist;
dx_status dx_vtk_snapshot_piece(dx_dist *d, const dx_breakage_state *bk, const char *dir, int k,
                                dx_error *err);
/* Rank 0, once every rank's pieces are written: snapshots/particles_<k>.pvtp,
 * contacts_<k>.pvtp (and cracks_<k>.pvtp), each declaring the pieces'
 * arrays and naming the nranks pieces in rank order; removes a plain .vtp
 * of the same k. */
dx_status dx_vtk_snapshot_pvtp(const char *dir, int k, int nranks, bool cracks, dx_error *err);
/* Whether snapshot k of the folder dir is written as pieces (its .pvtp is
 * there): a resumed run's earlier snapshots keep the form they were
 * written in. */
bool dx_vtk_pieces_of(const char *dir, int k);
/* (Re)writes the .pvd collections for snapshots 0..n-1 with their times,
 * naming snapshot k's .pvtp where pieces[k] (pieces NULL: all .vtp). */
dx_status dx_vtk_collections(const char *dir, int n, const double *times, const bool *pieces,
                             bool cracks, dx_error *err);

/* (Re)writes dir/snapshots/index.csv for snapshots 0 .. n-1 (k, step,
 * time, phase, rld, label), whole each time: small, and always consistent. */
dx_status dx_snapshot_index_write(const char *dir, int n, const int64_t *step, const double *time,
                                  const int *phase, const double *rld, const char (*label)[32],
                                  dx_error *err);
/* mkdir -p */
dx_status dx_mkdirs(const char *path, dx_error *err);
/* Writes text to path atomically (path.tmp, fsync, rename). */
dx_status dx_write_atomic(const char *path, const char *text, size_t n, dx_error *err);

/* What a results folder holds before a run writes into it: nothing there,
 * a folder without a run's files (free to use), or another run (run.json,
 * series.csv, checkpoint-*.dxc or snapshots/ present). */
typedef enum { DX_RESULTS_ABSENT, DX_RESULTS_FREE, DX_RESULTS_HOLDS_RUN } dx_results_state;
dx_status dx_results_probe(const char *dir, dx_results_state *state, dx_error *err);
/* Removes what a run writes in dir (run.json, series.csv, gradation.csv,
 * breaks.csv, run-args.json, checkpoint-*.dxc, *.pvd, their .tmp files,
 * snapshots/ and figures/ with the files dexfem puts there), never another
 * file; a subfolder still holding something else stays. */
dx_status dx_results_clear(const char *dir, dx_error *err);

#endif
