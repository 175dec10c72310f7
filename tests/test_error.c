/* base/error.c: messages and status names. */
#include <string.h>

#include "base/error.h"
#include "harness.h"

DX_TEST(error_set_formats_and_returns_status) {
  dx_error e = {0};
  dx_status s = dx_error_set(&e, DX_ERR_SCENE, "materials[%d].kn: must be > 0, got %g", 1, -5.0);
  DX_EXPECT_INT(s, DX_ERR_SCENE);
  DX_EXPECT_INT(e.status, DX_ERR_SCENE);
  DX_EXPECT(!strcmp(e.message, "materials[1].kn: must be > 0, got -5"));
  dx_error_prefix(&e, "%s:%d", "scene.json", 12);
  DX_EXPECT(!strcmp(e.message, "scene.json:12: materials[1].kn: must be > 0, got -5"));
}

DX_TEST(error_null_is_allowed) {
  DX_EXPECT_INT(dx_error_set(NULL, DX_ERR_IO, "x"), DX_ERR_IO);
  dx_error_prefix(NULL, "y");
}

DX_TEST(status_names_are_distinct) {
  for (int a = DX_OK; a <= DX_ERR_INTERNAL; a++)
    for (int b = a + 1; b <= DX_ERR_INTERNAL; b++)
      DX_EXPECT(strcmp(dx_status_name((dx_status)a), dx_status_name((dx_status)b)) != 0);
}

DX_TEST(long_messages_are_truncated_not_overflowed) {
  dx_error e;
  char big[4000];
  memset(big, 'a', sizeof big - 1);
  big[sizeof big - 1] = 0;
  dx_error_set(&e, DX_ERR_IO, "%s", big);
  DX_EXPECT_INT(strlen(e.message), DX_ERROR_MESSAGE_MAX - 1);
}
