/* The run driver: builds the world, loops the protocol (or a free run),
 * writes series rows, snapshots, the confined checkpoint and, last,
 * run.json.  A folder without run.json is an incomplete run: an old
 * run.json is removed first, and a failing run never writes one. */
#include "engine/sim/run.h"

#include <errno.h>
#include <stdbool.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "engine/analysis/analysis.h"
#include "engine/breakage/breakage.h"
#include "engine/sim/checkpoint.h"
#include "base/error.h"
#include "base/fault.h"
#include "engine/protocol/protocol.h"
#include "engine/sim/sim.h"
#include "engine/output/run_row.h"

typedef struct driver {
  const dx_scene *scene;
  const dx_run_options *opt;
  dx_sim *sim;
  dx_world *w;              /* sim->w */
  dx_series *series;
  dx_series *breaks;        /* breaks.csv (breakage runs only) */
  char dir[1024];
  double *row;
  int nsnap;
  double snap_time[4096];
  char snap_label[4096][32];
  double snap_rld[4096];
  int64_t snap_step[4096];
  int snap_phase[4096];
  /* snapshot k was written as per-rank pieces (its .pvtp); a resumed run's
   * earlier ones as the folder has them */
  bool snap_pieces[4096];
  size_t rows;
  double t_start, t_last_progress;
  /* per protocol phase: steps and wall seconds (run.json) */
  int64_t phase_steps[6];
  double phase_seconds[6];
  int64_t step_last_progress;
  /* progress fraction and time of the first progress report of this run: a
   * run resumed or started from a checkpoint begins part way, so the ETA is
   * the rate since then, not since fraction 0 (s, 0..1; fraction < 0: none yet) */
  double eta_f0, eta_t0;
  /* --resume found no checkpoint: the run started from the beginning */
  bool fresh_restart;
  bool resumed; /* continued from checkpoint-last.dxc */
  /* the progress line: the phase it shows, the largest phase fraction and
   * whole-run fraction reported so far (0..1; the protocol's estimates
   * fluctuate, the line must not run backwards) */
  int prog_phase;
  double prog_max, frac_max;
  /* the preparation (the void-ratio search's attempt, 1 on) and the label
   * of the phase shown, "compaction#2" from the second preparation on */
  int prep;
  char prog_label[32];
  /* run-args.json as read or made at the start (command, resumed_by, scene,
   * set); owned */
  cJSON *args;
  /* the step this invocation started at (after a checkpoint was read) */
  int64_t step0;
  /* the checkpoint this run starts from (opt->from, or on a fresh restart
   * of a resumed folder the one its run-args.json records; NULL: none) */
  const char *from;
  char from_rec[1024];
  /* Over MPI ranks (dx_sim_run_ranks): the communicator, whether this rank
   * writes the results folder (rank 0; always for one world) and the whole
   * state to write from (sim itself for one world, the gathered view on
   * rank 0, NULL on the others: whole()) */
  const dx_comm *comm;
  bool writer;
  dx_sim *out;
} driver;

/* One rank's failure stops every rank with its message (one world: st). */
static dx_status agree(driver *d, dx_status st, dx_error *err) {
  return d->comm ? dx_dist_agree(d->comm, st, err) : st;
}

/* d->out, the whole state now (collective over ranks). */
static dx_status whole(driver *d, dx_error *err) {
  d->out = d->sim;
  return d->sim->dist ? dx_sim_whole(d->sim, &d->out, err) : DX_OK;
}

static const char *phase_name(int ph) {
  static const char *n[] = {"generation", "compaction", "relaxation", "confinement", "shearing", "run"};
  return ph >= 0 && ph <= 5 ? n[ph] : "?";
}

/* The splits of the step just made, to breaks.csv (rld: the step's, NaN
 * in a free run). */
static dx_status drain_breaks(driver *d, double rld, dx_error *err) {
  size_t n = 0;
  const dx_break_event *e = dx_breakage_events(d->sim->bk, &n);
  for (size_t k = 0; k < n && d->breaks; k++) DX_CHECK(dx_breaks_row(d->breaks, &e[k], rld, err));
  dx_breakage_events_clear(d->sim->bk);
  return DX_OK;
}

/* The row of the step just made (sim_row.c), written to series.csv and
 * handed to the row callback. */
static dx_status write_row(driver *d, dx_error *err) {
  dx_fault_point("row");
  dx_status st = whole(d, err);
  d->rows++;
  if (st == DX_OK && d->out) {
    st = dx_sim_row_compute(d->out, d->row, err);
    if (st == DX_OK) st = dx_series_row(d->series, d->row, err);
    if (st == DX_OK) dx_sim_row_notify(d->sim, d->row);
  }
  return agree(d, st, err);
}

static dx_status snapshot_write(driver *d, dx_error *err);

static dx_status snapshot(driver *d, const char *label, double rld, int phase, dx_error *err) {
  if (d->nsnap >= 4096) return DX_OK; /* enough for any reading; more would be noise */
  const bool vtk = d->scene->output.vtk;
  dx_status st = DX_OK;
  if (d->sim->dist) {
    /* over ranks each rank writes its share, then rank 0 the .pvtp naming
     * the pieces: nothing is gathered (the snapshot reads nothing else of
     * the whole state: its time and step are every rank's) */
    /* the XFEM bodies of each rank's particles current there (its crack
     * piece; docs/scale-out.md, "Breakage") */
    if (vtk && d->sim->bk) st = dx_sim_sync_bodies(d->sim, err);
    if (vtk && st == DX_OK) st = dx_vtk_snapshot_piece(d->sim->dist, d->sim->bk, d->dir, d->nsnap, err);
    DX_CHECK(agree(d, st, err));
    if (vtk && d->writer)
      st = dx_vtk_snapshot_pvtp(d->dir, d->nsnap, dx_comm_size(dx_dist_comm(d->sim->dist)),
                                d->sim->bk != NULL, err);
  } else {
    st = whole(d, err);
    if (st == DX_OK && d->out && vtk) st = dx_vtk_snapshot(d->out->w, d->sim->bk, d->dir, d->nsnap, err);
  }
  DX_CHECK(agree(d, st, err));
  int k = d->nsnap++;
  d->snap_pieces[k] = d->sim->dist != NULL;
  /* simulation time (s) in every phase, so the collections' timesteps
   * increase; the RLD is in index.csv */
  d->snap_time[k] = d->w->t;
  snprintf(d->snap_label[k], sizeof d->snap_label[k], "%s", label);
  d->snap_rld[k] = rld;
  d->snap_step[k] = d->w->step;
  d->snap_phase[k] = phase;
  return agree(d, d->writer ? snapshot_write(d, err) : DX_OK, err);
}

/* The collections and the index of the snapshots so far (the writer). */
static dx_status snapshot_write(driver *d, dx_error *err) {
  if (d->scene->output.vtk)
    DX_CHECK(dx_vtk_collections(d->dir, d->nsnap, d->snap_time, d->snap_pieces, d->sim->bk != NULL, err));
  return dx_snapshot_index_write(d->dir, d->nsnap, d->snap_step, d->snap_time, d->snap_phase,
                                 d->snap_rld, d->snap_label, err);
}

