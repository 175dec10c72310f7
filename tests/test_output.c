/* The run driver and its results folder, end to end: a small free run
 * writes series.csv, snapshots, collections, gradation.csv and run.json;
 * the VTK files read back with an independent XML parser and carry the
 * run's numbers; a failing run leaves no run.json. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "engine/sim/checkpoint.h"
#include "engine/sim/run.h"
#include "engine/input/scene.h"
#include "engine/output/output.h"
#include "harness.h"

static long file_size(const char *path) {
  struct stat st;
  return stat(path, &st) == 0 ? (long)st.st_size : -1;
}

static int count_lines(const char *path) {
  FILE *f = fopen(path, "r");
  if (!f) return -1;
  int n = 0, c;
  while ((c = fgetc(f)) != EOF) n += c == '\n';
  fclose(f);
  return n;
}

static char dir[256];

static dx_status run_scene(const char *path, const char **sets, int nsets, dx_error *e) {
  dx_scene *s = NULL;
  dx_status st = dx_scene_load(path, sets, nsets, &s, e);
  if (st != DX_OK) return st;
  dx_run_options opt = {.out_dir = dir, .progress_interval = 1.0, .command_line = "test"};
  dx_run_summary sum;
  st = dx_run(s, &opt, &sum, e);
  dx_scene_destroy(s);
  return st;
}

DX_TEST(free_run_writes_a_complete_results_folder) {
  snprintf(dir, sizeof dir, "/tmp/dexfem-test-output-%d", (int)getpid());
  const char *sets[] = {"time.duration=0.5", "output.interval=500", "output.snapshot_interval=1000"};
  dx_error e = {0};
  dx_status st = run_scene("scenes/examples/falling-box.json", sets, 3, &e);
  DX_EXPECT_MSG(st == DX_OK, "%s", e.message);
  char p[512];
  const char *files[] = {"series.csv", "run.json", "gradation.csv", "particles.pvd", "contacts.pvd",
                         "snapshots/index.csv", "snapshots/particles_0.vtp", "snapshots/contacts_0.vtp"};
  for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
    snprintf(p, sizeof p, "%s/%s", dir, files[k]);
    DX_EXPECT_MSG(file_size(p) > 0, "%s missing or empty", p);
  }
  /* rows: header + step 0 + every 500 steps + the last */
  snprintf(p, sizeof p, "%s/series.csv", dir);
  FILE *f = fopen(p, "r");
  char header[4096] = "";
  if (f && fgets(header, sizeof header, f)) {
    int commas = 0;
    for (char *c = header; *c; c++) commas += *c == ',';
    DX_EXPECT_INT(commas + 1, dx_series_ncolumns());
  }
  if (f) fclose(f);
  DX_EXPECT(count_lines(p) >= 3);
  /* the VTK files, read back by the independent checker */
  if (access("/usr/bin/python3", X_OK) == 0) {
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "/usr/bin/python3 tools/plot/check_vtk.py %s", dir);
    DX_EXPECT_MSG(system(cmd) == 0, "check_vtk.py found problems in %s", dir);
    /* and their numbers are the run's: 9 particles + 3 walls, ids 0..11 */
    snprintf(cmd, sizeof cmd,
             "/usr/bin/python3 -c \"import xml.etree.ElementTree as E,sys; r=E.parse('%s/snapshots/particles_0.vtp').getroot();"
             "pc=r.find('.//Piece'); a={d.get('Name'):d.text.split() for d in r.iter('DataArray')};"
             "sys.exit(0 if pc.get('NumberOfPolys')=='12' and a['id']==[str(k) for k in range(12)] and a['wall'].count('1')==3 else 1)\"",
             dir);
    DX_EXPECT_MSG(system(cmd) == 0, "particles_0.vtp does not hold the scene's 12 bodies");
    /* the figure command on this real folder (no shear box: no figure
     * against RLD, time_series.png instead; a snapshot without contacts must
     * not break it) */
    if (system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") == 0) {
      snprintf(cmd, sizeof cmd, "/usr/bin/python3 tools/plot/dexfem_plot.py %s >/dev/null 2>&1", dir);
      DX_EXPECT_MSG(system(cmd) == 0, "the figure command failed on %s", dir);
      const char *png[] = {"assembly.png", "force_chains.png", "time_series.png",
                           "displacement_x.png", "gradation.png"};
      for (size_t k = 0; k < sizeof png / sizeof png[0]; k++) {
        snprintf(p, sizeof p, "%s/figures/%s", dir, png[k]);
        DX_EXPECT_MSG(file_size(p) > 5000, "%s missing or empty", p);
      }
      snprintf(p, sizeof p, "%s/figures/stress.png", dir);
      DX_EXPECT_MSG(file_size(p) <= 0, "%s drawn for a run without a shear box", p);
    }
  } else {
    fprintf(stderr, "  (no /usr/bin/python3: VTK read-back skipped)\n");
  }
  snprintf(p, sizeof p, "rm -rf %s", dir);
  if (system(p) != 0) fprintf(stderr, "  could not remove %s\n", dir);
}

