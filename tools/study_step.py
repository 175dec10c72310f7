#!/usr/bin/python3
"""The accuracy-cost table of the DEM step (issue #14 item 4; docs/benchmarks.md,
"Accuracy and cost of the DEM step").

Two measures of the error, both against the same law's smallest time step:

- energy: a free cloud of 36 frictionless, undamped polygons with no gravity
  and no walls, thrown together so that they collide, rebound and fly apart
  (a closed system: no external work).  Total energy is kinetic while no
  contact is open, so the series' kinetic_energy on the rows with
  n_contacts = 0 is the total energy there; the drift is
  max |KE / KE(t=0) - 1| over those rows (every collision's error adds in).
  The energy law should conserve it to O(dt^2); the poly law has no
  potential (docs/physics.md) and is shown for comparison.
- shear: phi (phi_macro) and e (void_ratio) along a BD direct shear test
  (scenes/direct-shear-small.json by default), smoothed over 0.5 % RLD and
  interpolated onto the reference run's RLD, max |dphi| (degrees) and max
  |de| along RLD against the run with the smallest dt_safety, same law and
  seed; mean and largest over the seeds.  Twice: each run preparing its own
  sample (the whole protocol at that dt), and the reference's confined
  checkpoint sheared at each dt (--from), with a 1 % change of the smallest
  dt (--chaos-dt) as the yardstick of the path's chaos; and the distance
  between two seeds at the smallest dt as the sample-to-sample yardstick.

Cost: run.json counters.wall_s and steps (one thread), and the first seed's
runs repeated --timing-reps times with every configuration interleaved (the
median of the ratios to dt_safety --skin-dt within each repetition).  The
skin is contact.skin (m; 0 = automatic, 0.1 x mean radius): its rows use
dt_safety --skin-dt and are compared with the automatic skin there.

usage: tools/study_step.py [--exe build/dexfem] [--out results/study-step]
                           [--dt 0.05,0.1,0.2,0.3] [--laws poly,energy]
                           [--seeds 1,2,3] [--skins 0.005,0.05] [--skin-dt 0.2]
                           [--scene scenes/direct-shear-small.json]
                           [--rld-end 0.12] [--chaos-dt 0.0505]
                           [--timing-reps 3] [--threads 1] [--figure F]
Runs already finished in OUT (run.json present) are not run again, so the
same command redraws the tables and the figure."""
import argparse
import csv
import json
import math
import os
import random
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def read_series(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) if r[k] not in ('', 'nan') else math.nan for r in rows])
            for k in rows[0]}


def smooth(x, y, width):
    """Mean of y over a window of `width` in x centred on each point."""
    out = np.empty_like(y)
    for i, xi in enumerate(x):
        out[i] = np.nanmean(y[np.abs(x - xi) <= 0.5 * width])
    return out


def cloud_scene(seed):
    """36 polygons (4 to 7 sides, circumradius 0.27 m) on a 0.7 m lattice,
    velocities towards the centre (0.8 1/s x distance) plus a random
    +-0.5 m/s, spins +-1 rad/s: 1 to 3 s of collisions, then free flight."""
    rnd = random.Random(seed)
    parts, n = [], 6
    c = 0.7 * (n - 1) / 2
    for i in range(n):
        for j in range(n):
            k = 4 + (i + j) % 4
            x, y = 0.7 * i, 0.7 * j
            a0 = rnd.uniform(0, 2 * math.pi)
            v = [[round(x + 0.27 * math.cos(a0 + 2 * math.pi * q / k), 12),
                  round(y + 0.27 * math.sin(a0 + 2 * math.pi * q / k), 12)] for q in range(k)]
            parts.append({'vertices': v,
                          'velocity': [0.8 * (c - x) + rnd.uniform(-0.5, 0.5),
                                       0.8 * (c - y) + rnd.uniform(-0.5, 0.5)],
                          'omega': rnd.uniform(-1, 1)})
    return {'name': 'energy-cloud', 'gravity': [0, 0], 'time': {'duration': 6.0},
            'materials': [{'name': 'rock', 'density': 2500, 'kn': 2e7, 'ks': 2e7, 'mu': 0,
                           'mu_wall': 0, 'damping': 0, 'viscous': 0}],
            'particles': parts, 'output': {'interval': 20}}


