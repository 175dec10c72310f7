# One executable per module: tests/test_<name>.c with the shared harness.
# `meson test NAME` runs one; `build/tests/test_NAME FILTER` runs the cases
# whose name contains FILTER.
dx_tests = ['error', 'json', 'scene', 'narrow', 'broad', 'kernels',
            'physics', 'determinism', 'contact_cli', 'shear', 'checkpoint',
            'generate', 'analysis', 'output', 'breakage',
            'xfem_mesh', 'xfem_sif', 'xfem_grow', 'xfem_brazilian', 'xfem_flaw', 'plot', 'api', 'export_cli', 'hard']
# seconds each test may take on the 2-core CI machine
slow = {'physics': 900, 'shear': 1200, 'breakage': 1200, 'xfem_sif': 900,
        'xfem_brazilian': 900, 'determinism': 600, 'plot': 600, 'api': 600}
test_env = ['DX_BUILD_DIR=' + meson.project_build_root(), 'OMP_WAIT_POLICY=passive']
# In a sanitize build every test below runs instrumented, the ones that start
# other programs included: contact_cli's build/dexfem is instrumented too and
# gets the same options; the python3 that output, breakage and plot start
# is not instrumented (nothing preloads the runtime into it) and only reads
# the files the instrumented code wrote.
if get_option('sanitize')
  # The first error ends the test with a non-zero status and a full stack;
  # leaks are errors too.  lsan.supp says which leaks are not ours, and why.
  # UBSan's halt_on_error=1 is a second guard beside -fno-sanitize-recover=all;
  # abort_on_error=0 (exit, not SIGABRT) keeps the exit status that
  # sanitize/expect_caught.sh checks.
  test_env += ['ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:abort_on_error=0',
               'UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1',
               'LSAN_OPTIONS=suppressions=' + meson.current_source_dir() / 'sanitize' / 'lsan.supp']
endif
# the API test stops a run from a second thread
extra_deps = {'api': [dependency('threads')]}
foreach t : dx_tests
  exe = executable('test_' + t, ['test_' + t + '.c', 'harness.c'],
    dependencies: [dexfem_dep] + extra_deps.get(t, []),
    include_directories: include_directories('.'))
  test(t, exe, workdir: meson.project_source_root(), env: test_env, timeout: slow.get(t, 300))
endforeach

# Tests of the distributed world (docs/testing.md, "Multi-rank tests"):
# each links tests/mpi/ranks.c, so its main starts MPI and every rank runs
# every case; a case fails when it failed on any rank.  Each is a test NAME
# run alone like the ones above (one process: the serial build's path, or
# MPI's singleton in an MPI build), and, when MPI was found and Open MPI's
# mpirun is there, NAME_np1 .. NAME_np4 (suite `mpi`) through
# tests/mpi/run.sh, which holds every mpirun flag.  A new one: add
# tests/test_NAME.c and a line here.  timeout: seconds per run on the
# 2-core CI machine; ranks: the rank counts, when not mpi_ranks.
# dist: 2, 3 and 4 ranks (alone, `dist`, it is the one-rank run; under
# mpirun on one rank it would be the same again); in the sanitize build 2
# ranks only: its run cases take one to two minutes a rank count there, and
# the release suite checks 2 to 4
mpi_tests = {'comm': {'timeout': 60}, 'decomp': {'timeout': 120},
             'dist': {'timeout': 900, 'ranks': [2, 3, 4], 'sanitize_ranks': [2]}}
mpi_ranks = [1, 2, 3, 4]
mpirun = find_program('mpirun', required: false)
mpi_run = mpi_dep.found() and mpirun.found()
# run.sh's flags are Open MPI's (--oversubscribe, --allow-run-as-root)
if mpi_run and not run_command(mpirun, '--version', check: false).stdout().contains('Open MPI')
  warning('mpirun is not Open MPI\'s: the multi-rank tests are not registered')
  mpi_run = false
endif
mpi_run_sh = files('mpi/run.sh')
# In the sanitize build Open MPI leaks at exit; tests/sanitize/lsan.supp
# suppresses leaks allocated inside its libraries.  A suppression matches a
# frame of the leak's stack, but the fast unwinder stops at Open MPI's
# plugins (built without frame pointers) a frame or two below malloc, so
# the stacks never reach libmpi: fast_unwind_on_malloc=0 (the slow, exact
# unwinder) gives them every frame.  It makes every malloc slower (4 ranks:
# 1.2 s a run instead of 0.6 s on the 2-core VM), which only these pay.
mpi_env = []
foreach e : test_env
  mpi_env += e.startswith('ASAN_OPTIONS=') ? e + ':fast_unwind_on_malloc=0' : e