DX_TEST(failing_run_leaves_no_run_json) {
  snprintf(dir, sizeof dir, "/tmp/dexfem-test-fail-%d", (int)getpid());
  /* a time step far beyond stability: the state blows up, the run must stop
   * with a numerical error naming a particle, and not look complete */
  const char *sets[] = {"time.dt=0.05", "time.duration=100", "gravity=[0,-1000]"};
  dx_error e = {0};
  dx_status st = run_scene("scenes/examples/falling-box.json", sets, 3, &e);
  DX_EXPECT_INT(st, DX_ERR_NUMERIC);
  DX_EXPECT_MSG(strstr(e.message, "particle") && strstr(e.message, "unstable"), "message: %s", e.message);
  char p[512];
  snprintf(p, sizeof p, "%s/run.json", dir);
  DX_EXPECT_MSG(file_size(p) < 0, "%s exists after a failed run", p);
  snprintf(p, sizeof p, "rm -rf %s", dir);
  if (system(p) != 0) fprintf(stderr, "  could not remove %s\n", dir);
}

DX_TEST(bad_scene_is_refused_before_any_output) {
  snprintf(dir, sizeof dir, "/tmp/dexfem-test-bad-%d", (int)getpid());
  const char *sets[] = {"materials[0].kn=-5"};
  dx_error e = {0};
  DX_EXPECT_INT(run_scene("scenes/examples/falling-box.json", sets, 1, &e), DX_ERR_SCENE);
  DX_EXPECT_MSG(strstr(e.message, "kn") != NULL, "message: %s", e.message);
  DX_EXPECT(file_size(dir) < 0);
}

/* Stops the run once it reaches step `stop_at` (the progress callback is
 * called every step with progress_interval 0). */
static volatile int stop_flag;
static int64_t stop_at;
static void stopper(void *user, const dx_progress *p) {
  (void)user;
  if (p->step >= stop_at) stop_flag = 1;
}

static char *slurp(const char *path) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  char *b = malloc((size_t)n + 1);
  if (b && fread(b, 1, (size_t)n, f) != (size_t)n) n = 0;
  if (b) b[n] = 0;
  fclose(f);
  return b;
}

static dx_status run_opts(const char *dirname, const char **sets, int nsets, bool resume,
                          dx_progress_fn cb, dx_error *e) {
  dx_scene *s = NULL;
  dx_status st = dx_scene_load("scenes/examples/falling-box.json", sets, nsets, &s, e);
  if (st != DX_OK) return st;
  dx_run_options opt = {.out_dir = dirname, .progress = cb, .progress_interval = 0,
                        .command_line = "test", .resume = resume, .stop = &stop_flag};
  dx_run_summary sum;
  st = dx_run(s, &opt, &sum, e);
  dx_scene_destroy(s);
  return st;
}

DX_TEST(interrupted_run_resumes_to_the_same_result) {
  char a[200], b[200], p[512];
  snprintf(a, sizeof a, "/tmp/dexfem-test-straight-%d", (int)getpid());
  snprintf(b, sizeof b, "/tmp/dexfem-test-resumed-%d", (int)getpid());
  const char *sets[] = {"time.duration=0.6", "output.interval=200", "output.snapshot_interval=800",
                        "output.vtk=false"};
  dx_error e = {0};
  stop_flag = 0;
  DX_EXPECT_INT(run_opts(a, sets, 4, false, NULL, &e), DX_OK);
  /* stopped part way: DX_ERR_INTERRUPTED, a checkpoint, no run.json */
  stop_flag = 0;
  stop_at = 1234;
  DX_EXPECT_INT(run_opts(b, sets, 4, false, stopper, &e), DX_ERR_INTERRUPTED);
  DX_EXPECT_MSG(strstr(e.message, "--resume") != NULL, "message: %s", e.message);
  snprintf(p, sizeof p, "%s/run.json", b);
  DX_EXPECT(file_size(p) < 0);
  snprintf(p, sizeof p, "%s/checkpoint-last.dxc", b);
  DX_EXPECT(file_size(p) > 0);
  stop_flag = 0;
  DX_EXPECT_MSG(run_opts(b, sets, 4, true, NULL, &e) == DX_OK, "resume: %s", e.message);
  /* the same rows and the same final state as the run that never stopped */
  char pa[512], pb[512];
  snprintf(pa, sizeof pa, "%s/series.csv", a);
  snprintf(pb, sizeof pb, "%s/series.csv", b);
  char *sa = slurp(pa), *sb = slurp(pb);
  DX_EXPECT(sa && sb && strlen(sa) > 100);
  if (sa && sb) DX_EXPECT_MSG(strcmp(sa, sb) == 0, "series.csv differs after resume");
  free(sa), free(sb);
  snprintf(pa, sizeof pa, "%s/run.json", a);
  snprintf(pb, sizeof pb, "%s/run.json", b);
  sa = slurp(pa), sb = slurp(pb);
  const char *ha = sa ? strstr(sa, "state_hash") : NULL, *hb = sb ? strstr(sb, "state_hash") : NULL;
  DX_EXPECT(ha && hb);
  if (ha && hb) DX_EXPECT_MSG(strncmp(ha, hb, 40) == 0, "final state differs: %.40s vs %.40s", ha, hb);
  free(sa), free(sb);
  snprintf(p, sizeof p, "rm -rf %s %s", a, b);
  if (system(p) != 0) fprintf(stderr, "  could not remove the test folders\n");
}

