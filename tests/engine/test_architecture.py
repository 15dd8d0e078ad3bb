"""The add-on's rooms and what each may import (docs/architecture.md).

Parsed from the source text, so no module is imported (no bpy needed).  Each
module may import only modules of lower layers; the bpy-free modules import
no Blender module; every import of the add-on's own modules stands at the top
of its file (no lazy import to dodge a circle).
"""

import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

#: The add-on's modules, lowest layer first.  A module imports only from
#: layers below its own.
LAYERS = (
    ("ops_subdiv",),  # the numpy engine
    ("names", "messages", "cache", "cli_options"),  # bpy-free helpers of the Blender side
    ("preferences", "compat"),  # Blender: preferences; version differences
    ("attributes", "cage", "visualize"),  # Blender data: carried data, cages, colours
    ("mesh_io",),  # a mesh read for the engine and its result written back
    ("deform",),  # the deforming result: helper data and its Geometry Nodes modifier
    ("run",),  # a run: check, compute, write, Live
    ("properties",),  # the settings (Live re-applies through run)
    ("panels",),  # layout only
    ("operators",),  # the operator classes
    ("cli",),  # the command line
    ("__init__",),  # registration
)
LAYER_OF = {name: depth for depth, names in enumerate(LAYERS) for name in names}
BPY_FREE = {"ops_subdiv", "names", "messages", "cache", "cli_options"}
BLENDER_MODULES = {"bpy", "mathutils", "bmesh", "gpu", "bl_math", "addon_utils"}


def module_files():
    """``{module name: path}`` of the add-on (ops_subdiv counted as one module)."""
    files = {name[:-3]: os.path.join(ROOT, name) for name in os.listdir(ROOT)
             if name.endswith(".py")}
    files["ops_subdiv"] = os.path.join(ROOT, "ops_subdiv")
    return files


def python_sources(path):
    if os.path.isdir(path):
        return [os.path.join(path, name) for name in sorted(os.listdir(path))
                if name.endswith(".py")]
    return [path]


def own_imports(path, inside_engine=False):
    """``(module, line, at_top)`` for every import of the add-on's own modules."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), path)
    top = {id(node) for node in tree.body}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level > 0:
            if inside_engine:  # relative imports inside ops_subdiv stay inside it
                target = "ops_subdiv" if node.level == 1 else (node.module or "").split(".")[0]
                found.append((target, node.lineno, id(node) in top))
                continue
            if node.module:
                found.append((node.module.split(".")[0], node.lineno, id(node) in top))
            else:
                found.extend((alias.name, node.lineno, id(node) in top) for alias in node.names)
    return found


def top_level_imports(path):
    """Top-level names of every absolute import in a file."""
    with open(path, encoding="utf-8") as f:
        tree = ast.parse(f.read(), path)
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_every_module_has_a_layer():
    assert set(module_files()) == set(LAYER_OF)


@pytest.mark.parametrize("module", sorted(LAYER_OF))
def test_a_module_imports_only_from_lower_layers(module):
    path = module_files()[module]
    upward = []
    for source in python_sources(path):
        for target, line, _ in own_imports(source, inside_engine=module == "ops_subdiv"):
            if target not in LAYER_OF or LAYER_OF[target] >= LAYER_OF[module]:
                if not (module == "ops_subdiv" and target == "ops_subdiv"):
                    upward.append(f"{os.path.relpath(source, ROOT)}:{line} imports {target}")
    assert upward == []


@pytest.mark.parametrize("module", sorted(LAYER_OF))
def test_own_modules_are_imported_at_the_top_of_the_file(module):
    lazy = [f"{os.path.relpath(source, ROOT)}:{line} imports {target}"
            for source in python_sources(module_files()[module])
            for target, line, at_top in own_imports(source, module == "ops_subdiv")
            if not at_top]
    assert lazy == []


@pytest.mark.parametrize("module", sorted(BPY_FREE))
def test_bpy_free_modules_import_no_blender_module(module):
    found = {os.path.relpath(source, ROOT): sorted(top_level_imports(source) & BLENDER_MODULES)
             for source in python_sources(module_files()[module])
             if top_level_imports(source) & BLENDER_MODULES}
    assert found == {}


def test_the_engine_tier_imports_no_blender_module():
    tests = os.path.join(ROOT, "tests")
    files = [*python_sources(os.path.join(tests, "engine")), os.path.join(tests, "conftest.py"),
             os.path.join(tests, "meshes.py"), os.path.join(ROOT, "tools", "objfile.py")]
    found = {os.path.relpath(path, ROOT): sorted(top_level_imports(path) & BLENDER_MODULES)
             for path in files if top_level_imports(path) & BLENDER_MODULES}
    assert found == {}


def engine_graph():
    """``{module: set of modules}`` of the relative imports inside ops_subdiv."""
    graph = {}
    for source in python_sources(os.path.join(ROOT, "ops_subdiv")):
        name = os.path.basename(source)[:-3]
        with open(source, encoding="utf-8") as f:
            tree = ast.parse(f.read(), source)
        targets = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    targets.add(node.module.split(".")[0])
                else:
                    targets.update(alias.name for alias in node.names)
        graph[name] = targets - {name}
    return graph


def test_the_engine_has_no_import_circle():
    graph = engine_graph()
    state = {}

    def visit(node, path):
        if state.get(node) == "done":
            return None
        if state.get(node) == "open":
            return path[path.index(node):] + [node]
        state[node] = "open"
        for target in sorted(graph.get(node, ())):
            if target == "__init__" or target not in graph:
                continue
            cycle = visit(target, path + [node])
            if cycle:
                return cycle
        state[node] = "done"
        return None

    cycles = [cycle for node in sorted(graph) if node != "__init__"
              for cycle in [visit(node, [])] if cycle]
    assert cycles == []
