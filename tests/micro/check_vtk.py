#!/usr/bin/python3
"""Reads the VTK files written by write_vtk_sample back with VTK's own XML reader (ctest, tests/CMakeLists.txt)
and compares them with expected.json: counts, every array's name, type, components and values, the contact
lines' end points, the wall boxes' corners, closure and orientation, and the .pvd collection.

    check_vtk.py DIR      exits 0 when all agree, 1 with the first disagreement, 77 (skip) without vtk
"""

import json
import math
import os
import sys
import xml.etree.ElementTree as ET

SKIP = 77
REL = 1e-12


class Mismatch(Exception):
    pass


def require(ok, what):
    if not ok:
        raise Mismatch(what)


def close(a, b, scale=0.0):
    return a == b or abs(a - b) <= REL * max(abs(a), abs(b), scale)


def read(vtk, path):
    require(os.path.isfile(path), f"{path}: missing")
    errors = []
    reader = vtk.vtkXMLPolyDataReader()
    for event in ("ErrorEvent", "WarningEvent"):
        reader.AddObserver(event, lambda obj, ev: errors.append(ev))
    require(reader.CanReadFile(path), f"{path}: vtkXMLPolyDataReader cannot read it")
    reader.SetFileName(path)
    reader.Update()
    require(not errors and reader.GetErrorCode() == 0, f"{path}: the reader reported {errors or reader.GetErrorCode()}")
    return reader.GetOutput()


VTK_TYPES = {"Float64": "VTK_DOUBLE", "Int32": "VTK_INT", "UInt8": "VTK_UNSIGNED_CHAR"}


def check_array(vtk, where, data, name, spec, tuples):
    a = data.GetArray(name)
    require(a is not None, f"{where}: no array '{name}'")
    require(a.GetDataType() == getattr(vtk, VTK_TYPES[spec["type"]]),
            f"{where} '{name}': type {a.GetDataTypeAsString()}, expected {spec['type']}")
    require(a.GetNumberOfComponents() == spec["components"],
            f"{where} '{name}': {a.GetNumberOfComponents()} components, expected {spec['components']}")
    require(a.GetNumberOfTuples() == tuples, f"{where} '{name}': {a.GetNumberOfTuples()} tuples, expected {tuples}")
    values = spec["values"]
    require(len(values) == tuples * spec["components"], f"expected.json '{name}': wrong length")
    for k, want in enumerate(values):
        got = a.GetValue(k)
        require(close(got, want), f"{where} '{name}'[{k}] = {got!r}, expected {want!r}")
    return [a.GetValue(k) for k in range(len(values))]


def check_names(where, data, expected):
    names = sorted(data.GetArrayName(k) for k in range(data.GetNumberOfArrays()))
    require(names == sorted(expected), f"{where}: arrays {names}, expected {sorted(expected)}")


def check_field_data(vtk, where, poly, exp):
    fd = poly.GetFieldData()
    check_names(f"{where} FieldData", fd, ["TIME", "TimeValue", "shear_displacement"])
    for name, key in (("TIME", "time"), ("TimeValue", "time"), ("shear_displacement", "shear_displacement")):
        check_array(vtk, f"{where} FieldData", fd, name, {"type": "Float64", "components": 1, "values": [exp[key]]}, 1)


def point(poly, k):
    return list(poly.GetPoint(k))


def norm(v):
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


def check_particles(vtk, d, exp):
    e = exp["particles"]
    path = os.path.join(d, e["file"])
    poly = read(vtk, path)
    n = e["count"]
    require(poly.GetNumberOfPoints() == n, f"{path}: {poly.GetNumberOfPoints()} points, expected {n}")
    require(poly.GetNumberOfVerts() == n and poly.GetNumberOfCells() == n,
            f"{path}: {poly.GetNumberOfVerts()} verts / {poly.GetNumberOfCells()} cells, expected {n}")
    for k in range(n):
        require(poly.GetCellType(k) == vtk.VTK_VERTEX, f"{path}: cell {k} is not a vertex")
        ids = vtk.vtkIdList()
        poly.GetCellPoints(k, ids)
        require(ids.GetNumberOfIds() == 1 and ids.GetId(0) == k, f"{path}: vertex {k} is not on point {k}")
        for c in range(3):
            require(close(point(poly, k)[c], e["points"][k][c]), f"{path}: point {k} = {point(poly, k)}")
    pd = poly.GetPointData()
    check_names(f"{path} PointData", pd, e["point_data"])
    got = {name: check_array(vtk, f"{path} PointData", pd, name, spec, n) for name, spec in e["point_data"].items()}
    # The derived arrays against their definitions, not only against what the writer's caller computed.
    for k in range(n):
        require(close(got["rotation_angle"][k], norm(got["rotation"][3 * k:3 * k + 3])), f"{path}: rotation_angle[{k}]")
        require(close(got["speed"][k], norm(got["velocity"][3 * k:3 * k + 3])), f"{path}: speed[{k}]")
    ends = exp["contacts"]["cell_data"]
    for k in range(n):
        touching = ends["particle_i"]["values"].count(k) + ends["particle_j"]["values"].count(k)
        require(got["coordination"][k] == touching, f"{path}: coordination[{k}] = {got['coordination'][k]}, "
                f"the contacts give {touching}")
    check_field_data(vtk, path, poly, exp)
    print(f"{e['file']}: {n} particles, {len(e['point_data'])} point arrays, field data agree")


