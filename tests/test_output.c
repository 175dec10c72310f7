/* The run driver and its results folder, end to end: a small free run
 * writes series.csv, snapshots, collections, gradation.csv and run.json;
 * the VTK files read back with an independent XML parser and carry the
 * run's numbers; a failing run leaves no run.json. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "engine/sim/run.h"
#include "engine/input/scene.h"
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
