"""The solver, case by case: every relation type of docs/solver.md and the thesis's sub-cases (§3.5.2), with the
expected numbers worked out by hand."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lmobj.compiler.solve import Geo, Rel, relation_residual, solve, solve_one
from lmobj.compiler.solve_command import solve_situation

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
c30, s30 = math.cos(math.radians(30)), math.sin(math.radians(30))
c10, s10 = math.cos(math.radians(10)), math.sin(math.radians(10))


def pt(p, side="mover", real=True, name="p"):
    return Geo(name, "point", real, side, np.array(p, float))


def line(p, d, side="mover", real=False, segment=None, kind="line", name="d"):
    d = np.array(d, float) / np.linalg.norm(d)
    return Geo(name, kind, real, side, np.array(p, float), d,
               segment=None if segment is None else np.array(segment, float))


def plane(p, n, side="mover", real=False, polygon=None, name="f"):
    n = np.array(n, float) / np.linalg.norm(n)
    return Geo(name, "plane", real, side, np.array(p, float), n,
               polygon=None if polygon is None else np.array(polygon, float))


def frame(p, R, side="mover", name="r"):
    return Geo(name, "frame", False, side, np.array(p, float), rotation=np.array(R, float))


def fixed(g: Geo) -> Geo:
    from dataclasses import replace
    return replace(g, side="fixed")


def check(rel: Rel, *, angle=0.0, axis=None, centre=None, t=(0, 0, 0), warn=False):
    single = solve_one(rel)
    m = single.motion
    got_axis, got_angle = m.axis_angle()
    assert got_angle == pytest.approx(angle, abs=1e-12)
    if axis is not None:
        np.testing.assert_allclose(got_axis, axis, atol=1e-12)
    if centre is not None:
        np.testing.assert_allclose(m.C, centre, atol=1e-9)
    np.testing.assert_allclose(m.t, t, atol=1e-9)
    r = relation_residual(rel, m)
    assert r.distance <= 1e-9 and r.angle <= 1e-9, r
    assert bool(single.warnings) == warn
    return m


# -- point relations: translations only (§3.5.2) -----------------------------------------------------

def test_point_point():
    check(Rel(pt([1, 2, 3]), fixed(pt([4, 6, 3]))), t=(3, 4, 0))


def test_point_line():
    check(Rel(pt([0, 0, 5]), fixed(line([7, 0, 0], [1, 0, 0]))), t=(0, 0, -5))


def test_point_plane():
    check(Rel(pt([1, 1, 4]), fixed(plane([9, 9, 1], [0, 0, 1]))), t=(0, 0, -3))


def test_line_point_is_the_inverse_of_point_line():
    # (3 4 0) moving onto the line would go by (0 -4 5); the line moves the other way.
    check(Rel(line([0, 0, 5], [1, 0, 0]), fixed(pt([3, 4, 0]))), t=(0, 4, -5))


def test_plane_point_is_the_inverse_of_point_plane():
    check(Rel(plane([0, 0, 5], [0, 0, 1]), fixed(pt([1, 2, 3]))), t=(0, 0, -2))


# -- line-line: parallel, intersecting, skew (§3.5.2 cases 1-3) ---------------------------------------

def test_line_line_parallel_needs_no_rotation():
    check(Rel(line([0, 0, 5], [1, 0, 0]), fixed(line([0, 3, 0], [-1, 0, 0]))), t=(0, 3, -5))


def test_line_line_intersecting_turns_about_the_intersection():
    check(Rel(line([0, 0, 0], [1, 0, 0]), fixed(line([0, 0, 0], [c30, s30, 0]))),
          angle=math.radians(30), axis=(0, 0, 1), centre=(0, 0, 0), t=(0, 0, 0))


def test_line_line_takes_the_nearer_sense():
    check(Rel(line([0, 0, 0], [1, 0, 0]), fixed(line([0, 0, 0], [-c30, -s30, 0]))),
          angle=math.radians(30), axis=(0, 0, 1), centre=(0, 0, 0))


def test_line_line_edge_turns_about_its_point_nearest_the_intersection():
    # The edge runs from x = 10 to 20: the intersection (the origin) is clamped to (10 0 0) (§4.4).
    edge = line([10, 0, 0], [1, 0, 0], real=True, segment=[[10, 0, 0], [20, 0, 0]])
    check(Rel(edge, fixed(line([0, 0, 0], [c30, s30, 0]))), angle=math.radians(30), axis=(0, 0, 1),
          centre=(10, 0, 0), t=(-10 * (1 - c30 ** 2), 10 * c30 * s30, 0))


def test_line_line_skew_turns_about_the_common_perpendicular():
    # Common perpendicular: the z axis; K1 = origin; then up 10 mm onto D2.
    check(Rel(line([0, 0, 0], [1, 0, 0]), fixed(line([0, 0, 10], [0, 1, 0]))),
          angle=math.pi / 2, axis=(0, 0, 1), centre=(0, 0, 0), t=(0, 0, 10))


def test_axis_on_axis_keeps_the_sense_and_warns_on_a_half_turn():
    a = line([0, 0, 0], [1, 0, 0], kind="axis")
    b = fixed(line([0, 5, 0], [-1, 0, 0], kind="axis"))
    check(Rel(a, b), angle=math.pi, axis=(0, 0, 1), centre=(0, 0, 0), t=(0, 5, 0), warn=True)


# -- line-plane: parallel, secant (§3.5.2) -----------------------------------------------------------

def test_line_plane_parallel():
    check(Rel(line([0, 0, 5], [1, 0, 0]), fixed(plane([0, 0, 0], [0, 0, 1]))), t=(0, 0, -5))


def test_line_plane_secant_turns_about_the_intersection():
    check(Rel(line([0, 0, 0], [c30, 0, s30]), fixed(plane([0, 0, 0], [0, 0, 1]))),
          angle=math.radians(30), axis=(0, 1, 0), centre=(0, 0, 0), t=(0, 0, 0))


def test_line_plane_edge_centre_is_clamped_to_the_edge():
    a, b = np.array([5 * c30, 0, 5 * s30]), np.array([10 * c30, 0, 10 * s30])
    edge = line(a, [c30, 0, s30], real=True, segment=[a, b])
    check(Rel(edge, fixed(plane([0, 0, 0], [0, 0, 1]))), angle=math.radians(30), axis=(0, 1, 0),
          centre=a, t=(0, 0, -2.5))


def test_line_normal_to_plane_is_degenerate_and_warns():
    # perpendicular(z) is z × x = y: the line turns from z to y about -x, centred where it meets the plane.
    check(Rel(line([0, 0, 0], [0, 0, 1]), fixed(plane([0, 0, -10], [0, 0, 1]))), angle=math.pi / 2,
          axis=(-1, 0, 0), centre=(0, 0, -10), t=(0, 0, 0), warn=True)


def test_plane_line_is_the_inverse_of_line_plane():
    # The line meets the plane z = 0 at X = (-20 cos 30, 0, 0); the plane turns -30° about y there.
    m = check(Rel(plane([0, 0, 0], [0, 0, 1]), fixed(line([0, 0, 10], [c30, 0, s30]))),
              angle=math.radians(30), axis=(0, -1, 0), centre=(-20 * c30, 0, 0), t=(0, 0, 0))
    np.testing.assert_allclose(m.R @ [0, 0, 1], [-s30, 0, c30], atol=1e-12)


# -- plane-plane: parallel, secant, orientation (thesis §3.5.2, docs/solver.md) -------------------------------------

def test_faces_parallel_and_opposite():
    check(Rel(plane([0, 0, 5], [0, 0, -1], real=True), fixed(plane([0, 0, 0], [0, 0, 1], real=True))),
          t=(0, 0, -5))


def test_faces_looking_the_same_way_are_turned_over_with_a_warning():
    # Half a turn about perpendicular(z) = y, centred on the face's point, then down 5 mm.
    check(Rel(plane([0, 0, 5], [0, 0, 1], real=True), fixed(plane([0, 0, 0], [0, 0, 1], real=True))),
          angle=math.pi, axis=(0, 1, 0), centre=(0, 0, 5), t=(0, 0, -5), warn=True)


def test_virtual_planes_take_the_nearer_orientation():
    m = check(Rel(plane([0, 0, 0], [0, s10, c10]), fixed(plane([0, 0, 0], [0, 0, -1]))),
              angle=math.radians(10), axis=(1, 0, 0))  # n1 × (+z): +10° about +x
    np.testing.assert_allclose(m.R @ [0, s10, c10], [0, 0, 1], atol=1e-12)


def test_faces_secant_turn_about_the_polygon_point_nearest_the_intersection_line():
    # F is tilted 10° about y around (0 0 20); its planes meets z = 0 on the line x = -20 cot 10°. The
    # polygon's nearest vertices to that line are at x = -20 cos 10°, z = 20 - 20 sin 10°.
    n = np.array([s10, 0, -c10])
    u = np.array([c10, 0, s10])
    centre = np.array([0, 0, 20.0])
    poly = [centre - 20 * u - [0, 20, 0], centre + 20 * u - [0, 20, 0], centre + 20 * u + [0, 20, 0],
            centre - 20 * u + [0, 20, 0]]
    face = plane(centre, n, real=True, polygon=poly)
    big = plane([0, 0, 0], [0, 0, 1], real=True, polygon=[[-500, -500, 0], [500, -500, 0], [500, 500, 0], [-500, 500, 0]])
    m = check(Rel(face, fixed(big)), angle=math.radians(10), axis=(0, 1, 0), t=(0, 0, -(20 - 20 * s10)))
    np.testing.assert_allclose(m.C[[0, 2]], [-20 * c10, 20 - 20 * s10], atol=1e-9)


def test_virtual_plane_turns_about_the_foot_of_its_point_on_the_intersection():
    n = np.array([s10, 0, -c10])
    m = check(Rel(plane([0, 0, 20], n), fixed(plane([0, 0, 0], [0, 0, 1]))), angle=math.radians(10),
              axis=(0, 1, 0), t=(0, 0, 0))
    np.testing.assert_allclose(m.C, [-20 * c10 / s10, 0, 0], atol=1e-9)


def test_frame_on_frame():
    Rz = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]
    check(Rel(frame([1, 2, 3], np.eye(3)), fixed(frame([4, 5, 6], Rz))), angle=math.pi / 2, axis=(0, 0, 1),
          centre=(1, 2, 3), t=(3, 3, 3))


# -- several relations --------------------------------------------------------------------------------

def corner(start_rotation_deg=(3, -4, 2), offset=(6, 6, 8)):
    """Annexe A's cube (40 mm) and corner, the cube off its goal by a rotation and an offset."""
    from lmobj.compiler.geometry import axis_angle_to_matrix
    R = np.eye(3)
    for axis, deg in zip(np.eye(3)[::-1], start_rotation_deg):
        R = R @ axis_angle_to_matrix(axis, math.radians(deg))
    goal = np.array([20.0, 20, 20])
    c = goal + offset

    def face(local_point, local_normal, name):
        return Geo(name, "plane", True, "mover", R @ np.array(local_point, float) + c, R @ np.array(local_normal, float))
    return [Rel(face([0, 0, -20], [0, 0, -1], "F1"), plane([0, 0, 0], [0, 0, 1], "fixed", True, name="B1"), "(F1 SUR B1)"),
            Rel(face([-20, 0, 0], [-1, 0, 0], "F2"), plane([0, 0, 0], [1, 0, 0], "fixed", True, name="B2"), "(F2 SUR B2)"),
            Rel(face([0, -20, 0], [0, -1, 0], "F3"), plane([0, 0, 0], [0, 1, 0], "fixed", True, name="B3"), "(F3 SUR B3)")], c, R


