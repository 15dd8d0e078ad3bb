"""The GUI tier's start-up script: Blender with a window, driven by real X input.

    blender -p 0 0 W H --python tests/binary/gui_steps.py -- RUNDIR

Started by tests/binary/gui_driver.sh under Xvfb, with the extension installed
and enabled in a temporary BLENDER_USER_RESOURCES.  A ``bpy.app.timers`` timer
walks through the steps below.  This script decides WHERE to click and what to
press; the shell driver sends it as real X events with xdotool and takes the
screenshots: the script writes ``RUNDIR/req-NNN.txt`` (one action a line:
``move X Y``, ``click B``, ``key KEYS``, ``keydown KEY``, ``keyup KEY``, ``type TEXT``, ``sync``, ``sleep S``,
``shot NAME``) and waits for ``RUNDIR/ack-NNN``.  ``sync`` is a key
(Ctrl+Alt+Shift+K) bound to a small operator of this script that records the
mouse position, the clipboard and the sidebar tab at that moment: X events are
handled in order, so when it has run, every event sent before it has been
handled too.

After each step the script writes ``RUNDIR/report-NN-STEP.json`` with what it
observed (face counts, exact vertex positions compared with the stored ones,
the cage, the last operator, ...).  tests/binary/check_gui.py judges them.

Steps (all input real unless marked):
  00_setup         (script) Suzanne replaces the cube, ``ed.undo_push``, sidebar shown
  01_sidebar_tab   Ctrl+Wheel over the sidebar's tab column until the tab is
                   "Subdivision Shading" (Region.active_panel_category is read-only)
  02_find_apply    hover down the panel pressing Ctrl+Shift+C (Blender copies the
                   data path of the property under the mouse) until the clipboard
                   says ``subdivision_shading.live``: the Live toggle, in Apply's
                   row; then right-click that row: the context menu's draw function
                   (appended to WM_MT_button_context) gets ``context.button_operator``
                   = the Apply operator.  Positions from Blender itself.
  03_apply         click Apply
  04_undo          Ctrl+Z over the viewport: the original mesh, exactly
  05_redo          Ctrl+Shift+Z: the subdivided mesh again, exactly
  06_undo_again    Ctrl+Z: back to the original, for the next step
  07_f3_search     F3, type "Subdivision Shading", Enter (expected to fail for now:
                   the operator is in no menu, see check_gui.py)
  99_done          (script) quit Blender
"""

import hashlib
import json
import os
import sys
import time
import traceback
from array import array

import bpy

RUN = sys.argv[sys.argv.index("--") + 1]
OBJECT = "Suzanne"
OPERATOR = "OBJECT_OT_subdivision_shading"
LIVE_PATH = "subdivision_shading.live"  # Ctrl+Shift+C over the Live toggle copies this
TAB = "Subdivision Shading"
SYNCS = []  # what the sync operator saw, in order
MENU_PROBES = []  # what the button context menu saw, in order
STATE = {"seq": 0, "started": time.time(), "offset": (0, 0), "step": 0}
STORED = {}  # vertex positions and corner normals kept between steps


# --- the sync operator ----------------------------------------------------------------

def view3d():
    """(window, VIEW_3D area, its UI region, its WINDOW region)."""
    win = bpy.context.window_manager.windows[0]
    area = next(a for a in win.screen.areas if a.type == 'VIEW_3D')
    ui = next(r for r in area.regions if r.type == 'UI')
    main = next(r for r in area.regions if r.type == 'WINDOW')
    return win, area, ui, main


class WM_OT_ss_gui_test_sync(bpy.types.Operator):
    """Test harness only: record the mouse, the clipboard and the sidebar tab"""

    bl_idname = "wm.ss_gui_test_sync"
    bl_label = "GUI test sync"
    bl_options = {'INTERNAL'}

    def invoke(self, context, event):
        wm = context.window_manager
        _win, _area, ui, _main = view3d()
        SYNCS.append({
            "mouse": [event.mouse_x, event.mouse_y],
            "clipboard": wm.clipboard,
            "area": context.area.type if context.area else None,
            "region": context.region.type if context.region else None,
            "category": ui.active_panel_category,
        })
        wm.clipboard = ""
        return {'FINISHED'}


def record_button_context(self, context):
    """Appended to WM_MT_button_context: the right-click menu of a button."""
    op = getattr(context, "button_operator", None)
    identifier = None
    if op is not None:
        identifier = getattr(getattr(op, "bl_rna", None), "identifier", None) or type(op).__name__
    prop = getattr(context, "button_prop", None)
    MENU_PROBES.append({"operator": identifier,
                        "prop": getattr(prop, "identifier", None) if prop is not None else None})


