"""Judge the GUI tier's reports (written by tests/binary/gui_steps.py).

    python3 tests/binary/check_gui.py RUNDIR

Prints one ``RESULT<TAB>STATUS<TAB>NAME<TAB>DETAIL`` line per check, STATUS one
of PASS, FAIL, XFAIL (an expected failure: not counted as failed) and XPASS
(an expected failure that passed: counted as failed, so that the mark gets
removed).  Exit code 1 when anything FAILed or XPASSed.  Standard library only.
"""

import glob
import json
import os
import re
import sys

RUN = sys.argv[1]
OPERATOR = "OBJECT_OT_subdivision_shading"
TAB = "Subdivision Shading"

# F3 finds only what is in a menu (without Developer Extras).  The operator is
# in no menu yet, so F3 -> "Subdivision Shading" -> Enter does not run it.  The
# lead engineer will add it to the 3D Viewport's Object menu; then set this to
# False (an XPASS fails the run until then).
F3_EXPECTED_TO_FAIL = False

reports = {}
for path in sorted(glob.glob(os.path.join(RUN, "report-*.json"))):
    with open(path) as f:
        data = json.load(f)
    reports[data["step"]] = data
version = next(iter(reports.values()), {}).get("blender", "?")
bad = 0


def result(status, name, detail=""):
    global bad
    bad += status in ("FAIL", "XPASS")
    detail = json.dumps(detail) if not isinstance(detail, str) else detail
    detail = detail.replace("\t", " ").replace("\n", " ")[:500]
    print(f"RESULT\t{status}\tgui {version} {name}\t{detail}", flush=True)


def check(ok, name, detail="", expected_failure=False):
    if expected_failure:
        result("XPASS" if ok else "XFAIL", name, detail)
    else:
        result("PASS" if ok else "FAIL", name, detail)


def pick(report, *keys):
    return {k: report.get(k) for k in keys}


MESH_KEYS = ("faces", "vertices", "cage", "last_operator", "custom_normals", "meshes")

setup = reports.get("00_setup", {})
check(setup.get("addon_enabled") and setup.get("faces") == 500 and setup.get("show_region_ui"),
      "00 start-up: add-on enabled, Suzanne (500 faces), sidebar shown",
      pick(setup, "addon_enabled", "faces", "show_region_ui", "window", "ui_region",
           "pointer_calibration"))

tab = reports.get("01_sidebar_tab", {})
check(tab.get("category") == TAB, "01 sidebar tab (Ctrl+Wheel): 'Subdivision Shading' active",
      pick(tab, "category", "tabs_seen", "wheel_at"))

found = reports.get("02_find_apply", {})
check(bool(found.get("apply_region_xy")),
      "02 Apply located (Live toggle by Ctrl+Shift+C, Apply by its right-click menu)",
      pick(found, "live_region_xy", "apply_region_xy", "apply_screen_xy", "apply_context_menu"))

applied = reports.get("03_apply", {})
corners = setup.get("corners")
check(applied.get("faces_changed") and applied.get("faces") == 4 * (corners or -1)
      and applied.get("last_operator") == OPERATOR and applied.get("cage")
      and applied.get("custom_normals"),
      "03 Apply clicked: Catmull-Clark level 2 (4 faces per corner), cage kept, custom normals",
      {"corners": corners, **pick(applied, *MESH_KEYS, "status", "clicked")})

def check_undo(step, label):
    r = reports.get(step, {})
    check(r.get("faces_restored") and r.get("faces") == setup.get("faces")
          and r.get("vertices") == setup.get("vertices")
          and r.get("positions_equal_original") is True
          and r.get("positions_sha1") == setup.get("positions_sha1"),
          f"{label}: original face count and vertex positions, exactly",
          pick(r, "faces", "vertices", "positions_equal_original", "max_position_diff_original"))
    check(r.get("cage") is None and r.get("meshes") == setup.get("meshes")
          and r.get("custom_normals") == setup.get("custom_normals"),
          f"{label}: no cage, the meshes of before Apply",
          pick(r, "cage", "meshes", "custom_normals"))


check_undo("04_undo", "04 Ctrl+Z")

redo = reports.get("05_redo", {})
check(redo.get("faces_reapplied") and redo.get("faces") == applied.get("faces")
      and redo.get("positions_equal_applied") is True
      and redo.get("positions_sha1") == applied.get("positions_sha1"),
      "05 Ctrl+Shift+Z: the subdivided mesh again, positions exactly",
      pick(redo, "faces", "positions_equal_applied", "max_position_diff_applied"))
