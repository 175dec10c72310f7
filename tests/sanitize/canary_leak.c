/* A deliberate leak, built only in the sanitize build
 * (tests/sanitize/meson.build) to show that LeakSanitizer runs at exit in
 * the suite (detect_leaks=1) with lsan.supp loaded, and that a leak in our
 * code is not suppressed.  The size comes from argv and the block is
 * written and printed so the allocation cannot be dropped; the only pointer
 * to it is then overwritten.  Caught: LSan's report and its exit status.
 * Not caught: status 0, which expect_caught.sh turns into an unexpected
 * pass. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* not static, not inlined: the pointer lives in this frame only, which is
 * gone when LSan scans at exit */
__attribute__((noinline)) void leak(size_t n);
void leak(size_t n) {
  char *volatile p = malloc(n);
  if (!p) return;
  memset(p, 'x', n);
  printf("leaking %zu bytes starting '%c'\n", n, p[0]);
  p = NULL;
}

int main(int argc, char **argv) {
  if (argc < 2) {
    fprintf(stderr, "usage: canary_leak N (leaks an N-byte block)\n");
    return 0;
  }
  leak(strtoul(argv[1], NULL, 10));
  return 0;
}
