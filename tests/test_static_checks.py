"""The static checks after lowering (compiler/static_checks.py): reach (E951), transfers through FIXE solids
(E952), landing points on bounded faces (E953), plausible contact searches (W951, W952); the geometry they
rest on (compiler/convex.py's separating-axis depth, the clamped spline of the simulator's joint paths)
against the libraries the simulator uses; every shipped program is clean."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT
from lmobj.compiler import convex
from lmobj.compiler.geometry import Pose, axis_angle_to_matrix
from lmobj.compiler.pipeline import compile_program
from lmobj.compiler.static_checks import clamped_spline, polygon_distance

STATIC = {"E951", "E952", "E953", "E955", "W951", "W952"}

#: a table, a 40 mm cube on it, a FIXE wall 100 mm beyond the cube in +x and a FIXE plate with a small top
WORLD = """
(INCERTITUDE 1.0 1.0)
(ROBOT pince (OUTIL r-robot) (CONFIG-INITIALE c0))
(SOLIDE table FIXE (POSE (550 0 -20))
  (BOITE plateau (DIMENSIONS 800 1000 40))
  (ALIAS dessus plateau.face-zp))
(SOLIDE cube (POSE (350 100 20))
  (BOITE corps (DIMENSIONS 40 40 40))
  (ALIAS dessous corps.face-zm)
  (ALIAS cote corps.face-xp)
  (REPERE r-prise (0 0 20) (0 1 0 0)))
(SOLIDE mur FIXE (POSE (490 100 50))
  (BOITE corps (DIMENSIONS 20 200 100))
  (ALIAS face-mur corps.face-xm))
(SOLIDE plot FIXE (POSE (400 -150 10))
  (BOITE corps (DIMENSIONS 30 30 20))
  (ALIAS dessus-plot corps.face-zp))