/* ---- the results folder never loses data ------------------------------ */

static dx_status run_full(const char *dirname, const char *const *sets, int nsets, const char *from,
                          bool resume, bool force, dx_error *e) {
  dx_scene *s = NULL;
  dx_status st = dx_scene_load("scenes/examples/falling-box.json", sets, nsets, &s, e);
  if (st != DX_OK) return st;
  dx_run_options opt = {.out_dir = dirname, .from = from, .progress_interval = 1.0,
                        .command_line = resume ? "test-resume" : "test-start", .resume = resume,
                        .force = force, .scene_path = "scenes/examples/falling-box.json",
                        .sets = sets, .nsets = nsets};
  dx_run_summary sum;
  st = dx_run(s, &opt, &sum, e);
  dx_scene_destroy(s);
  return st;
}

static void write_text(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  if (!f) abort();
  fputs(text, f);
  fclose(f);
}

static void rm_rf(const char *d) {
  char p[600];
  snprintf(p, sizeof p, "rm -rf '%s'", d);
  if (system(p) != 0) fprintf(stderr, "  could not remove %s\n", d);
}

static const char *const short_run[] = {"time.duration=0.2", "output.interval=200",
                                        "output.snapshot_interval=400"};

DX_TEST(folder_with_another_run_is_refused_and_force_replaces_only_dexfem_files) {
  char d[200], p[512], q[512];
  snprintf(d, sizeof d, "/tmp/dexfem-test-refuse-%d", (int)getpid());
  rm_rf(d);
  dx_error e = {0};
  DX_EXPECT_MSG(run_full(d, short_run, 3, NULL, false, false, &e) == DX_OK, "%s", e.message);
  snprintf(p, sizeof p, "%s/series.csv", d);
  char *before = slurp(p);
  snprintf(q, sizeof q, "%s/notes.txt", d);
  write_text(q, "mine\n");
  snprintf(q, sizeof q, "%s/snapshots/mine.txt", d);
  write_text(q, "mine too\n");
  /* the files of a run over MPI ranks (a snapshot's pieces and .pvtp, one
   * cut short): dexfem's too */
  const char *made[] = {"particles_7.pvtp", "particles_7_0.vtp", "particles_7_1.vtp", "contacts_7.pvtp",
                        "contacts_7_1.vtp", "cracks_7.pvtp", "cracks_7_3.vtp", "particles_8.pvtp.tmp"};
  for (size_t m = 0; m < sizeof made / sizeof *made; m++) {
    snprintf(q, sizeof q, "%s/snapshots/%s", d, made[m]);
    write_text(q, "<VTKFile/>\n");
  }
  /* a second run into it: refused, naming the folder and the ways out, and
   * nothing changed */
  const char *other[] = {"time.duration=0.1", "output.interval=100"};
  DX_EXPECT_INT(run_full(d, other, 2, NULL, false, false, &e), DX_ERR_ARGUMENT);
  DX_EXPECT_MSG(strstr(e.message, d) && strstr(e.message, "--resume") && strstr(e.message, "--out") &&
                    strstr(e.message, "--force"),
                "message: %s", e.message);
  char *after = slurp(p);
  DX_EXPECT(before && after && !strcmp(before, after));
  free(after);
  snprintf(q, sizeof q, "%s/run.json", d);
  DX_EXPECT(file_size(q) > 0);
  /* --force: the old run's files go, the user's stay */
  DX_EXPECT_MSG(run_full(d, other, 2, NULL, false, true, &e) == DX_OK, "%s", e.message);
  after = slurp(p);
  DX_EXPECT(before && after && strcmp(before, after) != 0);
  free(before), free(after);
  snprintf(q, sizeof q, "%s/notes.txt", d);
  DX_EXPECT(file_size(q) == 5);
  snprintf(q, sizeof q, "%s/snapshots/mine.txt", d);
  DX_EXPECT(file_size(q) == 9);
  /* snapshots of the first run beyond the second's are gone (0.2 s vs 0.1 s) */
  snprintf(q, sizeof q, "%s/snapshots/particles_2.vtp", d);
  DX_EXPECT_MSG(file_size(q) < 0, "%s left from the replaced run", q);
  for (size_t m = 0; m < sizeof made / sizeof *made; m++) {
    snprintf(q, sizeof q, "%s/snapshots/%s", d, made[m]);
    DX_EXPECT_MSG(file_size(q) < 0, "%s left from the replaced run", q);
  }
  rm_rf(d);
}