bpy.utils.register_class(WM_OT_ss_gui_test_sync)
if not hasattr(bpy.types, "WM_MT_button_context"):
    bpy.utils.register_class(type("WM_MT_button_context", (bpy.types.Menu,),
                                  {"bl_label": "", "draw": lambda self, context: None}))
bpy.types.WM_MT_button_context.append(record_button_context)
bpy.context.preferences.filepaths.temporary_directory = RUN  # quit.blend goes there
_keymap = bpy.context.window_manager.keyconfigs.addon.keymaps.new(name="Window", space_type='EMPTY')
_keymap.keymap_items.new(WM_OT_ss_gui_test_sync.bl_idname, 'K', 'PRESS', ctrl=True, alt=True, shift=True)


# --- files shared with the driver -------------------------------------------------------

def write_atomic(path, text):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, path)


def report(name, data):
    data = {"step": name, "t": round(time.time() - STATE["started"], 2),
            "blender": bpy.app.version_string, **data}
    write_atomic(os.path.join(RUN, f"report-{name}.json"), json.dumps(data, indent=1))


def act(*actions, timeout=60.0):
    """Ask the driver for real input; wait until it is sent and Blender handled it."""
    STATE["seq"] += 1
    seq = STATE["seq"]
    syncs_before = len(SYNCS)
    want_syncs = sum(1 for a in actions if a == "sync")
    write_atomic(os.path.join(RUN, f"req-{seq:03d}.txt"), "".join(a + "\n" for a in actions))
    ack = os.path.join(RUN, f"ack-{seq:03d}")
    start = time.time()
    while not os.path.exists(ack) or len(SYNCS) < syncs_before + want_syncs:
        if time.time() - start > timeout:
            raise TimeoutError(f"request {seq}: ack {os.path.exists(ack)}, "
                               f"{len(SYNCS) - syncs_before} of {want_syncs} syncs")
        yield 0.05
    return SYNCS[syncs_before:]


def screen_xy(region, rx, ry):
    """Screen pixel (xdotool) of a point in region pixels (origin bottom left)."""
    win = bpy.context.window_manager.windows[0]
    dx, dy = STATE["offset"]
    return int(region.x + rx + dx), int(win.height - 1 - (region.y + ry) + dy)


def region_rect(region):
    return {"x": region.x, "y": region.y, "width": region.width, "height": region.height}


# --- what a report observes --------------------------------------------------------------

def mesh_state(store_as=None):
    ob = bpy.data.objects.get(OBJECT)
    if ob is None:
        return {"object": None}
    mesh = ob.data
    co = array("f", [0.0]) * (len(mesh.vertices) * 3)
    mesh.vertices.foreach_get("co", co)
    normals = array("f", [0.0]) * (len(mesh.loops) * 3)
    if hasattr(mesh, "corner_normals"):
        mesh.corner_normals.foreach_get("vector", normals)
    props = ob.subdivision_shading
    ops = bpy.context.window_manager.operators
    state = {
        "object": ob.name,
        "mesh": mesh.name,
        "faces": len(mesh.polygons),
        "vertices": len(mesh.vertices),
        "corners": len(mesh.loops),
        "positions_sha1": hashlib.sha1(co.tobytes()).hexdigest(),
        "custom_normals": bool(mesh.has_custom_normals),
        "cage": props.cage.name if props.cage else None,
        "status": props.status,
        "meshes": sorted(m.name for m in bpy.data.meshes),
        "last_operator": ops[-1].bl_idname if len(ops) else None,
        "modifiers": [m.type for m in ob.modifiers],
        "location": list(ob.location), "scale": list(ob.scale),
        "mode": ob.mode,
    }
    for key, stored in STORED.items():
        if len(stored["co"]) == len(co):
            state[f"positions_equal_{key}"] = stored["co"] == co
            state[f"max_position_diff_{key}"] = max(
                (abs(a - b) for a, b in zip(stored["co"], co)), default=0.0)
            if len(stored["normals"]) == len(normals):
                state[f"max_corner_normal_diff_{key}"] = max(
                    (abs(a - b) for a, b in zip(stored["normals"], normals)), default=0.0)
        else:
            state[f"positions_equal_{key}"] = False
    if store_as:
        STORED[store_as] = {"co": co, "normals": normals, "faces": len(mesh.polygons)}
    return state


def wait_faces(predicate, timeout):
    """Poll until the object's face count satisfies ``predicate`` (undo replaces data)."""
    start = time.time()
    while time.time() - start < timeout:
        ob = bpy.data.objects.get(OBJECT)
        if ob is not None and predicate(len(ob.data.polygons)):
            return True
        yield 0.1
    return False


