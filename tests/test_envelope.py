#!/usr/bin/python3
"""tools/envelope.py on the small shear scene: two normal stresses, one seed,
a short shear (rld_end 1 %).  Checks the table against the runs' series.csv
and the Mohr-Coulomb fit against the one through the two points by hand.
Needs $DX_BUILD_DIR/dexfem; the runs go to a temporary folder."""
import csv
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILD = os.environ.get("DX_BUILD_DIR", os.path.join(ROOT, "build"))
SIGMAS = (1e6, 2e6)
failures = 0


def check(ok, what):
    global failures
    print(("ok   " if ok else "FAIL ") + what)
    failures += 0 if ok else 1


def close(a, b, rel=1e-9, abs_=0.0):
    return abs(a - b) <= max(rel * max(abs(a), abs(b)), abs_)


def series_measures(folder):
    """Peak (max of the 0.5 % RLD moving average) and residual (mean over
    the last 2 % RLD) of sb_shear, computed here independently."""
    with open(os.path.join(folder, "series.csv"), newline="") as f:
        rows = [r for r in csv.DictReader(f) if float(r["phase"]) == 4]
    rld = [float(r["rld"]) for r in rows]
    tau = [float(r["sb_shear"]) for r in rows]
    peak = -math.inf
    for i in range(len(rows)):
        w = [tau[k] for k in range(i + 1) if rld[k] > rld[i] - 0.005]
        peak = max(peak, sum(w) / len(w))
    tail = [tau[k] for k in range(len(rows)) if rld[k] >= rld[-1] - 0.02]
    return peak, sum(tail) / len(tail)


def main():
    exe = os.path.join(BUILD, "dexfem")
    with tempfile.TemporaryDirectory(prefix="dx-envelope-") as tmp:
        cmd = ["/usr/bin/python3", os.path.join(ROOT, "tools", "envelope.py"),
               os.path.join(ROOT, "scenes", "direct-shear-small.json"),
               "--sigma", ",".join(repr(s) for s in SIGMAS), "--seeds", "1",
               "--set", "shear_box.rld_end=0.01", "--threads", "2",
               "--out", tmp, "--dexfem", exe]
        r = subprocess.run(cmd, capture_output=True, text=True)
        check(r.returncode == 0, f"envelope.py exits 0 (got {r.returncode}: {r.stderr[-2000:]})")
        if r.returncode:
            return 1
        with open(os.path.join(tmp, "envelope.csv"), newline="") as f:
            rows = list(csv.DictReader(f))
        check(len(rows) == 2, f"two rows in envelope.csv (got {len(rows)})")
        check(sorted(float(x["sigma_n"]) for x in rows) == list(SIGMAS), "the two sigmas")
        for x in rows:
            peak, res = series_measures(os.path.join(tmp, x["folder"]))
            check(close(float(x["peak_tau"]), peak), f"peak tau at {x['sigma_n']} Pa from series.csv")
            check(close(float(x["residual_tau"]), res), f"residual tau at {x['sigma_n']} Pa")
            check(float(x["peak_tau"]) > 0 and 0 < float(x["peak_phi_macro"]) < 90,
                  "peak tau > 0 and phi_macro in (0, 90) deg")
            # one shared sample, re-confined: the servo held each sigma while
            # shearing (the measured sigma_v within 5 %)
            sm = float(x["sigma_measured"])
            check(abs(sm / float(x["sigma_n"]) - 1) < 0.05,
                  f"sigma_v held at {x['sigma_n']} Pa while shearing (measured {sm:.4g})")
        check(os.path.isfile(os.path.join(tmp, "runs", "s1-sample", "checkpoint-confined.dxc")),
              "one sample prepared, its confined checkpoint shared by both stresses")
        with open(os.path.join(tmp, "envelope-fit.csv"), newline="") as f:
            fits = {x["envelope"]: x for x in csv.DictReader(f)}
        (s1, a), (s2, b) = sorted((float(x["sigma_n"]), x) for x in rows)
        for name, key in (("peak", "peak_tau"), ("residual", "residual_tau")):
            t1, t2 = float(a[key]), float(b[key])
            tanphi = (t2 - t1) / (s2 - s1)      # the line through the two points
            c = t1 - s1 * tanphi                # Pa
            phi = math.degrees(math.atan(tanphi))
            f = fits[name]
            check(close(float(f["c"]), c, 1e-6, 1e-3), f"{name} c = {c:.6g} Pa (got {f['c']})")
            check(close(float(f["phi_deg"]), phi, 1e-6), f"{name} phi = {phi:.6g} deg (got {f['phi_deg']})")
            check(close(float(f["r2"]), 1.0, 1e-9), f"{name} R^2 = 1 through two points")
        md = open(os.path.join(tmp, "envelope.md")).read()
        check("Mohr–Coulomb" in md and "| peak |" in md, "envelope.md has the fit table")
        check(os.path.getsize(os.path.join(tmp, "envelope.png")) > 1000, "envelope.png drawn")
    print(f"{failures} failure(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
