/* Shared by tools/cmd_sif.c and tools/cmd_brazilian.c (tools/cmd_xfem_io.c). */
#ifndef DX_TOOLS_CMD_XFEM_IO_H
#define DX_TOOLS_CMD_XFEM_IO_H

#include <cjson/cJSON.h>

#include "engine/xfem/xfem.h"

/* The XFEM scene at path for command cmd ("sif", "brazilian"), whose "test"
 * must be test (DX_XFEM_TEST_*); NULL after printing why not. */
dx_xfem_scene *dx_cmd_xfem_load(const char *cmd, const char *path, int test);
/* Prints root on stdout and deletes it; 0, or 1 after a message. */
int dx_cmd_print_json(const char *cmd, cJSON *root);

#endif
