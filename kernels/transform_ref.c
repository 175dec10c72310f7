/* Reference: body-frame vertices to world frame, one particle at a time. */
#include <math.h>

#include "transform_common.h"

void dx_transform_ref(const dx_particles *p, dx_vertices *v) {
  for (size_t k = 0; k < p->count; k++) {
    double c = cos(p->theta[k]), s = sin(p->theta[k]);
    int32_t b = p->vert_begin[k], n = p->vert_count[k];
    /* the per-vertex body is transform_common.h's, shared with the fast kernel */
    for (int32_t q = b; q < b + n; q++) transform_vertex(v, q, p->x[k], p->y[k], c, s);
  }
}
