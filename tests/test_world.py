"""The world model: poses, derived features of components, explicit features, names."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lmobj.compiler import ast
from lmobj.compiler.diagnostics import Diagnostics
from lmobj.compiler.geometry import Pose, concat, matrix_to_quaternion, quaternion_to_matrix
from lmobj.compiler.parse import parse_world
from lmobj.compiler.source import SourceFile
from lmobj.compiler.world import FEATURES, Kind, build_world


def world(text: str):
    diags = Diagnostics()
    wf = parse_world(SourceFile.from_text("w.lmw", text), diags)
    w = build_world(wf, diags, base_dir=Path("."))
    assert not diags.has_errors, [d.message for d in diags]
    return w


def get(w, name: str, kinds=FEATURES | {Kind.REPERE, Kind.VECTEUR, Kind.SOLIDE, Kind.CONFIG}):
    diags = Diagnostics()
    e = w.resolve(ast.Name(name, span=None), frozenset(kinds), diags, "x")
    assert e is not None, [d.message for d in diags]
    return e


def test_box_derived_features():
    w = world("(SOLIDE s (BOITE b (DIMENSIONS 40 20 10) (POSE (100 0 0))))")
    top = get(w, "b.face-zp")
    assert top.kind is Kind.FACE and top.real and top.derived
    np.testing.assert_allclose(top.point, [100, 0, 5])
    np.testing.assert_allclose(top.vector, [0, 0, 1])
    np.testing.assert_allclose(sorted(map(tuple, top.polygon)), [(80, -10, 5), (80, 10, 5), (120, -10, 5), (120, 10, 5)])
    for name, normal in [("face-xp", (1, 0, 0)), ("face-xm", (-1, 0, 0)), ("face-ym", (0, -1, 0)), ("face-zm", (0, 0, -1))]:
        f = get(w, name)
        np.testing.assert_allclose(f.vector, normal)
        # counter-clockwise about the outward normal
        p = f.polygon
        assert np.dot(np.cross(p[1] - p[0], p[2] - p[1]), f.vector) > 0
    np.testing.assert_allclose(get(w, "sommet-pmm").point, [120, -10, -5])
    edge = get(w, "arete-xp-yp")  # along z at x = +20, y = +10
    assert edge.kind is Kind.ARETE
    np.testing.assert_allclose(edge.segment, [[120, 10, -5], [120, 10, 5]])
    np.testing.assert_allclose(edge.vector, [0, 0, 1])
    np.testing.assert_allclose(get(w, "s.b.centre").point, [100, 0, 0])
    assert get(w, "axe-y").kind is Kind.AXE and not get(w, "axe-y").real
    assert len([e for e in w.entities if e.derived and e.solid is get(w, 's')]) == 6 + 8 + 12 + 1 + 3


def test_cylinder_and_rotated_component():
    w = world("(SOLIDE s (CYLINDRE c (RAYON 5) (HAUTEUR 30) (POSE (0 0 0) (ROT (1 0 0) 90))))")
    axis = get(w, "axe")
    np.testing.assert_allclose(axis.vector, [0, -1, 0], atol=1e-12)  # z turned 90° about x
    top = get(w, "c.face-zp")
    assert top.disk_radius == 5 and top.polygon is None
    np.testing.assert_allclose(top.point, [0, -15, 0], atol=1e-12)


def test_polyhedron_names_and_orientation():
    w = world("(SOLIDE s (POLYEDRE t (SOMMETS (0 0 0) (10 0 0) (0 10 0) (0 0 10))"
              " (FACES (0 2 1) (0 1 3) (0 3 2) (1 2 3))))")
    np.testing.assert_allclose(get(w, "face-0").vector, [0, 0, -1])
    slanted = get(w, "face-3")
    np.testing.assert_allclose(slanted.vector, np.ones(3) / math.sqrt(3))
    assert {e.name for e in w.entities if e.kind is Kind.ARETE} == {
        "arete-0-1", "arete-0-2", "arete-0-3", "arete-1-2", "arete-1-3", "arete-2-3"}


def test_explicit_features_aliases_and_frames():
    w = world("""
      (SOLIDE bloc (POSE (1 2 3) (ROT (0 0 1) 90))
        (BOITE corps (DIMENSIONS 40 40 40))
        (ALIAS face-F1 corps.face-zm)
        (SOMMET p1 (-20 -20 -20)) (SOMMET p2 (-20 20 -20))
        (ARETE a1 p2 p1)
        (FACE f (0 0 20) (0 0 5) (POLYGONE (0 0 20) (0 1 20) (1 0 20)))
        (REPERE r (0 0 20) (0 1 0 0)))
      (REPERE r0 (COMPOSE (TRANSLAT (1 0 0) 10) (ROT (0 0 1) 90) (TRANSLAT (1 0 0) 5)))
    """)
    f1 = get(w, "face-F1")
    assert f1.kind is Kind.FACE and f1.alias_of is get(w, "corps.face-zm")
    a1 = get(w, "a1")
    np.testing.assert_allclose(a1.segment, [[-20, 20, -20], [-20, -20, -20]])
    np.testing.assert_allclose(a1.vector, [0, -1, 0])
    f = get(w, "bloc.f")
    np.testing.assert_allclose(f.vector, [0, 0, 1])  # normalised (W001)
    p = f.polygon  # reordered counter-clockwise about +z
    assert np.dot(np.cross(p[1] - p[0], p[2] - p[1]), [0, 0, 1]) > 0
    bloc = get(w, "bloc")
    np.testing.assert_allclose(bloc.pose.t, [1, 2, 3])
    np.testing.assert_allclose(bloc.pose.R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    # (COMPOSE a b c) is the product a · b · c: 10 along x, turn 90° about z, then 5 along the new x.
    r0 = get(w, "r0")
    np.testing.assert_allclose(r0.pose.t, [10, 5, 0], atol=1e-12)
    np.testing.assert_allclose(r0.pose.R @ [1, 0, 0], [0, 1, 0], atol=1e-12)
    assert r0.solid is None and r0.fixed and not bloc.fixed


def test_names_short_qualified_and_ambiguous():
    w = world("(SOLIDE a (BOITE b (DIMENSIONS 1 1 1))) (SOLIDE c (BOITE b (DIMENSIONS 1 1 1)))")
    diags = Diagnostics()
    assert w.resolve(ast.Name("face-zp", span=None), FEATURES, diags, "x") is None
    assert diags.items[0].code == "E102"
    assert "`a.b.face-zp` or `c.b.face-zp`" in diags.items[0].help
    assert get(w, "a.face-zp").qualified == "a.b.face-zp"
    assert get(w, "c.b.face-zp").solid.name == "c"
    assert get(w, "A.B.FACE-ZP").solid.name == "a"  # case-insensitive

    diags = Diagnostics()  # the second time (a remembered lookup) reports the same ambiguity
    assert w.resolve(ast.Name("face-zp", span=None), FEATURES, diags, "x") is None
    assert [d.code for d in diags.items] == ["E102"]


def test_remembered_lookups_are_not_shared_lists():
    """A lookup is remembered per name and owner; what it returns is the caller's own list."""
    w = world("(SOLIDE a (BOITE b (DIMENSIONS 1 1 1))) (SOLIDE c (BOITE b (DIMENSIONS 1 1 1)))")
    first = w.lookup(("face-zp",))
    assert len(first) == 2
    first.clear()
    assert len(w.lookup(("face-zp",))) == 2
    a = get(w, "a")
    assert [e.qualified for e in w.lookup(("face-zp",), within=a)] == ["a.b.face-zp"]
    assert len(w.lookup(("FACE-ZP",))) == 2  # the spelling folds, the remembered key does not matter


