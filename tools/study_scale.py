#!/usr/bin/python3
"""Scale-out study (docs/scale-out.md, "Measured on 2 cores" and "A model to
1000 ranks").

Measure (default):
  tools/study_scale.py [--n 1000000] [--steps 40] [--warmup 20] [--reps 3]
                       [--drift 5] [--json build/study_scale.json]
runs `dexfem bench step` as 1 rank x 2 threads, 2 ranks x 1 thread (mpirun)
and 1 rank x 1 thread, in turn within each repetition (so a slow spell of
the shared machine hits all three), on the dense lattice and on the sheared
one (--drift), and prints a Markdown table: particle-steps/s (median, min,
max), the paired ratio (2 ranks x 1 thread) / (1 rank x 2 threads) per
repetition (median and range), each rank's ghosts, bytes sent per step and
communication share, and the state hashes (the 2-rank run's must equal the
1-rank runs').

XFEM weight (docs/scale-out.md, "Decomposition"):
  tools/study_scale.py --dof-cost RESULTS/run.json
reads a breakage run over ranks and prints, per rank, the seconds of the
fracture stage per DOF checked (fracture_dofs) against the seconds of the
rest of the step per contact-step: the ratio is what DX_DIST_DOF_COST
(engine/par/dist.h) weighs a DOF with.

Model:
  tools/study_scale.py --model [--json build/study_scale.json] [--bw 12.5e9]
                       [--lat 1.5e-6] [...]
tabulates the model of docs/scale-out.md from the measured inputs (those of
--json when the file exists, otherwise the values measured for the docs,
printed as such).
"""
import argparse
import csv
import io
import json
import math
import os
import statistics
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXE = os.path.join(ROOT, "build", "dexfem")
# the flags of tests/mpi/run.sh: shared memory only, two copies, yield when
# idle, root allowed, no binding (a rank's threads are not pinned to one core)
MPI_ENV = {
    "OMPI_MCA_pml": "ob1",
    "OMPI_MCA_btl": "self,vader",
    "OMPI_MCA_btl_vader_single_copy_mechanism": "none",
    "OMPI_MCA_mpi_yield_when_idle": "1",
}
MPIRUN = ["mpirun", "--allow-run-as-root", "--oversubscribe", "--bind-to", "none"]


def bench_args(a, threads, drift):
    args = [EXE, "bench", "step", "--n", str(a.n), "--threads", str(threads), "--steps",
            str(a.steps), "--warmup", str(a.warmup), "--reps", "1"]
    if drift:
        args += ["--drift", str(drift)]
    return args


def run_one(a, ranks, threads, drift):
    """One invocation; returns (rate, hash, per-rank rows or None)."""
    cmd = bench_args(a, threads, drift)
    env = dict(os.environ)
    if ranks > 1:
        env.update({k: env.get(k, v) for k, v in MPI_ENV.items()})
        cmd = MPIRUN + ["-np", str(ranks)] + cmd
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"study_scale: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    if ranks == 1:
        rows = list(csv.DictReader(io.StringIO(p.stdout)))
        rate = float(rows[0]["particle_steps_per_s_median"])
        h = [w for w in p.stderr.split() if len(w) == 16 and all(c in "0123456789abcdef" for c in w)]
        return rate, (h[-1] if h else "?"), None, rows[0]
    # two CSV blocks: the summary (header + 1 row), then the per-rank table
    lines = [l for l in p.stdout.splitlines() if l.strip()]
    summ = list(csv.DictReader(io.StringIO("\n".join(lines[:2]))))[0]
    per = list(csv.DictReader(io.StringIO("\n".join(lines[2:]))))
    return float(summ["particle_steps_per_s_median"]), summ["hash"], per, summ