def redraw():
    for area in bpy.context.window_manager.windows[0].screen.areas:
        area.tag_redraw()


def runs(entries, positions, key):
    """Compress a scan (position, value) into runs of equal values."""
    out = []
    for pos, entry in zip(positions, entries):
        value = entry.get(key)
        if out and out[-1]["value"] == value:
            out[-1]["to"] = pos
        else:
            out.append({"from": pos, "to": pos, "value": value})
    return out


# --- the steps --------------------------------------------------------------------------

def steps():
    win, area, ui, main = view3d()

    # 00: the scene, by script (there is no real-input way that is worth the risk)
    with bpy.context.temp_override(window=win, area=area, region=main):
        for ob in list(bpy.data.objects):
            bpy.data.objects.remove(ob)
        bpy.ops.mesh.primitive_monkey_add()
        ob = bpy.context.active_object
        ob.name = OBJECT
        ob.select_set(True)
        bpy.context.view_layer.objects.active = ob
        bpy.ops.ed.undo_push(message="Suzanne")
    area.spaces[0].show_region_ui = True
    redraw()
    yield 1.0
    win, area, ui, main = view3d()
    # Calibrate: where does a pointer sent to screen (X, Y) land in Blender's window?
    target = (main.width // 2, main.height // 2)
    sx, sy = screen_xy(main, *target)
    syncs = yield from act(f"move {sx} {sy}", "sync")
    got = syncs[0]["mouse"]
    want = [main.x + target[0], main.y + target[1]]
    STATE["offset"] = (want[0] - got[0], got[1] - want[1])
    ORIGINAL = mesh_state(store_as="original")
    report("00_setup", {
        "window": [win.x, win.y, win.width, win.height],
        "ui_region": region_rect(ui), "view_region": region_rect(main),
        "show_region_ui": area.spaces[0].show_region_ui,
        "category": ui.active_panel_category,
        "pointer_calibration": {"sent": [sx, sy], "wanted": want, "got": got,
                                "offset": STATE["offset"]},
        "addon_enabled": "bl_ext.user_default.subdivision_shading" in bpy.context.preferences.addons,
        "f3_keymap": [f"{km.name}: {kmi.idname}" for km in bpy.context.window_manager.keyconfigs.user.keymaps
                      for kmi in km.keymap_items if kmi.type == 'F3' and kmi.active],
        **ORIGINAL,
    })
    yield from act("sleep 0.5", "shot 00_setup")

    # 01: the sidebar tab.  Region.active_panel_category is read-only.  Clicking down
    # the tab column (tried first) hits the active tab again, and in 5.2 that left
    # the sidebar without panels, so the tab is changed with Ctrl+Wheel over the tab
    # column, one tab a step, until the sync operator sees "Subdivision Shading".
    win, area, ui, main = view3d()
    sx, sy = screen_xy(ui, ui.width - 11, ui.height - 30)
    seen = [ui.active_panel_category]
    for button in (5, 4):  # wheel down, then up if down did not get there
        for _ in range(12):
            syncs = yield from act(f"move {sx} {sy}", "keydown ctrl", f"click {button}",
                                   "keyup ctrl", "sync")
            seen.append(syncs[-1]["category"])
            if seen[-1] == TAB:
                break
        if seen[-1] == TAB:
            break
    yield 0.5
    win, area, ui, main = view3d()
    report("01_sidebar_tab", {"category": ui.active_panel_category, "tabs_seen": seen,
                              "ui_region": region_rect(ui), "wheel_at": [sx, sy]})
    yield from act("sleep 0.5", "shot 01_sidebar_tab")

    # 02: where is Apply?  Blender tells: Ctrl+Shift+C over a property copies its data
    # path, so hovering down the right-hand column finds the Live toggle
    # ("subdivision_shading.live") that shares Apply's row; then a right-click on
    # that row opens the button's context menu, whose draw function (ours, appended
    # to WM_MT_button_context) sees context.button_operator: the Apply operator.
    win, area, ui, main = view3d()
    content_width = ui.width - 24  # the tab column is on the right
    live = None
    columns = []
    for fraction in (0.8, 0.6, 0.9):
        rx = int(content_width * fraction)
        ys = list(range(ui.height - 4, 4, -12))  # a toggle is about 20 px tall
        syncs = []
        for chunk in range(0, len(ys), 20):
            actions = []
            for ry in ys[chunk:chunk + 20]:
                sx, sy = screen_xy(ui, rx, ry)
                actions += [f"move {sx} {sy}", "key ctrl+shift+c", "sync"]
            syncs += yield from act(*actions)
            hits = [ry for ry, s in zip(ys, syncs) if s["clipboard"] == LIVE_PATH]
            # stop once past the toggle (a probe below it copies something else or nothing)
            if hits and syncs[-1]["clipboard"] != LIVE_PATH:
                break
        columns.append({"rx": rx, "runs": runs(syncs, ys, "clipboard")})
        if hits:
            live = {"rx": rx, "ry": (max(hits) + min(hits)) // 2}
            break
    found = None
    menu = []
    if live:
        for fraction in (0.2, 0.1, 0.3, 0.05):
            rx = int(content_width * fraction)
            sx, sy = screen_xy(ui, rx, live["ry"])
            before = len(MENU_PROBES)
            yield from act(f"move {sx} {sy}", "click 3", "sleep 0.6", "shot 02_context_menu",
                           "key Escape", "sleep 0.3", "sync")
            seen = sorted({p["operator"] for p in MENU_PROBES[before:]} - {None})
            menu.append({"rx": rx, "operators": seen})
            if OPERATOR in seen:
                found = {"rx": rx, "ry": live["ry"]}
                break
    report("02_find_apply", {"live_region_xy": live, "apply_region_xy": found,
                             "apply_context_menu": menu, "scans": columns,
                             "ui_region": region_rect(ui),
                             "apply_screen_xy": screen_xy(ui, found["rx"], found["ry"]) if found else None})
    yield from act("sleep 0.3", "shot 02_find_apply")
    if not found:
        raise RuntimeError("the Apply button was not found in the sidebar")

    # 03: click Apply
    win, area, ui, main = view3d()
    ax, ay = screen_xy(ui, found["rx"], found["ry"])
    yield from act(f"move {ax} {ay}", "click 1", "sync")
    changed = yield from wait_faces(lambda f: f != ORIGINAL["faces"], 30)
    applied = mesh_state(store_as="applied")
    report("03_apply", {"clicked": [ax, ay], "faces_changed": changed, **applied})
    # the pointer leaves the button, so the screenshot shows no tooltip
    vx, vy = screen_xy(main, main.width // 2, main.height // 3)
    yield from act(f"move {vx} {vy}", "sleep 1.0", "shot 03_apply")

    # 04: Ctrl+Z over the viewport
    yield from act(f"move {vx} {vy}", "key ctrl+z", "sync")
    back = yield from wait_faces(lambda f: f == ORIGINAL["faces"], 15)
    report("04_undo", {"faces_restored": back, **mesh_state()})
    yield from act("sleep 0.8", "shot 04_undo")

    # 05: Ctrl+Shift+Z
    yield from act(f"move {vx} {vy}", "key ctrl+shift+z", "sync")
    again = yield from wait_faces(lambda f: f == applied["faces"], 15)
    report("05_redo", {"faces_reapplied": again, **mesh_state()})
    yield from act("sleep 0.8", "shot 05_redo")

    # 06: Ctrl+Z once more: the F3 step starts from the original mesh
    yield from act(f"move {vx} {vy}", "key ctrl+z", "sync")
    back = yield from wait_faces(lambda f: f == ORIGINAL["faces"], 15)
    report("06_undo_again", {"faces_restored": back, **mesh_state()})
    yield from act("sleep 0.8", "shot 06_undo_again")

    # 07: F3 search.  Expected to fail until the operator is in a menu (check_gui.py).
    # The closing sync comes after Escape: with a menu open it would be typed into it.
    try:
        yield from act(f"move {vx} {vy}", "key F3", "sleep 1.0", "type Subdivision Shading",
                       "sleep 1.5", "shot 07a_f3_typed", "key Return", "sleep 1.0",
                       "shot 07b_f3_result", "key Escape", "sleep 0.3", "sync", timeout=30)
        synced = True
    except TimeoutError as error:  # something modal kept the sync key
        synced = str(error)
    changed = yield from wait_faces(lambda f: f != ORIGINAL["faces"], 3)
    report("07_f3_search", {"faces_changed": changed, "synced": synced, **mesh_state()})

    report("99_done", {"syncs": len(SYNCS), "requests": STATE["seq"]})


GEN = steps()


def tick():
    try:
        return next(GEN)
    except StopIteration:
        pass
    except Exception:  # noqa: BLE001 - reported to the checker, then quit
        report("error", {"traceback": traceback.format_exc()})
        print(traceback.format_exc(), file=sys.stderr, flush=True)
    write_atomic(os.path.join(RUN, "finished"), "")
    bpy.app.timers.register(quit_blender, first_interval=0.5)
    return None


def quit_blender():
    win = bpy.context.window_manager.windows[0]
    with bpy.context.temp_override(window=win):
        bpy.ops.wm.quit_blender()
    return None


bpy.app.timers.register(tick, first_interval=1.0, persistent=True)
