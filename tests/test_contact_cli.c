/* `dexfem contact`: CSV of a small pairs file with known overlaps, and the
 * errors (file:line, exit status 1) for malformed files.  Runs the dexfem
 * binary of the build directory (DX_BUILD_DIR, set by meson test). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "harness.h"

/* Runs `dexfem contact ARGS` with stdout+stderr into out; returns the exit
 * status, or -1 when the binary is not there (skip). */
static int run_contact(const char *args, char *out, size_t cap) {
  char a[4096];
  snprintf(a, sizeof a, "contact %s", args);
  return dx_test_run_dexfem(a, out, cap);
}

static void write_file(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  if (!f) abort();
  fputs(text, f);
  fclose(f);
}

/* unit squares (body frame, centroid at origin); B shifted by 0.75 in x:
 * overlap 0.25 x 1, chord 1, n = +x; second pair: B far away */
static const char *good =
    "# two pairs\n"
    "dexfem-pairs 1 2\n"
    "4 -0.5 -0.5 0.5 -0.5 0.5 0.5 -0.5 0.5 0 0 0 "
    "4 -0.5 -0.5 0.5 -0.5 0.5 0.5 -0.5 0.5 0.75 0 0 0.25 1\n"
    "4 -0.5 -0.5 0.5 -0.5 0.5 0.5 -0.5 0.5 0 0 0 "
    "4 -0.5 -0.5 0.5 -0.5 0.5 0.5 -0.5 0.5 5 0 0 0 0\n";

DX_TEST(contact_cli_csv_of_known_pairs) {
  char path[] = "/tmp/dx_contact_cli_XXXXXX";
  int fd = mkstemp(path);
  DX_EXPECT(fd >= 0);
  close(fd);
  write_file(path, good);
  static char out[1 << 16];
  char args[256];
  for (int ref = 0; ref < 2; ref++) {
    snprintf(args, sizeof args, "--pairs %s%s", path, ref ? " --ref" : "");
    int rc = run_contact(args, out, sizeof out);
    if (rc == -1) {
      printf("  note: no dexfem binary (run under meson test, or set DX_BUILD_DIR), skipped\n");
      break;
    }
    DX_EXPECT_INT(rc, 0);
    DX_EXPECT(!strncmp(out, "pair,area,chord,nx,ny,poly_x,poly_y,energy_x,energy_y\n", 54));
    const char *l1 = strchr(out, '\n');
    DX_EXPECT(l1 != NULL);
    if (!l1) break;
    double v[9];
    int got = sscanf(l1 + 1, "%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf,%lf", &v[0], &v[1], &v[2], &v[3],
                     &v[4], &v[5], &v[6], &v[7], &v[8]);
    DX_EXPECT_INT(got, 9);
    DX_EXPECT_NEAR(v[0], 0, 0);
    DX_EXPECT_NEAR(v[1], 0.25, 1e-15); /* area */
    DX_EXPECT_NEAR(v[2], 1, 1e-15);    /* chord */
    DX_EXPECT_NEAR(v[3], 1, 1e-15);    /* nx */
    DX_EXPECT_NEAR(v[4], 0, 1e-15);
    DX_EXPECT_NEAR(v[5], 0.375, 1e-15); /* centroid of [0.25, 0.5] x [-0.5, 0.5] */
    DX_EXPECT_NEAR(v[6], 0, 1e-15);
    DX_EXPECT_NEAR(v[7], 0.25, 1e-15); /* chord along j's left edge x = 0.25 */
    DX_EXPECT_NEAR(v[8], 0, 1e-15);
    const char *l2 = strchr(l1 + 1, '\n');
    DX_EXPECT(l2 && !strcmp(l2 + 1, "1,0,0,0,0,0,0,0,0\n"));
  }
  unlink(path);
}

DX_TEST(contact_cli_malformed_files_name_the_line) {
  static const struct {
    const char *text, *expect;
  } cases[] = {
      {"dexfem-pairs 2 1\n", ":1: expected the header"},
      {"# c\ndexfem-pairs 1 1\n4 0 0 1 0 1 1 0 1 0 0 0 4 0 0 1 0 1 1 0 1 0 0 zz 0 0\n",
       ":3: the pose (px py th) of polygon B is not a number: 'zz'"},
      {"dexfem-pairs 1 1\n2 0 0 1 0 0 0 0\n", ":2: the vertex count of polygon A = 2"},
      {"dexfem-pairs 1 1\n4 0 0 0 1 1 1 1 0 0 0 0 4 0 0 1 0 1 1 0 1 0 0 0 0 0\n",
       ":2: polygon A is not strictly convex and counter-clockwise"},
      {"dexfem-pairs 1 2\n4 0 0 1 0 1 1 0 1 0 0 0 4 0 0 1 0 1 1 0 1 0 0 0 1 1\n",
       "the header announces 2 pairs, the file has 1"},
      {"dexfem-pairs 1 1\n4 0 0 1 0 1 1 0 1 0 0 0 4 0 0 1 0 1 1 0 1 0 0 0 1\n",
       ":2: line ends before the reference chord"},
  };
  char path[] = "/tmp/dx_contact_cli_XXXXXX";
  int fd = mkstemp(path);
  DX_EXPECT(fd >= 0);
  close(fd);
  static char out[1 << 14];
  char args[256];
  snprintf(args, sizeof args, "--pairs %s", path);
  for (size_t q = 0; q < sizeof cases / sizeof cases[0]; q++) {
    write_file(path, cases[q].text);
    int rc = run_contact(args, out, sizeof out);
    if (rc == -1) {
      printf("  note: no dexfem binary (run under meson test, or set DX_BUILD_DIR), skipped\n");
      break;
    }
    DX_EXPECT_MSG(rc == 1, "case %zu: exit %d", q, rc);
    DX_EXPECT_MSG(strstr(out, path) && strstr(out, cases[q].expect),
                  "case %zu: message '%s' lacks '%s'", q, out, cases[q].expect);
  }
  unlink(path);
  int rc = run_contact("--pairs /nonexistent/pairs.txt", out, sizeof out);
  if (rc != -1) {
    DX_EXPECT_INT(rc, 1);
    DX_EXPECT(strstr(out, "/nonexistent/pairs.txt: cannot open") != NULL);
    DX_EXPECT_INT(run_contact("--pairs x --simd sse9", out, sizeof out), 2);
    DX_EXPECT_INT(run_contact("", out, sizeof out), 2);
  }
}
