"""Exporting a posed character whose result follows its deformation (deform_mode 'FOLLOW').

A cylinder with a two-bone armature (docs/_rig.py), its upper bone keyframed
0 -> 90 degrees over frames 1-10 and the scene at frame 7, is given the
deforming result, then exported with the modifiers applied at the current
frame: glTF binary (``export_apply``), FBX (``use_mesh_modifiers``) and OBJ
(``apply_modifiers``).  Each file is read back in a fresh scene and compared,
in world space, with the **ideal**: the static run on the cage deformed the same
way, i.e. subdivision shading of the posed cage (test_deform.py's ideal).

Vertices are paired with the ideal's by position (the importers reorder and
glTF triangulates); the cylinder has no sharp edge, so every corner of a vertex
has the ideal's one normal there.

What each Blender gets (measured on bpy 5.3 and 4.2, Catmull-Clark level 2, the
bone at 66.7 degrees; within 0.002 deg of each other on the three formats):

==================================  ======================  ======================
read back against the ideal         5.3: median / p99       4.2: median / p99
==================================  ======================  ======================
'FOLLOW', exported                  0.003 / 0.016 deg       0.14 / 8.7 deg
'STATIC' (the rest result, moved)   11.4 / 77 deg           0.12 / 8.9 deg
'FOLLOW', exported without normals  0.90 / 28 deg           0.90 / 28 deg
==================================  ======================  ======================

Positions: within 3.2e-7 of the diagonal for 'FOLLOW', 4.6e-3 for 'STATIC'.
On 4.2 - 4.4 the deforming result keeps the rest normals in tangent space
(deform.py), as the static result does, so there the normals cannot tell the
two apart (only the positions do); they still catch lost normals.

What the exporters do with a rig: they write the *rest* pose when they also
write the skin (FBX with 'ARMATURE' in ``object_types``, glTF with
``export_skins``), so a baked pose needs ``object_types={'MESH'}`` /
``export_skins=False``; and glTF writes the first frame unless
``export_current_frame``.  The skinned files carry the rest pose's result with
the subdivided weights (tested last).
"""

import os
import subprocess
import sys
import textwrap

import bpy  # before numpy

import numpy as np
import pytest
from mathutils.kdtree import KDTree

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs"))
import _rig  # noqa: E402

pytestmark = pytest.mark.usefixtures("clean_scene")

NEW_CUSTOM_NORMALS = bpy.app.version >= (4, 5, 0)
#: The exported pose: frame 7 of the bend 0 -> 90 degrees over frames 1-10.
FRAME, KEYFRAMES = 7, {1: 0.0, 10: 90.0}
SETTINGS = dict(levels=2)
#: Largest position error, as a share of the bounding box's diagonal
#: (measured 3.2e-7; a static result 4.6e-3).
POSITION_TOLERANCE = 1e-5
#: (median, p99) degrees against the ideal.  5.3: measured 0.003 / 0.016 (a static
#: result 11.4 / 77).  4.2: measured 0.14 / 8.7 (tangent-space rest normals); surface
#: normals instead 0.90 / 28.
NORMAL_TOLERANCE = (0.05, 0.1) if NEW_CUSTOM_NORMALS else (0.3, 10.0)


# --- the scene, the files -------------------------------------------------------------

def world(arrays, obj):
    """Positions and unit normals of ``(positions, normals, corner verts)`` in world space."""
    p, n, cv = arrays
    m = np.array(obj.matrix_world, dtype=np.float64)
    p = p @ m[:3, :3].T + m[:3, 3]
    n = n @ np.linalg.inv(m[:3, :3])  # the normal matrix (inverse transpose), on row vectors
    return p, n / np.linalg.norm(n, axis=1, keepdims=True), cv


