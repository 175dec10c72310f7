/* Reference: body-frame vertices to world frame, one particle at a time. */
#include <math.h>

#include "kernels.h"

void dx_transform_ref(const dx_particles *p, dx_vertices *v) {
  for (size_t k = 0; k < p->count; k++) {
    double c = cos(p->theta[k]), s = sin(p->theta[k]);
    int32_t b = p->vert_begin[k], n = p->vert_count[k];
    for (int32_t q = b; q < b + n; q++) {
      /* the fast kernel evaluates the same expression in the same order */
      v->wx[q] = p->x[k] + (c * v->lx[q] - s * v->ly[q]);
      v->wy[q] = p->y[k] + (s * v->lx[q] + c * v->ly[q]);
    }
  }
}
