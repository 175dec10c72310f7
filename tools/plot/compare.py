#!/usr/bin/python3
"""Compare results folders the way the paper's section 5 compares BD and BE,
as Markdown on stdout:

    compare.py DIR [DIR ...] [--labels A B ...]

Any number of runs (labels default to the folder names).  For the shear box
runs: peak and residual mobilized friction angle (eq. 28), maximum dilation,
void ratio at the start and at the end, particles at the end, Table 4 (strong
contacts and participation number at 0, 4 % RLD and the end), in the same
layout the contact classes with the thresholds fixed at the start of
shearing and the principal directions θa, θn, θt, the anisotropies at the
peak, the runs along the test (0.1, 1, 4, 9 % and the end) and the overlap
depths.  Cr % and Br % (and the fragments per third of the height) are shown
only when a run is breakable (runinfo.py: run.json says it), and only for the
breakable runs.  Runs without a shear box get a table of their own, over
time: steps, time, kinetic energy, coordination, contacts.  Every number is
read from the folders' series.csv, so the table is reproducible from the
runs.

Each run reports only the RLD marks it reached: a mark past its last row
prints "—" (never the value of its last row), and a row of the along-the-test
table appears only when some run reached it.  RLD 0 is the rld-0 row (the
last confinement row, the state shearing starts from; a run started --from a
checkpoint has none, and its first shearing row, 0.1 % RLD, stands in, said
under the table).  An undefined value or a column the folder lacks prints
"–"; a breakage cell of a run without breakage "n/a".
"""
import argparse
import csv
import glob
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from runinfo import SHEARING, labels_for, run_kind  # noqa: E402


def load(d):
    """The shearing rows (phase 4) as columns, or, without any, every row (a
    free run); under "rld0" the rld-0 row (the last confinement row before
    the shearing rows) as a dict, or None."""
    with open(f"{d}/series.csv") as f:
        rows = [r for r in csv.DictReader(f)]
    out = {k: [float(r[k]) if r[k] != "" else math.nan for r in rows] for k in rows[0]} if rows else {}
    phase = out.get("phase", [])
    shear = [i for i, p in enumerate(phase) if p == SHEARING]
    keep = shear or list(range(len(phase)))
    s = {k: [v[i] for i in keep] for k, v in out.items()}
    conf = [i for i in range(shear[0] if shear else len(phase)) if phase[i] == 3]
    s["rld0"] = {k: v[conf[-1]] for k, v in out.items()} if conf and shear else None
    s.setdefault("rld", [])
    return s


class Run:
    """One folder: its label, kind (runinfo.run_kind) and series."""

    def __init__(self, path, label):
        self.path, self.label = path, label
        self.shear, self.breakage = run_kind(path)
        self.s = load(path)
        if self.shear and not self.s["rld"]:
            self.shear = False          # a shear scene that never sheared: report it over time
        self.end = self.s["rld"][-1] if self.shear else None


def reached(s, rld):
    """Did the run's shearing rows get to rld (fraction)?  A 1e-6 slack
    absorbs the output RLD's rounding (a row at 0.0399999)."""
    return bool(s["rld"]) and max(s["rld"]) >= rld - 1e-6


def at(s, key, rld):
    """Value of key at the row nearest to rld (fraction)."""
    r = s["rld"]
    i = min(range(len(r)), key=lambda k: abs(r[k] - rld))
    return s[key][i]


MARKS = (0.0, 0.04, 0.18)   # Table 4's RLD marks (fractions)
ALONG = (0.001, 0.01, 0.04, 0.09)  # the along-the-test marks, then each run's end
NOT_REACHED = "—"
NOT_APPLICABLE = "n/a"


def at_mark(s, key, mark):
    """key at an RLD mark: the rld-0 row for 0 (the first shearing row when
    the series has none), the nearest shearing row for the others; NOT_REACHED
    when the run ended before the mark, None when the column is missing."""
    if key not in s or not s["rld"]:
        return None
    if mark == 0:
        return s["rld0"][key] if s["rld0"] else s[key][0]
    if not reached(s, mark):
        return NOT_REACHED
    return at(s, key, mark)


def fmt(x, nd=3):
    if x is NOT_REACHED or x is NOT_APPLICABLE:
        return x
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}g}"


