/* Fuzz targets of the loaders (docs/fuzzing.md).  Each takes one input of
 * any bytes and returns 0; a crash, a sanitizer report or a hang is the
 * failure.  fuzz_main.c replays a corpus with them (test fuzz_corpus) or,
 * built with afl-cc (tools/fuzz.sh), runs one under AFL++. */
#ifndef DX_TESTS_FUZZ_H
#define DX_TESTS_FUZZ_H

#include <stddef.h>
#include <stdint.h>

int dx_fuzz_scene(const uint8_t *data, size_t n);
int dx_fuzz_sif(const uint8_t *data, size_t n);
int dx_fuzz_brazilian(const uint8_t *data, size_t n);
int dx_fuzz_checkpoint(const uint8_t *data, size_t n);
int dx_fuzz_pairs(const uint8_t *data, size_t n);

/* The scenes the checkpoint target restores into (byte 0 of an input picks
 * one): a file relative to the source root and one --set override. */
#define DX_FUZZ_NCKPT_SCENES 2
extern const char *const dx_fuzz_ckpt_scenes[DX_FUZZ_NCKPT_SCENES][2];
/* Writes a seed of the checkpoint target: byte `which`, then the checkpoint
 * of that scene after `steps` steps.  0 or -1 (message on stderr). */
int dx_fuzz_make_checkpoint(int which, long steps, const char *out);

#endif
