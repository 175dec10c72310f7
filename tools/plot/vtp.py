"""Read and write the ASCII VTK XML PolyData files of a results folder
(docs/output-format.md): particles_<k>.vtp, contacts_<k>.vtp, cracks_<k>.vtp,
or over MPI ranks their .pvtp, whose pieces (one a rank) read as one.

Only the subset dexfem writes is supported: one or more <Piece> elements,
inline ASCII <DataArray>s, Points, Polys and Lines, CellData.  Anything else
raises VtpError with a message naming the file and the element.
"""
import os
import xml.etree.ElementTree as ET

import numpy as np

_INT_TYPES = {"Int8", "Int16", "Int32", "Int64", "UInt8", "UInt16", "UInt32", "UInt64"}
_FLOAT_TYPES = {"Float32", "Float64"}


class VtpError(Exception):
    """A .vtp file that does not have the structure we write."""


class PolyData:
    """One piece: points (N x 3), cells of polys and lines as lists of point
    index arrays, and cell data arrays of shape (ncells,) or (ncells, ncomp)."""

    def __init__(self):
        self.points = np.zeros((0, 3))
        self.polys = []        # list of int arrays
        self.lines = []        # list of int arrays
        self.cell_data = {}

    @property
    def ncells(self):
        return len(self.polys) + len(self.lines)


def _array(el, path):
    fmt = el.get("format", "ascii")
    if fmt != "ascii":
        raise VtpError(f"{path}: DataArray '{el.get('Name')}' has format '{fmt}', only ascii is read")
    typ = el.get("type")
    text = (el.text or "").split()
    if typ in _INT_TYPES:
        data = np.array([int(v) for v in text], dtype=np.int64)
    elif typ in _FLOAT_TYPES:
        data = np.array([float(v) for v in text], dtype=np.float64)
    else:
        raise VtpError(f"{path}: DataArray '{el.get('Name')}' has unknown type '{typ}'")
    ncomp = int(el.get("NumberOfComponents", "1"))
    return data, ncomp


def _cells(section, path, what):
    """connectivity + offsets -> list of index arrays."""
    arrays = {el.get("Name"): _array(el, path)[0] for el in section.findall("DataArray")}
    if "connectivity" not in arrays or "offsets" not in arrays:
        raise VtpError(f"{path}: <{what}> needs DataArrays 'connectivity' and 'offsets'")
    conn, offs = arrays["connectivity"], arrays["offsets"]
    cells, start = [], 0
    for end in offs:
        cells.append(conn[start:end])
        start = end
    return cells, conn, offs


def snapshot_path(run, kind, k):
    """Snapshot k's file of kind in the results folder run: its .pvtp when
    the run wrote pieces (over MPI ranks), else its .vtp."""
    base = os.path.join(run, "snapshots", f"{kind}_{k}")
    return base + ".pvtp" if os.path.isfile(base + ".pvtp") else base + ".vtp"


def _merge(parts):
    """PolyDatas concatenated in order, point indices shifted."""
    out = PolyData()
    base, pts, cd = 0, [], {}
    for p in parts:
        out.polys.extend(c + base for c in p.polys)
        out.lines.extend(c + base for c in p.lines)
        pts.append(p.points)
        for k, v in p.cell_data.items():
            cd.setdefault(k, []).append(v)
        base += len(p.points)
    if any(len(v) != len(parts) for v in cd.values()):
        raise VtpError("the pieces do not all have the same cell data arrays")
    out.points = np.concatenate(pts) if pts else np.zeros((0, 3))
    out.cell_data = {k: np.concatenate(v) for k, v in cd.items()}
    return out


def _read_pvtp(path, root):
    pd = root.find("PPolyData")
    if pd is None:
        raise VtpError(f"{path}: no <PPolyData>")
    sources = [piece.get("Source") for piece in pd.findall("Piece")]
    if not sources or None in sources:
        raise VtpError(f"{path}: want one or more <Piece Source=...>")
    d = os.path.dirname(path)
    return _merge([read(os.path.join(d, s)) for s in sources])


