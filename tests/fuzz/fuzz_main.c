/* Driver of the fuzz targets (docs/fuzzing.md).
 *
 *   fuzz_replay TARGET PATH...   runs TARGET on every file named, a folder
 *                                standing for the files in it (the corpus
 *                                replay of test fuzz_corpus);
 *   fuzz_replay all CORPUS       every target on CORPUS/TARGET/ (the test);
 *   fuzz_replay make-checkpoint WHICH STEPS OUT   writes a checkpoint seed;
 *   fuzz_replay TARGET           built with afl-cc (tools/fuzz.sh): runs
 *                                AFL++'s inputs in persistent mode.
 *
 * Exit status 0 when every input ran (a crash or a sanitizer report ends
 * the process before), 2 on a usage or I/O error. */
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "fuzz.h"

typedef int (*target_fn)(const uint8_t *, size_t);
static const struct {
  const char *name;
  target_fn fn;
} targets[] = {{"scene", dx_fuzz_scene},
               {"sif", dx_fuzz_sif},
               {"brazilian", dx_fuzz_brazilian},
               {"checkpoint", dx_fuzz_checkpoint},
               {"pairs", dx_fuzz_pairs}};

/* An input larger than this is cut: the seeds are below 64 KB and AFL is
 * run with -G below it too, so only a hand-made file can be longer. */
#define FUZZ_MAX_INPUT (1u << 20)

static double now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int run_file(target_fn fn, const char *path, int *count, double *slowest, char *slow_name) {
  FILE *f = fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "fuzz_replay: cannot open %s\n", path);
    return 2;
  }
  uint8_t *buf = malloc(FUZZ_MAX_INPUT);
  if (!buf) {
    fclose(f);
    return 2;
  }
  size_t n = fread(buf, 1, FUZZ_MAX_INPUT, f);
  fclose(f);
  double t0 = now();
  fn(buf, n);
  double dt = now() - t0;
  free(buf);
  (*count)++;
  if (dt > *slowest) {
    *slowest = dt;
    snprintf(slow_name, 1024, "%s", path);
  }
  return 0;
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(char *const *)a, *(char *const *)b);
}

/* A folder's regular files in name order (the replay's order is fixed). */
static int run_dir(target_fn fn, const char *dir, int *count, double *slowest, char *slow_name) {
  DIR *d = opendir(dir);
  if (!d) {
    fprintf(stderr, "fuzz_replay: cannot open folder %s\n", dir);
    return 2;
  }
  char **names = NULL;
  size_t nn = 0, cap = 0;
  struct dirent *de;
  int rc = 0;
  while ((de = readdir(d))) {
    if (de->d_name[0] == '.') continue;
    if (nn == cap) {
      cap = cap ? 2 * cap : 64;
      char **q = realloc(names, cap * sizeof *q);
      if (!q) {
        rc = 2;
        break;
      }
      names = q;
    }
    size_t len = strlen(dir) + strlen(de->d_name) + 2;
    if (!(names[nn] = malloc(len))) {
      rc = 2;
      break;
    }
    snprintf(names[nn++], len, "%s/%s", dir, de->d_name);
  }
  closedir(d);
  if (nn) qsort(names, nn, sizeof *names, cmp_str);
  for (size_t k = 0; k < nn; k++) {
    struct stat st;
    if (rc == 0 && stat(names[k], &st) == 0 && S_ISREG(st.st_mode))
      rc = run_file(fn, names[k], count, slowest, slow_name);
    free(names[k]);
  }
  free(names);
  return rc;
}

#ifdef __AFL_FUZZ_TESTCASE_LEN
__AFL_FUZZ_INIT();
#endif

int main(int argc, char **argv) {
  /* one thread: a fuzzed scene may not start a thread pool per input, and
   * AFL's fork server must fork a process without threads */
  setenv("OMP_NUM_THREADS", "1", 0);
  if (argc == 5 && strcmp(argv[1], "make-checkpoint") == 0)
    return dx_fuzz_make_checkpoint(atoi(argv[2]) % DX_FUZZ_NCKPT_SCENES, atol(argv[3]), argv[4]) ? 2 : 0;
  if (argc == 3 && strcmp(argv[1], "all") == 0) {
    int rc = 0;
    for (size_t k = 0; k < sizeof targets / sizeof targets[0]; k++) {
      int count = 0;
      double slowest = 0, t0 = now();
      static char slow_name[1024];
      char dir[4096];
      snprintf(dir, sizeof dir, "%s/%s", argv[2], targets[k].name);
      int r = run_dir(targets[k].fn, dir, &count, &slowest, slow_name);
      printf("%s: %d inputs in %.2f s, slowest %.3f s (%s)\n", targets[k].name, count, now() - t0,
             slowest, slow_name[0] ? slow_name : "-");
      /* an empty folder would make the test pass without replaying anything */
      if (r == 0 && count == 0) {
        fprintf(stderr, "fuzz_replay: no input in %s\n", dir);
        r = 2;
      }
      if (r) rc = r;
    }
    return rc;
  }
  target_fn fn = NULL;
  for (size_t k = 0; argc > 1 && k < sizeof targets / sizeof targets[0]; k++)
    if (strcmp(argv[1], targets[k].name) == 0) fn = targets[k].fn;
  if (!fn) {
    fprintf(stderr, "usage: fuzz_replay scene|sif|brazilian|checkpoint|pairs [FILE|FOLDER...]\n");
    return 2;
  }
#ifdef __AFL_FUZZ_TESTCASE_LEN
  if (argc == 2) {
    __AFL_INIT();
    const uint8_t *buf = __AFL_FUZZ_TESTCASE_BUF;
    while (__AFL_LOOP(10000)) fn(buf, (size_t)__AFL_FUZZ_TESTCASE_LEN);
    return 0;
  }
#endif
  int count = 0, rc = 0;
  double slowest = 0, t0 = now();
  static char slow_name[1024];
  for (int k = 2; k < argc && rc == 0; k++) {
    struct stat st;
    if (stat(argv[k], &st) != 0) {
      fprintf(stderr, "fuzz_replay: %s: no such file or folder\n", argv[k]);
      rc = 2;
    } else if (S_ISDIR(st.st_mode)) {
      rc = run_dir(fn, argv[k], &count, &slowest, slow_name);
    } else {
      rc = run_file(fn, argv[k], &count, &slowest, slow_name);
    }
  }
  printf("%s: %d inputs in %.2f s, slowest %.3f s (%s)\n", argv[1], count, now() - t0, slowest,
         slow_name[0] ? slow_name : "-");
  return rc;
}
