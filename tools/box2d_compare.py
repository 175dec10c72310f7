#!/usr/bin/python3
"""dexfem against Box2D v3 on the same scene: a pyramid of 1 m boxes under
gravity on a static ground (Box2D's "large pyramid" benchmark layout; docs/
benchmarks.md, "Against Box2D").  Reports the cost per simulated second at
equal penetration.

Box2D is not part of this repository: point --box2d at a checkout of
https://github.com/erincatto/box2d (v3.x, the API of v3.1/v3.2).  The script
builds its library with cmake (no samples, no tests) under --build, compiles
tools/box2d_pyramid.c against it, and runs

  Box2D:  box2d_pyramid ROWS DURATION HZ SUBSTEPS   (one thread, no sleeping;
          its timer covers b2World_Step only; dexfem's "stepping time" is
          the sum of its pipeline stages in run.json, the same work)
  dexfem: dexfem run PYRAMID.json --threads 1 --set materials[0].kn=...

dexfem's penetration is set by the contact stiffness (depth ~ load / kn):
the first run at --kn (N/m per m) measures the largest overlap depth in the
settled second half, and a second run at kn x (depth / Box2D's largest
penetration) brings it to Box2D's; steps grow as sqrt(kn).  Box2D's
penetration is set by its soft contact (contact hertz, damping ratio,
pushout speed) and its linear slop, not by a stiffness.

Penetration measures: Box2D's is -separation at the manifold points (the
deepest points, up to two per contact); dexfem's is A/L, the mean depth of
the overlap along its chord (the series' overlap_mean / overlap_max times the
equal-area diameter of a 1 m box, 1.128 m).  For a flat box-on-box contact
the two agree; when a box tilts the point depth is the larger.

usage: tools/box2d_compare.py --box2d DIR [--build DIR] [--rows 20]
          [--duration 10] [--hz 60] [--substeps 4,8] [--dt-safety 0.1,0.3]
          [--kn 2e7] [--reps 3] [--exe build/dexfem] [--out results/box2d-compare]
       tools/box2d_compare.py --write-scene FILE [--rows 20] [--duration 10]
          (the dexfem scene only; scenes/examples/pyramid-20.json is
          `--write-scene scenes/examples/pyramid-20.json`)"""
import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# the layout of bench/bench_step.c make_pyramid and tools/box2d_pyramid.c:
# boxes 1 cm apart in a row, rows 1 mm apart, so nothing touches at t = 0
PITCH, LIFT, Y0 = 1.01, 1.001, 0.5005
D_BOX = math.sqrt(4 / math.pi)  # equal-area diameter of a 1 m box, m


def pyramid_scene(rows, duration, kn=2e7, interval=100):
    parts = []
    for k in range(rows):
        for q in range(rows - k):
            cx, cy = PITCH * (q + 0.5 * k), Y0 + LIFT * k
            parts.append({'vertices': [[round(cx - 0.5, 12), round(cy - 0.5, 12)],
                                       [round(cx + 0.5, 12), round(cy - 0.5, 12)],
                                       [round(cx + 0.5, 12), round(cy + 0.5, 12)],
                                       [round(cx - 0.5, 12), round(cy + 0.5, 12)]]})
    x1 = PITCH * rows + 2
    return {'name': f'pyramid-{rows}', 'gravity': [0, -9.81], 'time': {'duration': duration},
            'materials': [{'name': 'rock', 'density': 2500, 'kn': kn, 'ks': kn, 'mu': 0.6,
                           'mu_wall': 0.6, 'damping': 0.7}],
            'particles': parts,
            'walls': [{'name': 'ground', 'vertices': [[-2, -1], [x1, -1], [x1, 0], [-2, 0]]}],
            'output': {'interval': interval}}


def write_scene(path, rows, duration):
    sc = pyramid_scene(rows, duration)
    with open(path, 'w') as f:
        f.write(f'// A pyramid of {rows} rows of 1 m boxes under gravity on a static ground: the scene\n'
                '// a Box2D user knows (its "large pyramid" benchmark, 100 rows there).  Boxes 1 cm\n'
                '// apart in a row, rows 1 mm apart, so nothing touches at t = 0.  Written by\n'
                f'//   tools/box2d_compare.py --write-scene {os.path.relpath(path, ROOT)} --rows {rows}'
                f' --duration {duration:g}\n'
                '// and run against Box2D by tools/box2d_compare.py (docs/benchmarks.md, "Against Box2D").\n')
        # one box a line: a readable file
        head = json.dumps({k: v for k, v in sc.items() if k not in ('particles', 'walls', 'output')})
        f.write(head[:-1] + ',\n  "particles": [\n')
        f.write(',\n'.join('    ' + json.dumps(p) for p in sc['particles']))
        f.write('\n  ],\n  "walls": ' + json.dumps(sc['walls']) + ',\n  "output": '
                + json.dumps(sc['output']) + '\n}\n')