def posed_cylinder(mode='FOLLOW'):
    """The rigged cylinder at :data:`FRAME`, run with ``mode``, and the ideal (world space)."""
    obj = _rig.add_rigged_cylinder(keyframes=KEYFRAMES)
    bpy.context.scene.frame_set(FRAME)
    copy = _rig.ideal(obj, keep=True, **SETTINGS)  # before the run: the cage deformed
    want = world(_rig.evaluated(copy), copy)
    bpy.data.objects.remove(copy)
    _rig.select_only(obj)
    assert bpy.ops.object.subdivision_shading(deform_mode=mode, **SETTINGS) == {'FINISHED'}
    return obj, want


def export(kind, path, skinned=False, normals=True):
    """Export the selection with its modifiers applied at the current frame."""
    if not normals:  # OBJ only: the importer computes the surface normals
        bpy.ops.wm.obj_export(filepath=path, export_selected_objects=True, apply_modifiers=True,
                              export_normals=False, export_uv=False, export_materials=False)
    elif kind == "glb":
        bpy.ops.export_scene.gltf(filepath=path, export_format='GLB', use_selection=True,
                                  export_apply=True, export_current_frame=True,
                                  export_skins=skinned)
    elif kind == "fbx":
        bpy.ops.export_scene.fbx(filepath=path, use_selection=True, use_mesh_modifiers=True,
                                 object_types={'MESH', 'ARMATURE'} if skinned else {'MESH'})
    else:
        bpy.ops.wm.obj_export(filepath=path, export_selected_objects=True, apply_modifiers=True,
                              export_normals=True, export_uv=False, export_materials=False)


def read_back(kind, path, rest=False):
    """The one mesh object of the file, read in a fresh scene: world-space arrays.

    With ``rest``, its armature is put in the rest position first.
    """
    bpy.ops.wm.read_factory_settings(use_empty=True)
    {"glb": bpy.ops.import_scene.gltf, "fbx": bpy.ops.import_scene.fbx,
     "obj": bpy.ops.wm.obj_import}[kind](filepath=path)
    meshes = [o for o in bpy.context.scene.objects  # (glTF adds an Icosphere: bone shapes)
              if o.type == 'MESH' and o.name.startswith("Cylinder")]
    assert len(meshes) == 1, [o.name for o in meshes]
    if rest:
        for armature in bpy.data.armatures:
            armature.pose_position = 'REST'
    return meshes[0], world(_rig.evaluated(meshes[0]), meshes[0])


def exported_here(folder, kind, mode='FOLLOW', normals=True):
    """The posed cylinder exported to ``folder`` and read back, and the ideal.

    Returns
    -------
    list of arrays
        The file's world-space positions, normals, corner verts; the ideal's.
    """
    obj, want = posed_cylinder(mode)
    _rig.select_only(obj)
    path = os.path.join(folder, f"posed.{kind}")
    export(kind, path, normals=normals)
    return [*read_back(kind, path)[1], *want]


#: A fresh bpy process with the add-on registered, for everything glTF: bpy 4.2 (the
#: module) crashes at interpreter exit once the glTF add-on has been imported (see
#: test_cli.py), so the child leaves with ``os._exit`` after saving its arrays.
CHILD = """\
import os, sys
sys.path[:0] = {paths!r}
import bpy
import numpy as np
import subdivision_shading
bpy.ops.wm.read_factory_settings(use_empty=True)
subdivision_shading.register()
import test_deform_export as T
try:
    np.savez({out!r}, *T.{function}({folder!r}, *{args!r}))
finally:
    sys.stdout.flush()
    sys.stderr.flush()
os._exit(0)
"""


def in_child(folder, function, *args):
    """``function(folder, *args)`` of this module in :data:`CHILD`: its list of arrays."""
    import subdivision_shading
    here = os.path.dirname(os.path.abspath(__file__))
    package = os.path.dirname(os.path.dirname(os.path.abspath(subdivision_shading.__file__)))
    out = os.path.join(folder, f"{function}.npz")
    code = CHILD.format(paths=[package, here], out=out, function=function, folder=folder,
                        args=args)
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=300)
    assert os.path.exists(out), done.stdout[-2000:] + done.stderr[-3000:]
    with np.load(out) as data:
        return [data[f"arr_{i}"] for i in range(len(data.files))]


