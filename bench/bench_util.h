/* Small helpers shared by the benchmarks: a monotonic clock, order
 * statistics of repeated timings, CSV output, option lists. */
#ifndef DX_BENCH_BENCH_UTIL_H
#define DX_BENCH_BENCH_UTIL_H

#include <stdio.h>

/* Monotonic wall clock in seconds (arbitrary origin). */
double dx_bench_now(void);
/* Median of v[0..n-1]; sorts v in place.  n > 0. */
double dx_bench_median(double *v, int n);
/* Smallest of v[0..n-1].  n > 0. */
double dx_bench_min(const double *v, int n);
/* Parses "1,2,4" into out[0..max-1]; returns the count, or -1 when s is not
 * a comma-separated list of positive integers (or has more than max). */
int dx_bench_parse_int_list(const char *s, int *out, int max);
/* Parses a positive integer option value; -1 if malformed. */
int dx_bench_parse_pos_int(const char *s);
/* Writes one CSV row: fields already formatted, joined by commas. */
void dx_bench_csv_row(FILE *f, int nfields, const char *const *fields);

#endif