def build_box2d(a):
    lib = os.path.join(a.build, 'src', 'libbox2d.a')
    if not os.path.exists(lib):
        subprocess.run(['cmake', '-S', a.box2d, '-B', a.build, '-DCMAKE_BUILD_TYPE=Release',
                        '-DBOX2D_SAMPLES=OFF', '-DBOX2D_UNIT_TESTS=OFF', '-DBOX2D_BENCHMARKS=OFF',
                        '-DBOX2D_VALIDATE=OFF'], check=True)
        subprocess.run(['cmake', '--build', a.build, '--target', 'box2d', '-j', a.jobs], check=True)
    exe = os.path.join(a.build, 'box2d_pyramid')
    src = os.path.join(ROOT, 'tools', 'box2d_pyramid.c')
    if not os.path.exists(exe) or os.path.getmtime(exe) < os.path.getmtime(src):
        subprocess.run([os.environ.get('CC', 'cc'), '-O2', '-std=c17', '-Wall', '-Wextra',
                        '-D_POSIX_C_SOURCE=200809L', '-I', os.path.join(a.box2d, 'include'), src, lib,
                        '-lm', '-o', exe], check=True)
    return exe


def run_box2d(exe, rows, duration, hz, substeps):
    out = subprocess.run([exe, str(rows), str(duration), str(hz), str(substeps)], check=True,
                         capture_output=True, text=True).stdout
    return {k: float(v) for k, v in (t.split('=') for t in out.split())}


