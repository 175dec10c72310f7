"""What kind of run a results folder holds, for compare.py and dexfem_plot.py:
a shear box test or a free run, breakable particles or not.

run.json says it: the resolved scene's shear_box.enabled and
breakage.enabled, and, in folders written since the run summary has one, a
top-level "breakage" object only for a breakable run.  A folder without a
readable run.json (an incomplete run) is judged from series.csv: shearing
rows (phase 4) make it a shear run; a cracked_pct or broken_pct above zero
a breakable one.
"""
import csv
import json
import os

SHEARING = 4   # series.csv phase of the lateral displacement


def _series_guess(folder):
    shear = breakage = False
    try:
        with open(os.path.join(folder, "series.csv"), newline="") as f:
            for r in csv.DictReader(f):
                shear |= r.get("phase") not in (None, "") and float(r["phase"]) == SHEARING
                for k in ("cracked_pct", "broken_pct"):
                    v = r.get(k)
                    breakage |= v not in (None, "", "nan") and float(v) > 0
    except (OSError, ValueError):
        pass
    return shear, breakage


def labels_for(ap, folders, labels):
    """One label per folder: the given ones, or the folder names; a count
    that does not match is a usage error of the argparse parser ap."""
    labels = labels or [os.path.basename(os.path.normpath(p)) for p in folders]
    if len(labels) != len(folders):
        ap.error(f"{len(folders)} folders but {len(labels)} labels")
    return labels


def run_kind(folder):
    """(shear, breakage): booleans."""
    try:
        with open(os.path.join(folder, "run.json")) as f:
            r = json.load(f)
    except (OSError, ValueError):
        r = None
    if not isinstance(r, dict) or not isinstance(r.get("scene"), dict):
        return _series_guess(folder)
    scene = r["scene"]
    shear = bool((scene.get("shear_box") or {}).get("enabled"))
    breakage = isinstance(r.get("breakage"), dict) or bool((scene.get("breakage") or {}).get("enabled"))
    return shear, breakage
