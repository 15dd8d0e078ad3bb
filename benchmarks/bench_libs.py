"""Our engine's Loop and Butterfly against libigl and VTK, on the same meshes.

The libraries run in a separate virtual environment and process
(``benchmarks/requirements-libs.txt``), so they never share a process with
Blender's bpy module.  ``bash benchmarks/run_libs.sh`` sets it up and runs:

* this script in the bpy venv with ``--ours``: our engine alone, arrays in and
  arrays out, positions *and* normals (the default LINEAR normals from the
  base mesh, blend weights ALL); Loop both on its limit surface (the default)
  and without it (the refinement, the positions the libraries compute);
* this script in the libraries' venv with ``--libs``: ``igl.loop``
  (positions only), VTK's ``vtkLoopSubdivisionFilter`` and
  ``vtkButterflySubdivisionFilter`` (positions only).

Each prints one line per (tool, mesh, levels) with the median of
``--repeats`` runs; ``run_libs.sh`` prints them as one table.  Meshes: the
triangulated ``spot_quadrangulated.obj`` (5,856 triangles) and
``hand_lowres.obj`` (1,602 triangles, open), from ``tests/data``.
"""

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "tests", "data")
CASES = [("spot", 2), ("spot", 3), ("spot", 4), ("hand", 3), ("hand", 4)]


def triangles(name):
    """(V, 3) positions and (T, 3) triangles (polygons split as fans)."""
    sys.path.insert(0, os.path.join(ROOT, "tools"))
    from objfile import read_obj
    path = os.path.join(DATA, "spot_quadrangulated.obj" if name == "spot" else "hand_lowres.obj")
    p, cv, fo = read_obj(path)
    tris = [[cv[a], cv[k], cv[k + 1]] for a, b in zip(fo[:-1], fo[1:]) for k in range(a + 1, b - 1)]
    return p, np.array(tris, dtype=np.int64)


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def ours(repeats):
    sys.path.insert(0, ROOT)
    from ops_subdiv import subdivide
    for name, levels in CASES:
        v, f = triangles(name)
        cv, fo = f.ravel(), np.arange(0, f.size + 1, 3)
        # Loop on the limit surface (the default) and Loop's refinement, the positions
        # igl.loop and VTK compute; Butterfly interpolates (no limit step)
        for scheme, limit, label in (("LOOP", True, "ours loop (+normals, limit)"),
                                     ("LOOP", False, "ours loop (+normals, refined)"),
                                     ("BUTTERFLY", True, "ours butterfly (+normals)")):
            t, r = median_time(lambda: subdivide(v, cv, fo, scheme=scheme, levels=levels,
                                                 use_limit_surface=limit), repeats)
            yield dict(tool=label, mesh=name, levels=levels, faces=int(r.n_faces), seconds=t)


def vtk_polydata(v, f):
    import vtk
    from vtk.util import numpy_support
    points = vtk.vtkPoints()
    points.SetData(numpy_support.numpy_to_vtk(v, deep=True))
    cells = vtk.vtkCellArray()
    conn = numpy_support.numpy_to_vtkIdTypeArray(f.ravel().astype(np.int64), deep=True)
    cells.SetData(3, conn)
    poly = vtk.vtkPolyData()
    poly.SetPoints(points)
    poly.SetPolys(cells)
    return poly


def libs(repeats):
    import igl
    import vtk
    for name, levels in CASES:
        v, f = triangles(name)
        t, (nv, nf) = median_time(lambda: igl.loop(v, f, levels), repeats)
        yield dict(tool="igl.loop", mesh=name, levels=levels, faces=int(nf.shape[0]), seconds=t)
        poly = vtk_polydata(v, f)
        for label, cls in (("vtk loop", vtk.vtkLoopSubdivisionFilter),
                           ("vtk butterfly", vtk.vtkButterflySubdivisionFilter)):
            def run():
                flt = cls()
                flt.SetInputData(poly)
                flt.SetNumberOfSubdivisions(levels)
                flt.Update()
                return flt.GetOutput()
            t, out = median_time(run, repeats)
            yield dict(tool=label, mesh=name, levels=levels, faces=int(out.GetNumberOfPolys()),
                       seconds=t)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    which = ap.add_mutually_exclusive_group(required=True)
    which.add_argument("--ours", action="store_true")
    which.add_argument("--libs", action="store_true")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    for row in (ours if args.ours else libs)(args.repeats):
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