/* Over MPI ranks a snapshot is a .pvtp naming one piece a rank
 * (tests/test_dist.c compares the pieces with one rank's files): the .pvtp
 * declares the pieces' arrays, replaces a .vtp of the same number (a resumed
 * run on ranks), and the collections name each snapshot's form. */
DX_TEST(pvtp_names_the_pieces_and_the_collections_each_snapshots_form) {
  char d[200], p[512];
  snprintf(d, sizeof d, "/tmp/dexfem-test-pvtp-%d", (int)getpid());
  rm_rf(d);
  dx_error e = {0};
  DX_EXPECT_MSG(run_full(d, short_run, 3, NULL, false, false, &e) == DX_OK, "%s", e.message);
  snprintf(p, sizeof p, "%s/snapshots/particles_1.vtp", d);
  DX_EXPECT(file_size(p) > 0);
  DX_EXPECT(!dx_vtk_pieces_of(d, 1));
  DX_EXPECT_MSG(dx_vtk_snapshot_pvtp(d, 1, 3, true, &e) == DX_OK, "%s", e.message);
  DX_EXPECT_MSG(file_size(p) < 0, "%s stayed beside its .pvtp", p);
  DX_EXPECT(dx_vtk_pieces_of(d, 1) && !dx_vtk_pieces_of(d, 0));
  snprintf(p, sizeof p, "%s/snapshots/particles_1.pvtp", d);
  char *t = slurp(p);
  DX_EXPECT(t && strstr(t, "<VTKFile type=\"PPolyData\"") &&
            strstr(t, "<PDataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\"/>") &&
            strstr(t, "<Piece Source=\"particles_1_0.vtp\"/>\n    <Piece Source=\"particles_1_1.vtp\"/>\n"
                      "    <Piece Source=\"particles_1_2.vtp\"/>\n  </PPolyData>"));
  /* every array of a one-rank particles file, declared as it is there */
  snprintf(p, sizeof p, "%s/snapshots/particles_0.vtp", d);
  char *v = slurp(p);
  int arrays = 0;
  for (const char *a = v ? strstr(v, "<CellData") : NULL; a && (a = strstr(a, "<DataArray type=\"")); a++) {
    char decl[200];
    const char *end = strstr(a, " format=");
    snprintf(decl, sizeof decl, "<PDataArray%.*s/>", end ? (int)(end - a - 10) : 0, a + 10);
    DX_EXPECT_MSG(t && strstr(t, decl), "the .pvtp lacks %s", decl);
    arrays++;
  }
  DX_EXPECT_INT(arrays, 10);
  free(v), free(t);
  snprintf(p, sizeof p, "%s/snapshots/cracks_1.pvtp", d);
  t = slurp(p);
  DX_EXPECT(t && strstr(t, "<PDataArray type=\"Int32\" Name=\"particle\" NumberOfComponents=\"1\"/>"));
  free(t);
  const double times[3] = {0, 0.5, 1};
  const bool pieces[3] = {false, true, false};
  DX_EXPECT_MSG(dx_vtk_collections(d, 3, times, pieces, false, &e) == DX_OK, "%s", e.message);
  snprintf(p, sizeof p, "%s/contacts.pvd", d);
  t = slurp(p);
  DX_EXPECT(t && strstr(t, "file=\"snapshots/contacts_0.vtp\"") &&
            strstr(t, "timestep=\"0.5\" part=\"0\" file=\"snapshots/contacts_1.pvtp\"") &&
            strstr(t, "file=\"snapshots/contacts_2.vtp\""));
  free(t);
  rm_rf(d);
}

DX_TEST(failed_start_changes_nothing_and_leaves_no_new_folder) {
  char d[200], n[200], p[512], bad[256];
  snprintf(d, sizeof d, "/tmp/dexfem-test-failstart-%d", (int)getpid());
  snprintf(n, sizeof n, "/tmp/dexfem-test-failnew-%d/deeper", (int)getpid());
  snprintf(bad, sizeof bad, "/tmp/dexfem-test-badckpt-%d.dxc", (int)getpid());
  rm_rf(d);
  write_text(bad, "not a checkpoint\n");
  dx_error e = {0};
  DX_EXPECT_MSG(run_full(d, short_run, 3, NULL, false, false, &e) == DX_OK, "%s", e.message);
  snprintf(p, sizeof p, "%s/series.csv", d);
  char *before = slurp(p);
  /* --force with a checkpoint that cannot be read: refused before the
   * folder is cleared */
  DX_EXPECT(run_full(d, short_run, 3, bad, false, true, &e) != DX_OK);
  char *after = slurp(p);
  DX_EXPECT_MSG(before && after && !strcmp(before, after), "series.csv changed by a failed start");
  free(before), free(after);
  snprintf(p, sizeof p, "%s/run.json", d);
  DX_EXPECT_MSG(file_size(p) > 0, "run.json removed by a failed start");
  /* into a new folder: none is left behind */
  DX_EXPECT(run_full(n, short_run, 3, bad, false, false, &e) != DX_OK);
  DX_EXPECT_MSG(file_size(n) < 0, "%s left by a failed start", n);
  n[strlen(n) - strlen("/deeper")] = 0;
  rm_rf(n);
  unlink(bad);
  rm_rf(d);
}

