"""Test set-up.

* The Blender tier: everything here runs through the ``bpy`` module.
* The repository root is the extension package.  It is made importable as
  ``subdivision_shading`` (its id) through a symlink in a temporary folder, so
  the tests work whatever the clone's folder is called.
* ``import bpy`` comes first, before numpy, as the bpy module asks.
* ``addon`` registers the add-on once per session; ``clean_scene`` (autouse in
  the Blender tests) resets Blender to an empty factory scene before each test.
"""

import atexit
import os
import shutil
import sys
import tempfile

import bpy  # noqa: F401  (import before other native modules)
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_PKG_DIR = tempfile.mkdtemp(prefix="subdivision_shading_pkg_")
os.symlink(ROOT, os.path.join(_PKG_DIR, "subdivision_shading"))
atexit.register(shutil.rmtree, _PKG_DIR, ignore_errors=True)
sys.path.insert(0, _PKG_DIR)
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import subdivision_shading  # noqa: E402


@pytest.fixture(scope="session")
def addon():
    """The add-on package, registered for the whole session."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    subdivision_shading.register()
    yield subdivision_shading
    subdivision_shading.unregister()


@pytest.fixture
def clean_scene(addon):
    """An empty scene (the add-on stays registered)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    yield
