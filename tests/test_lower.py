"""Lowering, checked for its meaning: final models, contact parameters computed by hand (thesis
§4.3.2), the §3.2 low-level forms, control flow, determinism and atomic output."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT
from lmobj.compiler.pipeline import compile_program

ANNEXE = EXAMPLES / "annexe-a"


def ir_of(path: Path, **kw) -> dict:
    result = compile_program(path, target="ir", **kw)
    assert result.ok, [(d.code, d.message, d.span and d.span.line) for d in result.diagnostics]
    return json.loads(result.output)


def lm_of(path: Path, **kw) -> str:
    result = compile_program(path, target="lm", **kw)
    assert result.ok, [(d.code, d.message) for d in result.diagnostics]
    return result.output


def write(tmp_path: Path, world: str, program: str) -> Path:
    (tmp_path / "p.lmw").write_text(world, encoding="utf-8")
    path = tmp_path / "p.lmo"
    path.write_text(program, encoding="utf-8")
    return path


# -- rotations written out, independent of lmobj.compiler.geometry -------------------------------

def rx(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(deg):
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rodrigues(axis, rad):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(rad) * K + (1 - math.cos(rad)) * K @ K


def quat_to_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


CORNER_R = rz(20)
CORNER_T = np.array([450.0, -150.0, 10.0])


def in_corner(pose: dict) -> tuple[np.ndarray, np.ndarray]:
    """A world pose of the IR seen from the corner's frame: (rotation, position)."""
    R = quat_to_matrix(pose["quaternion"])
    t = np.array(pose["position"])
    return CORNER_R.T @ R, CORNER_R.T @ (t - CORNER_T)


# -- Annexe A: both programs end with the cube in the corner ---------------------------------------

@pytest.mark.parametrize("program", ["planifie.lmo", "simplifie.lmo"])
def test_annexe_a_final_model(program):
    final = ir_of(ANNEXE / program)["final_model"]
    R, c = in_corner(final["bloc"])
    assert np.allclose(c, [20, 20, 20], atol=1e-6), c
    assert np.allclose(R, np.eye(3), atol=1e-6), R  # axes parallel to the corner's


def contacts(program: dict) -> list[dict]:
    return [n for n in program["instructions"] if n["node"] == "Contact"]


