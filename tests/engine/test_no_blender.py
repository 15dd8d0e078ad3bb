"""The engine tier needs no Blender: importing and running ``ops_subdiv`` loads no
Blender module (the files are checked statically in test_architecture.py)."""

import os
import subprocess
import sys

BLENDER_MODULES = {"bpy", "mathutils", "bmesh", "gpu", "bl_math"}


def test_importing_the_engine_loads_no_blender_module():
    code = ("import sys; sys.path.insert(0, sys.argv[1]); import ops_subdiv; "
            "ops_subdiv.subdivide([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [0, 1, 2], [0, 3]); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in %r))"
            % sorted(BLENDER_MODULES))
    pkg_parent = os.path.dirname(os.path.dirname(os.path.abspath(__import__("ops_subdiv").__file__)))
    out = subprocess.run([sys.executable, "-c", code, pkg_parent], capture_output=True,
                         text=True, check=True, timeout=120)
    assert out.stdout.strip() == "[]"
