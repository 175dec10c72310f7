/* tools/plot: the figure command on a synthetic results folder
 * (tools/plot/make_synthetic.py writes it in the format of
 * docs/output-format.md), the VTK structure check, and the skipping of
 * figures whose inputs are missing.  Runs from the source root; skips (with
 * a message) when /usr/bin/python3 or its matplotlib/numpy are missing;
 * compare.py's tables on the same folders. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "harness.h"

#define PY "/usr/bin/python3"

static const char *series_figs[] = {"stress.png", "void_ratio.png", "friction_angles.png",
                                    "cracking.png", "anisotropy.png", "participation.png",
                                    "gradation.png"};
static const char *snapshot_figs[] = {"assembly.png", "displacement_x.png", "displacement_y.png",
                                      "rotation.png", "profile_x.png", "profile_y.png",
                                      "force_chains.png", "polar_orientation.png",
                                      "polar_normal.png", "polar_tangential.png"};
#define NSERIES (sizeof series_figs / sizeof series_figs[0])
#define NSNAP (sizeof snapshot_figs / sizeof snapshot_figs[0])

/* exit status of a shell command, -1 if it did not run */
static int run(const char *fmt, const char *a, const char *b) {
  char cmd[2048];
  snprintf(cmd, sizeof cmd, fmt, a, b);
  int rc = system(cmd);
  if (rc == -1 || !WIFEXITED(rc)) return -1;
  return WEXITSTATUS(rc);
}

static int have_python(void) {
  if (access(PY, X_OK) != 0) {
    fprintf(stderr, "  SKIP: %s not found (install python3-matplotlib)\n", PY);
    return 0;
  }
  if (run(PY " -c 'import matplotlib, numpy' 2>/dev/null%s%s", "", "") != 0) {
    fprintf(stderr, "  SKIP: %s has no matplotlib/numpy (apt-get install python3-matplotlib)\n", PY);
    return 0;
  }
  return 1;
}