def test_annexe_a_planner_contact_parameters_by_hand():
    """Each REALISER-C of the planner's version (Annexe A), its §4.3.2 parameters worked out here from
    the world file's numbers, step by step, with the nominal outcome of each step."""
    ir = ir_of(ANNEXE / "planifie.lmo")
    got = contacts(ir)
    assert [c["line"] for c in got] == [12, 14, 17, 20, 23, 26]
    FLIP = rx(180)  # the tool frame is r-prise0: 20 mm above the cube's centre, z into the cube
    DEG = math.radians(1.0)  # the angular INCERTITUDE: dis-max is twice the way to the contact plus it
    grasp = np.array([0.0, 0.0, 20.0])
    P1, P2, P3 = np.array([-20.0, -20, -20]), np.array([-20.0, 20, -20]), np.array([20.0, -20, 20])

    def tool(v, R):  # a corner-frame vector in the tool frame
        return FLIP.T @ R.T @ v

    def axis_of(v):  # §4.3.2: translate along the principal component's axis
        k = int(np.argmax(np.abs(v)))
        return np.sign(v[k]) * np.eye(3)[k]

    def tool_point(p):  # a point of the cube in the tool frame
        return FLIP.T @ (p - grasp)

    def expect(c, kind, direction, sensor, threshold, dis_max, irot=None, keep=()):
        assert c["kind"] == kind
        assert np.allclose(c["direction"], direction, atol=1e-6), (c["line"], c["direction"], direction)
        assert c["sensor"] == sensor and c["threshold"] == threshold, c["line"]
        assert c["dis_max"] == pytest.approx(dis_max, abs=1e-5), c["line"]
        assert c["eps"] == 3.0
        assert c["irot"] == irot, c["line"]
        assert [(m["sensor"], m["threshold"]) for m in c["maintained"]] == list(keep), c["line"]

    # step 1: the tool on r1, so the cube's frame is r1 with the grasp undone
    R = rz(3) @ ry(-4) @ rx(2)
    c = np.array([26.0, 26, 28])
    # step 2: P1 down onto B1 along V1 = (0 0 -1), 4.5° off the tool's z: sought along +z instead, by the
    # thesis's fcorf, since that stays within INCERTITUDE (2 mm × sin 4.5° < 1 mm); TR1 moves down along
    # V1, the approach stops 2 × INCERTITUDE short of it along +z
    z1 = (c + R @ P1)[2]
    seek = tool(np.array([0.0, 0, -1]), R)
    assert 4.0 < math.degrees(math.acos(seek[2])) < 5.0
    approach = ir["instructions"][[n["line"] for n in ir["instructions"]].index(12)]
    assert approach["node"] == "MoveFrame" and approach["speed"] == 0.2 and approach["mode"] == "CARTESIEN"
    assert np.allclose(approach["relative"]["position"], seek * z1 - [0, 0, 2.0], atol=1e-6)
    expect(got[0], "point-plane", [0, 0, 1], "Fz", -15.0, 2 * (2.0 + 1.0))  # Fz, moving along +z of the tool
    c = c - [0, 0, z1]
    # step 3: about the axis through P1 along V2 = (-1 0 0) until A1 (P2 → P1) is horizontal
    p1 = c + R @ P1
    d = R @ (P1 - P2)
    phi = math.atan(-d[2] / d[1])  # about +x: (Rx(φ) d)_z = sin φ d_y + cos φ d_z = 0
    assert abs(math.degrees(phi)) < 5
    expect(got[1], "line-plane", axis_of(tool(np.array([0.0, 0, -1]), R)), "Fz", -15.0, 2 * (abs(phi) + DEG),
           irot=5,
           keep=[("Fz", -15.0)])  # translation on Z, the line's main component Y
    # the axis is oriented so that the contact is made turning positively about it (V2 by -φ)
    assert np.allclose(got[1]["rotation"]["axis"], np.sign(-phi) * tool(np.array([-1.0, 0, 0]), R), atol=1e-6)
    assert np.allclose(got[1]["rotation"]["point"], tool_point(P1), atol=1e-6)
    # the model ends where the robot ends (thesis §4.3.2): turned about the imposed axis, through P1
    # along V2, by φ (P1 stays on B1, the kept contact)
    Q = rodrigues(np.array([1.0, 0, 0]), phi)
    R, c = Q @ R, p1 + Q @ (c - p1)
    # step 4: about the axis through P1 along A1 until F1 (normal -z of the cube) faces down
    p1, a1 = c + R @ P1, R @ (P1 - P2) / 40
    n = R @ np.array([0.0, 0, -1])
    psi = math.atan2(np.dot(np.cross(n, [0, 0, -1]), a1), np.dot(n, [0, 0, -1]))
    expect(got[2], "plane-plane", axis_of(tool(np.array([0.0, 0, -1]), R)), "Fz", -15.0, 2 * (abs(psi) + DEG),
           keep=[("Fz", -15.0)])
    assert np.allclose(got[2]["rotation"]["axis"], np.sign(psi) * tool(a1, R), atol=1e-6)
    assert np.allclose(got[2]["rotation"]["point"], tool_point(P1), atol=1e-6)
    Q = rodrigues(a1, psi)
    R, c = Q @ R, p1 + Q @ (c - p1)
    assert c[2] == pytest.approx(20.0, abs=1e-6)
    # step 5: along V3 = (-1 0 0) until A2 (vertical, through P2) is on the wall B2 (x = 0); V3 is 3.1° off
    # the tool's -x, within INCERTITUDE over the way (6.3 mm × sin 3.1° < 1 mm): sought along -x
    x2 = (c + R @ P2)[0]
    seek = tool(np.array([-1.0, 0, 0]), R)
    assert 3.0 < math.degrees(math.acos(-seek[0])) < 3.2
    along = R @ FLIP @ np.array([-1.0, 0, 0])  # the tool's -x in the corner's frame
    expect(got[3], "line-plane", [-1, 0, 0], "Fx", 15.0, 2 * (x2 / abs(along[0]) + 1.0), irot=1,
           keep=[("Fz", -15.0)])  # on X, line Z
    c = c + along * (x2 / abs(along[0]))  # the model goes where the robot goes: along the tool's -x
    # step 6: about the vertical axis A2 through P2 until F2 (normal -x of the cube) faces B2
    p2 = c + R @ P2
    n = R @ np.array([-1.0, 0, 0])
    omega = math.atan2(np.cross(n, [-1, 0, 0])[2], np.dot(n, [-1, 0, 0]))
    expect(got[4], "plane-plane", axis_of(tool(np.array([-1.0, 0, 0]), R)), "Fx", 15.0, 2 * (abs(omega) + DEG),
           keep=[("Fz", -15.0), ("Fx", 15.0)])
    assert np.allclose(got[4]["rotation"]["axis"], np.sign(omega) * tool(np.array([0.0, 0, 1]), R), atol=1e-6)
    assert np.allclose(got[4]["rotation"]["point"], tool_point(P2), atol=1e-6)
    Q = rz(math.degrees(omega))
    R, c = Q @ R, p2 + Q @ (c - p2)
    assert np.allclose(R, np.eye(3), atol=1e-9)
    # step 7: along A1, now (0 -1 0), until P3 touches the wall B3 (y = 0)
    y3 = (c + R @ P3)[1]
    expect(got[5], "point-plane", tool(np.array([0.0, -1, 0]), R), "Fy", -15.0, 2 * (y3 + 1.0),
           keep=[("Fz", -15.0), ("Fx", 15.0)])
    c = c - [0, y3, 0]
    assert np.allclose(c, [20, 20, 20], atol=1e-9)