def exported(tmp_path, kind, mode='FOLLOW', normals=True):
    """The posed cylinder's file read back, and the ideal: two world-space arrays."""
    arrays = (in_child(str(tmp_path), "exported_here", kind, mode, normals) if kind == "glb"
              else exported_here(str(tmp_path), kind, mode, normals))
    return tuple(arrays[:3]), tuple(arrays[3:])


# --- comparing --------------------------------------------------------------------------

def pairing(got, want):
    """For each read-back vertex, the ideal's nearest vertex."""
    tree = KDTree(len(want[0]))
    for i, co in enumerate(want[0]):
        tree.insert(co, i)
    tree.balance()
    return np.array([tree.find(co)[1] for co in got[0]])


def position_error(got, want):
    """Largest distance of a read-back vertex to its ideal vertex / the diagonal, and
    whether the pairing is one to one."""
    index = pairing(got, want)
    diagonal = np.linalg.norm(want[0].max(axis=0) - want[0].min(axis=0))
    one_to_one = len(got[0]) == len(want[0]) == len(np.unique(index))
    return float(np.abs(got[0] - want[0][index]).max() / diagonal), one_to_one


def normal_angles(got, want):
    """``(median, p99)`` degrees between every read-back corner's normal and the ideal's
    normal at its vertex."""
    _, want_n, want_cv = want
    per_vertex = np.zeros((len(want[0]), 3))
    per_vertex[want_cv] = want_n
    assert np.allclose(per_vertex[want_cv], want_n, atol=1e-6)  # smooth: one normal a vertex
    angle = _rig.angles(got[1], per_vertex[pairing(got, want)][got[2]])
    return float(np.median(angle)), float(np.percentile(angle, 99))


def within(angles, tolerance=NORMAL_TOLERANCE):
    return angles[0] <= tolerance[0] and angles[1] <= tolerance[1]


# --- the posed result, baked ------------------------------------------------------------

@pytest.mark.parametrize("kind", ["glb", "fbx", "obj"])
def test_the_exported_positions_are_the_posed_cage_subdivided(addon, tmp_path, kind):
    got, want = exported(tmp_path, kind)
    error, one_to_one = position_error(got, want)
    assert one_to_one and error <= POSITION_TOLERANCE, error  # measured 1.7e-7 - 3.2e-7


@pytest.mark.parametrize("kind", ["glb", "fbx", "obj"])
def test_the_exported_normals_are_the_posed_cages_subdivision_shading(addon, tmp_path, kind):
    got, want = exported(tmp_path, kind)
    angles = normal_angles(got, want)
    # measured (median, p99): 5.3 (0.001 - 0.003, 0.012 - 0.016) deg; 4.2 (0.14, 8.7) deg
    assert within(angles), angles


# --- the checks fail what is wrong ------------------------------------------------------

def test_a_static_result_fails_the_position_check(addon, tmp_path):
    # the broken path: the rest pose's result moved by the armature (its subdivided weights)
    got, want = exported(tmp_path, "obj", mode='STATIC')
    error, _ = position_error(got, want)
    assert error > 10 * POSITION_TOLERANCE, error  # measured 4.6e-3


@pytest.mark.skipif(not NEW_CUSTOM_NORMALS, reason=(
    "4.2 - 4.4: the static result's tangent-space normals are as near the ideal as the "
    "deforming result's (measured median / p99 0.12 / 8.9 deg against 0.14 / 8.7)"))
def test_a_static_result_fails_the_normal_check(addon, tmp_path):
    # 5.3: the rest pose's free normals do not turn with the mesh
    got, want = exported(tmp_path, "obj", mode='STATIC')
    angles = normal_angles(got, want)
    assert not within(angles) and angles[0] > 5.0, angles  # measured (11.4, 77) deg