/* A run stopped before its first checkpoint (or never started) resumes
 * from the beginning, to the same result; a resumed run's run.json counts
 * every row of its series.csv and records both commands. */
DX_TEST(resume_without_checkpoint_starts_over_and_run_json_counts_all_rows) {
  char a[200], b[200], c[200], p[512];
  snprintf(a, sizeof a, "/tmp/dexfem-test-rs-a-%d", (int)getpid());
  snprintf(b, sizeof b, "/tmp/dexfem-test-rs-b-%d", (int)getpid());
  snprintf(c, sizeof c, "/tmp/dexfem-test-rs-c-%d", (int)getpid());
  rm_rf(a), rm_rf(b), rm_rf(c);
  const char *sets[] = {"time.duration=0.6", "output.interval=100", "output.snapshot_interval=800",
                        "output.vtk=false"};
  dx_error e = {0};
  DX_EXPECT_MSG(run_full(a, sets, 4, NULL, false, false, &e) == DX_OK, "%s", e.message);
  /* no folder at all */
  DX_EXPECT_MSG(run_full(b, sets, 4, NULL, true, false, &e) == DX_OK, "resume, no folder: %s", e.message);
  /* a folder with partial files and no checkpoint, plus a file of the user's */
  DX_EXPECT(system("true") == 0);
  char cmd[600];
  snprintf(cmd, sizeof cmd, "mkdir -p %s/snapshots", c);
  DX_EXPECT(system(cmd) == 0);
  snprintf(p, sizeof p, "%s/series.csv", c);
  write_text(p, "step,time\n0,0\n");
  snprintf(p, sizeof p, "%s/notes.txt", c);
  write_text(p, "mine\n");
  DX_EXPECT_MSG(run_full(c, sets, 4, NULL, true, false, &e) == DX_OK, "resume, partial: %s", e.message);
  DX_EXPECT(file_size(p) == 5);
  char pa[512], pb[512];
  snprintf(pa, sizeof pa, "%s/series.csv", a);
  char *sa = slurp(pa);
  for (int k = 0; k < 2; k++) {
    snprintf(pb, sizeof pb, "%s/series.csv", k ? c : b);
    char *sb = slurp(pb);
    DX_EXPECT_MSG(sa && sb && !strcmp(sa, sb), "%s differs from the straight run", pb);
    free(sb);
  }
  free(sa);
  /* stopped after a checkpoint and resumed: series_rows is the file's */
  rm_rf(b);
  stop_flag = 0;
  stop_at = 1950; /* past the first periodic checkpoint (20 rows of 100 steps), of 2029 */
  DX_EXPECT_INT(run_opts(b, sets, 4, false, stopper, &e), DX_ERR_INTERRUPTED);
  stop_flag = 0;
  DX_EXPECT_MSG(run_opts(b, sets, 4, true, NULL, &e) == DX_OK, "resume: %s", e.message);
  snprintf(pb, sizeof pb, "%s/series.csv", b);
  int rows = count_lines(pb) - 1;
  snprintf(pb, sizeof pb, "%s/run.json", b);
  char *j = slurp(pb);
  char want[64];
  snprintf(want, sizeof want, "\"series_rows\":\t%d,", rows);
  DX_EXPECT_MSG(j && strstr(j, want), "run.json has no %s", want);
  DX_EXPECT_MSG(j && strstr(j, "\"command\":\t\"test\"") && strstr(j, "\"resumed_by\":\t[\"test\"]"),
                "run.json: the command and resumed_by are not both recorded");
  free(j);
  rm_rf(a), rm_rf(b), rm_rf(c);
}

/* The progress fractions never decrease (the whole run's, and the phase's
 * within one phase) through a shear test's preparation. */
static int prog_bad, prog_last_phase = -1;
static double prog_last_f = -1, prog_last_pf = -1;
static char prog_name[32];
static void prog_check(void *user, const dx_progress *p) {
  (void)user;
  if (p->fraction < prog_last_f) prog_bad++;
  if (!strcmp(p->phase, prog_name) && p->phase_fraction < prog_last_pf) prog_bad++;
  snprintf(prog_name, sizeof prog_name, "%s", p->phase);
  prog_last_f = p->fraction, prog_last_pf = p->phase_fraction;
  (void)prog_last_phase;
}

