/* series.csv: one row per output interval, columns of docs/output-format.md. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdio_ext.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/error.h"
#include "base/fault.h"
#include "engine/output/output.h"

const char *const dx_series_columns[] = {
    "step", "time", "phase", "rld", "s11", "s22", "s12", "sb_shear", "sb_vertical",
    "void_ratio", "phi_macro", "n_particles", "n_contacts", "coordination", "kinetic_energy",
    "servo_error", "inertial_number", "a", "theta_a", "an", "theta_n", "at", "theta_t", "f0",
    "phi_micro_wang", "phi_micro_rb", "phi_micro_rb_simple", "gamma", "n_strong", "n_medium",
    "n_weak", "cracked_pct", "broken_pct", "n_fragments", "s11_fabric", "s22_fabric",
    "s12_fabric", "dx_height_slope", "dy_std", "rotation_mean_abs", "rotation_relative_mean", "overlap_mean",
    "overlap_max",
    /* appended, so the indices above do not move: the section 5 statistics
     * in the paper's own reading (docs/analysis.md) */
    "an_eq25", "theta_n_eq25", "at_eq25", "fn_mean0", "n_strong0", "n_medium0", "n_weak0",
    "fn_share_strong0", "fn_share_medium0", "fn_share_weak0",
    /* appended: the top wall's vertical displacement (docs/output-format.md) */
    "top_wall_dy",
    /* appended: the stress and phi of the middle third of the height */
    "s11_mid", "s22_mid", "s12_mid", "phi_mid", NULL};

int dx_series_ncolumns(void) {
  int n = 0;
  while (dx_series_columns[n]) n++;
  return n;
}

struct dx_series {
  FILE *f;
  char path[1024];
};

/* A new CSV file at path (truncated), for rows after its header. */
static dx_status csv_create(const char *path, dx_series **out, dx_error *err) {
  dx_series *s = calloc(1, sizeof *s);
  if (!s) return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
  snprintf(s->path, sizeof s->path, "%s", path);
  s->f = fopen(path, "w");
  if (!s->f) {
    free(s);
    return dx_error_set(err, DX_ERR_IO, "cannot write %s: %s", path, strerror(errno));
  }
  *out = s;
  return DX_OK;
}

dx_status dx_series_open(const char *path, dx_series **out, dx_error *err) {
  dx_series *s = NULL;
  DX_CHECK(csv_create(path, &s, err));
  for (int k = 0; dx_series_columns[k]; k++)
    fprintf(s->f, "%s%s", k ? "," : "", dx_series_columns[k]);
  fputc('\n', s->f);
  *out = s;
  return DX_OK;
}

dx_status dx_series_reopen(const char *path, int64_t last_step, size_t *kept, dx_series **out,
                           dx_error *err) {
  if (kept) *kept = 0;
  FILE *f = fopen(path, "r");
  if (!f) return dx_error_set(err, DX_ERR_IO, "cannot resume: cannot read %s: %s", path, strerror(errno));
  size_t cap = 1 << 16, len = 0;
  char *keep = malloc(cap), line[8192];
  if (!keep) {
    fclose(f);
    return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
  }
  int first = 1, commas = -1;
  while (fgets(line, sizeof line, f)) {
    size_t n = strlen(line);
    int c = 0;
    for (size_t q = 0; q < n; q++) c += line[q] == ',';
    /* the header, then complete rows (a newline and the header's field
     * count: a row torn by a crash is dropped, its step redone) whose first
     * column (step) is <= last_step */
    if (first) commas = c;
    else if (n == 0 || line[n - 1] != '\n' || c != commas || strtoll(line, NULL, 10) > last_step)
      continue;
    if (!first && kept) ++*kept;
    first = 0;
    if (len + n + 1 > cap) {
      char *q = realloc(keep, cap = 2 * (len + n + 1));
      if (!q) {
        free(keep);
        fclose(f);
        return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
      }
      keep = q;
    }
    memcpy(keep + len, line, n);
    len += n;
  }
  fclose(f);
  dx_status st = dx_write_atomic(path, keep, len, err);
  free(keep);
  if (st != DX_OK) return st;
  dx_series *s = calloc(1, sizeof *s);
  if (!s) return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
  snprintf(s->path, sizeof s->path, "%s", path);
  s->f = fopen(path, "a");
  if (!s->f) {
    free(s);
    return dx_error_set(err, DX_ERR_IO, "cannot append to %s: %s", path, strerror(errno));
  }
  *out = s;
  return DX_OK;
}

dx_status dx_series_row(dx_series *s, const double *v, dx_error *err) {
  int n = dx_series_ncolumns();
  /* the row is written whole or not at all: a write cut short (a full disk,
   * a file-size limit) is cut back to the last complete row, so no reader
   * ever sees a torn row */
  long good = ftell(s->f);
  for (int k = 0; k < n; k++) fprintf(s->f, k ? ",%.10g" : "%.10g", v[k]);
  fputc('\n', s->f);
  dx_fault_point("series-row");
  /* flushed per row so an interrupted run keeps its rows */
  if (dx_fault_fails("series-row") || fflush(s->f) != 0) {
    int e = errno;
    /* drop what the stream still holds, then the partial bytes on disk */
    if (good >= 0) {
      __fpurge(s->f); /* glibc (stdio_ext.h) */
      if (ftruncate(fileno(s->f), (off_t)good) == 0) fseek(s->f, good, SEEK_SET);
    }
    return dx_error_set(err, DX_ERR_IO, "cannot write %s: %s", s->path, strerror(e));
  }
  return DX_OK;
}

void dx_series_close(dx_series *s) {
  if (!s) return;
  if (s->f) fclose(s->f);
  free(s);
}

dx_status dx_breaks_open(const char *path, dx_series **out, dx_error *err) {
  dx_series *s = NULL;
  DX_CHECK(csv_create(path, &s, err));
  fputs("step,time,rld,particle,fragment_a,fragment_b,x,y,crack_length\n", s->f);
  *out = s;
  return DX_OK;
}

dx_status dx_breaks_row(dx_series *s, const dx_break_event *e, double rld, dx_error *err) {
  if (fprintf(s->f, "%lld,%.10g,%.10g,%d,%d,%d,%.10g,%.10g,%.10g\n", (long long)e->step, e->time, rld,
              (int)e->particle, (int)e->fragment[0], (int)e->fragment[1], e->x, e->y, e->crack_length) < 0 ||
      fflush(s->f) != 0)
    return dx_error_set(err, DX_ERR_IO, "cannot write %s: %s", s->path, strerror(errno));
  return DX_OK;
}
