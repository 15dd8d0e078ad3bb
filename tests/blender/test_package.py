"""Tests of the extension package: manifest, built zip, install from the zip,
and register / unregister leaving nothing behind.

Blender's own extension tool (``blender_ext.py``, shipped inside the bpy wheel)
validates and builds the package, in a subprocess.  Installing the zip and
re-registering run in a fresh Python too (tests/package_install_check.py), so
that the copy of the add-on that this pytest session imports does not
interfere; each check prints a JSON dict of findings that the tests below read.

The processes must exit cleanly.  One known exception: the bpy module of
Blender 4.2 crashes (SIGSEGV) at exit once any class with a Python property
callback (``update``, ``search``, ``poll``) was registered, even after it was
unregistered; 4.5 and 5.3 exit cleanly.  Every add-on with an update callback
triggers it, so a crash is blamed on Blender only when a bare five-line
reproducer without any of our code crashes the same way (then the exit-code
test is an xfail with that reason); otherwise it fails.
"""

import glob
import importlib.util
import json
import os
import subprocess
import sys
import tomllib
import zipfile

import pytest

import subdivision_shading  # the repository package, imported by conftest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CHECK_SCRIPT = os.path.join(ROOT, "tests", "blender", "package_install_check.py")
PKG_ID = "subdivision_shading"
TIMEOUT = 300  # seconds, for one subprocess

with open(os.path.join(ROOT, "blender_manifest.toml"), "rb") as _file:
    MANIFEST = tomllib.load(_file)

#: The command-line commands the add-on registers (``blender -c NAME``).
CLI_COMMANDS = sorted(
    [subdivision_shading.cli.COMMAND] if hasattr(subdivision_shading, "cli") else [])


def blender_ext_path():
    """Blender's extension command-line tool inside the installed bpy package."""
    bpy_dir = os.path.dirname(importlib.util.find_spec("bpy").origin)
    found = glob.glob(os.path.join(
        bpy_dir, "*", "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py"))
    assert len(found) == 1, f"blender_ext.py under {bpy_dir}: {found}"
    return found[0]


def run(args, env=None):
    return subprocess.run(
        [sys.executable, *args], capture_output=True, text=True,
        timeout=TIMEOUT, env=env, cwd=ROOT)


def isolated_env(user_resources):
    """The environment for a check: Blender's user folder in a temporary folder,
    and no bytecode written into the repository."""
    env = dict(os.environ)
    env["BLENDER_USER_RESOURCES"] = str(user_resources)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    return env


class Check:
    """A finished check subprocess and the findings it printed."""

    def __init__(self, proc):
        self.proc = proc
        self.findings = None
        lines = proc.stdout.strip().splitlines()
        if lines:
            try:
                self.findings = json.loads(lines[-1])
            except json.JSONDecodeError:
                pass

    def details(self):
        return (f"exit code {self.proc.returncode}\n--- stdout (end) ---\n"
                f"{self.proc.stdout[-3000:]}\n--- stderr (end) ---\n{self.proc.stderr[-6000:]}")

    def __getitem__(self, key):
        if self.findings is None:
            pytest.fail("the check printed no findings\n" + self.details())
        if key not in self.findings:
            pytest.fail(f"no finding {key!r}; error in the check:\n"
                        f"{self.findings.get('error')}\n" + self.details())
        return self.findings[key]

    def round(self, index):
        """The findings of one register / unregister round (reregister check)."""
        rounds = self["rounds"]
        if index >= len(rounds):
            pytest.fail(f"round {index + 1} did not finish; error in the check:\n"
                        f"{self.findings.get('error')}\n" + self.details())
        return rounds[index]

    def assert_exits_cleanly(self):
        code = self.proc.returncode
        if code != 0 and code == blender_exit_crash():
            pytest.xfail(f"this bpy ({bpy_version_text()}) crashes at exit after any "
                         f"property callback was registered, without our code too")
        assert code == 0, self.details()


#: A class with a property update callback, registered and unregistered: nothing else.
EXIT_CRASH_REPRODUCER = """
import bpy
class Group(bpy.types.PropertyGroup):
    value: bpy.props.IntProperty(update=lambda self, context: None)
bpy.utils.register_class(Group)
bpy.utils.unregister_class(Group)
"""


