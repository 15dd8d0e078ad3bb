"""The numeric companion to the figures: how fast the normals turn near irregular vertices.

For each mesh and scheme the engine subdivides the mesh once with the
surface normals and once with subdivision shading (normals from level 0 and
from level 1), and docs/smoothness.py measures every interior irregular
vertex: the largest normal rate (angle per unit length) on the edges of its
2-ring, over the median of the same quantity over all vertices.  The table
gives the mean and the 90th percentile over the irregular vertices; 1 means
"as smooth as a typical vertex".

Run on its own (numpy and the engine only)::

    .venv/bin/python docs/smoothness_table.py
"""

import os
import sys

import numpy as np

DOCS = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, DOCS)
sys.path.insert(0, os.path.dirname(DOCS))  # the engine, ops_subdiv/
import _meshes  # noqa: E402
import smoothness  # noqa: E402
from ops_subdiv import Topology, irregular_vertices, subdivide  # noqa: E402

#: (mesh label, mesh source, scheme, levels); an int source is the valence of a
#: sphere cap (docs/_meshes.py: pole_patch), where every normal of the exact
#: surface turns at the same rate, so the ideal ratio is 1.
CASES = (
    ("Kenney character (550 tris)", "kenney_character.obj", "LOOP", 3),
    ("Kenney character", "kenney_character.obj", "BUTTERFLY", 3),
    ("hand, open (1602 tris)", "hand_lowres.obj", "LOOP", 3),
    ("hand, open", "hand_lowres.obj", "BUTTERFLY", 3),
    ("Spot control mesh (180 faces)", "spot_control_mesh.obj", "CATMULL_CLARK", 3),
    ("sphere cap, one valence-3 vertex", 3, "CATMULL_CLARK", 4),
    ("sphere cap, one valence-5 vertex", 5, "CATMULL_CLARK", 4),
    ("sphere cap, one valence-8 vertex", 8, "CATMULL_CLARK", 4),
)

#: Radius of the sphere the caps lie on (the caps have radius 1.6).
SPHERE_RADIUS = 2.5


def load(source):
    """Mesh arrays from an OBJ in docs/meshes, or a sphere cap of that valence."""
    if isinstance(source, int):
        return _meshes.pole_patch(source, sphere=SPHERE_RADIUS)
    return _meshes.read_obj(os.path.join(DOCS, "meshes", source))


def measure(source, scheme, levels, rings=2):
    """Irregularity ratios for surface normals and subdivision shading.

    Returns
    -------
    n_irregular : int
    ratios : dict
        ``'surface'``, ``'level 0'``, ``'level 1'`` -> (S,) ratios.
    """
    positions, corner_verts, face_offsets = load(source)
    ratios = {}
    for normal_level in (0, 1):
        result = subdivide(positions, corner_verts, face_offsets, scheme=scheme,
                           levels=levels, normal_level=normal_level)
        topo = Topology(len(result.positions), result.corner_verts, result.face_offsets)
        irregular = irregular_vertices(topo, scheme) & ~topo.boundary_vert
        if normal_level == 0:
            ratios["surface"] = smoothness.irregularity_ratios(
                result.positions, result.edges, result.surface_normals, irregular, rings)
        ratios[f"level {normal_level}"] = smoothness.irregularity_ratios(
            result.positions, result.edges, result.subdivided_normals, irregular, rings)
    return int(irregular.sum()), ratios


def rows():
    """One row per case: label, scheme, levels, count, and (mean, p90) per normal field."""
    out = []
    for label, source, scheme, levels in CASES:
        count, ratios = measure(source, scheme, levels)
        stats = {key: (float(np.mean(r)), float(np.percentile(r, 90)))
                 for key, r in ratios.items()}
        out.append((label, scheme, levels, count, stats))
    return out


SCHEME_NAMES = {"LOOP": "Loop", "BUTTERFLY": "Butterfly", "CATMULL_CLARK": "Catmull-Clark"}


def markdown(table_rows):
    """The table as Markdown, cells "mean / 90th percentile" (one value for one vertex)."""
    lines = [
        "| mesh | scheme | levels | irregular vertices | surface normals | "
        "subdivision shading, normal level 0 | normal level 1 |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, scheme, levels, count, stats in table_rows:
        cells = [f"{stats[k][0]:.2f}" if count == 1 else f"{stats[k][0]:.2f} / {stats[k][1]:.2f}"
                 for k in ("surface", "level 0", "level 1")]
        lines.append(f"| {label} | {SCHEME_NAMES[scheme]} | {levels} | {count} | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown(rows()))
