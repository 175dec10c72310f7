/* `dexfem export RUN --snapshot N --csv`: a small free run (falling box,
 * 3 s, snapshots every 5000 steps) exported, its CSV checked against the
 * snapshot's own numbers (one row a polygon and a contact, the contact
 * lines' ends at the exported centroids of the particles id_i, id_j), and
 * the errors (exit 1 or 2 with the file named).  Runs the dexfem binary of
 * the build directory (DX_BUILD_DIR, set by meson test). */
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "harness.h"

static char dir[256];

#define dexfem dx_test_dexfem

/* A CSV file with a header of numbers: rows x cols, the header in head. */
typedef struct table {
  int rows, cols;
  char head[64][24];
  double v[2048][24];
} table;

static int read_table(const char *path, table *t) {
  FILE *f = fopen(path, "r");
  if (!f) return -1;
  char line[4096];
  t->rows = t->cols = 0;
  if (fgets(line, sizeof line, f))
    for (char *tok = strtok(line, ",\n"); tok && t->cols < 24; tok = strtok(NULL, ",\n"))
      snprintf(t->head[t->cols++], sizeof t->head[0], "%s", tok);
  while (t->rows < 2048 && fgets(line, sizeof line, f)) {
    int c = 0;
    for (char *tok = strtok(line, ",\n"); tok && c < 24; tok = strtok(NULL, ",\n"))
      t->v[t->rows][c++] = strtod(tok, NULL);
    DX_EXPECT_MSG(c == t->cols, "%s row %d: %d fields, header %d", path, t->rows + 1, c, t->cols);
    t->rows++;
  }
  fclose(f);
  return 0;
}

static int col(const table *t, const char *name) {
  for (int c = 0; c < t->cols; c++)
    if (!strcmp(t->head[c], name)) return c;
  DX_EXPECT_MSG(false, "no column %s", name);
  return 0;
}

static int count_substr(const char *path, const char *needle) {
  FILE *f = fopen(path, "r");
  if (!f) return -1;
  static char buf[1 << 20];
  size_t n = fread(buf, 1, sizeof buf - 1, f);
  buf[n] = 0;
  fclose(f);
  const char *p = strstr(buf, needle);
  return p ? atoi(p + strlen(needle)) : -1;
}

static table parts, conts, verts;