def run(a, scene, d, sets, extra=()):
    if os.path.exists(os.path.join(d, 'run.json')):
        return
    cmd = [a.exe, 'run', scene, '--out', d, '--no-figures', '--quiet', '--threads', a.threads, *extra]
    for s in sets:
        cmd += ['--set', s]
    if os.path.isdir(d):
        cmd += ['--force']
    print('study:', ' '.join(os.path.relpath(c, ROOT) if c.startswith(ROOT) else c for c in cmd),
          file=sys.stderr, flush=True)
    r = subprocess.run(cmd)
    if r.returncode != 0:
        print(f'study: run {d} failed ({r.returncode})', file=sys.stderr)


def counters(d):
    c = json.load(open(os.path.join(d, 'run.json')))['counters']
    # this invocation's steps: a run --from a checkpoint counts from it
    return c['wall_s'], c.get('steps_this_invocation', c['steps'])


def energy_drift(d):
    s = read_series(os.path.join(d, 'series.csv'))
    free = s['n_contacts'] == 0
    ke0 = s['kinetic_energy'][0]
    # after the last contact: the net error of every collision
    last = np.nonzero(~free)[0]
    ke_end = s['kinetic_energy'][-1]
    return (float(np.max(np.abs(s['kinetic_energy'][free] / ke0 - 1))),
            float(ke_end / ke0 - 1), int(last[-1]) < len(free) - 1 if len(last) else True)


def shear_curves(d):
    s = read_series(os.path.join(d, 'series.csv'))
    sh = s['phase'] == 4
    rld = s['rld'][sh]
    return rld, smooth(rld, s['phi_macro'][sh], 0.005), smooth(rld, s['void_ratio'][sh], 0.005)


