"""Checks run in a fresh Python by tests/blender/test_package.py (never collected by pytest).

Two modes, each printing one JSON dict of findings on its last stdout line:

``python package_install_check.py install ZIP USER_RESOURCES``
    Install the built extension zip the way a user does
    (``extensions.package_install_files`` into the ``user_default`` repository,
    enabled on install) with ``BLENDER_USER_RESOURCES`` pointing at
    USER_RESOURCES, run the operator on a cube, then disable and uninstall it.

``python package_install_check.py reregister PACKAGE_PARENT``
    Import ``subdivision_shading`` from PACKAGE_PARENT (a folder holding a
    symlink to the repository) and run register, unregister, register,
    unregister, comparing what Blender holds before and after.

Both record the CLI commands the add-on registers by wrapping
``bpy.utils.register_cli_command`` before the add-on is imported (Blender has
no API that lists them).
"""

import json
import os
import sys
import traceback


def real_config_dir():
    """Blender's user configuration folder when BLENDER_USER_RESOURCES is not set."""
    if sys.platform == "win32":
        return os.path.join(os.environ.get("APPDATA", ""), "Blender Foundation", "Blender")
    if sys.platform == "darwin":
        return os.path.expanduser("~/Library/Application Support/Blender")
    config = os.environ.get("XDG_CONFIG_HOME") or os.path.expanduser("~/.config")
    return os.path.join(config, "blender")


def config_snapshot(folder):
    """(path, size, mtime) of every file and folder below ``folder``."""
    entries = []
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = os.path.join(root, name)
            try:
                stat = os.stat(path)
            except OSError:
                continue
            entries.append((path, stat.st_size, stat.st_mtime_ns))
    return entries


MODE = sys.argv[1]
REAL_CONFIG = real_config_dir()
REAL_CONFIG_BEFORE = config_snapshot(REAL_CONFIG)
if MODE == "install":
    # Must be set before bpy is imported: Blender reads it once, at start-up.
    os.environ["BLENDER_USER_RESOURCES"] = os.path.abspath(sys.argv[3])

import bpy  # noqa: E402

PKG_ID = "subdivision_shading"
CLASS_NAMES = ("OBJECT_OT_subdivision_shading", "VIEW3D_PT_subdivision_shading")

findings = {"blender_version": list(bpy.app.version)}


# --- CLI commands: Blender cannot list them, so record them ----------------------

CLI_LIVE = {}  # id(handle) -> (calling module, command id), registered and not unregistered
CLI_REGISTERED = []  # every (calling module, command id) registered, in order
CLI_HANDLES = []  # keeps every handle alive, so that no id() is reused

_register_cli_command = bpy.utils.register_cli_command
_unregister_cli_command = bpy.utils.unregister_cli_command


def _recording_register_cli_command(command_id, execute):
    caller = sys._getframe(1).f_globals.get("__name__", "?")
    handle = _register_cli_command(command_id, execute)
    CLI_LIVE[id(handle)] = (caller, command_id)
    CLI_REGISTERED.append((caller, command_id))
    CLI_HANDLES.append(handle)
    return handle


def _recording_unregister_cli_command(handle):
    CLI_LIVE.pop(id(handle), None)
    return _unregister_cli_command(handle)


def cli_commands(records, package):
    """The command ids in ``records`` registered by modules of ``package``."""
    return sorted(command_id for caller, command_id in records
                  if caller == package or caller.startswith(package + "."))


bpy.utils.register_cli_command = _recording_register_cli_command
bpy.utils.unregister_cli_command = _recording_unregister_cli_command


# --- what the add-on could leave behind ---------------------------------------------

def handler_snapshot():
    """Every function in every ``bpy.app.handlers`` list, by list name."""
    snapshot = {}
    for name in dir(bpy.app.handlers):
        handlers = getattr(bpy.app.handlers, name)
        if isinstance(handlers, list):
            snapshot[name] = sorted(
                f"{getattr(f, '__module__', '?')}.{getattr(f, '__qualname__', repr(f))}"
                for f in handlers)
    return snapshot