DX_TEST(export_csv_of_a_snapshot) {
  snprintf(dir, sizeof dir, "/tmp/dexfem-test-export-%d", (int)getpid());
  static char out[1 << 16];
  int st = dexfem(out, sizeof out,
                  "run scenes/examples/falling-box.json --out %s --quiet --no-figures "
                  "--set time.duration=3 --set output.snapshot_interval=5000",
                  dir);
  if (st < 0) {
    printf("  (skipped: no DX_BUILD_DIR/dexfem)\n");
    return;
  }
  DX_EXPECT_MSG(st == 0, "run: %s", out);
  /* "last" is the final snapshot, 3 here (start, 5000, 10000, end) */
  st = dexfem(out, sizeof out, "export %s --snapshot last --csv", dir);
  DX_EXPECT_MSG(st == 0 && strstr(out, "/export/contacts_3.csv"), "export: %d %s", st, out);
  char p[512], vtp[512];
  snprintf(p, sizeof p, "%s/export/particles_3.csv", dir);
  DX_EXPECT(read_table(p, &parts) == 0);
  snprintf(p, sizeof p, "%s/export/contacts_3.csv", dir);
  DX_EXPECT(read_table(p, &conts) == 0);
  snprintf(p, sizeof p, "%s/export/vertices_3.csv", dir);
  DX_EXPECT(read_table(p, &verts) == 0);
  snprintf(vtp, sizeof vtp, "%s/snapshots/particles_3.vtp", dir);
  DX_EXPECT_INT(parts.rows, count_substr(vtp, "NumberOfPolys=\""));
  DX_EXPECT_INT(verts.rows, count_substr(vtp, "NumberOfPoints=\""));
  snprintf(vtp, sizeof vtp, "%s/snapshots/contacts_3.vtp", dir);
  DX_EXPECT_INT(conts.rows, count_substr(vtp, "NumberOfLines=\""));
  DX_EXPECT_MSG(conts.rows > 5, "%d contacts: the boxes have settled", conts.rows);
  /* each contact line runs between the centroids of its particles (a wall's
   * end is the contact point): the exported centroids are the engine's */
  int cid = col(&parts, "id"), cx = col(&parts, "x"), cy = col(&parts, "y"),
      cw = col(&parts, "wall"), ca = col(&parts, "area"), cs = col(&parts, "size");
  for (int q = 0; q < conts.rows; q++) {
    const char *ends[2][3] = {{"id_i", "xi", "yi"}, {"id_j", "xj", "yj"}};
    for (int s = 0; s < 2; s++) {
      double id = conts.v[q][col(&conts, ends[s][0])];
      int k = -1;
      for (int r = 0; r < parts.rows; r++)
        if (parts.v[r][cid] == id) k = r;
      DX_EXPECT_MSG(k >= 0, "contact %d: particle id %g not exported", q, id);
      if (k < 0) continue;
      double x = conts.v[q][col(&conts, ends[s][1])], y = conts.v[q][col(&conts, ends[s][2])];
      if (parts.v[k][cw] != 0) {
        x -= conts.v[q][col(&conts, "px")];
        y -= conts.v[q][col(&conts, "py")];
      } else {
        x -= parts.v[k][cx];
        y -= parts.v[k][cy];
      }
      DX_EXPECT_MSG(hypot(x, y) < 1e-6, "contact %d end %d off by %g m", q, s, hypot(x, y));
    }
    DX_EXPECT(conts.v[q][col(&conts, "fn")] > 0 && conts.v[q][col(&conts, "area")] > 0);
  }
  /* the polygon's area is its size's circle's (size: the equal-area diameter) */
  for (int r = 0; r < parts.rows; r++)
    DX_EXPECT_NEAR(parts.v[r][ca], M_PI / 4 * parts.v[r][cs] * parts.v[r][cs],
                   1e-6 * parts.v[r][ca]);
  /* a number and a label select the same snapshot; --out picks the folder */
  st = dexfem(out, sizeof out, "export %s --snapshot 3 --csv --out %s/x", dir, dir);
  DX_EXPECT_MSG(st == 0 && strstr(out, "/x/particles_3.csv"), "%s", out);
  st = dexfem(out, sizeof out, "export %s --snapshot end --csv --out %s/x", dir, dir);
  DX_EXPECT_MSG(st == 0 && strstr(out, "/x/particles_3.csv"), "%s", out);
}

/* A run over MPI ranks writes a snapshot as a .pvtp naming one piece a
 * rank; export reads it as the pieces in order (tests/test_dist.c compares
 * such an export with one rank's).  Here a .pvtp naming the one-rank file
 * twice: every row twice, the second copy's index after the first's, its
 * vertices renumbered; a piece that is not there is named. */
