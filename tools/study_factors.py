#!/usr/bin/python3
"""One factor at a time: BD shear runs of a scene under named sets of
overrides, several seeds each, with the macro measures of
tools/study_stiffness.py (e at the start of shearing, contraction, dilation,
peak of phi smoothed over 0.5 % RLD and its RLD, residual phi, softening) plus
the boundary friction angle atan(tau / sigma_v) and its peak RLD, and the RLD
at which s11 levels off.  A markdown table (means ± standard deviations over
the seeds) and a figure of phi against RLD per setting.

usage: tools/study_factors.py --scene S --out DIR [--seeds 1,2,3] [--extra KEY=VAL ...]
         [--from 'DIR/k1000-s{seed}/checkpoint-confined.dxc']
         --case 'label:key=value;key=value' [--case ...]
A case with no overrides ('base:') is the scene as it is.  Finished runs
(run.json present) are not run again.  With --from, every case of a seed
shears the same prepared sample (a confined checkpoint, '{seed}' replaced by
the seed), so only the shearing-phase factors (rld_rate, damping, viscous,
sigma_v) differ between cases; the scene and the overrides must otherwise
match the checkpoint's."""
import argparse
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import study_stiffness as st  # noqa: E402


def boundary_peak(d):
    s = st.read_series(os.path.join(d, 'series.csv'))
    sh = s['phase'] == 4
    rld = s['rld'][sh]
    phib = np.degrees(np.arctan2(s['sb_shear'][sh], s['sb_vertical'][sh]))
    pb, rld_pb, res, _ = st.peak_and_residual(rld, phib)
    s11 = st.smooth(rld, s['s11'][sh], 0.005)
    # s11 levels off: the first RLD where it reaches 95 % of its final plateau
    plateau = np.nanmean(s11[rld >= rld.max() - 0.02])
    k = int(np.argmax(s11 >= 0.95 * plateau)) if np.any(s11 >= 0.95 * plateau) else -1
    out = {'phib_peak': pb, 'rld_phib_peak': rld_pb, 'phib_res': res,
           'rld_s11_level': float(rld[k]) if k >= 0 else float('nan'),
           'phim_peak': float('nan'), 'rld_phim_peak': float('nan'), 'phim_res': float('nan')}
    # phi of the middle band (series column phi_mid; absent from older runs)
    if 'phi_mid' in s and np.any(np.isfinite(s['phi_mid'][sh])):
        pm, rld_pm, res_m, _ = st.peak_and_residual(rld, s['phi_mid'][sh])
        out.update(phim_peak=pm, rld_phim_peak=rld_pm, phim_res=res_m)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--scene', required=True)
    ap.add_argument('--out', required=True)
    ap.add_argument('--seeds', default='1,2,3')
    ap.add_argument('--threads', default='2')
    ap.add_argument('--exe', default=os.path.join(st.ROOT, 'build', 'dexfem'))
    ap.add_argument('--case', action='append', required=True)
    ap.add_argument('--from', dest='from_ckpt', default=None,
                    help="confined checkpoint to shear from, '{seed}' replaced by the seed")
    ap.add_argument('--extra', nargs='*', default=[],
                    help='--set KEY=VALUE overrides for every case (before the case\'s own)')
    a = ap.parse_args()
    seeds = [int(x) for x in a.seeds.split(',')]
    cases = []
    for c in a.case:
        label, _, sets = c.partition(':')
        cases.append((label, [x for x in sets.split(';') if x]))
    os.makedirs(a.out, exist_ok=True)
    for sd in seeds:
        for label, sets in cases:
            d = os.path.join(a.out, f'{label}-s{sd}')
            if os.path.exists(os.path.join(d, 'run.json')):
                continue
            cmd = [a.exe, 'run', a.scene, '--set', 'breakage.enabled=false', '--set', f'seed={sd}',
                   '--out', d, '--no-figures', '--quiet', '--threads', a.threads, '--force']
            for x in a.extra + sets:
                cmd += ['--set', x]
            if a.from_ckpt:
                cmd += ['--from', a.from_ckpt.replace('{seed}', str(sd))]
            print(f'factors: {label} seed {sd}', file=sys.stderr, flush=True)
            r = subprocess.run(cmd)
            if r.returncode != 0:
                # an older build without --force: retry without it
                subprocess.run([x for x in cmd if x != '--force'])
    keys = ['e0', 'contraction', 'dilation', 'phi_peak', 'rld_peak', 'phi_res', 'softening',
            'phib_peak', 'rld_phib_peak', 'phib_res', 'phim_peak', 'rld_phim_peak', 'phim_res',
            'rld_s11_level', 'inertial', 'steps']
    lines = ['| case | seeds | ' + ' | '.join(keys) + ' |', '|' + '---|' * (len(keys) + 2)]
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for ci, (label, sets) in enumerate(cases):
        ms = []
        for sd in seeds:
            d = os.path.join(a.out, f'{label}-s{sd}')
            if not os.path.exists(os.path.join(d, 'run.json')):
                continue
            m = st.metrics(d)
            m.update(boundary_peak(d))
            ms.append(m)
            ax.plot(100 * m['rld'], m['phi_s'], color=plt.cm.tab10(ci % 10), lw=1,
                    label=label if len(ms) == 1 else None)
        if not ms:
            continue
        cell = [st.fmt_cell(k, np.array([x[k] for x in ms], dtype=float)) for k in keys]
        lines.append(f'| {label} | {len(ms)} | ' + ' | '.join(cell) + ' |')
    ax.set_xlabel('RLD (%)')
    ax.set_ylabel('φ, eq. 28, smoothed over 0.5 % RLD (°)')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, 'factors.png'), dpi=120)
    txt = '\n'.join(lines)
    open(os.path.join(a.out, 'table.md'), 'w').write(txt + '\n')
    print(txt)


if __name__ == '__main__':
    main()
