#!/usr/bin/python3
"""Crash-consistent runs (docs/testing.md): runs killed with SIGKILL at named
fault points (base/fault.h: inside a checkpoint write between its write and
its rename, inside the fracture stage, while writing a series row or a whole
file) and at seeded random moments, 20 kills in all, each resumed with
--resume: every resumed run ends with the uninterrupted run's state hash and
series, and after every kill each file in the results folder is either absent
or one its reader accepts.  Then failed writes (an injected EIO, a file-size
limit with SIGXFSZ ignored, a read-only folder) stop the run with a message naming the file, and
the last good checkpoint still resumes to the right end.

usage: test_crash.py [FILTER]   (DX_BUILD_DIR: the build folder; run from the
source root, as meson test does).  Prints "N passed, N failed"."""
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET

BUILD = os.environ.get('DX_BUILD_DIR', 'build')
EXE = os.path.join(BUILD, 'dexfem')
FREE = ['scenes/examples/falling-box.json', '--set', 'output.interval=20']
results = {'passed': 0, 'failed': 0}


def run(args, fault=None, timeout=600, limit=None):
    env = dict(os.environ, OMP_NUM_THREADS='2')
    env.pop('DX_FAULT', None)
    if fault:
        env['DX_FAULT'] = fault

    def pre():
        if limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return subprocess.run([EXE, 'run'] + args + ['--quiet', '--no-figures'], env=env,
                          capture_output=True, text=True, timeout=timeout, preexec_fn=pre)


def state_hash(d):
    return json.load(open(os.path.join(d, 'run.json')))['counters']['state_hash']


def check_folder(d):
    """Every file present is one its reader accepts (a torn file would fail)."""
    bad = []
    for root, _, files in os.walk(d):
        for f in files:
            p = os.path.join(root, f)
            try:
                if f.endswith('.json'):
                    json.load(open(p))
                elif f.endswith(('.vtp', '.pvtp', '.pvd')):
                    ET.parse(p)
                elif f.endswith('.csv'):
                    lines = open(p).read().split('\n')
                    n = lines[0].count(',')
                    # complete rows only: a last line without its newline
                    # would be a torn write
                    assert lines[-1] == '', 'no newline at the end'
                    assert all(l.count(',') == n for l in lines[1:-1]), 'a row with the wrong field count'
            except Exception as e:  # noqa: BLE001 - any reader failure is the finding
                bad.append(f'{p}: {e}')
    return bad


def expect(cond, msg):
    if not cond:
        raise AssertionError(msg)


def kill_and_resume(args, out, faults, ref_dir, label):
    """Runs args into out under each fault in turn (a kill), resuming after
    each (`dexfem run SCENE --set ... --out DIR --resume`; the checkpoint it
    started from comes from the folder's own record), then to the
    end; returns the number of kills that happened."""
    kills = 0
    started = False
    # the scene and overrides again (a run killed before it wrote its record
    # has none to read), the checkpoint it started from not (--from and
    # --resume exclude each other: the record gives it)
    resume = [x for i, x in enumerate(args)
              if x != '--from' and (i == 0 or args[i - 1] != '--from')] + ['--resume']
    for fault in faults:
        if isinstance(fault, float):
            # a seeded random moment: SIGKILL from outside after `fault` s
            env = dict(os.environ, OMP_NUM_THREADS='2')
            env.pop('DX_FAULT', None)
            cmd = [EXE, 'run'] + (resume if started else args) + ['--quiet', '--no-figures']
            pr = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            time.sleep(fault)
            pr.send_signal(signal.SIGKILL)
            pr.wait()
            rc = pr.returncode
        else:
            r = run(resume if started else args, fault=fault)
            rc = r.returncode
        started = True
        if rc == -signal.SIGKILL:
            kills += 1
        elif rc != 0:
            raise AssertionError(f'{label}: {fault}: exit {rc}')  # the message is in the run's stderr
        bad = check_folder(out)
        expect(not bad, f'{label}: after {fault}: {bad}')
        if os.path.exists(os.path.join(out, 'run.json')):
            # the run finished before the fault was due (a random moment on a
            # fast machine): the next fault gets a fresh run to kill
            expect(state_hash(out) == state_hash(ref_dir), f'{label}: finished run, wrong hash')
            shutil.rmtree(out)
            started = False
    if not os.path.exists(os.path.join(out, 'run.json')):
        r = run(resume)
        expect(r.returncode == 0, f'{label}: final resume: {r.stderr}')
    expect(state_hash(out) == state_hash(ref_dir),
           f'{label}: hash {state_hash(out)} after {kills} kills, uninterrupted {state_hash(ref_dir)}')
    a = open(os.path.join(out, 'series.csv')).read()
    b = open(os.path.join(ref_dir, 'series.csv')).read()
    expect(a == b, f'{label}: series.csv differs from the uninterrupted run')
    return kills


