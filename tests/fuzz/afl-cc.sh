#!/bin/sh
# The C compiler of the AFL build (tools/fuzz.sh build): afl-clang-fast,
# except for engine/xfem/xfem_assemble.c, which clang 14's coverage
# instrumentation (AFL++ 4.04c's PCGUARD pass and clang's own
# -fsanitize-coverage alike) crashes on with an LLVM assertion
# (User::getOperand out of range).  That file is the XFEM assembly, no
# loader: compiled by plain clang it only goes uninstrumented.
for a in "$@"; do
  case "$a" in *xfem_assemble.c) exec clang "$@" ;; esac
done
exec afl-clang-fast "$@"