def test_annexe_a_planner_lm_calls():
    lm = lm_of(ANNEXE / "planifie.lmo")
    calls = [line.strip().split("(")[0].replace("iret := ", "") for line in lm.splitlines() if "iret :=" in line]
    # the translations are near tool axes: the thesis's functions; the imposed rotations need fcorr
    # (the first contact's approach is guarded by the contact: dplgarde)
    assert calls == ["dplgarde", "fcorf", "fcorr", "fcorr", "ctctdrpl", "fcorr", "ctcptpl"]
    assert lm.count("SI iret = 0 ALORS ECHEC(") == 6  # a check after every contact call


def test_simplified_version_contacts_use_the_thesis_functions():
    ir = ir_of(ANNEXE / "simplifie.lmo")
    kinds = [(c["kind"], len(c["maintained"])) for c in contacts(ir)]
    assert kinds == [("plane-plane", 0), ("plane-plane", 1), ("point-plane", 2)]
    lm = lm_of(ANNEXE / "simplifie.lmo")
    assert "iret := contactz(" in lm
    # the maintained plane contact turns about the moving face's centroid, like the free one
    assert "iret := ctctplpl(TRANSLAT(VECT(-0.7071067812, 0.000000, 0.7071067812), 28.2842712475), 0, 15.000000," in lm
    assert "iret := ctcptpl(1, -15.000000," in lm
    d = contacts(ir)[0]  # step D: the rotation frame is the tool origin projected on F1
    assert np.allclose(d["rotation_frame"], [0, 0, 40], atol=1e-6)


def test_approach_is_tr1_then_retreat_of_twice_the_uncertainty():
    """§4.3.2 steps 3-4: without MAINTENIR the mover first goes to TR1∘TR2, 2 mm short along the axis."""
    ir = ir_of(ANNEXE / "simplifie.lmo")
    body = ir["instructions"]
    i = next(k for k, n in enumerate(body) if n["node"] == "Contact")
    approach = body[i - 1]
    assert approach["line"] == body[i]["line"] and approach["method"] == "approach"
    # the approach is TR1∘TR2; the contact's own motion takes the mover from there to TR1's pose
    tr12 = np.array(approach["transform_world"])
    tr1 = np.array(body[i]["transform_world"]) @ tr12
    tool_R = quat_to_matrix(body[i - 2]["model_after"]["pince"]["quaternion"])  # before the approach
    seek_world = tr1[:3, :3] @ tool_R @ np.array(body[i]["direction"])  # seen from TR1's pose
    assert np.allclose(tr12[:3, :3], tr1[:3, :3], atol=1e-9)
    assert np.allclose(tr1[:3, 3] - tr12[:3, 3], 2.0 * seek_world, atol=1e-6)


# -- §3.2: the low-level forms ------------------------------------------------------------------

LOW_WORLD = (EXAMPLES / "bas-niveau" / "bas-niveau.lmw").read_text(encoding="utf-8")


def body_lines(lm: str) -> list[str]:
    lines = [line.strip() for line in lm.splitlines()]
    start = lines.index("DEBUT")
    return [line for line in lines[start + 1:-1] if ":= REPERE(" not in line and not line.startswith(("VITESSE",
                                                                                                        "MODE"))]


def test_section_3_2_frame_on_frame(tmp_path):
    path = write(tmp_path, LOW_WORLD, "(REALISER-S (r-pointe SUR r-cible))\n(REALISER-S (r-robot SUR r-cible))\n")
    assert body_lines(lm_of(path)) == [
        "LIER r_pointe A ROBOT PAR TRANSLAT(VECT(0.000000, 0.000000, 1.000000), 15.000000) ;",
        "DEPLACER r_pointe A r_cible ;",
        "DELIER r_pointe ;",
        "DEPLACER ROBOT A r_cible ;",
    ]


