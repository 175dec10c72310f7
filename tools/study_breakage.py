#!/usr/bin/python3
"""The convergence and accuracy-cost study of breakage (docs/breakage.md,
"Convergence in the assembly").

For each generator seed, one BD preparation of the scene (sheared only to
0.1 % RLD: the study needs its confined checkpoint), then BE runs from that
checkpoint for every combination of xfem.mesh_size, xfem.interval and
xfem.skip_tolerance asked for.  Per run: Cr % and Br % at the end and at the
RLD marks, the peak of phi (eq. 28) smoothed over 0.5 % RLD, the fragments,
steps, wall time, the fracture stage's share of it, the checks solved and
skipped.  Per setting: the means over the seeds and their standard errors.
Then the verdict of the issue's target (between the two finest meshes the
means of Cr and Br change by less than 10 % relative or two standard errors,
whichever is larger, and the default mesh is within that of the finest), a
markdown table and a figure (the distance of Cr and Br from the finest
setting's against wall time).

usage: tools/study_breakage.py [--scene S] [--seeds 1,2,3] [--mesh 0.3,0.25,...]
           [--interval 25,50,100] [--skip 0.01] [--default-mesh M] [--out DIR]
           [--threads N] [--marks 0.04,0.18] [--floor 0,0.15] [--extra KEY=VAL ...]
--floor adds breakage.mass_floor_size values (density scaling of the lightest
fragments): each row is then compared with the same setting at 0 (the
changes of Cr, Br, peak phi, steps and wall time).
Runs that already finished in DIR (run.json present) are not run again, so an
interrupted study continues where it stopped."""
import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study_stiffness as st  # noqa: E402


def at_mark(rld, y, mark):
    """y at the first row at or past RLD `mark` (NaN when the run stops before)."""
    i = np.nonzero(rld >= mark - 1e-9)[0]
    return float(y[i[0]]) if len(i) else math.nan


def metrics(d, marks):
    s = st.read_series(os.path.join(d, 'series.csv'))
    info = json.load(open(os.path.join(d, 'run.json')))
    sh = s['phase'] == 4
    rld = s['rld'][sh]
    peak, rld_peak, _, _ = st.peak_and_residual(rld, s['phi_macro'][sh])
    bk = info.get('breakage', {})
    wall = float(info['counters']['wall_s'])
    m = {
        'cr': float(s['cracked_pct'][sh][-1]), 'br': float(s['broken_pct'][sh][-1]),
        'phi_peak': peak, 'rld_peak': rld_peak,
        'fragments': float(s['n_fragments'][sh][-1]),
        'steps': float(info['counters']['steps_this_invocation']), 'wall_s': wall,
        'fracture_share': float(bk.get('fracture_seconds', 0)) / wall if wall > 0 else math.nan,
        'checks': float(bk.get('checks', 0)), 'skipped': float(bk.get('skipped', 0)),
        'dt_end': float(info['counters']['dt_s']), 'added_mass': float(bk.get('mass_added_fraction', 0)),
    }
    for mk in marks:
        m[f'cr@{100 * mk:g}'] = at_mark(rld, s['cracked_pct'][sh], mk)
        m[f'br@{100 * mk:g}'] = at_mark(rld, s['broken_pct'][sh], mk)
    return m


def mean_se(v):
    v = np.array([x for x in v if not math.isnan(x)], dtype=float)
    if len(v) == 0:
        return math.nan, math.nan
    se = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else math.nan
    return float(np.mean(v)), se