static void progress(driver *d, const char *phase, double rld, double fraction, double phase_fraction,
                     int force) {
  if (!d->opt->progress) return;
  double now = dx_now();
  double iv = d->opt->progress_interval >= 0 ? d->opt->progress_interval : 1.0;
  if (!force && now - d->t_last_progress < iv) return;
  dx_progress pr = {phase, rld, fraction, 0, -1, d->w->step, phase_fraction};
  double dt = now - d->t_last_progress;
  if (dt > 0) pr.steps_per_s = (double)(d->w->step - d->step_last_progress) / dt;
  if (d->eta_f0 < 0) d->eta_f0 = fraction, d->eta_t0 = now;
  double el = now - d->eta_t0, done = fraction - d->eta_f0;
  if (done > 1e-3) pr.eta_s = el * (1 - fraction) / done;
  d->t_last_progress = now;
  d->step_last_progress = d->w->step;
  d->opt->progress(d->opt->progress_user, &pr);
}

/* Resuming: the snapshots taken up to the checkpoint, from index.csv. */
static dx_status resume_snapshots(driver *d, dx_error *err) {
  char path[1200], line[512];
  snprintf(path, sizeof path, "%s/snapshots/index.csv", d->dir);
  FILE *f = fopen(path, "r");
  if (!f) return DX_OK; /* none taken yet */
  int first = 1;
  while (fgets(line, sizeof line, f) && d->nsnap < 4096) {
    if (first) {
      first = 0;
      continue;
    }
    int k, phase;
    long long step;
    double time, rld;
    char label[32];
    if (sscanf(line, "%d,%lld,%lf,%d,%lf,%31s", &k, &step, &time, &phase, &rld, label) != 6 || k != d->nsnap) {
      fclose(f);
      return dx_error_set(err, DX_ERR_PARSE, "cannot resume: %s: malformed line '%.60s'", path, line);
    }
    if (step > d->w->step) break;
    d->snap_time[k] = time, d->snap_step[k] = step, d->snap_phase[k] = phase, d->snap_rld[k] = rld;
    snprintf(d->snap_label[k], sizeof d->snap_label[k], "%s", label);
    d->snap_pieces[k] = dx_vtk_pieces_of(d->dir, k);
    d->nsnap++;
  }
  fclose(f);
  /* rows already written count towards the periodic checkpoints */
  return DX_OK;
}

static dx_status gradation_write(driver *d, dx_error *err);

static dx_status gradation_csv(driver *d, dx_error *err) {
  dx_status st = whole(d, err);
  if (st == DX_OK && d->out) st = gradation_write(d, err);
  return agree(d, st, err);
}

static dx_status gradation_write(driver *d, dx_error *err) {
  const dx_particles *p = &d->out->w->p;
  size_t n = 0;
  double *size = malloc((p->count + 1) * sizeof(double)), *mass = malloc((p->count + 1) * sizeof(double));
  double sieve[40], passing[40];
  if (!size || !mass) {
    free(size), free(mass);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
  }
  double dmin = INFINITY, dmax = 0;
  for (size_t k = 0; k < p->count; k++) {
    if (p->flags[k] & DX_PF_KINEMATIC) continue;
    size[n] = sqrt(4 * p->area[k] / M_PI);
    mass[n] = p->mass[k];
    dmin = fmin(dmin, size[n]), dmax = fmax(dmax, size[n]);
    n++;
  }
  dx_status st = DX_OK;
  if (n > 0) {
    /* 40 sieves, log-spaced from half the smallest to the largest size */
    double a = log(0.5 * dmin), b = log(dmax);
    for (int q = 0; q < 40; q++) sieve[q] = exp(a + (b - a) * q / 39.0);
    st = dx_gradation(n, size, mass, 40, sieve, passing, err);
    if (st == DX_OK) {
      char buf[4096];
      size_t len = (size_t)snprintf(buf, sizeof buf, "size,passing\n");
      for (int q = 0; q < 40; q++) len += (size_t)snprintf(buf + len, sizeof buf - len, "%.10g,%.10g\n", sieve[q], passing[q]);
      char path[1200];
      snprintf(path, sizeof path, "%s/gradation.csv", d->dir);
      st = dx_write_atomic(path, buf, len, err);
    }
  }
  free(size), free(mass);
  return st;
}

/* A shear test read from a checkpoint past its end (the protocol in its
 * free phase: the checkpoint-last.dxc of a finished run) has nothing left
 * to run: stepping it would move the finished state one step past
 * shear_box.rld_end, and a resume would overwrite the run's results with
 * that.  Refused before the results folder is touched. */
static dx_status check_unfinished(const driver *d, bool resume, const char *ckpt, dx_error *err) {
  const dx_sim *sim = d->sim;
  if (!sim->protocol || dx_protocol_phase(sim->protocol) != DX_PHASE_FREE) return DX_OK;
  const double end = 100 * sim->scene->shear.rld_end;
  if (resume)
    return dx_error_set(err, DX_ERR_ARGUMENT,
                        "cannot resume %s: its run is finished (%s is at the end of shearing, "
                        "shear_box.rld_end %g %%); nothing is left to run",
                        d->dir, ckpt, end);
  return dx_error_set(err, DX_ERR_ARGUMENT,
                      "checkpoint %s is the end of a finished test (sheared to shear_box.rld_end "
                      "%g %%): nothing is left to run from it; its run's checkpoint-confined.dxc "
                      "shears the same sample again",
                      ckpt, end);
}

/* run-args.json: what started the run and every command that resumed it
 * (docs/output-format.md).  A fresh start makes it; a resume reads it (an
 * older folder may have none) and appends this command. */
static dx_status args_prepare(driver *d, bool resume, dx_error *err) {
  char path[1200];
  snprintf(path, sizeof path, "%s/run-args.json", d->dir);
  if (resume) {
    FILE *f = fopen(path, "rb");
    if (f) {
      char buf[65536];
      size_t n = fread(buf, 1, sizeof buf - 1, f);
      fclose(f);
      buf[n] = 0;
      d->args = cJSON_Parse(buf);
      if (!d->args || !cJSON_IsObject(d->args))
        return dx_error_set(err, DX_ERR_PARSE, "cannot resume: %s is not a JSON object", path);
    }
  }
  if (!d->args) {
    /* a fresh start, or a folder from before run-args.json */
    d->args = cJSON_CreateObject();
    if (!d->args) return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
    const dx_run_options *o = d->opt;
    if (o->command_line && !resume) cJSON_AddStringToObject(d->args, "command", o->command_line);
    else cJSON_AddNullToObject(d->args, "command");
    if (o->scene_path && !resume) cJSON_AddStringToObject(d->args, "scene", o->scene_path);
    else cJSON_AddNullToObject(d->args, "scene");
    cJSON *sets = cJSON_AddArrayToObject(d->args, "set");
    for (int k = 0; !resume && o->sets && k < o->nsets; k++)
      cJSON_AddItemToArray(sets, cJSON_CreateString(o->sets[k]));
    /* the checkpoint the run started from: a resume that finds no checkpoint
     * of its own starts over from it */
    if (d->from && !resume) cJSON_AddStringToObject(d->args, "from", d->from);
    else cJSON_AddNullToObject(d->args, "from");
    cJSON_AddArrayToObject(d->args, "resumed_by");
  }
  if (resume) {
    cJSON *rb = cJSON_GetObjectItem(d->args, "resumed_by");
    if (!cJSON_IsArray(rb)) {
      cJSON_DeleteItemFromObject(d->args, "resumed_by");
      rb = cJSON_AddArrayToObject(d->args, "resumed_by");
    }
    cJSON_AddItemToArray(rb, d->opt->command_line ? cJSON_CreateString(d->opt->command_line) : cJSON_CreateNull());
  }
  return DX_OK;
}