def test_section_3_2_frame_and_transformation(tmp_path):
    path = write(tmp_path, LOW_WORLD, "(REALISER-S (r-pointe (TRANSLAT (0 1 0) 10)))\n"
                                      "(REALISER-S (r-robot (ROT (0 0 1) 30)))\n")
    assert body_lines(lm_of(path)) == [
        "LIER r_pointe A ROBOT PAR TRANSLAT(VECT(0.000000, 0.000000, 1.000000), 15.000000) ;",
        "DEPLACER r_pointe DE TRANSLAT(VECT(0.000000, 1.000000, 0.000000), 10.000000) ;",
        "DELIER r_pointe ;",
        "DEPLACER ROBOT DE ROT(VECT(0.000000, 0.000000, 1.000000), 30.000000) ;",
    ]


def test_section_3_2_joint_coordinates(tmp_path):
    path = write(tmp_path, LOW_WORLD, "(REALISER-S (10 20 95 -5 65 30))\n")
    # all axes at once (the IR's joint move), not §3.2's DEPLACER-AXE one axis after the other
    assert body_lines(lm_of(path)) == ["DEPLACER-AXES A 10.000000, 20.000000, 95.000000, -5.000000, 65.000000, "
                                       "30.000000 ;"]


def test_frame_and_transformation_moves_the_frame_in_its_own_axes(tmp_path):
    """(r-pointe (ROT z 90)): r-pointe turns about its own z, through its own origin, 15 mm ahead."""
    path = write(tmp_path, LOW_WORLD, "(REALISER-S (r-robot SUR r-cible))\n(REALISER-S (r-pointe (ROT (1 0 0) 90)))\n")
    final = ir_of(path)["final_model"]["pince"]
    R = quat_to_matrix(final["quaternion"])
    tool0 = quat_to_matrix([0, 1, 0, 0])  # r-cible
    assert np.allclose(R, tool0 @ rx(90), atol=1e-9)
    pointe = np.array([400.0, 0, 200]) + tool0 @ [0, 0, 15]  # fixed by the rotation about its origin
    assert np.allclose(np.array(final["position"]) + R @ [0, 0, 15], pointe, atol=1e-9)


# -- control flow ------------------------------------------------------------------------------

def test_chamfer_loop_keeps_its_structure_with_run_time_verify_and_sensor_correction():
    ir = ir_of(EXAMPLES / "goujon" / "goujon.lmo")
    loop = next(n for n in ir["instructions"] if n["node"] == "While")
    assert "not" in loop["condition"] and "verify" in loop["condition"]["not"]
    assert len(loop["condition"]["not"]["verify"]) == 3
    (cond,) = loop["body"]
    assert cond["node"] == "Cond" and len(cond["clauses"]) == 2
    clause, otherwise = cond["clauses"]
    # SINON (our addition): ease the peg off the wall and go on down, guarded, to an absolute target
    # (the guarded moves before it leave the pose unknown)
    assert otherwise["test"] is None
    ease, push = otherwise["body"]
    assert ease["node"] == "Correct" and ease["corrects"] == ["plaque"]
    assert push["node"] == "MoveFrame" and push["target"] is not None and push["guards"]
    assert [r["relation"] for r in clause["test"]["verify"]] == ["(bout-goujon SUR zone-chanfrein)"]
    correct, assign, again = clause["body"]
    assert correct["node"] == "Correct" and correct["kind"] == "translation"
    assert correct["direction"] == {"vector": [{"sensor": "Fx"}, {"sensor": "Fy"}, {"num": 0.0}]}
    assert correct["amplitude"] == {"op": "/", "left": {"var": "i"}, "right": {"num": 2.0}}
    assert correct["transform_world"] is None  # known only at run time
    assert assign["node"] == "Assign" and assign["var"] == "i"
    # after the correction the pose is unknown, but the insertion fixes all six DOF: an absolute target
    assert again["node"] == "MoveFrame" and again["target"] is not None and again["guards"]
    lm = lm_of(EXAMPLES / "goujon" / "goujon.lmo")
    assert "TANTQUE (NON (VRFREL(" in lm
    # the correction: evaluated first, then (when it moves) the contact left, the move, and the plate's
    # model moved with it; the targets on the plate follow it
    body = [line.strip() for line in lm.splitlines()]
    i = body.index("dcorr := VECT(FX, FY, 0.000000) ;")
    assert body[i:i + 12] == [
        "dcorr := VECT(FX, FY, 0.000000) ;", "acorr := (var_i / 2.000000) ;",
        "SI (NORME(dcorr) > 0.000000) ET (acorr <> 0.000000) ALORS", "VITESSE(0.050000) ;", "MODE CARTESIEN ;",
        "SI NORME(VECT(FX, FY, FZ)) > 2.000000 ALORS", "DEPLACER ROBOT DE TRANSLAT(VECT(FX, FY, FZ), 0.400000) ;",
        "FINSI ;", "avant := ROBOT ;", "DEPLACER ROBOT DE TRANSLAT(dcorr, acorr) ;",
        "plaque := ROBOT * (INVERSE(avant) * plaque) ;", "FINSI ;"]
    assert correct["corrects"] == ["plaque"] and again["anchor"] == "plaque" and push["anchor"] == "plaque"
    assert "iret := dplgarde(ROBOT, plaque * TRANSLAT(" in lm
    # the model after the loop is its post-condition: the peg inserted
    peg = ir["final_model"]["goujon"]["position"]
    assert np.allclose(peg, [450, 100, 35], atol=1e-6)


