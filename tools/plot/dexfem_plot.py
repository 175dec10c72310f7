#!/usr/bin/python3
"""Draws the figures of the seed paper's section 5 from a dexfem results
folder (docs/output-format.md), or from several side by side (BD and BE, a
few seeds or stresses).

    dexfem_plot.py RESULTS_DIR [RESULTS_DIR ...] [--labels A B ...] [--out DIR]

PNGs go to the first RESULTS_DIR/figures unless --out is given.  The figures
against RLD (stress, void ratio, friction angles, anisotropy, participation,
displacement profiles) draw the runs with a shear box only; cracking.png the
breakable ones only (runinfo.py reads both from run.json); runs without a
shear box get time_series.png instead (kinetic energy, coordination and
contacts against time).  The snapshot figures draw every run.  A figure whose input
files are missing is skipped with a note on stderr; the exit status is 0
unless a figure failed for another reason (then 1, after drawing the rest).
Run with Debian's /usr/bin/python3 (matplotlib, numpy).  docs/analysis.md
lists every figure and the paper figure it reproduces.
"""
import argparse
import csv
import math
import os
import sys
import traceback

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vtp  # noqa: E402
from runinfo import labels_for, run_kind  # noqa: E402

SHEARING = 4                      # series.csv phase of the lateral displacement
WANTED = ("rld-0", "rld-4", "rld-18")
CLASS_COLOURS = {0: "tab:green", 1: "tab:blue", 2: "tab:red"}   # weak, medium, strong (Fig. 13)
CLASS_NAMES = {0: "weak", 1: "medium", 2: "strong"}
SAMPLE_STYLES = ("-", "--", ":", "-.")
DPI = 110


class Skip(Exception):
    """An input the figure needs is missing: skip it with a note."""


def note(msg):
    print(f"dexfem_plot: {msg}", file=sys.stderr)


