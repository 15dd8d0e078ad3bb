"""Every sanctioned Python way to store custom normals, timed (Blender 4.2 - 4.4 above all).

Blender 4.2 - 4.4 keep custom normals only in the compressed corner layer that
``Mesh.normals_split_custom_set_from_vertices`` (one normal per vertex) and
``Mesh.normals_split_custom_set`` (one per face corner) fill; there is no
attribute, no BMesh setter and no Geometry Nodes "Set Mesh Normal" node before
4.5.  What a caller can choose is the Python object it passes (an (n, 3)
numpy array, a list of tuples or lists, ...), and what it does around the call
(``mesh.update``, clearing).  This script times each on a smooth Suzanne
subdivided by Blender's own modifier (126k and 504k faces), with custom
normals that are not Blender's own (its vertex normals, perturbed).

Runs in the bpy module and in Blender::

    .venv-42/bin/python benchmarks/bench_custom_normals.py [--sizes 126k,504k] [--repeats 5]
    blender -b --factory-startup --python benchmarks/bench_custom_normals.py -- --sizes 504k

Every call gets a fresh copy of the mesh, prepared as ``mesh_io.write_mesh``
leaves it before its normals: geometry updated (``mesh.update()``), Blender's
vertex normals read.  *convert* is the time to make the argument from the
float32 (V, 3) or (C, 3) array the engine gives; *call* the function itself.
*parse* is the same call with one normal too few: Blender converts the whole
argument, then refuses it before any work, so it is the cost of the argument
conversion inside Blender.  The read-back corner normals of every method are
compared with those of the first (bit for bit), and with the normals asked for
(the largest angle: the corner layer's quantisation).  Prints numbers only; the
median and the best of ``--repeats`` runs.
"""

import argparse
import gc
import os
import statistics
import sys
import time

import bpy
import numpy as np

SIZES = {"126k": 4, "504k": 5, "2M": 6}


def subdivided_suzanne(levels):
    """Suzanne through Blender's Subdivision Surface modifier, applied, all faces smooth."""
    bpy.ops.mesh.primitive_monkey_add()
    obj = bpy.context.object
    mod = obj.modifiers.new("subsurf", 'SUBSURF')
    mod.levels = levels
    mesh = bpy.data.meshes.new_from_object(obj.evaluated_get(bpy.context.evaluated_depsgraph_get()))
    old = obj.data
    bpy.data.objects.remove(obj)
    bpy.data.meshes.remove(old)
    mesh.shade_smooth()
    return mesh


def read(collection, prop, count, width=3):
    values = np.empty(count * width, np.float32)
    collection.foreach_get(prop, values)
    return values.reshape(count, width)


def wanted_normals(mesh):
    """Unit normals near Blender's own: its vertex normals, turned by up to a few degrees."""
    vn = read(mesh.vertex_normals, "vector", len(mesh.vertices)).astype(np.float64)
    rng = np.random.default_rng(18)
    n = vn + rng.normal(scale=0.05, size=vn.shape)
    n /= np.linalg.norm(n, axis=1)[:, None]
    return np.ascontiguousarray(n, dtype=np.float32)


def corner_verts(mesh):
    cv = np.empty(len(mesh.loops), np.int32)
    mesh.attributes[".corner_vert"].data.foreach_get("value", cv)
    return cv


def fresh(base):
    """A copy of the mesh as write_mesh has it before the normals."""
    mesh = base.copy()
    mesh.update()
    read(mesh.vertex_normals, "vector", len(mesh.vertices))
    return mesh


def timed(fn):
    start = time.perf_counter()
    value = fn()
    return time.perf_counter() - start, value


