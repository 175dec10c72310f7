#!/usr/bin/python3
"""Writes a small synthetic results folder in the format of
docs/output-format.md, for testing the figure command without a simulation.

    make_synthetic.py OUTDIR [--variant be|bd|free] [--seed N] [--rld-end R]

--rld-end cuts the shear test short (default 0.18: the paper's 18 %): the
series and the snapshots stop there (an "end" snapshot at R instead of
rld-18).  --variant free is a run without a shear box: rows over time
(phase 5, RLD 0) with the kinetic energy decaying and the contacts building
up, and snapshots labelled start, interval, end.  run.json carries the
resolved scene's shear_box.enabled and breakage.enabled, and a "breakage"
object only for the breakable variant (be), as the engine writes it.

The numbers are made up but shaped like the paper's direct shear test
(18 m x 9 m box, peak at RLD 4 %, anisotropies rotating from 90 deg to about
40 deg): a shear band in the middle, fragments along a diagonal (variant be),
contact normals and forces drawn from eqs. 19-21 so that the polar plots and
their Fourier fits have something to show.
"""
import argparse
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import vtp  # noqa: E402

L, H = 18.0, 9.0          # box length and height (m), seed paper section 4
NX, NY = 24, 12           # particle grid
CELL = L / NX
RHO = 2500.0              # kg/m^3 (Table 3)
SIGMA_V = 2.0e6           # vertical stress (Pa)

SERIES_COLUMNS = [
    "step", "time", "phase", "rld", "s11", "s22", "s12", "sb_shear", "sb_vertical",
    "void_ratio", "phi_macro", "n_particles", "n_contacts", "coordination",
    "kinetic_energy", "servo_error", "inertial_number", "a", "theta_a", "an", "theta_n",
    "at", "theta_t", "f0", "phi_micro_wang", "phi_micro_rb", "phi_micro_rb_simple",
    "gamma", "n_strong", "n_medium", "n_weak", "cracked_pct", "broken_pct", "n_fragments",
    "s11_fabric", "s22_fabric", "s12_fabric", "dx_height_slope", "dy_std", "rotation_mean_abs",
    "rotation_relative_mean", "overlap_mean", "overlap_max",
    "an_eq25", "theta_n_eq25", "at_eq25", "fn_mean0", "n_strong0", "n_medium0", "n_weak0",
    "fn_share_strong0", "fn_share_medium0", "fn_share_weak0",
]


def eq25(m):
    """an, θn (deg) and at with f0 = <fn>: under eqs. 19-20 <fn> = f0 (1 + c),
    c = a an cos 2(θa - θn) / 2, so An' = (A + An)/(1 + c) - A and at' = at/(1 + c)
    (docs/analysis.md)."""
    c = 0.5 * m["a"] * m["an"] * math.cos(2 * (m["ta"] - m["tn"]))
    A, B = m["a"] * math.cos(2 * m["ta"]), m["a"] * math.sin(2 * m["ta"])
    An, Bn = m["an"] * math.cos(2 * m["tn"]), m["an"] * math.sin(2 * m["tn"])
    An2, Bn2 = (A + An) / (1 + c) - A, (B + Bn) / (1 + c) - B
    return math.hypot(An2, Bn2), math.degrees(0.5 * math.atan2(Bn2, An2)) % 180, m["at"] / (1 + c)


def peak(r):
    """0 at r = 0, 1 at the 4 % peak, about 0.6 at 18 %."""
    x = r / 0.04
    return x * math.exp(1 - x) * 0.75 + 0.25 * (1 - math.exp(-3 * x))


def model(r, be):
    """Anisotropy parameters (eqs. 19-21) at RLD r; directions in rad."""
    g = peak(r)
    k = 0.85 if be else 1.0
    return dict(
        a=k * (0.08 + 0.22 * g), ta=math.radians(90 - 50 * min(1.0, r / 0.04) + (8 if r > 0.04 else 0) * (r - 0.04) / 0.14),
        an=k * (0.15 + 0.35 * g), tn=math.radians(90 - 52 * min(1.0, r / 0.04)),
        at=k * (0.03 + 0.17 * g), tt=math.radians(90 - 45 * min(1.0, r / 0.04)),
    )