/* a non-empty PNG: size and signature */
static long png_size(const char *dir, const char *name) {
  char path[1024];
  snprintf(path, sizeof path, "%s/%s", dir, name);
  FILE *f = fopen(path, "rb");
  if (!f) return -1;
  unsigned char sig[8] = {0};
  size_t got = fread(sig, 1, 8, f);
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fclose(f);
  static const unsigned char png[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  return got == 8 && !memcmp(sig, png, 8) ? n : 0;
}

static void expect_figures(const char *dir, const char **names, size_t n) {
  for (size_t k = 0; k < n; k++) {
    long sz = png_size(dir, names[k]);
    /* a blank 110-dpi figure is already a few kB; ours have content */
    DX_EXPECT_MSG(sz > 5000, "%s/%s: %s", dir, names[k],
                  sz < 0 ? "missing" : sz == 0 ? "not a PNG" : "too small");
  }
}

static char tmp[256];

static void cleanup(void) {
  if (tmp[0]) run("rm -rf '%s'%s", tmp, "");
}

/* one temporary folder with a BE and a BD synthetic run, made once */
static const char *synthetic(void) {
  if (tmp[0]) return tmp;
  snprintf(tmp, sizeof tmp, "/tmp/dexfem_plot_XXXXXX");
  if (!mkdtemp(tmp)) {
    tmp[0] = 0;
    return NULL;
  }
  atexit(cleanup);
  if (run(PY " tools/plot/make_synthetic.py '%s/be' --variant be --seed 3 2>/dev/null%s", tmp, "") ||
      run(PY " tools/plot/make_synthetic.py '%s/bd' --variant bd --seed 2 2>/dev/null%s", tmp, ""))
    return NULL;
  return tmp;
}

DX_TEST(plot_draws_every_figure_of_one_folder) {
  if (!have_python()) return;
  const char *d = synthetic();
  DX_EXPECT_MSG(d != NULL, "make_synthetic.py failed");
  if (!d) return;
  DX_EXPECT_INT(run(PY " tools/plot/dexfem_plot.py '%s/be' 2>%s/be.log", d, d), 0);
  char figs[512];
  snprintf(figs, sizeof figs, "%s/be/figures", d);
  expect_figures(figs, series_figs, NSERIES);
  expect_figures(figs, snapshot_figs, NSNAP);
}

DX_TEST(plot_draws_two_folders_side_by_side) {
  if (!have_python()) return;
  const char *d = synthetic();
  if (!d) return;
  char cmd[1024];
  snprintf(cmd, sizeof cmd,
           PY " tools/plot/dexfem_plot.py '%s/bd' '%s/be' --labels BD BE --out '%s/pair' 2>'%s/pair.log'",
           d, d, d, d);
  DX_EXPECT_INT(run("%s%s", cmd, ""), 0);
  char figs[512];
  snprintf(figs, sizeof figs, "%s/pair", d);
  expect_figures(figs, series_figs, NSERIES);
  expect_figures(figs, snapshot_figs, NSNAP);
  /* a wrong number of labels is a usage error, not a crash */
  DX_EXPECT_INT(run(PY " tools/plot/dexfem_plot.py '%s/bd' --labels A B --out '%s/x' 2>/dev/null", d, d), 2);
}

DX_TEST(plot_skips_figures_whose_inputs_are_missing) {
  if (!have_python()) return;
  const char *d = synthetic();
  if (!d) return;
  /* a copy without gradation.csv and without any contacts file */
  DX_EXPECT_INT(run("cp -r '%s/bd' '%s/partial'", d, d), 0);
  DX_EXPECT_INT(run("rm '%s/partial/gradation.csv' %s/partial/snapshots/contacts_*.vtp", d, d), 0);
  DX_EXPECT_INT(run(PY " tools/plot/dexfem_plot.py '%s/partial' 2>'%s/partial.log'", d, d), 0);
  char figs[512];
  snprintf(figs, sizeof figs, "%s/partial/figures", d);
  const char *still[] = {"stress.png", "anisotropy.png", "assembly.png", "profile_x.png"};
  expect_figures(figs, still, 4);
  const char *gone[] = {"gradation.png", "force_chains.png", "polar_normal.png"};
  for (int k = 0; k < 3; k++) DX_EXPECT_MSG(png_size(figs, gone[k]) < 0, "%s drawn without its input", gone[k]);
  DX_EXPECT_INT(run("grep -q 'skipped gradation.png' '%s/partial.log'%s", d, ""), 0);
  /* a folder with nothing in it: every figure skipped, no crash */
  DX_EXPECT_INT(run("mkdir -p '%s/empty' && " PY " tools/plot/dexfem_plot.py '%s/empty' 2>/dev/null", d, d), 0);
}

/* compare.py: Table 4's layout for the classes of the thresholds fixed at
 * rld 0 and the principal directions, at 0, 4 and 18 % RLD; a mark the run
 * did not reach prints "—".  The BD values are those make_synthetic.py
 * writes (no random draw: n_contacts = int(288 · 1.9) = 547 at rld 0,
 * n_strong0 = int(547 · 0.06) = 32, θ from its model). */
/* compare.py on d/bd_name and d/be into d/md: its output holds the two
 * lines given and no "—" in the rows of the samples matching no_dash */
static void expect_compare(const char *d, const char *bd_name, const char *md, const char *classes,
                           const char *directions, const char *no_dash) {
  char cmd[1024];
  snprintf(cmd, sizeof cmd, PY " tools/plot/compare.py '%s/%s' '%s/be' > '%s/%s' 2>&1", d, bd_name, d, d, md);
  DX_EXPECT_INT(run("%s%s", cmd, ""), 0);
  const char *want[2] = {classes, directions};
  for (int k = 0; k < 2; k++) {
    snprintf(cmd, sizeof cmd, "grep -qF '%s' '%s/%s'", want[k], d, md);
    DX_EXPECT_MSG(run("%s%s", cmd, "") == 0, "%s/%s has no line %s", d, md, want[k]);
  }
  snprintf(cmd, sizeof cmd, "test $(grep '^| %s |' '%s/%s' | grep -c '—') -eq 0", no_dash, d, md);
  DX_EXPECT_MSG(run("%s%s", cmd, "") == 0, "%s/%s: a '—' in a row of %s", d, md, no_dash);
}

DX_TEST(compare_prints_fixed_classes_and_directions_at_the_table4_marks) {
  if (!have_python()) return;
  const char *d = synthetic();
  if (!d) return;
  /* every mark reached */
  expect_compare(d, "bd", "compare.md",
                 "| BD | 32 | 250 | 103 | 215 | 191 | 208 | 300 | 191 | 266 | 0.25 | 0.645 | 0.391 |",
                 "| BD | 90 | 40 | 48 | 90 | 38 | 38 | 90 | 45 | 45 |", "B[DE]");
  /* BD cut at 10 % RLD: the 18 % cells are "—", nothing else changes */
  char cmd[1024];
  snprintf(cmd, sizeof cmd,
           "rm -rf '%s/short' && cp -r '%s/bd' '%s/short' && awk -F, 'NR == 1 || $4 <= 0.1' '%s/bd/series.csv' "
           "> '%s/short/series.csv'", d, d, d, d, d);
  DX_EXPECT_INT(run("%s%s", cmd, ""), 0);
  expect_compare(d, "short", "short.md",
                 "| BD | 32 | 250 | — | 215 | 191 | — | 300 | 191 | — | 0.25 | 0.645 | — |",
                 "| BD | 90 | 40 | — | 90 | 38 | — | 90 | 45 | — |", "BE");
}

DX_TEST(vtk_files_pass_the_structure_check_and_broken_ones_fail) {
  if (!have_python()) return;
  const char *d = synthetic();
  if (!d) return;
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/be' 2>'%s/check.log'", d, d), 0);
  /* the check can fail: a polygon count that disagrees with the offsets
   * and the cell arrays, an out-of-range connectivity entry, a missing
   * required array, a .pvd pointing at a missing file */
  DX_EXPECT_INT(run("sed 's/NumberOfPolys=\"[0-9]*\"/NumberOfPolys=\"3\"/' '%s/be/snapshots/particles_1.vtp'"
                    " > '%s/particles_bad1.vtp'", d, d), 0);
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/particles_bad1.vtp' 2>/dev/null%s", d, ""), 1);
  DX_EXPECT_INT(run("sed '/Name=\"connectivity\"/{n;s/^[0-9]*/999999/}' "
                    "'%s/be/snapshots/contacts_1.vtp' > '%s/contacts_bad2.vtp'", d, d), 0);
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/contacts_bad2.vtp' 2>/dev/null%s", d, ""), 1);
  DX_EXPECT_INT(run("sed 's/Name=\"mean_stress\"/Name=\"other\"/' '%s/be/snapshots/particles_1.vtp'"
                    " > '%s/particles_bad3.vtp'", d, d), 0);
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/particles_bad3.vtp' 2>/dev/null%s", d, ""), 1);
  DX_EXPECT_INT(run("sed 's/contacts_1.vtp/contacts_99.vtp/' '%s/be/contacts.pvd' > '%s/be/bad4.pvd'", d, d), 0);
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/be/bad4.pvd' 2>/dev/null%s", d, ""), 1);
  DX_EXPECT_INT(run("rm '%s/be/bad4.pvd'%s", d, ""), 0);
}
