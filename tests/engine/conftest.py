"""The engine tier: ``ops_subdiv`` imported on its own, with no Blender module.

The engine folder is made importable as the top-level package ``ops_subdiv``
through a symlink in a temporary folder (so nothing else of the add-on is on
the path).  ``test_no_blender.py`` checks that this tier never imports bpy.
"""

import atexit
import os
import shutil
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
_PKG_DIR = tempfile.mkdtemp(prefix="ops_subdiv_pkg_")
os.symlink(os.path.join(ROOT, "ops_subdiv"), os.path.join(_PKG_DIR, "ops_subdiv"))
atexit.register(shutil.rmtree, _PKG_DIR, ignore_errors=True)
sys.path.insert(0, _PKG_DIR)
