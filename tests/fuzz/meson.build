# The loaders' fuzz targets (docs/fuzzing.md).  Here the driver replays the
# committed corpus, every target on corpus/<target>/ (a crash or, in the
# sanitize build, a sanitizer report fails the test); tools/fuzz.sh builds
# the same driver with afl-cc for AFL++.
fuzz_replay = executable('fuzz_replay', ['fuzz_main.c', 'fuzz_targets.c'],
  c_args: ['-DDX_SOURCE_ROOT="' + meson.project_source_root() + '"'],
  dependencies: dexfem_dep)
test('fuzz_corpus', fuzz_replay, args: ['all', meson.current_source_dir() / 'corpus'],
  workdir: meson.project_source_root(), env: test_env, timeout: 120)