def draw_funcs_snapshot():
    """Functions appended to menus, headers and panels (``Menu.append`` etc.).

    The first ``append`` to a menu makes Blender keep the menu's own ``draw`` in
    that list too; it is left out, so only functions added by someone count.
    """
    snapshot = {}
    for name in dir(bpy.types):
        cls = getattr(bpy.types, name, None)
        funcs = getattr(getattr(cls, "draw", None), "_draw_funcs", None)
        added = sorted(getattr(f, "__qualname__", repr(f)) for f in funcs or ()
                       if getattr(f, "__qualname__", None) != f"{name}.draw")
        if added:
            snapshot[name] = added
    return snapshot


def snapshot():
    """What Blender holds that an add-on can add to."""
    keymaps = bpy.context.window_manager.keyconfigs.addon
    return {
        "types": sorted(dir(bpy.types)),
        "object_ops": sorted(dir(bpy.ops.object)),
        "object_props": sorted(p.identifier for p in bpy.types.Object.bl_rna.properties),
        "scene_props": sorted(p.identifier for p in bpy.types.Scene.bl_rna.properties),
        "window_manager_props": sorted(
            p.identifier for p in bpy.types.WindowManager.bl_rna.properties),
        "handlers": handler_snapshot(),
        "draw_funcs": draw_funcs_snapshot(),
        "addon_keymap_items": (
            None if keymaps is None else
            sorted(f"{km.name}:{kmi.idname}" for km in keymaps.keymaps for kmi in km.keymap_items)),
    }


def differences(before, after):
    """The keys of two snapshots whose values differ, with what was added / removed."""
    diff = {}
    for key in before:
        if before[key] == after[key]:
            continue
        if isinstance(before[key], dict):
            names = set(before[key]) | set(after[key])
            diff[key] = {name: {"before": before[key].get(name), "after": after[key].get(name)}
                         for name in sorted(names) if before[key].get(name) != after[key].get(name)}
        elif isinstance(before[key], list):
            diff[key] = {"added": sorted(set(after[key]) - set(before[key])),
                         "removed": sorted(set(before[key]) - set(after[key]))}
        else:
            diff[key] = {"before": before[key], "after": after[key]}
    return diff


def registered_state():
    """The add-on's own registrations, as booleans (all True while it is enabled)."""
    try:
        bpy.ops.object.subdivision_shading.poll()
        op_callable = True
    except Exception:  # an unregistered operator raises when used
        op_callable = False
    return {
        "operator_in_dir": "subdivision_shading" in dir(bpy.ops.object),
        "operator_poll_works": op_callable,
        "object_property": hasattr(bpy.types.Object, "subdivision_shading"),
        "object_rna_property": "subdivision_shading" in bpy.types.Object.bl_rna.properties,
        **{f"class_{name}": hasattr(bpy.types, name) for name in CLASS_NAMES},
    }


def add_cube():
    """The default cube, selected and active."""
    bpy.ops.mesh.primitive_cube_add()
    obj = bpy.context.active_object
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj


# --- install mode --------------------------------------------------------------------

def is_inside(path, folder):
    path, folder = os.path.realpath(path), os.path.realpath(folder)
    return os.path.commonpath([path, folder]) == folder


