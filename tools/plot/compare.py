#!/usr/bin/python3
"""Compare a breakage-disabled (BD) and a breakage-enabled (BE) results folder
the way the paper's section 5 does, as Markdown on stdout:

    compare.py BD_DIR BE_DIR

Peak and residual mobilized friction angle (eq. 28), maximum dilation, void
ratio at the start and at the end, Cr % and Br % at 4 % and 18 % RLD, number
of particles at the end, Table 4 (strong contacts and participation number at
0, 4 and 18 % RLD), the anisotropies at the peak, the two samples along the
test (0.1, 1, 4, 9 % and the end) and the overlap depths.  Every number is read
from the folders' series.csv, so the table is reproducible from the runs.
"""
import csv
import glob
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def load(d):
    with open(f"{d}/series.csv") as f:
        rows = [r for r in csv.DictReader(f)]
    out = {k: [float(r[k]) for r in rows] for k in rows[0]} if rows else {}
    shear = [i for i, p in enumerate(out.get("phase", [])) if p == 4]
    return {k: [v[i] for i in shear] for k, v in out.items()}


def at(s, key, rld):
    """Value of key at the row nearest to rld (fraction)."""
    r = s["rld"]
    i = min(range(len(r)), key=lambda k: abs(r[k] - rld))
    return s[key][i]


def fmt(x, nd=3):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}g}"


def summary(s):
    phi = s["phi_macro"]
    ip = max(range(len(phi)), key=lambda k: phi[k])
    e = s["void_ratio"]
    end = s["rld"][-1]
    tail = [phi[k] for k in range(len(phi)) if s["rld"][k] >= end - 0.02]
    return {
        "peak_phi": phi[ip], "peak_rld": 100 * s["rld"][ip],
        "residual_phi": sum(tail) / len(tail),
        "e0": e[0], "emin": min(e), "emax": max(e), "e_end": e[-1],
        "dilation": max(e) - min(e),
        "cr4": at(s, "cracked_pct", 0.04), "br4": at(s, "broken_pct", 0.04),
        "cr18": at(s, "cracked_pct", end), "br18": at(s, "broken_pct", end),
        "n_end": s["n_particles"][-1], "end_rld": 100 * end,
        "strong": [at(s, "n_strong", x) for x in (0.0, 0.04, end)],
        "gamma": [at(s, "gamma", x) for x in (0.0, 0.04, end)],
        "aniso": [s[k][ip] for k in ("a", "an", "at")],
        "sb_peak": max(s["sb_shear"]) / max(1e-300, s["sb_vertical"][ip]),
    }


def thirds(d):
    """Fragments per third of the sample height in the folder's last
    particles snapshot (lower, middle, upper), or None without one."""
    try:
        import numpy as np
        import vtp
    except ImportError:
        return None
    files = sorted(glob.glob(f"{d}/snapshots/particles_*.vtp"),
                   key=lambda f: int(f.rsplit("_", 1)[1].split(".")[0]))
    if not files:
        return None
    pd = vtp.read(files[-1])
    wall = pd.cell_data["wall"]
    frag = pd.cell_data["broken"]
    ys = np.array([pd.points[c, 1].mean() if len(c) else np.nan for c in pd.polys])
    keep = wall == 0
    y0, y1 = np.nanmin(ys[keep]), np.nanmax(ys[keep])
    t = (ys - y0) / max(y1 - y0, 1e-300)
    return [int(((frag == 1) & keep & (t >= a) & (t < b)).sum())
            for a, b in ((0, 1 / 3), (1 / 3, 2 / 3), (2 / 3, 1.01))]


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    sbd, sbe = (load(d) for d in sys.argv[1:])
    bd, be = summary(sbd), summary(sbe)
    end = bd["end_rld"]
    print("| quantity | BD | BE |")
    print("|---|---|---|")
    rows = [
        ("peak mobilized friction angle φ (eq. 28), °", "peak_phi"),
        ("RLD at the peak, %", "peak_rld"),
        ("residual φ (mean over the last 2 % RLD), °", "residual_phi"),
        ("void ratio at the start of shearing", "e0"),
        ("minimum void ratio (contraction)", "emin"),
        ("maximum dilation (e_max − e_min)", "dilation"),
        ("final void ratio", "e_end"),
        ("Cr % at 4 % RLD", "cr4"), ("Br % at 4 % RLD", "br4"),
        (f"Cr % at {end:.0f} % RLD", "cr18"), (f"Br % at {end:.0f} % RLD", "br18"),
        ("particles at the end", "n_end"),
        ("peak boundary τ/σv", "sb_peak"),
    ]
    for label, k in rows:
        print(f"| {label} | {fmt(bd[k], 4)} | {fmt(be[k], 4)} |")
    print()
    print(f"Table 4 layout (RLD 0 %, 4 %, {end:.0f} %):")
    print()
    print("| sample | strong contacts 0 | 4 | end | Γ 0 | 4 | end |")
    print("|---|---|---|---|---|---|---|")
    for name, s in (("BD", bd), ("BE", be)):
        print(f"| {name} | " + " | ".join(fmt(x, 4) for x in s["strong"]) + " | " +
              " | ".join(fmt(x, 3) for x in s["gamma"]) + " |")
    th = thirds(sys.argv[2])
    if th:
        print()
        print(f"BE fragments per third of the height (lower, middle, upper): {th[0]}, {th[1]}, {th[2]}")
    print()
    print("| anisotropy at the peak | a | a_n | a_t |")
    print("|---|---|---|---|")
    for name, s in (("BD", bd), ("BE", be)):
        print(f"| {name} | " + " | ".join(fmt(x, 3) for x in s["aniso"]) + " |")
    print()
    along(sbd, sbe, end)
    print()
    print("Overlap depth / size at the start of shearing -> at the end (mean, max):")
    print()
    for name, s in (("BD", sbd), ("BE", sbe)):
        print(f"- {name}: mean {100 * s['overlap_mean'][0]:.2g} % -> {100 * s['overlap_mean'][-1]:.2g} %, "
              f"max {100 * s['overlap_max'][0]:.2g} % -> {100 * s['overlap_max'][-1]:.2g} %")
    return 0


def along(bd, be, end):
    """The two samples along the test: friction angle, void ratio, slope of
    the horizontal displacement profile, SD of the vertical displacements,
    mean |rotation|, and BE's Cr % and Br %."""
    print("| RLD | φ BD | φ BE | e BD | e BE | slope BD | BE | SD of Δy (m) BD | BE "
          "| mean \\|Δθ\\| (rad) BD | BE | Cr % | Br % |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for rld in (0.001, 0.01, 0.04, 0.09, end / 100):
        def v(s, k, f):
            return format(at(s, k, rld), f)
        print(f"| {100 * rld:.3g} % | {v(bd, 'phi_macro', '.1f')}° | {v(be, 'phi_macro', '.1f')}° "
              f"| {v(bd, 'void_ratio', '.3f')} | {v(be, 'void_ratio', '.3f')} "
              f"| {v(bd, 'dx_height_slope', '.3f')} | {v(be, 'dx_height_slope', '.3f')} "
              f"| {v(bd, 'dy_std', '.3f')} | {v(be, 'dy_std', '.3f')} "
              f"| {v(bd, 'rotation_mean_abs', '.3f')} | {v(be, 'rotation_mean_abs', '.3f')} "
              f"| {v(be, 'cracked_pct', '.1f')} | {v(be, 'broken_pct', '.1f')} |")


if __name__ == "__main__":
    sys.exit(main())
