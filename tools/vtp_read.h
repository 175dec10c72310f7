/* A small reader of the ASCII VTK XML PolyData files the engine writes
 * (engine/output/output_vtk.c, docs/output-format.md): the Piece's counts and
 * every DataArray by name, as doubles.  It reads what dexfem writes (format
 * "ascii", one Piece, or a .pvtp of such pieces), not any VTK file: a binary
 * or appended array, or a file cut short, is an error naming the file and
 * the array. */
#ifndef DX_TOOLS_VTP_READ_H
#define DX_TOOLS_VTP_READ_H

#include <stddef.h>

typedef struct dx_vtp_array {
  char name[64];
  int ncomp;          /* NumberOfComponents (1 when absent) */
  size_t n;           /* number of values (tuples * ncomp) */
  double *v;
} dx_vtp_array;

typedef struct dx_vtp {
  long npoints, npolys, nlines;  /* the Piece's NumberOfPoints, ...Polys, ...Lines */
  int narrays;
  dx_vtp_array *arrays;
} dx_vtp;

/* Reads path into *out (zeroed first).  Returns 0, or -1 with a message in
 * why ("particles_3.vtp: DataArray 'fn': 12 values, the Piece needs 14").
 * A path ending in .pvtp (a snapshot over MPI ranks) reads every piece it
 * names, concatenated in its order (rank order) as one dataset: the counts
 * summed, connectivity and offsets renumbered. */
int dx_vtp_read(const char *path, dx_vtp *out, char *why, size_t nwhy);
/* The array called name, or NULL. */
const dx_vtp_array *dx_vtp_get(const dx_vtp *v, const char *name);
void dx_vtp_free(dx_vtp *v);

#endif
