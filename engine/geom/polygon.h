/* Mass properties of simple polygons (per unit density and thickness). */
#ifndef DX_ENGINE_POLYGON_H
#define DX_ENGINE_POLYGON_H

/* Signed area (m^2, > 0 for counter-clockwise), centroid (m) and polar
 * second moment of area about the centroid (m^4).  Computed relative to the
 * first vertex so that coordinates far from the origin keep their digits. */
void dx_polygon_props(const double *x, const double *y, int n, double *area, double *cx,
                      double *cy, double *polar);
/* Largest distance from (cx, cy) to a vertex (m). */
double dx_polygon_radius(const double *x, const double *y, int n, double cx, double cy);

#endif