(REPERE r-haut (350 100 150) (0 1 0 0))
(REPERE r-loin (1500 0 150) (0 1 0 0))
(REPERE r-au-dessus-plot (400 -150 100) (0 1 0 0))
(CONFIG c0 (0 30 100 0 50 0))
"""


def compile_(tmp_path: Path, text: str, *, world: str = WORLD, stop_after: str = "static"):
    (tmp_path / "w.lmw").write_text(world, encoding="utf-8")
    path = tmp_path / "p.lmo"
    path.write_text('(INIT-GEO "w.lmw")\n' + text, encoding="utf-8")
    return compile_program(path, target=None, stop_after=stop_after)


def codes(result) -> list[tuple[str, int]]:
    return [(d.code, d.span.file.line_col(d.span.start)[0]) for d in result.diagnostics if d.code in STATIC]


# -- the geometry -----------------------------------------------------------------------------------------

def test_separating_axis_depth_is_pybullets_penetration_depth():
    """Random boxes, prisms (cylinders) and hulls, placed at random: SAT's depth is the distance PyBullet's
    GJK/EPA reports (collision margins off, as the simulator sets them for hulls), to 0.02 mm."""
    import pybullet as p

    rng = np.random.default_rng(7)
    cid = p.connect(p.DIRECT)
    try:
        def body(piece, pose):
            shape = p.createCollisionShape(p.GEOM_MESH, vertices=(pose.apply(piece.vertices) * 0.001).tolist(),
                                           physicsClientId=cid)
            uid = p.createMultiBody(0, shape, physicsClientId=cid)
            p.changeDynamics(uid, -1, collisionMargin=0.0, physicsClientId=cid)
            return uid

        wedge = ([(0, -30, 0), (80, -30, 0), (80, -30, 21), (0, 30, 0), (80, 30, 0), (80, 30, 21)],
                 [(0, 3, 4, 1), (0, 1, 2), (3, 5, 4), (1, 4, 5, 2), (0, 2, 5, 3)])
        compared = 0
        for k in range(150):
            a = [convex.box(*rng.uniform(10, 60, 3)), convex.cylinder(rng.uniform(5, 30), rng.uniform(10, 60)),
                 convex.polyhedron(*wedge)][k % 3]
            b = [convex.box(*rng.uniform(10, 60, 3)), convex.polyhedron(*wedge)][k % 2]
            pa = Pose(axis_angle_to_matrix(rng.normal(size=3), rng.uniform(0, math.pi)), rng.normal(size=3) * 15)
            pb = Pose(axis_angle_to_matrix(rng.normal(size=3), rng.uniform(0, math.pi)), np.zeros(3))
            d = convex.depths(a, pa.R[None], pa.t[None], convex.place(b, pb.R, pb.t), margin=100.0)[0]
            ua, ub = body(a, pa), body(b, pb)
            points = p.getClosestPoints(ua, ub, 0.2, physicsClientId=cid)
            p.removeBody(ua, physicsClientId=cid)
            p.removeBody(ub, physicsClientId=cid)
            ref = -min(c[8] for c in points) * 1000.0 if points else -math.inf
            if d > 0 or ref > 0:  # overlapping: the depths agree
                compared += 1
                assert abs(d - ref) < 0.02, (k, d, ref)
        assert compared > 80
    finally:
        p.disconnect(cid)


def test_cylinder_prism_is_within_a_tenth_of_a_millimetre_of_the_cylinder():
    c = convex.cylinder(35.0, 30.0)
    r = np.linalg.norm(c.vertices[:, :2], axis=1)
    inner = r.max() * math.cos(math.pi / convex.CYLINDER_SIDES)
    assert abs(r.max() - 35.0) < 0.1 and abs(inner - 35.0) < 0.1


def test_clamped_spline_is_scipys_as_toppra_uses_it():
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(3)
    for n in (2, 3, 6):
        s = np.concatenate([[0.0], np.sort(rng.uniform(0, 1, n - 2)), [1.0]])
        y = rng.normal(size=(n, 6))
        x = np.linspace(0, 1, 57)
        np.testing.assert_allclose(clamped_spline(s, y)(x), CubicSpline(s, y, bc_type="clamped")(x), atol=1e-12)


def test_polygon_distance():
    square = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], float)
    z = np.array([0.0, 0.0, 1.0])
    assert polygon_distance(np.array([5, 5, 0.0]), square, z) == 0.0
    assert polygon_distance(np.array([13, 5, 0.0]), square, z) == pytest.approx(3.0)
    assert polygon_distance(np.array([13, 14, 0.0]), square, z) == pytest.approx(5.0)
    ell = np.array([[0, 0, 0], [10, 0, 0], [10, 4, 0], [4, 4, 0], [4, 10, 0], [0, 10, 0]], float)  # not convex
    assert polygon_distance(np.array([7, 7, 0.0]), ell, z) == pytest.approx(3.0)


def test_the_runtime_uses_the_shared_kinematics_and_paths():
    """The checks solve the same inverse kinematics through the same waypoints as the simulator: one code."""
    from lmobj.compiler import arm as shared
    from lmobj.runtime import arm, motion

    assert arm.Arm is shared.Arm and arm.Unreachable is shared.Unreachable
    assert motion.joint_path is shared.joint_path and motion.slerp_poses is shared.slerp_poses
    assert (motion.CART_STEP_MM, motion.CART_STEP_DEG) == (shared.CART_STEP_MM, shared.CART_STEP_DEG)


@pytest.mark.parametrize("program", [EXAMPLES / "cube" / "cube.lmo", ROOT / "tests" / "runtime" / "kuka.lmo"],
                         ids=["lmobj-arm6", "kuka-iiwa"])
def test_the_compiler_has_one_forward_kinematics(program):
    """The lowering's tool poses (degrees, mm, as programs write joints) are the runtime's ``Arm.fk`` of the
    same joints, to the bit: there is one forward kinematics, not a second copy over the same model."""
    import ast as pyast

    from lmobj.compiler import kinematics
    from lmobj.compiler.arm import Arm
    from lmobj.compiler.pipeline import check_program

    robot = check_program(program).world.robot
    arm = Arm(robot)
    for q_deg in np.random.default_rng(8).uniform(-120, 120, (10, arm.dof)):
        mine, theirs = kinematics.tool_pose(robot, tuple(q_deg)), arm.fk(arm.from_program(tuple(q_deg)))
        assert np.array_equal(mine.R, theirs.R) and np.array_equal(mine.t, theirs.t)
    tree = pyast.parse(Path(kinematics.__file__).read_text())
    imported = {a.name for n in pyast.walk(tree) if isinstance(n, (pyast.Import, pyast.ImportFrom)) for a in n.names}
    assert "pinocchio" not in imported


@pytest.mark.parametrize("program", [EXAMPLES / "cube" / "cube.lmo", ROOT / "tests" / "runtime" / "kuka.lmo"],
                         ids=["lmobj-arm6", "kuka-iiwa"])
def test_batched_forward_kinematics_is_pinocchios(program):
    """The sweeps' numpy forward kinematics (composed from Pinocchio's joint placements and axes) gives
    Pinocchio's poses, on the built-in arm and the KUKA iiwa, for joints within and beyond their limits."""
    from lmobj.compiler.arm import Arm
    from lmobj.compiler.pipeline import check_program

    arm = Arm(check_program(program).world.robot)
    assert arm._chain() is not None  # the numpy path, not the per-configuration fallback
    qs = np.random.default_rng(5).uniform(-3.5, 3.5, (40, arm.dof))
    R, t = arm.fk_batch(qs)
    for i, q in enumerate(qs):
        pose = arm.fk(q)
        np.testing.assert_allclose(R[i], pose.R, atol=1e-12)
        np.testing.assert_allclose(t[i], pose.t, atol=1e-9)
    arm._chain_cache = None  # a chain numpy cannot compose: one configuration at a time, the same poses
    R2, t2 = arm.fk_batch(qs)
    np.testing.assert_allclose(R2, R, atol=1e-12)
    np.testing.assert_allclose(t2, t, atol=1e-9)


