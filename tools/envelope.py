#!/usr/bin/python3
"""A failure envelope in one command: direct shear tests of one scene at
several normal stresses, the peak and residual shear stress of each, and the
Mohr-Coulomb fit tau = c + sigma_n tan(phi) through them.

    envelope.py SCENE --sigma 0.5e6,1e6,2e6,4e6 [--seeds 1,2] [--breakage]
                [--out DIR] [--set key.path=value ...] [--threads N]
                [--dexfem PATH] [--no-figure] [--per-sigma]

Writes to DIR (results/envelope-<scene name> by default):
  runs/s<seed>-<sigma>/  one `dexfem run` results folder per test
  envelope.csv           one row per (mode, seed, sigma): peak and residual tau
  envelope.md            the same table, the fits (c, phi, R^2) and the spread
  envelope.png           peak and residual tau against sigma_n with the fits

Measures, from each run's series.csv (shearing rows, phase 4):
  peak tau      max over the run of the 0.5 % RLD moving average of sb_shear
                (the boundary shear stress, Pa); its RLD; the peak phi_macro
                (eq. 28, deg) of the same moving average;
  residual tau  mean of sb_shear over the last 2 % RLD of the run.
The fit is least squares of tau = c + sigma_n tan(phi) over every point (all
seeds), with sigma_n the prescribed shear_box.sigma_v; R^2 of that fit.

The sample.  By default ONE sample per seed: the scene with breakage off,
prepared (compaction at shear_box.compaction_stress, relaxation, confinement)
and run just past the start of shearing (runs/s<seed>-sample); every normal
stress is then a run --from its checkpoint-confined.dxc with that
shear_box.sigma_v: the protocol re-confines the sample to it, servo and
relaxation as in the first confinement, before shearing
(docs/direct-shear.md).  The samples sheared below the preparation stress are
then overconsolidated.  --per-sigma gives every normal stress its own sample
instead: the same scene and seed, compacted and confined at that sigma
(shear_box.compaction_stress = sigma_v: each normally consolidated).

Needs the dexfem command (build/dexfem by default, or --dexfem, or
$DEXFEM) and Debian's /usr/bin/python3 with numpy (matplotlib for the
figure).
"""
import argparse
import csv
import math
import os
import subprocess
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SHEARING = 4              # series.csv phase of the lateral displacement
PEAK_WINDOW = 0.005       # moving average window of the peak (RLD, fraction)
RESIDUAL_WINDOW = 0.02    # the residual is the mean over the last 2 % RLD


def floats(text):
    return [float(x) for x in text.split(",") if x.strip()]


def ints(text):
    return [int(x) for x in text.split(",") if x.strip()]


def sigma_tag(s):
    """0.5e6 -> '0.5MPa' (a folder name)"""
    return f"{s / 1e6:g}MPa"


# ---------------------------------------------------------------- runs
def dexfem_run(args, sets, out, extra=()):
    """One `dexfem run` into out (skipped when out already has run.json and
    series.csv and --rerun is not given); returns out."""
    if not args.rerun and os.path.isfile(f"{out}/run.json") and os.path.isfile(f"{out}/series.csv"):
        return out
    cmd = [args.dexfem, "run", args.scene, "--out", out, "--quiet", "--no-figures"]
    if args.threads:
        cmd += ["--threads", str(args.threads)]
    for s in list(args.set) + list(sets):
        cmd += ["--set", s]
    cmd += list(extra)
    print("envelope:", " ".join(cmd), file=sys.stderr)
    r = subprocess.run(cmd)
    if r.returncode != 0:
        sys.exit(f"envelope: dexfem run failed (exit {r.returncode}): {' '.join(cmd)}")
    return out


def common_sets(args, seed):
    """The overrides every shear run of a seed gets."""
    return [f"seed={seed}", f"breakage.enabled={'true' if args.breakage else 'false'}"]


