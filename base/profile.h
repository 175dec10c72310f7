/* Per-stage wall-time profile: calls and seconds for every pipeline stage
 * and kernel.  Cheap enough to stay on (two clock reads per stage). */
#ifndef DX_BASE_PROFILE_H
#define DX_BASE_PROFILE_H

#include <stdint.h>

#define DX_PROFILE_MAX 32

typedef struct dx_profile {
  int n;
  const char *name[DX_PROFILE_MAX];
  double seconds[DX_PROFILE_MAX];
  int64_t calls[DX_PROFILE_MAX];
} dx_profile;

double dx_now(void);  /* monotonic clock, s */
/* Index of the entry called name (added if new; names must be string literals). */
int dx_profile_slot(dx_profile *p, const char *name);
static inline void dx_profile_add(dx_profile *p, int slot, double seconds) {
  p->seconds[slot] += seconds;
  p->calls[slot] += 1;
}

/* Runs body and adds its wall time to prof's entry `name` (a string literal). */
#define DX_TIMED(prof, name, body)                                       \
  do {                                                                   \
    static const char dx_nm_[] = name;                                   \
    double dx_t0_ = dx_now();                                            \
    body;                                                                \
    dx_profile_add((prof), dx_profile_slot((prof), dx_nm_), dx_now() - dx_t0_); \
  } while (0)

#endif