endforeach
# dist reads the snapshots' pieces with the CLI's reader (tools/vtp_read.c)
mpi_extra_src = {'dist': files('../tools/vtp_read.c')}
foreach t, o : mpi_tests
  exe = executable('test_' + t, ['test_' + t + '.c', 'harness.c', 'mpi/ranks.c'] + mpi_extra_src.get(t, []),
    dependencies: [dexfem_dep] + extra_deps.get(t, []),
    include_directories: include_directories('.', '../tools'))
  test(t, exe, workdir: meson.project_source_root(), env: mpi_env,
    timeout: o.get('timeout', 300))
  if mpi_run
    foreach n : (get_option('sanitize') ? o.get('sanitize_ranks', o.get('ranks', mpi_ranks)) : o.get('ranks', mpi_ranks))
      test(t + '_np' + n.to_string(), find_program('bash'),
        args: [mpi_run_sh, n.to_string(), exe], suite: 'mpi',
        workdir: meson.project_source_root(), env: mpi_env, timeout: o.get('timeout', 300))
    endforeach
  endif
endforeach

# Allocation-failure injection on the loaders (tests/test_alloc.c): the
# allocation functions are wrapped at link time so the n-th one can fail.
alloc_wrap = []
foreach f : ['malloc', 'calloc', 'realloc', 'aligned_alloc', 'posix_memalign', 'strdup', 'strndup']
  alloc_wrap += '-Wl,--wrap=' + f
endforeach
test('alloc', executable('test_alloc', ['test_alloc.c', 'harness.c'],
    dependencies: [dexfem_dep], include_directories: include_directories('.'),
    link_args: alloc_wrap),
  workdir: meson.project_source_root(), env: test_env, timeout: 300)

# The layering rules of docs/architecture.md on this tree and its objects,
# and a tree built to break them (so the check is known to fail).
py3 = find_program('python3')
test('layers', py3, args: [files('../tools/check_layers.py'), meson.project_source_root(),
                           meson.project_build_root()], depends: libdexfem, timeout: 120)
test('layers_self_test', py3, args: [files('../tools/check_layers.py'), '--self-test'], timeout: 60)

if get_option('sanitize')
  subdir('sanitize')
endif

subdir('fuzz')

# The Python module (python/dexfem, ctypes) over this build's shared library.
# Not in a sanitize build: the Python process would load the instrumented
# library without the ASan runtime, which ASan refuses (as for 'install').
# Runs killed with SIGKILL at fault points and resumed (docs/testing.md):
# the release build only (it runs the dexfem command some 30 times).
if not get_option('sanitize')
  # DX_MPI_RUN: the multi-rank launcher when the build has MPI (the killed
  # rank's case; without it that case is skipped and says so)
  crash_env = ['DX_BUILD_DIR=' + meson.project_build_root(), 'OMP_WAIT_POLICY=passive']
  if mpi_run
    crash_env += 'DX_MPI_RUN=' + (meson.current_source_dir() / 'mpi' / 'run.sh')
  endif
  test('crash', find_program('/usr/bin/python3', 'python3'), args: [files('test_crash.py')],
    workdir: meson.project_source_root(),
    env: crash_env,
    depends: [dexfem_exe], timeout: 600)
endif

if not get_option('sanitize')
  test('python', find_program('/usr/bin/python3', 'python3'), args: [files('test_python.py')],
    workdir: meson.project_source_root(),
    env: ['DEXFEM_LIB=' + libdexfem.get_shared_lib().full_path(),
          'PYTHONPATH=' + meson.project_source_root() / 'python',
          'DX_BUILD_DIR=' + meson.project_build_root(), 'OMP_WAIT_POLICY=passive'],
    depends: [libdexfem.get_shared_lib(), dexfem_exe], timeout: 300)
endif

# tools/envelope.py on the small shear scene (two stresses, one seed, 1 % RLD):
# its table against the runs' series.csv and the fit through the two points.
# Not in a sanitize build: it only runs build/dexfem, which the other tests
# already check instrumented, and the instrumented runs would be slow.
if not get_option('sanitize')
  test('envelope', find_program('/usr/bin/python3', 'python3'), args: [files('test_envelope.py')],
    workdir: meson.project_source_root(),
    env: ['DX_BUILD_DIR=' + meson.project_build_root(), 'OMP_WAIT_POLICY=passive'],
    depends: [dexfem_exe], timeout: 120)
endif

# The installed library and its pkg-config file, used by a program outside the tree.
# Not in a sanitize build: the outside program links the instrumented library
# without the ASan runtime first, which ASan refuses (the library itself is
# what the other tests check under the sanitizers).
if not get_option('sanitize')
  test('install', find_program('bash'),
    args: [files('install/check_install.sh'), meson.project_build_root(), meson.project_source_root()],
    timeout: 300, is_parallel: false)
endif