static dx_status args_write(driver *d, dx_error *err) {
  char path[1200];
  snprintf(path, sizeof path, "%s/run-args.json", d->dir);
  char *txt = cJSON_Print(d->args);
  if (!txt) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (run-args.json)");
  dx_status st = dx_write_atomic(path, txt, strlen(txt), err);
  free(txt);
  return st;
}

/* ---- the run's one set of numbers (run.json "summary", docs/output-format.md) */

/* The columns the summary reads, from series.csv as written (a resumed run's
 * rows before the resume included): n rows of each. */
enum { SC_PHASE, SC_RLD, SC_TAU, SC_SIGV, SC_E, SC_PHI, SC_DY, SC_CR, SC_BR, SC_NF, SC_N };
static const char *const sum_cols[SC_N] = {"phase", "rld", "sb_shear", "sb_vertical", "void_ratio",
                                           "phi_macro", "top_wall_dy", "cracked_pct",
                                           "broken_pct", "n_fragments"};
typedef struct sum_table {
  size_t n, cap;
  double *v[SC_N];
} sum_table;

static void sum_table_free(sum_table *t) {
  for (int c = 0; c < SC_N; c++) free(t->v[c]);
}

#define SUM_LINE 16384 /* bytes: a series row is under 1 kB */
static dx_status sum_table_read(const char *path, sum_table *t, dx_error *err) {
  FILE *f = fopen(path, "r");
  if (!f) return dx_error_set(err, DX_ERR_IO, "cannot read %s: %s", path, strerror(errno));
  /* on the heap, not static: two runs may end at once in one process */
  char *line = malloc(SUM_LINE), *save = NULL;
  if (!line) {
    fclose(f);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (summary)");
  }
  int at[SC_N];
  for (int c = 0; c < SC_N; c++) at[c] = -1;
  dx_status st = DX_OK;
  if (fgets(line, SUM_LINE, f)) {
    int k = 0;
    for (char *tok = strtok_r(line, ",\n", &save); tok; tok = strtok_r(NULL, ",\n", &save), k++)
      for (int c = 0; c < SC_N; c++)
        if (!strcmp(tok, sum_cols[c])) at[c] = k;
  }
  while (st == DX_OK && fgets(line, SUM_LINE, f)) {
    if (t->n == t->cap) {
      t->cap = t->cap ? 2 * t->cap : 256;
      for (int c = 0; c < SC_N; c++) {
        double *q = realloc(t->v[c], t->cap * sizeof(double));
        if (!q) {
          st = dx_error_set(err, DX_ERR_NOMEM, "out of memory (summary)");
          break;
        }
        t->v[c] = q;
      }
      if (st != DX_OK) break;
    }
    for (int c = 0; c < SC_N; c++) t->v[c][t->n] = NAN;
    int k = 0;
    char *p = line;
    for (;;) {
      char *end = NULL;
      double x = strtod(p, &end);
      for (int c = 0; c < SC_N; c++)
        if (at[c] == k) t->v[c][t->n] = end != p ? x : NAN;
      p = strchr(p, ',');
      if (!p) break;
      p++, k++;
    }
    t->n++;
  }
  fclose(f);
  free(line);
  return st;
}

/* The peak of a quantity x(rld) smoothed by a centred moving average over
 * a window of width RLD 0.5 % (the rows are RLD 0.1 % apart: noise of one
 * row is not a peak), and the RLD where it is; the residual is the mean
 * over the last RLD 2 % of the test. */
#define PEAK_WINDOW 0.005
#define RESIDUAL_SPAN 0.02
static void peak_residual(const double *rld, const double *x, size_t n, double rld_end, double *peak,
                          double *peak_rld, double *residual) {
  *peak = *peak_rld = *residual = NAN;
  double rs = 0;
  size_t rn = 0;
  for (size_t i = 0; i < n; i++) {
    if (!isfinite(x[i])) continue;
    double s = 0;
    size_t m = 0;
    for (size_t j = 0; j < n; j++)
      if (fabs(rld[j] - rld[i]) <= 0.5 * PEAK_WINDOW + 1e-12 && isfinite(x[j])) s += x[j], m++;
    double avg = s / (double)m;
    if (!(avg <= *peak)) *peak = avg, *peak_rld = rld[i];
    if (rld[i] >= rld_end - RESIDUAL_SPAN - 1e-12) rs += x[i], rn++;
  }
  if (rn) *residual = rs / (double)rn;
}

static cJSON *num_or_null(double x) { return isfinite(x) ? cJSON_CreateNumber(x) : cJSON_CreateNull(); }

static void add_peak(cJSON *o, const char *name, const double *rld, const double *x, size_t n,
                     double rld_end) {
  double pk, pr, res;
  peak_residual(rld, x, n, rld_end, &pk, &pr, &res);
  cJSON *b = cJSON_AddObjectToObject(o, name);
  cJSON_AddItemToObject(b, "peak", num_or_null(pk));
  cJSON_AddItemToObject(b, "peak_rld", num_or_null(pr));
  cJSON_AddItemToObject(b, "residual", num_or_null(res));
}

/* The summary of a shear run from its series (the shearing rows, the rld-0
 * row included), the protocol's e at the start of shearing and the
 * breakage counters; NULL for a free run or when series.csv cannot be read. */