def test_default_robot():
    w = world("")
    assert w.robot.tool.name == "robot" and w.robot.tool.is_tool
    assert get(w, "r-robot").solid is w.robot.tool
    assert w.uncertainty == (1.0, 1.0)
    assert w.robot.description.dof == 6


def test_quaternion_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(200):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        q = q if q[0] >= 0 else -q
        R = quaternion_to_matrix(q)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(matrix_to_quaternion(R), q, atol=1e-12)


def test_concat_names_frames():
    rng = np.random.default_rng(1)
    a2b = Pose.from_quaternion(rng.normal(size=4), rng.normal(size=3))
    b2c = Pose.from_quaternion(rng.normal(size=4), rng.normal(size=3))
    x = rng.normal(size=3)
    np.testing.assert_allclose(concat(a2b, b2c).apply(x), b2c.apply(a2b.apply(x)))
    np.testing.assert_allclose(concat(a2b, a2b.inverse()).matrix(), np.eye(4), atol=1e-12)


@pytest.mark.parametrize("text, code", [
    ("(SOLIDE a (BOITE b (DIMENSIONS 0 1 1)))", "E601"),
    ("(SOLIDE a (FACE f (0 0 0) (0 0 1) (ARETES e1 e2 e3)) (ARETE e1 (0 0 0) (1 0 0)) (ARETE e2 (1 0 0) (0 1 0)) "
     "(ARETE e3 (0 1 0) (0 0 1)))", "E602"),
    ("(SOLIDE a (ARETE e s1 (1 0 0)))", "E101"),
    # an edge in error that bounds a face: its error only (the face's edges were read as None: E999)
    ("(SOLIDE a (FACE f (0 0 0) (0 0 1) (ARETES e1 e2 e3)) (ARETE e1 (0 0 0) (0 0 0)) (ARETE e2 (1 0 0) (0 1 0)) "
     "(ARETE e3 (0 1 0) (0 0 0)))", "E601"),
    ("(SOLIDE a (FACE f (0 0 0) (0 0 1) (ARETES e1 e2 e3)) (ARETE e1 s9 (1 0 0)) (ARETE e2 (1 0 0) (0 1 0)) "
     "(ARETE e3 (0 1 0) (0 0 0)))", "E101"),
    ("(INCERTITUDE -1 1)", "E601"),
])
def test_invalid_worlds(text, code):
    diags = Diagnostics()
    wf = parse_world(SourceFile.from_text("w.lmw", text), diags)
    build_world(wf, diags, base_dir=Path("."))
    assert [d.code for d in diags if d.is_error] == [code]


def test_face_from_edges():
    w = world("(SOLIDE a (FACE f (0 0 0) (0 0 1) (ARETES e1 e3 e2)) (ARETE e1 (0 0 0) (1 0 0)) "
              "(ARETE e2 (1 0 0) (0 1 0)) (ARETE e3 (0 1 0) (0 0 0)))")
    np.testing.assert_allclose(get(w, "f").polygon, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
