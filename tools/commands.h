/* The dexfem subcommands.  Each takes the arguments after its name and
 * returns the process exit status (0 ok, 1 failure, 2 usage error).  All
 * reporting is here in tools/: the library itself never prints. */
#ifndef DX_TOOLS_COMMANDS_H
#define DX_TOOLS_COMMANDS_H

#include <stdio.h>

int dx_cmd_run(int argc, char **argv);
int dx_cmd_contact(int argc, char **argv);
int dx_cmd_sif(int argc, char **argv);
int dx_cmd_brazilian(int argc, char **argv);
/* dexfem export RUN --snapshot N --csv: a snapshot's VTK files as CSV */
int dx_cmd_export(int argc, char **argv);
/* dexfem bench KIND: dispatches to the entry points of bench/bench.h */
int dx_cmd_bench(int argc, char **argv);
/* Each command's usage with every option (`dexfem COMMAND --help`, `dexfem
 * help`). */
void dx_cmd_run_usage(FILE *f);
void dx_cmd_contact_usage(FILE *f);
void dx_cmd_sif_usage(FILE *f);
void dx_cmd_brazilian_usage(FILE *f);
void dx_cmd_bench_usage(FILE *f);

#endif