def shear_error(d, ref):
    r0, p0, e0 = shear_curves(ref)
    r1, p1, e1 = shear_curves(d)
    m = (r0 >= r1.min()) & (r0 <= r1.max())
    return (float(np.max(np.abs(np.interp(r0[m], r1, p1) - p0[m]))),
            float(np.max(np.abs(np.interp(r0[m], r1, e1) - e0[m]))))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--exe', default=os.path.join(ROOT, 'build', 'dexfem'))
    ap.add_argument('--out', default='results/study-step')
    ap.add_argument('--dt', default='0.05,0.1,0.2,0.3')
    ap.add_argument('--laws', default='poly,energy')
    ap.add_argument('--seeds', default='1,2,3')
    ap.add_argument('--skins', default='0.005,0.05', help='contact.skin values (m) besides 0 = automatic')
    ap.add_argument('--skin-dt', default='0.2')
    ap.add_argument('--scene', default='scenes/direct-shear-small.json')
    ap.add_argument('--rld-end', default='0.12')
    ap.add_argument('--threads', default='1')
    ap.add_argument('--chaos-dt', type=float, default=0.0505,
                    help='a dt_safety 1 %% off the smallest, sheared from the same sample: how far '
                         'a change too small to matter moves the chaotic path (the yardstick)')
    ap.add_argument('--timing-reps', type=int, default=3,
                    help='interleaved timing repetitions of the first seed (0: none)')
    ap.add_argument('--figure', default=None, help='the figure (default OUT/study-step.png)')
    a = ap.parse_args()
    a.exe = os.path.abspath(a.exe)
    dts = [float(x) for x in a.dt.split(',')]
    laws = a.laws.split(',')
    seeds = [int(x) for x in a.seeds.split(',')]
    skins = [float(x) for x in a.skins.split(',')] if a.skins else []
    skin_dt = float(a.skin_dt)
    dref = min(dts)
    os.makedirs(a.out, exist_ok=True)
    scene = a.scene if os.path.isabs(a.scene) else os.path.join(ROOT, a.scene)
    a.scene_path = scene

    # energy: the cloud, one scene per seed
    for sd in seeds:
        cs = os.path.join(a.out, f'cloud-s{sd}.json')
        json.dump(cloud_scene(sd), open(cs, 'w'), indent=1)
        for law in laws:
            for dt in dts:
                run(a, cs, os.path.join(a.out, 'energy', f'{law}-dt{dt:g}-s{sd}'),
                    [f'contact.law={law}', f'time.dt_safety={dt:g}'])
    # shear: seed-major, so a study cut short has every setting of one seed
    confs = [(law, dt, 0.0) for law in laws for dt in dts] + \
            [(law, skin_dt, sk) for law in laws for sk in skins]
    for sd in seeds:
        for law, dt, sk in confs:
            run(a, scene, shear_dir(a, law, dt, sk, sd),
                [f'contact.law={law}', f'time.dt_safety={dt:g}', f'contact.skin={sk:g}',
                 f'seed={sd}', 'breakage.enabled=false', f'shear_box.rld_end={a.rld_end}'])
    # the same confined sample sheared at every dt: the reference run's
    # checkpoint-confined.dxc (dt_safety may differ from it, docs/direct-shear.md),
    # so the difference is the step's, not the preparation's
    for sd in seeds:
        for law in laws:
            ck = os.path.join(shear_dir(a, law, dref, 0.0, sd), 'checkpoint-confined.dxc')
            for dt in dts + [a.chaos_dt]:
                if dt != dref and os.path.exists(ck):
                    run(a, scene, same_dir(a, law, dt, sd),
                        [f'contact.law={law}', f'time.dt_safety={dt:g}', f'seed={sd}',
                         'breakage.enabled=false', f'shear_box.rld_end={a.rld_end}'], ['--from', ck])
    timing = timing_runs(a, confs, seeds[0], skin_dt) if a.timing_reps > 0 else {}
    table(a, laws, dts, skins, skin_dt, seeds, dref, confs, timing)


def timing_runs(a, confs, sd, skin_dt):
    """The cost, measured as the issue asks on a shared machine: every
    configuration of one seed run again --timing-reps times, the repetitions
    interleaved (rep 1: every configuration, rep 2: ...), so a slow spell
    hits all of them; per configuration the median over the repetitions of
    its wall time over that repetition's run of the same law at dt_safety
    skin_dt with the automatic skin."""
    walls = {c: [] for c in confs}
    for k in range(a.timing_reps):
        for law, dt, sk in confs:
            d = os.path.join(a.out, 'timing', f'{law}-dt{dt:g}-skin{sk:g}-s{sd}-r{k}')
            run(a, a.scene_path, d, [f'contact.law={law}', f'time.dt_safety={dt:g}', f'contact.skin={sk:g}',
                                     f'seed={sd}', 'breakage.enabled=false',
                                     f'shear_box.rld_end={a.rld_end}'])
            walls[(law, dt, sk)].append(counters(d)[0])
    out = {}
    for law, dt, sk in confs:
        base = walls[(law, skin_dt, 0.0)]
        out[(law, dt, sk)] = (float(np.median(walls[(law, dt, sk)])),
                              float(np.median([w / b for w, b in zip(walls[(law, dt, sk)], base)])))
    return out


def same_dir(a, law, dt, sd):
    return os.path.join(a.out, 'same-sample', f'{law}-dt{dt:g}-s{sd}')


def shear_dir(a, law, dt, sk, sd):
    return os.path.join(a.out, 'shear', f'{law}-dt{dt:g}-skin{sk:g}-s{sd}')


