#!/usr/bin/env python3
"""A small study through the Python module: the small direct shear scene
(scenes/direct-shear-small.json) sheared under two confining stresses
(shear_box.sigma_v), breakage off, to a short RLD; the stress ratio
tau / sigma_v against RLD for both, drawn into a PNG.

The two simulations run at once, one per thread: the engine releases the
GIL while it steps (ctypes does for every foreign call), and two
simulations share no state.  Ctrl-C stops both cleanly.  About a minute on
two cores with the defaults.

usage: tools/examples/envelope_two_stresses.py [--out envelope.png]
           [--stresses 1e6 2e6] [--rld-end 0.04] [--scene SCENE]
(with tools/setup.sh's .pth file in place; otherwise PYTHONPATH=python)"""
import argparse
import os
import sys
import threading

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, 'python'))  # the checkout's module, if not on the path
import dexfem  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scene', default=os.path.join(ROOT, 'scenes', 'direct-shear-small.json'))
    ap.add_argument('--stresses', type=float, nargs='+', default=[1e6, 2e6],
                    help='confining stresses sigma_v (Pa)')
    ap.add_argument('--rld-end', type=float, default=0.04, help='RLD to shear to (fraction)')
    ap.add_argument('--out', default='envelope.png')
    a = ap.parse_args()

    sims = [dexfem.Simulation(a.scene, set={'shear_box.sigma_v': s, 'breakage.enabled': False,
                                             'shear_box.rld_end': a.rld_end})
            for s in a.stresses]
    errors = [None] * len(sims)

    def run(k):
        try:
            sims[k].run()  # in a thread: a plain call, the GIL released while it runs
        except dexfem.Error as e:
            errors[k] = e

    threads = [threading.Thread(target=run, args=(k,)) for k in range(len(sims))]
    for t in threads:
        t.start()
    phase, rld = sims[0].columns.index('phase'), sims[0].columns.index('rld')

    def where(sim):
        # from the rows the engine has handed over (sim.state would read the
        # simulation while its thread steps it)
        r = sim.rows[-1] if sim.rows else None
        return '%s %.2f %%' % (dexfem.PHASES[int(r[phase])], 100 * r[rld]) if r else 'starting'

    try:
        for t in threads:
            while t.is_alive():
                t.join(0.5)
                print('\r' + '   '.join(where(s) for s in sims) + '   ', end='', file=sys.stderr,
                      flush=True)
    except KeyboardInterrupt:
        for s in sims:
            s.stop()
        for t in threads:
            t.join()
        print('\nstopped', file=sys.stderr)
        return 130
    print(file=sys.stderr)
    for k, e in enumerate(errors):
        if e:
            print('sigma_v %g Pa: %s' % (a.stresses[k], e), file=sys.stderr)
            return 1

    fig, ax = plt.subplots(figsize=(6, 4))
    shearing = dexfem.PHASES.index('shearing')
    for stress, sim in zip(a.stresses, sims):
        s = sim.series
        m = s['phase'] == shearing
        ax.plot(100 * s['rld'][m], s['sb_shear'][m] / s['sb_vertical'][m],
                label='$\\sigma_v$ = %g MPa' % (stress / 1e6))
        print('sigma_v %g Pa: peak tau/sigma_v %.3f, %d rows, %d steps' %
              (stress, (s['sb_shear'][m] / s['sb_vertical'][m]).max(), m.sum(), sim.state.step))
    ax.set_xlabel('RLD (%)')
    ax.set_ylabel('$\\tau / \\sigma_v$')
    ax.set_title('Direct shear, %s, breakage off' % os.path.basename(a.scene))
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    print('wrote', a.out)
    for s in sims:
        s.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