def test_gripper_geometry_is_the_links_the_simulator_collides():
    from lmobj.compiler.arm import Arm, gripper_pieces
    from lmobj.compiler.pipeline import check_program

    world = check_program(EXAMPLES / "cube" / "cube.lmo").world
    pieces = gripper_pieces(world.robot, Arm(world.robot))
    assert [(link, shape) for link, shape, _, _ in pieces] == [("ft_sensor", "CYLINDRE"), ("gripper_base", "BOITE")]
    box = pieces[1]
    assert box[2] == pytest.approx((40, 120, 30)) and box[3].t == pytest.approx([0, 0, -75])  # 60–90 mm behind


# -- E951: reach -----------------------------------------------------------------------------------------

def test_unreachable_target_is_an_error_at_its_instruction(tmp_path):
    r = compile_(tmp_path, "(REALISER-S (r-robot SUR r-haut))\n(REALISER-S (r-robot SUR r-loin))\n")
    assert codes(r) == [("E951", 3)]
    (d,) = r.diagnostics
    assert "the target" in d.message and "(1500.0 0.0 150.0)" in d.notes[0] and "mm and" in d.notes[0]
    assert compile_(tmp_path, "(REALISER-S (r-robot SUR r-haut))\n", stop_after="lower").ok


def test_unreachable_via_pose_and_relative_target(tmp_path):
    r = compile_(tmp_path, "(REALISER-S (r-robot SUR r-haut) (VIA ((r-robot SUR r-loin))))\n")
    assert codes(r) == [("E951", 2)] and "VIA pose 1" in r.diagnostics[0].message
    r = compile_(tmp_path, "(REALISER-S (r-robot SUR r-haut))\n(REALISER-S (r-robot (TRANSLAT (1 0 0) 1200)))\n")
    assert codes(r) == [("E951", 3)]