def mean_curve(dirs, grid):
    """The seed-mean smoothed phi and e of the runs in dirs on an RLD grid."""
    cs = [shear_curves(d) for d in dirs]
    return (np.mean([np.interp(grid, r, p) for r, p, e in cs], axis=0),
            np.mean([np.interp(grid, r, e) for r, p, e in cs], axis=0))


def table(a, laws, dts, skins, skin_dt, seeds, dref, confs, timing=None):
    done = lambda d: os.path.exists(os.path.join(d, 'run.json'))
    grid = np.linspace(0, float(a.rld_end), int(round(float(a.rld_end) / 0.001)) + 1)
    rows = []
    for law, dt, sk in confs:
        ed, wall_e, steps_e, dphi, de, wall, steps, e0, peak, hashes = [], [], [], [], [], [], [], [], [], []
        for sd in seeds:
            d = os.path.join(a.out, 'energy', f'{law}-dt{dt:g}-s{sd}')
            if sk == 0 and done(d):
                ed.append(energy_drift(d)[0])
                w, n = counters(d)
                wall_e.append(w), steps_e.append(n)
            d = shear_dir(a, law, dt, sk, sd)
            # a skin's row against the automatic skin at the same dt (the
            # skin changes when the broad phase rebuilds, not the physics)
            ref = shear_dir(a, law, dref if sk == 0 else skin_dt, 0.0, sd)
            if done(d) and done(ref):
                p, e = shear_error(d, ref)
                dphi.append(p), de.append(e)
                w, n = counters(d)
                wall.append(w), steps.append(n)
                r, ps, es = shear_curves(d)
                e0.append(float(es[0])), peak.append(float(np.nanmax(ps)))
                # the skin's rows: is the series the reference's, byte for byte?
                # (the state hash covers the candidate list, which the skin sets)
                hashes.append(open(os.path.join(d, 'series.csv'), 'rb').read() ==
                              open(os.path.join(ref, 'series.csv'), 'rb').read())
        # the seed-mean curves against the reference's seed-mean curves
        ds = [shear_dir(a, law, dt, sk, sd) for sd in seeds]
        rs = [shear_dir(a, law, dref if sk == 0 else skin_dt, 0.0, sd) for sd in seeds]
        if all(map(done, ds + rs)):
            p1, e1 = mean_curve(ds, grid)
            p0, e0m = mean_curve(rs, grid)
            mphi, me = float(np.max(np.abs(p1 - p0))), float(np.max(np.abs(e1 - e0m)))
        else:
            mphi = me = math.nan
        same_phi, same_e, same_steps, same_wall = [], [], [], []
        for sd in seeds:
            d, ref = same_dir(a, law, dt, sd), shear_dir(a, law, dref, 0.0, sd)
            if sk == 0 and done(d) and done(ref):
                p, e = shear_error(d, ref)
                same_phi.append(p), same_e.append(e)
                w, n = counters(d)
                same_steps.append(n), same_wall.append(w)
        rows.append(dict(same_phi=same_phi, same_e=same_e, same_steps=same_steps, same_wall=same_wall,
                         law=law, dt=dt, skin=sk, drift=ed, wall_e=wall_e, steps_e=steps_e,
                         dphi=dphi, de=de, wall=wall, steps=steps, e0=e0, peak=peak,
                         mean_dphi=mphi, mean_de=me, same_hash=bool(hashes) and all(hashes)))
    # the yardstick: how far apart two seeds are at the reference dt
    floor = {}
    for law in laws:
        ds = [shear_dir(a, law, dref, 0.0, sd) for sd in seeds]
        pairs = [(x, y) for i, x in enumerate(ds) for y in ds[i + 1:] if done(x) and done(y)]
        if pairs:
            ee = [shear_error(x, y) for x, y in pairs]
            floor[law] = (float(np.mean([p for p, e in ee])), float(np.mean([e for p, e in ee])))

    def mm(v, f):
        return f'{f(np.mean(v))} (max {f(np.max(v))})' if v else 'n/a'

    def nz(v, f):
        return f(np.mean(v)) if v else 'n/a'

    print(f'| law | dt_safety | skin (m) | energy drift, cloud | cloud steps | cloud wall (s) | '
          f'max \\|Δφ\\| (°), per seed | max \\|Δe\\|, per seed | \\|Δφ\\| (°) of the seed mean | '
          f'\\|Δe\\| of the seed mean | e0 | peak φ (°) | shear steps | shear wall (s) | '
          f'wall / wall(dt {skin_dt:g}) | seed {seeds[0]} wall, median (s) | '
          f'paired ratio to dt {skin_dt:g}, auto skin |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|')
    tm = timing or {}
    base = {r['law']: np.mean(r['wall']) for r in rows if r['dt'] == skin_dt and r['skin'] == 0 and r['wall']}
    for r in rows:
        sk = 'auto' if r['skin'] == 0 else f'{r["skin"]:g}'
        same = ' (series.csv identical)' if r['skin'] != 0 and r['same_hash'] else ''
        print(f'| {r["law"]} | {r["dt"]:g} | {sk} | '
              f'{mm(r["drift"], lambda x: f"{x:.1e}") if r["drift"] else "—"} | '
              f'{nz(r["steps_e"], lambda x: f"{x:.0f}") if r["drift"] else "—"} | '
              f'{nz(r["wall_e"], lambda x: f"{x:.2f}") if r["drift"] else "—"} | '
              f'{mm(r["dphi"], lambda x: f"{x:.2f}")}{same} | {mm(r["de"], lambda x: f"{x:.4f}")} | '
              f'{r["mean_dphi"]:.2f} | {r["mean_de"]:.4f} | {nz(r["e0"], lambda x: f"{x:.4f}")} | '
              f'{nz(r["peak"], lambda x: f"{x:.1f}")} | {nz(r["steps"], lambda x: f"{x:.0f}")} | '
              f'{nz(r["wall"], lambda x: f"{x:.1f}")} | '
              f'{np.mean(r["wall"]) / base[r["law"]] if r["wall"] and r["law"] in base else math.nan:.2f} | '
              f'{tm.get((r["law"], r["dt"], r["skin"]), (math.nan,))[0]:.2f} | '
              f'{tm.get((r["law"], r["dt"], r["skin"]), (0, math.nan))[1]:.2f} |')
        r['timing'] = tm.get((r['law'], r['dt'], r['skin']))
    print('\nthe same confined sample (the reference run\'s checkpoint-confined.dxc) sheared at each dt:')
    print(f'| law | dt_safety | max \\|Δφ\\| (°) vs dt_safety {dref:g}, mean of the seeds (largest) | '
          f'max \\|Δe\\| (largest) | shearing steps | shearing wall (s) |')
    print('|---|---|---|---|---|---|')
    # the yardstick row: a 1 % change of the smallest dt
    for law in laws:
        for sd in seeds:
            d, ref = same_dir(a, law, a.chaos_dt, sd), shear_dir(a, law, dref, 0.0, sd)
            if done(d) and done(ref):
                p, e = shear_error(d, ref)
                w, n = counters(d)
                floor.setdefault(('chaos', law), []).append((p, e, n, w))
    for r in rows + [dict(law=law, dt=a.chaos_dt, same_phi=[x[0] for x in floor[('chaos', law)]],
                          same_e=[x[1] for x in floor[('chaos', law)]],
                          same_steps=[x[2] for x in floor[('chaos', law)]],
                          same_wall=[x[3] for x in floor[('chaos', law)]])
                     for law in laws if ('chaos', law) in floor]:
        if r.get('same_phi'):
            print(f'| {r["law"]} | {r["dt"]:g} | {mm(r["same_phi"], lambda x: f"{x:.2f}")} | '
                  f'{mm(r["same_e"], lambda x: f"{x:.4f}")} | {np.mean(r["same_steps"]):.0f} | '
                  f'{np.mean(r["same_wall"]):.2f} |')
    chaos = {k[1]: v for k, v in floor.items() if isinstance(k, tuple)}
    floor = {k: v for k, v in floor.items() if not isinstance(k, tuple)}
    for law, (p, e) in floor.items():
        print(f'\nseed-to-seed at dt_safety {dref:g}, {law}: max |Δφ| {p:.2f}°, max |Δe| {e:.4f} '
              f'(mean over the pairs of seeds)')
    json.dump({'rows': rows, 'seed_to_seed': floor, 'chaos': chaos}, open(os.path.join(a.out, 'study-step.json'), 'w'),
              indent=1)
    figure(a, rows, laws, seeds, dref, floor, chaos)