def test_kills_at_fault_points_and_random_moments(tmp):
    ref = os.path.join(tmp, 'ref')
    r = run(FREE + ['--out', ref])
    expect(r.returncode == 0, r.stderr)
    rng = random.Random(20261217)
    # Counts start again in each resumed process, which goes on from its last
    # checkpoint (one every 20 rows): counts this small kill every process
    # before it can reach the end, so all 16 faults are kills.  The random
    # moments come first, while a process has the whole run ahead of it.
    # the random moments fall inside the run: fractions of the reference
    # run's own wall time (the command's start included)
    t0 = time.time()
    expect(run(FREE + ['--out', os.path.join(tmp, 'timed')]).returncode == 0, 'timed run')
    wall = time.time() - t0
    faults = [rng.uniform(0.1, 0.6) * wall for _ in range(3)]
    faults += ['kill:checkpoint-write:1', 'kill:series-row:3', 'kill:atomic-write:2']
    faults += [f'kill:series-row:{rng.randint(1, 19)}' for _ in range(5)]
    faults += [f'kill:checkpoint-write:{rng.randint(1, 2)}' for _ in range(3)]
    faults += [f'kill:atomic-write:{rng.randint(1, 3)}' for _ in range(2)]
    out = os.path.join(tmp, 'killed')
    kills = kill_and_resume(FREE + ['--out', out], out, faults, ref, 'free run')
    print(f'  free run: {kills} kills of {len(faults)} faults, resumed to the uninterrupted hash')
    # a random moment may still come after the process ended (that run is
    # then checked and started again): the 13 fault points always kill
    expect(kills >= 13, f'only {kills} of the faults killed the run')
    return kills


def test_kills_in_the_fracture_stage(tmp):
    """The small breakable scene from its BD confined checkpoint (the BE half
    of the paper's job), killed inside the fracture stage."""
    bd = os.path.join(tmp, 'bd')
    base = ['scenes/direct-shear-small-be.json', '--set', 'shear_box.rld_end=0.006',
            '--set', 'shear_box.output_rld=0.0002']
    r = run(base + ['--set', 'breakage.enabled=false', '--out', bd])
    expect(r.returncode == 0, r.stderr)
    ck = os.path.join(bd, 'checkpoint-confined.dxc')
    be = base + ['--from', ck]
    ref = os.path.join(tmp, 'be-ref')
    r = run(be + ['--out', ref])
    expect(r.returncode == 0, r.stderr)
    out = os.path.join(tmp, 'be-killed')
    # breakage.interval steps apart; the stage runs from the start of shearing
    faults = ['kill:fracture:3', 'kill:fracture:8', 'kill:fracture:2', 'kill:fracture:12']
    kills = kill_and_resume(be + ['--out', out], out, faults, ref, 'breakable run')
    print(f'  breakable run: {kills} kills in the fracture stage, resumed to the uninterrupted hash')
    expect(kills == 4, f'only {kills} fracture kills')
    return kills


