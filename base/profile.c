/* Wall-clock profile of pipeline stages. */
#include "base/profile.h"

#include <string.h>
#include <time.h>

double dx_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int dx_profile_slot(dx_profile *p, const char *name) {
  for (int k = 0; k < p->n; k++)
    if (p->name[k] == name || !strcmp(p->name[k], name)) return k;
  if (p->n == DX_PROFILE_MAX) return DX_PROFILE_MAX - 1; /* lumps overflow into the last */
  p->name[p->n] = name;
  p->seconds[p->n] = 0;
  p->calls[p->n] = 0;
  return p->n++;
}
