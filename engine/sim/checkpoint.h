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
 *   later breakage state ("XFEM") can be added without breaking old files.
 *
 * Over ranks: the manifest is such a file without PART, VERT, CONT, HOLD and
 * BOND, with a required MANI (the parts) and, with breakage, BNDI (the
 * bonds by id); its XFEM section has no bodies.  A part is the same 80-byte
 * header with magic "DXCPART\0", format 1, the manifest's scene hash, and
 * a payload: u32 rank, u32 ranks, i64 step, u64 np, u64 nc; np particle
 * rows in id order (i32 id, parent, crack slot, group, material, nv; u32
 * flags; the 21 doubles of PART; f64 lx, ly, wx, wy [nv] each); nc contact
 * rows in (id_i, id_j) order (i32 id_i, id_j, age, slip; the 13 doubles of
 * CONT and the hold); u64 nb and nb XFEM body records (i32 particle id,
 * then the body as dx_bk_body_pack writes it). */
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
/* Over MPI ranks (sim->dist; dx_checkpoint_write otherwise), collective:
 * each rank writes its part, PATH.part-STEP-RANK-CHECKSUM beside path (its
 * particles, the contacts it computes, the XFEM bodies it holds), then
 * rank 0 writes path, the manifest (the shared state and each part's name,
 * size and checksum), and removes the parts of earlier generations.  Every
 * file is atomic as above, and the manifest is renamed into place only
 * once every part is: path names either the old complete set or the new
 * one.  dx_checkpoint_read reads a manifest on any rank count (one
 * included): the parts put together in id order.  Format: "Over ranks"
 * below. */
dx_status dx_checkpoint_write_ranks(const dx_sim *sim, const char *path, dx_error *err);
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