def test_a_failed_fracture_check_stops_that_particle_not_the_run(tmp):
    """A particle's XFEM check that fails as a singular body does (its cracks
    cut a part off) is dropped: the particle is no longer checked, run.json
    counts it in failed_checks, and the run goes on to its end."""
    base = ['scenes/direct-shear-small-be.json', '--set', 'shear_box.rld_end=0.004',
            '--set', 'breakage.enabled=false']
    bd = os.path.join(tmp, 'bd')
    r = run(base + ['--out', bd])
    expect(r.returncode == 0, r.stderr)
    be = ['scenes/direct-shear-small-be.json', '--set', 'shear_box.rld_end=0.004', '--from',
          os.path.join(bd, 'checkpoint-confined.dxc')]
    ref, out = os.path.join(tmp, 'be-ref'), os.path.join(tmp, 'be-failed')
    r = run(be + ['--out', ref])
    expect(r.returncode == 0, r.stderr)
    a = json.load(open(os.path.join(ref, 'run.json')))['breakage']
    done = lambda x: x['checks'] + x['skipped'] + x['screened']
    expect(a['failed_checks'] == 0, 'failures in the reference run')
    # the 300th check and every later one fail as a singular body does; the
    # 20th assembly and every later one as an element with more DOFs than
    # its local arrays hold (too many cracks meeting in it)
    for fault in ('fail:xfem-check:300', 'fail:xfem-dofs:20'):
        r = run(be + ['--out', out, '--force'], fault=fault)
        expect(r.returncode == 0, f'{fault}: exit {r.returncode}: {r.stderr}')
        b = json.load(open(os.path.join(out, 'run.json')))['breakage']
        print(f"  reference: {done(a)} checks, failed {a['failed_checks']}; {fault}: {done(b)} checks, "
              f"failed {b['failed_checks']}")
        expect(b['failed_checks'] >= 1, f'{fault}: no failed check counted')
        expect(done(b) < done(a), f'{fault}: the failed particles were checked again')


def test_failed_writes_name_the_file_and_keep_the_last_checkpoint(tmp):
    ref = os.path.join(tmp, 'ref2')
    expect(run(FREE + ['--out', ref]).returncode == 0, 'reference run')
    # an injected EIO in the second checkpoint write: the first stays usable
    out = os.path.join(tmp, 'eio')
    r = run(FREE + ['--out', out], fault='fail:checkpoint-write:2')
    expect(r.returncode == 1, f'exit {r.returncode}')
    expect('checkpoint-last.dxc.tmp' in r.stderr and 'Input/output error' in r.stderr,
           f'message: {r.stderr.strip()}')
    expect(r.stderr.startswith('dexfem run:'), f'message: {r.stderr!r}')
    r = run(FREE + ['--out', out, '--resume'])
    expect(r.returncode == 0 and state_hash(out) == state_hash(ref), f'resume: {r.stderr}')
    # an injected EIO on a series row
    out = os.path.join(tmp, 'eio-row')
    r = run(FREE + ['--out', out], fault='fail:series-row:30')
    expect(r.returncode == 1 and 'series.csv' in r.stderr, f'message: {r.stderr.strip()}')
    # a file-size limit (SIGXFSZ ignored: write() fails with EFBIG)
    out = os.path.join(tmp, 'fsize')
    r = run(FREE + ['--out', out], limit=48 * 1024)
    expect(r.returncode == 1 and 'File too large' in r.stderr and out in r.stderr,
           f'message: {r.stderr.strip()}')
    expect(not check_folder(out), f'torn files: {check_folder(out)}')
    # a read-only folder: root ignores the permission bits, so the folder is
    # a tmpfs remounted read-only (skipped where mounting is not allowed)
    mnt = os.path.join(tmp, 'ro')
    os.makedirs(mnt)
    if subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=64m', 'tmpfs', mnt],
                      capture_output=True).returncode != 0:
        print('  read-only folder: skipped (this machine does not let the test mount a tmpfs)')
        return
    try:
        out = os.path.join(mnt, 'run')
        r = run(FREE + ['--out', out], fault='kill:series-row:100')
        expect(r.returncode == -signal.SIGKILL, f'exit {r.returncode}')
        before = sorted(os.listdir(out))
        expect(subprocess.run(['mount', '-o', 'remount,ro', mnt]).returncode == 0, 'remount ro')
        r = run(['--out', out, '--resume'])
        expect(r.returncode == 1 and 'Read-only file system' in r.stderr and out in r.stderr,
               f'read-only resume: exit {r.returncode}: {r.stderr.strip()}')
        expect(sorted(os.listdir(out)) == before, 'the read-only folder changed')
        expect(subprocess.run(['mount', '-o', 'remount,rw', mnt]).returncode == 0, 'remount rw')
        r = run(['--out', out, '--resume'])
        expect(r.returncode == 0 and state_hash(out) == state_hash(ref),
               f'resume after the folder is writable again: {r.stderr}')
    finally:
        subprocess.run(['umount', mnt], capture_output=True)