def figure(a, rows, laws, seeds, dref, floor, chaos):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 4, figsize=(17, 4.2))
    for law, mk, col in zip(laws, 'os', ('C0', 'C1')):
        rr = [r for r in rows if r['law'] == law and r['skin'] == 0]
        ax[0].loglog([r['dt'] for r in rr if r['drift']], [np.mean(r['drift']) for r in rr if r['drift']],
                     mk + '-', color=col, label=law)
        rd = [r for r in rr if r['dt'] != dref and r['wall']]
        for k, key, same, lab in ((1, 'dphi', 'same_phi', 'max |Δφ| along RLD (°)'),
                                  (2, 'de', 'same_e', 'max |Δe| along RLD')):
            ax[k].plot([r['dt'] for r in rd], [np.mean(r[key]) for r in rd], mk + '--', color=col,
                       label=f'{law}: each run prepares its sample')
            rs = [r for r in rd if r[same]]
            ax[k].plot([r['dt'] for r in rs], [np.mean(r[same]) for r in rs], mk + '-', color=col,
                       label=f'{law}: one confined sample')
            if law in floor:
                ax[k].axhline(floor[law][k - 1], ls=':', color=col, label=f'{law}: seed to seed')
            if law in chaos:
                ax[k].axhline(np.mean([x[k - 1] for x in chaos[law]]), ls='-.', color=col, lw=0.8,
                              label=f'{law}: one sample, dt_safety {a.chaos_dt:g}')
            ax[k].set_ylabel(lab)
            ax[k].set_xlabel('time.dt_safety')
        rt = [r for r in rr if r.get('timing')]
        ax[3].plot([r['dt'] for r in rt], [r['timing'][1] for r in rt], mk + '-', color=col,
                   label=f'{law}, automatic skin')
        rk = [r for r in rows if r['law'] == law and r['skin'] != 0 and r.get('timing')]
        for r in rk:
            ax[3].plot(r['dt'], r['timing'][1], 'x', color=col)
            ax[3].annotate(f'skin {r["skin"]:g} m', (r['dt'], r['timing'][1]), textcoords='offset points',
                           xytext=(4, 0), fontsize=7, color=col)
    ax[0].set_xlabel('time.dt_safety')
    ax[0].set_ylabel('max |E/E0 - 1| while no contact is open')
    ax[0].set_title('energy drift, free frictionless cloud')
    ax[1].set_title(f'φ vs dt_safety {dref:g}, mean of {len(seeds)} seeds')
    ax[2].set_title(f'e vs dt_safety {dref:g}, mean of {len(seeds)} seeds')
    ax[3].set_title('cost: shear test wall time, seed 1')
    ax[3].set_xlabel('time.dt_safety')
    ax[3].set_ylabel('wall / wall at 0.2 (median of paired ratios)')
    for x in ax:
        x.grid(alpha=0.3)
        x.legend(fontsize=7)
    fig.tight_layout()
    out = a.figure or os.path.join(a.out, 'study-step.png')
    fig.savefig(out, dpi=100)
    print(f'study: figure {out}', file=sys.stderr)


if __name__ == '__main__':
    main()