DX_TEST(shear_run_progress_summary_top_wall_snapshot_times_and_restarts) {
  char d[200], p[512];
  snprintf(d, sizeof d, "/tmp/dexfem-test-prog-%d", (int)getpid());
  rm_rf(d);
  const char *ov[] = {"shear_box.rld_end=0.004"};
  dx_scene *s = NULL;
  dx_error e = {0};
  DX_EXPECT_MSG(dx_scene_load("scenes/direct-shear-small.json", ov, 1, &s, &e) == DX_OK, "%s", e.message);
  if (!s) return;
  dx_run_options opt = {.out_dir = d, .progress = prog_check, .progress_interval = 0};
  dx_run_summary sum;
  DX_EXPECT_MSG(dx_run(s, &opt, &sum, &e) == DX_OK, "%s", e.message);
  DX_EXPECT_MSG(prog_bad == 0, "%d progress reports went backwards", prog_bad);
  DX_EXPECT(sum.steps_run == sum.steps && sum.steps > 0);
  dx_scene_destroy(s);
  /* top_wall_dy: 0 at the rld-0 row (the last confinement row), the top
   * wall's rise while shearing; the middle band's s22 carries the vertical
   * load across the shear plane (vertical equilibrium of the upper part:
   * near sb_vertical, less what the side walls' friction takes) */
  snprintf(p, sizeof p, "%s/series.csv", d);
  FILE *f = fopen(p, "r");
  static char line[16384];
  int ncol = dx_series_ncolumns(), rows0 = 0, nshear = 0;
  int c_dy = -1, c_s22m = -1, c_phim = -1, c_sv = -1;
  for (int k = 0; k < ncol; k++) {
    if (!strcmp(dx_series_columns[k], "top_wall_dy")) c_dy = k;
    if (!strcmp(dx_series_columns[k], "s22_mid")) c_s22m = k;
    if (!strcmp(dx_series_columns[k], "phi_mid")) c_phim = k;
    if (!strcmp(dx_series_columns[k], "sb_vertical")) c_sv = k;
  }
  DX_EXPECT(c_dy >= 0 && c_s22m >= 0 && c_phim >= 0 && c_sv >= 0);
  double last_conf_dy = NAN, ratio_sum = 0;
  int nmid = 0, bad_phim = 0;
  if (f && fgets(line, sizeof line, f)) {
    char *lastc = strrchr(line, ',');
    DX_EXPECT_MSG(lastc && !strcmp(lastc + 1, "phi_mid\n"), "last column: %s", lastc ? lastc + 1 : "?");
    while (fgets(line, sizeof line, f)) {
      rows0++;
      double v[128];
      char *c = line;
      int k = 0;
      for (; c && k < 128; c = strchr(c, ','), c = c ? c + 1 : NULL, k++) v[k] = strtod(c, NULL);
      if (k < ncol) continue;
      if (v[2] == DX_PHASE_CONFINEMENT) last_conf_dy = v[c_dy];
      if (v[2] == DX_PHASE_SHEARING) {
        nshear++;
        DX_EXPECT(isfinite(v[c_dy]));
        if (isfinite(v[c_s22m]) && v[c_sv] > 0) ratio_sum += v[c_s22m] / v[c_sv], nmid++;
        bad_phim += !(v[c_phim] >= 0 && v[c_phim] < 90);
      }
    }
  }
  if (f) fclose(f);
  DX_EXPECT(nshear >= 3);
  DX_EXPECT_MSG(nmid == nshear && bad_phim == 0, "%d of %d shearing rows with a band stress, %d phi_mid out of range",
                nmid, nshear, bad_phim);
  DX_EXPECT_MSG(nmid && ratio_sum / nmid > 0.7 && ratio_sum / nmid < 1.3,
                "middle band s22 / sb_vertical %.3f over the shearing rows", nmid ? ratio_sum / nmid : NAN);
  fprintf(stderr, "  middle band s22 / sb_vertical: %.3f (mean of %d shearing rows)\n", nmid ? ratio_sum / nmid : NAN, nmid);
  DX_EXPECT_MSG(last_conf_dy == 0, "top_wall_dy at rld 0: %g", last_conf_dy);
  /* the summary block */
  snprintf(p, sizeof p, "%s/run.json", d);
  char *j = slurp(p);
  const char *keys[] = {"\"summary\"", "\"void_ratio_start_of_shearing\"", "\"void_ratio_min\"",
                        "\"void_ratio_end\"", "\"dilation_max_m\"", "\"top_wall_dy_end_m\"",
                        "\"phi_eq28_deg\"", "\"phi_boundary_deg\"", "\"tau_over_sigma_n\"",
                        "\"peak_rld\"", "\"residual\"", "\"fragments_alive\"", "\"fragments_created\"",
                        "\"cracked_pct\"", "\"broken_pct\"", "\"breaks\""};
  for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++)
    DX_EXPECT_MSG(j && strstr(j, keys[k]), "run.json has no %s", keys[k]);
  free(j);
  /* the collections' timesteps are simulation times: increasing */
  snprintf(p, sizeof p, "%s/particles.pvd", d);
  j = slurp(p);
  double prev = -1;
  int nts = 0;
  for (char *q = j ? strstr(j, "timestep=\"") : NULL; q; q = strstr(q + 1, "timestep=\"")) {
    double t = strtod(q + 10, NULL);
    DX_EXPECT_MSG(t > prev, "timestep %g after %g", t, prev);
    prev = t, nts++;
  }
  DX_EXPECT(nts >= 3);
  free(j);
  /* the finished run: a resume, and a start from its last checkpoint, are
   * refused and change nothing (stepping on would move the finished state
   * past shear_box.rld_end and overwrite the results) */
  char last[512], rj[512];
  snprintf(last, sizeof last, "%s/checkpoint-last.dxc", d);
  snprintf(rj, sizeof rj, "%s/run.json", d);
  DX_EXPECT(dx_scene_load("scenes/direct-shear-small.json", ov, 1, &s, &e) == DX_OK);
  /* its last checkpoint at the end itself (a run writes one every 20 rows:
   * at the end when the rows come out a multiple of 20): the same steps
   * through the simulation's API, to the end */
  dx_sim *fin = NULL;
  DX_EXPECT(dx_sim_create(s, &fin, &e) == DX_OK);
  DX_EXPECT_MSG(fin && dx_sim_run(fin, DX_RLD_END, &e) == DX_OK, "%s", e.message);
  DX_EXPECT_MSG(fin && dx_checkpoint_write(fin, last, &e) == DX_OK, "%s", e.message);
  dx_sim_destroy(fin);
  long nlast = file_size(last), nrj = file_size(rj);
  char *last0 = slurp(last), *rj0 = slurp(rj);
  DX_EXPECT_MSG(nlast > 0 && nrj > 0, "the finished run has no checkpoint-last.dxc or run.json");
  dx_run_options o3 = {.out_dir = d, .resume = true, .progress_interval = 1.0};
  DX_EXPECT_INT(dx_run(s, &o3, &sum, &e), DX_ERR_ARGUMENT);
  DX_EXPECT_MSG(strstr(e.message, "finished") && strstr(e.message, d), "message: %s", e.message);
  char *last1 = slurp(last), *rj1 = slurp(rj);
  DX_EXPECT_MSG(file_size(last) == nlast && last0 && last1 && !memcmp(last0, last1, (size_t)nlast) &&
                    file_size(rj) == nrj && rj0 && rj1 && !strcmp(rj0, rj1),
                "a refused resume changed the finished run's files");
  free(last1), free(rj1), free(last0), free(rj0);
  char d3[256];
  snprintf(d3, sizeof d3, "%s-past", d);
  rm_rf(d3);
  dx_run_options o4 = {.out_dir = d3, .from = last, .progress_interval = 1.0};
  DX_EXPECT_INT(dx_run(s, &o4, &sum, &e), DX_ERR_ARGUMENT);
  DX_EXPECT_MSG(strstr(e.message, last) && strstr(e.message, "checkpoint-confined.dxc"), "message: %s", e.message);
  DX_EXPECT_MSG(file_size(d3) < 0, "%s made by a refused start", d3);
  dx_scene_destroy(s);
  /* restarts with named changes, from this run's confined checkpoint */
  char ck[512], d2[256];
  snprintf(ck, sizeof ck, "%s/checkpoint-confined.dxc", d);
  snprintf(d2, sizeof d2, "%s-from", d);
  rm_rf(d2);
  /* a key outside the table: refused, naming it */
  const char *bad[] = {"shear_box.rld_end=0.004", "materials[0].kn=3e8"};
  DX_EXPECT(dx_scene_load("scenes/direct-shear-small.json", bad, 2, &s, &e) == DX_OK);
  dx_run_options o2 = {.out_dir = d2, .from = ck, .progress_interval = 1.0};
  DX_EXPECT_INT(dx_run(s, &o2, &sum, &e), DX_ERR_CHECKPOINT);
  DX_EXPECT_MSG(strstr(e.message, "materials[0].kn") && strstr(e.message, "shear_box.sigma_v"),
                "message: %s", e.message);
  DX_EXPECT_MSG(file_size(d2) < 0, "%s made by a refused start", d2);
  dx_scene_destroy(s);
  /* a new sigma_v: re-confined to it before shearing; the rld-0 row after
   * the re-confinement rows */
  const char *nsv[] = {"shear_box.rld_end=0.003", "shear_box.sigma_v=3e6"};
  DX_EXPECT(dx_scene_load("scenes/direct-shear-small.json", nsv, 2, &s, &e) == DX_OK);
  DX_EXPECT_MSG(dx_run(s, &o2, &sum, &e) == DX_OK, "--from with a new sigma_v: %s", e.message);
  dx_scene_destroy(s);
  snprintf(p, sizeof p, "%s/series.csv", d2);
  f = fopen(p, "r");
  int nconf = 0, nsh = 0, bad_order = 0;
  double sv_first = NAN;
  if (f && fgets(line, sizeof line, f)) {
    while (fgets(line, sizeof line, f)) {
      double v[12];
      char *c = line;
      for (int k = 0; k < 12 && c; k++, c = strchr(c, ','), c = c ? c + 1 : NULL) v[k] = strtod(c, NULL);
      if (v[2] == DX_PHASE_CONFINEMENT) nconf++, bad_order += nsh > 0;
      if (v[2] == DX_PHASE_SHEARING && nsh++ == 0) sv_first = v[8];
    }
  }
  if (f) fclose(f);
  DX_EXPECT_MSG(nconf >= 1 && nsh >= 2 && !bad_order, "rows: %d confinement, %d shearing", nconf, nsh);
  DX_EXPECT_MSG(fabs(sv_first / 3e6 - 1) < 0.05, "sb_vertical %g at the first shearing row, want 3e6", sv_first);
  snprintf(p, sizeof p, "%s/checkpoint-confined.dxc", d2);
  DX_EXPECT_MSG(file_size(p) > 0, "no confined checkpoint after the re-confinement");
  rm_rf(d2);
  /* the shearing phase's dissipation may differ from the confined sample's */
  const char *damp[] = {"shear_box.rld_end=0.002", "materials[0].damping=0.3", "materials[0].viscous=0.1"};
  DX_EXPECT(dx_scene_load("scenes/direct-shear-small.json", damp, 3, &s, &e) == DX_OK);
  DX_EXPECT_MSG(dx_run(s, &o2, &sum, &e) == DX_OK, "--from with another damping: %s", e.message);
  dx_scene_destroy(s);
  rm_rf(d2);
  rm_rf(d);
}

