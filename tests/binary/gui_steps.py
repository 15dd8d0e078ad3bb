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

Steps (all input real unless marked; "probing" keys only find where things are):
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
  07_f3_search     F3, type "Subdivision Shading", Enter: the operator runs
  08_redo_panel    click the redo panel's header (the 3D View's HUD region) to open
                   it; Ctrl+C down its fields (copies each value), the right-click
                   menu of the row showing 2 sees ``button_prop`` 'levels'; click
                   that field, type 1, Enter: the operator runs again at level 1
  09_redo_undo     ONE Ctrl+Z: the original mesh, exactly (the redo replaced the
                   run's undo step)
  10_live_on       click the Live toggle (found in step 02): re-applied, status set
  11_live_levels   Ctrl+Wheel down over the sidebar's Levels field (found in step
                   02): Levels 1, the mesh follows (click, type 1, Enter if the wheel
                   changed nothing; the report says which)
  12_live_undo     ONE Ctrl+Z: Levels 2 and the mesh of before the change, exactly
  13_restore       hover down the cage box pressing Ctrl+Alt+Shift+P (bound here to
                   Blender's ui.copy_python_command_button) until it copies
                   ``bpy.ops.object.subdivision_shading_restore_cage()``, confirm
                   with its right-click menu (``button_operator``), click it
  14_sub_panels    click the headers of Subdivision, Normals, Blend and Viewport
                   (found between property rows, which Ctrl+Shift+C marks; a probe
                   of panels.draw_sections says which sub-panel opened); then the
                   Levels field's extent (Ctrl+Shift+C across its row) and the width
                   of every text the panel draws (blf): which would be clipped
  99_done          (script) quit Blender
"""

import hashlib
import json
import os
import sys
import time
import traceback
from array import array

import blf
import bpy

RUN = sys.argv[sys.argv.index("--") + 1]
OBJECT = "Suzanne"
OPERATOR = "OBJECT_OT_subdivision_shading"
LIVE_PATH = "subdivision_shading.live"  # Ctrl+Shift+C over the Live toggle copies this
TAB = "Subdivision Shading"
SYNCS = []  # what the sync operator saw, in order
MENU_PROBES = []  # what the button context menu saw, in order
STATE = {"seq": 0, "started": time.time(), "offset": (0, 0), "step": 0, "moved": 0}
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
            "draws": VIEW_DRAWS[0],
        })
        wm.clipboard = ""
        return {'FINISHED'}


class WM_OT_ss_gui_test_moved(bpy.types.Operator):
    """Test harness only: count a pointer move Blender has handled (RUN/moved)"""

    bl_idname = "wm.ss_gui_test_moved"
    bl_label = "GUI test moved"
    bl_options = {'INTERNAL'}

    def invoke(self, context, event):
        STATE["moved"] += 1
        write_atomic(os.path.join(RUN, "moved"), f"{STATE['moved']}\n")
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
bpy.utils.register_class(WM_OT_ss_gui_test_moved)
if not hasattr(bpy.types, "WM_MT_button_context"):
    bpy.utils.register_class(type("WM_MT_button_context", (bpy.types.Menu,),
                                  {"bl_label": "", "draw": lambda self, context: None}))
bpy.types.WM_MT_button_context.append(record_button_context)
bpy.context.preferences.filepaths.temporary_directory = RUN  # quit.blend goes there
with open(os.path.join(RUN, "moved"), "w") as _f:
    _f.write("0\n")
_keymap = bpy.context.window_manager.keyconfigs.addon.keymaps.new(name="Window", space_type='EMPTY')
_keymap.keymap_items.new(WM_OT_ss_gui_test_sync.bl_idname, 'K', 'PRESS', ctrl=True, alt=True, shift=True)
_keymap.keymap_items.new(WM_OT_ss_gui_test_moved.bl_idname, 'J', 'PRESS', ctrl=True, alt=True, shift=True)
# Ctrl+Alt+Shift+P over an operator button copies its Python command (Blender's own
# ui.copy_python_command_button, otherwise only in the right-click menu): a hover
# probe that tells which operator a button runs.
COPY_COMMAND_KEY = "ctrl+alt+shift+p"
_ui_keymap = bpy.context.window_manager.keyconfigs.addon.keymaps.new(name="User Interface",
                                                                     space_type='EMPTY')
_ui_keymap.keymap_items.new("ui.copy_python_command_button", 'P', 'PRESS', ctrl=True, alt=True,
                            shift=True)
VIEW_DRAWS = [0]  # how often the 3D View's main region has drawn


def count_view_draw():
    VIEW_DRAWS[0] += 1


bpy.types.SpaceView3D.draw_handler_add(count_view_draw, (), 'WINDOW', 'POST_PIXEL')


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
        yield 0.02
    return SYNCS[syncs_before:]


def shot(name):
    """A screenshot once the 3D View has drawn after the state the script last saw.

    ``mesh_state`` and the syncs note the 3D View's draw count; a draw after that
    shows that state (the script and the drawing share Blender's main thread).
    Only if none came yet is the 3D View redrawn (software OpenGL: each draw of it
    costs up to a second on a busy machine)."""
    seen = max(STATE.get("seen_draws", 0), SYNCS[-1]["draws"] if SYNCS else 0)
    start = time.time()
    if VIEW_DRAWS[0] <= seen:
        view3d()[1].tag_redraw()
    while VIEW_DRAWS[0] <= seen and time.time() - start < 3.0:
        yield 0.02
    yield from act("sleep 0.1", f"shot {name}")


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
    STATE["seen_draws"] = VIEW_DRAWS[0]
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
        yield 0.03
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
        "draw_probe": install_draw_probe(),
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
    yield from shot("00_setup")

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
    yield from shot("01_sidebar_tab")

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
    STATE["columns"] = columns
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
    yield from shot("02_find_apply")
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
    yield from act(f"move {vx} {vy}", "sync")
    yield from shot("03_apply")

    # 04: Ctrl+Z over the viewport
    yield from key_step("04_undo", "ctrl+z", ORIGINAL["faces"], "faces_restored", (vx, vy))
    # 05: Ctrl+Shift+Z
    yield from key_step("05_redo", "ctrl+shift+z", applied["faces"], "faces_reapplied",
                        (vx, vy))
    # 06: Ctrl+Z once more: the F3 step starts from the original mesh
    yield from key_step("06_undo_again", "ctrl+z", ORIGINAL["faces"], "faces_restored",
                        (vx, vy))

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

    yield from redo_panel_steps(ORIGINAL, applied, found, (vx, vy))
    yield from live_steps(ORIGINAL, live, levels_row(columns), (vx, vy))
    yield from restore_step(ORIGINAL, live, (vx, vy))
    yield from sub_panel_step(live, (vx, vy))

    report("99_done", {"syncs": len(SYNCS), "requests": STATE["seq"]})


# --- probes of the add-on's own drawing --------------------------------------------------

PANELS_MODULE = "bl_ext.user_default.subdivision_shading.panels"
SIDEBAR_PREFIX = "SUBDIVISION_SHADING_PT"  # the sidebar's sub-panel ids (panels.py)
REDO_PREFIX = "SUBDIVISION_SHADING_OT"  # the redo panel's
SECTION_IDS = ("subdivision", "normals", "blend", "viewport")
RESTORE_OPERATOR = "OBJECT_OT_subdivision_shading_restore_cage"
DRAWS = {}  # prefix -> {"count": draws so far, "open": the sub-panels drawn open last}


def install_draw_probe():
    """Record which sub-panels Blender draws open, per place (sidebar, redo panel).

    Wraps ``panels.draw_sections``, which the sidebar panel and the redo panel look up
    at call time; the add-on's drawing is unchanged.  Blender gives a closed layout
    panel no body, so the open ones are those with a body.
    """
    panels = sys.modules.get(PANELS_MODULE)
    if panels is None:
        return False
    if getattr(panels.draw_sections, "gui_probe", False):
        return True
    original = panels.draw_sections

    def draw_sections(layout, props, prefix):
        bodies = original(layout, props, prefix)
        if not isinstance(layout, LayoutRecorder):
            entry = DRAWS.setdefault(prefix, {"count": 0, "open": []})
            entry["count"] += 1
            entry["open"] = [k for k, body in bodies.items() if body is not None]
        return bodies

    draw_sections.gui_probe = True
    panels.draw_sections = draw_sections
    return True


def wait_draw(prefix, timeout=1.5):
    """Redraw, wait until the place ``prefix`` has been drawn again; its open sub-panels."""
    before = DRAWS.get(prefix, {}).get("count", 0)
    _win, area, ui, _main = view3d()
    # only the region that draws it: a 3D View redraw is slow in software OpenGL
    region = ui if prefix == SIDEBAR_PREFIX else next((r for r in area.regions if r.type == 'HUD'), None)
    (region or area).tag_redraw()
    start = time.time()
    while DRAWS.get(prefix, {}).get("count", 0) == before and time.time() - start < timeout:
        yield 0.03
    entry = DRAWS.get(prefix, {})
    return list(entry.get("open", [])) if entry.get("count", 0) > before else None


class LayoutRecorder:
    """Stands in for a UILayout to list the texts the sidebar panel draws, by kind:
    'split' (a property's label in the left column of a split row), 'check' (a
    checkbox's text, right column), 'label' (a whole-row label), 'header' (a
    sub-panel header), 'button' (an operator button's text)."""

    def __init__(self, items, split=False, heading="", header=False, icon=False, section=None):
        self.items, self.use_property_split, self.heading = items, split, heading
        self.is_header, self.in_box, self.section = header, icon, section
        self.use_property_decorate = False
        self.active = self.enabled = True
        self.scale_x = self.scale_y = 1.0
        self.alignment = 'EXPAND'

    def _child(self, heading="", box=False):
        return LayoutRecorder(self.items, self.use_property_split, heading, icon=self.in_box or box,
                              section=self.section)

    def column(self, heading="", **_kw):
        return self._child(heading)

    row = column

    def box(self):
        return self._child(box=True)

    def split(self, **_kw):
        return self._child()

    def separator(self, **_kw):
        pass

    def _add(self, kind, text, icon, row=False):
        if text or row:
            self.items.append({"kind": kind, "text": text, "icon": bool(icon and icon != 'NONE'),
                               "in_box": self.in_box, "section": self.section, "row": row})

    def label(self, text="", icon='NONE', **_kw):
        self._add("header" if self.is_header else "label", text, icon)

    def prop(self, data, name, text=None, icon='NONE', toggle=False, **_kw):
        rna = data.bl_rna.properties[name]
        text = rna.name if text is None else text
        heading, self.heading = self.heading, ""  # a heading goes with the first item
        if not self.use_property_split:
            self._add("button", text, icon, row=True)
        elif rna.type == 'BOOLEAN' and not toggle:
            self._add("split", heading, 'NONE')
            self._add("check", text, icon, row=True)
        else:
            self._add("split", text, 'NONE', row=True)

    def prop_search(self, data, name, *_args, text=None, icon='NONE', **_kw):
        self.prop(data, name, text=text, icon=icon)

    def operator(self, idname, text=None, icon='NONE', **_kw):
        # a heading is drawn only with a property (row(heading=...) of buttons: none)
        self._add("button", text or idname, icon)
        return type("OperatorProperties", (), {})()

    def menu(self, idname, text=None, icon='NONE', **_kw):
        self._add("button", text or idname, icon)

    def panel(self, idname, default_closed=False):
        section = idname.rsplit("_", 1)[-1]
        return (LayoutRecorder(self.items, self.use_property_split, header=True, section=section),
                LayoutRecorder(self.items, self.use_property_split, section=section))


def sidebar_texts():
    """Every text the sidebar panel draws now (all sub-panels open), by kind."""
    panels = sys.modules[PANELS_MODULE]
    items = []
    holder = type("PanelStandIn", (), {})()
    holder.layout = LayoutRecorder(items)
    panels.VIEW3D_PT_subdivision_shading.draw(holder, bpy.context)
    return items


def label_fit(field):
    """Which sidebar texts fit, from the Levels field's measured extent (region px).

    The panel's property rows are split 40 % label, 60 % value: the row's width is
    the field's width / 0.6, its label column the field's width * 2 / 3.  Text widths
    come from blf with the UI font at the widget size and the UI scale.  ``spare``
    is the space left after Blender's text margins (estimated as half a UI unit):
    negative means the text is clipped ("...").
    """
    scale = bpy.context.preferences.system.ui_scale
    points = bpy.context.preferences.ui_styles[0].widget.points
    blf.size(0, points * scale)
    unit = 20 * scale
    field_w = field["right"] - field["left"]
    row_w = field_w / 0.6
    margin = 0.5 * unit
    out = []
    for item in sidebar_texts():
        if not item["text"]:
            continue
        width = blf.dimensions(0, item["text"])[0]
        if item["kind"] == "split":
            available = row_w - field_w
        elif item["kind"] == "check":
            available = field_w - unit
        elif item["kind"] in ("label", "header"):
            available = row_w - (unit if item["icon"] or item["kind"] == "header" else 0)
            available -= unit / 2 if item["in_box"] else 0
        else:
            continue  # buttons share their rows in ways not measured here
        out.append({**item, "width": round(width, 1), "available": round(available, 1),
                    "spare": round(available - margin - width, 1)})
    return {"ui_scale": scale, "points": points, "field": field, "row_width": round(row_w, 1),
            "labels": out}


# --- the steps after Apply -----------------------------------------------------------------

def context_menu_at(region, rx, ry, shot=None):
    """Right-click (rx, ry): what the button context menu saw (operator, property)."""
    sx, sy = screen_xy(region, rx, ry)
    before = len(MENU_PROBES)
    actions = [f"move {sx} {sy}", "click 3", "sleep 0.35"]
    if shot:
        actions.append(f"shot {shot}")
    yield from act(*actions, "key Escape", "sleep 0.15", "sync")
    probes = MENU_PROBES[before:]
    return {"ry": ry, "operators": sorted({p["operator"] for p in probes} - {None}),
            "props": sorted({p["prop"] for p in probes} - {None})}


def scan_points(region, points, key="ctrl+shift+c", stop=None, chunk_size=25):
    """Hover each (rx, ry) and press ``key``: the clipboard at each point (the sync
    operator reads it and empties it).  ``stop(seen)`` ends it early.

    The key must be a real key press: an operator called from the sync operator
    (e.g. ui.copy_data_path_button) sees the button that was active last, still
    over a row the pointer has left, where the key goes to the button under it.
    """
    out = []
    for chunk in range(0, len(points), chunk_size):
        actions = []
        for rx, ry in points[chunk:chunk + chunk_size]:
            sx, sy = screen_xy(region, rx, ry)
            actions += [f"move {sx} {sy}", f"key {key}", "sync"]
        syncs = yield from act(*actions)
        out += [sync["clipboard"] for sync in syncs]
        if stop is not None and stop(out):
            break
    return out


def scan_column(region, rx, ys, key="ctrl+shift+c", stop=None):
    """:func:`scan_points` down a column: [(y, clipboard)]; with ``stop``, in smaller
    chunks so that it ends soon after the point."""
    out = yield from scan_points(region, [(rx, y) for y in ys], key,
                                 None if stop is None else lambda seen: stop(list(zip(ys, seen))),
                                 25 if stop is None else 12)
    return list(zip(ys[:len(out)], out))


def scan_runs(scan):
    return runs([{"v": v} for _y, v in scan], [y for y, _v in scan], "v")


def levels_row(columns):
    """The Levels field's row from step 02's Ctrl+Shift+C scan of the sidebar."""
    for column in columns:
        for run in column["runs"]:
            if run["value"] == "subdivision_shading.levels":
                return {"rx": column["rx"], "ry": (run["from"] + run["to"]) // 2}
    return None


def settings_of(props):
    """Every setting's value (to see that no click changed one by mistake)."""
    return {p.identifier: str(getattr(props, p.identifier)) for p in props.bl_rna.properties
            if not p.is_readonly and p.identifier not in ("rna_type", "status")}


def hud_region():
    _win, area, _ui, _main = view3d()
    return next((r for r in area.regions if r.type == 'HUD'), None)


def last_operator_levels():
    ops = bpy.context.window_manager.operators
    if not len(ops) or ops[-1].bl_idname != OPERATOR:
        return None
    return getattr(ops[-1].properties, "levels", None)


def redo_panel_steps(original, applied, apply_xy, rest):
    """08: the redo panel (HUD): open it, Levels 2 -> 1 there; 09: one Ctrl+Z."""
    vx, vy = rest
    win, area, ui, main = view3d()
    level1, level2 = original["corners"], applied["faces"]  # Catmull-Clark: 1 face a corner
    clicked_apply = False
    if len(bpy.data.objects[OBJECT].data.polygons) != level2 or last_operator_levels() != 2:
        # F3 (step 07) did not leave a level-2 run: Apply in the sidebar (real click)
        ax, ay = screen_xy(ui, apply_xy["rx"], apply_xy["ry"])
        yield from act(f"move {ax} {ay}", "click 1", f"move {vx} {vy}", "sync")
        yield from wait_faces(lambda f: f == level2, 15)
        clicked_apply = True
    before = mesh_state()
    hud = hud_region()
    info = {"clicked_apply": clicked_apply, "levels_before": last_operator_levels(),
            "faces_before": before["faces"], "hud_collapsed": region_rect(hud) if hud else None}
    levels_xy = None
    if hud is not None and hud.width > 1 and hud.height > 1:
        # collapsed, the HUD is its header alone: click the header's middle
        hx, hy = screen_xy(hud, hud.width // 2, hud.height - min(hud.height // 2, 12))
        yield from act(f"move {hx} {hy}", "click 1", "sync")
        info["header_clicked"] = [hx, hy]
        info["redo_panel_open"] = (yield from wait_draw(REDO_PREFIX)) is not None
        yield 0.3
        hud = hud_region()
        info["hud_open"] = region_rect(hud)
        # Ctrl+C over a field copies its value: the rows with a value, from the top
        rx = int(hud.width * 0.75)
        def two_values(seen):  # Levels is the first or second row with a value
            return sum(1 for run in scan_runs(seen) if run["value"]) >= 2 and not seen[-1][1]

        scan = yield from scan_column(hud, rx, list(range(hud.height - 26, 4, -4)), key="ctrl+c",
                                      stop=two_values)
        info["hud_scan"] = scan_runs(scan)
        info["hud_menus"] = []
        want = str(info["levels_before"])  # the rows whose value is the run's Levels first
        rows = sorted((r for r in info["hud_scan"] if r["value"]), key=lambda r: r["value"] != want)
        for i, run in enumerate(rows[:6]):
            ry = (run["from"] + run["to"]) // 2
            seen = yield from context_menu_at(hud, rx, ry, shot=None if i else "08_redo_context_menu")
            info["hud_menus"].append(seen)
            if "levels" in seen["props"]:
                levels_xy = {"rx": rx, "ry": ry}
                break
    info["levels_region_xy"] = levels_xy
    changed = False
    if levels_xy:
        # click the field (text editing, all selected), type 1, Enter: the redo runs
        lx, ly = screen_xy(hud, levels_xy["rx"], levels_xy["ry"])
        yield from act(f"move {lx} {ly}", "sleep 0.1", "shot 08a_redo_panel", "click 1",
                       "sleep 0.3", "key ctrl+a", "type 1", "key Return", "sync")
        changed = yield from wait_faces(lambda f: f == level1, 15)
    report("08_redo_panel", {**info, "faces_changed": changed,
                             "levels_after": last_operator_levels(), **mesh_state()})
    yield from act(f"move {vx} {vy}", "sync")
    yield from shot("08b_redo_levels_1")

    # 09: ONE Ctrl+Z: the redo replaced the run's undo step, so this is before the run
    yield from key_step("09_redo_undo", "ctrl+z", original["faces"], "faces_restored", (vx, vy))


def key_step(step, key, faces, flag, at):
    """A step that is one key over the viewport (undo, redo): press it at ``at``, wait
    for the mesh to have ``faces`` faces, report that as ``flag`` with the mesh's state,
    and take the step's screenshot."""
    vx, vy = at
    yield from act(f"move {vx} {vy}", f"key {key}", "sync")
    done = yield from wait_faces(lambda f: f == faces, 15)
    report(step, {flag: done, **mesh_state()})
    yield from shot(step)


def live_steps(original, live, levels_xy, rest):
    """10: the Live toggle clicked on; 11: Levels changed with Ctrl+Wheel; 12: Ctrl+Z."""
    vx, vy = rest
    win, area, ui, main = view3d()
    props = bpy.data.objects[OBJECT].subdivision_shading
    level1, level2 = original["corners"], 4 * original["corners"]
    lx, ly = screen_xy(ui, live["rx"], live["ry"])
    yield from act(f"move {lx} {ly}", "click 1", "sync")
    applied = yield from wait_faces(lambda f: f == level2, 20)
    report("10_live_on", {"clicked": [lx, ly], "faces_applied": applied, "live": props.live,
                          "levels": props.levels, **mesh_state(store_as="live_before")})
    yield from act(f"move {vx} {vy}", "sync")
    yield from shot("10_live_on")

    info = {"levels_region_xy": levels_xy, "method": None}
    followed = False
    if levels_xy:
        sx, sy = screen_xy(ui, levels_xy["rx"], levels_xy["ry"])
        # Ctrl+Wheel down over a number field steps it down by one
        yield from act(f"move {sx} {sy}", "sleep 0.2", "keydown ctrl", "click 5", "keyup ctrl",
                       "sync")
        info["method"] = "ctrl+wheel down"
        followed = yield from wait_faces(lambda f: f == level1, 8)
        if not followed and props.levels == 2:
            # the wheel did not reach the field: click it, type 1, Enter (still real input)
            yield from act(f"move {sx} {sy}", "click 1", "sleep 0.3", "key ctrl+a", "type 1",
                           "key Return", "sync")
            info["method"] = "click, type 1, Enter (Ctrl+Wheel changed nothing)"
            followed = yield from wait_faces(lambda f: f == level1, 8)
    report("11_live_levels", {**info, "faces_followed": followed, "live": props.live,
                              "levels": props.levels, **mesh_state(store_as="live_after")})
    STATE["live_status"] = props.status  # measured in step 14 (Restore clears it)
    yield from act(f"move {vx} {vy}", "sync")
    yield from shot("11_live_levels_1")

    # 12: Ctrl+Z once: Blender's undo step of the Levels change holds the re-applied
    # mesh, so undo brings back the step before: Levels 2 and its mesh
    yield from act(f"move {vx} {vy}", "key ctrl+z", "sync")
    back = yield from wait_faces(lambda f: f == level2, 15)
    props = bpy.data.objects[OBJECT].subdivision_shading  # undo replaced the data
    report("12_live_undo", {"faces_restored": back, "live": props.live, "levels": props.levels,
                            **mesh_state()})
    yield from shot("12_live_undo")


def restore_step(original, live, rest):
    """13: Restore in the cage box, found by its right-click menu, then clicked."""
    vx, vy = rest
    win, area, ui, main = view3d()
    rx = int((ui.width - 24) * 0.2)  # Restore is the first of three buttons in its row
    menus, found, scan = [], None, []
    command = "bpy.ops.object.subdivision_shading_restore_cage("
    if bpy.data.objects[OBJECT].subdivision_shading.cage is not None:
        # below the Apply row: the status line, the box's label, then its buttons;
        # Ctrl+Alt+Shift+P over a button copies its Python command
        def past_restore(seen):
            return any(v.startswith(command) for _y, v in seen) and not seen[-1][1].startswith(command)

        scan = yield from scan_column(ui, rx, list(range(live["ry"] - 20, max(live["ry"] - 200, 8), -5)),
                                      key=COPY_COMMAND_KEY, stop=past_restore)
        hits = [y for y, v in scan if v.startswith(command)]
        if hits:
            ry = (max(hits) + min(hits)) // 2
            # and Blender's right-click menu of that button names the same operator
            seen = yield from context_menu_at(ui, rx, ry, shot="13a_restore_menu")
            menus.append(seen)
            if RESTORE_OPERATOR in seen["operators"]:
                found = {"rx": rx, "ry": ry}
                STATE["restore_ry"] = ry
    restored = False
    if found:
        sx, sy = screen_xy(ui, found["rx"], found["ry"])
        yield from act(f"move {sx} {sy}", "click 1", f"move {vx} {vy}", "sync")
        restored = yield from wait_faces(lambda f: f == original["faces"], 15)
    props = bpy.data.objects[OBJECT].subdivision_shading
    report("13_restore", {"restore_region_xy": found, "scan": scan_runs(scan), "menus": menus,
                          "faces_restored": restored,
                          "live": props.live, **mesh_state()})
    yield from shot("13_restore")


def row_pitch(columns):
    """Pixels from one property row to the next, from step 02's scan of the sidebar."""
    centres = [(run["from"] + run["to"]) / 2 for column in columns[-1:] for run in column["runs"]
               if run["value"]]
    steps = [a - b for a, b in zip(centres, centres[1:])]
    return sorted(steps)[len(steps) // 2] if steps else 24


def gap_after_body(scan):
    """True once 24 px without a property follow a property row (samples 6 px apart)."""
    seen_prop, empty = False, 0
    for _y, value in scan:
        if value:
            seen_prop, empty = True, 0
        else:
            empty += 1
        if seen_prop and empty >= 4:
            return True
    return False


def sub_panel_step(live, rest):
    """14: open Subdivision, Normals, Blend and Viewport by clicking their headers.

    A header is no property, so Ctrl+Shift+C copies nothing over it; the draw probe
    says which sub-panel a click opened.  No click lands where Ctrl+Shift+C copied a
    property's path.  The first header is looked for below Apply (the cage is gone
    after step 13, so only labels lie between), nearest first to where Restore was;
    each next one below the body of the one just opened: a Ctrl+Shift+C scan from
    about its last row (its row count from the panel's own drawing, the row pitch
    from step 02) to the gap after it, then clicks in that gap.
    """
    vx, vy = rest
    win, area, ui, main = view3d()
    content = ui.width - 24
    scan_rx, click_rx = int(content * 0.8), int(content * 0.5)
    pitch = row_pitch(STATE.get("columns", []))
    rows = {}
    for item in sidebar_texts():
        if item.get("row") and item.get("section"):
            rows[item["section"]] = rows.get(item["section"], 0) + 1
    info = {"start_open": (yield from wait_draw(SIDEBAR_PREFIX)), "headers": {}, "clicks": [],
            "scans": {}, "pitch": pitch, "body_rows": rows}
    props = bpy.data.objects[OBJECT].subdivision_shading
    settings_before = settings_of(props)
    ok = props.cage is None and info["start_open"] == []

    def try_click(section, ry):
        """Click (click_rx, ry) unless a property is there: did ``section`` open?"""
        sx, sy = screen_xy(ui, click_rx, ry)
        copied = (yield from act(f"move {sx} {sy}", "key ctrl+shift+c", "sync"))[0]["clipboard"]
        entry = {"section": section, "ry": ry, "property": copied or None}
        info["clicks"].append(entry)
        if copied:
            return False
        expected = list(DRAWS[SIDEBAR_PREFIX]["open"])
        yield from act("click 1", "sync")
        entry["open"] = now = yield from wait_draw(SIDEBAR_PREFIX)
        if now is not None and section in now:
            return True
        if now is not None and now != expected:  # toggled another: click it back
            yield from act("click 1", "sync")
            yield from wait_draw(SIDEBAR_PREFIX)
        return False

    previous = None
    for section in SECTION_IDS if ok else ():
        found = None
        if previous is None:  # below Apply: the status line, the box's label, the headers
            top = live["ry"] - 20
            near = STATE.get("restore_ry", top)
            for ry in sorted(range(top, max(top - 160, 4), -6), key=lambda y: abs(y - near))[:16]:
                if (yield from try_click(section, ry)):
                    found = ry
                    break
        else:
            header, n = info["headers"][previous], rows.get(previous, 1)
            for top in (int(header - pitch * (n - 1) + pitch / 2), header - 12):  # then all
                scan = yield from scan_column(ui, scan_rx, list(range(top, 4, -6)),
                                              stop=gap_after_body)
                info["scans"].setdefault(section, []).append(scan_runs(scan))
                props_at = [y for y, value in scan if value]
                if not props_at:
                    continue  # started below the body: scan it all
                last_prop = min(props_at)
                gap = [y for y, value in scan if not value and y < last_prop]
                for ry in sorted(gap[:6], key=lambda y: abs(y - (last_prop - 14))):
                    if min(abs(ry - y) for y in props_at) >= 8 and (yield from try_click(section, ry)):
                        found = ry
                        break
                if found is not None:
                    break
        if found is None:
            break
        info["headers"][section] = found
        previous = section
    yield from act(f"move {vx} {vy}", "sync")
    info["open"] = yield from wait_draw(SIDEBAR_PREFIX)
    # the Levels field's extent, for the label widths: a Ctrl+Shift+C scan across its row
    levels = levels_ry = None
    for column in STATE.get("columns", []):
        for run in column["runs"]:
            if run["value"] == "subdivision_shading.levels":
                levels_ry = (run["from"] + run["to"]) // 2
    if levels_ry is not None:
        path = "subdivision_shading.levels"
        xs = list(range(4, ui.width - 4, 16))
        across = yield from scan_points(ui, [(x, levels_ry) for x in xs])
        hits = [x for x, value in zip(xs, across) if value == path]
        if hits:  # then each end to the pixel, halving the step
            edges = []
            for inside, outside in ((min(hits), min(hits) - 16), (max(hits), max(hits) + 16)):
                while abs(inside - outside) > 1:
                    middle = (inside + outside) // 2
                    value = (yield from scan_points(ui, [(middle, levels_ry)]))[0]
                    inside, outside = (middle, outside) if value == path else (inside, middle)
                edges.append(inside)
            levels = {"left": edges[0], "right": edges[1], "resolution": 1}
    # Restore (step 13) cleared the Live status with the result it told of; the fit of
    # a real status line is measured too, so the one step 11 showed is put back by
    # script now that the sub-panels are open (display only: no setting, no mesh; the
    # status lines lie below Apply, so the Levels field measured above stays put)
    if not props.status and STATE.get("live_status"):
        props.status = STATE["live_status"]
    yield from act(f"move {vx} {vy}", "sync")  # no button highlighted, no tooltip
    info["fit"] = label_fit(levels) if levels else None
    info["settings_unchanged"] = settings_of(props) == settings_before
    info["status"] = props.status
    info["faces"] = len(bpy.data.objects[OBJECT].data.polygons)
    info["ui_region"] = region_rect(ui)
    report("14_sub_panels", info)
    yield from shot("14_sub_panels")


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