def test_a_killed_rank_stops_the_job_and_its_checkpoint_resumes(tmp):
    """Over MPI ranks (docs/scale-out.md): SIGKILL to rank 1 of 2 at its 45th
    series row ends the job with a non-zero status within a bounded time and
    a message naming the rank; the last checkpoint (row 40) resumes on 3
    ranks to the uninterrupted run's hash and series."""
    mpi = os.environ.get('DX_MPI_RUN')
    if not mpi:
        print('  skipped: this build has no MPI (DX_MPI_RUN unset)')
        return
    args = ['scenes/direct-shear-small.json', '--set', 'shear_box.rld_end=0.006',
            '--set', 'shear_box.output_rld=0.0001', '--threads', '1']
    ref, out = os.path.join(tmp, 'ref'), os.path.join(tmp, 'out')
    r = run(args + ['--out', ref])
    expect(r.returncode == 0, f'the one-rank run: {r.stderr}')
    env = dict(os.environ, OMP_NUM_THREADS='1', DX_FAULT='kill:row:45:1')
    t0 = time.time()
    r = subprocess.run(['bash', mpi, '2', EXE, 'run'] + args + ['--out', out, '--quiet', '--no-figures'],
                       env=env, capture_output=True, text=True, timeout=300)
    took, killed_rc = time.time() - t0, r.returncode
    text = r.stdout + r.stderr
    expect(r.returncode != 0, 'the job with a killed rank exited 0')
    expect('rank 1' in text, f'no message names rank 1: {text[-600:]}')
    expect(not os.path.exists(os.path.join(out, 'run.json')), 'a run.json after the kill')
    expect(os.path.exists(os.path.join(out, 'checkpoint-last.dxc')), 'no checkpoint to resume')
    bad = check_folder(out)
    expect(not bad, f'after the kill: {bad}')
    env.pop('DX_FAULT')
    r = subprocess.run(['bash', mpi, '3', EXE, 'run', '--out', out, '--resume', '--quiet', '--no-figures'],
                       env=env, capture_output=True, text=True, timeout=300)
    expect(r.returncode == 0, f'the resume on 3 ranks: {r.stdout[-400:]} {r.stderr[-400:]}')
    expect(state_hash(out) == state_hash(ref),
           f'hash {state_hash(out)} resumed on 3 ranks, uninterrupted {state_hash(ref)}')
    a = open(os.path.join(out, 'series.csv')).read()
    b = open(os.path.join(ref, 'series.csv')).read()
    expect(a == b, 'series.csv differs from the uninterrupted run')
    # the snapshots of 2 ranks before the checkpoint and of 3 after it: every
    # .pvtp's pieces there, the collections naming files that are there
    chk = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'tools', 'plot', 'check_vtk.py')
    r = subprocess.run([sys.executable, chk, out], capture_output=True, text=True, timeout=120)
    expect(r.returncode == 0, f'the snapshots after the resume on 3 ranks: {r.stderr[-600:]}')
    print(f'  the job with the killed rank ended {took:.1f} s after its start (exit {killed_rc})')


def main():
    flt = sys.argv[1] if len(sys.argv) > 1 else ''
    tests = [(n, f) for n, f in sorted(globals().items()) if n.startswith('test_') and flt in n]
    for name, fn in tests:
        tmp = tempfile.mkdtemp(prefix='dexfem-crash-')
        t0 = time.time()
        try:
            fn(tmp)
            print(f'ok      {name} ({time.time() - t0:.2f} s)')
            results['passed'] += 1
        except Exception as e:  # noqa: BLE001
            print(f'not ok  {name}: {e}')
            results['failed'] += 1
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    print(f"{results['passed']} passed, {results['failed']} failed")
    return 1 if results['failed'] or not tests else 0


if __name__ == '__main__':
    sys.exit(main())