def run_dexfem(a, scene, kn, tag, dts=0.1):
    d = os.path.join(a.out, tag)
    cmd = [a.exe, 'run', scene, '--out', d, '--no-figures', '--quiet', '--threads', '1', '--force',
           '--set', f'materials[0].kn={kn:.17g}', '--set', f'materials[0].ks={kn:.17g}',
           '--set', f'time.dt_safety={dts:g}']
    subprocess.run(cmd, check=True)
    rj = json.load(open(os.path.join(d, 'run.json')))
    c = rj['counters']
    # the pipeline's stages only: what Box2D's timer covers (b2World_Step),
    # without the series rows' analysis, the output and the world's creation
    step_s = sum(st['seconds'] for st in rj['stages'])
    with open(os.path.join(d, 'series.csv')) as f:
        rows = list(csv.DictReader(f))
    t_end = float(rows[-1]['time'])
    late = [r for r in rows if float(r['time']) >= 0.5 * t_end]
    om = [float(r['overlap_mean']) for r in late if r['overlap_mean'] not in ('', 'nan')]
    ox = [float(r['overlap_max']) for r in late if r['overlap_max'] not in ('', 'nan')]
    return {'wall_s': c['wall_s'], 'step_s': step_s, 'steps': c['steps'], 'sim_s': c['simulated_time_s'], 'dt': c['dt_s'],
            'pen_mean': D_BOX * statistics.mean(om), 'pen_max': D_BOX * max(ox),
            'ke_end': float(rows[-1]['kinetic_energy']), 'cmd': ' '.join(cmd)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--box2d', help='a Box2D v3 checkout (its top folder, with CMakeLists.txt)')
    ap.add_argument('--build', default=None, help='Box2D build folder (default BOX2D/build-dexfem)')
    ap.add_argument('--jobs', default='1')
    ap.add_argument('--rows', type=int, default=20)
    ap.add_argument('--duration', type=float, default=10.0, help='simulated seconds')
    ap.add_argument('--hz', type=float, default=60.0, help="Box2D's step rate (1/s)")
    ap.add_argument('--substeps', default='4,8', help="Box2D's substep counts, one row each")
    ap.add_argument('--dt-safety', default='0.1,0.3',
                    help="dexfem's time.dt_safety values at the matched stiffness, one row each")
    ap.add_argument('--kn', type=float, default=2e7, help="dexfem's first stiffness (N/m per m)")
    ap.add_argument('--reps', type=int, default=3, help='runs of each, median wall time')
    ap.add_argument('--exe', default=os.path.join(ROOT, 'build', 'dexfem'))
    ap.add_argument('--out', default='results/box2d-compare')
    ap.add_argument('--write-scene', default=None)
    a = ap.parse_args()
    if a.write_scene:
        write_scene(a.write_scene, a.rows, a.duration)
        return
    if not a.box2d:
        ap.error('--box2d DIR is required (or --write-scene)')
    a.box2d = os.path.abspath(a.box2d)
    a.build = os.path.abspath(a.build or os.path.join(a.box2d, 'build-dexfem'))
    a.exe = os.path.abspath(a.exe)
    os.makedirs(a.out, exist_ok=True)
    exe = build_box2d(a)
    scene = os.path.join(a.out, f'pyramid-{a.rows}.json')
    write_scene(scene, a.rows, a.duration)
    n = a.rows * (a.rows + 1) // 2

    res = []
    b2 = {int(s): [] for s in a.substeps.split(',')}
    # the stiffness at which dexfem's deepest overlap is Box2D's deepest
    # penetration at its fewest substeps (depth ~ load / kn): one run of each first
    b2[min(b2)].append(run_box2d(exe, a.rows, a.duration, a.hz, min(b2)))
    first = run_dexfem(a, scene, a.kn, 'kn0')
    target = b2[min(b2)][0]['pen_max']
    kn1 = a.kn * first['pen_max'] / target
    dts = [float(x) for x in a.dt_safety.split(',')]
    dx = {(a.kn, 0.1): [first]}
    dx.update({(kn1, t): [] for t in dts})
    # then the repetitions, both engines interleaved (rep 1: every Box2D and
    # dexfem configuration, rep 2: ...), so a slow spell of a shared machine
    # hits all of them; the ratios are the medians of the per-repetition ones
    for r in range(a.reps):
        for s in b2:
            if r or s != min(b2):
                b2[s].append(run_box2d(exe, a.rows, a.duration, a.hz, s))
        if r:
            dx[(a.kn, 0.1)].append(run_dexfem(a, scene, a.kn, f'kn0-r{r}'))
        for t in dts:
            dx[(kn1, t)].append(run_dexfem(a, scene, kn1, f'kn1-dt{t:g}-r{r}', t))
    base = b2[min(b2)]

    print(f'pyramid of {a.rows} rows ({n} boxes), {a.duration:g} s simulated, 1 thread, '
          f'median of {a.reps} runs')
    print('| engine | settings | steps / simulated s | force passes / simulated s | '
          'stepping time / simulated s (ms) | whole run / simulated s (ms) | box-steps / s (M) | '
          'penetration mean (mm) | penetration max (mm) | stepping time / Box2D\'s (paired median) |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    for s, rr in b2.items():
        w = statistics.median(r['wall_s'] for r in rr)
        r = rr[0]
        print(f'| Box2D | {a.hz:g} Hz, {s} substeps, contact hertz {r["contact_hertz"]:g} | {a.hz:g} | '
              f'{a.hz * s:g} | {1e3 * w / a.duration:.2f} | {1e3 * w / a.duration:.2f} | '
              f'{n * r["steps"] / w / 1e6:.2f} | '
              f'{1e3 * statistics.median(x["pen_mean"] for x in rr):.2f} | '
              f'{1e3 * max(x["pen_max"] for x in rr):.2f} | '
              f'{statistics.median(x["wall_s"] / y["wall_s"] for x, y in zip(rr, base)):.2f} |')
        res.append(dict(engine='box2d', substeps=s, wall=w, runs=rr))
    for (kn, t), rr in dx.items():
        w = statistics.median(r['wall_s'] for r in rr)
        ws = statistics.median(r['step_s'] for r in rr)
        r = rr[0]
        sps = r['steps'] / r['sim_s']
        print(f'| dexfem | kn {kn:.3g} N/m, dt_safety {t:g} (dt {1e3 * r["dt"]:.3f} ms), poly law | '
              f'{sps:.0f} | {sps:.0f} | {1e3 * ws / r["sim_s"]:.2f} | {1e3 * w / r["sim_s"]:.2f} | '
              f'{n * r["steps"] / ws / 1e6:.2f} | '
              f'{1e3 * statistics.median(x["pen_mean"] for x in rr):.2f} | '
              f'{1e3 * max(x["pen_max"] for x in rr):.2f} | '
              f'{statistics.median(x["step_s"] * a.duration / x["sim_s"] / y["wall_s"] for x, y in zip(rr, base)):.2f} |')
        res.append(dict(engine='dexfem', kn=kn, dt_safety=t, wall=w, step=ws, runs=rr))
    print('\ndexfem commands:')
    for rr in dx.values():
        print('  ' + rr[0]['cmd'].replace(ROOT + '/', ''))
    print(f'Box2D command: {exe} {a.rows} {a.duration:g} {a.hz:g} SUBSTEPS')
    json.dump(res, open(os.path.join(a.out, 'box2d-compare.json'), 'w'), indent=1)


if __name__ == '__main__':
    main()