def run(cmd, d):
    if os.path.isdir(d):
        cmd = cmd + ['--force']  # an unfinished run: start it again
    r = subprocess.run(cmd)
    if r.returncode != 0:
        print(f'breakage study: run {d} failed ({r.returncode})', file=sys.stderr)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--scene', default='scenes/direct-shear-small-be.json')
    ap.add_argument('--seeds', default='1,2,3')
    ap.add_argument('--mesh', default='0.3,0.25,0.15,0.1,0.075')
    ap.add_argument('--interval', default='', help="xfem.interval values; '' = the scene's")
    ap.add_argument('--skip', default='0.01', help='xfem.skip_tolerance values')
    ap.add_argument('--default-mesh', type=float, default=0.1,
                    help='the setting compared with the finest (the key\'s default)')
    ap.add_argument('--marks', default='0.01,0.02', help='RLD marks for Cr and Br')
    ap.add_argument('--out', default='results/study-breakage')
    ap.add_argument('--threads', default='1')
    ap.add_argument('--exe', default=os.path.join(st.ROOT, 'build', 'dexfem'))
    ap.add_argument('--floor', default='0', help='breakage.mass_floor_size values (m); 0 = off')
    ap.add_argument('--extra', nargs='*', default=[], help='more --set KEY=VALUE overrides')
    a = ap.parse_args()
    seeds = [int(x) for x in a.seeds.split(',')]
    meshes = [float(x) for x in a.mesh.split(',')]
    intervals = [int(x) for x in a.interval.split(',')] if a.interval else [None]
    skips = [float(x) for x in a.skip.split(',')]
    marks = [float(x) for x in a.marks.split(',')]
    floors = [float(x) for x in a.floor.split(',')]
    os.makedirs(a.out, exist_ok=True)
    base = [a.exe, 'run', a.scene, '--no-figures', '--quiet', '--threads', a.threads]
    for x in a.extra:
        base += ['--set', x]
    t0 = time.time()
    cases = [(m, i, k, f) for f in floors for i in intervals for k in skips for m in meshes]
    for sd in seeds:
        prep = os.path.join(a.out, f'prep-s{sd}')
        if not os.path.exists(os.path.join(prep, 'run.json')):
            print(f'breakage study: seed {sd}: the BD preparation ({time.time() - t0:.0f} s so far)',
                  file=sys.stderr, flush=True)
            run(base + ['--set', 'breakage.enabled=false', '--set', f'seed={sd}', '--set',
                        'shear_box.rld_end=0.001', '--out', prep], prep)
        ck = os.path.join(prep, 'checkpoint-confined.dxc')
        for m, i, k, f in cases:
            d = os.path.join(a.out, label(m, i, k, f) + f'-s{sd}')
            if os.path.exists(os.path.join(d, 'run.json')):
                continue
            print(f'breakage study: {label(m, i, k, f)} seed {sd} ({time.time() - t0:.0f} s so far)',
                  file=sys.stderr, flush=True)
            cmd = base + ['--set', 'breakage.enabled=true', '--set', f'seed={sd}', '--set',
                          f'xfem.mesh_size={m:g}', '--set', f'xfem.skip_tolerance={k:g}',
                          '--from', ck, '--out', d]
            if i is not None:
                cmd += ['--set', f'xfem.interval={i}']
            if f > 0:
                cmd += ['--set', f'breakage.mass_floor_size={f:g}']
            run(cmd, d)
    report(a, seeds, meshes, intervals, skips, marks, cases, time.time() - t0)


def label(m, i, k, f=0):
    return f'm{m:g}' + (f'-i{i}' if i is not None else '') + f'-k{k:g}' + (f'-f{f:g}' if f > 0 else '')


