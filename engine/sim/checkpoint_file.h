/* The checkpoint container (checkpoint_file.c): the 80-byte header, the
 * payload checksum, sections, and the atomic write (tmp, fsync, rename,
 * fsync of the folder) that every checkpoint file uses: the one-file
 * checkpoint, and over MPI ranks each rank's part and rank 0's manifest
 * (checkpoint.c, checkpoint_ranks.c; format in checkpoint.h).  Internal. */
#ifndef DX_ENGINE_SIM_CHECKPOINT_FILE_H
#define DX_ENGINE_SIM_CHECKPOINT_FILE_H

#include <stddef.h>
#include <stdint.h>

#include "base/bytes.h"
#include "base/error.h"

#define DX_CKPT_TAG(a, b, c, d) \
  ((uint32_t)(a) | (uint32_t)(b) << 8 | (uint32_t)(c) << 16 | (uint32_t)(d) << 24)
/* a section a reader must know, or refuse the file */
#define DX_CKPT_REQUIRED 1u
#define DX_CKPT_BOM 0x01020304u

typedef struct dx_ckpt_header {
  char magic[8];
  uint32_t format, bom;
  char version[16];
  uint64_t scene_hash, payload_len, checksum;
  uint32_t nsections, reserved0;
  uint64_t reserved[2];
} dx_ckpt_header;

typedef struct dx_ckpt_sec {
  uint32_t tag, flags;
  const unsigned char *data;
  size_t len;
} dx_ckpt_sec;

/* FNV-1a 64 of n bytes: good enough to detect damage (not an adversary). */
uint64_t dx_ckpt_fnv64(const void *data, size_t n);
/* Opens a section in b (returns where its length goes), closes it. */
size_t dx_ckpt_sec_begin(dx_bytes_writer *b, uint32_t tag, uint32_t flags, uint32_t *nsec);
void dx_ckpt_sec_end(dx_bytes_writer *b, size_t at);
/* The whole file into *data (malloc'd). */
dx_status dx_ckpt_load(const char *path, unsigned char **data, size_t *n, dx_error *err);
/* Writes PATH.tmp (header, then payload), flushes and fsyncs it, renames it
 * to path and fsyncs the folder: path is either the old file or the
 * complete new one.  The fault points "checkpoint-write" (tests). */
dx_status dx_ckpt_write_file(const char *path, const dx_ckpt_header *h, const void *payload,
                             size_t n, dx_error *err);

#endif
