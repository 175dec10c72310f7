/* The generator's input files (docs/generator.md, "Curves and shapes from
 * files"): a sieve curve (generator.gradation_file, CSV) and particle shapes
 * to draw from (generator.shapes_file, JSON or CSV; inline:
 * generator.shape_polygons).  Every error names the file and line (JSON:
 * file:line:col) and the rule broken; nothing is clamped or dropped. */
#ifndef DX_ENGINE_GEN_FILES_H
#define DX_ENGINE_GEN_FILES_H

#include <stddef.h>

#include <cjson/cJSON.h>

#include "dexfem/dexfem.h"
#include "engine/input/json.h"
#include "engine/input/scene.h"

/* Most shapes one file or list may give (as generator.shapes). */
#define DX_GEN_MAX_USER_SHAPES 1000

/* rel resolved against the folder of the file base_path (a scene file):
 * rel itself when absolute or when base_path has no folder.  Fails with
 * DX_ERR_SCENE when the result does not fit n bytes. */
dx_status dx_path_beside(const char *base_path, const char *rel, char *out, size_t n,
                         dx_error *err);

/* Reads a sieve curve into g->grad_size (m), g->grad_pass (%), g->ngrad.
 * The file: one "size, passing" row a line (size in m, percent passing by
 * mass), '#' comments and blank lines ignored, an optional header as the
 * first row; 2..DX_MAX_GRADATION rows, sizes > 0 and increasing, passing in
 * [0, 100], not decreasing, the last 100.  Errors: DX_ERR_IO (cannot read),
 * DX_ERR_SCENE ("file:line: ..."). */
dx_status dx_gradation_file_read(const char *path, dx_generator *g, dx_error *err);

/* Reads base shapes into g->user_begin, user_x, user_y, nuser_shapes (the
 * caller frees them with dx_gen_user_shapes_free).  A ".json" file is a list
 * of polygons, each a list of [x, y] vertices; any other file is CSV, one
 * polygon a line: x0, y0, x1, y1, ... ('#' comments and blank lines
 * ignored).  Each polygon: 3..DX_GEN_MAX_VERTS vertices, finite, convex,
 * non-degenerate (dx_polygon_check), stored counter-clockwise; 1 to
 * DX_GEN_MAX_USER_SHAPES polygons.  Units are free: the generator scales each
 * shape to the sizes it samples. */
dx_status dx_shapes_file_read(const char *path, dx_generator *g, dx_error *err);
/* The same from a JSON array node of doc (the scene's inline
 * generator.shape_polygons; what names it in messages). */
dx_status dx_shapes_json_read(dx_json *doc, const cJSON *arr, const char *what, dx_generator *g,
                              dx_error *err);
/* Frees the shapes and zeroes their fields. */
void dx_gen_user_shapes_free(dx_generator *g);

#endif