def per_sigma_runs(args, seed):
    """Today's envelope: one sample per sigma (same seed), compacted and
    confined at that sigma, then sheared.  Returns [(sigma, folder)]."""
    out = []
    for s in args.sigma:
        d = os.path.join(args.out, "runs", f"s{seed}-{sigma_tag(s)}")
        sets = common_sets(args, seed) + [f"shear_box.sigma_v={s!r}",
                                          f"shear_box.compaction_stress={s!r}"]
        out.append((s, dexfem_run(args, sets, d)))
    return out


def prepare_sample(args, seed):
    """One confined sample per seed, BD (as tools/direct_shear.sh prepares the
    sample BE starts from): the scene with the shear runs' overrides, run just
    past the start of shearing; its checkpoint-confined.dxc is the rld-0 state,
    which a run --from it may shear at another sigma_v (the protocol
    re-confines it, docs/direct-shear.md) or to another rld_end."""
    d = os.path.join(args.out, "runs", f"s{seed}-sample")
    sets = [f"seed={seed}", "breakage.enabled=false", "shear_box.rld_end=0.001"]
    dexfem_run(args, sets, d)
    return os.path.join(d, "checkpoint-confined.dxc")


def shared_sample_runs(args, seed):
    """One sample per seed (prepare_sample), re-confined to and sheared at each
    sigma --from its confined checkpoint (the default).  Returns [(sigma, folder)]."""
    ckpt = prepare_sample(args, seed)
    out = []
    for s in args.sigma:
        d = os.path.join(args.out, "runs", f"s{seed}-{sigma_tag(s)}")
        sets = common_sets(args, seed) + [f"shear_box.sigma_v={s!r}"]
        out.append((s, dexfem_run(args, sets, d, extra=("--from", ckpt))))
    return out