def summary(run):
    """The shear quantities of one run (a dict of numbers, NOT_REACHED or
    NOT_APPLICABLE)."""
    s = run.s
    phi = s["phi_macro"]
    ip = max(range(len(phi)), key=lambda k: phi[k])
    e = s["void_ratio"]
    end = run.end
    tail = [phi[k] for k in range(len(phi)) if s["rld"][k] >= end - 0.02]

    def brk(key, mark):
        if not run.breakage:
            return NOT_APPLICABLE
        return at(s, key, end) if mark is None else at_mark(s, key, mark)
    return {
        "peak_phi": phi[ip], "peak_rld": 100 * s["rld"][ip],
        "residual_phi": sum(tail) / len(tail),
        "e0": e[0], "emin": min(e), "emax": max(e), "e_end": e[-1],
        "dilation": max(e) - min(e),
        "cr4": brk("cracked_pct", 0.04), "br4": brk("broken_pct", 0.04),
        "cr_end": brk("cracked_pct", None), "br_end": brk("broken_pct", None),
        "n_end": s["n_particles"][-1], "end_rld": 100 * end,
        "strong": [at_mark(s, "n_strong", 0.0), at_mark(s, "n_strong", 0.04), at(s, "n_strong", end)],
        "gamma": [at_mark(s, "gamma", 0.0), at_mark(s, "gamma", 0.04), at(s, "gamma", end)],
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
    # particles_<k>.vtp, or over MPI ranks particles_<k>.pvtp (not a
    # rank's piece, particles_<k>_<r>.vtp)
    ks = [int(m.group(1)) for f in glob.glob(f"{d}/snapshots/particles_*.*vtp")
          if (m := re.fullmatch(r"particles_(\d+)\.p?vtp", os.path.basename(f)))]
    if not ks:
        return None
    pd = vtp.read(vtp.snapshot_path(d, "particles", max(ks)))
    wall = pd.cell_data["wall"]
    frag = pd.cell_data["broken"]
    ys = np.array([pd.points[c, 1].mean() if len(c) else np.nan for c in pd.polys])
    keep = wall == 0
    y0, y1 = np.nanmin(ys[keep]), np.nanmax(ys[keep])
    t = (ys - y0) / max(y1 - y0, 1e-300)
    return [int(((frag == 1) & keep & (t >= a) & (t < b)).sum())
            for a, b in ((0, 1 / 3), (1 / 3, 2 / 3), (2 / 3, 1.01))]


def table(head, rows):
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(r) + " |")


def shear_report(runs):
    sums = [summary(r) for r in runs]
    labels = [r.label for r in runs]
    any_breakage = any(r.breakage for r in runs)
    rows = [
        ("peak mobilized friction angle φ (eq. 28), °", "peak_phi"),
        ("RLD at the peak, %", "peak_rld"),
        ("residual φ (mean over the last 2 % RLD), °", "residual_phi"),
        ("void ratio at the start of shearing", "e0"),
        ("minimum void ratio (contraction)", "emin"),
        ("maximum dilation (e_max − e_min)", "dilation"),
        ("final void ratio", "e_end"),
        ("RLD at the end, %", "end_rld"),
    ]
    if any_breakage:
        rows += [("Cr % at 4 % RLD", "cr4"), ("Br % at 4 % RLD", "br4"),
                 ("Cr % at the end", "cr_end"), ("Br % at the end", "br_end")]
    rows += [("particles at the end", "n_end"), ("peak boundary τ/σv", "sb_peak")]
    table(["quantity"] + labels, [[lab] + [fmt(x[k], 4) for x in sums] for lab, k in rows])
    print()
    print("Table 4 layout (RLD 0 %, 4 %, the run's end):")
    print()
    table(["sample", "strong contacts 0", "4", "end", "Γ 0", "4", "end"],
          [[r.label] + [fmt(x, 4) for x in sm["strong"]] + [fmt(x, 3) for x in sm["gamma"]]
           for r, sm in zip(runs, sums)])
    fixed_and_directions(runs)
    for r in runs:
        th = thirds(r.path) if r.breakage else None
        if th:
            print()
            print(f"{r.label} fragments per third of the height (lower, middle, upper): "
                  f"{th[0]}, {th[1]}, {th[2]}")
    print()
    table(["anisotropy at the peak", "a", "a_n", "a_t"],
          [[r.label] + [fmt(x, 3) for x in sm["aniso"]] for r, sm in zip(runs, sums)])
    print()
    along(runs)
    print()
    print("Overlap depth / size at the start of shearing -> at the end (mean, max):")
    print()
    for r in runs:
        s = r.s
        if "overlap_mean" not in s:
            continue
        print(f"- {r.label}: mean {100 * s['overlap_mean'][0]:.2g} % -> {100 * s['overlap_mean'][-1]:.2g} %, "
              f"max {100 * s['overlap_max'][0]:.2g} % -> {100 * s['overlap_max'][-1]:.2g} %")


