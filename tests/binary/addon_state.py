"""Check the installed extension's state in a real Blender, then change it.

Run by tools/test_blender.sh, never by pytest:

    blender -b --python tests/binary/addon_state.py -- EXPECT [THEN]

EXPECT  enabled   installed, enabled, registered, and the operator runs on a cube
        disabled  installed but not enabled: nothing of it registered
        absent    not installed (package folder gone), nothing registered
THEN    disable | enable   through Preferences' operators, then the preferences are saved
        gui-prefs          no splash screen, no quit prompt (for the GUI tier), saved

The state Blender reports (``bpy.context.preferences.addons``,
``addon_utils.check``, ``addon_utils.modules``, registered types) is printed as
``ADDON_STATE {json}``; every check is a ``RESULT<TAB>PASS|FAIL<TAB>name<TAB>detail``
line for the harness to count.  BLENDER_USER_RESOURCES must point at a
temporary folder (the harness sets it), so the user's own preferences are
never touched.
"""

import json
import os
import sys

import addon_utils
import bpy

MODULE = "bl_ext.user_default.subdivision_shading"
PKG_ID = "subdivision_shading"

argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
EXPECT = argv[0] if argv else "enabled"
THEN = argv[1] if len(argv) > 1 else ""
failures = 0


def result(ok, name, detail=""):
    global failures
    failures += not ok
    detail = str(detail).replace("\t", " ").replace("\n", " ")[:400]
    print(f"RESULT\t{'PASS' if ok else 'FAIL'}\t{name}\t{detail}", flush=True)


def state():
    prefs = bpy.context.preferences
    user_resources = os.environ.get("BLENDER_USER_RESOURCES", "")
    repo = next((r for r in prefs.extensions.repos if r.module == "user_default"), None)
    package_dir = os.path.join(repo.directory, PKG_ID) if repo else None
    module = next((m for m in addon_utils.modules(refresh=True) if m.__name__ == MODULE), None)
    info = addon_utils.module_bl_info(module) if module else {}
    return {
        "blender": bpy.app.version_string,
        "user_resources": user_resources,
        "repo_directory": repo.directory if repo else None,
        "in_preferences_addons": MODULE in prefs.addons,
        "addon_utils_check": list(addon_utils.check(MODULE)),  # (loaded_default, loaded_state)
        "in_addon_utils_modules": module is not None,
        "bl_info_name": info.get("name"),
        "package_dir_exists": bool(package_dir) and os.path.isdir(package_dir),
        "package_dir_in_user_resources": bool(package_dir and user_resources) and
            os.path.realpath(package_dir).startswith(os.path.realpath(user_resources) + os.sep),
        "operator_type": hasattr(bpy.types, "OBJECT_OT_subdivision_shading"),
        "panel_type": hasattr(bpy.types, "VIEW3D_PT_subdivision_shading"),
        "object_property": hasattr(bpy.types.Object, "subdivision_shading"),
        "operators": sorted(name for name in dir(bpy.ops.object)
                            if name.startswith("subdivision_shading")),
    }


def run_on_cube():
    bpy.ops.mesh.primitive_cube_add()
    obj = bpy.context.active_object
    out = bpy.ops.object.subdivision_shading(levels=1)
    return sorted(out), len(obj.data.polygons), bool(obj.data.has_custom_normals)


s = state()
print("ADDON_STATE " + json.dumps(s), flush=True)
v = s["blender"]
if EXPECT == "enabled":
    result(s["in_preferences_addons"], f"{v} enabled: in preferences.addons", s["addon_utils_check"])
    result(s["addon_utils_check"] == [True, True], f"{v} enabled: addon_utils.check is (True, True)",
           s["addon_utils_check"])
    result(s["bl_info_name"] == "Subdivision Shading", f"{v} enabled: listed as 'Subdivision Shading'",
           s["bl_info_name"])
    result(s["package_dir_exists"] and s["package_dir_in_user_resources"],
           f"{v} enabled: package in the temporary user resources", s["repo_directory"])
    result(s["operator_type"] and s["panel_type"] and s["object_property"],
           f"{v} enabled: operator, panel and Object.subdivision_shading registered",
           {k: s[k] for k in ("operator_type", "panel_type", "object_property")})
    want_ops = ["subdivision_shading", "subdivision_shading_edit_cage",
                "subdivision_shading_keep_result", "subdivision_shading_restore_cage"]
    result(all(op in s["operators"] for op in want_ops),
           f"{v} enabled: the four object.subdivision_shading* operators", s["operators"])
    try:
        outcome = run_on_cube()
    except Exception as error:  # noqa: BLE001 - reported, not raised
        outcome = repr(error)
    result(isinstance(outcome, tuple) and outcome[0] == ["FINISHED"] and outcome[1] == 24 and outcome[2],
           f"{v} enabled: operator runs on a cube (6 -> 24 faces, custom normals)", outcome)
elif EXPECT == "disabled":
    result(not s["in_preferences_addons"] and s["addon_utils_check"] == [False, False],
           f"{v} disabled: not in preferences.addons", s["addon_utils_check"])
    result(s["in_addon_utils_modules"] and s["package_dir_exists"],
           f"{v} disabled: still installed (listed by addon_utils.modules)", s["repo_directory"])
    result(not (s["operator_type"] or s["panel_type"] or s["object_property"] or s["operators"]),
           f"{v} disabled: nothing of it registered",
           {k: s[k] for k in ("operator_type", "panel_type", "object_property", "operators")})
elif EXPECT == "absent":
    result(not s["in_preferences_addons"] and not s["in_addon_utils_modules"],
           f"{v} removed: not listed any more", s["addon_utils_check"])
    result(not s["package_dir_exists"], f"{v} removed: package folder deleted", s["repo_directory"])
    result(not (s["operator_type"] or s["panel_type"] or s["object_property"] or s["operators"]),
           f"{v} removed: nothing of it registered",
           {k: s[k] for k in ("operator_type", "panel_type", "object_property", "operators")})
else:
    result(False, f"addon_state: unknown expectation {EXPECT!r}")

prefs = bpy.context.preferences
if THEN == "disable":
    result(bpy.ops.preferences.addon_disable(module=MODULE) == {'FINISHED'}, f"{v} disable (Preferences)")
elif THEN == "enable":
    result(bpy.ops.preferences.addon_enable(module=MODULE) == {'FINISHED'}, f"{v} re-enable (Preferences)")
elif THEN == "gui-prefs":
    prefs.view.show_splash = False
    prefs.view.use_save_prompt = False
if THEN:
    result(bpy.ops.wm.save_userpref() == {'FINISHED'}, f"{v} preferences saved after {THEN}")
sys.stdout.flush()
sys.exit(1 if failures else 0)
