/* Folders and atomic file writes for the results folder. */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "base/fault.h"
#include "base/error.h"
#include "engine/output/output.h"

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