def check_contacts(vtk, d, exp):
    e = exp["contacts"]
    path = os.path.join(d, e["file"])
    poly = read(vtk, path)
    m = e["count"]
    require(poly.GetNumberOfPoints() == 2 * m, f"{path}: {poly.GetNumberOfPoints()} points, expected {2 * m}")
    require(poly.GetNumberOfLines() == m and poly.GetNumberOfCells() == m,
            f"{path}: {poly.GetNumberOfLines()} lines / {poly.GetNumberOfCells()} cells, expected {m}")
    for k in range(m):
        require(poly.GetCellType(k) == vtk.VTK_LINE, f"{path}: cell {k} is not a line")
        ids = vtk.vtkIdList()
        poly.GetCellPoints(k, ids)
        require(ids.GetNumberOfIds() == 2, f"{path}: line {k} has {ids.GetNumberOfIds()} points")
        for end, key in ((0, "point_i"), (1, "point_j")):
            p = point(poly, ids.GetId(end))
            require(all(close(p[c], e[key][k][c]) for c in range(3)), f"{path}: line {k} end {end} at {p}, "
                    f"expected {key} {e[key][k]}")
    cd = poly.GetCellData()
    check_names(f"{path} CellData", cd, e["cell_data"])
    got = {name: check_array(vtk, f"{path} CellData", cd, name, spec, m) for name, spec in e["cell_data"].items()}
    for k in range(m):
        fn, ft = got["normal_force"][3 * k:3 * k + 3], got["tangential_force"][3 * k:3 * k + 3]
        require(close(got["normal_force_magnitude"][k], norm(fn)), f"{path}: normal_force_magnitude[{k}]")
        require(close(got["tangential_force_magnitude"][k], norm(ft)), f"{path}: tangential_force_magnitude[{k}]")
        require(close(got["force_magnitude"][k], norm([fn[c] + ft[c] for c in range(3)])), f"{path}: force_magnitude[{k}]")
    require(any(j < 0 for j in got["particle_j"]) and any(got["sliding"]), f"{path}: the sample lacks a wall or a "
            "sliding contact")
    check_field_data(vtk, path, poly, exp)

    empty = os.path.join(d, e["empty_file"])
    poly = read(vtk, empty)
    require(poly.GetNumberOfPoints() == 0 and poly.GetNumberOfCells() == 0, f"{empty}: not empty")
    check_names(f"{empty} CellData", poly.GetCellData(), e["cell_data"])
    for name in e["cell_data"]:
        require(poly.GetCellData().GetArray(name).GetNumberOfTuples() == 0, f"{empty}: '{name}' not empty")
    check_field_data(vtk, empty, poly, exp)
    print(f"{e['file']}: {m} contact lines, end points and {len(e['cell_data'])} cell arrays agree; "
          f"{e['empty_file']}: valid and empty")


def corners(w):
    out = []
    for c in (0, 1):
        for b in (0, 1):
            for a in (0, 1):
                su = w["half_u"] if a else -w["half_u"]
                sv = w["half_v"] if b else -w["half_v"]
                sn = -w["thickness"] if c else 0.0
                out.append([w["center"][i] + su * w["u"][i] + sv * w["v"][i] + sn * w["n"][i] for i in range(3)])
    return out