UNDER = """(SAISIR (r-robot SUR r-prise))
(TANTQUE (NON (VRF-SITUATION (face-F1 SUR dessus))) FAIRE
  (CORRIGER (face-F1 SUR dessus) (SUIVANT (0 0 -1)) (AMPLITUDE 1)))
(REALISER-S ((face-F1 SUR dessus) (point-P1 SUR plan-table)))
"""
WORLD = """(ROBOT pince (OUTIL r-robot) (CONFIG-INITIALE (0 30 100 0 50 0)))  ; not upright: SAISIR can reach r-prise
(SOLIDE table FIXE (POSE (550 0 -20)) (BOITE plateau (DIMENSIONS 800 1000 40))
  (ALIAS dessus plateau.face-zp) (PLAN plan-table (0 0 20) (0 0 1)))
(SOLIDE bloc (POSE (350 200 20)) (BOITE corps (DIMENSIONS 40 40 40)) (ALIAS face-F1 corps.face-zm)
  (SOMMET point-P1 (-20 -20 -20)) (REPERE r-prise (0 0 20) (0 1 0 0)))
(SOLIDE coin FIXE (POSE (100 -300 0)) (BOITE b (DIMENSIONS 10 10 10)) (REPERE r-depot (0 0 45) (0 1 0 0)))
"""


@pytest.mark.parametrize("move", ["(REALISER-S (r-robot (TRANSLAT (0 0 -1) 10)))",
                                  "(CORRIGER (face-F1 SUR dessus) (SUIVANT (0 0 -1)) (AMPLITUDE 10))"])
def test_a_relative_move_after_a_loop_moves_the_last_known_pose(tmp_path, move):
    """A move written in the tool frame goes the same way from wherever the tool is: after a loop it
    moves the last known pose, which the contact's parameters are computed from (before, a 10 mm lift
    after the loop was not counted, and the contact's range fell 20 mm short)."""
    program = f"""(SAISIR (r-robot SUR r-prise))
(REALISER-S (r-robot (TRANSLAT (0 0 -1) 5)))
(TANTQUE (Fz < 1) FAIRE (CORRIGER (face-F1 SUR dessus) (SUIVANT (0 0 1)) (AMPLITUDE 1)))
{move}
(REALISER-C (face-F1 SUR dessus))
"""
    result = compile_program(write(tmp_path, WORLD, program), target="ir")
    assert [d.code for d in result.diagnostics] == ["W006", "W952"]  # 30 mm: a long search (W952)
    contact = json.loads(result.output)["instructions"][-1]
    # F1 4 mm above the table after the loop (test above), lifted 10 mm
    assert contact["direction"] == [0.0, 0.0, 1.0] and contact["dis_max"] == pytest.approx(2 * (14.0 + 1.0))


