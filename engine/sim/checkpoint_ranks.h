/* Checkpoints over MPI ranks: the parts and their putting together
 * (checkpoint_ranks.c).  Internal to engine/sim: checkpoint.c writes the
 * manifest (dx_checkpoint_write_ranks) and reads either kind of file. */
#ifndef DX_ENGINE_SIM_CHECKPOINT_RANKS_H
#define DX_ENGINE_SIM_CHECKPOINT_RANKS_H

#include "engine/sim/checkpoint_file.h"
#include "engine/sim/sim.h"

/* a part's file name in the manifest (NUL-padded) */
#define DX_CKPT_PART_NAME 160

/* A written part, as the manifest names it. */
typedef struct dx_ckpt_part_info {
  char name[DX_CKPT_PART_NAME]; /* PATH's file name + ".part-STEP-RANK-CHECKSUM", beside it */
  uint64_t len, checksum;       /* of its payload */
  uint64_t np, nc;              /* its particles and contacts */
} dx_ckpt_part_info;

/* This rank's part of the checkpoint at path (sim over ranks), written
 * atomically; info says what the manifest records of it. */
dx_status dx_ckpt_part_write(const dx_sim *sim, const char *path, uint64_t scene_hash,
                             dx_ckpt_part_info *info, dx_error *err);
/* Removes the parts of path that are not in keep[0 .. nkeep-1] (the
 * generations before the manifest just written). */
void dx_ckpt_parts_prune(const char *path, const dx_ckpt_part_info *keep, int nkeep);

/* The one-file sections PART, VERT, CONT (and with breakage HOLD and BOND)
 * put together from the parts the manifest's MANI section names, each part
 * checked against the manifest (size, checksum, rank, step, scene); secs
 * holds them (nsecs sections), held the parts' XFEM bodies for
 * dx_breakage_take_held. */
typedef struct dx_ckpt_assembled {
  dx_bytes_writer secs, held;
  uint32_t nsecs;
} dx_ckpt_assembled;
dx_status dx_ckpt_assemble(const char *path, uint64_t scene_hash, const dx_ckpt_sec *mani,
                           const dx_ckpt_sec *wrld, const dx_ckpt_sec *bndi, int breakage,
                           dx_ckpt_assembled *out, dx_error *err);
void dx_ckpt_assembled_free(dx_ckpt_assembled *a);

#endif