def test_corner_is_fixed_and_solved_exactly():
    rels, c, R = corner()
    sol = solve(rels)
    assert sol.ok and sol.method == "exact" and sol.dof_left == 0
    np.testing.assert_allclose(sol.motion.apply(c), [20, 20, 20], atol=1e-9)
    np.testing.assert_allclose(sol.motion.R @ R, np.eye(3), atol=1e-9)


def test_thesis_failure_case_fails_sequentially_and_is_solved():
    world = EXAMPLES / "figure-3-4" / "figure-3-4.lmw"
    sit = "((PA1 SUR DB1) (PA2 SUR DB2))"
    seq = solve_situation(world, sit, method="sequential")
    assert not seq.ok and [d.code for d in seq.diagnostics] == ["E802"]
    auto = solve_situation(world, sit)
    assert auto.ok and auto.diagnostics == []
    assert auto.result["method"] == "global" and auto.result["dof_left"] == 2
    assert max(r["distance_mm"] for r in auto.result["residuals"]) <= 1e-9


def test_figure_3_2_sequential_example():
    world = EXAMPLES / "figure-3-2" / "figure-3-2.lmw"
    sit = "((face-dessous-A SUR face-dessus-B) (point-A SUR arête-inclinée-B))"
    seq = solve_situation(world, sit, method="sequential")
    assert seq.ok, [d.message for d in seq.diagnostics]
    assert seq.result["dof_left"] == 1
    # point-A ends on the top corner of B where the inclined edge meets the top face: (40 -40 0) in B,
    # B's frame being at (480 0 40).
    (a,) = [e for e in seq.result["entities"] if e["name"] == "A.point-A"]
    from lmobj.compiler.geometry import Pose
    m = np.array(seq.result["transform_world"])
    np.testing.assert_allclose(Pose(m[:3, :3], m[:3, 3]).apply(np.array(a["point"])), [520, -40, 40], atol=1e-9)


