/* engine/input/json.c: comments with positions kept, parse errors with line:col,
 * duplicate keys, typed getters with their messages, unknown keys and
 * --set overrides.  Expected positions are counted by hand from the
 * fixtures below (line 1 is the first line, column 1 the first byte). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "engine/input/json.h"
#include "harness.h"

#define CONTAINS(msg, s) DX_EXPECT_MSG(strstr((msg), (s)) != NULL, "'%s' not in '%s'", (s), (msg))

static const dx_range ANY = {-INFINITY, INFINITY, false, false, NULL};
static const dx_range POS = {0, INFINITY, true, false, "N/m"};

static dx_json *parse_ok(const char *text) {
  dx_json *d = NULL;
  dx_error e = {0};
  dx_status s = dx_json_parse("t.json", text, &d, &e);
  DX_EXPECT_MSG(s == DX_OK, "parse failed: %s", e.message);
  return d;
}

DX_TEST(comments_are_blanked_and_positions_kept) {
  const char *text =
      "// a line comment\n"                       /* line 1 */
      "{ /* block\n"                              /* line 2 */
      "     spanning */ \"url\": \"http://x/*y*/\",\n" /* line 3 */
      "  \"k\": /* c */ 7 // trailing\n"          /* line 4 */
      "}\n";
  dx_json *d = parse_ok(text);
  if (!d) return;
  dx_jobj top = dx_json_top(d);
  dx_error e = {0};
  const char *url = NULL;
  double k = 0;
  DX_EXPECT_INT(dx_json_string(&top, "url", true, NULL, &url, &e), DX_OK);
  /* comment markers inside a string are content, not comments */
  DX_EXPECT(url && !strcmp(url, "http://x/*y*/"));
  DX_EXPECT_INT(dx_json_number(&top, "k", true, 0, ANY, &k, &e), DX_OK);
  DX_EXPECT_NEAR(k, 7, 0);
  char w[256];
  dx_json_where(d, cJSON_GetObjectItemCaseSensitive(dx_json_root(d), "k"), w, sizeof w);
  DX_EXPECT_MSG(!strcmp(w, "t.json:4:16"), "where = %s", w);
  dx_json_where(d, cJSON_GetObjectItemCaseSensitive(dx_json_root(d), "url"), w, sizeof w);
  DX_EXPECT_MSG(!strcmp(w, "t.json:3:25"), "where = %s", w);
  dx_json_where(d, dx_json_root(d), w, sizeof w);
  DX_EXPECT_MSG(!strcmp(w, "t.json:2:1"), "where = %s", w);
  DX_EXPECT_INT(dx_json_check_unknown(&top, &e), DX_OK);
  dx_json_destroy(d);
}

DX_TEST(parse_error_names_line_and_column) {
  dx_json *d = NULL;
  dx_error e = {0};
  /* the '}' at line 3 column 8 is where a value was expected */
  DX_EXPECT_INT(dx_json_parse("bad.json", "{\n  \"a\": 1,\n  \"b\": }\n", &d, &e), DX_ERR_PARSE);
  DX_EXPECT(d == NULL);
  CONTAINS(e.message, "bad.json:3:8:");
  /* a comment before the error must not shift the column */
  DX_EXPECT_INT(dx_json_parse("bad.json", "{ /* xxxxxxxx */ \"a\" 1 }", &d, &e), DX_ERR_PARSE);
  CONTAINS(e.message, "bad.json:1:22:");
  DX_EXPECT_INT(dx_json_parse("bad.json", "{\"a\": 1\n /* open", &d, &e), DX_ERR_PARSE);
  CONTAINS(e.message, "bad.json:2:2: unterminated /* comment");
  DX_EXPECT_INT(dx_json_parse("bad.json", "{\"a\": 1} x", &d, &e), DX_ERR_PARSE);
  CONTAINS(e.message, "bad.json:1:10:");
  DX_EXPECT_INT(dx_json_parse("bad.json", "", &d, &e), DX_ERR_PARSE);
  CONTAINS(e.message, "bad.json:1:1:");
}

DX_TEST(duplicate_keys_name_both_positions) {
  dx_json *d = NULL;
  dx_error e = {0};
  const char *text = "{\"m\": {\"kn\": 1,\n        \"kn\": 2}}";
  DX_EXPECT_INT(dx_json_parse("d.json", text, &d, &e), DX_ERR_PARSE);
  CONTAINS(e.message, "d.json:2:9:");
  CONTAINS(e.message, "m.kn: duplicate key 'kn'");
  CONTAINS(e.message, "first given at d.json:1:8");
  /* same name in different objects is fine */
  d = parse_ok("{\"a\": {\"x\": 1}, \"b\": {\"x\": 2}, \"c\": [{\"x\": 1}, {\"x\": 2}]}");
  dx_json_destroy(d);
}

