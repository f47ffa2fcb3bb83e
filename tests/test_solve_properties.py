"""Property tests of the solver on random worlds (hypothesis drives seeded numpy generators).

- single relations match docs/solver.md's rule for one relation, computed here independently (other formulas: quaternions
  from two vectors, least-squares intersections);
- random situations of 1–4 relations, consistent by construction around a random ground truth, are
  solved with every residual ≤ 1e-9; solving again from the result is the identity; results are
  bit-identical across runs; fully constrained situations return the ground truth from a nearby start;
- the answer is never farther (rotation, then motion) than SLSQP's nearest solution from the same start.

Hypothesis is derandomized here (tests/hypothesis_profiles.py); the `slow` tests draw ten times as many
examples, still derandomized (`-m slow`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from lmobj.compiler.solve import Geo, Rel, relation_residual, solve, solve_one


def unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def rotation(rng, max_angle=np.pi) -> np.ndarray:
    axis, angle = unit(rng), rng.uniform(0, max_angle)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def in_plane_basis(n):
    u = np.cross(n, [1.0, 0, 0]) if abs(n[0]) < 0.9 else np.cross(n, [0, 1.0, 0])
    u /= np.linalg.norm(u)
    return u, np.cross(n, u)


def random_geo(rng, shape: str, side: str, real: bool) -> Geo:
    p = rng.uniform(-100, 100, size=3)
    if shape == "point":
        return Geo("p", "point", real, side, p)
    if shape in ("line", "axis"):
        d = unit(rng)
        seg = None
        if real and shape == "line":
            s0, s1 = sorted(rng.uniform(-40, 40, size=2))
            seg = np.array([p + s0 * d, p + (s1 + 1) * d])
            p = seg[0]
        return Geo("l", shape, real and shape == "line", side, p, d, segment=seg)
    n = unit(rng)
    poly = None
    if real:
        u, w = in_plane_basis(n)
        a, b = rng.uniform(5, 40, size=2)
        poly = np.array([p - a * u - b * w, p + a * u - b * w, p + a * u + b * w, p - a * u + b * w])
    return Geo("f", "plane", real, side, p, n, polygon=poly)


# -- the rule for one relation (docs/solver.md), written again -------------------------------------------------------------

def quat_rotation(a, b) -> np.ndarray:
    """The smallest rotation from unit a to unit b, from the quaternion (1 + a·b, a × b)."""
    q = np.concatenate([[1 + a @ b], np.cross(a, b)])
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def spec_rule(a: Geo, b: Geo, oriented: bool, faces: bool):
    """(R, C, t) of docs/solver.md's rule for `a` on the mover and `b` fixed; None when the case is degenerate."""
    kind = f"{a.shape}-{b.shape}"
    mirror = {"line-point", "plane-point", "plane-line"}
    if kind in mirror:
        inner = spec_rule(b, a, oriented, faces)
        if inner is None:
            return None
        R, C, t = inner
        return R.T, C, -R.T @ t
    if kind.startswith("point"):
        R, C = np.eye(3), a.point
    elif kind == "line-line":
        v1, v2 = a.direction, b.direction
        target = v2 if oriented or v1 @ v2 >= 0 else -v2
        if np.linalg.norm(np.cross(v1, target)) < 1e-3 or v1 @ target < -0.999:
            return None
        # K1: least-squares feet of the common perpendicular.
        s, _ = np.linalg.lstsq(np.stack([v1, -v2], axis=1), b.point - a.point, rcond=None)[0]
        C = a.point + s * v1
        if a.segment is not None:
            length = np.linalg.norm(a.segment[1] - a.segment[0])
            C = a.segment[0] + np.clip((C - a.segment[0]) @ v1, 0, length) * v1
        R = quat_rotation(v1, target)
    elif kind == "line-plane":
        v1, n = a.direction, b.direction
        if abs(v1 @ n) < 1e-3 or abs(v1 @ n) > 0.999:
            return None
        target = (v1 - (v1 @ n) * n) / np.linalg.norm(v1 - (v1 @ n) * n)
        C = a.point + ((b.point - a.point) @ n) / (v1 @ n) * v1
        if a.segment is not None:
            length = np.linalg.norm(a.segment[1] - a.segment[0])
            C = a.segment[0] + np.clip((C - a.segment[0]) @ v1, 0, length) * v1
        R = quat_rotation(v1, target)
    else:  # plane-plane
        n1, n2 = a.direction, b.direction
        target = -n2 if faces or n1 @ n2 < 0 else n2
        if np.linalg.norm(np.cross(n1, target)) < 1e-3 or n1 @ target < -0.999:
            return None
        d = np.cross(n1, n2) / np.linalg.norm(np.cross(n1, n2))
        # A point of the intersection line: least squares on the two plane equations and d·x = d·a.point.
        x0 = np.linalg.solve(np.stack([n1, n2, d]), [n1 @ a.point, n2 @ b.point, d @ a.point])
        foot = x0  # the foot of a.point on the line
        if a.polygon is not None:
            side = np.cross(n1, d)
            sd = (a.polygon - x0) @ side
            C = foot if sd.min() <= 0 <= sd.max() else a.polygon[int(np.argmin(np.abs(sd)))]
        else:
            C = foot
        R = quat_rotation(n1, target)
    moved = R @ (a.point - C) + C
    if kind == "point-point":
        t = b.point - moved
    elif kind in ("point-line", "line-line"):
        w = b.point - moved
        t = w - (w @ b.direction) * b.direction
    else:
        t = ((b.point - moved) @ b.direction) * b.direction
    return R, C, t