def test_contact_after_a_guarded_move_covers_the_whole_guarded_move(tmp_path):
    """A guard stops its move wherever its contact is made: the contact sought next may start anywhere
    on the guarded move, and its range covers the farthest (thesis §4.3.2: twice the distance, counted
    with the INCERTITUDE)."""
    program = """(SAISIR (r-robot SUR r-prise))
(REALISER-S (r-robot (TRANSLAT (0 0 -1) 30)))
(REALISER-S (r-robot (TRANSLAT (0 0 1) 25)) (GARDE (face-F1 SUR dessus)))
(REALISER-C (face-F1 SUR dessus))
"""
    path = write(tmp_path, WORLD, program)
    result = compile_program(path, target="ir")
    # W952: a search over the whole guarded move is long for the world's INCERTITUDE (the help says how
    # to make it short)
    assert [(d.code, d.span.line) for d in result.diagnostics] == [("W006", 4), ("W952", 4)]
    assert "guard" in result.diagnostics[0].message
    contact = json.loads(result.output)["instructions"][-1]
    assert contact["node"] == "Contact" and contact["direction"] == [0.0, 0.0, 1.0]
    # lifted 30 mm, guarded 25 mm down: F1 is 5 mm above the table at the guarded move's end, 30 mm at its
    # start (before: 2 × (5 + 1) mm, from the end alone)
    assert contact["dis_max"] == pytest.approx(2 * (30.0 + 1.0))
    # an instruction that does not move the robot leaves it where the guard stopped it; a relative move
    # moves the whole guarded move with it (1 mm down: 29 mm at its start); a move to a pose the program
    # knows ends it: the contact is then made from an approach, 2 × INCERTITUDE away
    for between, dis_max in (("(I = 1)", 2 * (30.0 + 1.0)),
                             ("(REALISER-S (r-robot (TRANSLAT (0 0 1) 1)))", 2 * (29.0 + 1.0)),
                             ("(REALISER-S (0 30 100 0 50 0))", 2 * (2.0 + 1.0))):
        later = write(tmp_path, WORLD, program.replace("(REALISER-C", between + "\n(REALISER-C"))
        contact = json.loads(compile_program(later, target="ir").output)["instructions"][-1]
        assert contact["dis_max"] == pytest.approx(dis_max), between


def test_under_constrained_after_a_loop_is_a_run_time_solve(tmp_path):
    path = write(tmp_path, WORLD, UNDER)
    ir = ir_of(path)
    solve = ir["instructions"][-1]
    assert solve["node"] == "RuntimeSolve" and solve["line"] == 4
    assert [r["relation"] for r in solve["relations"]] == ["(face-F1 SUR dessus)", "(point-P1 SUR plan-table)"]
    assert ir["final_model"] is None or ir["final_model"]["bloc"] is None
    result = compile_program(path, target="lm")
    assert [(d.code, d.span.line) for d in result.diagnostics] == [("E901", 4)]
    assert result.output is None


def test_fully_constrained_after_a_loop_is_an_absolute_target(tmp_path):
    path = write(tmp_path, WORLD, UNDER.replace("((face-F1 SUR dessus) (point-P1 SUR plan-table))",
                                                "(r-prise SUR r-depot)"))
    ir = ir_of(path)
    last = ir["instructions"][-1]
    assert last["node"] == "MoveFrame" and last["target"] is not None
    assert np.allclose(ir["final_model"]["bloc"]["position"], [100, -300, 25], atol=1e-9)
    assert "DEPLACER ROBOT A" in lm_of(path).splitlines()[-2]


def test_a_branch_that_moves_makes_the_pose_unknown_after_the_cond(tmp_path):
    program = """(SAISIR (r-robot SUR r-prise))
(COND ((> Fz 3) (REALISER-S (r-robot (TRANSLAT (0 0 -1) 10)))))
(REALISER-S (face-F1 SUR dessus))
"""
    path = write(tmp_path, WORLD, program.replace("(> Fz 3)", "(Fz > 3)"))
    assert ir_of(path)["instructions"][-1]["node"] == "RuntimeSolve"
    # both branches moving the same way keep the pose known
    same = """(SAISIR (r-robot SUR r-prise))
(COND ((Fz > 3) (REALISER-S (r-robot (TRANSLAT (0 0 -1) 10))))
      (SINON (REALISER-S (r-robot (TRANSLAT (0 0 -1) 10)))))
(REALISER-S (face-F1 SUR dessus))
"""
    path = write(tmp_path, WORLD, same)
    assert ir_of(path)["instructions"][-1]["node"] == "MoveFrame"


def test_lacher_after_a_branch_that_may_not_have_grasped_is_an_error(tmp_path):
    program = """(COND ((Fz > 3) (SAISIR (r-robot SUR r-prise))))
(LACHER (r-robot (TRANSLAT (0 0 -1) 10)))
"""
    path = write(tmp_path, WORLD, program)
    result = compile_program(path, target="lm")
    assert [(d.code, d.span.line) for d in result.diagnostics] == [("E302", 2)] and result.output is None
    assert "on some paths" in result.diagnostics[0].message