def test_inconsistent_situation_names_the_conflicting_relations():
    world = EXAMPLES / "annexe-a" / "annexe-a.lmw"
    out = solve_situation(world, "((face-F1 SUR face-B1) (face-F1 SUR face-B2))")
    assert not out.ok
    (d,) = out.diagnostics
    assert d.code == "E801" and len(d.labels) >= 1
    assert all("off by" in lab.message for lab in d.labels)


def test_satisfied_situation_is_the_identity():
    rels, c, R = corner()
    sol = solve(rels)
    from dataclasses import replace
    moved = [replace(r, a=r.a.moved(sol.motion)) for r in rels]
    again = solve(moved)
    assert again.ok and again.motion.angle <= 1e-9
    np.testing.assert_allclose(again.motion.t, 0, atol=1e-9)


def test_results_are_bit_identical():
    rels, _, _ = corner()
    a, b = solve(rels), solve(rels)
    assert np.array_equal(a.motion.pose().matrix(), b.motion.pose().matrix())


# -- known wrong answers of the former global method (regression tests) --------------------------------

def test_points_on_the_three_corner_faces_are_reached_by_a_pure_translation():
    # Three point-plane relations whose normals span space: a translation alone satisfies them, so the
    # nearest solution turns nothing (the former weighted search turned the cube 0.68 degrees).
    world = EXAMPLES / "annexe-a" / "annexe-a.lmw"
    out = solve_situation(world, "((point-P1 SUR face-B1) (point-P2 SUR face-B2) (point-P3 SUR face-B3))")
    assert out.ok, [d.message for d in out.diagnostics]
    assert out.result["rotation_angle"] == 0.0
    assert max(r["distance_mm"] for r in out.result["residuals"]) <= 1e-9
    # the smallest translation: the one that moves each point straight onto its wall (the floor, the
    # walls x = 0 and y = 0 of the corner turned 20 degrees about z)
    assert np.linalg.norm(out.result["translation"]) == pytest.approx(340.2, abs=0.05)


