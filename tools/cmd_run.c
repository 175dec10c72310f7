/* dexfem run SCENE [--set k=v ...] [--out DIR] [--threads N] [--from CKPT]
 *                  [--quiet] [--profile] [--simd none|avx2|avx512] [--no-figures] */
#include <omp.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "commands.h"
#include "dexfem/dexfem.h"
/* the scene's threads and output.figures keys (what the CLI does beyond the
 * library: OpenMP threads and the figures) */
#include "engine/input/scene.h"

#ifndef DX_SOURCE_ROOT
#define DX_SOURCE_ROOT "."
#endif

/* Ctrl-C or a kill asks the run to stop cleanly (checkpoint, then exit):
 * dx_sim_request_stop is one lock-free atomic store, safe in a handler.  A
 * second signal ends the process at once. */
static dx_sim *volatile running_sim;
static volatile sig_atomic_t stop_requested;
static void on_signal(int sig) {
  if (stop_requested) {
    signal(sig, SIG_DFL);
    raise(sig);
  }
  stop_requested = 1;
  if (running_sim) dx_sim_request_stop(running_sim);
}

static void on_progress(void *user, const dx_progress *p) {
  (void)user;
  if (!strcmp(p->phase, "done")) {
    fprintf(stderr, "\r%-78s\r", "");
    return;
  }
  char eta[32] = "?";
  if (p->eta_s >= 0) snprintf(eta, sizeof eta, "%dm%02ds", (int)(p->eta_s / 60), (int)p->eta_s % 60);
  if (!strcmp(p->phase, "shearing"))
    fprintf(stderr, "\r%-12s RLD %5.2f %%  step %9lld  %8.0f steps/s  ETA %s   ", p->phase,
            100 * p->rld, (long long)p->step, p->steps_per_s, eta);
  else
    fprintf(stderr, "\r%-12s %5.1f %%  step %9lld  %8.0f steps/s  ETA %s   ", p->phase,
            100 * p->fraction, (long long)p->step, p->steps_per_s, eta);
  fflush(stderr);
}

static int usage(void) {
  fprintf(stderr,
          "usage: dexfem run SCENE [--set key.path=value ...] [--out DIR] [--threads N]\n"
          "                  [--from CHECKPOINT] [--quiet] [--profile] [--simd none|avx2|avx512]\n"
          "                  [--no-figures] [--resume]\n"
          "  --resume: continue an interrupted run in --out DIR from DIR/checkpoint-last.dxc\n");
  return 2;
}

static void print_profile(const char *dir) {
  /* run.json holds the profile; print it as a table */
  char cmd[1400];
  snprintf(cmd, sizeof cmd,
           "/usr/bin/python3 -c \"import json,sys; r=json.load(open('%s/run.json')); "
           "print('%%-12s %%10s %%10s %%7s' %% ('stage','seconds','calls','share')); "
           "[print('%%-12s %%10.3f %%10d %%6.1f%%%%' %% (s['name'],s['seconds'],s['calls'],100*s['share'])) for s in r['stages']]\" >&2",
           dir);
  if (system(cmd) != 0) fprintf(stderr, "dexfem: (profile table needs /usr/bin/python3; see %s/run.json)\n", dir);
}

