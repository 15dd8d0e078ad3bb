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
