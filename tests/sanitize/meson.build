# Canaries: programs with a deliberate bug, built only in the sanitize build.
# Each is registered with should_fail: true through expect_caught.sh, which
# fails only when the sanitizer caught the bug (its exit status and its
# message), so the suite fails if the sanitizers stop catching anything -
# a flag lost from meson.build, UBSan left to recover (no
# -fno-sanitize-recover and no halt_on_error), a runtime not linked, leak
# detection off.  docs/testing.md
canary_ub = executable('canary_ub', 'canary_ub.c')
canary_asan = executable('canary_asan', 'canary_asan.c')
canary_leak = executable('canary_leak', 'canary_leak.c')
expect_caught = files('expect_caught.sh')
# 2147483647 + 1 overflows int
test('canary_ub', find_program('bash'),
  args: [expect_caught, '87', 'runtime error: signed integer overflow', canary_ub, '2147483647', '1'],
  env: test_env, should_fail: true, timeout: 60)
# byte 16 of a 16-byte block
test('canary_asan', find_program('bash'),
  args: [expect_caught, '86', 'ERROR: AddressSanitizer: heap-buffer-overflow', canary_asan, '16', '16'],
  env: test_env, should_fail: true, timeout: 60)
# a 4096-byte block leaked: LSan runs at exit, lsan.supp loads and does not
# hide a leak of ours
test('canary_leak', find_program('bash'),
  args: [expect_caught, '85', 'ERROR: LeakSanitizer: detected memory leaks', canary_leak, '4096'],
  env: test_env, should_fail: true, timeout: 60)