PAIRS = [("point", "point"), ("point", "line"), ("point", "plane"), ("line", "point"), ("line", "line"),
         ("axis", "axis"), ("line", "plane"), ("plane", "point"), ("plane", "line"), ("plane", "plane")]


@settings(max_examples=examples(400))
@given(st.integers(0, 2 ** 32 - 1), st.sampled_from(PAIRS), st.booleans(), st.booleans())
def test_single_relation_matches_the_rule(seed, pair, real_a, real_b):
    rng = np.random.default_rng(seed)
    a = random_geo(rng, pair[0], "mover", real_a)
    b = random_geo(rng, pair[1], "fixed", real_b)
    rel = Rel(a, b, "(a SUR b)")
    expected = spec_rule(a, b, rel.oriented, rel.faces)
    if expected is None:
        return
    R, C, t = expected
    got = solve_one(rel).motion
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = R, C - R @ C + t
    np.testing.assert_allclose(got.pose().matrix(), pose, atol=1e-9)
    np.testing.assert_allclose(got.R, R, atol=1e-9)
    np.testing.assert_allclose(got.t, t, atol=1e-9)
    r = relation_residual(rel, got)
    assert r.distance <= 1e-9 and r.angle <= 1e-9


# -- consistent situations ---------------------------------------------------------------------------

