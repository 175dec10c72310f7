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

static const char *series_figs[] = {"stress.png", "stress_ratio.png", "void_ratio.png", "friction_angles.png",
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

/* one temporary folder with synthetic runs, made once: BE, BD, a BD run cut
 * at 6 % RLD (short) and a run without a shear box (free) */
static const char *synthetic(void) {
  if (tmp[0]) return tmp;
  snprintf(tmp, sizeof tmp, "/tmp/dexfem_plot_XXXXXX");
  if (!mkdtemp(tmp)) {
    tmp[0] = 0;
    return NULL;
  }
  atexit(cleanup);
  if (run(PY " tools/plot/make_synthetic.py '%s/be' --variant be --seed 3 2>/dev/null%s", tmp, "") ||
      run(PY " tools/plot/make_synthetic.py '%s/bd' --variant bd --seed 2 2>/dev/null%s", tmp, "") ||
      run(PY " tools/plot/make_synthetic.py '%s/short' --variant bd --seed 4 --rld-end 0.06 2>/dev/null%s",
          tmp, "") ||
      run(PY " tools/plot/make_synthetic.py '%s/free' --variant free --seed 5 2>/dev/null%s", tmp, ""))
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
  snprintf(cmd, sizeof cmd, PY " tools/plot/compare.py '%s/%s' '%s/be' --labels BD BE > '%s/%s' 2>&1", d,
           bd_name, d, d, md);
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
           "rm -rf '%s/cut' && cp -r '%s/bd' '%s/cut' && awk -F, 'NR == 1 || $4 <= 0.1' '%s/bd/series.csv' "
           "> '%s/cut/series.csv'", d, d, d, d, d);
  DX_EXPECT_INT(run("%s%s", cmd, ""), 0);
  expect_compare(d, "cut", "cut.md",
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

/* A snapshot over MPI ranks is a .pvtp naming one piece a rank: the
 * synthetic particles_1.vtp split into two pieces (odd and even cells)
 * reads back through tools/plot/vtp.py as the pieces in order, the plots
 * find it (snapshot_path), check_vtk.py passes it and fails a .pvtp that
 * names a piece twice (every particle in two pieces) or one not there. */
DX_TEST(vtp_py_and_check_vtk_read_a_pvtp_as_its_pieces) {
  if (!have_python()) return;
  const char *d = synthetic();
  if (!d) return;
  char py[600];
  snprintf(py, sizeof py, "%s/pvtp_split.py", d);
  FILE *f = fopen(py, "w");
  DX_EXPECT(f != NULL);
  if (!f) return;
  fputs("import os, sys\n"
        "import numpy as np\n"
        "sys.path.insert(0, 'tools/plot')\n"
        "import vtp\n"
        "run = sys.argv[1]\n"
        "s = os.path.join(run, 'snapshots')\n"
        "whole = vtp.read(os.path.join(s, 'particles_1.vtp'))\n"
        "types = {'id': 'Int32', 'parent': 'Int32', 'wall': 'UInt8', 'cracked': 'UInt8', 'broken': 'UInt8'}\n"
        "order = []\n"
        "for r in range(2):\n"
        "    cells = list(range(r, whole.ncells, 2))\n"
        "    order += cells\n"
        "    pts, polys = [], []\n"
        "    for c in cells:\n"
        "        polys.append(list(range(len(pts), len(pts) + len(whole.polys[c]))))\n"
        "        pts += [whole.points[q] for q in whole.polys[c]]\n"
        "    data = [(n, types.get(n, 'Float64'), 1 if a.ndim == 1 else a.shape[1], a[cells])\n"
        "            for n, a in whole.cell_data.items()]\n"
        "    vtp.write(os.path.join(s, f'particles_1_{r}.vtp'), np.array(pts), polys, 'Polys', data)\n"
        "def pvtp(name, sources):\n"
        "    with open(os.path.join(s, name), 'w') as f:\n"
        "        f.write('<?xml version=\"1.0\"?>\\n<VTKFile type=\"PPolyData\" version=\"0.1\">\\n<PPolyData>\\n'\n"
        "                '<PPoints><PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/></PPoints>\\n<PCellData>\\n')\n"
        "        for n, t, c, _ in data:\n"
        "            f.write(f'<PDataArray type=\"{t}\" Name=\"{n}\" NumberOfComponents=\"{c}\"/>\\n')\n"
        "        f.write('</PCellData>\\n' + ''.join(f'<Piece Source=\"{x}\"/>\\n' for x in sources) + '</PPolyData>\\n</VTKFile>\\n')\n"
        "os.rename(os.path.join(s, 'particles_1.vtp'), os.path.join(run, 'particles_1.vtp.whole'))\n"
        "pvtp('particles_1.pvtp', ['particles_1_0.vtp', 'particles_1_1.vtp'])\n"
        "pd = vtp.read(vtp.snapshot_path(run, 'particles', 1))\n"
        "assert vtp.snapshot_path(run, 'particles', 1).endswith('.pvtp')\n"
        "assert pd.ncells == whole.ncells, (pd.ncells, whole.ncells)\n"
        "for k, a in whole.cell_data.items():\n"
        "    assert np.array_equal(pd.cell_data[k], a[order]), k\n"
        "for q, c in enumerate(order):\n"
        "    assert np.array_equal(pd.points[pd.polys[q]], whole.points[whole.polys[c]]), q\n"
        "pvtp('twice.pvtp', ['particles_1_0.vtp', 'particles_1_0.vtp'])\n"
        "pvtp('missing.pvtp', ['particles_1_0.vtp', 'particles_1_7.vtp'])\n"
        "pvd = os.path.join(run, 'particles.pvd')\n"
        "t = open(pvd).read()\n"
        "assert 'snapshots/particles_1.vtp' in t\n"
        "open(pvd, 'w').write(t.replace('snapshots/particles_1.vtp', 'snapshots/particles_1.pvtp'))\n"
        "print('pvtp ok')\n",
        f);
  fclose(f);
  DX_EXPECT_INT(run("rm -rf '%s/pv'%s", d, ""), 0);
  DX_EXPECT_INT(run("cp -r '%s/be' '%s/pv'", d, d), 0);
  DX_EXPECT_INT(run(PY " '%s' '%s/pv' 2>&1", py, d), 0);
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/pv/snapshots/particles_1.pvtp' 2>/dev/null%s", d, ""), 0);
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/pv/snapshots/twice.pvtp' 2>/dev/null%s", d, ""), 1);
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/pv/snapshots/missing.pvtp' 2>/dev/null%s", d, ""), 1);
  /* the folder as a whole, its collection naming the .pvtp */
  DX_EXPECT_INT(run("rm -f '%s/pv/snapshots/twice.pvtp' '%s/pv/snapshots/missing.pvtp'", d, d), 0);
  DX_EXPECT_INT(run(PY " tools/plot/check_vtk.py '%s/pv' 2>/dev/null%s", d, ""), 0);
}

/* true when file d/name has a line containing text (grep -F) */
static int has_line(const char *d, const char *name, const char *text) {
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "grep -qF -- '%s' '%s/%s'", text, d, name);
  return run("%s%s", cmd, "") == 0;
}

/* compare.py on N runs: each run's own marks (the short one stops at 6 %:
 * no 9 % or 18 % cell of its own, and never its 6 % values in their place),
 * breakage rows only with a breakable run and "n/a" for the others, the run
 * without a shear box in a table over time. */
DX_TEST(compare_any_runs_reports_what_each_reached) {
  if (!have_python()) return;
  const char *d = synthetic();
  if (!d) return;
  char cmd[1024];
  snprintf(cmd, sizeof cmd,
           PY " tools/plot/compare.py '%s/bd' '%s/short' '%s/free' --labels BD short free > '%s/three.md'",
           d, d, d, d);
  DX_EXPECT_INT(run("%s%s", cmd, ""), 0);
  DX_EXPECT(has_line(d, "three.md", "| quantity | BD | short |"));
  DX_EXPECT(has_line(d, "three.md", "| 4 % | short |"));
  DX_EXPECT(has_line(d, "three.md", "| 6 % (end) | short |"));
  DX_EXPECT(has_line(d, "three.md", "| 9 % | BD |"));
  DX_EXPECT_MSG(!has_line(d, "three.md", "| 9 % | short |"), "short has a 9 %% row");
  DX_EXPECT(has_line(d, "three.md", "| short | 32 | 250 | — | 215 | 191 | — | 300 | 191 | — |"));
  DX_EXPECT(has_line(d, "three.md", "| RLD at the end, % | 18 | 6 |"));
  DX_EXPECT_MSG(!has_line(d, "three.md", "Cr %"), "breakage rows without a breakable run");
  DX_EXPECT(has_line(d, "three.md", "Runs without a shear box"));
  DX_EXPECT(has_line(d, "three.md", "| free | 59000 | 2.95 |"));
  /* with BE: its rows, and n/a for the others */
  snprintf(cmd, sizeof cmd,
           PY " tools/plot/compare.py '%s/bd' '%s/be' '%s/short' --labels BD BE short > '%s/withbe.md'",
           d, d, d, d);
  DX_EXPECT_INT(run("%s%s", cmd, ""), 0);
  DX_EXPECT(has_line(d, "withbe.md", "| Cr % at 4 % RLD | n/a |"));
  snprintf(cmd, sizeof cmd, "grep '^| 4 %% | BD |' '%s/withbe.md' | grep -qF '| n/a | n/a |'%s", d, "");
  DX_EXPECT_MSG(run("%s%s", cmd, "") == 0, "the BD row along the test has no n/a Cr %%, Br %%");
  snprintf(cmd, sizeof cmd, "grep '^| 4 %% | BE |' '%s/withbe.md' | grep -qF 'n/a'%s", d, "");
  DX_EXPECT_MSG(run("%s%s", cmd, "") != 0, "the BE row along the test has an n/a");
  DX_EXPECT(has_line(d, "withbe.md", "BE fragments per third"));
  DX_EXPECT_MSG(!has_line(d, "withbe.md", "BD fragments per third"), "fragments of a BD run");
  /* labels must match the folders */
  snprintf(cmd, sizeof cmd, PY " tools/plot/compare.py '%s/bd' '%s/be' --labels A 2>/dev/null%s", d, d, "");
  DX_EXPECT_INT(run("%s%s", cmd, ""), 2);
}

/* dexfem_plot.py on N runs: the shear figures of the shear runs, cracking
 * only with a breakable one, time figures for the free run; a free run alone
 * gets no RLD figure at all. */
/* a few figures of each kind (all of them: the tests above) */
#define FEW "stress.png void_ratio.png profile_x.png cracking.png assembly.png time_series.png"

DX_TEST(plot_any_runs_shear_and_free) {
  if (!have_python()) return;
  const char *d = synthetic();
  if (!d) return;
  char cmd[1024];
  snprintf(cmd, sizeof cmd,
           PY " tools/plot/dexfem_plot.py '%s/bd' '%s/short' '%s/free' --labels BD short free "
           "--out '%s/three' --only " FEW " 2>'%s/three.log'",
           d, d, d, d, d);
  DX_EXPECT_INT(run("%s%s", cmd, ""), 0);
  char figs[512];
  snprintf(figs, sizeof figs, "%s/three", d);
  const char *drawn[] = {"stress.png", "void_ratio.png", "profile_x.png", "assembly.png",
                         "time_series.png"};
  expect_figures(figs, drawn, sizeof drawn / sizeof drawn[0]);
  DX_EXPECT_MSG(png_size(figs, "cracking.png") < 0, "cracking.png without a breakable run");
  DX_EXPECT(has_line(d, "three.log", "skipped cracking.png: no shear run with breakage"));
  snprintf(cmd, sizeof cmd, PY " tools/plot/dexfem_plot.py '%s/free' --out '%s/freeonly' --only " FEW
           " 2>'%s/free.log'",
           d, d, d);
  DX_EXPECT_INT(run("%s%s", cmd, ""), 0);
  snprintf(figs, sizeof figs, "%s/freeonly", d);
  const char *free_drawn[] = {"time_series.png", "assembly.png"};
  expect_figures(figs, free_drawn, 2);
  const char *not_drawn[] = {"stress.png", "void_ratio.png", "profile_x.png", "cracking.png"};
  for (size_t k = 0; k < 4; k++)
    DX_EXPECT_MSG(png_size(figs, not_drawn[k]) < 0, "%s drawn for a free run", not_drawn[k]);
  DX_EXPECT(has_line(d, "free.log", "skipped stress.png: no run with a shear box"));
}
