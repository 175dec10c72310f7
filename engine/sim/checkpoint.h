/* Checkpoints: the whole dynamic state of a world in one binary file, so a
 * run can restart from it (the confined sample shared by the breakage
 * disabled and enabled tests, or the last state of an interrupted run).
 * Format and guarantees: docs/direct-shear.md, "Checkpoints".
 *
 * Layout (host byte order, recorded and checked):
 *   header, 80 bytes: magic "DXCHKPT\0", format version (u32), byte-order
 *   mark 0x01020304 (u32), dexfem version string (char[16]), hash of the
 *   resolved scene (u64), payload length (u64), 64-bit checksum of the
 *   payload (u64), section count (u32), the state's class (u32: which scene
 *   keys may differ, docs/direct-shear.md; 0 in older files), reserved (u64 x 2);
 *   payload: sections, each a tag (u32, 4 ASCII letters), flags (u32, bit 0
 *   = required: a reader that does not know the tag must refuse the file),
 *   length (u64) and the bytes.  Unknown optional sections are skipped, so a
 *   later breakage state ("XFEM") can be added without breaking old files. */
#ifndef DX_ENGINE_CHECKPOINT_H
#define DX_ENGINE_CHECKPOINT_H

#include <stdint.h>

#include "engine/sim/sim.h"

/* 2: the contact force vector is no longer stored; 3: masses and forces per
 * unit out-of-plane thickness (a format-2 file of a unit-thickness scene
 * holds the same values and is read) */
#define DX_CHECKPOINT_FORMAT 3u

/* Writes PATH.tmp, flushes and fsyncs it, then renames it to path: path is
 * either the old file or the complete new one, never a partial file. */
dx_status dx_checkpoint_write(const dx_sim *sim, const char *path, dx_error *err);
/* Restores the state written by dx_checkpoint_write into w, created from the
 * same scene (dx_world_create).  Refuses (DX_ERR_CHECKPOINT, naming the
 * file and what is wrong) a damaged, truncated, foreign, newer-format or
 * other-scene file; w is left unchanged when the file is refused before any
 * state is applied (every check runs first). */
dx_status dx_checkpoint_read(dx_sim *sim, const char *path, dx_error *err);
/* Hash of the resolved scene as a checkpoint of any state (class 0) sees it:
 * every key except those that may differ between runs from one checkpoint
 * (breakage, xfem, output, threads, name, time.steps, time.duration; a
 * checkpoint at the start of shearing also leaves out shear_box.sigma_v,
 * rld_end and rld_rate).  0 for a scene built in code (no JSON tree).  A
 * refusal names the differing keys from the file's scene (section SCNJ). */
uint64_t dx_checkpoint_scene_hash(const dx_scene *scene);

#endif
