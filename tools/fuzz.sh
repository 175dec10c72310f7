#!/usr/bin/env bash
# Fuzzing the loaders with AFL++ (docs/fuzzing.md).  Needs the Debian package
# afl++ (apt-get install afl++); the test suite does not: test fuzz_corpus
# replays the committed corpus with the ordinary build.
#
#   tools/fuzz.sh build                  builds the targets with afl-gcc-fast in $FUZZ_BUILD
#   tools/fuzz.sh run TARGET SECONDS     fuzzes TARGET (scene, sif, brazilian, checkpoint,
#                                        pairs) for SECONDS from tests/fuzz/corpus/TARGET,
#                                        findings in $FUZZ_OUT/TARGET/default/{crashes,hangs}
#   tools/fuzz.sh replay [BUILD]         replays every queue entry, crash and hang of
#                                        $FUZZ_OUT through BUILD's fuzz_replay (default
#                                        build-sanitize: ASan and UBSan see what AFL's
#                                        uninstrumented-for-memory run could not)
#   tools/fuzz.sh stats                  execs_done and findings per target
#
# FUZZ_BUILD (build-afl) and FUZZ_OUT (fuzz-out) are relative to the checkout.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${FUZZ_BUILD:-build-afl}
out=${FUZZ_OUT:-fuzz-out}
targets="scene sif brazilian checkpoint pairs"

case "${1:-}" in
  build)
    command -v afl-clang-fast >/dev/null || { echo "fuzz.sh: afl-clang-fast not found: apt-get install afl++" >&2; exit 2; }
    # afl-clang-fast (LLVM mode, OpenMP from libomp-dev): Debian 12's
    # afl-gcc-fast plugin refuses its own gcc ("GCC and plugin have
    # incompatible versions"); tests/fuzz/afl-cc.sh says which file is left
    # uninstrumented and why.  debugoptimized keeps the asserts, which AFL
    # sees as crashes.
    if [ ! -f "$build/build.ninja" ]; then
      CC="$PWD/tests/fuzz/afl-cc.sh" meson setup "$build" --buildtype=debugoptimized -Dbench=false >&2
    fi
    ninja -C "$build" tests/fuzz/fuzz_replay >&2
    ;;
  run)
    t=${2:?target}; secs=${3:?seconds}
    case " $targets " in *" $t "*) ;; *) echo "fuzz.sh: unknown target $t" >&2; exit 2;; esac
    mkdir -p "$out"
    # a shared machine: no CPU pinning, no frequency or core-dump checks;
    # -G: the seeds are below 64 KB, mutants stay there; -t: a scene that
    # takes longer than 2 s is a hang worth reporting; an existing output
    # folder is resumed (its queue, not the seeds, is the start)
    AFL_NO_UI=1 AFL_SKIP_CPUFREQ=1 AFL_NO_AFFINITY=1 AFL_I_DONT_CARE_ABOUT_MISSING_CRASHES=1 \
      AFL_AUTORESUME=1 OMP_NUM_THREADS=1 \
      afl-fuzz -i "tests/fuzz/corpus/$t" -o "$out/$t" -V "$secs" -t 2000 -G 65536 -m none \
      -- "$build/tests/fuzz/fuzz_replay" "$t"
    ;;
  replay)
    rb=${2:-build-sanitize}
    ninja -C "$rb" tests/fuzz/fuzz_replay >&2
    rc=0
    for t in $targets; do
      for d in queue crashes hangs; do
        dir="$out/$t/default/$d"
        [ -d "$dir" ] && [ -n "$(ls -A "$dir" 2>/dev/null | grep -v README)" ] || continue
        echo "== $t $d"
        ASAN_OPTIONS=halt_on_error=1:detect_leaks=1 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
          "$rb/tests/fuzz/fuzz_replay" "$t" "$dir" || rc=1
      done
    done
    exit $rc
    ;;
  stats)
    for t in $targets; do
      f="$out/$t/default/fuzzer_stats"
      [ -f "$f" ] || continue
      printf '%-11s %s\n' "$t" "$(grep -E '^(execs_done|execs_per_sec|corpus_count|saved_crashes|saved_hangs|run_time) ' "$f" | awk '{printf "%s=%s ", $1, $3}')"
    done
    ;;
  *)
    sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
    ;;
esac