def test_corriger_with_constant_values_keeps_the_model(tmp_path):
    program = """(SAISIR (r-robot SUR r-prise))
(CORRIGER (face-F1 SUR dessus) (SUIVANT (0 1 0)) (AMPLITUDE 3))
(CORRIGER (face-F1 SUR dessus) (SUIVANT ((0 0 0) (0 0 1))) (AMPLITUDE (3.141592653589793 / 2)))
"""
    ir = ir_of(write(tmp_path, WORLD, program))
    bloc = ir["final_model"]["bloc"]
    # tool on r-prise: tool y = -world y, tool z = -world z; 3 mm along tool y, then π/2 rad about tool z
    assert np.allclose(bloc["position"], [350, 197, 20], atol=1e-9)
    R = quat_to_matrix(bloc["quaternion"])
    assert np.allclose(R, rz(-90), atol=1e-9)


# -- determinism and output ------------------------------------------------------------------

@pytest.mark.parametrize("target", ["lm", "ir"])
def test_two_processes_give_identical_bytes(target, tmp_path):
    outs = []
    for k in range(2):
        out = tmp_path / f"out{k}"
        code = "import sys; from lmobj.compiler.cli import lmobjc_main; sys.exit(lmobjc_main(sys.argv[1:]))"
        r = subprocess.run([sys.executable, "-c", code, str(ANNEXE / "planifie.lmo"), "--target", target, "-o",
                            str(out), "-q"], capture_output=True, text=True, cwd=ROOT, timeout=120,
                           env={"PYTHONHASHSEED": str(k), "PATH": "/usr/bin:/bin", **_keep_env()})
        assert r.returncode == 0, r.stderr
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]


def _keep_env() -> dict:
    import os
    return {k: v for k, v in os.environ.items() if k in ("HOME", "VIRTUAL_ENV", "LMOBJ_CACHE_DIR", "PYTHONPATH")}


def test_emit_src_comments_name_the_source_line():
    result = compile_program(ANNEXE / "simplifie.lmo", target="lm", emit_src=True)
    assert "{ ligne 11: (REALISER-C (face-F1 SUR face-B1)) }" in result.output


def test_assembled_solids_move_with_the_held_one_and_restore_brings_the_model_back():
    ir = ir_of(EXAMPLES / "bas-niveau" / "bas-niveau.lmo")
    body = ir["instructions"]
    lift = next(n for n in body if n["line"] == 18)  # after (ASSEMBLER (piece couvercle)) and SAISIR piece
    assert sorted(lift["mover"]) == ["couvercle", "piece", "pince"]
    before = next(n for n in body if n["line"] == 13)  # the first grasp held the piece alone
    assert sorted(before["mover"]) == ["piece", "pince"]
    # the lid moved 40 mm up with the piece (the tool's z points down)
    assert np.allclose(lift["model_after"]["couvercle"]["position"], [450, -150, 75], atol=1e-6)
    # RESTAURATION-BASE "depart.lmm": every solid back where SAUVEGARDE-BASE found it, history included
    start = {name: s["position"] for name, s in ir["solids"].items() if name != "pince"}
    assert {name: ir["final_model"][name]["position"] for name in start} == start
    assert ir["history"] == []


def test_history_composes_the_moves_of_a_held_object_between_lier_and_delier():
    ir = ir_of(EXAMPLES / "cube" / "cube.lmo")
    assert [h.split(" ")[0] for h in ir["history"]] == ["(LIER", "(DEPLACER", "(DELIER"]
    # one DEPLACER for the lift and the transfer together: the cube's whole displacement
    m = ir["history"][1]
    t = [float(x) for x in m[m.index("(TRSF (") + 7:m.index(")")].split()]
    start, end = ir["solids"]["cube"]["position"], ir["final_model"]["cube"]["position"]
    R = quat_to_matrix([float(x) for x in m[m.index(") (") + 3:m.rindex(")))")].split()])
    assert np.allclose(R @ np.array(start) + t, end, atol=1e-5)


def test_contact_after_a_loop_starts_from_the_last_known_pose(tmp_path):
    program = """(SAISIR (r-robot SUR r-prise))
(REALISER-S (r-robot (TRANSLAT (0 0 -1) 5)))
(TANTQUE (Fz < 1) FAIRE (CORRIGER (face-F1 SUR dessus) (SUIVANT (0 0 1)) (AMPLITUDE 1)))
(REALISER-C (face-F1 SUR dessus))
"""
    path = write(tmp_path, WORLD, program)
    result = compile_program(path, target="ir")
    assert [(d.code, d.span.line) for d in result.diagnostics] == [("W006", 4)]
    body = json.loads(result.output)["instructions"]
    contact = body[-1]
    assert contact["node"] == "Contact" and body[-2]["node"] == "While"  # no approach move before it
    assert contact["transform_world"] is None and contact["model_after"] is None
    # from the last known pose: lifted 5 mm, then the loop body's correction of 1 mm down (the tool's z
    # points down), so F1 is 4 mm above the table: seek along +z of the tool, for 2 × (4 + 1) mm at most
    assert contact["direction"] == [0.0, 0.0, 1.0] and contact["sensor"] == "Fz" and contact["threshold"] == -15.0
    assert contact["dis_max"] == pytest.approx(2 * (4.0 + 1.0))