def paused(make):
    """``make()`` with the cyclic garbage collector paused (as compat._as_lists does)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        return make()
    finally:
        if enabled:
            gc.enable()


def methods(vertex, corner, attribute_normals):
    """(name, function name, convert()) for every argument form; convert makes the argument."""
    out = [
        ("from_vertices, (V,3) float32 ndarray", "from_vertices", lambda: vertex),
        ("from_vertices, (V,3) float64 ndarray", "from_vertices",
         lambda: vertex.astype(np.float64)),
        ("from_vertices, ndarray.tolist() (lists)", "from_vertices", lambda: vertex.tolist()),
        ("from_vertices, ndarray.tolist(), collector paused (compat.py)", "from_vertices",
         lambda: paused(vertex.tolist)),
        ("from_vertices, list of tuples (map tuple)", "from_vertices",
         lambda: list(map(tuple, vertex.tolist()))),
        ("from_vertices, list of tuples (zip columns)", "from_vertices",
         lambda: list(zip(*vertex.T.tolist()))),
        ("from_vertices, flat float32 ndarray", "from_vertices", lambda: vertex.ravel()),
        ("from_vertices, memoryview (V,3)", "from_vertices", lambda: memoryview(vertex)),
        ("corners, (C,3) float32 ndarray", "corners", lambda: corner()),
        ("corners, (C,3) float64 ndarray", "corners", lambda: corner().astype(np.float64)),
        ("corners, list of tuples (zip columns)", "corners",
         lambda: list(zip(*corner().T.tolist()))),
        ("corners, ndarray.tolist() (lists)", "corners", lambda: corner().tolist()),
        ("corners, ndarray.tolist(), collector paused (compat.py)", "corners",
         lambda: paused(corner().tolist)),
    ]
    if attribute_normals:
        out.append(("4.5+: custom_normal POINT attribute, foreach_set", "attribute",
                    lambda: vertex.ravel()))
    return out


def call(mesh, kind, argument):
    if kind == "from_vertices":
        mesh.normals_split_custom_set_from_vertices(argument)
    elif kind == "corners":
        mesh.normals_split_custom_set(argument)
    else:
        attribute = mesh.attributes.new("custom_normal", 'FLOAT_VECTOR', 'POINT')
        attribute.data.foreach_set("vector", argument)


def short(argument):
    """The argument with one normal too few (the same type)."""
    if isinstance(argument, memoryview):
        return memoryview(np.asarray(argument)[:-1])
    return argument[:-1]


def parse_time(mesh, kind, argument):
    """The time of a call that Blender refuses after converting the argument (its
    report of the wrong count, printed by Blender, goes to /dev/null)."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        start = time.perf_counter()
        try:
            call(mesh, kind, argument)
        except (TypeError, ValueError, RuntimeError):
            pass
        return time.perf_counter() - start
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def angle_deg(a, b):
    a = a / np.linalg.norm(a, axis=1)[:, None]
    b = b / np.linalg.norm(b, axis=1)[:, None]
    return float(np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1.0, 1.0))).max())


def attribute_custom_normals():
    probe = bpy.data.meshes.new("probe")
    probe.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    probe.attributes.new("custom_normal", 'FLOAT_VECTOR', 'POINT')
    found = bool(probe.has_custom_normals)
    bpy.data.meshes.remove(probe)
    return found


def bench_size(label, levels, repeats):
    base = subdivided_suzanne(levels)
    n_faces, n_verts, n_corners = len(base.polygons), len(base.vertices), len(base.loops)
    vertex = wanted_normals(base)
    cv = corner_verts(base)
    wanted_corners = vertex[cv]
    attribute_normals = attribute_custom_normals()
    print(f"\n{label}: Suzanne level {levels}, {n_faces:,} faces, {n_verts:,} vertices, "
          f"{n_corners:,} corners")
    print("| method | convert (s) | parse (s) | call (s) | convert + call (s) | best | "
          "read-back vs first | max angle to asked (deg) |")
    print("|---|---|---|---|---|---|---|---|")
    reference = None
    for name, kind, convert in methods(vertex, lambda: vertex[cv], attribute_normals):
        converts, parses, calls, totals = [], [], [], []
        failure = None
        readback = None
        for _ in range(repeats):
            mesh = fresh(base)
            try:
                t_convert, argument = timed(convert)
                if kind != "attribute":
                    parses.append(parse_time(mesh, kind, short(argument)))
                t_call, _ = timed(lambda: call(mesh, kind, argument))
                mesh.update()
                readback = read(mesh.corner_normals, "vector", n_corners)
            except (TypeError, ValueError, RuntimeError) as error:
                failure = f"{type(error).__name__}: {str(error).splitlines()[0][:90]}"
                break
            finally:
                bpy.data.meshes.remove(mesh)
            converts.append(t_convert)
            calls.append(t_call)
            totals.append(t_convert + t_call)
        if failure is not None:
            print(f"| {name} | refused: {failure} | | | | | | |")
            continue
        if reference is None:
            reference = readback
            same = "(reference)"
        else:
            same = ("bit-identical" if readback.tobytes() == reference.tobytes()
                    else f"differs, max {angle_deg(readback, reference):.4f} deg")
        med = statistics.median
        parse = f"{med(parses):.3f}" if parses else "-"
        print(f"| {name} | {med(converts):.3f} | {parse} | {med(calls):.3f} | {med(totals):.3f} | "
              f"{min(totals):.3f} | {same} | {angle_deg(readback, wanted_corners):.3f} |")
    surroundings(base, vertex, repeats)
    bpy.data.meshes.remove(base)