normal_diff = redo.get("max_corner_normal_diff_applied")
check(normal_diff is not None and normal_diff <= 1e-6 and redo.get("cage") == applied.get("cage")
      and redo.get("meshes") == applied.get("meshes"),
      "05 Ctrl+Shift+Z: same corner normals, cage and meshes as after Apply",
      pick(redo, "max_corner_normal_diff_applied", "cage", "meshes"))

check_undo("06_undo_again", "06 Ctrl+Z again")

f3 = reports.get("07_f3_search", {})
check(bool(f3.get("faces_changed")) and f3.get("last_operator") == OPERATOR,
      "07 F3 'Subdivision Shading' + Enter runs the operator (face count changed)",
      {"expected failure": "the operator is in no menu yet (F3_EXPECTED_TO_FAIL)"
       if F3_EXPECTED_TO_FAIL else None,
       **pick(f3, "faces_changed", "faces", "last_operator", "modifiers", "synced")},
      expected_failure=F3_EXPECTED_TO_FAIL and "07_f3_search" in reports)

# --- after Apply: the redo panel, Live, Restore, the sub-panels ---------------------------

# The Live status line ("Subdivision Shading: 1 mesh (1 object), 500 -> 7872 faces",
# run.live_update via messages.summary_message) is wider than the sidebar: Blender
# draws "Subdivision Shadi...500 -> 7872 faces".  The add-on's owners shorten it;
# then set this to False (an XPASS fails the run until then).
STATUS_LINE_EXPECTED_TO_FAIL = False

level1 = corners  # Catmull-Clark: one face per corner of the input
level2 = 4 * (corners or -1)

hud = reports.get("08_redo_panel", {})
check(bool(hud.get("hud_collapsed")) and hud.get("redo_panel_open") is True,
      "08 redo panel (HUD): its header clicked, the panel drawn open",
      pick(hud, "hud_collapsed", "header_clicked", "redo_panel_open", "hud_open", "clicked_apply"))
check(bool(hud.get("levels_region_xy")),
      "08 redo panel: Levels located (Ctrl+C copies each field's value; its right-click "
      "menu sees button_prop 'levels')",
      pick(hud, "levels_region_xy", "hud_scan", "hud_menus"))
check(hud.get("faces_changed") and hud.get("levels_before") == 2 and hud.get("levels_after") == 1
      and hud.get("faces") == level1 and hud.get("last_operator") == OPERATOR and hud.get("cage"),
      f"08 redo panel: Levels 2 -> 1 typed there re-runs the operator ({level1} faces), cage kept",
      pick(hud, "levels_before", "levels_after", "faces_before", *MESH_KEYS))
check_undo("09_redo_undo", "09 ONE Ctrl+Z after the redo-panel change")

live_on = reports.get("10_live_on", {})
check(live_on.get("faces_applied") and live_on.get("live") is True
      and live_on.get("faces") == level2 and bool(live_on.get("status"))
      and live_on.get("cage") and live_on.get("positions_equal_applied") is True,
      f"10 Live toggle clicked on: re-applied at once ({level2} faces, the same positions as "
      "Apply), status line set, cage kept",
      pick(live_on, "clicked", "live", "levels", "status", "faces", "cage",
           "positions_equal_applied"))

live_change = reports.get("11_live_levels", {})
check(live_change.get("faces_followed") and live_change.get("levels") == 1
      and live_change.get("faces") == level1 and live_change.get("live") is True
      and live_change.get("status") not in (None, "", live_on.get("status"))
      and live_change.get("cage") == live_on.get("cage"),
      f"11 Live: Levels 2 -> 1 in the sidebar (real input), the mesh follows ({level1} faces), "
      "new status",
      pick(live_change, "method", "levels_region_xy", "levels", "faces", "status", "cage"))

live_undo = reports.get("12_live_undo", {})
same = ("faces", "vertices", "corners", "positions_sha1", "cage", "meshes", "status",
        "custom_normals")
differs = {k: [live_on.get(k), live_undo.get(k)] for k in same if live_on.get(k) != live_undo.get(k)}
normal_diff = live_undo.get("max_corner_normal_diff_live_before")
check(live_undo.get("faces_restored") and live_undo.get("levels") == 2
      and live_undo.get("live") is True and live_undo.get("positions_equal_live_before") is True
      and normal_diff == 0.0 and not differs,
      "12 ONE Ctrl+Z after the Live change: Levels 2 and the mesh of before it, exactly "
      "(positions, corner normals, cage, status)",
      {"differs": differs, **pick(live_undo, "levels", "live", "faces",
                                  "positions_equal_live_before",
                                  "max_corner_normal_diff_live_before")})