def report(a, seeds, meshes, intervals, skips, marks, cases, spent):
    keys = ['cr', 'br'] + [f'{q}@{100 * mk:g}' for mk in marks for q in ('cr', 'br')] + \
        ['phi_peak', 'rld_peak', 'fragments', 'steps', 'wall_s', 'fracture_share', 'checks', 'skipped']
    extra = ['dt_end', 'added_mass']
    agg = {}
    for c in cases:
        ms = []
        for sd in seeds:
            d = os.path.join(a.out, label(*c) + f'-s{sd}')
            if os.path.exists(os.path.join(d, 'run.json')):
                ms.append(metrics(d, marks))
        if ms:
            agg[c] = {k: mean_se([x[k] for x in ms]) for k in keys + extra}
            agg[c]['n'] = (len(ms), 0)
    lines = [f'Scene `{a.scene}`, seeds {a.seeds}; mean ± standard error over the seeds.', '',
             '| mesh_size | interval | skip | floor | seeds | ' + ' | '.join(keys) + ' |',
             '|' + '---|' * (len(keys) + 5)]

    def cell(k, ms):
        m, se = ms
        if math.isnan(m):
            return '—'
        f = {'rld_peak': lambda v: f'{100 * v:.2f} %', 'fracture_share': lambda v: f'{100 * v:.0f} %',
             'wall_s': lambda v: f'{v:.1f}', 'steps': lambda v: f'{v:.0f}',
             'checks': lambda v: f'{v:.0f}', 'skipped': lambda v: f'{v:.0f}'}.get(k, lambda v: f'{v:.2f}')
        return f(m) + ('' if math.isnan(se) or k in ('steps', 'checks', 'skipped') else f' ± {f(se)}')

    for c in cases:
        if c not in agg:
            continue
        m, i, k, f = c
        lines.append(f'| {m:g} | {i if i is not None else "scene"} | {k:g} | {f:g} | {agg[c]["n"][0]} | ' +
                     ' | '.join(cell(q, agg[c][q]) for q in keys) + ' |')
    # the verdict, per interval and skip: the two finest meshes, and the default against the finest
    lines += ['', '| interval | skip | test | Cr change | Br change | bound (max of 10 % and 2 SE) | met |',
              '|---|---|---|---|---|---|---|']
    for i in intervals:
        for k in skips:
            done = [m for m in sorted(meshes) if (m, i, k, 0.0) in agg]
            if len(done) < 2:
                continue
            fine, next_ = done[0], done[1]
            tests = [(f'{next_:g} vs {fine:g}', next_)]
            if a.default_mesh in done and a.default_mesh != next_:
                tests.append((f'{a.default_mesh:g} vs {fine:g}', a.default_mesh))
            for name, mm in tests:
                row, ok = [], True
                for q in ('cr', 'br'):
                    (m1, s1), (m0, s0) = agg[(mm, i, k, 0.0)][q], agg[(fine, i, k, 0.0)][q]
                    se = math.sqrt((s1 if not math.isnan(s1) else 0) ** 2 + (s0 if not math.isnan(s0) else 0) ** 2)
                    bound = max(0.1 * abs(m0), 2 * se)
                    row.append((m1 - m0, bound))
                    ok &= abs(m1 - m0) < bound
                lines.append(f'| {i if i is not None else "scene"} | {k:g} | {name} | {row[0][0]:+.2f} | '
                             f'{row[1][0]:+.2f} | {row[0][1]:.2f} / {row[1][1]:.2f} | {"yes" if ok else "no"} |')
    # density scaling: each floor against the same setting without it
    fl = [c for c in cases if c[3] > 0 and c in agg and (c[0], c[1], c[2], 0.0) in agg]
    if fl:
        qs = ['cr', 'br'] + [f'{q}@{100 * mk:g}' for mk in marks for q in ('cr', 'br')] + ['phi_peak']
        lines += ['', '| mesh_size | interval | skip | floor | ' + ' | '.join(f'{q} change' for q in qs) +
                  ' | steps ratio | wall ratio | dt ratio at the end | mass added |', '|' + '---|' * (len(qs) + 8)]
        for c in fl:
            z = agg[(c[0], c[1], c[2], 0.0)]
            ch = [agg[c][q][0] - z[q][0] for q in qs]
            sr = agg[c]['steps'][0] / z['steps'][0]
            lines.append(f'| {c[0]:g} | {c[1] if c[1] is not None else "scene"} | {c[2]:g} | {c[3]:g} | ' +
                         ' | '.join(f'{v:+.2f}' for v in ch) +
                         f' | {sr:.3f} | {agg[c]["wall_s"][0] / z["wall_s"][0]:.3f} | '
                         f'{agg[c]["dt_end"][0] / z["dt_end"][0]:.2f} | {100 * agg[c]["added_mass"][0]:.1f} % |')
    lines += ['', f'The study took {spent / 60:.1f} min of wall time here (runs already done are not counted).']
    txt = '\n'.join(lines)
    open(os.path.join(a.out, 'table.md'), 'w').write(txt + '\n')
    print(txt)
    figure(a, agg, meshes, intervals, skips)


def figure(a, agg, meshes, intervals, skips):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for q, axq, name in (('cr', ax[0], 'Cr %'), ('br', ax[1], 'Br %')):
        for ci, (i, k) in enumerate([(i, k) for i in intervals for k in skips]):
            done = [m for m in sorted(meshes) if (m, i, k, 0.0) in agg]
            if len(done) < 2:
                continue
            ref = agg[(done[0], i, k, 0.0)][q][0]
            xs = [agg[(m, i, k, 0.0)]['wall_s'][0] for m in done[1:]]
            ys = [abs(agg[(m, i, k, 0.0)][q][0] - ref) for m in done[1:]]
            axq.plot(xs, ys, 'o-', color=plt.cm.tab10(ci % 10),
                     label=f'interval {i if i is not None else "scene"}, skip {k:g}')
            for m, x, y in zip(done[1:], xs, ys):
                axq.annotate(f'{m:g}', (x, y), fontsize=7)
        axq.set_xscale('log')
        axq.set_xlabel('wall time per run (s)')
        axq.set_ylabel(f'|{name} − finest mesh\'s| (points)')
        if axq.get_legend_handles_labels()[0]:
            axq.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, 'convergence.png'), dpi=120)


if __name__ == '__main__':
    main()