def test_a_straight_line_through_unreachable_poses_fails_where_the_simulator_would(tmp_path):
    """From the all-zero configuration (the arm upright) SAISIR's CARTESIEN approach leaves the reachable
    set on the way: the check names the place on the line, and the simulator stops there too."""
    from lmobj.runtime.executor import Options
    from lmobj.runtime.run import execute

    world = WORLD.replace("(CONFIG-INITIALE c0)", "")
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n", world=world)
    assert codes(r) == [("E951", 2)]
    note = r.diagnostics[0].notes[0]
    assert "along the straight line to the target" in note
    where = note.split("the tool frame at ")[1].split(" mm")[0]
    lowered = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n", world=world, stop_after="lower")
    report = execute(lowered.ir, lowered.world, Options(), model_dir=tmp_path)
    assert report.status == "failed" and report.failure["line"] == 2
    assert f"cannot reach {where.replace(' ', ', ')}" in report.failure["message"]


# -- E952: transfers through FIXE solids ---------------------------------------------------------------

def test_transfer_of_the_held_cube_into_a_wall(tmp_path):
    """The issue's case: a REALISER-S that sends the held cube 10 mm into a fixed wall."""
    text = ("(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot (TRANSLAT (0 0 -1) 20)))\n"
            "(REALISER-S (r-robot (TRANSLAT (1 0 0) {})))\n")
    r = compile_(tmp_path, text.format(100))  # the cube's +x face from 370 to 470 mm: the wall is at 480
    assert codes(r) == []
    r = compile_(tmp_path, text.format(120))  # 10 mm into the wall
    assert codes(r) == [("E952", 4)]
    d = r.diagnostics[0]
    assert "into the fixed solid `mur`" in d.message and "`cube`" in d.notes[0]
    depth = float(d.message.split("goes ")[1].split(" mm")[0])
    assert 9.5 <= depth <= 10.5


def test_the_gripper_alone_is_swept(tmp_path):
    """Without anything held, the gripper's body (60 to 90 mm behind the tool frame) hits the wall's top."""
    text = "(REALISER-S (r-robot SUR r-haut))\n(REALISER-S (r-robot (TRANSLAT (0 0 1) 130)))\n" \
           "(REALISER-S (r-robot (TRANSLAT (1 0 0) {})))\n"
    assert codes(compile_(tmp_path, text.format(100))) == []
    r = compile_(tmp_path, text.format(125))
    assert codes(r) == [("E952", 4)] and "the gripper" in r.diagnostics[0].notes[0]


def test_a_part_leaving_its_support_or_put_on_it_is_not_a_collision(tmp_path):
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot SUR r-haut))\n"
                           "(REALISER-S (r-robot SUR r-au-dessus-plot))\n"
                           "(REALISER-C (dessous SUR dessus-plot))\n(LACHER (r-robot SUR r-au-dessus-plot))\n")
    assert r.diagnostics == [], [(d.code, d.message) for d in r.diagnostics]


def test_straight_and_joint_paths_are_swept_as_they_run(tmp_path):
    """Dragging the cube 100 mm towards the base along the table: the joint interpolation of a LIBRE
    REALISER-S sags 1 mm into the table, the straight line of a guarded one keeps it on the table."""
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot (TRANSLAT (-1 0 0) 100)))\n")
    assert codes(r) == [("E952", 3)]
    assert "`table`" in r.diagnostics[0].message and "the joint path" in r.diagnostics[0].notes[0]
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n"
                           "(REALISER-S (r-robot (TRANSLAT (-1 0 0) 100)) (GARDE (cote SUR face-mur)))\n")
    assert codes(r) == []


def test_a_colliding_transfer_in_a_loop_is_reported_once(tmp_path):
    r = compile_(tmp_path, "(I = 0)\n(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot (TRANSLAT (0 0 -1) 20)))\n"
                           "(TANTQUE (I < 2) FAIRE (REALISER-S (r-robot SUR r-haut))\n"
                           "  (REALISER-S (r-robot (TRANSLAT (0 0 1) 90)))\n"
                           "  (REALISER-S (r-robot (TRANSLAT (1 0 0) 150))) (I = I + 1))\n")
    assert codes(r) == [("E952", 7)]