# ---------------------------------------------------------------- measures
def read_series(folder):
    """The shearing rows of folder/series.csv as {column: float array}."""
    with open(os.path.join(folder, "series.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    cols = {k: np.array([float(r[k]) for r in rows]) for k in (rows[0] if rows else {})}
    if "phase" not in cols:
        sys.exit(f"envelope: {folder}/series.csv has no phase column")
    keep = cols["phase"] == SHEARING
    if not keep.any():
        sys.exit(f"envelope: {folder}/series.csv has no shearing rows")
    return {k: v[keep] for k, v in cols.items()}


def moving_average(rld, y, window):
    """Mean of y over the rows with rld in (rld_i - window, rld_i], for each
    row i: a window in RLD, not in rows, so it does not depend on
    output_rld."""
    out = np.empty_like(y)
    lo = 0
    for i in range(len(y)):
        while rld[lo] <= rld[i] - window:
            lo += 1
        out[i] = y[lo:i + 1].mean()
    return out


def measure(folder):
    """Peak and residual of one run (docstring at the top)."""
    s = read_series(folder)
    rld, tau = s["rld"], s["sb_shear"]
    avg = moving_average(rld, tau, PEAK_WINDOW)
    ip = int(np.argmax(avg))
    phi = moving_average(rld, s["phi_macro"], PEAK_WINDOW) if "phi_macro" in s else None
    tail = rld >= rld[-1] - RESIDUAL_WINDOW
    return {"peak_tau": float(avg[ip]), "peak_rld": float(rld[ip]),
            "peak_phi_macro": float(np.nanmax(phi)) if phi is not None else math.nan,
            "residual_tau": float(tau[tail].mean()),
            "end_rld": float(rld[-1]), "sigma_measured": float(s["sb_vertical"][tail].mean())
            if "sb_vertical" in s else math.nan}


def mohr_coulomb(sigma, tau):
    """Least squares tau = c + sigma tan(phi): (c in Pa, phi in deg, R^2).
    One distinct sigma gives no fit (nan)."""
    x, y = np.asarray(sigma, float), np.asarray(tau, float)
    if len(x) < 2 or np.ptp(x) == 0:
        return math.nan, math.nan, math.nan
    slope, c = np.polyfit(x, y, 1)
    res = y - (c + slope * x)
    ss = float(((y - y.mean()) ** 2).sum())
    r2 = 1 - float((res ** 2).sum()) / ss if ss > 0 else 1.0
    return float(c), math.degrees(math.atan(slope)), r2


# ---------------------------------------------------------------- outputs
FIELDS = ("seed", "sigma_n", "peak_tau", "peak_rld", "peak_phi_macro", "residual_tau",
          "end_rld", "sigma_measured", "folder")


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(FIELDS)
        for r in rows:
            w.writerow([r[k] if isinstance(r[k], (int, str)) else repr(r[k]) for k in FIELDS])


def spread(rows, key):
    """Per sigma: (sigma, mean, min, max) of key over the seeds."""
    out = []
    for s in sorted({r["sigma_n"] for r in rows}):
        v = [r[key] for r in rows if r["sigma_n"] == s]
        out.append((s, float(np.mean(v)), float(np.min(v)), float(np.max(v))))
    return out


def write_md(path, rows, fits, args):
    L = [f"# Failure envelope: {os.path.basename(args.scene)}", "",
         f"Breakage {'enabled (BE)' if args.breakage else 'disabled (BD)'}; seeds "
         f"{', '.join(map(str, args.seeds))}; "
         + ("one shared sample per seed, re-confined to each σn." if args.shared_sample else
            "one sample per σn and seed (same seed; compacted and confined at that σn)."), "",
         "Peak: max of the 0.5 % RLD moving average of the boundary shear stress; residual: "
         "mean over the last 2 % RLD; φ_macro: eq. 28, the peak of its 0.5 % RLD moving "
         "average.", "",
         "| seed | σn (MPa) | peak τ (MPa) | RLD at peak (%) | peak φ_macro (°) | residual τ (MPa) "
         "| end RLD (%) |",
         "|---|---|---|---|---|---|---|"]
    for r in rows:
        L.append(f"| {r['seed']} | {r['sigma_n'] / 1e6:.4g} | {r['peak_tau'] / 1e6:.4g} "
                 f"| {100 * r['peak_rld']:.3g} | {r['peak_phi_macro']:.3g} "
                 f"| {r['residual_tau'] / 1e6:.4g} | {100 * r['end_rld']:.3g} |")
    L += ["", "Mohr–Coulomb fit τ = c + σn tan φ (least squares over every point):", "",
          "| envelope | c (kPa) | φ (°) | R² |", "|---|---|---|---|"]
    for name, (c, phi, r2) in fits.items():
        L.append(f"| {name} | {c / 1e3:.4g} | {phi:.4g} | {r2:.4g} |")
    if len(args.seeds) > 1:
        L += ["", "Spread over the seeds (mean [min, max], MPa):", "",
              "| σn (MPa) | peak τ | residual τ |", "|---|---|---|"]
        for (s, pm, plo, phi_), (_, rm, rlo, rhi) in zip(spread(rows, "peak_tau"),
                                                        spread(rows, "residual_tau")):
            L.append(f"| {s / 1e6:.4g} | {pm / 1e6:.4g} [{plo / 1e6:.4g}, {phi_ / 1e6:.4g}] "
                     f"| {rm / 1e6:.4g} [{rlo / 1e6:.4g}, {rhi / 1e6:.4g}] |")
    with open(path, "w") as f:
        f.write("\n".join(L) + "\n")


def write_fits_csv(path, fits):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(("envelope", "c", "phi_deg", "r2"))
        for name, (c, phi, r2) in fits.items():
            w.writerow((name, repr(c), repr(phi), repr(r2)))


def figure(path, rows, fits):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.5))
    smax = max(r["sigma_n"] for r in rows)
    xs = np.linspace(0, 1.05 * smax, 50)
    for key, name, colour in (("peak_tau", "peak", "tab:red"),
                              ("residual_tau", "residual", "tab:blue")):
        ax.plot([r["sigma_n"] / 1e6 for r in rows], [r[key] / 1e6 for r in rows], "o",
                color=colour, alpha=0.5, ms=4)
        sp = spread(rows, key)
        ax.errorbar([s / 1e6 for s, *_ in sp], [m / 1e6 for _, m, _, _ in sp],
                    yerr=[[(m - lo) / 1e6 for _, m, lo, _ in sp], [(hi - m) / 1e6 for _, m, _, hi in sp]],
                    fmt="s", color=colour, capsize=3, ms=5)
        c, phi, r2 = fits[name]
        if not math.isnan(c):
            ax.plot(xs / 1e6, (c + xs * math.tan(math.radians(phi))) / 1e6, "-", color=colour,
                    label=f"{name}: c = {c / 1e3:.3g} kPa, φ = {phi:.3g}°, R² = {r2:.3f}")
    ax.set_xlabel("σn (MPa)")
    ax.set_ylabel("τ (MPa)")
    ax.set_xlim(0, None)
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ---------------------------------------------------------------- main
def parse(argv):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scene")
    p.add_argument("--sigma", type=floats, required=True, help="normal stresses (Pa), comma separated")
    p.add_argument("--seeds", type=ints, default=[1], help="seeds, comma separated (default 1)")
    p.add_argument("--breakage", action="store_true", help="breakage enabled (BE); BD otherwise")
    p.add_argument("--out", help="folder (default results/envelope-<scene stem>)")
    p.add_argument("--set", action="append", default=[], help="a scene override for every run")
    p.add_argument("--threads", type=int, default=0)
    p.add_argument("--dexfem", default=os.environ.get("DEXFEM", os.path.join(ROOT, "build", "dexfem")))
    p.add_argument("--shared-sample", action="store_true", default=True,
                   help="one sample per seed, re-confined to each sigma (the default)")
    p.add_argument("--per-sigma", dest="shared_sample", action="store_false",
                   help="one sample per sigma instead, compacted at that sigma (normally consolidated)")
    p.add_argument("--rerun", action="store_true", help="run again even where a run folder is complete")
    p.add_argument("--no-figure", action="store_true")
    a = p.parse_args(argv)
    if not a.sigma or any(not (s > 0) for s in a.sigma):
        p.error("--sigma: give positive normal stresses (Pa)")
    if not a.seeds:
        p.error("--seeds: give at least one seed")
    if a.out is None:
        stem = os.path.splitext(os.path.basename(a.scene))[0]
        a.out = os.path.join("results", f"envelope-{stem}")
    return a


def main(argv=None):
    args = parse(sys.argv[1:] if argv is None else argv)
    os.makedirs(args.out, exist_ok=True)
    runs = shared_sample_runs if args.shared_sample else per_sigma_runs
    rows = []
    for seed in args.seeds:
        for sigma, folder in runs(args, seed):
            m = measure(folder)
            rows.append(dict(seed=seed, sigma_n=sigma, folder=os.path.relpath(folder, args.out), **m))
    fits = {name: mohr_coulomb([r["sigma_n"] for r in rows], [r[key] for r in rows])
            for name, key in (("peak", "peak_tau"), ("residual", "residual_tau"))}
    write_csv(os.path.join(args.out, "envelope.csv"), rows)
    write_fits_csv(os.path.join(args.out, "envelope-fit.csv"), fits)
    write_md(os.path.join(args.out, "envelope.md"), rows, fits, args)
    if not args.no_figure:
        figure(os.path.join(args.out, "envelope.png"), rows, fits)
    with open(os.path.join(args.out, "envelope.md")) as f:
        sys.stdout.write(f.read())
    return 0


if __name__ == "__main__":
    sys.exit(main())