def test_saisir_after_a_branch_that_may_have_grasped_is_an_error(tmp_path):
    program = """(COND ((Fz > 3) (SAISIR (r-robot SUR r-prise))))
(SAISIR (r-robot SUR r-prise))
"""
    result = compile_program(write(tmp_path, WORLD, program), target="ir")
    assert [(d.code, d.span.line) for d in result.diagnostics] == [("E301", 2)] and result.output is None


def test_corriger_turns_by_its_amplitude_in_radians(tmp_path):
    """AMPLITUDE of a rotation is in radians (thesis §2.3.4, Annexe B): 0.02 turns the tool 1.146°, in the
    model, and the LM's ROT (which takes degrees) says 1.145916."""
    program = "(SAISIR (r-robot SUR r-prise))\n(CORRIGER (face-F1 SUR dessus) (SUIVANT ((0 0 0) (0 0 1))) (AMPLITUDE 0.02))\n"
    path = write(tmp_path, WORLD, program)
    ir = ir_of(path)
    correct = ir["instructions"][-1]
    assert correct["node"] == "Correct" and correct["kind"] == "rotation"
    R = np.array(correct["transform_world"])[:3, :3]
    assert math.degrees(math.acos((np.trace(R) - 1) / 2)) == pytest.approx(math.degrees(0.02), abs=1e-6)
    assert "DEPLACER nvrep DE ROT(VECT(0.000000, 0.000000, 1.000000), 1.1459155903) ;" in lm_of(path)


def test_the_tantque_bound_comes_from_the_world_or_the_command_line(tmp_path):
    program = "(I = 0)\n(TANTQUE (I < 10) FAIRE (I = I + 1))\n"
    path = write(tmp_path, WORLD, program)
    assert ir_of(path)["instructions"][1]["max_iterations"] == 100
    write(tmp_path, "(TANTQUE-MAX 7)\n" + WORLD, program)
    assert ir_of(path)["instructions"][1]["max_iterations"] == 7
    assert ir_of(path, max_iterations=12)["instructions"][1]["max_iterations"] == 12
    assert "(nit1 < 12)" in lm_of(path, max_iterations=12) and "'TANTQUE: 12 iterations'" in lm_of(path, max_iterations=12)
    for bad in ("(TANTQUE-MAX 0)", "(TANTQUE-MAX 2.5)"):
        write(tmp_path, bad + "\n" + WORLD, program)
        r = compile_program(path, target="ir")
        assert [d.code for d in r.diagnostics] == ["E601"], r.diagnostics


# -- the imposed rotation's angle (SUIVANT (rotation ...)): a closed form -----------------------------

def test_the_imposed_rotation_angle_is_exact_and_cheap(monkeypatch):
    # an edge through P turned about the x axis through P until it lies on the floor z = 0: the angle is
    # atan(-d_z / d_y), found from a handful of residual evaluations (a scan and a golden-section search
    # took ~300 before)
    from lmobj.compiler import contact as L
    from lmobj.compiler.geometry import Pose
    from lmobj.compiler.solve import Geo, Rel
    p = np.array([10.0, 20.0, 0.0])
    for d in (np.array([0.3, 0.9, -0.05]), np.array([0.0, 1.0, 0.6]), np.array([0.2, -1.0, -0.3])):
        d = d / np.linalg.norm(d)
        rel = Rel(Geo("a", "line", False, "mover", p, d), Geo("b", "plane", True, "fixed", np.zeros(3),
                                                              np.array([0.0, 0, 1])), "(a SUR b)")
        calls = []
        residual = L.relation_residual

        def counting(*args, calls=calls, residual=residual, **kw):
            calls.append(1)
            return residual(*args, **kw)
        monkeypatch.setattr(L, "relation_residual", counting)
        got = L.rotation_angle(rel, Pose.identity(), Pose.identity(), np.array([1.0, 0, 0]), p)
        monkeypatch.setattr(L, "relation_residual", residual)
        assert got == pytest.approx(math.atan(-d[2] / d[1]), abs=1e-12)
        assert len(calls) <= 12, len(calls)