def fixed_and_directions(runs):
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
    for r in runs:
        print(row(r.label, r.s, keys))
    print()
    print(f"Principal directions, ° (RLD {heads}; {NOT_REACHED}: not reached):")
    print()
    print(f"| sample | θa {marks} | θn {marks} | θt {marks} |")
    print("|---|" + "---|" * (3 * len(MARKS)))
    for r in runs:
        print(row(r.label, r.s, (("theta_a", 3), ("theta_n", 3), ("theta_t", 3))))
    for r in runs:
        if r.s["rld"] and not r.s["rld0"]:
            print()
            print(f"{r.label}: no rld-0 row in series.csv (run --from a checkpoint): RLD 0 is its "
                  f"first shearing row, {100 * r.s['rld'][0]:.2g} %.")


def along(runs):
    """The runs along the test: friction angle, void ratio, slope of the
    horizontal displacement profile, SD of the vertical displacements, mean
    |rotation|, and Cr %, Br % where a run is breakable.  One row per mark and
    run, only the marks the run reached; each run's end last."""
    any_breakage = any(r.breakage for r in runs)
    head = ["RLD", "sample", "φ (°)", "e", "slope d(Δx)/dy", "SD of Δy (m)", "mean \\|Δθ\\| (rad)"]
    if any_breakage:
        head += ["Cr %", "Br %"]
    rows = []
    marks = sorted({m for m in ALONG if any(reached(r.s, m) for r in runs)})
    for m in marks + ["end"]:
        for r in runs:
            rld = r.end if m == "end" else m
            if m != "end" and not reached(r.s, m):
                continue
            if m != "end" and abs(r.end - m) < 1e-6:
                continue    # the end row says it

            def v(k, f):
                return format(at(r.s, k, rld), f) if k in r.s else "–"
            row = [f"{100 * rld:.3g} %" + (" (end)" if m == "end" else ""), r.label,
                   v("phi_macro", ".1f"), v("void_ratio", ".3f"), v("dx_height_slope", ".3f"),
                   v("dy_std", ".3f"), v("rotation_mean_abs", ".3f")]
            if any_breakage:
                row += ([v("cracked_pct", ".1f"), v("broken_pct", ".1f")] if r.breakage
                        else [NOT_APPLICABLE, NOT_APPLICABLE])
            rows.append(row)
    table(head, rows)


def free_report(runs):
    """Runs without a shear box, over time: the last row and the extremes."""
    print("Runs without a shear box (series over time; the last row):")
    print()

    def last(s, k, nd=4):
        return fmt(s[k][-1], nd) if k in s and s[k] else "–"

    def peak(s, k):
        vals = [x for x in s.get(k, []) if not math.isnan(x)]
        return fmt(max(vals), 4) if vals else "–"
    rows = []
    for r in runs:
        s = r.s
        rows.append([r.label, last(s, "step", 10), last(s, "time"), last(s, "n_particles"),
                     last(s, "n_contacts"), last(s, "coordination"), last(s, "kinetic_energy"),
                     peak(s, "kinetic_energy")] +
                    ([last(s, "cracked_pct"), last(s, "broken_pct")] if any(x.breakage for x in runs) and r.breakage
                     else ([NOT_APPLICABLE, NOT_APPLICABLE] if any(x.breakage for x in runs) else [])))
    head = ["run", "steps", "time (s)", "particles", "contacts", "coordination",
            "kinetic energy (J/m)", "max kinetic energy (J/m)"]
    if any(x.breakage for x in runs):
        head += ["Cr %", "Br %"]
    table(head, rows)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folders", nargs="+", metavar="DIR", help="results folders")
    ap.add_argument("--labels", nargs="+", help="one label per folder (default: the folder names)")
    args = ap.parse_args(argv)
    labels = labels_for(ap, args.folders, args.labels)
    for p in args.folders:
        if not os.path.isfile(os.path.join(p, "series.csv")):
            ap.error(f"{p}: no series.csv")
    runs = [Run(p, lab) for p, lab in zip(args.folders, labels)]
    shear = [r for r in runs if r.shear]
    free = [r for r in runs if not r.shear]
    if shear:
        shear_report(shear)
    if free:
        if shear:
            print()
        free_report(free)
    return 0


if __name__ == "__main__":
    sys.exit(main())
