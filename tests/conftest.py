"""Test set-up shared by both tiers; imports no Blender module.

* ``tests/engine/`` tests the numpy engine (``ops_subdiv``) with numpy, pytest
  and hypothesis alone (``tests/engine/conftest.py``).
* ``tests/blender/`` tests the add-on through the ``bpy`` module
  (``tests/blender/conftest.py`` imports bpy and registers the add-on).

Both find the small meshes of ``tests/meshes.py`` and the OBJ reader of
``tools/objfile.py`` on the path set here.
"""

import os
import sys

TESTS = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(TESTS)
for path in (os.path.join(ROOT, "tools"), TESTS):
    if path not in sys.path:
        sys.path.insert(0, path)
