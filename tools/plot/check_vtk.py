#!/usr/bin/python3
"""Structural check of the VTK files of a results folder
(docs/output-format.md), independent of the plotting code.

    check_vtk.py PATH [PATH ...]

A PATH is a .vtp, .pvtp or .pvd file, or a results folder (then every
snapshots/*.vtp, snapshots/*.pvtp and *.pvd in it).  For each .vtp: root VTKFile of type
PolyData, Points with 3 components and NumberOfPoints of them, Polys/Lines
with NumberOfPolys/NumberOfLines cells, offsets strictly increasing and
ending at the connectivity length, connectivity in [0, NumberOfPoints),
every CellData array of ncells x NumberOfComponents finite values of its
type; the fields the format requires for particles_* and contacts_* files;
contact lines of exactly two points.  For each .pvtp (a snapshot over MPI
ranks): root VTKFile of type PPolyData, PPoints, each Piece's Source there
and checked as a .vtp, the pieces' CellData arrays (name, type, components)
the ones its PCellData declares, no particle id in two pieces.  For each
.pvd: every DataSet file exists.  Prints one line per problem; exit status
1 if there was any.
"""
import glob
import math
import os
import sys
import xml.etree.ElementTree as ET

INT_RANGE = {"Int8": (-2**7, 2**7 - 1), "Int16": (-2**15, 2**15 - 1), "Int32": (-2**31, 2**31 - 1),
             "Int64": (-2**63, 2**63 - 1), "UInt8": (0, 255), "UInt16": (0, 2**16 - 1),
             "UInt32": (0, 2**32 - 1), "UInt64": (0, 2**64 - 1)}
FLOATS = {"Float32", "Float64"}

REQUIRED = {
    "particles": {"id": ("Int32", 1), "parent": ("Int32", 1), "wall": ("UInt8", 1),
                  "cracked": ("UInt8", 1), "broken": ("UInt8", 1), "displacement": ("Float64", 3),
                  "rotation": ("Float64", 1), "velocity": ("Float64", 3),
                  "mean_stress": ("Float64", 1), "size": ("Float64", 1)},
    "contacts": {"fn": (None, 1), "ft": (None, 1), "class": ("UInt8", 1), "wall": ("UInt8", 1),
                 "normal": (None, 3)},
}


def values(el, problems, where):
    """Parses a DataArray's text by its type; None on failure."""
    typ = el.get("type")
    if el.get("format", "ascii") != "ascii":
        problems.append(f"{where}: format {el.get('format')} (the format is ascii)")
        return None
    text = (el.text or "").split()
    try:
        if typ in INT_RANGE:
            v = [int(t) for t in text]
            lo, hi = INT_RANGE[typ]
            bad = [x for x in v if x < lo or x > hi]
            if bad:
                problems.append(f"{where}: {len(bad)} values out of {typ} range, e.g. {bad[0]}")
            return v
        if typ in FLOATS:
            v = [float(t) for t in text]
            bad = [x for x in v if not math.isfinite(x)]
            if bad:
                problems.append(f"{where}: {len(bad)} non-finite values")
            return v
    except ValueError as e:
        problems.append(f"{where}: unparsable value ({e})")
        return None
    problems.append(f"{where}: unknown type {typ!r}")
    return None


def check_cells(piece, tag, count_attr, npts, problems, path):
    sec = piece.find(tag)
    try:
        ncells = int(piece.get(count_attr, "0"))
    except ValueError:
        problems.append(f"{path}: {count_attr}={piece.get(count_attr)!r} is not an integer")
        return 0, []
    if sec is None:
        if ncells:
            problems.append(f"{path}: {count_attr}={ncells} but no <{tag}>")
        return ncells, []
    arrs = {el.get("Name"): el for el in sec.findall("DataArray")}
    if "connectivity" not in arrs or "offsets" not in arrs:
        problems.append(f"{path}: <{tag}> lacks connectivity or offsets")
        return ncells, []
    conn = values(arrs["connectivity"], problems, f"{path}: {tag}/connectivity") or []
    offs = values(arrs["offsets"], problems, f"{path}: {tag}/offsets") or []
    if len(offs) != ncells:
        problems.append(f"{path}: {len(offs)} {tag} offsets, {count_attr}={ncells}")
    prev = 0
    for k, o in enumerate(offs):
        if o <= prev:
            problems.append(f"{path}: {tag} offsets not strictly increasing at cell {k} ({prev} -> {o})")
            break
        prev = o
    if offs and offs[-1] != len(conn):
        problems.append(f"{path}: last {tag} offset {offs[-1]} != connectivity length {len(conn)}")
    bad = [c for c in conn if c < 0 or c >= npts]
    if bad:
        problems.append(f"{path}: {len(bad)} {tag} connectivity entries outside [0, {npts}), e.g. {bad[0]}")
    sizes = [b - a for a, b in zip([0] + offs[:-1], offs)]
    return ncells, sizes