static cJSON *summary_json(driver *d, const dx_breakage_counters *bc) {
  if (!d->sim->protocol) return NULL;
  char path[1200];
  snprintf(path, sizeof path, "%s/series.csv", d->dir);
  sum_table t = {0};
  if (sum_table_read(path, &t, NULL) != DX_OK) {
    sum_table_free(&t);
    return NULL;
  }
  /* the shearing rows; the last confinement row is the rld-0 state */
  size_t n = 0, first = t.n;
  for (size_t i = 0; i < t.n; i++)
    if (t.v[SC_PHASE][i] == DX_PHASE_SHEARING) {
      if (first == t.n) first = i;
    }
  if (first > 0 && first < t.n && t.v[SC_PHASE][first - 1] == DX_PHASE_CONFINEMENT) first--;
  for (size_t i = first; i < t.n; i++) {
    /* the rows used, packed to the front (same index in every column) */
    for (int c = 0; c < SC_N; c++) t.v[c][n] = t.v[c][i];
    n++;
  }
  double *phi_b = malloc((n + 1) * sizeof(double)), *ratio = malloc((n + 1) * sizeof(double));
  cJSON *o = cJSON_CreateObject();
  if (!phi_b || !ratio || !o) {
    free(phi_b), free(ratio), cJSON_Delete(o), sum_table_free(&t);
    return NULL;
  }
  double emin = INFINITY, dymax = -INFINITY;
  for (size_t i = 0; i < n; i++) {
    ratio[i] = t.v[SC_TAU][i] / t.v[SC_SIGV][i];
    phi_b[i] = atan(ratio[i]) * 180 / M_PI;
    if (isfinite(t.v[SC_E][i])) emin = fmin(emin, t.v[SC_E][i]);
    if (isfinite(t.v[SC_DY][i])) dymax = fmax(dymax, t.v[SC_DY][i]);
  }
  dx_proto_stats ps;
  dx_protocol_stats(d->sim->protocol, d->out->w, &ps);
  double rld_end = n ? t.v[SC_RLD][n - 1] : NAN;
  cJSON_AddNumberToObject(o, "shearing_rows", (double)n);
  cJSON_AddItemToObject(o, "void_ratio_start_of_shearing", num_or_null(ps.void_ratio_start));
  cJSON_AddItemToObject(o, "void_ratio_min", num_or_null(emin));
  cJSON_AddItemToObject(o, "void_ratio_end", num_or_null(n ? t.v[SC_E][n - 1] : NAN));
  cJSON_AddItemToObject(o, "dilation_max_m", num_or_null(dymax));
  cJSON_AddItemToObject(o, "top_wall_dy_end_m", num_or_null(n ? t.v[SC_DY][n - 1] : NAN));
  cJSON_AddItemToObject(o, "rld_end", num_or_null(rld_end));
  add_peak(o, "phi_eq28_deg", t.v[SC_RLD], t.v[SC_PHI], n, rld_end);
  add_peak(o, "phi_boundary_deg", t.v[SC_RLD], phi_b, n, rld_end);
  add_peak(o, "tau_over_sigma_n", t.v[SC_RLD], ratio, n, rld_end);
  cJSON_AddItemToObject(o, "cracked_pct", num_or_null(n ? t.v[SC_CR][n - 1] : NAN));
  cJSON_AddItemToObject(o, "broken_pct", num_or_null(n ? t.v[SC_BR][n - 1] : NAN));
  cJSON_AddItemToObject(o, "breaks", bc ? cJSON_CreateNumber((double)bc->breaks) : cJSON_CreateNull());
  cJSON_AddItemToObject(o, "fragments_alive", num_or_null(n ? t.v[SC_NF][n - 1] : NAN));
  cJSON_AddItemToObject(o, "fragments_created",
                        bc ? cJSON_CreateNumber((double)bc->fragments) : cJSON_CreateNull());
  free(phi_b), free(ratio);
  sum_table_free(&t);
  return o;
}

