#!/usr/bin/env bash
# expect_caught.sh EXITCODE PATTERN PROGRAM ARGS...
# Runs a sanitizer canary with the suite's sanitizer options plus a
# distinctive exit code, and fails (exits with the canary's status) only
# when the sanitizer caught it: the status is EXITCODE and stderr contains
# PATTERN.  Anything else - the canary ran to the end, or died of something
# other than the sanitizer (a crash, a missing library) - exits 0, which the
# test's should_fail: true reports as an unexpected pass, failing the suite.
set -u
want="$1" pattern="$2"
shift 2
# the suite's options stay in force; a later key overrides an earlier one
export ASAN_OPTIONS="${ASAN_OPTIONS:-}:exitcode=$want"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-}:exitcode=$want"
err=$(mktemp)
trap 'rm -f "$err"' EXIT
"$@" 2>"$err"
rc=$?
cat "$err" >&2
if [ "$rc" -eq "$want" ] && grep -q -- "$pattern" "$err"; then
  echo "caught: exit status $rc, stderr has '$pattern'" >&2
  exit "$rc"
fi
echo "NOT caught by the sanitizer: exit status $rc (wanted $want), stderr $(grep -c -- "$pattern" "$err") lines with '$pattern'" >&2
exit 0
