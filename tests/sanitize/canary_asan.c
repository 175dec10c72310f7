/* A deliberate heap-buffer-overflow, built only in the sanitize build
 * (tests/sanitize/meson.build) to show that ASan catches out-of-bounds
 * accesses there.  The size and the index come from argv so the compiler
 * cannot see the access is out of bounds and fold or warn about it; the byte
 * read is printed so the load cannot be dropped.  Caught: ASan's report and
 * its exit status.  Not caught: "not caught" and status 0, which
 * expect_caught.sh turns into an unexpected pass. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: canary_asan N I (reads byte I of an N-byte block, I >= N)\n");
    return 0;
  }
  size_t n = strtoul(argv[1], NULL, 10), i = strtoul(argv[2], NULL, 10);
  unsigned char *p = malloc(n);
  if (!p) return 0;
  memset(p, 7, n);
  unsigned char v = p[i];
  printf("byte %zu of %zu: %u: not caught\n", i, n, v);
  free(p);
  return 0;
}