restore = reports.get("13_restore", {})
check(bool(restore.get("restore_region_xy")),
      "13 Restore located (Ctrl+Alt+Shift+P copies its Python command; its right-click "
      "menu sees button_operator OBJECT_OT_subdivision_shading_restore_cage)",
      pick(restore, "restore_region_xy", "scan", "menus"))
check(restore.get("faces_restored") and restore.get("faces") == setup.get("faces")
      and restore.get("vertices") == setup.get("vertices")
      and restore.get("positions_equal_original") is True
      and restore.get("positions_sha1") == setup.get("positions_sha1")
      and restore.get("cage") is None and restore.get("meshes") == setup.get("meshes")
      and restore.get("custom_normals") == setup.get("custom_normals"),
      "13 Restore clicked: the original mesh (positions bit-identical), the cage gone",
      pick(restore, "faces", "vertices", "positions_equal_original", "cage", "meshes",
           "custom_normals", "last_operator"))

check(restore.get("status") == "",
      "13 Restore cleared the Live status line (it told of the result Restore removed)",
      pick(restore, "status", "live"))

subs = reports.get("14_sub_panels", {})
sections = ["subdivision", "normals", "blend", "viewport"]
check(sorted(subs.get("headers") or {}) == sorted(sections)
      and sorted(subs.get("open") or []) == sorted(sections),
      "14 sub-panels: Subdivision, Normals, Blend and Viewport opened by clicks on their headers",
      pick(subs, "headers", "open", "start_open", "clicks"))
check(subs.get("settings_unchanged") is True and subs.get("faces") == setup.get("faces"),
      "14 sub-panels: no click changed a setting or the mesh",
      pick(subs, "settings_unchanged", "faces"))
fit = subs.get("fit") or {}
labels = fit.get("labels") or []
status_text = subs.get("status") or None
clipped = [f"{item['text']!r} ({item['kind']}: {item['width']} px, {item['available']} px "
           f"there, {item['spare']} spare)" for item in labels
           if item["spare"] < 0 and not (status_text and item["text"] in status_text)]
check(bool(labels) and not clipped,
      f"14 every label of the open panel fits the sidebar ({len(labels)} texts measured with "
      "blf against the measured Levels field; the status line apart)",
      {"clipped": clipped, **pick(fit, "field", "row_width", "ui_scale")} if labels
      else "no measurement: the Levels field was not found")
# the status is drawn as one or more lines (panels.wrapped): every line must fit, and
# together they must give the whole status
status_items = [item for item in labels
                if status_text and item["kind"] == "label" and not item["in_box"]
                and item["section"] is None and item["text"] and item["text"] in status_text]
check(bool(status_items) and all(item["spare"] >= 0 for item in status_items)
      and " ".join(item["text"] for item in status_items) == status_text,
      "14 the Live status line fits the sidebar (wrapped into lines)",
      {"expected failure": "the status text is too long for the sidebar "
       "(STATUS_LINE_EXPECTED_TO_FAIL)" if STATUS_LINE_EXPECTED_TO_FAIL else None,
       "status": status_items or status_text},
      expected_failure=STATUS_LINE_EXPECTED_TO_FAIL and bool(status_items))

error = reports.get("error")
check("99_done" in reports and error is None, "99 all steps ran",
      error["traceback"][-400:] if error else sorted(reports))

log_path = os.path.join(RUN, "blender.log")
log = open(log_path, errors="replace").read() if os.path.exists(log_path) else ""
# F3 with no match logs "Error: Failed to find 'Subdivision Shading'": part of the
# expected failure above, so not counted here while it is marked.
F3_MISS = "Failed to find 'Subdivision Shading'"
problems = [line for line in log.splitlines()
            if ("Traceback" in line or re.search(r"\bError\b|\bERROR\b", line)
                or "subdivision_shading" in line.lower() and "warn" in line.lower())
            and not (F3_EXPECTED_TO_FAIL and F3_MISS in line)]
check(bool(log) and not problems, "console: no tracebacks or errors in Blender's output",
      problems[:8])
rc_path = os.path.join(RUN, "blender.rc")
rc = open(rc_path).read().strip() if os.path.exists(rc_path) else "?"
check(rc == "0", "Blender quit cleanly (exit code 0)", rc)
sys.exit(1 if bad else 0)