def measure(a):
    variants = [("dense", 0.0), ("sheared", a.drift)]
    confs = [("1x2", 1, 2), ("2x1", 2, 1), ("1x1", 1, 1)]
    out = {"n": a.n, "steps": a.steps, "warmup": a.warmup, "reps": a.reps, "drift": a.drift,
           "variants": {}}
    for name, drift in variants:
        res = {c[0]: {"rates": [], "hashes": set(), "per": []} for c in confs}
        for r in range(a.reps):
            for tag, ranks, threads in confs:
                rate, h, per, row = run_one(a, ranks, threads, drift)
                res[tag]["rates"].append(rate)
                res[tag]["hashes"].add(h)
                if per:
                    res[tag]["per"].append(per)
                if tag == "1x1":
                    # the serial broad phase's seconds per rebuild per particle,
                    # already inside the 1-thread cost: the model charges the
                    # distributed rebuild only beyond it
                    sh = dict(x.split("=") for x in row["stage_shares"].split(";"))
                    el = a.n * a.steps / rate
                    nb = float(row["broad_rebuilds_per_step"]) * a.steps
                    res[tag].setdefault("broad_s_pp", []).append(
                        float(sh.get("broad", "0%").rstrip("%")) / 100 * el / nb / a.n if nb else 0.0)
                print(f"  {name} rep {r + 1}: {tag} {rate:.4g} particle-steps/s, hash {h}",
                      file=sys.stderr, flush=True)
        ratios = [x / y for x, y in zip(res["2x1"]["rates"], res["1x2"]["rates"])]
        v = {"ratio_2x1_over_1x2": ratios}
        for tag in res:
            v[tag] = {"rates": res[tag]["rates"], "hashes": sorted(res[tag]["hashes"])}
        v["1x1"]["broad_s_pp"] = res["1x1"].get("broad_s_pp", [0.0])
        v["2x1"]["per_rank"] = res["2x1"]["per"]
        out["variants"][name] = v
    return out


def fmt_rates(r):
    return f"{statistics.median(r) / 1e6:.2f} ({min(r) / 1e6:.2f}-{max(r) / 1e6:.2f})"