def micro_phi(m):
    """eq. 26 with 22-24 (P = 1), eq. 27, eq. 27 simplified; degrees."""
    c = m["a"] * math.cos(2 * m["ta"]) + m["an"] * math.cos(2 * m["tn"]) + m["at"] * math.cos(2 * m["tt"])
    s = m["a"] * math.sin(2 * m["ta"]) + m["an"] * math.sin(2 * m["tn"]) + m["at"] * math.sin(2 * m["tt"])
    coup = 0.5 * m["a"] * m["an"] * math.cos(2 * (m["ta"] - m["tn"]))
    wang = math.degrees(math.asin(math.hypot(0.5 * c, 0.5 * s) / (1 + coup)))
    tot = 0.5 * (m["a"] + m["an"] + m["at"])
    rb = math.degrees(math.asin(min(1.0, tot / (1 + 0.5 * m["a"] * m["an"]))))
    rbs = math.degrees(math.asin(min(1.0, tot)))
    return wang, rb, rbs


def convex_polygon(rng, cx, cy, radius):
    """Vertices on an ellipse, counter-clockwise: always convex."""
    n = int(rng.integers(5, 9))
    # jittered even spacing keeps every gap below pi (the centre is inside)
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False) + rng.uniform(-0.25, 0.25, n)
    ax, ay, rot = radius, radius * rng.uniform(0.65, 1.0), rng.uniform(0, np.pi)
    ex, ey = ax * np.cos(ang), ay * np.sin(ang)
    c, s = math.cos(rot), math.sin(rot)
    return np.column_stack([cx + c * ex - s * ey, cy + s * ex + c * ey])


def polygon_area_centroid(p):
    x, y = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cr = x * y1 - x1 * y
    a = 0.5 * cr.sum()
    return a, np.array([((x + x1) * cr).sum() / (6 * a), ((y + y1) * cr).sum() / (6 * a)])


def walls(shift):
    """Wall rectangles: bottom, lower left/right, upper left/right, top."""
    t = 0.3
    h2 = H / 2

    def rect(x0, y0, x1, y1):
        return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])
    return [rect(-t, -t, L + t, 0), rect(-t, 0, 0, h2), rect(L, 0, L + t, h2),
            rect(-t + shift, h2, shift, H), rect(L + shift, h2, L + t + shift, H),
            rect(-t + shift, H, L + t + shift, H + t)]