/* ---- the command's messages ------------------------------------------- */

static int run_cli(const char *args, char *out, size_t cap) { return dx_test_dexfem(out, cap, "%s", args); }

DX_TEST(cli_run_options_help_and_messages) {
  static char out[1 << 16];
  if (run_cli("run --help", out, sizeof out) < 0) {
    fprintf(stderr, "  (no DX_BUILD_DIR/dexfem: skipped)\n");
    return;
  }
  DX_EXPECT_INT(run_cli("run --help", out, sizeof out), 0);
  const char *opts[] = {"--set", "--out", "--threads", "--from", "--resume", "--force", "--quiet",
                        "--profile", "--simd", "--no-figures", "--help"};
  for (size_t k = 0; k < sizeof opts / sizeof opts[0]; k++)
    DX_EXPECT_MSG(strstr(out, opts[k]) != NULL, "dexfem run --help does not list %s", opts[k]);
  DX_EXPECT_INT(run_cli("help", out, sizeof out), 0);
  for (size_t k = 0; k < sizeof opts / sizeof opts[0]; k++)
    DX_EXPECT_MSG(strstr(out, opts[k]) != NULL, "dexfem help does not list %s", opts[k]);
  const char *cmds[] = {"sif", "brazilian", "contact", "bench"};
  for (size_t k = 0; k < sizeof cmds / sizeof cmds[0]; k++) {
    char a[64];
    snprintf(a, sizeof a, "%s --help", cmds[k]);
    DX_EXPECT_MSG(run_cli(a, out, sizeof out) == 0 && strstr(out, "usage:"), "dexfem %s: %s", a, out);
  }
  DX_EXPECT_INT(run_cli("run scenes/examples/falling-box.json --threads one", out, sizeof out), 2);
  DX_EXPECT_MSG(strstr(out, "--threads") && strstr(out, "positive integer"), "message: %s", out);
  DX_EXPECT_INT(run_cli("run scenes/examples/falling-box.json --threads 0", out, sizeof out), 2);
  /* an error line starts the output: no blank line before it */
  char d[200], a[512];
  snprintf(d, sizeof d, "/tmp/dexfem-test-cli-%d", (int)getpid());
  rm_rf(d);
  snprintf(a, sizeof a, "run scenes/examples/falling-box.json --quiet --no-figures --out %s "
                        "--set time.duration=0.05", d);
  DX_EXPECT_INT(run_cli(a, out, sizeof out), 0);
  DX_EXPECT_INT(run_cli(a, out, sizeof out), 1);
  DX_EXPECT_MSG(!strncmp(out, "dexfem run: ", 12) && strstr(out, "--force"), "output: '%s'", out);
  /* --resume with nothing given takes the recorded scene and overrides;
   * given other overrides, it names the key */
  snprintf(a, sizeof a, "run --resume --quiet --no-figures --out %s --set time.duration=0.07", d);
  DX_EXPECT_INT(run_cli(a, out, sizeof out), 2);
  DX_EXPECT_MSG(strstr(out, "time.duration") != NULL, "output: '%s'", out);
  /* the recorded overrides given again, no SCENE: the recorded scene is
   * used (and this finished run without a checkpoint is refused by name) */
  snprintf(a, sizeof a, "run --resume --quiet --no-figures --out %s --set time.duration=0.05", d);
  DX_EXPECT_INT(run_cli(a, out, sizeof out), 1);
  DX_EXPECT_MSG(strstr(out, "finished run") != NULL, "output: '%s'", out);
  rm_rf(d);
  snprintf(a, sizeof a, "run --resume --out %s --quiet --no-figures scenes/examples/falling-box.json "
                        "--set time.duration=0.05", d);
  DX_EXPECT_INT(run_cli(a, out, sizeof out), 0);
  DX_EXPECT_MSG(strstr(out, "no checkpoint yet") != NULL, "output: '%s'", out);
  rm_rf(d);
}