def test_the_generators_situation_424189_is_solved():
    # consistent by construction (tests/test_solve_properties.py), but "no motion satisfies every relation"
    # for the former method
    import sys
    sys.path.insert(0, str(Path(__file__).parent))
    from test_solve_properties import consistent
    rels, _, _ = consistent(np.random.default_rng(424189), ["point-line", "plane-point", "point-line", "line-point"])
    sol = solve(rels)
    assert sol.ok, sol.failure
    assert max(max(r.distance, r.angle) for r in sol.residuals) <= 1e-9


# Two lines through two points and a point on a point: the pose is fixed with one equation to spare. The
# coordinates are written with 9 decimals: the situation is consistent to about 2e-9 mm only.
SPARE = """(ROBOT pince (OUTIL r-robot) (CONFIG-INITIALE (0 30 100 0 50 0)))
(SOLIDE A (POSE (0 0 0))
  (DROITE l1 (43.944101495 57.492698241 -44.968389452) (0.869555909 0.148364193 0.471020792))
  (DROITE l2 (36.967419830 57.013049961 -17.468711532) (-0.779486234 -0.618379176 0.100042022))
  (POINT p (30.993973053 15.418907527 13.621597629)))
(SOLIDE B FIXE (POSE (0 0 0))
  (POINT q1 (77.631954413 141.147341758 -13.641303450))
  (POINT q2 (57.375817068 122.788379703 21.885175769))
  (POINT q3 (76.773360122 101.698502471 50.240160438)))
"""


@pytest.mark.parametrize("decimals", [9, 3])
def test_a_situation_with_an_equation_to_spare_holds_within_the_documented_tolerance(tmp_path, decimals):
    import re

    from lmobj.compiler.solve import ACCEPT_MM, ACCEPT_RAD
    text = re.sub(r"-?\d+\.\d+", lambda m: f"{float(m.group()):.{decimals}f}", SPARE)
    world = tmp_path / "spare.lmw"
    world.write_text(text, encoding="utf-8")
    out = solve_situation(world, "((l1 SUR q1) (l2 SUR q2) (p SUR q3))")
    assert out.ok and out.diagnostics == [], [(d.code, d.message) for d in out.diagnostics]
    assert out.result["dof_left"] == 0
    worst = max(r["distance_mm"] for r in out.result["residuals"])
    assert worst <= (1e-8 if decimals == 9 else ACCEPT_MM)
    assert max(r["angle_rad"] for r in out.result["residuals"]) <= ACCEPT_RAD