def consistent(rng, kinds: list[str]):
    """Relations that all hold once the mover has moved by (Rt, tt), and that pose."""
    Rt = rotation(rng)
    tt = rng.uniform(-80, 80, size=3)

    def T(p):
        return Rt @ p + tt
    rels = []
    for kind in kinds:
        ma, fb = kind.split("-")
        real = bool(rng.integers(2))
        a = random_geo(rng, ma, "mover", real and ma != "axis")
        p_goal = T(a.point)
        if ma == "point":
            if fb == "point":
                b = Geo("q", "point", True, "fixed", p_goal)
            elif fb == "line":
                b = Geo("q", "line", False, "fixed", p_goal + 30 * (d := unit(rng)), d)
            else:
                n = unit(rng)
                u, _ = in_plane_basis(n)
                b = Geo("q", "plane", False, "fixed", p_goal + 25 * u, n)
        elif ma in ("line", "axis"):
            v_goal = Rt @ a.direction
            if fb == "point":
                b = Geo("q", "point", True, "fixed", p_goal + 17 * v_goal)
            elif fb in ("line", "axis"):
                sign = 1.0 if fb == "axis" else rng.choice([-1.0, 1.0])
                b = Geo("q", fb, False, "fixed", p_goal - 11 * v_goal, sign * v_goal)
            else:
                n = np.cross(v_goal, unit(rng))
                n /= np.linalg.norm(n)
                b = Geo("q", "plane", False, "fixed", p_goal + 9 * np.cross(n, v_goal), n)
        else:
            n_goal = Rt @ a.direction
            u, w = in_plane_basis(n_goal)
            if fb == "point":
                b = Geo("q", "point", True, "fixed", p_goal + 12 * u - 7 * w)
            elif fb == "line":
                d = np.cos(1.0) * u + np.sin(1.0) * w
                b = Geo("q", "line", False, "fixed", p_goal + 5 * w, d)
            else:
                real_b = a.real and bool(rng.integers(2))
                normal = -n_goal if real_b else rng.choice([-1.0, 1.0]) * n_goal
                b = Geo("q", "plane", real_b, "fixed", p_goal + 13 * u, normal)
        rels.append(Rel(a, b, f"({kind} #{len(rels)})"))
    return rels, Rt, tt


KINDS = ["point-point", "point-line", "point-plane", "line-point", "line-line", "axis-axis", "line-plane",
         "plane-point", "plane-line", "plane-plane"]


@settings(max_examples=examples(150))
@given(st.integers(0, 2 ** 32 - 1), st.lists(st.sampled_from(KINDS), min_size=1, max_size=4))
def test_consistent_situations_are_solved(seed, kinds):
    rng = np.random.default_rng(seed)
    rels, _, _ = consistent(rng, kinds)
    sol = solve(rels)
    assert sol.ok, (sol.method, sol.failure, kinds)
    for r in sol.residuals:
        assert r.distance <= 1e-9 and r.angle <= 1e-9, (r, kinds)
    # bit-identical when solved again
    again = solve(rels)
    assert np.array_equal(again.motion.pose().matrix(), sol.motion.pose().matrix())
    # and from the result, nothing more to do, to rounding relative to the coordinates involved (three
    # point-plane relations with residuals of 3e-11 mm are solved again with a 1.3e-9 mm move, seed
    # 536870912; three plane-point ones whose mover's centre is 270 m away with a 8.9e-8 mm one, 12329221)
    moved = [replace(r, a=r.a.moved(sol.motion)) for r in rels]
    still = solve(moved)
    assert still.ok and still.motion.angle <= 1e-9
    scale = max([float(np.linalg.norm(still.motion.C))] + [float(np.linalg.norm(g.point)) for r in moved
                                                          for g in (r.a, r.b)])
    assert np.linalg.norm(still.motion.t) <= 1e-8 + 1e-12 * scale, scale


@settings(max_examples=examples(100))
@given(st.integers(0, 2 ** 32 - 1), st.sampled_from([
    ["point-point", "point-point", "point-point"],
    ["plane-plane", "plane-plane", "plane-plane"],
    ["line-line", "point-point"],
    ["axis-axis", "point-plane", "point-line"],
    ["plane-plane", "line-line", "point-plane"],
]))
def test_fully_constrained_situations_return_the_ground_truth(seed, kinds):
    rng = np.random.default_rng(seed)
    while True:
        rels, Rt, tt = consistent(rng, kinds)
        # The mover starts near the ground truth: move it there, then off by a little.
        near_R, near_t = rotation(rng, max_angle=0.05), rng.uniform(-2, 2, size=3)
        pre = [replace(r, a=r.a.moved_pose(Rt, tt).moved_pose(near_R, near_t)) for r in rels] \
            if hasattr(Geo, "moved_pose") else None
        break
    from lmobj.compiler.solve import Motion
    truth = Motion(Rt, np.zeros(3), tt)
    offset = Motion(near_R, np.zeros(3), near_t)
    start = [replace(r, a=r.a.moved(truth).moved(offset)) for r in rels]
    sol = solve(start)
    assert sol.ok and sol.dof_left == 0, (kinds, sol.failure, sol.dof_left)
    # the solution undoes the offset: it brings the mover back onto the ground truth
    inverse = offset.inverse()
    np.testing.assert_allclose(sol.motion.pose().matrix(), inverse.pose().matrix(), atol=1e-7)
    del pre