static dx_status run_json_write(driver *d, dx_run_summary *sum, cJSON *ranks, dx_error *err) {
  cJSON *root = cJSON_CreateObject();
  cJSON_AddStringToObject(root, "dexfem_version", dx_version());
  /* the command that started the run and those that resumed it */
  const cJSON *c0 = cJSON_GetObjectItem(d->args, "command");
  if (cJSON_IsString(c0)) cJSON_AddStringToObject(root, "command", c0->valuestring);
  else if (d->opt->command_line && !d->resumed) cJSON_AddStringToObject(root, "command", d->opt->command_line);
  else cJSON_AddNullToObject(root, "command");
  const cJSON *rb = cJSON_GetObjectItem(d->args, "resumed_by");
  cJSON_AddItemToObject(root, "resumed_by", rb ? cJSON_Duplicate(rb, 1) : cJSON_CreateArray());
  cJSON_AddStringToObject(root, "simd", dx_simd_name(dx_simd_active()));
  cJSON_AddNumberToObject(root, "seed", (double)d->scene->seed);
  char *scene_txt = NULL;
  if (dx_scene_to_json(d->scene, &scene_txt, NULL) == DX_OK && scene_txt) {
    cJSON *sj = cJSON_Parse(scene_txt);
    if (sj) cJSON_AddItemToObject(root, "scene", sj);
    free(scene_txt);
  }
  cJSON *ctr = cJSON_AddObjectToObject(root, "counters");
  cJSON_AddNumberToObject(ctr, "steps", (double)d->w->step);
  char hash[24];
  snprintf(hash, sizeof hash, "%016llx", (unsigned long long)dx_world_hash(d->out->w));
  cJSON_AddStringToObject(ctr, "state_hash", hash);
  cJSON_AddNumberToObject(ctr, "simulated_time_s", d->w->t);
  cJSON_AddNumberToObject(ctr, "dt_s", d->w->dt);
  cJSON_AddNumberToObject(ctr, "particles", (double)d->out->w->p.count);
  cJSON_AddNumberToObject(ctr, "contacts", (double)dx_world_contact_count(d->out->w));
  cJSON_AddNumberToObject(ctr, "broad_phase_rebuilds", (double)d->out->w->broad_builds);
  cJSON_AddNumberToObject(ctr, "series_rows", (double)d->rows);
  const dx_breakage_counters *bc = dx_breakage_counters_get(d->sim->bk);
  if (bc) {
    cJSON *b = cJSON_AddObjectToObject(root, "breakage");
    cJSON_AddNumberToObject(b, "original_particles", (double)bc->n_original);
    cJSON_AddNumberToObject(b, "checks", (double)bc->checks);
    cJSON_AddNumberToObject(b, "screened", (double)bc->screened);
    cJSON_AddNumberToObject(b, "skipped", (double)bc->skipped);
    cJSON_AddNumberToObject(b, "failed_checks", (double)bc->failed);
    cJSON_AddNumberToObject(b, "solves", (double)bc->solves);
    cJSON_AddNumberToObject(b, "factorizations", (double)bc->factorizations);
    cJSON_AddNumberToObject(b, "factorizations_reused", (double)(bc->solves - bc->factorizations));
    cJSON_AddNumberToObject(b, "initiations", (double)bc->initiations);
    cJSON_AddNumberToObject(b, "arrested_flaws", (double)bc->arrested);
    cJSON_AddNumberToObject(b, "growths", (double)bc->growths);
    cJSON_AddNumberToObject(b, "breaks", (double)bc->breaks);
    /* made by all splits so far (a fragment split again counts its pieces
     * too); series.csv's n_fragments is those alive now */
    cJSON_AddNumberToObject(b, "fragments_created", (double)bc->fragments);
    cJSON_AddNumberToObject(b, "refused_splits", (double)bc->refused);
    /* by reason; each refused particle counts as broken in Br % */
    cJSON *rr = cJSON_AddObjectToObject(b, "refused_by_reason");
    cJSON_AddNumberToObject(rr, "depth", (double)bc->refused_depth);
    cJSON_AddNumberToObject(rr, "sliver", (double)bc->refused_sliver);
    cJSON_AddNumberToObject(rr, "too_many_vertices", (double)bc->refused_verts);
    cJSON_AddNumberToObject(rr, "degenerate_chord", (double)bc->refused_degenerate);
    cJSON_AddNumberToObject(rr, "below_half_min_size", (double)bc->refused_min_size);
    dx_split_stats ss;
    if (dx_breakage_split_stats(d->sim->bk, &ss, NULL) == DX_OK) {
      /* docs/breakage.md, "The split": the contact energy a split adds, as a
       * fraction of the parent's, and the chord's distance from the crack */
      cJSON *se = cJSON_AddObjectToObject(b, "split_energy");
      cJSON_AddNumberToObject(se, "splits", (double)ss.n_energy);
      cJSON_AddNumberToObject(se, "change_mean", ss.energy_mean);
      cJSON_AddNumberToObject(se, "change_p99", ss.energy_p99);
      cJSON_AddNumberToObject(se, "change_max", ss.energy_max);
      cJSON_AddNumberToObject(se, "change_without_hold_mean", ss.energy_raw_mean);
      cJSON_AddNumberToObject(se, "change_without_hold_p99", ss.energy_raw_p99);
      cJSON_AddNumberToObject(se, "change_without_hold_max", ss.energy_raw_max);
      cJSON *sa = cJSON_AddObjectToObject(b, "split_chord_area");
      cJSON_AddNumberToObject(sa, "splits", (double)ss.n_area);
      cJSON_AddNumberToObject(sa, "fraction_mean", ss.area_mean);
      cJSON_AddNumberToObject(sa, "fraction_p95", ss.area_p95);
      cJSON_AddNumberToObject(sa, "fraction_max", ss.area_max);
      cJSON_AddNumberToObject(sa, "share_above_1pct", ss.area_share_above_1pct);
      cJSON_AddNumberToObject(sa, "entry_exit_fraction_mean", ss.straight_mean);
      cJSON_AddNumberToObject(sa, "entry_exit_fraction_p95", ss.straight_p95);
      cJSON_AddNumberToObject(sa, "entry_exit_fraction_max", ss.straight_max);
      cJSON_AddNumberToObject(sa, "entry_exit_share_above_1pct", ss.straight_share_above_1pct);
    }
    cJSON_AddNumberToObject(b, "max_conservation_error", bc->max_conservation_error);
    {
      /* breakage.mass_floor_size: the fragments density-scaled now */
      int64_t nsc;
      double added;
      dx_breakage_mass_scaling(d->out->w, &nsc, &added);
      cJSON_AddNumberToObject(b, "mass_scaled_fragments", (double)nsc);
      cJSON_AddNumberToObject(b, "mass_added_fraction", added);
    }
    double fs = 0;
    for (int k = 0; k < d->w->prof.n; k++)
      if (!strcmp(d->w->prof.name[k], "fracture")) fs = d->w->prof.seconds[k];
    cJSON_AddNumberToObject(b, "fracture_seconds", fs);
    /* solved checks per second of the stage (skipped and screened ones are
     * not in it), and the solves (a check with growth solves several times) */
    cJSON_AddNumberToObject(b, "checks_per_second", fs > 0 ? (double)bc->checks / fs : 0);
    cJSON_AddNumberToObject(b, "solves_per_second", fs > 0 ? (double)bc->solves / fs : 0);
    cJSON_AddNumberToObject(b, "decisions_per_second",
                            fs > 0 ? (double)(bc->checks + bc->skipped + bc->screened) / fs : 0);
  }
  cJSON_AddNumberToObject(ctr, "snapshots", d->nsnap);
  double wall = dx_now() - d->t_start;
  cJSON_AddNumberToObject(ctr, "wall_s", wall);
  /* of this invocation: a run from a checkpoint or resumed began at step0 */
  cJSON_AddNumberToObject(ctr, "steps_this_invocation", (double)(d->w->step - d->step0));
  cJSON_AddNumberToObject(ctr, "steps_per_s", wall > 0 ? (double)(d->w->step - d->step0) / wall : 0);
  if (d->sim->protocol) {
    cJSON *ph = cJSON_AddArrayToObject(root, "phases");
    for (int k = 0; k < 6; k++) {
      if (!d->phase_steps[k]) continue;
      cJSON *o = cJSON_CreateObject();
      cJSON_AddStringToObject(o, "name", phase_name(k));
      cJSON_AddNumberToObject(o, "steps", (double)d->phase_steps[k]);
      cJSON_AddNumberToObject(o, "seconds", d->phase_seconds[k]);
      cJSON_AddNumberToObject(o, "steps_per_s", d->phase_seconds[k] > 0 ? d->phase_steps[k] / d->phase_seconds[k] : 0);
      cJSON_AddItemToArray(ph, o);
    }
    dx_proto_stats ps;
    dx_protocol_stats(d->sim->protocol, d->out->w, &ps);
    cJSON *pr = cJSON_AddObjectToObject(root, "preparation");
    cJSON_AddNumberToObject(pr, "void_ratio_start_of_shearing", ps.void_ratio_start);
    cJSON_AddNumberToObject(pr, "compaction_friction", ps.compaction_friction);
    cJSON_AddNumberToObject(pr, "preparations", ps.attempts);
    cJSON_AddNumberToObject(pr, "solid_area_m2", ps.solid_area);
    cJSON_AddNumberToObject(pr, "mean_size_m", ps.mean_size);
    cJSON_AddNumberToObject(pr, "box_length_m", ps.box_length);
    /* the hydrostatic compaction of the accepted preparation: how equal the
     * three wall stresses were (docs/direct-shear.md); null = not reached */
    cJSON *hy = cJSON_AddObjectToObject(pr, "compaction");
    cJSON_AddNumberToObject(hy, "hydrostatic_hold_box_length_m", ps.hydro_length);
    cJSON *hm = cJSON_AddArrayToObject(hy, "hold_mean_sigma_left_right_top_pa");
    for (int k = 0; k < 3; k++) cJSON_AddItemToArray(hm, cJSON_CreateNumber(ps.hydro_mean[k]));
    cJSON_AddNumberToObject(hy, "creep_sigma_h_max_pa", ps.creep_sigma_h_max);
    cJSON *ce = cJSON_AddArrayToObject(hy, "end_sigma_left_right_top_pa");
    for (int k = 0; k < 3; k++) cJSON_AddItemToArray(ce, cJSON_CreateNumber(ps.compaction_end[k]));
  }
  cJSON *summ = summary_json(d, bc);
  if (summ) cJSON_AddItemToObject(root, "summary", summ);
  if (ranks) cJSON_AddItemToObject(root, "ranks", ranks);
  cJSON *stages = cJSON_AddArrayToObject(root, "stages");
  double tot = 0;
  for (int k = 0; k < d->w->prof.n; k++) tot += d->w->prof.seconds[k];
  for (int k = 0; k < d->w->prof.n; k++) {
    cJSON *s = cJSON_CreateObject();
    cJSON_AddStringToObject(s, "name", d->w->prof.name[k]);
    cJSON_AddNumberToObject(s, "seconds", d->w->prof.seconds[k]);
    cJSON_AddNumberToObject(s, "calls", (double)d->w->prof.calls[k]);
    cJSON_AddNumberToObject(s, "share", tot > 0 ? d->w->prof.seconds[k] / tot : 0);
    cJSON_AddItemToArray(stages, s);
  }
  char *txt = cJSON_Print(root);
  cJSON_Delete(root);
  if (!txt) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (run.json)");
  char path[1200];
  snprintf(path, sizeof path, "%s/run.json", d->dir);
  dx_status st = dx_write_atomic(path, txt, strlen(txt), err);
  free(txt);
  if (sum) {
    snprintf(sum->out_dir, sizeof sum->out_dir, "%s", d->dir);
    sum->steps = d->w->step;
    sum->steps_run = d->w->step - d->step0;
    sum->wall_s = wall;
    sum->rows = d->rows;
    sum->snapshots = (size_t)d->nsnap;
  }
  return st;
}

/* One stage of a rank's profile as it travels to rank 0. */
typedef struct stage_rec {
  char name[32];
  double seconds;
  int64_t calls;
} stage_rec;

