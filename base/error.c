/* Status names and error messages. */
#include "base/error.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

const char *dx_status_name(dx_status s) {
  switch (s) {
    case DX_OK: return "ok";
    case DX_ERR_IO: return "io error";
    case DX_ERR_PARSE: return "parse error";
    case DX_ERR_SCENE: return "scene error";
    case DX_ERR_GEOMETRY: return "geometry error";
    case DX_ERR_NOMEM: return "out of memory";
    case DX_ERR_NUMERIC: return "numerical error";
    case DX_ERR_CHECKPOINT: return "checkpoint error";
    case DX_ERR_UNSUPPORTED: return "unsupported";
    case DX_ERR_INTERRUPTED: return "interrupted";
    case DX_ERR_INTERNAL: return "internal error";
    case DX_ERR_ARGUMENT: return "invalid argument";
  }
  return "unknown status";
}

const char *dx_version(void) { return DX_VERSION_STRING; }

dx_status dx_error_set(dx_error *err, dx_status s, const char *fmt, ...) {
  if (err) {
    va_list ap;
    va_start(ap, fmt);
    err->status = s;
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
  }
  return s;
}

void dx_error_prefix(dx_error *err, const char *fmt, ...) {
  if (!err) return;
  char buf[DX_ERROR_MESSAGE_MAX];
  va_list ap;
  va_start(ap, fmt);
  int h = vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  if (h < 0) return;
  size_t used = (size_t)h < sizeof buf - 3 ? (size_t)h : sizeof buf - 3;
  buf[used++] = ':';
  buf[used++] = ' ';
  /* the old message fills what is left, truncated if need be */
  size_t room = sizeof buf - used - 1, old = strlen(err->message);
  if (old > room) old = room;
  memcpy(buf + used, err->message, old);
  buf[used + old] = 0;
  memcpy(err->message, buf, sizeof buf);
}