int dx_cmd_run(int argc, char **argv) {
  const char *scene_path = NULL, *out = NULL, *from = NULL, *simd = NULL;
  const char **sets = calloc((size_t)argc + 1, sizeof *sets);
  int nsets = 0, threads = 0, quiet = 0, profile = 0, figures = 1, resume = 0;
  for (int k = 0; k < argc; k++) {
    const char *a = argv[k];
    if (!strcmp(a, "--set") && k + 1 < argc) sets[nsets++] = argv[++k];
    else if (!strncmp(a, "--set=", 6)) sets[nsets++] = a + 6;
    else if (!strcmp(a, "--out") && k + 1 < argc) out = argv[++k];
    else if (!strcmp(a, "--from") && k + 1 < argc) from = argv[++k];
    else if (!strcmp(a, "--threads") && k + 1 < argc) threads = atoi(argv[++k]);
    else if (!strcmp(a, "--simd") && k + 1 < argc) simd = argv[++k];
    else if (!strcmp(a, "--quiet")) quiet = 1;
    else if (!strcmp(a, "--profile")) profile = 1;
    else if (!strcmp(a, "--no-figures")) figures = 0;
    else if (!strcmp(a, "--resume")) resume = 1;
    else if (a[0] == '-') {
      fprintf(stderr, "dexfem run: unknown option '%s'\n", a);
      free(sets);
      return usage();
    } else if (!scene_path) scene_path = a;
    else {
      fprintf(stderr, "dexfem run: unexpected argument '%s'\n", a);
      free(sets);
      return usage();
    }
  }
  if (!scene_path) {
    free(sets);
    return usage();
  }
  dx_error err = {0};
  if (simd) {
    dx_simd_level lvl = !strcmp(simd, "none") ? DX_SIMD_NONE
                        : !strcmp(simd, "avx2") ? DX_SIMD_AVX2
                        : !strcmp(simd, "avx512") ? DX_SIMD_AVX512 : DX_SIMD_AUTO;
    if (dx_simd_set(lvl, &err) != DX_OK) {
      fprintf(stderr, "dexfem run: %s\n", err.message);
      free(sets);
      return 2;
    }
  }
  dx_scene *scene = NULL;
  if (dx_scene_load(scene_path, sets, nsets, &scene, &err) != DX_OK) {
    fprintf(stderr, "dexfem run: %s\n", err.message);
    free(sets);
    return 1;
  }
  free(sets);
  if (threads > 0) omp_set_num_threads(threads);
  else if (scene->threads > 0) omp_set_num_threads(scene->threads);
  /* the command line goes to run.json */
  char cmdline[2048];
  size_t len = (size_t)snprintf(cmdline, sizeof cmdline, "dexfem run");
  for (int k = 0; k < argc && len < sizeof cmdline - 1; k++)
    len += (size_t)snprintf(cmdline + len, sizeof cmdline - len, " %s", argv[k]);
  if (resume && from) {
    fprintf(stderr, "dexfem run: --resume and --from exclude each other\n");
    dx_scene_destroy(scene);
    return 2;
  }
  dx_run_options opt = {.out_dir = out, .from = from, .progress = quiet ? NULL : on_progress,
                        .progress_interval = 1.0, .command_line = cmdline, .resume = resume};
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  dx_sim *sim = NULL;
  dx_run_summary sum = {0};
  dx_status st = dx_sim_create(scene, &sim, &err);
  if (st == DX_OK) {
    running_sim = sim;
    /* a signal while the sample was being built */
    if (stop_requested) dx_sim_request_stop(sim);
    st = dx_sim_run_results(sim, &opt, &sum, &err);
    running_sim = NULL;
  }
  dx_sim_destroy(sim);
  if (st != DX_OK) {
    fprintf(stderr, "\ndexfem run: %s: %s\n", dx_status_name(st), err.message);
    dx_scene_destroy(scene);
    return 1;
  }
  if (!quiet)
    fprintf(stderr, "dexfem run: %lld steps in %.1f s (%.0f steps/s), %zu rows, %zu snapshots -> %s\n",
            (long long)sum.steps, sum.wall_s, sum.wall_s > 0 ? sum.steps / sum.wall_s : 0.0, sum.rows,
            sum.snapshots, sum.out_dir);
  if (profile) print_profile(sum.out_dir);
  if (figures && scene->output.figures) {
    const char *plot = getenv("DX_PLOT");
    char script[1200], cmd[2600];
    snprintf(script, sizeof script, "%s/tools/plot/dexfem_plot.py", plot ? plot : DX_SOURCE_ROOT);
    if (access("/usr/bin/python3", X_OK) == 0 && access(script, R_OK) == 0) {
      snprintf(cmd, sizeof cmd, "/usr/bin/python3 '%s' '%s' %s", script, sum.out_dir, quiet ? ">/dev/null 2>&1" : ">&2");
      if (system(cmd) != 0) fprintf(stderr, "dexfem run: drawing the figures failed (the results are complete)\n");
    } else if (!quiet) {
      fprintf(stderr, "dexfem run: figures skipped (needs /usr/bin/python3 with matplotlib and %s)\n", script);
    }
  }
  dx_scene_destroy(scene);
  return 0;
}
