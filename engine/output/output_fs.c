/* Folders and atomic file writes for the results folder. */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <fnmatch.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/fault.h"
#include "base/error.h"
#include "engine/output/output.h"

dx_status dx_snapshot_index_write(const char *dir, int n, const int64_t *step, const double *time,
                                  const int *phase, const double *rld, const char (*label)[32],
                                  dx_error *err) {
  size_t cap = 64 + (size_t)n * 96, len = 0;
  char *buf = malloc(cap);
  if (!buf) return dx_error_set(err, DX_ERR_NOMEM, "out of memory");
  len += (size_t)snprintf(buf, cap, "k,step,time,phase,rld,label\n");
  for (int q = 0; q < n; q++)
    len += (size_t)snprintf(buf + len, cap - len, "%d,%lld,%.10g,%d,%.10g,%s\n", q,
                            (long long)step[q], time[q], phase[q], rld[q], label[q]);
  char path[1200];
  snprintf(path, sizeof path, "%s/snapshots", dir);
  dx_status st = dx_mkdirs(path, err);
  snprintf(path, sizeof path, "%s/snapshots/index.csv", dir);
  if (st == DX_OK) st = dx_write_atomic(path, buf, len, err);
  free(buf);
  return st;
}

dx_status dx_mkdirs(const char *path, dx_error *err) {
  char buf[1024];
  if (strlen(path) >= sizeof buf) return dx_error_set(err, DX_ERR_IO, "path too long: %s", path);
  strcpy(buf, path);
  for (char *p = buf + 1; ; p++) {
    if (*p == '/' || *p == 0) {
      char c = *p;
      *p = 0;
      if (mkdir(buf, 0777) != 0 && errno != EEXIST)
        return dx_error_set(err, DX_ERR_IO, "cannot create folder %s: %s", buf, strerror(errno));
      *p = c;
      if (!c) break;
    }
  }
  return DX_OK;
}

/* A reader never sees a half-written file: the text goes to path.tmp, is
 * flushed to disk, then renamed over path (rename is atomic on POSIX). */
dx_status dx_write_atomic(const char *path, const char *text, size_t n, dx_error *err) {
  char tmp[1100];
  snprintf(tmp, sizeof tmp, "%s.tmp", path);
  int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0666);
  if (fd < 0) return dx_error_set(err, DX_ERR_IO, "cannot write %s: %s", tmp, strerror(errno));
  size_t done = 0;
  while (done < n) {
    ssize_t w = dx_fault_fails("atomic-write") ? -1 : write(fd, text + done, n - done);
    if (w < 0) {
      int e = errno;
      close(fd);
      unlink(tmp);
      return dx_error_set(err, DX_ERR_IO, "cannot write %s: %s", tmp, strerror(e));
    }
    done += (size_t)w;
  }
  if (fsync(fd) != 0 || close(fd) != 0) {
    unlink(tmp);
    return dx_error_set(err, DX_ERR_IO, "cannot flush %s: %s", tmp, strerror(errno));
  }
  dx_fault_point("atomic-write");
  if (rename(tmp, path) != 0) {
    unlink(tmp);
    return dx_error_set(err, DX_ERR_IO, "cannot rename %s to %s: %s", tmp, path, strerror(errno));
  }
  return DX_OK;
}

/* The names a run writes in its results folder (docs/output-format.md,
 * "The results folder"): only these are ever cleared, so a file the user
 * put in the folder survives --force and a fresh start on --resume. */
static const char *const made_files[] = {"run.json", "series.csv", "gradation.csv", "breaks.csv",
                                         "run-args.json", "checkpoint-*.dxc",
                                         "checkpoint-*.dxc.part-*", "*.pvd", NULL};
/* particles_*.vtp also matches a rank's piece, particles_<k>_<r>.vtp */
static const char *const made_snapshots[] = {"particles_*.vtp",  "contacts_*.vtp",  "cracks_*.vtp",
                                             "particles_*.pvtp", "contacts_*.pvtp", "cracks_*.pvtp",
                                             "index.csv",        NULL};
static const char *const made_figures[] = {"*.png", "*.pdf", "*.svg", NULL};

/* name matches a pattern of list, or is such a name's .tmp (an
 * interrupted atomic write) */
static bool made_name(const char *name, const char *const *list) {
  char base[512];
  snprintf(base, sizeof base, "%s", name);
  size_t n = strlen(base);
  if (n > 4 && !strcmp(base + n - 4, ".tmp")) base[n - 4] = 0;
  for (int k = 0; list[k]; k++)
    if (fnmatch(list[k], base, 0) == 0) return true;
  return false;
}

dx_status dx_results_probe(const char *dir, dx_results_state *state, dx_error *err) {
  struct stat sb;
  *state = DX_RESULTS_ABSENT;
  if (stat(dir, &sb) != 0) {
    if (errno == ENOENT) return DX_OK;
    return dx_error_set(err, DX_ERR_IO, "cannot read the results folder %s: %s", dir, strerror(errno));
  }
  if (!S_ISDIR(sb.st_mode)) return dx_error_set(err, DX_ERR_IO, "results folder %s is not a folder", dir);
  DIR *d = opendir(dir);
  if (!d) return dx_error_set(err, DX_ERR_IO, "cannot read the results folder %s: %s", dir, strerror(errno));
  *state = DX_RESULTS_FREE;
  struct dirent *e;
  while ((e = readdir(d))) {
    /* the marks of a run: what a later run would overwrite or append to */
    if (!strcmp(e->d_name, "run.json") || !strcmp(e->d_name, "series.csv") ||
        !strcmp(e->d_name, "snapshots") || fnmatch("checkpoint-*.dxc", e->d_name, 0) == 0)
      *state = DX_RESULTS_HOLDS_RUN;
  }
  closedir(d);
  return DX_OK;
}

/* Removes the made entries of dir (one level, list) and, when sub, dir
 * itself if that left it empty. */
static dx_status clear_level(const char *dir, const char *const *list, bool sub, dx_error *err) {
  DIR *d = opendir(dir);
  if (!d) {
    if (errno == ENOENT) return DX_OK;
    return dx_error_set(err, DX_ERR_IO, "cannot read %s: %s", dir, strerror(errno));
  }
  dx_status st = DX_OK;
  struct dirent *e;
  char path[1400];
  while (st == DX_OK && (e = readdir(d))) {
    if (!made_name(e->d_name, list)) continue;
    snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
    if (unlink(path) != 0 && errno != ENOENT)
      st = dx_error_set(err, DX_ERR_IO, "cannot remove %s: %s", path, strerror(errno));
  }
  closedir(d);
  /* a folder holding something of the user's stays, with that in it */
  if (st == DX_OK && sub && rmdir(dir) != 0 && errno != ENOENT && errno != ENOTEMPTY && errno != EEXIST)
    st = dx_error_set(err, DX_ERR_IO, "cannot remove %s: %s", dir, strerror(errno));
  return st;
}

dx_status dx_results_clear(const char *dir, dx_error *err) {
  char path[1200];
  DX_CHECK(clear_level(dir, made_files, false, err));
  snprintf(path, sizeof path, "%s/snapshots", dir);
  DX_CHECK(clear_level(path, made_snapshots, true, err));
  snprintf(path, sizeof path, "%s/figures", dir);
  return clear_level(path, made_figures, true, err);
}
