/* Internal error helpers: set a message, propagate a status. */
#ifndef DX_BASE_ERROR_H
#define DX_BASE_ERROR_H

#include "dexfem/dexfem.h"

/* Records status s with a printf-style message in err (err may be NULL) and
 * returns s, so a failing check reads `return dx_error_set(err, ...)`. */
dx_status dx_error_set(dx_error *err, dx_status s, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Prepends "prefix: " to an already set message (adds context on the way up). */
void dx_error_prefix(dx_error *err, const char *fmt, ...)
    __attribute__((format(printf, 2, 3)));

/* Propagate a failing status to the caller. */
#define DX_CHECK(call)                  \
  do {                                  \
    dx_status dx_st_ = (call);          \
    if (dx_st_ != DX_OK) return dx_st_; \
  } while (0)

/* Propagate through the function's single cleanup path: needs a local
 * `dx_status st` and a label. */
#define DX_GOTO(call, label)          \
  do {                                \
    st = (call);                      \
    if (st != DX_OK) goto label;      \
  } while (0)

#endif
