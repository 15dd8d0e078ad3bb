"""The scheme records (ops_subdiv.schemes) against facts known by hand."""

import dataclasses

import pytest

from meshes import cube, icosahedron
from ops_subdiv import CHOICES, SCHEMES, Scheme, SubdivisionError, subdivide
from ops_subdiv.topology import Topology


def test_the_three_schemes_in_menu_order():
    assert list(SCHEMES) == ["LOOP", "BUTTERFLY", "CATMULL_CLARK"]
    assert all(isinstance(s, Scheme) and s.name == name for name, s in SCHEMES.items())


def test_choices_of_scheme_are_the_records():
    assert CHOICES["scheme"] == tuple(SCHEMES)


def test_labels_and_face_types():
    assert {n: s.label for n, s in SCHEMES.items()} == {
        "LOOP": "Loop", "BUTTERFLY": "Butterfly", "CATMULL_CLARK": "Catmull-Clark"}
    assert {n: s.needs_triangles for n, s in SCHEMES.items()} == {
        "LOOP": True, "BUTTERFLY": True, "CATMULL_CLARK": False}


def test_regular_valences():
    # (interior, boundary): triangles 6 and 4, quads 4 and 3
    assert {n: s.regular_valence for n, s in SCHEMES.items()} == {
        "LOOP": (6, 4), "BUTTERFLY": (6, 4), "CATMULL_CLARK": (4, 3)}


def test_records_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        SCHEMES["LOOP"].label = "Other"


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY"])
def test_icosahedron_makes_80_triangles_at_level_1(scheme):
    p, cv, fo = icosahedron()
    assert (len(fo) - 1, len(cv)) == (20, 60)
    assert SCHEMES[scheme].faces_after(20, 60, 1) == 80
    assert subdivide(p, cv, fo, scheme=scheme, levels=1).n_faces == 80


@pytest.mark.parametrize("levels, faces", [(1, 24), (2, 96), (3, 384)])
def test_cube_makes_24_96_384_quads(levels, faces):
    p, cv, fo = cube()
    assert (len(fo) - 1, len(cv)) == (6, 24)
    assert SCHEMES["CATMULL_CLARK"].faces_after(6, 24, levels) == faces
    r = subdivide(p, cv, fo, scheme="CATMULL_CLARK", levels=levels)
    assert r.n_faces == faces
    assert set((r.face_offsets[1:] - r.face_offsets[:-1]).tolist()) == {4}


@pytest.mark.parametrize("scheme", ["LOOP", "BUTTERFLY"])
def test_triangle_schemes_refuse_quads_with_their_label(scheme):
    p, cv, fo = cube()
    label = SCHEMES[scheme].label
    with pytest.raises(SubdivisionError, match=f"^{label} subdivision needs triangles: 6 of 6"):
        SCHEMES[scheme].refine(Topology(len(p), cv, fo))
    with pytest.raises(SubdivisionError, match=f"^{label} subdivision needs triangles"):
        subdivide(p, cv, fo, scheme=scheme, levels=1)