/* A rank's counters and its profile's stages. */
typedef struct rank_rec {
  dx_dist_stats st;
  dx_breakage_rank_stats bk;
  int32_t nstage, pad;
  stage_rec stage[DX_PROFILE_MAX];
} rank_rec;

/* Each rank's share and traffic (docs/scale-out.md), and each rank's stage
 * times with their sums over the ranks, gathered on every rank: NULL for
 * one world. */
static dx_status rank_counters(driver *d, cJSON **out, dx_error *err) {
  *out = NULL;
  if (!d->sim->dist) return DX_OK;
  rank_rec *mine = calloc(1, sizeof *mine);
  if (!mine) return dx_error_set(err, DX_ERR_NOMEM, "out of memory (rank counters)");
  dx_dist_stats_get(d->sim->dist, &mine->st);
  dx_breakage_rank_stats_get(d->sim->bk, &mine->bk);
  const dx_profile *pr = &d->w->prof;
  mine->nstage = pr->n;
  for (int k = 0; k < pr->n; k++) {
    snprintf(mine->stage[k].name, sizeof mine->stage[k].name, "%s", pr->name[k]);
    mine->stage[k].seconds = pr->seconds[k], mine->stage[k].calls = pr->calls[k];
  }
  const int P = dx_comm_size(d->comm);
  void *all = NULL;
  size_t *off = malloc(((size_t)P + 1) * sizeof *off);
  if (!off) {
    free(mine);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory (rank counters)");
  }
  dx_status st = dx_comm_allgatherv(d->comm, mine, sizeof *mine, &all, off, err);
  free(mine);
  if (st == DX_OK && d->writer) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddNumberToObject(o, "count", P);
    cJSON *a = cJSON_AddArrayToObject(o, "each");
    /* the stages summed over the ranks, by name, in the order first seen */
    stage_rec sum[DX_PROFILE_MAX * 4];
    int nsum = 0;
    for (int q = 0; q < P; q++) {
      const rank_rec *rr = (const rank_rec *)((const char *)all + off[q]);
      const dx_dist_stats r = rr->st;
      cJSON *e = cJSON_CreateObject();
      cJSON_AddNumberToObject(e, "rank", q);
      cJSON_AddNumberToObject(e, "owned", (double)r.owned);
      cJSON_AddNumberToObject(e, "ghosts", (double)r.ghosts);
      cJSON_AddNumberToObject(e, "contacts", (double)r.contacts);
      cJSON_AddNumberToObject(e, "computed_contacts", (double)r.computed);
      cJSON_AddNumberToObject(e, "migrated", (double)r.migrated);
      cJSON_AddNumberToObject(e, "decompositions", (double)r.rebalances);
      cJSON_AddNumberToObject(e, "rebuilds", (double)r.rebuilds);
      cJSON_AddNumberToObject(e, "light_rebuilds", (double)r.light_rebuilds);
      cJSON_AddNumberToObject(e, "step_bytes", (double)r.step_bytes);
      cJSON_AddNumberToObject(e, "rebuild_bytes", (double)r.rebuild_bytes);
      cJSON_AddNumberToObject(e, "comm_s", r.comm_s);
      cJSON_AddNumberToObject(e, "imbalance", r.imbalance);
      if (d->sim->bk) {
        cJSON_AddNumberToObject(e, "fracture_jobs", (double)rr->bk.jobs);
        cJSON_AddNumberToObject(e, "fracture_solves", (double)rr->bk.solves);
        cJSON_AddNumberToObject(e, "fracture_dofs", (double)rr->bk.dofs);
        cJSON_AddNumberToObject(e, "bodies_received", (double)rr->bk.bodies_in);
        cJSON_AddNumberToObject(e, "bodies_sent", (double)rr->bk.bodies_out);
        cJSON_AddNumberToObject(e, "bodies_to_owners", (double)rr->bk.bodies_to_owners);
      }
      cJSON *sa = cJSON_AddArrayToObject(e, "stages");
      for (int k = 0; k < rr->nstage && k < DX_PROFILE_MAX; k++) {
        cJSON *so = cJSON_CreateObject();
        cJSON_AddStringToObject(so, "name", rr->stage[k].name);
        cJSON_AddNumberToObject(so, "seconds", rr->stage[k].seconds);
        cJSON_AddNumberToObject(so, "calls", (double)rr->stage[k].calls);
        cJSON_AddItemToArray(sa, so);
        int m = 0;
        while (m < nsum && strcmp(sum[m].name, rr->stage[k].name)) m++;
        if (m == nsum && nsum < (int)(sizeof sum / sizeof *sum)) sum[nsum++] = rr->stage[k];
        else if (m < nsum) sum[m].seconds += rr->stage[k].seconds, sum[m].calls += rr->stage[k].calls;
      }
      cJSON_AddItemToArray(a, e);
    }
    cJSON *ss = cJSON_AddArrayToObject(o, "stages_summed");
    for (int m = 0; m < nsum; m++) {
      cJSON *so = cJSON_CreateObject();
      cJSON_AddStringToObject(so, "name", sum[m].name);
      cJSON_AddNumberToObject(so, "seconds", sum[m].seconds);
      cJSON_AddNumberToObject(so, "calls", (double)sum[m].calls);
      cJSON_AddItemToArray(ss, so);
    }
    *out = o;
  }
  free(all), free(off);
  return st;
}

static dx_status run_json(driver *d, dx_run_summary *sum, dx_error *err) {
  cJSON *ranks = NULL;
  dx_status st = rank_counters(d, &ranks, err);
  if (st == DX_OK) st = whole(d, err);
  if (st == DX_OK && d->out) st = run_json_write(d, sum, ranks, err);
  else cJSON_Delete(ranks);
  if (st == DX_OK && sum && !d->out) {
    /* the other ranks: what they ran (the writer's summary has the rest) */
    snprintf(sum->out_dir, sizeof sum->out_dir, "%s", d->dir);
    sum->steps = d->w->step, sum->steps_run = d->w->step - d->step0;
    sum->rows = d->rows, sum->snapshots = (size_t)d->nsnap;
  }
  return agree(d, st, err);
}

/* The state to resume from: written every CKPT_ROWS series rows and when
 * the caller asks the run to stop.  Atomic (dx_checkpoint_write), so an
 * interrupted write leaves the previous one. */
#define CKPT_ROWS 20
static dx_status checkpoint_last(driver *d, dx_error *err) {
  char path[1200];
  snprintf(path, sizeof path, "%s/checkpoint-last.dxc", d->dir);
  /* over ranks: each rank its part, rank 0 the manifest (collective) */
  return agree(d, dx_checkpoint_write_ranks(d->sim, path, err), err);
}

/* After a row: a periodic checkpoint, and the caller's stop request. */
static dx_status after_row(driver *d, dx_error *err) {
  if (d->rows % CKPT_ROWS == 0) DX_CHECK(checkpoint_last(d, err));
  return DX_OK;
}

