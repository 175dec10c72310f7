/* Computing one series row from the world. */
#ifndef DX_ENGINE_RUN_ROW_H
#define DX_ENGINE_RUN_ROW_H

#include "engine/output/output.h"

/* What the driver knows beyond the world: the protocol's measurements. */
typedef struct dx_row_context {
  int phase;
  double rld, tau, sigma_v, servo_error, inertial_number;
  double area;           /* box area (m^2); <= 0: unknown (no void ratio, stress per box) */
  double void_ratio;     /* from the protocol; NaN: (area - solids) / solids */
  double cracked_pct, broken_pct, n_fragments;
} dx_row_context;

/* v has dx_series_ncolumns() slots. */
dx_status dx_row_compute(const dx_world *w, const dx_row_context *ctx, double *v, dx_error *err);

#endif
