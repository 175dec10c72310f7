/* A deliberate signed integer overflow, built only in the sanitize build
 * (tests/sanitize/meson.build) to show that UBSan catches undefined
 * behaviour there and ends the program.  The operands come from argv so the
 * compiler cannot fold the addition (or drop it as impossible), and the sum
 * is printed so it cannot be dropped as unused.  Caught: UBSan's "runtime
 * error" and its exit status.  Not caught: "not caught" and status 0, which
 * expect_caught.sh turns into an unexpected pass. */
#include <stdio.h>
#include <stdlib.h>

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: canary_ub A B (A + B overflows int)\n");
    return 0;
  }
  int a = atoi(argv[1]), b = atoi(argv[2]);
  int sum = a + b;
  printf("%d + %d = %d: not caught\n", a, b, sum);
  return 0;
}