def blender_exit_crash():
    """Exit code of the bare reproducer in a fresh Python (0 when Blender is fine)."""
    return subprocess.run([sys.executable, "-c", EXIT_CRASH_REPRODUCER],
                          capture_output=True, timeout=120).returncode


def bpy_version_text():
    import bpy
    return bpy.app.version_string


# --- the manifest --------------------------------------------------------------------

def test_manifest_passes_blender_validator():
    proc = run([blender_ext_path(), "validate", ROOT])
    assert proc.returncode == 0, proc.stdout + proc.stderr


# --- the built zip -------------------------------------------------------------------

@pytest.fixture(scope="module")
def built_zip(tmp_path_factory):
    """The package zip, built once with Blender's tool into a temporary folder."""
    out = tmp_path_factory.mktemp("dist")
    proc = run([blender_ext_path(), "build", "--source-dir", ROOT, "--output-dir", str(out)])
    assert proc.returncode == 0, proc.stdout + proc.stderr
    zips = sorted(out.glob("*.zip"))
    assert len(zips) == 1, (zips, proc.stdout + proc.stderr)
    return zips[0]


@pytest.fixture(scope="module")
def zip_names(built_zip):
    with zipfile.ZipFile(built_zip) as archive:
        return archive.namelist()


def test_zip_is_named_for_id_and_version(built_zip):
    assert built_zip.name == f"{MANIFEST['id']}-{MANIFEST['version']}.zip"


@pytest.mark.parametrize("name", [
    "blender_manifest.toml", "__init__.py", "ops_subdiv/pipeline.py", "LICENSE"])
def test_zip_contains(zip_names, name):
    assert name in zip_names


@pytest.mark.parametrize("folder", ["tests", "benchmarks", "docs", "tools", "out", "dist"])
def test_zip_has_no_file_under(zip_names, folder):
    assert [name for name in zip_names if name.startswith(folder + "/")] == []


def test_zip_has_no_pycache(zip_names):
    assert [name for name in zip_names if "__pycache__" in name.split("/")] == []


def test_zip_has_no_pyc(zip_names):
    assert [name for name in zip_names if name.endswith(".pyc")] == []


def test_zip_has_no_hidden_files(zip_names):
    """No .git*, .venv*, .pytest_cache, .hypothesis, .ci ..."""
    assert [name for name in zip_names
            if any(part.startswith(".") for part in name.split("/"))] == []


def test_zip_has_no_requirements_or_blend_backups(zip_names):
    assert [name for name in zip_names
            if os.path.basename(name).startswith("requirements") or name.endswith(".blend1")] == []


# --- installing the zip as a user does -----------------------------------------------

@pytest.fixture(scope="module")
def install(built_zip, tmp_path_factory):
    """Install, use, disable and uninstall the zip in a fresh Python."""
    user_resources = tmp_path_factory.mktemp("user_resources")
    return Check(run([CHECK_SCRIPT, "install", str(built_zip), str(user_resources)],
                     env=isolated_env(user_resources)))


def test_install_check_ran_without_error(install):
    assert install["blender_version"]
    assert "error" not in install.findings, install.findings["error"]


def test_install_check_exits_cleanly(install):
    install.assert_exits_cleanly()


def test_install_from_zip_finishes(install):
    assert install["install_result"] == ["FINISHED"]


def test_installed_zip_is_enabled(install):
    assert install["module"] == f"bl_ext.user_default.{PKG_ID}"
    assert not install["enabled_before_install"]
    assert install["enabled_after_install"]


def test_installed_zip_registers_everything(install):
    state = install["state_enabled"]
    assert state and all(state.values()), state


def test_installed_files_are_in_temporary_user_resources(install):
    assert install["repo_directory_in_user_resources"], install["repo_directory"]
    assert install["manifest_installed"]
    assert install["package_dir_in_user_resources"]
    assert install["module_file_in_user_resources"], install["module_file"]


def test_install_leaves_real_user_config_untouched(install):
    assert install["real_config_changes"] == []


def test_installed_operator_subdivides_cube_to_24_faces(install):
    assert install["operator_result"] == ["FINISHED"]
    assert install["faces_after_operator"] == 24


def test_installed_operator_writes_custom_normals(install):
    assert install["has_custom_normals"]


