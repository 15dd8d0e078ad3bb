"""The README's batch recipe (``blender -b scene.blend --python-expr "..."``), run as written.

The recipe's Python is taken from README.md (the code block after the
``<!-- batch-recipe -->`` marker) and run in a fresh bpy process that has
opened a saved scene, as ``blender -b scene.blend`` would; then the file it
saved is checked here.  The child ends with ``os._exit`` so that bpy 4.2's
crash at interpreter exit (see test_package.py) cannot hide the result.
"""

import os
import re
import subprocess
import sys

import bpy  # before numpy
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

pytestmark = pytest.mark.usefixtures("clean_scene")

DRIVER = """
import os, sys, tempfile
folder = tempfile.mkdtemp()
os.symlink({root!r}, os.path.join(folder, "subdivision_shading"))
sys.path.insert(0, folder)
import bpy
import subdivision_shading
subdivision_shading.register()
bpy.ops.wm.open_mainfile(filepath={scene!r})
code = 0
try:
    exec(compile({recipe!r}, "README batch recipe", "exec"), {{"__name__": "__main__"}})
except SystemExit as stop:
    code = stop.code if isinstance(stop.code, int) else 1
sys.stdout.flush()
sys.stderr.flush()
os._exit(code)
"""


def readme_recipe():
    """The Python of the README's batch recipe."""
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        text = f.read()
    after = text.split("<!-- batch-recipe -->", 1)[1]
    block = re.search(r"```sh\n(.*?)```", after, flags=re.S).group(1)
    return re.search(r'--python-expr "\n(.*)"\s*$', block, flags=re.S).group(1)


def save_scene(path):
    """Save a cube, Suzanne and a camera; return the meshes' corner counts."""
    bpy.ops.mesh.primitive_cube_add()
    bpy.ops.mesh.primitive_monkey_add(location=(3, 0, 0))
    bpy.ops.object.camera_add()  # not a mesh: must be left alone
    corners = {ob.name: len(ob.data.loops) for ob in bpy.data.objects if ob.type == 'MESH'}
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return corners


def run_recipe(scene):
    driver = DRIVER.format(root=ROOT, scene=scene, recipe=readme_recipe())
    return subprocess.run([sys.executable, "-c", driver], capture_output=True, text=True,
                          timeout=300)


def test_readme_batch_recipe_saves_a_shaded_copy(addon, tmp_path):
    scene = str(tmp_path / "scene.blend")
    corners = save_scene(scene)
    done = run_recipe(scene)
    assert done.returncode == 0, done.stderr[-2000:]
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "scene_shaded.blend"))
    faces = {ob.name: len(ob.data.polygons) for ob in bpy.data.objects if ob.type == 'MESH'}
    # Catmull-Clark: one quad per corner at level 1, then 4 per quad
    assert faces == {name: count * 4 for name, count in corners.items()}
    assert all(ob.data.has_custom_normals for ob in bpy.data.objects if ob.type == 'MESH')


def test_readme_batch_recipe_leaves_the_input_file_unchanged(addon, tmp_path):
    scene = str(tmp_path / "scene.blend")
    save_scene(scene)
    before = os.path.getmtime(scene), os.path.getsize(scene)
    assert run_recipe(scene).returncode == 0
    assert (os.path.getmtime(scene), os.path.getsize(scene)) == before