def check_install(zip_path, user_resources):
    user_resources = os.path.realpath(user_resources)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    prefs = bpy.context.preferences
    repos = list(prefs.extensions.repos)
    repo_index = next(i for i, repo in enumerate(repos) if repo.module == "user_default")
    repo = repos[repo_index]
    module = f"bl_ext.{repo.module}.{PKG_ID}"
    findings["module"] = module
    findings["repo_index"] = repo_index
    findings["repo_directory"] = repo.directory
    findings["repo_directory_in_user_resources"] = is_inside(repo.directory, user_resources)
    findings["extensions_dir_in_user_resources"] = is_inside(
        bpy.utils.user_resource('EXTENSIONS'), user_resources)
    findings["enabled_before_install"] = module in prefs.addons

    before = snapshot()
    findings["state_before_install"] = registered_state()

    result = bpy.ops.extensions.package_install_files(
        filepath=zip_path, repo="user_default", enable_on_install=True)
    findings["install_result"] = sorted(result)

    package_dir = os.path.join(repo.directory, PKG_ID)
    findings["enabled_after_install"] = module in prefs.addons
    findings["manifest_installed"] = os.path.isfile(os.path.join(package_dir, "blender_manifest.toml"))
    findings["package_dir_in_user_resources"] = is_inside(package_dir, user_resources)
    loaded = sys.modules.get(module)
    findings["module_file"] = getattr(loaded, "__file__", None)
    findings["module_file_in_user_resources"] = (
        loaded is not None and is_inside(loaded.__file__, user_resources))
    findings["state_enabled"] = registered_state()
    findings["cli_commands_registered"] = cli_commands(CLI_REGISTERED, module)

    obj = add_cube()
    findings["operator_result"] = sorted(bpy.ops.object.subdivision_shading(levels=1))
    mesh = obj.data
    findings["faces_after_operator"] = len(mesh.polygons)
    findings["has_custom_normals"] = bool(mesh.has_custom_normals)
    findings["disable_result"] = sorted(bpy.ops.preferences.addon_disable(module=module))
    findings["enabled_after_disable"] = module in prefs.addons
    findings["state_after_disable"] = registered_state()
    findings["leftovers_after_disable"] = differences(before, snapshot())
    findings["cli_commands_left"] = cli_commands(CLI_LIVE.values(), module)

    repo_index = next(i for i, r in enumerate(prefs.extensions.repos) if r.module == "user_default")
    findings["uninstall_result"] = sorted(bpy.ops.extensions.package_uninstall(
        repo_index=repo_index, pkg_id=PKG_ID))
    findings["package_dir_after_uninstall"] = os.path.exists(package_dir)
    findings["enabled_after_uninstall"] = module in prefs.addons
    findings["leftovers_after_uninstall"] = differences(before, snapshot())

    # Only this package's paths: other Blender processes may touch the folder meanwhile.
    findings["real_config_changes"] = sorted(
        entry[0] for entry in set(config_snapshot(REAL_CONFIG)) ^ set(REAL_CONFIG_BEFORE)
        if PKG_ID in entry[0])


# --- reregister mode -----------------------------------------------------------------

def check_reregister(package_parent):
    sys.path.insert(0, package_parent)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    before = snapshot()
    findings["state_before"] = registered_state()
    import subdivision_shading
    findings["module_file"] = subdivision_shading.__file__
    findings["rounds"] = []
    for _ in range(2):
        subdivision_shading.register()
        registered = registered_state()
        cli_registered = cli_commands(CLI_LIVE.values(), "subdivision_shading")
        obj = add_cube()
        result = sorted(bpy.ops.object.subdivision_shading(levels=1))
        faces = len(obj.data.polygons)
        # Not read_factory_settings: it re-enables Blender's bundled add-ons,
        # which leave handlers and menu functions of their own each time.
        mesh = obj.data
        bpy.data.objects.remove(obj)
        bpy.data.meshes.remove(mesh)
        subdivision_shading.unregister()
        findings["rounds"].append({
            "state_registered": registered,
            "cli_commands_registered": cli_registered,
            "operator_result": result,
            "faces_after_operator": faces,
            "state_unregistered": registered_state(),
            "leftovers": differences(before, snapshot()),
            "cli_commands_left": cli_commands(CLI_LIVE.values(), "subdivision_shading"),
        })


def main():
    try:
        if MODE == "install":
            check_install(os.path.abspath(sys.argv[2]), sys.argv[3])
        elif MODE == "reregister":
            check_reregister(os.path.abspath(sys.argv[2]))
        else:
            raise SystemExit(f"unknown mode {MODE!r}")
    except Exception:
        findings["error"] = traceback.format_exc()
    sys.stdout.flush()
    print("\n" + json.dumps(findings), flush=True)


if __name__ == "__main__":
    main()