def surroundings(base, vertex, repeats):
    """What goes with the call: updates, a second set, clearing, the first read-back."""
    rows = {k: [] for k in ("mesh.copy() + mesh.update() (geometry changed)",
                            "reading vertex_normals after the update",
                            "mesh.update() after setting custom normals",
                            "first corner_normals read after setting",
                            "a second set on a mesh that has custom normals (re-run)",
                            "clearing: bpy.ops.mesh.customdata_custom_splitnormals_clear",
                            "has_custom_normals (after the clear)")}
    for _ in range(repeats):
        t0 = time.perf_counter()
        mesh = base.copy()
        mesh.update()
        t1 = time.perf_counter()
        read(mesh.vertex_normals, "vector", len(mesh.vertices))
        t2 = time.perf_counter()
        mesh.normals_split_custom_set_from_vertices(vertex)
        t3 = time.perf_counter()
        mesh.update()
        t4 = time.perf_counter()
        read(mesh.corner_normals, "vector", len(mesh.loops))
        t5 = time.perf_counter()
        mesh.normals_split_custom_set_from_vertices(vertex[::-1].copy())
        t6 = time.perf_counter()
        rows["mesh.copy() + mesh.update() (geometry changed)"].append(t1 - t0)
        rows["reading vertex_normals after the update"].append(t2 - t1)
        rows["mesh.update() after setting custom normals"].append(t4 - t3)
        rows["first corner_normals read after setting"].append(t5 - t4)
        rows["a second set on a mesh that has custom normals (re-run)"].append(t6 - t5)
        holder = bpy.data.objects.new("clear", mesh)
        bpy.context.scene.collection.objects.link(holder)
        with bpy.context.temp_override(object=holder, active_object=holder,
                                       selected_objects=[holder]):
            t7 = time.perf_counter()
            bpy.ops.mesh.customdata_custom_splitnormals_clear()
            t8 = time.perf_counter()
        rows["clearing: bpy.ops.mesh.customdata_custom_splitnormals_clear"].append(t8 - t7)
        t9 = time.perf_counter()
        cleared = mesh.has_custom_normals
        rows["has_custom_normals (after the clear)"].append(time.perf_counter() - t9)
        bpy.data.objects.remove(holder)
        bpy.data.meshes.remove(mesh)
    print(f"\n| around the call | median (s) | best (s) |\n|---|---|---|")
    for name, values in rows.items():
        print(f"| {name} | {statistics.median(values):.3f} | {min(values):.3f} |")
    print(f"| (after the clear, has_custom_normals = {cleared}) | | |")
    print("| Mesh.use_auto_smooth | " + ("exists" if hasattr(base, "use_auto_smooth")
                                       else "gone (4.1+): nothing to set") + " | |")


def main(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="126k,504k", help="comma-separated: 126k, 504k, 2M")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    print(f"Blender {bpy.app.version_string}, numpy {np.__version__}; median and best of "
          f"{args.repeats} runs")
    rna = bpy.types.Mesh.bl_rna
    print("Mesh functions and properties with 'normal' or 'smooth' in their name: " + ", ".join(
        sorted(m for m in list(rna.functions.keys()) + list(rna.properties.keys())
               if "normal" in m or "smooth" in m)))
    for size in args.sizes.split(","):
        bench_size(size, SIZES[size], max(1, args.repeats))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