@pytest.mark.slow
def test_many_consistent_situations_are_solved():
    """20,000 seeded situations of 1-4 relations. Every one is solved within the documented tolerance
    (ACCEPT_MM, ACCEPT_RAD), the same bits when solved again, and solved again from its own solution it
    moves by less than a hundredth of that tolerance. All but a rare few meet the test above's bars
    (residuals and that second move under 1e-9): the few are the known defects of issue 12 (a minimum within
    tolerance kept when no start up to the cube's rotations reaches an exact solution elsewhere, as
    test_a_consistent_situation_is_not_settled_... once was;
    a second move of 3.7e-7 rad on a nearly singular situation) and the test fails when they pass 0.25 %.
    Their count is printed."""
    from lmobj.compiler.solve import ACCEPT_MM, ACCEPT_RAD

    rng = np.random.default_rng(20261215)
    count, inexact = 20_000, []
    for _ in range(count):
        kinds = [str(k) for k in rng.choice(KINDS, size=int(rng.integers(1, 5)))]
        seed = int(rng.integers(0, 2 ** 32))
        rels, _, _ = consistent(np.random.default_rng(seed), kinds)
        sol = solve(rels)
        assert sol.ok, (seed, kinds, sol.method, sol.failure)
        dist = max(r.distance for r in sol.residuals)
        ang = max(r.angle for r in sol.residuals)
        assert dist <= ACCEPT_MM and ang <= ACCEPT_RAD, (seed, kinds, dist, ang)
        assert np.array_equal(solve(rels).motion.pose().matrix(), sol.motion.pose().matrix()), (seed, kinds)
        still = solve([replace(r, a=r.a.moved(sol.motion)) for r in rels])
        moved, turned = float(np.linalg.norm(still.motion.t)), still.motion.angle
        assert still.ok and moved <= ACCEPT_MM / 100 and turned <= ACCEPT_RAD / 100, (seed, kinds, moved, turned)
        scale = max([float(np.linalg.norm(still.motion.C))] + [float(np.linalg.norm(g.point)) for r in rels
                                                              for g in (r.a, r.b)])
        if max(dist, ang, turned) > 1e-9 or moved > 1e-8 + 1e-12 * scale:
            inexact.append((seed, kinds, dist, turned))
    print(f"\n{len(inexact)} of {count} solved within tolerance but not exactly: {inexact}")
    assert len(inexact) <= count // 400, inexact


def test_a_consistent_situation_that_needs_a_large_turn_is_solved():
    """Found by `-m slow` (profile thorough): every start up to the cube's 24 rotations led to a local
    minimum (residuals up to 3.2 mm); the rotations spread over the group find the 141° solution."""
    test_consistent_situations_are_solved.hypothesis.inner_test(
        174838, ["point-line", "point-line", "plane-point", "point-line"])


def test_a_consistent_situation_is_not_settled_within_tolerance_when_an_exact_solution_exists():
    """Found by `-m slow` under another Hypothesis version: the local solve ended 5.7-9 µm off (within
    ACCEPT_MM, so accepted) where a cube-rotation start reaches an exact solution. Such a minimum is now
    kept while the relations' own solutions and the cube's rotations look for an exact one (each start
    given up as it comes within 0.01 rad of the minimum), not the 96 rotations spread over the group:
    trying every start made situations consistent only to their written decimals 15x slower."""
    rels, _, _ = consistent(np.random.default_rng(12872), ["plane-line", "plane-line", "point-plane", "plane-line"])
    sol = solve(rels)
    assert sol.ok
    assert max(r.distance for r in sol.residuals) <= 1e-9


