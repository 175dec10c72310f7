#!/usr/bin/python3
"""Accuracy vs cost of the XFEM central-crack K_I (a/W = 1/4).

Reads the CSV of `dexfem bench fracture --accuracy-csv FILE` (columns
h_over_W, branch, q_radius, dofs, Kbar, err_pct, solve_s_med, sif_s_med,
total_s_med) and writes a PNG: left, K_I error vs wall time per solve for
the mesh series (q radius 2.5 h), tip-element vs radius-2h branch
enrichment; right, K_I error vs the q radius at h = W/41.

Usage: /usr/bin/python3 tools/plot/accuracy_cost.py FILE.csv OUT.png
(Debian's python3, which has matplotlib.)
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    with open(argv[1], newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.stderr.write(f"{argv[1]}: no rows\n")
        return 1
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4))
    hs = sorted({float(r["h_over_W"]) for r in rows})
    h_mid = min(hs, key=lambda h: abs(h - 1 / 41))
    for branch, mark in (("tip", "o-"), ("radius", "s-")):
        mesh = sorted((r for r in rows if r["branch"] == branch and float(r["q_radius"]) == 2.5),
                      key=lambda r: -float(r["h_over_W"]))
        t = [float(r["total_s_med"]) for r in mesh]
        e = [float(r["err_pct"]) for r in mesh]
        ax1.loglog(t, e, mark, label=f"{branch} enrichment")
        for r, ti, ei in zip(mesh, t, e):
            ax1.annotate(f"W/{round(1 / float(r['h_over_W']))}\n{r['dofs']} DOF", (ti, ei),
                         textcoords="offset points", xytext=(4, 4), fontsize=7)
        qs = sorted((r for r in rows if r["branch"] == branch and float(r["h_over_W"]) == h_mid),
                    key=lambda r: float(r["q_radius"]))
        ax2.plot([float(r["q_radius"]) for r in qs], [float(r["err_pct"]) for r in qs], mark,
                 label=f"{branch} enrichment")
    ax1.set_xlabel("wall time per solve + SIF (s)")
    ax1.set_ylabel("|K_I error| (%)")
    ax1.set_title("central crack a/W = 1/4: error vs cost (q = 2.5 h)")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend()
    ax2.set_xlabel("q radius / h")
    ax2.set_ylabel("|K_I error| (%)")
    ax2.set_title(f"q radius, h = W/{round(1 / h_mid)}")
    ax2.grid(True, alpha=0.3)
    ax2.legend()
    fig.tight_layout()
    fig.savefig(argv[2], dpi=120)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