DX_TEST(export_reads_a_pvtp_as_its_pieces_in_order) {
  static char out[1 << 16];
  if (!dir[0] || access(dir, F_OK) != 0 || parts.rows == 0) {
    printf("  (skipped: needs export_csv_of_a_snapshot's run)\n");
    return;
  }
  char p[512];
  snprintf(p, sizeof p, "%s/snapshots/particles_3.pvtp", dir);
  FILE *f = fopen(p, "w");
  DX_EXPECT(f != NULL);
  if (!f) return;
  fprintf(f, "<?xml version=\"1.0\"?>\n<VTKFile type=\"PPolyData\" version=\"0.1\">\n  <PPolyData GhostLevel=\"0\">\n"
             "    <Piece Source=\"particles_3.vtp\"/>\n    <Piece Source=\"particles_3.vtp\"/>\n"
             "  </PPolyData>\n</VTKFile>\n");
  fclose(f);
  int st = dexfem(out, sizeof out, "export %s --snapshot 3 --csv --out %s/pv", dir, dir);
  DX_EXPECT_MSG(st == 0, "export: %d %s", st, out);
  static table two, vtwo;
  snprintf(p, sizeof p, "%s/pv/particles_3.csv", dir);
  DX_EXPECT(read_table(p, &two) == 0);
  snprintf(p, sizeof p, "%s/pv/vertices_3.csv", dir);
  DX_EXPECT(read_table(p, &vtwo) == 0);
  DX_EXPECT_INT(two.rows, 2 * parts.rows);
  DX_EXPECT_INT(vtwo.rows, 2 * verts.rows);
  for (int r = 0; r < two.rows && r < 2 * parts.rows; r++) {
    const int o = r % parts.rows;
    DX_EXPECT_NEAR(two.v[r][0], r, 0);
    for (int c = 1; c < two.cols; c++)
      DX_EXPECT_MSG(two.v[r][c] == parts.v[o][c], "row %d column %s: %g, the .vtp's %g", r,
                    two.head[c], two.v[r][c], parts.v[o][c]);
  }
  for (int r = 0; r < vtwo.rows && r < 2 * verts.rows; r++) {
    const int o = r % verts.rows;
    DX_EXPECT_NEAR(vtwo.v[r][0], verts.v[o][0] + (r >= verts.rows ? parts.rows : 0), 0);
    for (int c = 1; c < vtwo.cols; c++) DX_EXPECT(vtwo.v[r][c] == verts.v[o][c]);
  }
  /* a piece that is not there */
  snprintf(p, sizeof p, "%s/snapshots/particles_3.pvtp", dir);
  f = fopen(p, "w");
  DX_EXPECT(f != NULL);
  if (!f) return;
  fprintf(f, "<VTKFile type=\"PPolyData\">\n  <PPolyData>\n    <Piece Source=\"particles_3.vtp\"/>\n"
             "    <Piece Source=\"particles_3_9.vtp\"/>\n  </PPolyData>\n</VTKFile>\n");
  fclose(f);
  st = dexfem(out, sizeof out, "export %s --snapshot 3 --csv --out %s/pv", dir, dir);
  DX_EXPECT_MSG(st == 1 && strstr(out, "snapshots/particles_3_9.vtp: cannot open"), "%d %s", st, out);
  remove(p);
}

DX_TEST(export_errors_name_the_file) {
  static char out[1 << 16];
  if (!dir[0] || access(dir, F_OK) != 0) {
    printf("  (skipped: needs export_csv_of_a_snapshot's run)\n");
    return;
  }
  int st = dexfem(out, sizeof out, "export %s --snapshot 99 --csv", dir);
  DX_EXPECT_MSG(st == 1 && strstr(out, "particles_99.vtp: cannot open"), "%d %s", st, out);
  st = dexfem(out, sizeof out, "export %s --snapshot rld-77 --csv", dir);
  DX_EXPECT_MSG(st == 1 && strstr(out, "no snapshot with that label"), "%d %s", st, out);
  st = dexfem(out, sizeof out, "export %s --snapshot 1", dir);
  DX_EXPECT_MSG(st == 2 && strstr(out, "--csv"), "%d %s", st, out);
  st = dexfem(out, sizeof out, "export %s --csv", dir);
  DX_EXPECT_MSG(st == 2 && strstr(out, "usage"), "%d %s", st, out);
  st = dexfem(out, sizeof out, "export /nonexistent-dx-run --snapshot last --csv");
  DX_EXPECT_MSG(st == 1 && strstr(out, "/nonexistent-dx-run/snapshots/index.csv"), "%d %s", st, out);
  /* a snapshot cut short, and one with a missing value */
  char cmd[2048];
  snprintf(cmd, sizeof cmd, "head -c 2000 %s/snapshots/particles_1.vtp > %s/cut.vtp && "
                            "cp %s/cut.vtp %s/snapshots/particles_1.vtp", dir, dir, dir, dir);
  DX_EXPECT(system(cmd) == 0);
  st = dexfem(out, sizeof out, "export %s --snapshot 1 --csv", dir);
  DX_EXPECT_MSG(st == 1 && strstr(out, "particles_1.vtp") && strstr(out, "not closed"), "%d %s",
                st, out);
  snprintf(cmd, sizeof cmd, "sed -i 's/<DataArray type=\"Float64\" Name=\"size\" NumberOfComponents=\"1\" format=\"ascii\">/&\\n7 /' %s/snapshots/particles_2.vtp", dir);
  DX_EXPECT(system(cmd) == 0);
  st = dexfem(out, sizeof out, "export %s --snapshot 2 --csv", dir);
  DX_EXPECT_MSG(st == 1 && strstr(out, "DataArray 'size'") && strstr(out, "the Piece needs"),
                "%d %s", st, out);
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  DX_EXPECT(system(cmd) == 0);
}
