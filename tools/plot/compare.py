#!/usr/bin/python3
"""Compare a breakage-disabled (BD) and a breakage-enabled (BE) results folder
the way the paper's section 5 does, as Markdown on stdout:

    compare.py BD_DIR BE_DIR

Peak and residual mobilized friction angle (eq. 28), maximum dilation, void
ratio at the start and at the end, Cr % and Br % at 4 % and 18 % RLD, number
of particles at the end, Table 4 (strong contacts and participation number at
0, 4 and 18 % RLD), in the same layout the contact classes with the
thresholds fixed at the start of shearing and the principal directions θa, θn,
θt, the anisotropies at the peak, the two samples along the test (0.1, 1, 4,
9 % and the end) and the overlap depths.  Every number is read from the
folders' series.csv, so the table is reproducible from the runs.

The fixed-threshold and direction tables read each mark where the run has it:
RLD 0 is the rld-0 row (the last confinement row, the state shearing starts
from; a run started --from a checkpoint has none, and its first shearing row,
0.1 % RLD, stands in, said under the table), 4 % and 18 % the nearest
shearing row; a mark the run did not reach prints "—" (an undefined value or
a column the folder lacks prints "–").
"""
import csv
import glob
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def load(d):
    """The shearing rows (phase 4) as columns; under "rld0" the rld-0 row
    (the last confinement row before them) as a dict, or None."""
    with open(f"{d}/series.csv") as f:
        rows = [r for r in csv.DictReader(f)]
    out = {k: [float(r[k]) for r in rows] for k in rows[0]} if rows else {}
    phase = out.get("phase", [])
    shear = [i for i, p in enumerate(phase) if p == 4]
    s = {k: [v[i] for i in shear] for k, v in out.items()}
    conf = [i for i in range(shear[0] if shear else len(phase)) if phase[i] == 3]
    s["rld0"] = {k: v[conf[-1]] for k, v in out.items()} if conf and shear else None
    return s


def at(s, key, rld):
    """Value of key at the row nearest to rld (fraction)."""
    r = s["rld"]
    i = min(range(len(r)), key=lambda k: abs(r[k] - rld))
    return s[key][i]


MARKS = (0.0, 0.04, 0.18)   # Table 4's RLD marks (fractions)
NOT_REACHED = "—"


def at_mark(s, key, mark):
    """key at an RLD mark: the rld-0 row for 0 (the first shearing row when
    the series has none), the nearest shearing row for the others; NOT_REACHED
    when the run ended before the mark, None when the column is missing."""
    if key not in s or not s["rld"]:
        return None
    if mark == 0:
        return s["rld0"][key] if s["rld0"] else s[key][0]
    if max(s["rld"]) < mark - 1e-6:
        return NOT_REACHED
    return at(s, key, mark)


def fmt(x, nd=3):
    if x is NOT_REACHED:
        return x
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
    fixed_and_directions(sbd, sbe)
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


def fixed_and_directions(bd, be):
    """Table 4's layout for the classes of the fixed thresholds of the start
    of shearing (series.csv n_strong0, n_medium0, n_weak0, fn_share_strong0;
    docs/analysis.md) and the principal directions θa, θn, θt."""
    marks = " | ".join(f"{100 * m:.0f}" for m in MARKS)
    heads = ", ".join(f"{100 * m:.0f} %" for m in MARKS)

    def row(name, s, keys):
        """keys: (column, significant digits) pairs, each at every mark"""
        return f"| {name} | " + " | ".join(fmt(at_mark(s, k, m), nd) for k, nd in keys for m in MARKS) + " |"
    print()
    print(f"Contact classes with the thresholds of the start of shearing, strong fn > 2⟨fn⟩₀, "
          f"weak fn < ⟨fn⟩₀ (RLD {heads}; {NOT_REACHED}: not reached):")
    print()
    print(f"| sample | strong {marks} | medium {marks} | weak {marks} | strong share of Σfn {marks} |")
    print("|---|" + "---|" * (4 * len(MARKS)))
    keys = (("n_strong0", 4), ("n_medium0", 4), ("n_weak0", 4), ("fn_share_strong0", 3))
    for name, s in (("BD", bd), ("BE", be)):
        print(row(name, s, keys))
    print()
    print(f"Principal directions, ° (RLD {heads}; {NOT_REACHED}: not reached):")
    print()
    print(f"| sample | θa {marks} | θn {marks} | θt {marks} |")
    print("|---|" + "---|" * (3 * len(MARKS)))
    for name, s in (("BD", bd), ("BE", be)):
        print(row(name, s, (("theta_a", 3), ("theta_n", 3), ("theta_t", 3))))
    for name, s in (("BD", bd), ("BE", be)):
        if s["rld"] and not s["rld0"]:
            print()
            print(f"{name}: no rld-0 row in series.csv (run --from a checkpoint): RLD 0 is its "
                  f"first shearing row, {100 * s['rld'][0]:.2g} %.")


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
