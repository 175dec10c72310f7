/* The checkpoint container: header, checksum, sections, atomic write
 * (checkpoint_file.h). */
#include "engine/sim/checkpoint_file.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "base/fault.h"

_Static_assert(sizeof(dx_ckpt_header) == 80, "checkpoint header is 80 bytes");

uint64_t dx_ckpt_fnv64(const void *data, size_t n) {
  const unsigned char *b = data;
  uint64_t h = 1469598103934665603ull;
  for (size_t k = 0; k < n; k++) h = (h ^ b[k]) * 1099511628211ull;
  return h;
}

size_t dx_ckpt_sec_begin(dx_bytes_writer *b, uint32_t tag, uint32_t flags, uint32_t *nsec) {
  dx_bytes_put_u32(b, tag);
  dx_bytes_put_u32(b, flags);
  size_t at = b->n;
  dx_bytes_put_u64(b, 0);
  (*nsec)++;
  return at;
}

void dx_ckpt_sec_end(dx_bytes_writer *b, size_t at) {
  uint64_t len = b->n - at - 8;
  dx_bytes_patch(b, at, &len, 8);
}

dx_status dx_ckpt_load(const char *path, unsigned char **data, size_t *n, dx_error *err) {
  FILE *f = fopen(path, "rb");
  if (!f) return dx_error_set(err, DX_ERR_IO, "cannot open checkpoint %s: %s", path, strerror(errno));
  size_t cap = 1 << 16, len = 0;
  unsigned char *b = malloc(cap);
  while (b) {
    size_t got = fread(b + len, 1, cap - len, f);
    len += got;
    if (len < cap) break;
    unsigned char *q = realloc(b, cap * 2);
    if (!q) {
      free(b);
      b = NULL;
      break;
    }
    b = q, cap *= 2;
  }
  int bad = ferror(f);
  fclose(f);
  if (!b) return dx_error_set(err, DX_ERR_NOMEM, "out of memory reading checkpoint %s", path);
  if (bad) {
    free(b);
    return dx_error_set(err, DX_ERR_IO, "cannot read checkpoint %s", path);
  }
  *data = b;
  *n = len;
  return DX_OK;
}

dx_status dx_ckpt_write_file(const char *path, const dx_ckpt_header *h, const void *payload,
                             size_t n, dx_error *err) {
  char tmp[4096];
  if ((size_t)snprintf(tmp, sizeof tmp, "%s.tmp", path) >= sizeof tmp)
    return dx_error_set(err, DX_ERR_IO, "checkpoint path too long: %s", path);
  int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return dx_error_set(err, DX_ERR_IO, "cannot create checkpoint %s: %s", tmp, strerror(errno));
  FILE *f = fdopen(fd, "wb");
  int ok = f != NULL;
  if (ok) ok = fwrite(h, sizeof *h, 1, f) == 1 && (n == 0 || fwrite(payload, n, 1, f) == 1);
  if (ok) ok = fflush(f) == 0;
  if (ok) ok = fsync(fd) == 0;
  if (ok && dx_fault_fails("checkpoint-write")) ok = 0; /* a test's injected EIO */
  int e = errno;
  if (f) ok &= fclose(f) == 0;
  else close(fd);
  if (!ok) {
    unlink(tmp);
    return dx_error_set(err, DX_ERR_IO, "cannot write checkpoint %s: %s", tmp, strerror(e));
  }
  dx_fault_point("checkpoint-write"); /* a crash test's kill: the .tmp is complete */
  if (rename(tmp, path) != 0) {
    e = errno;
    unlink(tmp);
    return dx_error_set(err, DX_ERR_IO, "cannot rename %s to %s: %s", tmp, path, strerror(e));
  }
  /* make the rename itself durable: fsync the directory */
  char dir[4096];
  snprintf(dir, sizeof dir, "%s", path);
  char *slash = strrchr(dir, '/');
  if (slash) *(slash == dir ? slash + 1 : slash) = '\0';
  else snprintf(dir, sizeof dir, ".");
  int dfd = open(dir, O_RDONLY);
  if (dfd >= 0) {
    fsync(dfd);
    close(dfd);
  }
  return DX_OK;
}