def check_vtp(path):
    problems = []
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        return [f"{path}: cannot parse: {e}"]
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        return [f"{path}: root <{root.tag} type={root.get('type')!r}>, want <VTKFile type='PolyData'>"]
    pieces = root.findall("PolyData/Piece")
    if not pieces:
        return [f"{path}: no PolyData/Piece"]
    kind = os.path.basename(path).split("_")[0]
    for piece in pieces:
        try:
            npts = int(piece.get("NumberOfPoints"))
        except (TypeError, ValueError):
            problems.append(f"{path}: NumberOfPoints={piece.get('NumberOfPoints')!r}")
            continue
        pel = piece.find("Points/DataArray")
        if pel is None:
            problems.append(f"{path}: no Points/DataArray")
            continue
        if pel.get("NumberOfComponents") != "3":
            problems.append(f"{path}: Points NumberOfComponents={pel.get('NumberOfComponents')}, want 3")
        pts = values(pel, problems, f"{path}: Points") or []
        if len(pts) != 3 * npts:
            problems.append(f"{path}: {len(pts)} point coordinates, want 3 x NumberOfPoints = {3 * npts}")
        npoly, _ = check_cells(piece, "Polys", "NumberOfPolys", npts, problems, path)
        nline, line_sizes = check_cells(piece, "Lines", "NumberOfLines", npts, problems, path)
        ncells = npoly + nline + int(piece.get("NumberOfVerts", "0")) + int(piece.get("NumberOfStrips", "0"))
        if kind == "contacts" and any(s != 2 for s in line_sizes):
            problems.append(f"{path}: a contact line does not have exactly 2 points")
        if kind == "particles" and npoly and any(
                s < 3 for s in check_cells(piece, "Polys", "NumberOfPolys", npts, [], path)[1]):
            problems.append(f"{path}: a particle polygon has fewer than 3 points")
        found = {}
        cd = piece.find("CellData")
        for el in (cd.findall("DataArray") if cd is not None else []):
            name = el.get("Name")
            try:
                ncomp = int(el.get("NumberOfComponents", "1"))
            except ValueError:
                problems.append(f"{path}: CellData {name}: NumberOfComponents={el.get('NumberOfComponents')!r}")
                continue
            v = values(el, problems, f"{path}: CellData {name}")
            if v is not None and len(v) != ncells * ncomp:
                problems.append(f"{path}: CellData {name} has {len(v)} values, want cells x components = "
                                f"{ncells} x {ncomp}")
            found[name] = (el.get("type"), ncomp)
        for name, (typ, ncomp) in REQUIRED.get(kind, {}).items():
            if name not in found:
                problems.append(f"{path}: required CellData '{name}' missing")
            elif found[name][1] != ncomp or (typ and found[name][0] != typ):
                problems.append(f"{path}: CellData '{name}' is {found[name]}, want ({typ or 'Float*'}, {ncomp})")
    return problems


def check_pvtp(path):
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        return [f"{path}: cannot parse: {e}"]
    if root.tag != "VTKFile" or root.get("type") != "PPolyData":
        return [f"{path}: root <{root.tag} type={root.get('type')!r}>, want <VTKFile type='PPolyData'>"]
    pd = root.find("PPolyData")
    if pd is None or pd.find("PPoints/PDataArray") is None:
        return [f"{path}: no PPolyData/PPoints/PDataArray"]
    declared = [(el.get("Name"), el.get("type"), el.get("NumberOfComponents", "1"))
                for el in pd.findall("PCellData/PDataArray")]
    sources = [p.get("Source") for p in pd.findall("Piece")]
    if not sources or None in sources:
        return [f"{path}: want one or more <Piece Source=...>"]
    problems, ids = [], {}
    for src in sources:
        f = os.path.join(os.path.dirname(path), src)
        if not os.path.isfile(f):
            problems.append(f"{path}: Piece {src!r} does not exist")
            continue
        problems += check_vtp(f)
        try:
            cd = ET.parse(f).getroot().findall("PolyData/Piece/CellData/DataArray")
        except (ET.ParseError, OSError):
            continue
        have = [(el.get("Name"), el.get("type"), el.get("NumberOfComponents", "1")) for el in cd]
        if have != declared:
            problems.append(f"{path}: Piece {src!r} has CellData {have}, the PCellData declares {declared}")
        for el in cd:
            # a particles file's id (contacts have id_i, id_j; a crack's
            # particle may have several lines)
            if el.get("Name") == "id":
                for v in (el.text or "").split():
                    if v in ids:
                        problems.append(f"{path}: particle {v} in {ids[v]!r} and {src!r}")
                    ids[v] = src
    return problems


def check_pvd(path):
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as e:
        return [f"{path}: cannot parse: {e}"]
    if root.tag != "VTKFile" or root.get("type") != "Collection":
        return [f"{path}: not a VTKFile Collection"]
    problems = []
    for ds in root.findall("Collection/DataSet"):
        f = os.path.join(os.path.dirname(path), ds.get("file", ""))
        if not os.path.isfile(f):
            problems.append(f"{path}: DataSet file {ds.get('file')!r} does not exist")
    return problems


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    files = []
    for p in argv[1:]:
        if os.path.isdir(p):
            files += (sorted(glob.glob(os.path.join(p, "snapshots", "*.vtp"))) +
                      sorted(glob.glob(os.path.join(p, "snapshots", "*.pvtp"))) +
                      sorted(glob.glob(os.path.join(p, "*.pvd"))))
        else:
            files.append(p)
    if not files:
        print("check_vtk: no .vtp, .pvtp or .pvd files found", file=sys.stderr)
        return 1
    problems = []
    for f in files:
        problems += (check_pvd(f) if f.endswith(".pvd") else
                     check_pvtp(f) if f.endswith(".pvtp") else check_vtp(f))
    for p in problems:
        print(p, file=sys.stderr)
    print(f"check_vtk: {len(files)} files, {len(problems)} problems", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