def check_walls(vtk, d, exp):
    e = exp["walls"]
    path = os.path.join(d, e["file"])
    poly = read(vtk, path)
    boxes = e["boxes"]
    nw = len(boxes)
    require(poly.GetNumberOfPoints() == 8 * nw, f"{path}: {poly.GetNumberOfPoints()} points, expected {8 * nw}")
    require(poly.GetNumberOfPolys() == 6 * nw and poly.GetNumberOfCells() == 6 * nw,
            f"{path}: {poly.GetNumberOfPolys()} polygons / {poly.GetNumberOfCells()} cells, expected {6 * nw}")
    cd = poly.GetCellData()
    check_names(f"{path} CellData", cd, ["wall"])
    wall = check_array(vtk, f"{path} CellData", cd, "wall",
                       {"type": "Int32", "components": 1, "values": [k // 6 for k in range(6 * nw)]}, 6 * nw)
    for k, w in enumerate(boxes):
        scale = norm(w["center"]) + w["half_u"] + w["half_v"] + w["thickness"]
        faces = []
        for cell in range(6 * nw):
            if wall[cell] != k:
                continue
            require(poly.GetCellType(cell) == vtk.VTK_QUAD, f"{path}: cell {cell} is not a quad")
            ids = vtk.vtkIdList()
            poly.GetCellPoints(cell, ids)
            faces.append([ids.GetId(i) for i in range(ids.GetNumberOfIds())])
        used = sorted({i for f in faces for i in f})
        require(len(used) == 8, f"{path}: wall {k} uses {len(used)} points, expected 8")
        want = corners(w)
        for i in used:
            p = point(poly, i)
            match = [c for c in want if all(close(p[x], c[x], scale) for x in range(3))]
            require(len(match) == 1, f"{path}: wall {k} point {i} at {p} is not one of its corners {want}")
            want.remove(match[0])
        # Closed and consistently oriented: each directed edge once, and its reverse once.
        directed = [(f[i], f[(i + 1) % 4]) for f in faces for i in range(4)]
        require(len(set(directed)) == 24 and all((b, a) in set(directed) for a, b in directed),
                f"{path}: wall {k} is not a closed, consistently oriented box")
        # Outward normals: the divergence theorem gives + the volume, not - the volume.
        vol = 0.0
        for f in faces:
            p = [point(poly, i) for i in f]
            for t in (1, 2):
                a, b, c = p[0], p[t], p[t + 1]
                vol += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                        a[2] * (b[0] * c[1] - b[1] * c[0])) / 6.0
        box = 4.0 * w["half_u"] * w["half_v"] * w["thickness"]
        require(abs(vol - box) <= 1e-9 * box, f"{path}: wall {k} encloses {vol}, expected +{box} (outward faces)")
    fe = vtk.vtkFeatureEdges()
    fe.SetInputData(poly)
    fe.BoundaryEdgesOn()
    fe.NonManifoldEdgesOn()
    fe.FeatureEdgesOff()
    fe.ManifoldEdgesOff()
    fe.Update()
    require(fe.GetOutput().GetNumberOfCells() == 0,
            f"{path}: vtkFeatureEdges finds {fe.GetOutput().GetNumberOfCells()} boundary or non-manifold edges")
    check_field_data(vtk, path, poly, exp)
    print(f"{e['file']}: {nw} closed outward boxes, corners agree, no boundary edges")


def check_pvd(vtk, d, exp):
    e = exp["pvd"]
    path = os.path.join(d, e["file"])
    root = ET.parse(path).getroot()
    require(root.tag == "VTKFile" and root.get("type") == "Collection", f"{path}: not a VTK collection")
    sets = root.findall("./Collection/DataSet")
    require(len(sets) == len(e["entries"]), f"{path}: {len(sets)} datasets, expected {len(e['entries'])}")
    for s, want in zip(sets, e["entries"]):
        got = (float(s.get("timestep")), int(s.get("part")), s.get("file"), s.get("name"))
        require(got == (want["timestep"], want["part"], want["file"], want["name"]), f"{path}: {got}, expected {want}")
        poly = read(vtk, os.path.join(d, s.get("file")))
        require(poly.GetNumberOfPoints() > 0, f"{path}: {s.get('file')} has no points")
    print(f"{e['file']}: {len(sets)} datasets, all present and readable")


def check_big(vtk, d, exp):
    e = exp["big"]
    path = os.path.join(d, e["file"])
    n = e["count"]
    # Appended block: per particle 7 scalars and 3 vectors (Float64), coordination (Int32), the point, and
    # the vertex connectivity and offset (Int64); each array and the 3 field values carry a UInt64 count.
    arrays = 11 + 1 + 2
    blob = n * (7 * 8 + 3 * 24 + 4 + 24 + 8 + 8) + 8 * arrays + 3 * 16
    size = os.path.getsize(path)
    require(blob < size < blob + 5000, f"{path}: {size} bytes, expected the {blob}-byte block plus the XML")
    poly = read(vtk, path)
    require(poly.GetNumberOfPoints() == n and poly.GetNumberOfVerts() == n, f"{path}: wrong counts")
    pd = poly.GetPointData()
    for k in (0, 1, n // 2, n - 1):
        x = float(k)
        require(point(poly, k) == [1e-4 * x, 2e-4 * x, 3e-4 * x], f"{path}: point {k} = {point(poly, k)}")
        require(pd.GetArray("radius").GetValue(k) == 1e-3 + 1e-9 * x, f"{path}: radius[{k}]")
        require(pd.GetArray("coordination").GetValue(k) == k % 13, f"{path}: coordination[{k}]")
        require(pd.GetArray("speed").GetValue(k) == math.sqrt(x * x + x * x + 0.25 * x * x), f"{path}: speed[{k}]")
    print(f"{e['file']}: {n} particles, {size} bytes ({size - blob} of XML)")


def main(d):
    try:
        import vtk
    except ImportError as e:
        print(f"skipped: {sys.executable} cannot import vtk ({e}; Debian: apt-get install python3-vtk9)")
        return SKIP
    with open(os.path.join(d, "expected.json")) as f:
        exp = json.load(f)
    try:
        check_particles(vtk, d, exp)
        check_contacts(vtk, d, exp)
        check_walls(vtk, d, exp)
        check_pvd(vtk, d, exp)
        check_big(vtk, d, exp)
        left = [name for name in os.listdir(d) if name.endswith(".part")]
        require(not left, f"{d}: .part files left behind: {left}")
    except Mismatch as m:
        print(f"FAILED: {m}", file=sys.stderr)
        return 1
    print(f"all VTK files read back by VTK {vtk.vtkVersion.GetVTKVersion()} agree with expected.json")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1]))