static const char *MAT =
    "{\n"
    "  \"materials\": [\n"
    "    {\"kn\": 1e7},\n"
    "    {\"kn\": -5, \"mu\": \"high\", \"n\": 2.5, \"on\": 1,\n"
    "     \"law\": \"spring\", \"g\": [0, \"x\"], \"h\": [1, 2, 3], \"name\": 4}\n"
    "  ]\n"
    "}\n";

DX_TEST(number_getter_default_required_type_range) {
  dx_json *d = parse_ok(MAT);
  if (!d) return;
  dx_jobj top = dx_json_top(d), m0, m1;
  dx_error e = {0};
  cJSON *arr;
  int n;
  DX_EXPECT_INT(dx_json_array(&top, "materials", &arr, &n, &e), DX_OK);
  DX_EXPECT_INT(n, 2);
  DX_EXPECT_INT(dx_json_array_object(&top, "materials", arr, 0, &m0, &e), DX_OK);
  DX_EXPECT_INT(dx_json_array_object(&top, "materials", arr, 1, &m1, &e), DX_OK);
  DX_EXPECT(!strcmp(m1.path, "materials[1]"));
  double v = 0;
  DX_EXPECT_INT(dx_json_number(&m0, "kn", true, 0, POS, &v, &e), DX_OK);
  DX_EXPECT_NEAR(v, 1e7, 0);
  DX_EXPECT_INT(dx_json_number(&m0, "ks", false, 3.5, POS, &v, &e), DX_OK);
  DX_EXPECT_NEAR(v, 3.5, 0);
  DX_EXPECT_INT(dx_json_number(&m0, "ks", true, 3.5, POS, &v, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "t.json:3:5: materials[0]: missing required key 'ks'");
  DX_EXPECT_INT(dx_json_number(&m1, "kn", true, 0, POS, &v, &e), DX_ERR_SCENE);
  DX_EXPECT_MSG(!strcmp(e.message, "t.json:4:12: materials[1].kn: must be > 0 N/m, got -5"),
                "%s", e.message);
  DX_EXPECT_INT(dx_json_number(&m1, "mu", true, 0, ANY, &v, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "materials[1].mu: expected a number");
  CONTAINS(e.message, "got a string");
  /* bounds: closed accepts the bound, open rejects it */
  dx_range closed = {-5, 0, false, false, "Pa"}, open = {-5, 0, true, true, "Pa"};
  DX_EXPECT_INT(dx_json_number(&m1, "kn", true, 0, closed, &v, &e), DX_OK);
  DX_EXPECT_NEAR(v, -5, 0);
  DX_EXPECT_INT(dx_json_number(&m1, "kn", true, 0, open, &v, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "must be in (-5, 0) Pa, got -5");
  dx_range below = {-INFINITY, -6, false, false, NULL};
  DX_EXPECT_INT(dx_json_number(&m1, "kn", true, 0, below, &v, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "must be <= -6, got -5");
  dx_json_destroy(d);
}

DX_TEST(int_bool_enum_string_vec_getters) {
  dx_json *d = parse_ok(MAT);
  if (!d) return;
  dx_jobj top = dx_json_top(d), m1;
  dx_error e = {0};
  cJSON *arr;
  int n;
  DX_EXPECT_INT(dx_json_array(&top, "materials", &arr, &n, &e), DX_OK);
  DX_EXPECT_INT(dx_json_array_object(&top, "materials", arr, 1, &m1, &e), DX_OK);
  long l = 0;
  DX_EXPECT_INT(dx_json_int(&m1, "n", true, 0, 0, 10, &l, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "materials[1].n: must be an integer in [0, 10], got 2.5");
  DX_EXPECT_INT(dx_json_int(&m1, "on", true, 0, 2, 10, &l, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "materials[1].on: must be an integer in [2, 10], got 1");
  DX_EXPECT_INT(dx_json_int(&m1, "on", true, 0, 0, 10, &l, &e), DX_OK);
  DX_EXPECT_INT(l, 1);
  DX_EXPECT_INT(dx_json_int(&m1, "absent", false, 42, 0, 10, &l, &e), DX_OK);
  DX_EXPECT_INT(l, 42);
  bool b = true;
  DX_EXPECT_INT(dx_json_bool(&m1, "on", true, false, &b, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "materials[1].on: expected true or false, got a number");
  DX_EXPECT_INT(dx_json_bool(&m1, "absent", false, false, &b, &e), DX_OK);
  DX_EXPECT(!b);
  DX_EXPECT_INT(dx_json_bool(&m1, "absent", true, false, &b, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "missing required key 'absent'");
  static const char *const laws[] = {"poly", "energy", NULL};
  int k = -1;
  DX_EXPECT_INT(dx_json_enum(&m1, "law", true, 0, laws, &k, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "t.json:5:13: materials[1].law: must be one of \"poly\", \"energy\", got \"spring\"");
  DX_EXPECT_INT(dx_json_enum(&m1, "absent", false, 1, laws, &k, &e), DX_OK);
  DX_EXPECT_INT(k, 1);
  const char *s = NULL;
  DX_EXPECT_INT(dx_json_string(&m1, "name", true, NULL, &s, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "materials[1].name: expected a string, got a number");
  DX_EXPECT_INT(dx_json_string(&m1, "law", true, NULL, &s, &e), DX_OK);
  DX_EXPECT(s && !strcmp(s, "spring"));
  double g[2] = {9, 9};
  const double g0[2] = {1, 2};
  DX_EXPECT_INT(dx_json_vec(&m1, "g", true, NULL, 2, g, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "materials[1].g[1]: expected a number");
  DX_EXPECT_INT(dx_json_vec(&m1, "h", true, NULL, 2, g, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "materials[1].h: expected an array of 2 numbers, got 3 elements");
  DX_EXPECT_INT(dx_json_vec(&m1, "absent", false, g0, 2, g, &e), DX_OK);
  DX_EXPECT_NEAR(g[0], 1, 0);
  DX_EXPECT_NEAR(g[1], 2, 0);
  dx_json_destroy(d);
}

DX_TEST(unknown_keys_list_the_known_ones) {
  dx_json *d = parse_ok("{\"sub\": {\"density\": 1, \"kn_\": 2},\n \"x\": 1}");
  if (!d) return;
  dx_jobj top = dx_json_top(d), sub;
  dx_error e = {0};
  double v;
  DX_EXPECT_INT(dx_json_object(&top, "sub", &sub, &e), DX_OK);
  DX_EXPECT_INT(dx_json_number(&sub, "density", false, 0, ANY, &v, &e), DX_OK);
  DX_EXPECT_INT(dx_json_number(&sub, "kn", false, 0, ANY, &v, &e), DX_OK);
  DX_EXPECT_INT(dx_json_number(&sub, "density", false, 0, ANY, &v, &e), DX_OK); /* listed once */
  DX_EXPECT_INT(dx_json_check_unknown(&sub, &e), DX_ERR_SCENE);
  DX_EXPECT_MSG(!strcmp(e.message, "t.json:1:24: unknown key 'kn_' in sub (known: density, kn)"),
                "%s", e.message);
  DX_EXPECT_INT(dx_json_check_unknown(&top, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "t.json:2:2: unknown key 'x' in the top level (known: sub)");
  /* an absent object has nothing unknown; a non-object is refused */
  dx_jobj none, bad;
  DX_EXPECT_INT(dx_json_object(&top, "nothing", &none, &e), DX_OK);
  DX_EXPECT(none.node == NULL);
  DX_EXPECT_INT(dx_json_check_unknown(&none, &e), DX_OK);
  DX_EXPECT_INT(dx_json_object(&top, "x", &bad, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "x: expected an object, got a number");
  DX_EXPECT_INT(dx_json_check_unknown(&top, &e), DX_OK); /* x now asked for */
  dx_json_destroy(d);
}

DX_TEST(overrides_replace_create_and_index) {
  dx_json *d = parse_ok("{\"a\": {\"b\": [{\"c\": 1}, {\"c\": 2}, {\"c\": 3}]}, \"kn\": 5}");
  if (!d) return;
  dx_error e = {0};
  DX_EXPECT_INT(dx_json_override(d, "a.b[2].c=1e7", &e), DX_OK);
  DX_EXPECT_INT(dx_json_override(d, "kn = -3", &e), DX_OK);
  DX_EXPECT_INT(dx_json_override(d, "new.deep.key=true", &e), DX_OK);
  DX_EXPECT_INT(dx_json_override(d, "word=hello world", &e), DX_OK);
  DX_EXPECT_INT(dx_json_override(d, "obj={\"x\": [1, 2]}", &e), DX_OK);
  DX_EXPECT_INT(dx_json_override(d, "a.b[0]={\"c\": 9}", &e), DX_OK);
  dx_jobj top = dx_json_top(d), a, nw, deep, b2;
  cJSON *arr;
  int n;
  double v = 0;
  bool t = false;
  const char *s = NULL;
  DX_EXPECT_INT(dx_json_object(&top, "a", &a, &e), DX_OK);
  DX_EXPECT_INT(dx_json_array(&a, "b", &arr, &n, &e), DX_OK);
  DX_EXPECT_INT(n, 3);
  DX_EXPECT_INT(dx_json_array_object(&a, "b", arr, 2, &b2, &e), DX_OK);
  DX_EXPECT_INT(dx_json_number(&b2, "c", true, 0, ANY, &v, &e), DX_OK);
  DX_EXPECT_NEAR(v, 1e7, 0);
  DX_EXPECT_INT(dx_json_array_object(&a, "b", arr, 0, &b2, &e), DX_OK);
  DX_EXPECT_INT(dx_json_number(&b2, "c", true, 0, ANY, &v, &e), DX_OK);
  DX_EXPECT_NEAR(v, 9, 0);
  DX_EXPECT_INT(dx_json_object(&top, "new", &nw, &e), DX_OK);
  DX_EXPECT_INT(dx_json_object(&nw, "deep", &deep, &e), DX_OK);
  DX_EXPECT_INT(dx_json_bool(&deep, "key", true, false, &t, &e), DX_OK);
  DX_EXPECT(t);
  DX_EXPECT_INT(dx_json_string(&top, "word", true, NULL, &s, &e), DX_OK);
  DX_EXPECT(s && !strcmp(s, "hello world"));
  /* an overridden value is checked like any other, and its message says
   * which --set it came from */
  DX_EXPECT_INT(dx_json_number(&top, "kn", true, 0, POS, &v, &e), DX_ERR_SCENE);
  DX_EXPECT_MSG(!strcmp(e.message, "t.json (--set kn = -3): kn: must be > 0 N/m, got -3"), "%s",
                e.message);
  dx_json_destroy(d);
}

DX_TEST(overrides_bad_paths_are_refused) {
  dx_json *d = parse_ok("{\"a\": {\"b\": [1, 2]}, \"n\": 5}");
  if (!d) return;
  dx_error e = {0};
  DX_EXPECT_INT(dx_json_override(d, "a.b[2]=1", &e), DX_ERR_SCENE);
  CONTAINS(e.message, "index 2 out of range: a.b has 2 elements");
  DX_EXPECT_INT(dx_json_override(d, "n.x=1", &e), DX_ERR_SCENE);
  CONTAINS(e.message, "n is a number, not an object");
  DX_EXPECT_INT(dx_json_override(d, "a[0]=1", &e), DX_ERR_SCENE);
  CONTAINS(e.message, "a is an object, not an array");
  DX_EXPECT_INT(dx_json_override(d, "a.b", &e), DX_ERR_PARSE);
  CONTAINS(e.message, "expected key.path=value");
  DX_EXPECT_INT(dx_json_override(d, "=3", &e), DX_ERR_PARSE);
  DX_EXPECT_INT(dx_json_override(d, "a..b=3", &e), DX_ERR_PARSE);
  DX_EXPECT_INT(dx_json_override(d, "a.b[x]=3", &e), DX_ERR_PARSE);
  CONTAINS(e.message, "bad index");
  DX_EXPECT_INT(dx_json_override(d, "a.b[-1]=3", &e), DX_ERR_PARSE);
  /* the document is unchanged by refused overrides */
  dx_jobj top = dx_json_top(d);
  double v;
  DX_EXPECT_INT(dx_json_number(&top, "n", true, 0, ANY, &v, &e), DX_OK);
  DX_EXPECT_NEAR(v, 5, 0);
  dx_json_destroy(d);
}

DX_TEST(nan_and_inf_via_override_are_rejected) {
  dx_json *d = parse_ok("{\"kn\": 5, \"big\": 1e999}");
  if (!d) return;
  dx_error e = {0};
  dx_jobj top = dx_json_top(d);
  double v = 0;
  /* JSON can overflow to inf: caught as well */
  DX_EXPECT_INT(dx_json_number(&top, "big", true, 0, ANY, &v, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "big: must be finite, got inf");
  DX_EXPECT_INT(dx_json_override(d, "kn=nan", &e), DX_OK);
  DX_EXPECT_INT(dx_json_number(&top, "kn", true, 0, ANY, &v, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "(--set kn=nan): kn: must be finite, got nan");
  DX_EXPECT_INT(dx_json_override(d, "kn=-Infinity", &e), DX_OK);
  DX_EXPECT_INT(dx_json_number(&top, "kn", true, 0, ANY, &v, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "must be finite, got -inf");
  long l;
  DX_EXPECT_INT(dx_json_int(&top, "kn", true, 0, 0, 10, &l, &e), DX_ERR_SCENE);
  /* inside a JSON value too; words that merely start like one stay strings */
  double g[2];
  DX_EXPECT_INT(dx_json_override(d, "g=[1, NaN]", &e), DX_OK);
  DX_EXPECT_INT(dx_json_vec(&top, "g", true, NULL, 2, g, &e), DX_ERR_SCENE);
  CONTAINS(e.message, "g[1]: must be finite, got nan");
  const char *s = NULL;
  DX_EXPECT_INT(dx_json_override(d, "w=info", &e), DX_OK);
  DX_EXPECT_INT(dx_json_string(&top, "w", true, NULL, &s, &e), DX_OK);
  DX_EXPECT(s && !strcmp(s, "info"));
  DX_EXPECT_INT(dx_json_override(d, "w=[\"nan\"]", &e), DX_OK); /* a quoted "nan" is a string */
  cJSON *w = cJSON_GetObjectItemCaseSensitive(dx_json_root(d), "w");
  DX_EXPECT(cJSON_IsArray(w) && cJSON_IsString(w->child) && !strcmp(w->child->valuestring, "nan"));
  dx_json_destroy(d);
}

DX_TEST(load_reads_files_and_names_unreadable_ones) {
  dx_json *d = NULL;
  dx_error e = {0};
  DX_EXPECT_INT(dx_json_load("/nonexistent/dir/scene.json", &d, &e), DX_ERR_IO);
  CONTAINS(e.message, "/nonexistent/dir/scene.json");
  CONTAINS(e.message, "No such file or directory");
  char path[] = "/tmp/dx_test_json_XXXXXX";
  int fd = mkstemp(path);
  DX_EXPECT(fd >= 0);
  if (fd < 0) return;
  /* large enough to need several reads (> 64 KiB) */
  FILE *f = fdopen(fd, "w");
  fprintf(f, "{\n  \"v\": [");
  for (int k = 0; k < 20000; k++) fprintf(f, "%s%d", k ? ", " : "", k);
  fprintf(f, "],\n  \"z\": 3 // end\n}\n");
  fclose(f);
  DX_EXPECT_INT(dx_json_load(path, &d, &e), DX_OK);
  if (d) {
    cJSON *v = cJSON_GetObjectItemCaseSensitive(dx_json_root(d), "v");
    DX_EXPECT_INT(cJSON_GetArraySize(v), 20000);
    DX_EXPECT_NEAR(cJSON_GetArrayItem(v, 19999)->valuedouble, 19999, 0);
    char w[512], want[512];
    dx_json_where(d, cJSON_GetObjectItemCaseSensitive(dx_json_root(d), "z"), w, sizeof w);
    snprintf(want, sizeof want, "%s:3:8", path);
    DX_EXPECT_MSG(!strcmp(w, want), "where = %s", w);
    dx_json_destroy(d);
  }
  unlink(path);
  dx_json_destroy(NULL);
}

DX_TEST(too_deep_nesting_says_so) {
  /* 1001 nested arrays: one past cJSON's limit; 999 parse */
  for (int depth = 999; depth <= 1001; depth += 2) {
    char *text = malloc(2 * (size_t)depth + 16);
    size_t n = 0;
    n += (size_t)sprintf(text + n, "{\"a\":");
    for (int k = 0; k < depth - 1; k++) text[n++] = '[';
    for (int k = 0; k < depth - 1; k++) text[n++] = ']';
    text[n++] = '}';
    text[n] = 0;
    dx_json *d = NULL;
    dx_error e = {0};
    dx_status st = dx_json_parse("deep.json", text, &d, &e);
    if (depth <= 1000) {
      DX_EXPECT_MSG(st == DX_OK, "depth %d: %s", depth, e.message);
    } else {
      DX_EXPECT_INT(st, DX_ERR_PARSE);
      DX_EXPECT_MSG(strstr(e.message, "deep.json:1:") == e.message &&
                        strstr(e.message, "nested 1001 deep: at most 1000 levels") != NULL,
                    "message: %s", e.message);
    }
    dx_json_destroy(d);
    free(text);
  }
}