def test_surface_normals_fail_the_normal_check(addon, tmp_path):
    # a file without our normals: the importer's own (the subdivided mesh's surface normals)
    got, want = exported(tmp_path, "obj", normals=False)
    angles = normal_angles(got, want)
    assert not within(angles), angles  # measured (0.90, 28) deg on 5.3 and 4.2


def test_the_export_is_made_at_the_current_frame(addon, tmp_path):
    got, want = exported(tmp_path, "glb")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    obj = _rig.add_rigged_cylinder(keyframes=KEYFRAMES)  # the same cylinder, another frame
    bpy.context.scene.frame_set(10)
    other = world(_rig.ideal(obj, **SETTINGS), obj)
    assert position_error(got, other)[0] > 100 * POSITION_TOLERANCE
    assert position_error(got, want)[0] <= POSITION_TOLERANCE


# --- the skinned files: the rest pose's result and its weights ---------------------------

def skinned_here(folder, kind):
    """The posed cylinder (parented to its rig) exported with its skin and read back in
    the rest position.

    Returns
    -------
    list of arrays
        The file's world-space positions, normals, corner verts; the rest pose's
        ideal's; the names of the vertex groups; each vertex's weight in ``upper``.
    """
    obj = _rig.add_rigged_cylinder(keyframes=KEYFRAMES)
    rig = bpy.data.objects["Rig"]
    obj.parent = rig  # glTF writes a skin only under its armature
    bpy.context.scene.frame_set(1)  # the rest pose
    rest = world(_rig.ideal(obj, **SETTINGS), obj)
    bpy.context.scene.frame_set(FRAME)
    _rig.select_only(obj)
    assert bpy.ops.object.subdivision_shading(deform_mode='FOLLOW', **SETTINGS) == {'FINISHED'}
    rig.select_set(True)
    path = os.path.join(folder, f"skinned.{kind}")
    export(kind, path, skinned=True)
    obj, got = read_back(kind, path, rest=True)
    names = sorted(g.name for g in obj.vertex_groups)
    upper = obj.vertex_groups["upper"].index if "upper" in names else -1
    weight = np.array([next((g.weight for g in v.groups if g.group == upper), 0.0)
                       for v in obj.data.vertices])
    return [*got, *rest, np.array(names), weight]


def skinned(tmp_path, kind):
    """:func:`skinned_here` (glTF in a child process): the file's arrays, the rest
    pose's ideal, the group names, the ``upper`` weights."""
    arrays = (in_child(str(tmp_path), "skinned_here", kind) if kind == "glb"
              else skinned_here(str(tmp_path), kind))
    return tuple(arrays[:3]), tuple(arrays[3:6]), list(arrays[6]), arrays[7]


@pytest.mark.parametrize("kind", ["glb", "fbx"])
def test_a_skinned_export_carries_the_rest_poses_subdivision(addon, tmp_path, kind):
    got, rest, _, _ = skinned(tmp_path, kind)
    error, one_to_one = position_error(got, rest)
    angles = normal_angles(got, rest)
    # measured: positions 1.2e-7, normals (0.000 - 0.002, 0.003 - 0.006) deg, 5.3 and 4.2
    assert one_to_one and error <= POSITION_TOLERANCE and within(angles, (0.05, 0.1)), (
        error, angles)


@pytest.mark.parametrize("kind", ["glb", "fbx"])
def test_a_skinned_export_carries_the_subdivided_weights(addon, tmp_path, kind):
    got, _, names, weight = skinned(tmp_path, kind)
    assert names == ["lower", "upper"]
    z = got[0][:, 2]  # world space, z up, at rest
    # the rig shares the middle 30 % of the height linearly (1.4 <= z <= 2.6 of 4); the
    # subdivision spreads that a little
    assert weight[z < 1.0].max() < 1e-3 and weight[z > 3.0].min() > 0.999
    middle = (z > 1.6) & (z < 2.4)
    assert 0.05 < weight[middle].min() and weight[middle].max() < 0.95