static dx_status check_stop(driver *d, dx_error *err) {
  bool asked = d->opt->stop && *d->opt->stop;
  /* the simulation's own request (dx_sim_request_stop) is used up here */
  if (dx_sim_take_stop(d->sim)) asked = true;
  if (!asked) return DX_OK;
  DX_CHECK(checkpoint_last(d, err));
  return dx_error_set(err, DX_ERR_INTERRUPTED,
                      "stopped at step %lld; %s/checkpoint-last.dxc holds the state: continue with "
                      "dexfem run SCENE --resume --out %s",
                      (long long)d->w->step, d->dir, d->dir);
}

static dx_status run_protocol(driver *d, dx_error *err) {
  dx_proto_info info;
  double t_prev = dx_now();
  for (;;) {
    DX_CHECK(dx_sim_step_once(d->sim, &info, err));
    DX_CHECK(drain_breaks(d, info.rld, err));
    double t_now = dx_now();
    if (info.phase >= 0 && info.phase <= 5) {
      d->phase_steps[info.phase]++;
      d->phase_seconds[info.phase] += t_now - t_prev;
    }
    t_prev = t_now;
    if (info.row_due) {
      DX_CHECK(write_row(d, err));
      DX_CHECK(after_row(d, err));
    }
    DX_CHECK(check_stop(d, err));
    if (info.snapshot_due) DX_CHECK(snapshot(d, info.snapshot_label ? info.snapshot_label : "interval", info.rld, (int)info.phase, err));
    if (info.checkpoint_due) {
      char path[1200];
      snprintf(path, sizeof path, "%s/checkpoint-confined.dxc", d->dir);
      DX_CHECK(agree(d, dx_checkpoint_write_ranks(d->sim, path, err), err));
    }
    if ((int)info.phase != d->prog_phase) {
      dx_proto_stats ps;
      dx_protocol_stats(d->sim->protocol, d->w, &ps);
      d->prep = ps.attempts;
      d->prog_phase = (int)info.phase, d->prog_max = 0;
      if (d->prep > 1 && info.phase < DX_PHASE_SHEARING)
        snprintf(d->prog_label, sizeof d->prog_label, "%s#%d", phase_name((int)info.phase), d->prep);
      else
        snprintf(d->prog_label, sizeof d->prog_label, "%s", phase_name((int)info.phase));
    }
    d->prog_max = fmax(d->prog_max, info.progress);
    /* preparation (compaction, relaxation, confinement: phases 1..3) is the
     * first fifth of the run, shearing the rest */
    double frac = info.phase == DX_PHASE_SHEARING ? 0.2 + 0.8 * info.rld / d->scene->shear.rld_end
                  : info.phase >= DX_PHASE_COMPACTION && info.phase <= DX_PHASE_CONFINEMENT
                      ? 0.2 * ((double)info.phase - DX_PHASE_COMPACTION + d->prog_max) / 3.0
                      : d->frac_max;
    d->frac_max = fmax(d->frac_max, fmin(frac, 1.0));
    progress(d, d->prog_label, info.rld, d->frac_max, d->prog_max, 0);
    if (info.finished) break;
  }
  return DX_OK;
}

static dx_status run_free(driver *d, dx_error *err) {
  dx_world *w = d->w;
  const dx_scene *s = d->scene;
  int64_t total = dx_sim_free_steps(d->sim);
  int64_t snap = s->output.snapshot_interval;
  if (w->step == 0) { /* not when resuming */
    DX_CHECK(write_row(d, err));
    DX_CHECK(snapshot(d, "start", 0, DX_PHASE_FREE, err));
  }
  while (w->step < total) {
    DX_CHECK(dx_sim_step_once(d->sim, NULL, err));
    DX_CHECK(drain_breaks(d, NAN, err));
    int64_t k = w->step;
    if (dx_sim_free_row_due(d->sim, k, total)) {
      DX_CHECK(write_row(d, err));
      DX_CHECK(after_row(d, err));
    }
    if ((snap > 0 && k % snap == 0) || k == total)
      DX_CHECK(snapshot(d, k == total ? "end" : "interval", 0, DX_PHASE_FREE, err));
    progress(d, "run", 0, (double)k / (double)total, (double)k / (double)total, 0);
    DX_CHECK(check_stop(d, err));
  }
  return DX_OK;
}