# -- E953: landing on the bounded face -------------------------------------------------------------------

def test_contact_beside_the_face_is_an_error(tmp_path):
    prefix = "(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot SUR r-haut))\n"
    r = compile_(tmp_path, prefix + "(REALISER-C (dessous SUR dessus-plot))\n")
    assert codes(r) == [("E953", 4)]
    d = r.diagnostics[0]
    assert "off the face `dessus-plot`" in d.message and "the centroid of `dessous`" in d.notes[0]
    off = float(d.message.split("made ")[1].split(" mm")[0])
    assert off == pytest.approx(math.hypot(385 - 350, 100 - (-135)), abs=0.1)  # to the plot top's corner


def test_a_fixed_vertex_must_land_on_the_moving_face(tmp_path):
    """plane-point: the plane is the mover's, so the fixed vertex must be under the cube's bottom face."""
    contact = "(REALISER-C (dessous SUR plot.corps.sommet-ppp))\n"
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot SUR r-haut))\n" + contact)
    assert codes(r) == [("E953", 4)] and "off the face `dessous`" in r.diagnostics[0].message
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot SUR r-haut))\n"
                           "(REALISER-S (r-robot SUR r-au-dessus-plot))\n" + contact)
    assert codes(r) == []


def test_landing_within_the_uncertainty_is_accepted(tmp_path):
    """The plot's top is 30 mm wide: the cube's centre may land up to 15 mm + INCERTITUDE off its centre."""
    world = WORLD.replace("(REPERE r-au-dessus-plot (400 -150 100)", "(REPERE r-au-dessus-plot (415.5 -150 100)")
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot SUR r-haut))\n"
                           "(REALISER-S (r-robot SUR r-au-dessus-plot))\n(REALISER-C (dessous SUR dessus-plot))\n",
                 world=world)
    assert codes(r) == []
    world = world.replace("(415.5 -150 100)", "(416.5 -150 100)")
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot SUR r-haut))\n"
                           "(REALISER-S (r-robot SUR r-au-dessus-plot))\n(REALISER-C (dessous SUR dessus-plot))\n",
                 world=world)
    assert codes(r) == [("E953", 5)]


# -- W951, W952: plausible searches ----------------------------------------------------------------------

def test_a_seek_direction_near_the_plane_is_a_warning(tmp_path):
    """The issue's case: pushing the cube against the wall along a direction 5° from the wall's plane,
    keeping it on the table, from 5 mm away: 57 mm of travel, and a dis-max of 115 mm."""
    prefix = ("(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot (TRANSLAT (0 0 -1) 20)))\n"
              "(REALISER-S (r-robot (TRANSLAT (1 0 0) 105)))\n(REALISER-S (r-robot (TRANSLAT (0 0 1) 20)))\n")  # 5 mm off
    sideways = "(REALISER-C (cote SUR face-mur) (SUIVANT ({} {} 0)) (MAINTENIR (dessous SUR dessus)))\n"
    r = compile_(tmp_path, prefix + sideways.format(math.sin(math.radians(5)), math.cos(math.radians(5))))
    assert ("W951", 6) in codes(r) and ("W952", 6) in codes(r)
    w951 = next(d for d in r.diagnostics if d.code == "W951")
    assert "5.0° from the plane of `face-mur`" in w951.message
    r = compile_(tmp_path, prefix + sideways.format(1, 0))
    assert codes(r) == []


