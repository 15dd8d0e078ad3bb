"""Our operator against Blender's own Subdivision Surface modifier, side by side.

Runs in the bpy module (``.venv/bin/python benchmarks/bench_blender.py``) and in
Blender (``blender -b --factory-startup --python benchmarks/bench_blender.py --``).
For every case (scheme, mesh, levels) it times, interleaved and repeated
(median of ``--repeats``, at least 5):

* ``ours``: the operator end to end (read the mesh, subdivide positions,
  normals and blend weights, write the mesh and its custom normals), with
  the result cache cleared so every run does the full work;
* ``redo blend``: the same operator run again on the restored input with
  another ``blend_factor`` (what the redo panel does; cached normals are
  reblended);
* ``deformed``: the operator on the same faces with moved vertices (the plan
  of stencil tables is reused);
* ``live blend`` and ``live deformed``: the same two changes on an object that
  was already subdivided (it has a cage): what Live, Apply again and a
  pipeline's per-frame re-run do.  Only what changed is written (normals; or
  positions, data and normals).  The first blend change reads Blender's surface
  normals, which the default blend does not need; ``blend again`` is a second
  change, which reuses them; ``per frame`` is the median of three more re-runs
  of a cage that keeps moving (an animation played back or rendered);
* Blender's Catmull-Clark subsurf on the same input and levels: evaluating a
  new modifier with the default limit surface (``limit``), with uniform
  refinement (``uniform``, the positions we compute), and ``modifier_apply``
  (``apply``).

It also prints the engine's time per phase (``topology`` = clean-up, the input's
connectivity and every level's split; ``stencils`` = the scheme's masks as tables;
``limit_stencils`` = the limit masks of the finest level, one more table (built
with the plan, as ``use_limit_surface`` is on by default); ``positions``;
``normals`` = base and subdivided normals; ``limit`` = positions and normals
through the limit table (0 for Butterfly, which interpolates); ``blend``) and the Blender side's (``read``; ``build_output`` = UV maps and
arrays in Blender's dtypes; ``write`` = the mesh, Blender's surface normals,
the final blend and the custom normals), and the peak memory numpy allocated
during a run (tracemalloc, in two separate runs: a one-shot run, ``keep_cage=False``,
whose result is final, and one that keeps its result for re-runs, the operator's
default) next to the size of the output mesh's arrays.

``--threads N`` caps the engine's threads (the add-on's "Threads" preference;
default 0, every core); the header line says how many it used.
``--phase-repeats K`` makes the phase table the median of K runs, phase by
phase.  ``--first ours,limit`` times only the first run of each, in this order,
in a process that has run nothing yet (start one process per order and per
thread count).
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
import tracemalloc

import bpy
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "tests", "data")

#: (scheme, mesh, levels): outputs of about 100k, 500k and 2M faces.
CASES = {
    "100k": [("CATMULL_CLARK", "suzanne", 4), ("LOOP", "spot", 2), ("BUTTERFLY", "spot", 2)],
    "500k": [("CATMULL_CLARK", "suzanne", 5), ("LOOP", "spot", 3), ("BUTTERFLY", "spot", 3)],
    "2M": [("CATMULL_CLARK", "suzanne", 6), ("LOOP", "spot", 4), ("BUTTERFLY", "spot", 4)],
}


def import_addon():
    """This checkout as the package ``subdivision_shading``, registered."""
    folder = tempfile.mkdtemp(prefix="subdivision_shading_bench_")
    os.symlink(ROOT, os.path.join(folder, "subdivision_shading"))
    sys.path.insert(0, folder)
    import subdivision_shading
    subdivision_shading.register()
    return subdivision_shading


def load_mesh(name):
    """A fresh mesh datablock: Blender's Suzanne, or spot_quadrangulated.obj triangulated
    by Blender (the operator would triangulate it the same way)."""
    if name == "suzanne":
        bpy.ops.mesh.primitive_monkey_add()
        obj = bpy.context.object
        mesh = obj.data
        bpy.data.objects.remove(obj)
        return mesh
    sys.path.insert(0, os.path.join(ROOT, "tools"))
    from objfile import read_obj
    p, cv, fo = read_obj(os.path.join(DATA, "spot_quadrangulated.obj"))
    quads = cv.reshape(-1, 4)  # all quads: split each along its 0-2 diagonal
    tris = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    mesh = bpy.data.meshes.new("spot")
    mesh.from_pydata(p.tolist(), [], tris.tolist())
    return mesh


def new_object(mesh, name):
    obj = bpy.data.objects.new(name, mesh.copy())
    bpy.context.scene.collection.objects.link(obj)
    for other in bpy.context.selected_objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj


def drop(obj):
    """Remove the object, its mesh and its cage (the operator keeps one)."""
    mesh = obj.data
    settings = getattr(obj, "subdivision_shading", None)
    cage = settings.cage if settings is not None else None
    bpy.data.objects.remove(obj)
    if mesh.users == 0:
        bpy.data.meshes.remove(mesh)
    if cage is not None:
        bpy.data.meshes.remove(cage)


def timed(fn):
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def run_ours(addon, base, scheme, levels, blend_factor=1.0, clear=True, moved=None):
    obj = new_object(base, "ours")
    if moved is not None:
        obj.data.attributes["position"].data.foreach_set("vector", moved)
        obj.data.update()
    if clear:
        addon.run.RESULTS.clear()
    t = timed(lambda: bpy.ops.object.subdivision_shading(
        scheme=scheme, levels=levels, blend_factor=blend_factor))
    faces = len(obj.data.polygons)
    drop(obj)
    return t, faces


def run_live(addon, base, scheme, levels, moved=None, again=False):
    """Subdivide once, then time a re-run from the cage: another blend factor, or
    (``moved``) the cage's vertices moved.  With ``again``, time a second blend
    change instead of the first (the first computes the surface normals that the
    default blend did not need; later ones reuse them); with ``again`` and
    ``moved``, the median of three more frames of a moving cage."""
    obj = new_object(base, "live")
    addon.run.RESULTS.clear()
    bpy.ops.object.subdivision_shading(scheme=scheme, levels=levels)
    blend_factor = 1.0
    if moved is not None:
        cage = obj.subdivision_shading.cage
        cage.attributes["position"].data.foreach_set("vector", moved)
        cage.update()
    else:
        blend_factor = 0.5
        if again:
            bpy.ops.object.subdivision_shading(scheme=scheme, levels=levels, blend_factor=0.7)
    def run():
        bpy.ops.object.subdivision_shading(scheme=scheme, levels=levels,
                                           blend_factor=blend_factor)
    t = timed(run)
    if moved is not None and again:
        frames = []
        for k in range(1, 4):
            cage.attributes["position"].data.foreach_set("vector", moved * np.float32(1.0 + 0.01 * k))
            cage.update()
            frames.append(timed(run))
        t = statistics.median(frames)
    drop(obj)
    return t


def run_blender(base, levels, mode):
    obj = new_object(base, "theirs")
    mod = obj.modifiers.new("subsurf", "SUBSURF")
    mod.levels = levels
    mod.use_limit_surface = mode == "limit"

    def evaluate():
        if mode == "apply":
            bpy.ops.object.modifier_apply(modifier=mod.name)
            return
        evaluated = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
        evaluated.to_mesh()
        evaluated.to_mesh_clear()
    t = timed(evaluate)
    drop(obj)
    return t


def one_run(addon, base, scheme, levels, timings, one_shot=False):
    """The operator's steps one by one (as in run.py), timing each.

    ``one_shot``: as with ``keep_cage=False`` (a final result, written once and not
    kept: ``SubdivisionResult.one_shot`` before the UV maps and the write).
    """
    from subdivision_shading import mesh_io, run
    from subdivision_shading.ops_subdiv import Settings, subdivide
    from subdivision_shading.ops_subdiv.stencils import release_scratch
    obj = new_object(base, "phases")
    t0 = time.perf_counter()
    mesh_input = mesh_io.read_mesh(obj.data, triangles_only=scheme != "CATMULL_CLARK")
    t1 = time.perf_counter()
    result = subdivide(mesh_input.positions, mesh_input.corner_verts, mesh_input.face_offsets,
                       Settings(scheme=scheme, levels=levels), timings=timings,
                       defer_surface=True)
    if one_shot:  # as run.compute_job, rebound in this frame (the full result goes now)
        result = result.one_shot(release=True)
    t2 = time.perf_counter()
    release_scratch()  # as run.py does before building the output, and again before the writes
    output = mesh_io.build_output(mesh_input, result, False, "PRESERVE_BOUNDARIES")  # as the operator
    if one_shot and result.normals is not None:  # as run.compute_job: no plan for the write
        output.result = result = result.detached()
    release_scratch()
    t3 = time.perf_counter()
    mesh_io.write_mesh(obj.data, output, obj,
                       lambda mesh: run.finish_with_blender_normals(mesh, result).normals)
    t4 = time.perf_counter()
    positions = output.positions  # float32, as Blender stores them (and the custom normals)
    out_bytes = (2 * positions.nbytes
                 + sum(a.nbytes for a in (output.corner_verts, output.loop_starts,
                                          output.edges, output.corner_edges))
                 + sum(uv.values.size * 4 for uv in output.uv_maps))  # float32 in Blender
    drop(obj)
    timings.update(read=t1 - t0, build_output=t3 - t2, write=t4 - t3)
    return out_bytes


def phases(addon, base, scheme, levels, repeats=1):
    """Time per phase of an operator-equivalent run (the median of ``repeats`` runs,
    phase by phase), then numpy's peak memory in two more: a run that keeps its
    result (the operator's default, a cage kept) and a one-shot run
    (``keep_cage=False``).

    Output bytes count the arrays Blender stores: float32 positions, custom normals
    and UV maps, int32 corners, faces, edges and corner edges.
    """
    runs = []
    for _ in range(max(1, repeats)):
        runs.append({})
        out_bytes = one_run(addon, base, scheme, levels, runs[-1])
    timings = {name: statistics.median(t.get(name, 0.0) for t in runs) for name in runs[0]}
    peaks = []
    for one_shot in (True, False):
        tracemalloc.start()
        one_run(addon, base, scheme, levels, {}, one_shot)
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    return timings, peaks, out_bytes


def moved_positions(mesh):
    p = np.empty(len(mesh.vertices) * 3, np.float32)
    mesh.attributes["position"].data.foreach_get("vector", p)
    p = p.reshape(-1, 3)
    return np.ascontiguousarray(p + 0.02 * np.sin(7.0 * p[:, [1, 2, 0]]), dtype=np.float32).ravel()


def bench_case(addon, scheme, mesh_name, levels, repeats, phase_repeats=1):
    base = load_mesh(mesh_name)
    moved = moved_positions(base)
    times = {k: [] for k in ("ours", "redo blend", "deformed", "live blend", "blend again",
                             "live deformed", "per frame", "limit", "uniform", "apply")}
    faces = 0
    for _ in range(repeats):
        t, faces = run_ours(addon, base, scheme, levels)
        times["ours"].append(t)
        times["redo blend"].append(run_ours(addon, base, scheme, levels, blend_factor=0.5,
                                            clear=False)[0])
        times["deformed"].append(run_ours(addon, base, scheme, levels, clear=False,
                                          moved=moved)[0])
        times["live blend"].append(run_live(addon, base, scheme, levels))
        times["blend again"].append(run_live(addon, base, scheme, levels, again=True))
        times["live deformed"].append(run_live(addon, base, scheme, levels, moved=moved))
        times["per frame"].append(run_live(addon, base, scheme, levels, moved=moved, again=True))
        for mode in ("limit", "uniform", "apply"):
            times[mode].append(run_blender(base, levels, mode))
    med = {k: statistics.median(v) for k, v in times.items()}
    timings, (peak_once, peak), out_bytes = phases(addon, base, scheme, levels, phase_repeats)
    bpy.data.meshes.remove(base)
    return dict(scheme=scheme, mesh=mesh_name, levels=levels, faces=faces, med=med,
                timings=timings, peak_once=peak_once, peak=peak, out_bytes=out_bytes)


def first_runs(addon, scheme, mesh_name, levels, order, threads):
    """One run of each of ``order`` ('ours' or a mode of :func:`run_blender`), in a process
    that has run nothing yet: the fresh memory a first run touches is slow on some machines."""
    base = load_mesh(mesh_name)
    times = {}
    for what in order:
        times[what] = (run_ours(addon, base, scheme, levels)[0] if what == "ours"
                       else run_blender(base, levels, what))
    bpy.data.meshes.remove(base)
    print(f"first runs, {scheme} {mesh_name} {levels}, {threads} thread(s): " + ", ".join(
        f"{what} {t:.3f} s" for what, t in times.items())
        + ("" if not {"ours", "limit"} <= set(times)
           else f"; ours / limit {times['ours'] / times['limit']:.2f}"))


def print_table(rows):
    print("\n| scheme | mesh, levels | faces out | ours (s) | redo blend | deformed | "
          "live blend | blend again | live deformed | per frame | Blender limit | uniform | apply | ours / limit | ours / uniform | ours / apply | "
          "ns / face | peak MiB one-shot, kept / output MiB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        m = r["med"]
        print(f"| {r['scheme']} | {r['mesh']} {r['levels']} | {r['faces']:,} | {m['ours']:.3f} | "
              f"{m['redo blend']:.3f} ({m['redo blend'] / m['ours']:.2f}x) | "
              f"{m['deformed']:.3f} ({m['deformed'] / m['ours']:.2f}x) | "
              f"{m['live blend']:.3f} ({m['live blend'] / m['ours']:.2f}x) | "
              f"{m['blend again']:.3f} ({m['blend again'] / m['ours']:.2f}x) | "
              f"{m['live deformed']:.3f} ({m['live deformed'] / m['ours']:.2f}x) | "
              f"{m['per frame']:.3f} ({m['per frame'] / m['ours']:.2f}x) | "
              f"{m['limit']:.3f} | {m['uniform']:.3f} | {m['apply']:.3f} | "
              f"{m['ours'] / m['limit']:.1f} | {m['ours'] / m['uniform']:.2f} | "
              f"{m['ours'] / m['apply']:.2f} | {1e9 * m['ours'] / r['faces']:.0f} | "
              f"{r['peak_once'] / 2**20:.0f}, {r['peak'] / 2**20:.0f} / "
              f"{r['out_bytes'] / 2**20:.0f} ({r['peak_once'] / r['out_bytes']:.1f}x, "
              f"{r['peak'] / r['out_bytes']:.1f}x) |")
    print("\nTime per phase (s), one run:")
    names = ["read", "topology", "stencils", "limit_stencils", "positions", "normals", "limit",
             "blend", "build_output", "write"]
    print("| scheme | faces out | " + " | ".join(names) + " |")
    print("|---|---|" + "---|" * len(names))
    for r in rows:
        t = r["timings"]
        print(f"| {r['scheme']} | {r['faces']:,} | " +
              " | ".join(f"{t.get(n, 0.0):.3f}" for n in names) + " |")


def main(argv):
    argv = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100k,500k,2M", help="comma-separated: 100k, 500k, 2M")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--schemes", default="CATMULL_CLARK,LOOP,BUTTERFLY")
    ap.add_argument("--threads", type=int, default=0,
                    help="threads the engine may use (the add-on's preference); 0: every core")
    ap.add_argument("--phase-repeats", type=int, default=1,
                    help="the phase table as the median of this many runs (default: one run)")
    ap.add_argument("--first", default="",
                    help="time only the first runs of this fresh process, in this order "
                         "(comma-separated: ours, limit, uniform, apply), for each case, and stop")
    args = ap.parse_args(argv)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    addon = import_addon()
    addon.ops_subdiv.threads.set_max_threads(args.threads)
    threads = addon.ops_subdiv.threads.max_threads()
    print(f"Blender {bpy.app.version_string}, numpy {np.__version__}, {os.cpu_count()} cores, "
          f"{threads} engine thread{'s' if threads > 1 else ''}, "
          f"median of {args.repeats} interleaved runs"
          + (f", GLIBC_TUNABLES={os.environ['GLIBC_TUNABLES']}"
             if os.environ.get("GLIBC_TUNABLES") else ""), file=sys.stderr)
    rows = []
    for size in args.sizes.split(","):
        for scheme, mesh_name, levels in CASES[size]:
            if scheme not in args.schemes.split(","):
                continue
            print(f"{scheme} {mesh_name} level {levels} ...", file=sys.stderr)
            if args.first:
                first_runs(addon, scheme, mesh_name, levels, args.first.split(","), threads)
                continue
            rows.append(bench_case(addon, scheme, mesh_name, levels, max(1, args.repeats),
                                   args.phase_repeats))
    if rows:
        print_table(rows)
    addon.unregister()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