def test_disable_finishes_and_disables(install):
    assert install["disable_result"] == ["FINISHED"]
    assert not install["enabled_after_disable"]


@pytest.mark.parametrize("what", [
    "class_OBJECT_OT_subdivision_shading", "class_VIEW3D_PT_subdivision_shading"])
def test_disable_unregisters_class(install, what):
    assert install["state_enabled"][what]
    assert not install["state_after_disable"][what]


def test_disable_removes_object_property(install):
    assert not install["state_after_disable"]["object_property"]
    assert not install["state_after_disable"]["object_rna_property"]


def test_disable_removes_operator(install):
    assert not install["state_after_disable"]["operator_in_dir"]
    assert not install["state_after_disable"]["operator_poll_works"]


def test_disable_leaves_no_handlers(install):
    assert "handlers" not in install["leftovers_after_disable"], \
        install["leftovers_after_disable"]["handlers"]


def test_disable_leaves_nothing_registered(install):
    """Types, operators, properties of Object / Scene / WindowManager, handlers,
    menu draw functions and add-on key-map items are as before the install."""
    assert install["leftovers_after_disable"] == {}


def test_addon_registers_cli_command_while_enabled(install):
    """The recording of CLI commands works (so that the next test means something)."""
    assert install["cli_commands_registered"] == CLI_COMMANDS


def test_disable_leaves_no_cli_commands(install):
    assert install["cli_commands_left"] == []


def test_uninstall_removes_package_files(install):
    assert install["uninstall_result"] == ["FINISHED"]
    assert not install["package_dir_after_uninstall"]


def test_uninstall_leaves_nothing_registered(install):
    assert not install["enabled_after_uninstall"]
    assert install["leftovers_after_uninstall"] == {}


# --- register, unregister, register, unregister (the repository package) ------------

@pytest.fixture(scope="module")
def reregister(tmp_path_factory):
    """Two register / unregister rounds of the repository package, in a fresh Python."""
    parent = tmp_path_factory.mktemp("package")
    os.symlink(ROOT, parent / PKG_ID)
    user_resources = tmp_path_factory.mktemp("user_resources")
    return Check(run([CHECK_SCRIPT, "reregister", str(parent)],
                     env=isolated_env(user_resources)))


ROUNDS = [0, 1]


def test_reregister_check_ran_without_error(reregister):
    assert reregister["blender_version"]
    assert "error" not in reregister.findings, reregister.findings["error"]
    assert len(reregister["rounds"]) == 2


def test_reregister_check_exits_cleanly(reregister):
    reregister.assert_exits_cleanly()


def test_reregister_imports_repository_package(reregister):
    assert os.path.realpath(reregister["module_file"]) == os.path.join(ROOT, "__init__.py")


@pytest.mark.parametrize("round_index", ROUNDS)
def test_register_registers_everything(reregister, round_index):
    state = reregister.round(round_index)["state_registered"]
    assert all(state.values()), state


@pytest.mark.parametrize("round_index", ROUNDS)
def test_registered_operator_subdivides_cube(reregister, round_index):
    found = reregister.round(round_index)
    assert found["operator_result"] == ["FINISHED"]
    assert found["faces_after_operator"] == 24


@pytest.mark.parametrize("round_index", ROUNDS)
def test_unregister_removes_classes_operator_and_property(reregister, round_index):
    state = reregister.round(round_index)["state_unregistered"]
    assert not any(state.values()), state


@pytest.mark.parametrize("round_index", ROUNDS)
def test_unregister_leaves_no_handlers(reregister, round_index):
    leftovers = reregister.round(round_index)["leftovers"]
    assert "handlers" not in leftovers, leftovers["handlers"]


@pytest.mark.parametrize("round_index", ROUNDS)
def test_unregister_leaves_nothing_registered(reregister, round_index):
    assert reregister.round(round_index)["leftovers"] == {}


@pytest.mark.parametrize("round_index", ROUNDS)
def test_register_registers_cli_command(reregister, round_index):
    assert reregister.round(round_index)["cli_commands_registered"] == CLI_COMMANDS


@pytest.mark.parametrize("round_index", ROUNDS)
def test_unregister_leaves_no_cli_commands(reregister, round_index):
    assert reregister.round(round_index)["cli_commands_left"] == []