def read(path):
    """Returns a PolyData with all pieces merged (point indices shifted);
    a .pvtp (PPolyData) reads the pieces it names, in its order."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as e:
        raise VtpError(f"{path}: not well-formed XML: {e}") from None
    except OSError as e:
        raise VtpError(f"{path}: cannot read: {e}") from None
    if root.tag == "VTKFile" and root.get("type") == "PPolyData":
        return _read_pvtp(path, root)
    if root.tag != "VTKFile" or root.get("type") != "PolyData":
        raise VtpError(f"{path}: root is <{root.tag} type={root.get('type')}>, want VTKFile PolyData")
    pd = root.find("PolyData")
    if pd is None:
        raise VtpError(f"{path}: no <PolyData>")
    out = PolyData()
    pts, cd = [], {}
    base = 0
    for piece in pd.findall("Piece"):
        pel = piece.find("Points/DataArray")
        if pel is None:
            raise VtpError(f"{path}: a <Piece> has no <Points><DataArray>")
        data, ncomp = _array(pel, path)
        if ncomp != 3:
            raise VtpError(f"{path}: Points have {ncomp} components, want 3")
        pts.append(data.reshape(-1, 3))
        for tag, dest in (("Polys", out.polys), ("Lines", out.lines)):
            sec = piece.find(tag)
            if sec is not None:
                cells, _, _ = _cells(sec, path, tag)
                dest.extend(c + base for c in cells)
        cel = piece.find("CellData")
        if cel is not None:
            for el in cel.findall("DataArray"):
                data, ncomp = _array(el, path)
                arr = data.reshape(-1, ncomp) if ncomp > 1 else data
                cd.setdefault(el.get("Name"), []).append(arr)
        base += len(pts[-1])
    out.points = np.concatenate(pts) if pts else np.zeros((0, 3))
    out.cell_data = {k: np.concatenate(v) for k, v in cd.items()}
    return out


def _fmt(values, typ):
    if typ in _INT_TYPES:
        return " ".join(str(int(v)) for v in np.ravel(values))
    return " ".join(f"{float(v):.10g}" for v in np.ravel(values))


def write(path, points, cells, kind, cell_data):
    """Writes one piece.  points (N x 2 or N x 3), cells a list of index
    sequences, kind 'Polys' or 'Lines', cell_data a list of
    (name, vtk type, ncomp, values)."""
    points = np.asarray(points, dtype=float)
    if points.shape[1] == 2:
        points = np.column_stack([points, np.zeros(len(points))])
    conn = np.concatenate([np.asarray(c, dtype=np.int64) for c in cells]) if cells else np.zeros(0, int)
    offs = np.cumsum([len(c) for c in cells]) if cells else np.zeros(0, int)
    npolys = len(cells) if kind == "Polys" else 0
    nlines = len(cells) if kind == "Lines" else 0
    with open(path, "w") as f:
        f.write('<?xml version="1.0"?>\n')
        f.write('<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n<PolyData>\n')
        f.write(f'<Piece NumberOfPoints="{len(points)}" NumberOfVerts="0" NumberOfLines="{nlines}" '
                f'NumberOfStrips="0" NumberOfPolys="{npolys}">\n')
        f.write('<Points>\n<DataArray type="Float64" NumberOfComponents="3" format="ascii">\n')
        f.write(_fmt(points, "Float64") + "\n</DataArray>\n</Points>\n")
        f.write(f"<{kind}>\n")
        f.write('<DataArray type="Int32" Name="connectivity" format="ascii">\n' + _fmt(conn, "Int32") + "\n</DataArray>\n")
        f.write('<DataArray type="Int32" Name="offsets" format="ascii">\n' + _fmt(offs, "Int32") + "\n</DataArray>\n")
        f.write(f"</{kind}>\n<CellData>\n")
        for name, typ, ncomp, values in cell_data:
            f.write(f'<DataArray type="{typ}" Name="{name}" NumberOfComponents="{ncomp}" format="ascii">\n')
            f.write(_fmt(values, typ) + "\n</DataArray>\n")
        f.write("</CellData>\n</Piece>\n</PolyData>\n</VTKFile>\n")