def test_a_seek_direction_that_never_meets_the_contact_is_an_error(tmp_path):
    """From 5 mm before the wall, keeping the cube on the table (no approach: the primitive starts there):
    along −x the cube moves away from the wall, along y beside it; neither ever meets it (before, both
    compiled, and the model put the cube on the wall)."""
    prefix = ("(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot (TRANSLAT (0 0 -1) 20)))\n"
              "(REALISER-S (r-robot (TRANSLAT (1 0 0) 105)))\n(REALISER-S (r-robot (TRANSLAT (0 0 1) 20)))\n")
    push = "(REALISER-C (cote SUR face-mur) (SUIVANT ({})) (MAINTENIR (dessous SUR dessus)))\n"
    for direction, what in (("-1 0 0", "away from"), ("0 1 0", "parallel to")):
        r = compile_(tmp_path, prefix + push.format(direction))
        assert codes(r) == [("E955", 6)], direction
        d = next(d for d in r.diagnostics if d.code == "E955")
        assert what in d.message and d.span.text.startswith("(REALISER-C"), d.message
        assert "5.0 mm" in " ".join(d.notes), d.notes
    assert codes(compile_(tmp_path, prefix + push.format("1 0 0"))) == []
    # within the INCERTITUDE of the plane, any direction may meet it
    touching = prefix.replace("105", "109.5")
    assert "E955" not in [c for c, _ in codes(compile_(tmp_path, touching + push.format("0 1 0")))]


def test_a_long_search_is_a_warning(tmp_path):
    r = compile_(tmp_path, "(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot SUR r-haut) (GARDE (dessous SUR dessus)))\n"
                           "(REALISER-C (dessous SUR dessus))\n")
    assert ("W952", 4) in codes(r)
    assert "dis-max 222.0 mm" in next(d.message for d in r.diagnostics if d.code == "W952")


# -- the shipped programs --------------------------------------------------------------------------------

PROGRAMS = sorted(EXAMPLES.glob("*/*.lmo")) + sorted((ROOT / "tests" / "conformance").glob("*.lmo")) + \
    sorted((ROOT / "tests" / "runtime").glob("*.lmo")) + sorted((ROOT / "benchmarks" / "variants").glob("*.lmo"))


@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_shipped_programs_pass_the_static_checks(path):
    r = compile_program(path, target=None, allow=(EXAMPLES,))  # tests/runtime/ and variants/: the examples' worlds
    assert r.ok and r.diagnostics == [], [(d.code, d.span.location() if d.span else None, d.message)
                                          for d in r.diagnostics]


def test_the_checks_are_deterministic(tmp_path):
    text = ("(SAISIR (r-robot SUR r-prise))\n(REALISER-S (r-robot (TRANSLAT (0 0 -1) 20)))\n"
            "(REALISER-S (r-robot (TRANSLAT (1 0 0) 150)))\n(REALISER-S (r-robot SUR r-loin))\n")
    a = [(d.code, d.message, d.notes) for d in compile_(tmp_path, text).diagnostics]
    b = [(d.code, d.message, d.notes) for d in compile_(tmp_path, text).diagnostics]
    assert a == b and [c for c, _, _ in a] == ["E952", "E951"]


def test_a_straight_line_to_a_far_target_stops_at_the_first_pose_out_of_reach(tmp_path):
    """Found by the fuzz campaign: a grasp frame at y = -1e9 mm made the reach check build the 2e8 poses of
    the straight line before solving the first (over a minute). The poses come one at a time now."""
    from lmobj.compiler.arm import slerp_poses

    poses = slerp_poses(Pose.identity(), Pose(np.eye(3), np.array([0.0, -1e9, 0.0])), 10 ** 12)
    assert np.allclose(next(poses).t, [0.0, -1e-3, 0.0])  # a list of 10**12 poses would never be made
    world = (EXAMPLES / "bas-niveau" / "bas-niveau.lmw").read_text(encoding="utf-8")
    assert "(REPERE r-prise (0 0 15) (0 1 0 0))" in world
    (tmp_path / "bas-niveau.lmw").write_text(world.replace("(REPERE r-prise (0 0 15)", "(REPERE r-prise (0 -1e9 15)"),
                                             encoding="utf-8")
    program = tmp_path / "bas-niveau.lmo"
    program.write_text((EXAMPLES / "bas-niveau" / "bas-niveau.lmo").read_text(encoding="utf-8"), encoding="utf-8")
    r = compile_program(program, target="lm")
    assert {d.code for d in r.diagnostics if d.is_error} == {"E951"}, r.diagnostics
