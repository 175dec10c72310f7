/* Shared benchmark helpers (see bench_util.h). */
#include "bench_util.h"

#include <errno.h>
#include <stdlib.h>
#include <time.h>

double dx_bench_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

double dx_bench_median(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double dx_bench_min(const double *v, int n) {
  double m = v[0];
  for (int k = 1; k < n; k++)
    if (v[k] < m) m = v[k];
  return m;
}

int dx_bench_parse_pos_int(const char *s) {
  char *end;
  errno = 0;
  long v = strtol(s, &end, 10);
  if (end == s || *end || errno || v <= 0 || v > 1000000) return -1;
  return (int)v;
}

int dx_bench_parse_int_list(const char *s, int *out, int max) {
  int n = 0;
  while (*s) {
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || errno || v <= 0 || v > 4096 || n == max) return -1;
    out[n++] = (int)v;
    if (*end == ',') end++;
    else if (*end) return -1;
    s = end;
  }
  return n > 0 ? n : -1;
}

void dx_bench_csv_row(FILE *f, int nfields, const char *const *fields) {
  for (int k = 0; k < nfields; k++) fprintf(f, "%s%s", k ? "," : "", fields[k]);
  fputc('\n', f);
}