def snapshot(rng, base, r, be, outdir, k):
    """Writes particles_k, contacts_k, cracks_k for RLD r; returns the
    per-particle sizes and masses (for the gradation curve) and stats."""
    U = r * L
    shear_profile = lambda y: 1 / (1 + np.exp(-(y - H / 2) / (0.12 * H)))  # noqa: E731
    polys, ids, parents, cracked, broken, disp, rot = [], [], [], [], [], [], []
    cracks = []
    next_id = len(base)
    for pid, (poly, c) in enumerate(base):
        dx = U * shear_profile(c[1]) + rng.normal(0, 0.02 * U + 1e-4)
        dy = 0.03 * U * math.exp(-((c[1] - H / 2) / (0.2 * H)) ** 2) + rng.normal(0, 0.005 * U + 1e-5)
        th = rng.normal(0, 0.02 + 1.5 * r * math.exp(-((c[1] - H / 2) / (0.15 * H)) ** 2))
        cs, sn = math.cos(th), math.sin(th)
        q = (poly - c) @ np.array([[cs, sn], [-sn, cs]]) + c + [dx, dy]
        # diagonal band of breakage, growing with RLD (variant be)
        diag = abs((c[1] - H / 2) - 0.5 * (c[0] - L / 2) * (H / L) * -1.0)
        p_break = (3.0 * r) * math.exp(-(diag / 1.2) ** 2) if be else 0.0
        p_crack = (4.0 * r) * math.exp(-(diag / 2.0) ** 2) if be else 0.0
        u = rng.uniform()
        if u < p_break and len(q) >= 5:
            m = len(q) // 2
            for part in (q[: m + 1], np.vstack([q[m:], q[:1]])):
                polys.append(part); ids.append(next_id); parents.append(pid)
                cracked.append(0); broken.append(1); disp.append((dx, dy)); rot.append(th)
                next_id += 1
        else:
            polys.append(q); ids.append(pid); parents.append(-1)
            is_cr = u < p_break + p_crack
            cracked.append(1 if is_cr else 0); broken.append(0); disp.append((dx, dy)); rot.append(th)
            if is_cr:
                _, cc = polygon_area_centroid(q)
                cracks.append([cc - [0.15, 0.1], cc, cc + [0.2, 0.05]])
    n_part = len(polys)
    wl = walls(U)
    areas, cents = [], []
    for p in polys:
        a, c = polygon_area_centroid(p)
        areas.append(a); cents.append(c)
    areas, cents = np.array(areas), np.array(cents)
    all_polys = polys + wl
    nw = len(wl)
    pts = np.vstack(all_polys)
    cells, start = [], 0
    for p in all_polys:
        cells.append(list(range(start, start + len(p))))
        start += len(p)
    size = np.sqrt(4 * areas / np.pi)
    disp = np.array(disp)

    # contacts: near neighbours, thinned to the fabric of eq. 19, forces of eqs. 20-21
    m = model(r, be)
    f0 = 1.0e6 * CELL / (1 + 0.5 * m["a"] * m["an"])
    ci, cj = [], []
    d = cents[:, None, :] - cents[None, :, :]
    dist = np.hypot(d[..., 0], d[..., 1])
    reach = 1.5 * CELL    # the grid neighbours and the diagonal ones
    ii, jj = np.nonzero(np.triu(dist < reach, 1))
    cth = []
    for i, j in zip(ii, jj):
        l = cents[j] - cents[i]
        # angular particles: the contact normal is off the centroid line
        th = math.atan2(l[1], l[0]) + rng.uniform(-0.6, 0.6)
        if rng.uniform() * (1 + m["a"]) <= 1 + m["a"] * math.cos(2 * (th - m["ta"])):
            ci.append(i); cj.append(j); cth.append(th)
    c_pts, c_fn, c_ft, c_wall, c_nrm = [], [], [], [], []
    for i, j, th in zip(ci, cj, cth):
        c_pts += [cents[i], cents[j]]
        c_nrm.append((math.cos(th), math.sin(th)))
        c_fn.append(f0 * (1 + m["an"] * math.cos(2 * (th - m["tn"]))) * rng.lognormal(-0.18, 0.6))
        c_ft.append(-f0 * m["at"] * math.sin(2 * (th - m["tt"])) + rng.normal(0, 0.05 * f0))
        c_wall.append(0)
    # particle-wall contacts (bottom and top) close to the walls
    for i in range(n_part):
        for yw, nrm in ((0.0, (0.0, -1.0)), (H, (0.0, 1.0))):
            if abs(cents[i, 1] - yw) < 0.6 * CELL:
                c_pts += [cents[i], np.array([cents[i, 0], yw])]
                c_nrm.append(nrm)
                c_fn.append(f0 * rng.lognormal(0, 0.4)); c_ft.append(rng.normal(0, 0.1 * f0)); c_wall.append(1)
    c_fn, c_ft, c_wall = np.array(c_fn), np.array(c_ft), np.array(c_wall)
    pp = c_wall == 0
    mean_pp = c_fn[pp].mean()
    cls = np.where(c_fn > 2 * mean_pp, 2, np.where(c_fn < mean_pp, 0, 1))
    # mean stress per particle: sum over its contacts of fn |l|/2 / area
    ms = np.zeros(n_part)
    for kk, (i, j) in enumerate(zip(ci, cj)):
        ln = np.hypot(*(cents[j] - cents[i]))
        ms[i] += 0.5 * c_fn[kk] * ln / 2 / areas[i]
        ms[j] += 0.5 * c_fn[kk] * ln / 2 / areas[j]

    nc = len(c_fn)
    z = lambda n: np.zeros(n)  # noqa: E731
    pdata = [
        ("id", "Int32", 1, ids + list(range(-1, -nw - 1, -1))),
        ("parent", "Int32", 1, parents + [-1] * nw),
        ("wall", "UInt8", 1, [0] * n_part + [1] * nw),
        ("cracked", "UInt8", 1, cracked + [0] * nw),
        ("broken", "UInt8", 1, broken + [0] * nw),
        ("displacement", "Float64", 3, np.column_stack([np.append(disp[:, 0], [0, 0, 0, U, U, U]),
                                                        np.append(disp[:, 1], z(nw)), z(n_part + nw)])),
        ("rotation", "Float64", 1, np.append(rot, z(nw))),
        ("velocity", "Float64", 3, np.column_stack([rng.normal(0, 1e-3, n_part + nw), z(n_part + nw), z(n_part + nw)])),
        ("mean_stress", "Float64", 1, np.append(ms, z(nw))),
        ("size", "Float64", 1, np.append(size, z(nw))),
    ]
    sdir = os.path.join(outdir, "snapshots")
    vtp.write(os.path.join(sdir, f"particles_{k}.vtp"), pts, cells, "Polys", pdata)
    vtp.write(os.path.join(sdir, f"contacts_{k}.vtp"), np.array(c_pts),
              [[2 * q, 2 * q + 1] for q in range(nc)], "Lines",
              [("fn", "Float64", 1, c_fn), ("ft", "Float64", 1, c_ft), ("class", "UInt8", 1, cls),
               ("wall", "UInt8", 1, c_wall),
               ("normal", "Float64", 3, np.column_stack([np.array(c_nrm), z(nc)]))])
    if cracks:
        cp = np.vstack(cracks)
        vtp.write(os.path.join(sdir, f"cracks_{k}.vtp"), cp,
                  [[3 * q, 3 * q + 1, 3 * q + 2] for q in range(len(cracks))], "Lines", [])
    masses = RHO * areas
    return size, masses, dict(n_part=n_part, n_pp=int(pp.sum()), cls=np.bincount(cls[pp], minlength=3),
                              gamma=(c_fn.sum() ** 2) / (nc * (c_fn ** 2).sum()))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("outdir")
    ap.add_argument("--variant", choices=["be", "bd", "free"], default="be")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rld-end", type=float, default=0.18)
    args = ap.parse_args()
    be = args.variant == "be"
    free = args.variant == "free"
    rld_end = args.rld_end
    rng = np.random.default_rng(args.seed)
    out = args.outdir
    os.makedirs(os.path.join(out, "snapshots"), exist_ok=True)

    base = []
    for iy in range(NY):
        for ix in range(NX):
            c = np.array([(ix + 0.5) * CELL, (iy + 0.5) * CELL]) + rng.uniform(-0.05, 0.05, 2)
            base.append((convex_polygon(rng, c[0], c[1], 0.42 * CELL * rng.uniform(0.75, 1.1)), c))
    base = [(p, polygon_area_centroid(p)[1]) for p, _ in base]

    # snapshots: (phase, rld, label)
    snaps = [(3, 0.0, "end-confinement"), (4, 0.0, "rld-0"), (4, 0.02, "interval"),
             (4, 0.04, "rld-4"), (4, 0.10, "interval"), (4, 0.18, "rld-18")]
    if free:
        snaps = [(5, 0.0, "start"), (5, 0.0, "interval"), (5, 0.0, "end")]
    elif rld_end < 0.18 - 1e-9:
        snaps = [x for x in snaps if x[1] < rld_end - 1e-9] + [(4, rld_end, "end")]
    dt_step = 1e-5
    steps_per_rld = 2.0e6     # steps per unit RLD (made up)
    t_conf = 0.5
    idx_rows = []
    pvd = {"particles": [], "contacts": [], "cracks": []}
    last = None
    for k, (ph, r, lab) in enumerate(snaps):
        size, mass, st = snapshot(np.random.default_rng(args.seed * 1000 + k), base, r, be, out, k)
        step = int(t_conf / dt_step + r * steps_per_rld)
        t = step * dt_step
        if free:            # the series' clock: 1000 steps a row, 0.05 s a row
            step = 29500 * k
            t = step * 5e-5
        idx_rows.append(f"{k},{step},{t:.10g},{ph},{r:.10g},{lab}")
        for name in pvd:
            if os.path.exists(os.path.join(out, "snapshots", f"{name}_{k}.vtp")):
                pvd[name].append((r, f"snapshots/{name}_{k}.vtp"))
        last = (size, mass, st)
    with open(os.path.join(out, "snapshots", "index.csv"), "w") as f:
        f.write("k,step,time,phase,rld,label\n" + "\n".join(idx_rows) + "\n")
    for name, items in pvd.items():
        if not items:
            continue
        with open(os.path.join(out, f"{name}.pvd"), "w") as f:
            f.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n<Collection>\n')
            for t, fn in items:
                f.write(f'<DataSet timestep="{t:.10g}" part="0" file="{fn}"/>\n')
            f.write("</Collection>\n</VTKFile>\n")

    # gradation at the end
    size, mass, st = last
    sieves = np.geomspace(0.1, 1.0, 25)
    passing = [100.0 * mass[size <= s].sum() / mass.sum() for s in sieves]
    with open(os.path.join(out, "gradation.csv"), "w") as f:
        f.write("size,passing\n")
        for s, p in zip(sieves, passing):
            f.write(f"{s:.10g},{p:.10g}\n")

    # time series: a few preparation rows then one row per 0.1 % RLD
    rows = []
    n_part0 = NX * NY
    for ph in (1, 2, 3):
        rows.append((ph, 0.0))
    rows += [(4, r) for r in np.arange(0, rld_end + 0.0005, 0.001)]
    if free:
        rows = [(5, 0.0)] * 60
    srng = np.random.default_rng(args.seed + 7)
    with open(os.path.join(out, "series.csv"), "w") as f:
        f.write(",".join(SERIES_COLUMNS) + "\n")
        for n, (ph, r) in enumerate(rows):
            m = model(r, be)
            g = peak(r)
            kb = 0.88 if be else 1.0
            s22 = SIGMA_V * (1 + srng.normal(0, 0.01))
            s12 = SIGMA_V * (0.1 + kb * 0.55 * g) * (1 if ph == 4 else 0.1) + srng.normal(0, 1e4)
            s11 = SIGMA_V * (0.6 + kb * 0.5 * min(1, r / 0.04)) + srng.normal(0, 1e4)
            mean, rad = 0.5 * (s11 + s22), math.hypot(0.5 * (s11 - s22), s12)
            phi_macro = math.degrees(math.asin(rad / mean))
            e = 0.2 - 0.006 * math.sin(min(1, r / 0.015) * math.pi / 2) + (0.35 if not be else 0.2) * max(0, r - 0.01) ** 1.2
            if ph < 4:
                e = 0.26 - 0.02 * ph
            wang, rb, rbs = micro_phi(m)
            crk = (45 * (1 - math.exp(-r / 0.05)) if be else 0.0)
            brk = (60 * r if be else 0.0)
            nfr = int(round(2 * brk / 100 * n_part0))
            n_p = n_part0 + nfr // 2
            n_c = int(n_p * (1.9 + 0.3 * g))
            n_strong = int(24 + 280 * g * (0.95 if be else 1.0))
            n_weak = int(0.62 * n_c)
            # the classes of the thresholds fixed at rld 0 (the last confinement
            # row): the mean force grows with shearing, so strong contacts
            # multiply (the paper's Table 4: 24 -> 302); unknown before rld 0
            known = ph >= 3
            n_strong0 = int(n_c * (0.06 + (0.30 if be else 0.34) * g)) if known else math.nan
            n_weak0 = int(n_c * (0.55 - 0.25 * g)) if known else math.nan
            sh_s0 = 0.25 + 0.40 * g if known else math.nan
            sh_w0 = 0.20 - 0.10 * g if known else math.nan
            an25, tn25, at25 = eq25(m)
            vals = dict(step=int(0.5 / dt_step + r * steps_per_rld) + n, time=(int(0.5 / dt_step + r * steps_per_rld) + n) * dt_step,
                        phase=ph, rld=r, s11=s11, s22=s22, s12=s12, sb_shear=s12 * 1.03,
                        sb_vertical=s22 * 0.99, void_ratio=e, phi_macro=phi_macro, n_particles=n_p,
                        n_contacts=n_c, coordination=2 * n_c / n_p, kinetic_energy=abs(srng.normal(50, 10)),
                        servo_error=srng.normal(0, 0.005), inertial_number=1e-4 * (1 + g),
                        a=m["a"], theta_a=math.degrees(m["ta"]), an=m["an"], theta_n=math.degrees(m["tn"]),
                        at=m["at"], theta_t=math.degrees(m["tt"]), f0=1.0e6 * CELL,
                        phi_micro_wang=wang, phi_micro_rb=rb, phi_micro_rb_simple=rbs,
                        gamma=(0.62 if be else 0.60) - (0.16 if be else 0.19) * g,
                        n_strong=n_strong, n_medium=n_c - n_strong - n_weak, n_weak=n_weak,
                        cracked_pct=crk, broken_pct=brk, n_fragments=nfr,
                        s11_fabric=0.97 * s11, s22_fabric=0.97 * s22, s12_fabric=0.97 * s12,
                        dx_height_slope=2.0 * r, dy_std=0.5 * r, rotation_mean_abs=1.9 * r,
                        rotation_relative_mean=1.5 * r, overlap_mean=0.008 + 0.09 * r,
                        overlap_max=0.036 + 0.45 * r,
                        an_eq25=an25, theta_n_eq25=tn25, at_eq25=at25,
                        fn_mean0=1.0e6 * CELL if known else math.nan,
                        n_strong0=n_strong0, n_medium0=n_c - n_strong0 - n_weak0 if known else math.nan,
                        n_weak0=n_weak0, fn_share_strong0=sh_s0, fn_share_medium0=1 - sh_s0 - sh_w0,
                        fn_share_weak0=sh_w0)
            if free:
                # settling under gravity: energy decays, contacts build up
                t = 0.05 * n
                z_c = 3.6 * (1 - math.exp(-t))
                vals.update(step=1000 * n, time=t, kinetic_energy=1e3 * math.exp(-2 * t) + 1e-3,
                            coordination=z_c, n_contacts=int(z_c * n_p / 2))
            f.write(",".join(f"{vals[c]:.10g}" if isinstance(vals[c], float) else str(vals[c])
                             for c in SERIES_COLUMNS) + "\n")

    run = {"version": "0.1.0", "synthetic": True, "variant": args.variant, "seed": args.seed,
           "box": {"length": L, "height": H},
           "scene": {"shear_box": {"enabled": not free, "rld_end": rld_end},
                     "breakage": {"enabled": be}}}
    if be:
        run["breakage"] = {"cracked_pct": 45.0, "broken_pct": 10.8}
    with open(os.path.join(out, "run.json"), "w") as f:
        json.dump(run, f, indent=2)
    print(f"wrote synthetic results ({args.variant}) to {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