dx_status dx_sim_run_results(dx_sim *sim, const dx_run_options *opt, dx_run_summary *sum,
                             dx_error *err) {
  if (!sim || !opt) return dx_error_set(err, DX_ERR_ARGUMENT, "dx_sim_run_results: %s is NULL", sim ? "opt" : "sim");
  const dx_scene *scene = sim->scene;
  driver *d = calloc(1, sizeof *d);
  if (!d) return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
  dx_status st = DX_OK;
  d->scene = scene;
  d->opt = opt;
  d->sim = sim;
  d->w = sim->w;
  d->t_start = d->t_last_progress = dx_now();
  d->eta_f0 = -1;
  d->prog_phase = -1;
  if (opt->out_dir) snprintf(d->dir, sizeof d->dir, "%s", opt->out_dir);
  else if (scene->output.dir[0]) snprintf(d->dir, sizeof d->dir, "%s", scene->output.dir);
  else snprintf(d->dir, sizeof d->dir, "results/%s", scene->name);
  char path[1200], ckpt[1200];
  /* Every check comes before the folder is created or touched, so a start
   * that fails changes nothing there: the folder's state, the checkpoint to
   * resume or start from (read into the simulation, not the folder). */
  dx_results_state state;
  bool created = false, started = false, resume = opt->resume;
  d->row = calloc((size_t)dx_series_ncolumns(), sizeof(double));
  if (!d->row) {
    st = dx_error_set(err, DX_ERR_NOMEM, "out of memory");
    goto done;
  }
  d->writer = true;
  if (sim->dist) {
    /* over ranks: rank 0 alone checks and makes the folder; a checkpoint
     * (--from, --resume) is read by every rank into a whole simulation and
     * split (dx_sim_read_ranks) */
    d->comm = dx_dist_comm(sim->dist);
    d->writer = dx_comm_rank(d->comm) == 0;
    snprintf(ckpt, sizeof ckpt, "%s/checkpoint-last.dxc", d->dir);
    /* rank 0 looks at the folder: a resume with a checkpoint there, or a
     * fresh start (a resume without one starts from the beginning) */
    int64_t has = 0;
    if (d->writer) {
      st = dx_results_probe(d->dir, &state, err);
      snprintf(path, sizeof path, "%s/run.json", d->dir);
      if (st == DX_OK && resume && access(ckpt, F_OK) == 0) has = 1;
      else if (st == DX_OK && resume && access(path, F_OK) == 0)
        st = dx_error_set(err, DX_ERR_ARGUMENT,
                          "cannot resume %s: it holds a finished run (run.json) and no "
                          "checkpoint-last.dxc; use another --out, or --force to replace it", d->dir);
      else if (st == DX_OK && !resume && state == DX_RESULTS_HOLDS_RUN && !opt->force)
        st = dx_error_set(err, DX_ERR_ARGUMENT,
                          "results folder %s holds another run: continue it with --resume, choose "
                          "another --out, or --force to replace it", d->dir);
    }
    DX_GOTO(agree(d, st, err), done);
    DX_GOTO(dx_comm_bcast(d->comm, &has, sizeof has, 0, err), done);
    resume = has != 0;
    d->resumed = resume;
    d->from = resume ? NULL : opt->from;
    /* every rank reads the checkpoint into a whole simulation and splits it */
    if (resume || d->from) {
      DX_GOTO(dx_sim_read_ranks(sim, resume ? ckpt : d->from, err), done);
      DX_GOTO(agree(d, check_unfinished(d, resume, resume ? ckpt : d->from, err), err), done);
    }
    d->w = sim->w;
    if (d->writer) {
      if (state == DX_RESULTS_ABSENT) {
        st = dx_mkdirs(d->dir, err);
        created = st == DX_OK;
      } else if (!resume && state == DX_RESULTS_HOLDS_RUN) {
        st = dx_results_clear(d->dir, err);
      }
      if (st == DX_OK) st = args_prepare(d, resume, err);
      snprintf(path, sizeof path, "%s/run.json", d->dir);
      if (st == DX_OK && resume && unlink(path) != 0 && errno != ENOENT)
        st = dx_error_set(err, DX_ERR_IO, "cannot remove the old %s: %s", path, strerror(errno));
      snprintf(path, sizeof path, "%s/series.csv", d->dir);
      if (st == DX_OK && resume) st = dx_series_reopen(path, d->w->step, &d->rows, &d->series, err);
      else if (st == DX_OK) st = dx_series_open(path, &d->series, err);
      if (st == DX_OK && resume) st = resume_snapshots(d, err);
      snprintf(path, sizeof path, "%s/breaks.csv", d->dir);
      if (st == DX_OK && d->sim->bk && resume && access(path, F_OK) == 0)
        st = dx_series_reopen(path, d->w->step, NULL, &d->breaks, err);
      else if (st == DX_OK && d->sim->bk)
        st = dx_breaks_open(path, &d->breaks, err);
      if (st == DX_OK) st = args_write(d, err);
    }
    DX_GOTO(agree(d, st, err), done);
    /* the rows and snapshots kept: the checkpoint cadence and the snapshot
     * numbering are every rank's */
    int64_t kept[2] = {(int64_t)d->rows, d->nsnap};
    DX_GOTO(dx_comm_bcast(d->comm, kept, sizeof kept, 0, err), done);
    d->rows = (size_t)kept[0], d->nsnap = (int)kept[1];
    goto run;
  }
  DX_GOTO(dx_results_probe(d->dir, &state, err), done);
  snprintf(ckpt, sizeof ckpt, "%s/checkpoint-last.dxc", d->dir);
  snprintf(path, sizeof path, "%s/run.json", d->dir);
  if (resume && access(ckpt, F_OK) != 0) {
    /* nothing to resume from: the run was stopped before its first
     * checkpoint (or never started), so it starts from the beginning; but a
     * finished run without a checkpoint is another run's data */
    if (access(path, F_OK) == 0) {
      st = dx_error_set(err, DX_ERR_ARGUMENT,
                        "cannot resume %s: it holds a finished run (run.json) and no "
                        "checkpoint-last.dxc; use another --out, or --force to replace it",
                        d->dir);
      goto done;
    }
    resume = false;
    d->fresh_restart = true;
    /* the run's own record says where it started: the same checkpoint */
    char rec[1200];
    snprintf(rec, sizeof rec, "%s/run-args.json", d->dir);
    FILE *f = opt->from ? NULL : fopen(rec, "rb");
    if (f) {
      char buf[65536];
      size_t n = fread(buf, 1, sizeof buf - 1, f);
      fclose(f);
      buf[n] = 0;
      cJSON *a = cJSON_Parse(buf);
      const cJSON *fr = a ? cJSON_GetObjectItem(a, "from") : NULL;
      if (cJSON_IsString(fr)) snprintf(d->from_rec, sizeof d->from_rec, "%s", fr->valuestring);
      cJSON_Delete(a);
    }
  }
  d->from = opt->from ? opt->from : d->from_rec[0] ? d->from_rec : NULL;
  d->resumed = resume;
  DX_GOTO(args_prepare(d, resume, err), done);
  if (resume) {
    DX_GOTO(dx_checkpoint_read(d->sim, ckpt, err), done);
    d->sim->generation++; /* the particles were replaced */
  } else {
    if (state == DX_RESULTS_HOLDS_RUN && !opt->force && !d->fresh_restart) {
      st = dx_error_set(err, DX_ERR_ARGUMENT,
                        "results folder %s holds another run: continue it with --resume, choose "
                        "another --out, or --force to replace it",
                        d->dir);
      goto done;
    }
    if (d->from) {
      DX_GOTO(dx_checkpoint_read(d->sim, d->from, err), done);
      d->sim->generation++;
    }
  }
  if (resume || d->from) DX_GOTO(check_unfinished(d, resume, resume ? ckpt : d->from, err), done);
  /* the checks passed: now the folder */
  if (state == DX_RESULTS_ABSENT) {
    DX_GOTO(dx_mkdirs(d->dir, err), done);
    created = true;
  } else if (!resume && state == DX_RESULTS_HOLDS_RUN) {
    DX_GOTO(dx_results_clear(d->dir, err), done);
  }
  snprintf(path, sizeof path, "%s/series.csv", d->dir);
  if (resume) {
    /* a folder without run.json is an incomplete run */
    char rj[1200];
    snprintf(rj, sizeof rj, "%s/run.json", d->dir);
    if (unlink(rj) != 0 && errno != ENOENT) {
      st = dx_error_set(err, DX_ERR_IO, "cannot remove the old %s: %s", rj, strerror(errno));
      goto done;
    }
    /* the rows before the checkpoint count: run.json's series_rows is the file's */
    DX_GOTO(dx_series_reopen(path, d->w->step, &d->rows, &d->series, err), done);
    DX_GOTO(resume_snapshots(d, err), done);
  } else {
    DX_GOTO(dx_series_open(path, &d->series, err), done);
  }
  if (d->sim->bk) {
    snprintf(path, sizeof path, "%s/breaks.csv", d->dir);
    /* a folder from before breaks.csv has none: it starts here */
    if (resume && access(path, F_OK) == 0)
      DX_GOTO(dx_series_reopen(path, d->w->step, NULL, &d->breaks, err), done);
    else
      DX_GOTO(dx_breaks_open(path, &d->breaks, err), done);
  }
  DX_GOTO(args_write(d, err), done);
run:
  started = true;
  d->step0 = d->w->step;
  if (d->sim->protocol)
    DX_GOTO(run_protocol(d, err), done);
  else
    DX_GOTO(run_free(d, err), done);
  progress(d, "done", 0, 1.0, 1.0, 1);
  DX_GOTO(gradation_csv(d, err), done);
  DX_GOTO(run_json(d, sum, err), done);
done:
  dx_series_close(d->series);
  dx_series_close(d->breaks);
  d->series = d->breaks = NULL;
  /* no empty results folder left by a failed start */
  if (st != DX_OK && !started && created) {
    dx_results_clear(d->dir, NULL);
    rmdir(d->dir);
  }
  cJSON_Delete(d->args);
  free(d->row);
  free(d);
  return st;
}

dx_status dx_run_scene(const dx_scene *scene, const dx_run_options *opt, dx_run_summary *sum,
                       dx_error *err) {
  dx_sim *sim = NULL;
  DX_CHECK(dx_sim_create(scene, &sim, err));
  dx_status st = dx_sim_run_results(sim, opt, sum, err);
  dx_sim_destroy(sim);
  return st;
}