def table(m):
    n = m["n"]
    print(f"n = {n}, {m['steps']} timed steps after {m['warmup']} untimed, "
          f"{m['reps']} repetitions; particle-steps/s in millions, median (min-max)\n")
    print("| assembly | 1 rank x 1 thread | 1 rank x 2 threads | 2 ranks x 1 thread | "
          "ratio 2x1 / 1x2, median (range) | hashes (1x2 / 2x1 / 1x1) |")
    print("|---|---|---|---|---|---|")
    for name, v in m["variants"].items():
        rt = v["ratio_2x1_over_1x2"]
        hs = " / ".join(",".join(v[t]["hashes"]) for t in ("1x2", "2x1", "1x1"))
        label = name if name == "dense" else f"{name} (--drift {m['drift']})"
        print(f"| {label} | {fmt_rates(v['1x1']['rates'])} | {fmt_rates(v['1x2']['rates'])} | "
              f"{fmt_rates(v['2x1']['rates'])} | {statistics.median(rt):.3f} "
              f"({min(rt):.3f}-{max(rt):.3f}) | {hs} |")
    print("\nPer rank, 2 ranks x 1 thread (medians over the repetitions):\n")
    print("| assembly | rank | owned | ghosts | bytes sent / step | bytes / ghost / step | "
          "comm share of step time | rebuilds in timed steps | rebuild s (each) | "
          "migrated in timed steps | rebalances in timed steps |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name, v in m["variants"].items():
        per = v["2x1"]["per_rank"]
        for q in range(len(per[0])):
            col = lambda k: statistics.median(float(p[q][k]) for p in per)
            rb = []
            for p in per:
                st = dict(s.split("=") for s in p[q]["stage_s"].split(";"))
                nr = float(p[q]["rebuilds_timed"])
                if nr:
                    rb.append(float(st.get("rebuild", 0)) / nr)
            rbs = f"{statistics.median(rb):.2f}" if rb else "-"
            print(f"| {name} | {q} | {col('owned'):.0f} | {col('ghosts'):.0f} | "
                  f"{col('step_bytes'):.0f} | {col('bytes_per_ghost'):.0f} | "
                  f"{100 * col('comm_share'):.1f} % | {col('rebuilds_timed'):.0f} | {rbs} | "
                  f"{col('migrated_timed'):.0f} | {col('rebalances_timed'):.0f} |")


# ---- the model ---------------------------------------------------------------------------

# Inputs measured for docs/scale-out.md (tools/study_scale.py at 1 M, the
# dense lattice, on the 2-core machine described there); replaced by those
# of --json when that file exists.
# 2026-12-18, after the light rebuilds (commit of contact.ghost_margin): n = 1 M,
# 40 steps after 20, 3 repetitions (medians); every dense rebuild was light.
DOC_INPUTS = {
    "c_particle": 3.241e-07,  # s per particle-step on 1 thread (1 / rate of 1 rank x 1 thread)
    "bytes_per_ghost": 135.9,  # bytes sent per ghost per step, summed over the ranks
    "layers": 1.644,      # ghosts per pitch of part boundary, per side
    "rebuild_per_step": 0.1,  # contact rebuilds per step
    "rebuild_s_per_particle": 7.795e-07,  # s per owned particle per distributed rebuild
    "serial_broad_s_per_particle": 5.883e-07,  # s per particle per serial broad-phase rebuild
}


def model_inputs(m):
    d = m["variants"]["dense"]
    rate1 = statistics.median(d["1x1"]["rates"])
    per = d["2x1"]["per_rank"]
    ghosts = statistics.median(sum(float(r["ghosts"]) for r in p) for p in per)
    sbytes = statistics.median(sum(float(r["step_bytes"]) for r in p) for p in per)
    owned = statistics.median(sum(float(r["owned"]) for r in p) for p in per)
    # the 2-rank cut is one straight line across the lattice: its length in
    # particle pitches is about sqrt(N) times the lattice's short-side share
    cols = math.ceil(math.sqrt(m["n"] * 2 / math.sqrt(3)))
    rows = math.ceil(m["n"] / cols)
    cut_len = rows * math.sqrt(3) / 2 if cols >= rows * math.sqrt(3) / 2 else cols
    rb = []
    for p in per:
        for r in p:
            st = dict(s.split("=") for s in r["stage_s"].split(";"))
            nr = float(r["rebuilds_timed"])
            if nr:
                rb.append(float(st.get("rebuild", 0)) / nr / float(r["owned"]))
    nreb = statistics.median(float(p[0]["rebuilds_timed"]) for p in per)
    return {
        "c_particle": 1.0 / rate1,
        "bytes_per_ghost": sbytes / ghosts,
        # ghosts of both sides of the one cut: 2 sides
        "layers": ghosts / (2 * cut_len),
        "rebuild_per_step": nreb / m["steps"],
        "rebuild_s_per_particle": statistics.median(rb) if rb else 0.0,
        "serial_broad_s_per_particle": statistics.median(d["1x1"]["broad_s_pp"]),
        "owned_check": owned,
    }


def model(a, inp):
    c = inp["c_particle"]
    bpg = inp["bytes_per_ghost"]
    L = inp["layers"]
    f_rb = inp["rebuild_per_step"]
    c_rb = inp["rebuild_s_per_particle"]
    # what the distributed rebuild costs beyond the serial broad phase that
    # c already holds
    c_rbx = max(0.0, c_rb - inp["serial_broad_s_per_particle"])
    # --fixed-rebuild: a distributed rebuild that costs what the serial
    # broad phase does (no re-serialization of staying particles) and tests
    # each box against its neighbours' extents only
    box_tests = 0.0 if a.fixed_rebuild else 2e-9
    if a.fixed_rebuild:
        c_rbx = 0.0
    bw, lat = a.bw, a.lat
    # a small allreduce (or allgatherv of a few walls) over P ranks: a tree of
    # log2 P latency-bound rounds
    coll = lambda P: 0.0 if P == 1 else lat * math.ceil(math.log2(P))

    def step_time(N, P):
        n = N / P
        comp = c * n
        if P == 1:
            return comp, 0.0, 0.0, 0.0
        # a square part of n particles has 4 sides of sqrt(n) pitches; with
        # P = 2 or 3 the parts are strips: 1 or 2 shared sides
        sides = 1 if P == 2 else (2 if P < 9 else 4)
        g = sides * math.sqrt(n) * L
        nb = 1 if P == 2 else (2 if P < 9 else 8)
        # 2 neighbour exchanges a step (contact results, then ghost poses),
        # each to nb neighbours, + 2 collectives (the rebuild flag MAX, the
        # walls' group forces when the scene has walls)
        comm = 2 * nb * lat + g * bpg / bw + 2 * coll(P)
        # the rebuild: the measured per-particle cost of the distributed
        # rebuild (migration, ghosts, local broad phase) + its collectives:
        # 3 alltoallv (latency ~ P: every rank posts to every rank), 1
        # allgatherv of every rank's extents (P * 4 doubles), and the ghost
        # test of each owned particle against every rank's extents
        # (n * P box tests at 2 ns each, as dist.c does it now)
        rb = c_rbx * n + 3 * P * lat + P * 32 / bw + n * P * box_tests + coll(P)
        return comp, comm, f_rb * rb, g

    print(f"inputs: c = {c * 1e9:.0f} ns per particle-step (1 thread); "
          f"{bpg:.0f} bytes per ghost per step; {L:.2f} ghost layers; "
          f"{f_rb:.3f} rebuilds per step at {c_rb * 1e9:.0f} ns per owned particle each "
          f"({c_rbx * 1e9:.0f} ns beyond the serial broad phase's "
          f"{inp['serial_broad_s_per_particle'] * 1e9:.0f} ns); "
          f"network {bw / 1e9:.1f} GB/s per rank, {lat * 1e6:.1f} us per message\n")
    Ps = [1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1000]

    def table(title, head, sizes, cell):
        """One row per rank count P, one cell per size: cell(size, P)."""
        print(title + "\n")
        print("| P | " + " | ".join(head(x) for x in sizes) + " |")
        print("|---|" + "---|" * len(sizes))
        for P in Ps:
            print(f"| {P} | " + " | ".join(cell(x, P) for x in sizes) + " |")

    def strong(N, P):
        t1 = sum(step_time(N, 1)[:3])
        comp, comm, rb, g = step_time(N, P)
        t = comp + comm + rb
        return f"{t1 / (P * t):.3f}, {100 * comm / t:.1f}, {100 * rb / t:.1f}"

    def weak(n, P):
        t1 = sum(step_time(n, 1)[:3])
        comp, comm, rb, g = step_time(n * P, P)
        return f"{t1 / (comp + comm + rb):.3f}, {g:.0f}"

    table("Strong scaling (N fixed): parallel efficiency T(1) / (P T(P)), and the step's shares",
          lambda N: f"N = {N:.0e}: eff., comm %, rebuild %", (1e6, 1e8), strong)
    print()
    table("Weak scaling (N / P fixed): efficiency T(1 rank, N/P) / T(P ranks, N)",
          lambda n: f"N/P = {n:.0e}: eff., ghosts per rank", (1e4, 1e5), weak)


def dof_cost(path):
    """The XFEM weight's measure: per rank, (fracture s / DOFs checked) over
    (the other stages' s / (contacts x steps))."""
    with open(path) as f:
        r = json.load(f)
    steps = r["counters"]["steps_this_invocation"]
    print("| rank | DOFs checked | fracture s | s per DOF | contacts | other stages s | s per contact-step | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    ratios = []
    for e in r["ranks"]["each"]:
        st = {x["name"]: x["seconds"] for x in e["stages"]}
        frac = st.pop("fracture", 0.0)
        other = sum(st.values())
        dofs = e.get("fracture_dofs", 0)
        if not dofs or not e["contacts"]:
            continue
        per_dof = frac / dofs
        per_cs = other / (e["contacts"] * steps)
        ratios.append(per_dof / per_cs)
        print(f"| {e['rank']} | {dofs:.0f} | {frac:.2f} | {per_dof:.3g} | {e['contacts']:.0f} | {other:.2f} "
              f"| {per_cs:.3g} | {per_dof / per_cs:.1f} |")
    if ratios:
        print(f"\nmedian ratio {statistics.median(ratios):.1f} (DX_DIST_DOF_COST in engine/par/dist.h)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1000000)
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--warmup", type=int, default=20)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--drift", type=float, default=5.0)
    ap.add_argument("--json", default=os.path.join(ROOT, "build", "study_scale.json"))
    ap.add_argument("--model", action="store_true")
    ap.add_argument("--fixed-rebuild", action="store_true",
                    help="model a rebuild at the serial broad phase's cost, neighbour extents only")
    ap.add_argument("--doc-inputs", action="store_true",
                    help="--model from the inputs measured for the docs, not --json")
    ap.add_argument("--bw", type=float, default=12.5e9 / 16,
                    help="network bytes/s per rank (default: HDR100, 12.5 GB/s a node, 16 ranks a node)")
    ap.add_argument("--lat", type=float, default=2e-6, help="seconds per message (default 2 us)")
    ap.add_argument("--dof-cost", metavar="RUN_JSON",
                    help="the XFEM weight's measure from a breakage run over ranks")
    a = ap.parse_args()
    if a.dof_cost:
        dof_cost(a.dof_cost)
        return
    if a.model:
        if os.path.exists(a.json) and not a.doc_inputs:
            with open(a.json) as f:
                m = json.load(f)
            inp = model_inputs(m)
            print(f"(measured inputs from {a.json})")
        if a.doc_inputs or not os.path.exists(a.json):
            inp = dict(DOC_INPUTS)
            if any(v is None for v in inp.values()):
                sys.exit(f"study_scale: no {a.json}: run the measurement first")
            print("(inputs measured for docs/scale-out.md)")
        model(a, inp)
        return
    m = measure(a)
    os.makedirs(os.path.dirname(a.json), exist_ok=True)
    with open(a.json, "w") as f:
        json.dump(m, f, indent=1, default=list)
    table(m)


if __name__ == "__main__":
    main()
