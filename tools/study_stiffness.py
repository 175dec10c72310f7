#!/usr/bin/python3
"""The accuracy-cost table of the contact stiffness (docs/stiffness.md).

BD runs of a shear-box scene at dimensionless stiffnesses kappa = kn / (sigma_v t)
(kn per unit thickness, t the scene's thickness: docs/scene-format.md), several
generator seeds each.  Per run: e at the start of shearing, the minimum e, the
largest dilation, the peak of phi (eq. 28, the series' phi_macro) smoothed over
0.5 % RLD and its RLD, the residual phi (mean over the last 2 % RLD), mean and
max overlap depth (fraction of the smaller particle's size), the inertial
number, steps and wall time.  Then the means and spreads over seeds, the
distance of each kappa's mean response from the stiffest one, a markdown table
and a figure (phi and e against RLD per kappa).

usage: tools/study_stiffness.py [--scene S] [--kappa 10,30,...] [--seeds 1,2,3]
                                [--out DIR] [--threads N] [--extra KEY=VAL ...]
Runs that already finished in DIR (run.json present) are not run again, so an
interrupted study continues where it stopped."""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read_series(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    cols = {}
    for k in rows[0]:
        cols[k] = np.array([float(r[k]) if r[k] not in ('', 'nan') else math.nan for r in rows])
    return cols


def smooth(x, y, width):
    """Mean of y over a window of `width` in x centred on each point."""
    out = np.empty_like(y)
    for i, xi in enumerate(x):
        m = np.abs(x - xi) <= 0.5 * width
        out[i] = np.nanmean(y[m])
    return out


def peak_and_residual(rld, y):
    """The peak of y smoothed over 0.5 % RLD, its RLD, the residual (mean of
    the last 2 % RLD, unsmoothed) and the smoothed curve."""
    ys = smooth(rld, y, 0.005)
    i = int(np.nanargmax(ys))
    return float(ys[i]), float(rld[i]), float(np.nanmean(y[rld >= rld.max() - 0.02])), ys


def metrics(run_dir):
    s = read_series(os.path.join(run_dir, 'series.csv'))
    info = json.load(open(os.path.join(run_dir, 'run.json')))
    sh = s['phase'] == 4
    rld, phi, e = s['rld'][sh], s['phi_macro'][sh], s['void_ratio'][sh]
    peak, rld_peak, res, ps = peak_and_residual(rld, phi)
    e0 = e[0]
    return {
        'e0': e0, 'e_min': float(np.nanmin(e)), 'contraction': float(np.nanmin(e) - e0),
        'rld_e_min': float(rld[int(np.nanargmin(e))]),
        'dilation': float(np.nanmax(e) - np.nanmin(e)),
        'phi_peak': peak, 'rld_peak': rld_peak, 'phi_res': res, 'softening': peak - res,
        'overlap_mean': float(np.nanmean(s['overlap_mean'][sh])),
        'overlap_max': float(np.nanmax(s['overlap_max'][sh])),
        'inertial': float(np.nanmean(s['inertial_number'][sh])),
        'steps': int(info['counters']['steps']), 'wall_s': float(info['counters']['wall_s']),
        'rld': rld, 'phi': phi, 'phi_s': ps, 'e': e,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--scene', default='scenes/direct-shear-literal.json')
    ap.add_argument('--kappa', default='10,30,100,300,1000')
    ap.add_argument('--seeds', default='1,2,3')
    ap.add_argument('--out', default='results/study-stiffness')
    ap.add_argument('--threads', default='2')
    ap.add_argument('--exe', default=os.path.join(ROOT, 'build', 'dexfem'))
    ap.add_argument('--extra', nargs='*', default=[], help='more --set KEY=VALUE overrides')
    a = ap.parse_args()
    kappas = [float(k) for k in a.kappa.split(',')]
    seeds = [int(s) for s in a.seeds.split(',')]
    os.makedirs(a.out, exist_ok=True)
    res = {}
    t0 = time.time()
    # seed-major: every kappa of the first seed first, so a study cut short
    # still has the whole stiffness range
    for sd in seeds:
        for kap in kappas:
            d = os.path.join(a.out, f'k{kap:g}-s{sd}')
            res[(kap, sd)] = d
            if os.path.exists(os.path.join(d, 'run.json')):
                continue
            sv, th = sigma_and_thickness(a, d)
            kn = kap * sv * th
            cmd = [a.exe, 'run', a.scene, '--set', 'breakage.enabled=false', '--set', f'seed={sd}',
                   '--set', f'materials[0].kn={kn:.17g}', '--set', f'materials[0].ks={kn:.17g}',
                   '--out', d, '--no-figures', '--quiet', '--threads', a.threads]
            for x in a.extra:
                cmd += ['--set', x]
            if os.path.isdir(d):
                cmd += ['--force']  # an unfinished run: start it again
            print(f'study: kappa {kap:g} seed {sd}: kn = {kn:.3g} N/m per m  ({time.time() - t0:.0f} s so far)',
                  file=sys.stderr, flush=True)
            r = subprocess.run(cmd)
            if r.returncode != 0:
                print(f'study: run {d} failed ({r.returncode})', file=sys.stderr)
    table(a, kappas, seeds, res)


def sigma_and_thickness(a, d):
    """sigma_v and thickness of the scene file (// and /* */ comments stripped;
    the engine's defaults when a key is absent: thickness 1 m)."""
    import re
    text = open(os.path.join(ROOT, a.scene) if not os.path.isabs(a.scene) else a.scene).read()
    text = re.sub(r'/\*.*?\*/', '', text, flags=re.S)
    text = re.sub(r'(?m)^\s*//.*$|(?<=[,{\[\s])//.*$', '', text)
    sc = json.loads(text)
    return sc['shear_box']['sigma_v'], sc.get('thickness', 1.0)


def fmt_cell(k, v):
    """One table cell: the mean over the seeds of measure k (values v) with
    its standard deviation, in the unit the key implies (RLD in %, angles in
    degrees, counts and seconds whole)."""
    mean = np.nanmean(v)
    sd = np.nanstd(v, ddof=1) if np.count_nonzero(~np.isnan(v)) > 1 else 0.0
    if k in ('steps', 'wall_s'):
        return f'{mean:.0f}'
    if k.startswith('rld'):
        return f'{100 * mean:.1f} ± {100 * sd:.1f} %'
    if k.startswith('phi') or k == 'softening':
        return f'{mean:.2f} ± {sd:.2f}°'
    if k == 'inertial':
        return f'{mean:.2g}'
    return f'{mean:.4f} ± {sd:.4f}'


def table(a, kappas, seeds, res):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    keys = ['e0', 'e_min', 'contraction', 'rld_e_min', 'dilation', 'phi_peak', 'rld_peak', 'phi_res',
            'softening', 'overlap_mean', 'overlap_max', 'inertial', 'steps', 'wall_s']
    m = {}
    for kap in kappas:
        for sd in seeds:
            d = res[(kap, sd)]
            if os.path.exists(os.path.join(d, 'run.json')):
                m[(kap, sd)] = metrics(d)
    lines = ['| κ | seeds | ' + ' | '.join(keys) + ' |', '|' + '---|' * (len(keys) + 2)]
    means = {}
    for kap in kappas:
        ms = [m[(kap, sd)] for sd in seeds if (kap, sd) in m]
        if not ms:
            continue
        cell = []
        means[kap] = {}
        for k in keys:
            v = np.array([x[k] for x in ms], dtype=float)
            means[kap][k] = v.mean()
            cell.append(fmt_cell(k, v))
        lines.append(f'| {kap:g} | {len(ms)} | ' + ' | '.join(cell) + ' |')
    ref = max(means) if means else None
    lines.append('')
    if ref is not None:
        lines.append(f'Distance from κ = {ref:g} (seed means): |Δ peak φ|, |Δ residual φ|, |Δ e0|, |Δ dilation|, cost ratio')
        lines.append('')
        lines.append('| κ | Δ peak φ | Δ residual φ | Δ e0 | Δ dilation | wall time / κ_ref | within 1° and 0.005 |')
        lines.append('|---|---|---|---|---|---|---|')
        for kap in sorted(means):
            d = means[kap]
            r = means[ref]
            dp, dr = abs(d['phi_peak'] - r['phi_peak']), abs(d['phi_res'] - r['phi_res'])
            de, dd = abs(d['e0'] - r['e0']), abs(d['dilation'] - r['dilation'])
            ok = dp <= 1 and dr <= 1 and de <= 0.005 and dd <= 0.005
            lines.append(f'| {kap:g} | {dp:.2f}° | {dr:.2f}° | {de:.4f} | {dd:.4f} | '
                         f'{d["wall_s"] / r["wall_s"]:.2f} | {"yes" if ok else "no"} |')
    txt = '\n'.join(lines)
    open(os.path.join(a.out, 'table.md'), 'w').write(txt + '\n')
    print(txt)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for i, kap in enumerate(kappas):
        for sd in seeds:
            if (kap, sd) not in m:
                continue
            x = m[(kap, sd)]
            col = plt.cm.viridis(i / max(1, len(kappas) - 1))
            ax[0].plot(100 * x['rld'], x['phi_s'], color=col, lw=1, label=f'κ = {kap:g}' if sd == seeds[0] else None)
            ax[1].plot(100 * x['rld'], x['e'], color=col, lw=1)
    ax[0].set_xlabel('RLD (%)'), ax[0].set_ylabel('φ, eq. 28, smoothed over 0.5 % RLD (°)')
    ax[1].set_xlabel('RLD (%)'), ax[1].set_ylabel('void ratio e')
    ax[0].legend()
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, 'stiffness.png'), dpi=120)


if __name__ == '__main__':
    main()