# ---------------------------------------------------------------- inputs
def read_csv(path):
    """CSV with a header -> dict column -> numpy array (float where it
    parses, else str)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise Skip(f"{path} is empty")
    head, body = rows[0], [r for r in rows[1:] if r]
    cols = {}
    for k, name in enumerate(head):
        vals = [r[k] if k < len(r) else "" for r in body]
        try:
            cols[name] = np.array([float(v) if v != "" else np.nan for v in vals])
        except ValueError:
            cols[name] = np.array(vals)
    return cols


class Results:
    """One results folder: the series (shearing rows), snapshots, gradation."""

    def __init__(self, path, label):
        self.path, self.label = path, label
        self.series = self.index = self.gradation = None
        self._cache = {}
        self.shear, self.breakage = run_kind(path)
        sp = os.path.join(path, "series.csv")
        if os.path.isfile(sp):
            s = read_csv(sp)
            if "phase" in s and np.any(s["phase"] == SHEARING):
                keep = s["phase"] == SHEARING
                s = {k: v[keep] for k, v in s.items()}
            self.series = s
        else:
            note(f"{label}: no {sp}")
        ip = os.path.join(path, "snapshots", "index.csv")
        if os.path.isfile(ip):
            self.index = read_csv(ip)
        else:
            note(f"{label}: no {ip}")
        gp = os.path.join(path, "gradation.csv")
        if os.path.isfile(gp):
            self.gradation = read_csv(gp)

    def col(self, name):
        if self.series is None:
            raise Skip(f"{self.label}: no series.csv")
        if name not in self.series:
            raise Skip(f"{self.label}: series.csv has no column '{name}'")
        return self.series[name]

    def snapshots(self):
        """[(k, label, rld)] at rld-0, rld-4, rld-18; where a label is
        missing, the first / middle / last shearing snapshot instead."""
        if self.index is None or "k" not in self.index or len(self.index["k"]) == 0:
            return []
        ix = self.index
        labels = list(ix["label"]) if "label" in ix else [""] * len(ix["k"])
        rows = list(range(len(ix["k"])))
        shear = [r for r in rows if "phase" in ix and ix["phase"][r] == SHEARING] or rows
        fallback = [shear[0], shear[len(shear) // 2], shear[-1]]
        picks = []
        for want, fb in zip(WANTED, fallback):
            r = next((r for r in rows if labels[r] == want), fb)
            if r not in picks:
                picks.append(r)
        return [(int(ix["k"][r]), labels[r] or f"k={int(ix['k'][r])}",
                 float(ix["rld"][r]) if "rld" in ix else float("nan")) for r in picks]

    def vtp(self, kind, k):
        key = (kind, k)
        if key not in self._cache:
            p = vtp.snapshot_path(self.path, kind, k)
            if not os.path.isfile(p):
                raise Skip(f"{self.label}: no {p}")
            try:
                self._cache[key] = vtp.read(p)
            except vtp.VtpError as e:
                raise Skip(str(e)) from None
        return self._cache[key]


def rld_pct(res):
    return 100.0 * res.col("rld")


def field(pd, name, path_label):
    if name not in pd.cell_data:
        raise Skip(f"{path_label}: no CellData '{name}'")
    return pd.cell_data[name]


def polygons(pd):
    return [pd.points[c, :2] for c in pd.polys]


def centroid(poly):
    x, y = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cr = x * y1 - x1 * y
    a = 0.5 * cr.sum()
    if abs(a) < 1e-300:
        return poly.mean(axis=0)
    return np.array([((x + x1) * cr).sum() / (6 * a), ((y + y1) * cr).sum() / (6 * a)])


# ------------------------------------------------- anisotropy fits (DESIGN §6)
def fourier_fit(nx, ny, fn, ft):
    """Discrete closed forms of DESIGN §6, as engine/analysis/analysis.c: returns
    dict a, ta, an, tn, at, tt, f0 (directions in rad, [0, pi))."""
    r2 = nx * nx + ny * ny
    c, s = (nx * nx - ny * ny) / r2, 2 * nx * ny / r2
    A, B = 2 * c.mean(), 2 * s.mean()
    S0, Sc, Ss = fn.mean(), (fn * c).mean(), (fn * s).mean()
    Tc, Ts = (ft * c).mean(), (ft * s).mean()
    f0 = (S0 - A * Sc - B * Ss) / (1 - 0.5 * (A * A + B * B))
    An, Bn = 2 * Sc / f0 - A, 2 * Ss / f0 - B
    At, Bt = -2 * Ts / f0, 2 * Tc / f0
    half = lambda y, x: (0.5 * math.atan2(y, x)) % math.pi  # noqa: E731
    return dict(a=math.hypot(A, B), ta=half(B, A), an=math.hypot(An, Bn), tn=half(Bn, An),
                at=math.hypot(At, Bt), tt=half(Bt, At), f0=f0)


# ------------------------------------------------------------ figure helpers
def save(fig, out, name):
    path = os.path.join(out, name)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def series_figure(results, out, name, panels, title, figsize=None):
    """panels: list of (ylabel, [(column, legend, colour, scale)]) drawn for
    every sample, samples told apart by line style."""
    n = len(panels)
    fig, axes = plt.subplots(1, n, figsize=figsize or (5.2 * n, 4.0), squeeze=False)
    drawn = 0
    missing = []
    for ax, (ylabel, curves) in zip(axes[0], panels):
        for si, res in enumerate(results):
            for col, leg, colour, scale in curves:
                try:
                    x, y = rld_pct(res), res.col(col) * scale
                except Skip as e:
                    missing.append(str(e))
                    continue
                lab = f"{leg} ({res.label})" if len(results) > 1 and leg else (leg or res.label)
                ax.plot(x, y, SAMPLE_STYLES[si % 4], color=colour, label=lab, lw=1.6)
                drawn += 1
        ax.set_xlabel("relative lateral displacement RLD (%)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    if not drawn:
        plt.close(fig)
        raise Skip("; ".join(sorted(set(missing))) or "nothing to draw")
    for m in sorted(set(missing)):
        note(f"{name}: {m}")
    fig.suptitle(title)
    fig.tight_layout()
    return save(fig, out, name)


def sample_colours(results):
    if len(results) == 1:
        return [None]
    base = ["tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:pink",
            "tab:gray", "tab:olive", "tab:cyan"]
    return [base[k % len(base)] for k in range(len(results))]


# ------------------------------------------------------------ series figures
def rld_runs(results):
    """(run, its colour, its RLD in %) for each run with an RLD column."""
    cs = sample_colours(results)
    for si, res in enumerate(results):
        try:
            yield res, cs[si] or "tab:blue", rld_pct(res)
        except Skip:
            continue


def fig_stress(results, out):
    ylabels = ("shear stress in the shear direction (MPa)", "horizontal stress σ11 (MPa)")
    fig, axes = plt.subplots(1, 2, figsize=(10.4, 4.0))
    drawn = 0
    for res, c, x in rld_runs(results):
        # series.csv is compression-positive, so shearing the upper half
        # towards +x gives a negative sigma12; the paper plots the shear
        # stress in the shear direction, i.e. -sigma12 here
        for ax, col, sign, lab in ((axes[0], "s12", -1.0, "−σ12 from contacts"),
                                   (axes[1], "s11", 1.0, "σ11 from contacts")):
            if res.series is not None and col in res.series:
                ax.plot(x, sign * res.series[col] / 1e6, "-", color=c, label=f"{lab} ({res.label})", lw=1.6)
                drawn += 1
        if res.series is not None and "sb_shear" in res.series:
            axes[0].plot(x, res.series["sb_shear"] / 1e6, ":", color=c, label=f"boundary shear ({res.label})", lw=1.2)
    if not drawn:
        plt.close(fig)
        raise Skip("no s11/s12 columns")
    for ax, yl in zip(axes, ylabels):
        ax.set_xlabel("relative lateral displacement RLD (%)")
        ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Stresses vs RLD (seed Fig. 7c, d)")
    fig.tight_layout()
    return save(fig, out, "stress.png")


def fig_stress_ratio(results, out):
    """τ/σn against RLD: the boundary ratio sb_shear / sb_vertical (what a
    direct-shear study reports, docs/output-format.md) and the contact one
    −σ12/σ22; beside it the top wall's vertical displacement (dilation +)."""
    fig, axes = plt.subplots(1, 2, figsize=(10.4, 4.0))
    drawn = 0
    for res, c, x in rld_runs(results):
        s = res.series
        if s is None:
            continue
        if "sb_shear" in s and "sb_vertical" in s:
            axes[0].plot(x, s["sb_shear"] / s["sb_vertical"], "-", color=c, lw=1.6,
                         label=f"boundary τ/σn ({res.label})")
            drawn += 1
        if "s12" in s and "s22" in s:
            axes[0].plot(x, -s["s12"] / s["s22"], ":", color=c, lw=1.2,
                         label=f"contacts −σ12/σ22 ({res.label})")
        if "top_wall_dy" in s:
            axes[1].plot(x, 1e3 * (s["top_wall_dy"] - s["top_wall_dy"][0]), "-", color=c, lw=1.6,
                         label=res.label)
    if not drawn:
        plt.close(fig)
        raise Skip("no sb_shear/sb_vertical columns")
    axes[0].set_ylabel("stress ratio τ/σn (-)")
    axes[1].set_ylabel("top wall Δy since shearing began (mm)")
    for ax in axes:
        ax.set_xlabel("relative lateral displacement RLD (%)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle("Stress ratio and dilation vs RLD")
    fig.tight_layout()
    return save(fig, out, "stress_ratio.png")


def _per_sample_colour(results, out, name, col, ylabel, scale, title):
    fig, ax = plt.subplots(figsize=(6, 4.2))
    drawn = 0
    for si, res in enumerate(results):
        try:
            ax.plot(rld_pct(res), res.col(col) * scale, SAMPLE_STYLES[si % 4],
                    color=sample_colours(results)[si], label=res.label, lw=1.6)
            drawn += 1
        except Skip as e:
            note(f"{name}: {e}")
    if not drawn:
        plt.close(fig)
        raise Skip(f"no '{col}' column")
    ax.set_xlabel("relative lateral displacement RLD (%)")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    fig.tight_layout()
    return save(fig, out, name)


def fig_friction(results, out):
    curves = [("phi_macro", "macro, eq. 28", "black", 1.0),
              ("phi_micro_wang", "micro, eq. 26 (Wang)", "tab:blue", 1.0),
              ("phi_micro_rb", "micro, eq. 27 (R&B)", "tab:orange", 1.0),
              ("phi_micro_rb_simple", "micro, eq. 27 simplified", "tab:green", 1.0)]
    fig, axes = plt.subplots(1, len(results), figsize=(5.6 * len(results), 4.2), squeeze=False)
    drawn = 0
    for ax, res in zip(axes[0], results):
        for col, lab, c, _ in curves:
            try:
                ax.plot(rld_pct(res), res.col(col), "-", color=c, label=lab, lw=1.5)
                drawn += 1
            except Skip as e:
                note(f"friction_angles.png: {e}")
        ax.set_title(res.label)
        ax.set_xlabel("relative lateral displacement RLD (%)")
        ax.set_ylabel("mobilised friction angle φ (°)")
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    if not drawn:
        plt.close(fig)
        raise Skip("no friction angle columns")
    ymax = max(ax.get_ylim()[1] for ax in axes[0])
    for ax in axes[0]:
        ax.set_ylim(0, ymax)
    fig.suptitle("Macro and micro friction angles (seed Fig. 18)")
    fig.tight_layout()
    return save(fig, out, "friction_angles.png")


def fig_cracking(results, out):
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    drawn = 0
    for si, res in enumerate(results):
        for col, lab, c in (("cracked_pct", "cracked Cr%", "tab:orange"), ("broken_pct", "broken Br%", "tab:red")):
            try:
                ax.plot(rld_pct(res), res.col(col), SAMPLE_STYLES[si % 4], color=c,
                        label=f"{lab} ({res.label})" if len(results) > 1 else lab, lw=1.6)
                drawn += 1
            except Skip as e:
                note(f"cracking.png: {e}")
    if not drawn:
        plt.close(fig)
        raise Skip("no cracked_pct/broken_pct columns")
    ax.set_xlabel("relative lateral displacement RLD (%)")
    ax.set_ylabel("particles (% of the original ones)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Cracked and broken particles (seed Fig. 8)")
    fig.tight_layout()
    return save(fig, out, "cracking.png")


def fig_anisotropy(results, out):
    return series_figure(results, out, "anisotropy.png", [
        ("anisotropy (-)", [("a", "a (contact orientation)", "tab:blue", 1.0),
                            ("an", "aₙ (normal force)", "tab:orange", 1.0),
                            ("at", "aₜ (tangential force)", "tab:green", 1.0)]),
        ("principal direction (°)", [("theta_a", "θa", "tab:blue", 1.0),
                                     ("theta_n", "θn", "tab:orange", 1.0),
                                     ("theta_t", "θt", "tab:green", 1.0)]),
    ], "Anisotropies and their principal directions (seed Fig. 17)", figsize=(11, 4.3))


def fig_participation(results, out):
    fig, axes = plt.subplots(1, 2, figsize=(10.4, 4.0))
    cs = sample_colours(results)
    drawn = 0
    for si, res in enumerate(results):
        c = cs[si] or "tab:blue"
        for ax, col in ((axes[0], "gamma"), (axes[1], "n_strong")):
            try:
                x, y = rld_pct(res), res.col(col)
            except Skip as e:
                note(f"participation.png: {e}")
                continue
            ax.plot(x, y, SAMPLE_STYLES[si % 4], color=c, label=res.label, lw=1.6)
            drawn += 1
            # the values of Table 4 at RLD 0, 4, 18 %
            for r in (0.0, 4.0, 18.0):
                if len(x) and np.nanmin(np.abs(x - r)) < 0.25 and np.isfinite(y[int(np.nanargmin(np.abs(x - r)))]):
                    j = int(np.nanargmin(np.abs(x - r)))
                    ax.plot(x[j], y[j], "o", color=c)
                    ax.annotate(f"{y[j]:.2f}" if col == "gamma" else f"{int(y[j])}", (x[j], y[j]),
                                textcoords="offset points", xytext=(4, 6 - 14 * si), fontsize=8, color=c)
    if not drawn:
        plt.close(fig)
        raise Skip("no gamma / n_strong columns")
    axes[0].set_ylabel("participation number Γ (-), eq. 18")
    axes[1].set_ylabel("number of strong contacts (fn > 2⟨fn⟩)")
    for ax in axes:
        ax.set_xlabel("relative lateral displacement RLD (%)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Participation number and strong contacts (seed Table 4)")
    fig.tight_layout()
    return save(fig, out, "participation.png")


def fig_gradation(results, out):
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    drawn = 0
    for si, res in enumerate(results):
        g = res.gradation
        if g is None or "size" not in g or "passing" not in g:
            note(f"gradation.png: {res.label}: no gradation.csv")
            continue
        ax.semilogx(g["size"], g["passing"], SAMPLE_STYLES[si % 4], marker=".",
                    color=sample_colours(results)[si], label=res.label, lw=1.6)
        drawn += 1
    if not drawn:
        plt.close(fig)
        raise Skip("no gradation.csv")
    ax.set_xlabel("particle size, equal-area diameter (m)")
    ax.set_ylabel("passing by mass (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title("Gradation at the end of the test (seed Fig. 7a)")
    fig.tight_layout()
    return save(fig, out, "gradation.png")


def fig_time(results, out):
    """Runs without a shear box: kinetic energy, coordination and contacts
    against time, one line per run."""
    panels = (("kinetic_energy", "kinetic energy (J per m of thickness)", True),
              ("coordination", "coordination number (-)", False),
              ("n_contacts", "contacts", False))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.0))
    cs = sample_colours(results)
    drawn = 0
    for si, res in enumerate(results):
        for ax, (col, ylabel, log) in zip(axes, panels):
            try:
                t, y = res.col("time"), res.col(col)
            except Skip as e:
                note(f"time_series.png: {e}")
                continue
            if log:
                y = np.where(y > 0, y, np.nan)
            ax.plot(t, y, SAMPLE_STYLES[si % 4], color=cs[si] or "tab:blue", label=res.label, lw=1.5)
            ax.set_yscale("log" if log else "linear")
            drawn += 1
    if not drawn:
        plt.close(fig)
        raise Skip("no time / kinetic_energy / coordination / n_contacts columns")
    for ax, (_, ylabel, _) in zip(axes, panels):
        ax.set_xlabel("time (s)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    fig.suptitle("Runs without a shear box: energy and contacts over time")
    fig.tight_layout()
    return save(fig, out, "time_series.png")


# ---------------------------------------------------------- snapshot figures
def snapshot_grid(results, polar=False, width=5.0, height=3.0, layout=None):
    """Figure with one row per sample and one column per snapshot."""
    picks = [res.snapshots() for res in results]
    ncol = max((len(p) for p in picks), default=0)
    if ncol == 0:
        raise Skip("no snapshots/index.csv (or it is empty)")
    kw = dict(subplot_kw=dict(projection="polar")) if polar else {}
    fig, axes = plt.subplots(len(results), ncol, figsize=(width * ncol, height * len(results) + 0.8),
                             squeeze=False, layout=layout, **kw)
    return fig, axes, picks


def draw_walls(ax, pd, wall):
    polys = [p for p, w in zip(polygons(pd), wall) if w]
    if polys:
        ax.add_collection(PolyCollection(polys, facecolor="0.55", edgecolor="0.35", lw=0.4))


def frame(ax, pd, title):
    pts = pd.points[:, :2]
    ax.set_xlim(pts[:, 0].min(), pts[:, 0].max())
    ax.set_ylim(pts[:, 1].min(), pts[:, 1].max())
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)