# -- the nearest solution, against SLSQP's from the same start ----------------------------------------

def _no_farther_than_slsqp(seed, kinds):
    pytest.importorskip("scipy")
    from reference_solvers import no_farther_than_slsqp
    rels, _, _ = consistent(np.random.default_rng(seed), kinds)
    sol = solve(rels)
    assert sol.ok, sol.failure
    assert no_farther_than_slsqp(rels, sol) is not False, (kinds, sol.motion.angle)


def test_the_nearest_solution_is_no_farther_than_slsqps_when_slsqp_trades_rotation_for_translation():
    # found by the property test below: SLSQP's rotation is 1.8e-8 rad larger and its translation 0.0085 mm
    # smaller; among rotations no larger than ours, SLSQP finds ours
    _no_farther_than_slsqp(4871, ["plane-line", "plane-point"])


# One relation follows the thesis's rule (rotation about the §4.4 centres), not the nearest solution, and is
# tested against it above: SLSQP's smaller translation of the features' mean is not the rule's.

@settings(max_examples=examples(40))
@given(st.integers(0, 2 ** 32 - 1), st.lists(st.sampled_from(KINDS), min_size=2, max_size=4))
def test_the_nearest_solution_is_never_farther_than_slsqps(seed, kinds):
    _no_farther_than_slsqp(seed, kinds)


@pytest.mark.slow
def test_the_nearest_solution_is_rarely_farther_than_slsqps():
    """Over 1,500 seeded situations of 2-4 relations, the known defect below (a first solution set that is
    not the nearest) stays as rare as it was measured: at most 1 % farther than SLSQP's (0.5 % measured
    by benchmarks/solver.py), and every other one no farther. The count is printed."""
    pytest.importorskip("scipy")
    from reference_solvers import no_farther_than_slsqp
    rng = np.random.default_rng(20261215)
    farther = []
    count = 1500
    for i in range(count):
        kinds = [str(k) for k in rng.choice(KINDS, size=int(rng.integers(2, 5)))]
        rels, _, _ = consistent(rng, kinds)
        sol = solve(rels)
        assert sol.ok, (i, kinds, sol.failure)
        if no_farther_than_slsqp(rels, sol) is False:
            farther.append((i, kinds, round(sol.motion.angle, 4)))
    print(f"\n{len(farther)} of {count} situations farther than SLSQP's: {farther}")
    assert len(farther) <= count // 100, farther


# Known: the local solve stops at the first solution set it reaches, whose smallest rotation need not be the
# smallest of all. benchmarks/solver.py (seed 0, 1,000 situations) found these five, where SLSQP's rotation
# is smaller (0.33 rad against 1.82 for the first); trying each relation's own solution as a start as well
# fixes two of them at 3-10x the time. Strict: the marker must go when they pass.
FARTHER_THAN_SLSQP = [261, 431, 494, 567, 796]


def _benchmark_situation(index: int):
    rng = np.random.default_rng(0)
    for _ in range(20):
        consistent(rng, ["plane-plane", "point-plane"])
    for _ in range(index + 1):
        n = int(rng.integers(1, 5))
        kinds = [str(k) for k in rng.choice(KINDS, size=n)]
        rels, _, _ = consistent(rng, kinds)
    return rels


@pytest.mark.xfail(strict=True, reason="the local solve's first solution set is not always the nearest (issue 12)")
@pytest.mark.parametrize("index", FARTHER_THAN_SLSQP)
def test_known_situations_where_slsqp_finds_a_smaller_rotation(index):
    pytest.importorskip("scipy")
    from reference_solvers import no_farther_than_slsqp
    rels = _benchmark_situation(index)
    sol = solve(rels)
    assert sol.ok
    assert no_farther_than_slsqp(rels, sol) is not False