def each_snapshot(results, axes, picks, name, draw):
    """Calls draw(ax, res, k, label, rld) for every cell; notes and blanks
    the cells whose files are missing.  Returns the number drawn."""
    drawn = 0
    for row, (res, pk) in enumerate(zip(results, picks)):
        for col in range(axes.shape[1]):
            ax = axes[row, col]
            if col >= len(pk):
                ax.set_axis_off()
                continue
            k, label, rld = pk[col]
            try:
                draw(ax, res, k, label, rld)
                drawn += 1
            except Skip as e:
                note(f"{name}: {e}")
                ax.set_axis_off()
                ax.set_title(f"{res.label} {label}: missing", fontsize=9)
    return drawn


def snap_title(res, label, rld):
    return f"{res.label}, {label} (RLD {100 * rld:.1f} %)"


def fig_assembly(results, out):
    fig, axes, picks = snapshot_grid(results)

    def draw(ax, res, k, label, rld):
        pd = res.vtp("particles", k)
        path = f"{res.label} particles_{k}"
        wall = field(pd, "wall", path)
        broken = pd.cell_data.get("broken", np.zeros(len(wall)))
        cracked = pd.cell_data.get("cracked", np.zeros(len(wall)))
        polys = polygons(pd)
        colours = ["0.55" if w else "tab:red" if b else "tab:orange" if c else "wheat"
                   for w, b, c in zip(wall, broken, cracked)]
        ax.add_collection(PolyCollection(polys, facecolors=colours, edgecolor="0.25", lw=0.3))
        try:
            cr = res.vtp("cracks", k)
            ax.add_collection(LineCollection([cr.points[c, :2] for c in cr.lines], colors="black", lw=0.8))
        except Skip:
            pass
        frame(ax, pd, snap_title(res, label, rld) +
              f"\n{int(np.sum(broken[wall == 0]))} fragments alive, {int(np.sum(cracked[wall == 0]))} cracked")

    if not each_snapshot(results, axes, picks, "assembly.png", draw):
        plt.close(fig)
        raise Skip("no particles_<k>.vtp")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for c in ("wheat", "tab:orange", "tab:red", "0.55")]
    fig.legend(handles, ["intact", "cracked", "broken (fragment)", "wall"], loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("Assembly in the shear box (seed Figs. 5, 6); black lines: cracks")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return save(fig, out, "assembly.png")


def fig_field_map(results, out, name, getter, cbar_label, title, cmap):
    fig, axes, picks = snapshot_grid(results, height=3.4, layout="constrained")
    mappables = {}

    def draw(ax, res, k, label, rld):
        pd = res.vtp("particles", k)
        path = f"{res.label} particles_{k}"
        wall = field(pd, "wall", path)
        vals = getter(pd, path)
        polys = polygons(pd)
        keep = wall == 0
        pc = PolyCollection([p for p, w in zip(polys, keep) if w], cmap=cmap, edgecolor="0.3", lw=0.2)
        pc.set_array(vals[keep])
        ax.add_collection(pc)
        draw_walls(ax, pd, wall)
        mappables.setdefault(list(picks[results.index(res)]).index((k, label, rld)), []).append(pc)
        frame(ax, pd, snap_title(res, label, rld))

    if not each_snapshot(results, axes, picks, name, draw):
        plt.close(fig)
        raise Skip("no particles_<k>.vtp")
    # one colour scale per column (snapshot stage), shared by the samples so
    # that BD and BE compare; stages differ by orders of magnitude
    for col, ms in sorted(mappables.items()):
        lo = min(np.nanmin(m.get_array()) for m in ms)
        hi = max(np.nanmax(m.get_array()) for m in ms)
        if cmap == "coolwarm":
            hi = max(abs(lo), abs(hi), 1e-12)
            lo = -hi
        elif hi <= lo:
            hi = lo + 1e-12
        for m in ms:
            m.set_clim(lo, hi)
        fig.colorbar(ms[0], ax=list(axes[:, col]), location="bottom", shrink=0.8, aspect=40, label=cbar_label)
    fig.suptitle(title)
    return save(fig, out, name)


def disp_component(c):
    def get(pd, path):
        d = field(pd, "displacement", path)
        return d[:, c] if d.ndim == 2 else d
    return get


def get_rotation(pd, path):
    return np.degrees(field(pd, "rotation", path))


def particle_centroids(pd, keep):
    return np.array([centroid(p) for p, w in zip(polygons(pd), keep) if w])


def fig_profile(results, out, comp):
    """Fig. 10 (comp 0): horizontal displacement vs height with the best fit
    line; Fig. 11 (comp 1): vertical displacement vs height with its SD."""
    name = "profile_x.png" if comp == 0 else "profile_y.png"
    fig, axes = plt.subplots(1, len(results), figsize=(5.4 * len(results), 4.6), squeeze=False)
    drawn = 0
    colours = ["tab:blue", "tab:orange", "tab:red", "tab:green"]
    for ax, res in zip(axes[0], results):
        for si, (k, label, rld) in enumerate(res.snapshots()):
            try:
                pd = res.vtp("particles", k)
                path = f"{res.label} particles_{k}"
                keep = field(pd, "wall", path) == 0
                d = field(pd, "displacement", path)[keep][:, comp]
            except Skip as e:
                note(f"{name}: {e}")
                continue
            h = particle_centroids(pd, keep)[:, 1]
            c = colours[si % 4]
            if comp == 0:
                # d = slope h + b: slope is the displacement gradient (m/m)
                A = np.column_stack([h, np.ones_like(h)])
                (slope, b), *_ = np.linalg.lstsq(A, d, rcond=None)
                hh = np.linspace(h.min(), h.max(), 2)
                ax.plot(d, h, ".", color=c, ms=3, alpha=0.6)
                ax.plot(slope * hh + b, hh, "-", color=c, lw=1.5,
                        label=f"{label}: fit slope du/dh = {slope:.3g}")
            else:
                ax.plot(d, h, ".", color=c, ms=3, alpha=0.6, label=f"{label}: SD = {np.std(d) * 1e3:.3g} mm")
            drawn += 1
        ax.set_xlabel("horizontal displacement Δ11 (m)" if comp == 0 else "vertical displacement Δ22 (m)")
        ax.set_ylabel("height in the box (m)")
        ax.set_title(res.label)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
    if not drawn:
        plt.close(fig)
        raise Skip("no particles_<k>.vtp")
    fig.suptitle("Horizontal displacement along the height, best-fit lines (seed Fig. 10)" if comp == 0 else
                 "Vertical displacement along the height (seed Fig. 11)")
    fig.tight_layout()
    return save(fig, out, name)


def fig_force_chains(results, out):
    fig, axes, picks = snapshot_grid(results)

    def draw(ax, res, k, label, rld):
        cd = res.vtp("contacts", k)
        path = f"{res.label} contacts_{k}"
        fn = field(cd, "fn", path)
        cls = field(cd, "class", path).astype(int)
        try:
            pd = res.vtp("particles", k)
            wall = pd.cell_data.get("wall", np.zeros(len(pd.polys)))
            ax.add_collection(PolyCollection(polygons(pd), facecolors=["0.55" if w else "0.94" for w in wall],
                                             edgecolor="0.8", lw=0.2))
        except Skip:
            pd = cd
        segs = [cd.points[c, :2] for c in cd.lines]
        fmax = max(np.max(fn), 1e-300) if len(fn) else 1.0  # a snapshot may have no contact
        # thickness proportional to fn; weak ones drawn first, strong on top
        order = np.argsort(fn)
        lc = LineCollection([segs[i] for i in order], colors=[CLASS_COLOURS.get(cls[i], "k") for i in order],
                            linewidths=0.2 + 3.0 * fn[order] / fmax)
        ax.add_collection(lc)
        counts = {c: int(np.sum(cls == c)) for c in (0, 1, 2)}
        frame(ax, pd, snap_title(res, label, rld) + f"\nstrong {counts[2]}, medium {counts[1]}, weak {counts[0]}")

    if not each_snapshot(results, axes, picks, "force_chains.png", draw):
        plt.close(fig)
        raise Skip("no contacts_<k>.vtp")
    handles = [plt.Line2D([], [], color=CLASS_COLOURS[c], lw=2) for c in (2, 1, 0)]
    fig.legend(handles, ["strong fn > 2⟨fn⟩", "medium", "weak fn < ⟨fn⟩"], loc="lower center", ncol=3, fontsize=8)
    fig.suptitle("Normal contact force chains, line width ∝ fn (seed Fig. 13)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return save(fig, out, "force_chains.png")


def contact_angles(cd, path):
    """Particle-particle contacts: θ in [0, 2π) doubled (θ and θ + π), with
    fn and ft repeated, and the fit on the undoubled set."""
    n = field(cd, "normal", path)
    fn, ft = field(cd, "fn", path), field(cd, "ft", path)
    wall = cd.cell_data.get("wall", np.zeros(len(fn)))
    keep = wall == 0
    nx, ny, fn, ft = n[keep, 0], n[keep, 1], fn[keep], ft[keep]
    if len(fn) < 3:
        raise Skip(f"{path}: fewer than 3 particle-particle contacts")
    th = np.arctan2(ny, nx) % (2 * np.pi)
    th2 = np.concatenate([th, (th + np.pi) % (2 * np.pi)])
    return th2, np.tile(fn, 2), np.tile(ft, 2), fourier_fit(nx, ny, fn, ft)


NBINS = 36


def fig_polar(results, out, which):
    name = {"orientation": "polar_orientation.png", "normal": "polar_normal.png",
            "tangential": "polar_tangential.png"}[which]
    fig, axes, picks = snapshot_grid(results, polar=True, width=3.6, height=3.8)
    edges = np.linspace(0, 2 * np.pi, NBINS + 1)
    mids = 0.5 * (edges[1:] + edges[:-1])
    width = edges[1] - edges[0]
    tt = np.linspace(0, 2 * np.pi, 361)

    def draw(ax, res, k, label, rld):
        cd = res.vtp("contacts", k)
        th, fn, ft, f = contact_angles(cd, f"{res.label} contacts_{k}")
        b = np.clip((th / width).astype(int), 0, NBINS - 1)
        count = np.bincount(b, minlength=NBINS).astype(float)
        if which == "orientation":
            val = count / (len(th) * width)            # density per rad, integrates to 1 over 2π
            fit = (1 + f["a"] * np.cos(2 * (tt - f["ta"]))) / (2 * np.pi)
            ax.bar(mids, val, width=width, color="tab:blue", alpha=0.55, edgecolor="tab:blue", lw=0.4)
            ax.plot(tt, fit, "k-", lw=1.4)
            txt = f"a = {f['a']:.3f}, θa = {math.degrees(f['ta']):.1f}°"
        elif which == "normal":
            s = np.bincount(b, weights=fn, minlength=NBINS)
            val = np.where(count > 0, s / np.maximum(count, 1), 0) / 1e3
            fit = f["f0"] * (1 + f["an"] * np.cos(2 * (tt - f["tn"]))) / 1e3
            ax.bar(mids, val, width=width, color="tab:orange", alpha=0.55, edgecolor="tab:orange", lw=0.4)
            ax.plot(tt, fit, "k-", lw=1.4)
            txt = f"aₙ = {f['an']:.3f}, θn = {math.degrees(f['tn']):.1f}°, f0 = {f['f0'] / 1e3:.3g} kN"
        else:
            s = np.bincount(b, weights=ft, minlength=NBINS)
            mean = np.where(count > 0, s / np.maximum(count, 1), 0) / 1e3
            # polar radius is |mean ft|; colour tells the sign (along t on j)
            ax.bar(mids, np.abs(mean), width=width, color=np.where(mean >= 0, "tab:green", "tab:purple"),
                   alpha=0.55, lw=0.4)
            ax.plot(tt, np.abs(-f["f0"] * f["at"] * np.sin(2 * (tt - f["tt"]))) / 1e3, "k-", lw=1.4)
            txt = f"aₜ = {f['at']:.3f}, θt = {math.degrees(f['tt']):.1f}°"
        ax.set_title(snap_title(res, label, rld) + "\n" + txt, fontsize=8)
        ax.tick_params(labelsize=7)

    if not each_snapshot(results, axes, picks, name, draw):
        plt.close(fig)
        raise Skip("no contacts_<k>.vtp")
    what = {"orientation": ("Contact orientation E(θ) (1/rad), fit eq. 19 (seed Fig. 14)"),
            "normal": ("Mean normal contact force f̄n(θ) (kN), fit eq. 20 (seed Fig. 15)"),
            "tangential": ("|mean tangential force f̄t(θ)| (kN), green ft > 0, purple ft < 0; "
                           "fit |eq. 21| (seed Fig. 16)")}[which]
    fig.suptitle(what, fontsize=10)
    fig.tight_layout()
    return save(fig, out, name)


# ------------------------------------------------------------------ driver
# The figures against RLD: only the runs with a shear box.
SHEAR_FIGURES = {"stress.png", "stress_ratio.png", "void_ratio.png", "friction_angles.png", "cracking.png",
                 "anisotropy.png", "participation.png", "profile_x.png", "profile_y.png"}
BREAKAGE_FIGURES = {"cracking.png"}     # and of those, the breakable runs only
TIME_FIGURES = {"time_series.png"}      # the runs without a shear box

FIGURES = [
    ("stress.png", fig_stress),
    ("stress_ratio.png", fig_stress_ratio),
    ("void_ratio.png", lambda r, o: _per_sample_colour(r, o, "void_ratio.png", "void_ratio", "void ratio e (-)",
                                                       1.0, "Void ratio vs RLD (seed Fig. 7b)")),
    ("friction_angles.png", fig_friction),
    ("cracking.png", fig_cracking),
    ("anisotropy.png", fig_anisotropy),
    ("participation.png", fig_participation),
    ("gradation.png", fig_gradation),
    ("assembly.png", fig_assembly),
    ("displacement_x.png", lambda r, o: fig_field_map(r, o, "displacement_x.png", disp_component(0),
                                                      "horizontal displacement Δ11 (m)",
                                                      "Horizontal particle displacement (seed Fig. 9)", "viridis")),
    ("displacement_y.png", lambda r, o: fig_field_map(r, o, "displacement_y.png", disp_component(1),
                                                      "vertical displacement Δ22 (m)",
                                                      "Vertical particle displacement", "coolwarm")),
    ("rotation.png", lambda r, o: fig_field_map(r, o, "rotation.png", get_rotation,
                                                "rotation since the start of shearing Δθ (°)",
                                                "Particle rotation (seed Fig. 12)", "coolwarm")),
    ("profile_x.png", lambda r, o: fig_profile(r, o, 0)),
    ("profile_y.png", lambda r, o: fig_profile(r, o, 1)),
    ("force_chains.png", fig_force_chains),
    ("polar_orientation.png", lambda r, o: fig_polar(r, o, "orientation")),
    ("polar_normal.png", lambda r, o: fig_polar(r, o, "normal")),
    ("polar_tangential.png", lambda r, o: fig_polar(r, o, "tangential")),
    ("time_series.png", fig_time),
]


def runs_for(name, results):
    """The runs figure name draws, and why none when it draws none."""
    if name in TIME_FIGURES:
        return [r for r in results if not r.shear], "every run has a shear box"
    if name in SHEAR_FIGURES:
        rs = [r for r in results if r.shear]
        if name in BREAKAGE_FIGURES:
            return [r for r in rs if r.breakage], "no shear run with breakage"
        return rs, "no run with a shear box"
    return results, "no runs"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", nargs="+", metavar="RESULTS_DIR", help="results folders")
    ap.add_argument("--labels", nargs="+", help="sample labels, e.g. BD BE (default: folder names)")
    ap.add_argument("--out", help="folder for the PNGs (default RESULTS_DIR/figures)")
    ap.add_argument("--only", nargs="+", help="draw only these figures (file names)")
    args = ap.parse_args(argv)
    labels = labels_for(ap, args.results, args.labels)
    for p in args.results:
        if not os.path.isdir(p):
            ap.error(f"{p} is not a folder")
    results = [Results(p, lab) for p, lab in zip(args.results, labels)]
    out = args.out or os.path.join(args.results[0], "figures")
    os.makedirs(out, exist_ok=True)
    failed = 0
    for name, fn in FIGURES:
        if args.only and name not in args.only:
            continue
        rs, why = runs_for(name, results)
        if not rs:
            note(f"skipped {name}: {why}")
            continue
        try:
            path = fn(rs, out)
            note(f"wrote {path}")
        except Skip as e:
            note(f"skipped {name}: {e}")
        except Exception:  # a bug: report it, draw the other figures, fail at the end
            failed += 1
            note(f"FAILED {name}:\n{traceback.format_exc()}")
        finally:
            plt.close("all")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
