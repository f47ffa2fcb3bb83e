"""The static model of a contact move ends where the robot ends (thesis §4.3.2, compiler/contact.py): the
new contact with every MAINTENIR contact, reached along the seek direction; several contact relations
are sought in turn; a contact the kept ones forbid is an error; a pose the run decides (an oblique push)
makes later targets on what it placed follow the run."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT
from lmobj.compiler.pipeline import compile_program

HERE = ROOT / "tests" / "contact"
CONF = ROOT / "tests" / "conformance"


def ir_of(path: Path, *, warnings: tuple = (), **kw) -> dict:
    r = compile_program(path, target="ir", **kw)
    assert r.ok, [(d.code, d.message) for d in r.diagnostics]
    assert [d.code for d in r.diagnostics] == list(warnings), [(d.code, d.message) for d in r.diagnostics]
    return json.loads(r.output)


def warned(program: str) -> tuple:
    """A skewed wall sought along the tool's principal axis first: where it is found decides where the
    prism ends along it, and the wall x = 0 is sought from the pose the run measures (W006)."""
    return ("W006",) if program.endswith("-oblique") else ()


def nodes(instructions):
    for n in instructions:
        yield n
        for b in n.get("body", []):
            yield from nodes([b])
        for c in n.get("clauses", []):
            yield from nodes(c["body"])


CORNERS = ["coin-80", "coin-100", "coin-80-oblique", "coin-100-oblique"]


@pytest.mark.parametrize("program", CORNERS)
def test_maintained_contacts_in_skewed_corners_seat_the_prism_exactly(program):
    """Bottom, then the first wall keeping the bottom, then the second wall (80° or 100° from the first)
    keeping both, the walls in either order: the model is the seated prism, whose frame is the corner's
    (before, each contact was solved alone and the model left a maintained wall)."""
    ir = ir_of(HERE / f"{program}.lmo", warnings=warned(program))
    final, coin = ir["final_model"]["prisme"], ir["final_model"]["coin"]
    assert np.allclose(final["position"], coin["position"], atol=1e-6)
    assert np.allclose(final["quaternion"], coin["quaternion"], atol=1e-9)
    contacts = [n for n in nodes(ir["instructions"]) if n["node"] == "Contact"]
    assert [len(c["maintained"]) for c in contacts] == [0, 1, 2]
    for c in contacts[1:]:  # each keeps every contact made before, in the model too
        assert all(r["distance_mm"] < 1e-6 and r["angle_rad"] < 1e-9 for r in c["residuals"]), c["residuals"]


def test_an_oblique_push_moves_along_its_direction_and_what_is_stacked_follows():
    """Pushing along (2 1 0) against a stop 8 mm away, keeping the table: the block goes 8 mm in x and
    4 mm in y (before, the model moved it along the stop's normal only); the wedge stacked on it is a
    target on the block, which follows where the run really left it."""
    ir = ir_of(CONF / "pousse-oblique.lmo")
    assert np.allclose(ir["final_model"]["bloc"]["position"], [490, 24, 20], atol=1e-6)
    assert np.allclose(ir["final_model"]["cale"]["position"], [490, 24, 50], atol=1e-6)
    push = [n for n in nodes(ir["instructions"]) if n["node"] == "Contact"][1]
    assert np.allclose(np.array(push["transform_world"])[:3, 3], [8, 4, 0], atol=1e-6)
    stack = next(n for n in nodes(ir["instructions"]) if n["line"] == 13)
    assert stack["node"] == "MoveFrame" and stack["anchor"] == "bloc"
    assert compile_program(CONF / "pousse-oblique.lmo", target="lm").ok  # and LM says it


def test_a_contact_places_its_fixed_side_and_targets_on_it_follow():
    """§4.3.2 step 1 at run time: each contact of Annexe A names the corner it places (``places``) and
    the motion the model expects of it (``nominal``: from where it starts, its approach's start for the
    first, to where it ends); the move away after the release is written relative to the corner
    (``anchor``); the LM says the same (``pdep := ROBOT`` where the contact starts, ``coin := ROBOT *
    (INVERSE(pdep) * (n * coin))`` after its function). The oblique push places nothing: where it ends
    is known only at run time."""
    from lmobj.compiler.geometry import Pose

    ir = ir_of(EXAMPLES / "annexe-a" / "simplifie.lmo")
    contacts = [n for n in nodes(ir["instructions"]) if n["node"] == "Contact"]
    assert [c["places"] for c in contacts] == [["coin"]] * 3
    assert [c["approach"] for c in contacts] == [True, False, False]
    moves = list(nodes(ir["instructions"]))
    first = moves.index(contacts[0])
    assert moves[first - 1]["node"] == "MoveFrame" and moves[first - 1]["contact_start"]  # its approach
    def matrix(p: dict) -> np.ndarray:
        return Pose.from_quaternion(p["quaternion"], p["position"]).matrix()

    for c, start in zip(contacts, [moves[first - 2]] + contacts[:2]):  # each counted from where it starts
        assert np.allclose(matrix(c["nominal"]) @ matrix(start["model_after"]["pince"]),
                           matrix(c["model_after"]["pince"]), atol=1e-8)
    away = [n for n in nodes(ir["instructions"]) if n["node"] == "MoveFrame"][-1]
    assert away["anchor"] == "coin"
    lm = compile_program(EXAMPLES / "annexe-a" / "simplifie.lmo", target="lm").output
    assert lm.count("coin := ROBOT * (INVERSE(pdep) * (") == 3 and lm.count("pdep := ROBOT ;") == 3
    push = ir_of(CONF / "pousse-oblique.lmo")
    assert [n.get("places") for n in nodes(push["instructions"]) if n["node"] == "Contact"][1] is None
    # nor does a turn about an imposed axis: it stops when the turning feature first touches (an edge's
    # far end), which is not the pose of the relation (planifie's steps 3, 5 and 6)
    planned = ir_of(EXAMPLES / "annexe-a" / "planifie.lmo")
    assert [(n["rotation"] is not None, n.get("places")) for n in nodes(planned["instructions"])
            if n["node"] == "Contact"] == [(False, ["coin"]), (True, None), (True, None), (False, ["coin"]),
                                           (True, None), (False, ["coin"])]


def above_the_corner(tmp_path: Path, *contacts: str) -> Path:
    """A program on Annexe A's world: the cube grasped and carried above the corner (r1), then
    ``contacts``, one instruction a line."""
    shutil.copy(EXAMPLES / "annexe-a" / "annexe-a.lmw", tmp_path / "annexe-a.lmw")
    path = tmp_path / "p.lmo"
    path.write_text('(INIT-GEO "annexe-a.lmw")\n'
                    "(REALISER-S (r-robot SUR r0) (VIA (c0 c1 c2 c3)))\n(SAISIR (r-robot SUR r-prise0))\n"
                    "(REALISER-S (r-robot SUR r1))\n" + "".join(c + "\n" for c in contacts), encoding="utf-8")
    return path


def test_several_contact_relations_are_sought_in_turn(tmp_path):
    """((face-F1 SUR face-B1) (face-F2 SUR face-B2)): the floor, then the wall keeping the floor."""
    path = above_the_corner(tmp_path, "(REALISER-C ((face-F1 SUR face-B1) (face-F2 SUR face-B2)))")
    ir = ir_of(path)
    contacts = [n for n in nodes(ir["instructions"]) if n["node"] == "Contact"]
    assert [(c["line"], [m["relation"] for m in c["maintained"]]) for c in contacts] == [
        (5, []), (5, ["(face-F1 SUR face-B1)"])]
    for c in contacts:
        assert all(r["distance_mm"] < 1e-6 for r in c["residuals"])


def test_each_contact_of_a_guarded_instruction_is_checked_and_named_as_its_own_relation():
    """Under GARDE the second contact of ``((face-F1 SUR dessus) (face-butee SUR face-avant))`` runs inside
    the clause that follows the guard: it is still the stop's (``sought``), so no W951 is said of the
    table's relation along the stop's direction, and the LM's failure names the stop (both were the
    table's: a tester's find)."""
    ir = ir_of(HERE / "garde-deux.lmo")
    assert [n["sought"] for n in nodes(ir["instructions"]) if n["node"] == "Contact"] == [0, 1]
    lm = compile_program(HERE / "garde-deux.lmo", target="lm").output
    assert "ECHEC(8, 'contact (face-F1 SUR dessus)')" in lm and "ECHEC(8, 'contact (face-butee SUR face-avant)')" in lm


def test_a_contact_the_kept_ones_forbid_is_an_error(tmp_path):
    path = above_the_corner(tmp_path, "(REALISER-C (face-F1 SUR face-B1))",
                            "(REALISER-C (face-F3 SUR face-B1) (MAINTENIR (face-F1 SUR face-B1)))")
    r = compile_program(path, target="ir")
    (d,) = [d for d in r.diagnostics if d.is_error]
    assert d.code == "E907" and d.span.line == 6 and [lab.span.text for lab in d.labels] == ["(face-F1 SUR face-B1)"]


@pytest.mark.parametrize("tilt", [0.1, 0.5, 3.0])
def test_a_kept_contact_broken_within_the_uncertainty_is_not_an_error(tmp_path, tilt):
    """The stop leans ``tilt`` degrees: the block cannot lie flat on the table and on the stop at once. Within
    the world's INCERTITUDE (1°) the cell may well be so; the model takes the pose nearest to both, each
    relation within the INCERTITUDE (W008). Beyond it the contact would break the kept one (E907)."""
    world = (CONF / "pousse.lmw").read_text(encoding="utf-8")
    assert "(SOLIDE butee FIXE (POSE (520 60 30))" in world
    (tmp_path / "pousse.lmw").write_text(world.replace("(SOLIDE butee FIXE (POSE (520 60 30))",
                                                       f"(SOLIDE butee FIXE (POSE (520 60 30) (ROT (0 1 0) {tilt}))"),
                                         encoding="utf-8")
    path = tmp_path / "p.lmo"
    shutil.copy(CONF / "pousse-oblique.lmo", path)
    r = compile_program(path, target="ir")
    found = [(d.code, d.span.line) for d in r.diagnostics]
    if tilt > 1.0:
        assert ("E907", 9) in found and r.output is None
        return
    assert found == [("W008", 9)], found
    push = [n for n in nodes(json.loads(r.output)["instructions"]) if n["node"] == "Contact"][1]
    assert {x["relation"] for x in push["residuals"]} == {"(face-avant SUR face-butee)", "(face-F1 SUR dessus)"}
    for x in push["residuals"]:
        assert x["distance_mm"] < 1e-6 and 0 < math.degrees(x["angle_rad"]) <= tilt + 1e-9, x


def test_keeping_a_contact_that_is_not_made_is_an_error(tmp_path):
    """MAINTENIR keeps contacts already made (thesis §4.3.2): keeping F1 on the floor while the cube is
    still 110 mm above it cannot be done (before, it compiled, and the run stopped: no contact)."""
    keep = "(REALISER-C (face-F2 SUR face-B2) (MAINTENIR (face-F1 SUR face-B1)))"
    r = compile_program(above_the_corner(tmp_path, keep), target="ir")
    (d,) = [d for d in r.diagnostics if d.is_error]
    assert d.code == "E908" and d.span.line == 5 and d.span.text == "(face-F1 SUR face-B1)"
    assert "not made" in d.message and r.output is None
    # made first, it may be kept
    made = above_the_corner(tmp_path, "(REALISER-C (face-F1 SUR face-B1))", keep)
    assert not [d for d in compile_program(made, target="ir").diagnostics if d.is_error]


def test_the_prism_seats_in_simulation_as_the_model_says(tmp_path):
    from lmobj.compiler.geometry import Pose
    from lmobj.runtime.executor import Options
    from lmobj.runtime.run import execute

    r = compile_program(HERE / "coin-80.lmo", target=None)
    report = execute(r.ir, r.world, Options(uncertainty=(1.0, 1.0), seed=1), model_dir=tmp_path)
    assert report.status == "ok", report.failure
    pose = lambda d: Pose.from_quaternion(d["quaternion"], d["position"])  # noqa: E731
    prism, coin = pose(report.true_final["prisme"]), pose(report.true_final["coin"])
    assert float(np.linalg.norm(prism.t - coin.t)) < 0.5
    cos = (float(np.trace(prism.R.T @ coin.R)) - 1.0) / 2.0
    assert math.degrees(math.acos(max(-1.0, min(1.0, cos)))) < 0.5


def true_against_model(program: Path, tmp_path: Path, *, held: bool = False) -> tuple[float, float, dict]:
    """Run ``program`` with no uncertainty (``held``: without its final LACHER, the prism still pressed
    on its contacts): the true prism against the IR's final model (mm, degrees), and how far each vertex
    of the faces kept is above (+) or into (−) the true corner's plane (mm)."""
    from lmobj.compiler.geometry import Pose
    from lmobj.runtime.executor import Options
    from lmobj.runtime.run import execute

    if held:
        text = program.read_text(encoding="utf-8").replace("(LACHER (r-robot SUR r3))\n", "")
        world = HERE / ("coin-80.lmw" if "coin-80" in program.name else "coin-100.lmw")  # its INIT-GEO
        shutil.copy(world, tmp_path / world.name)
        program = tmp_path / program.name
        program.write_text(text, encoding="utf-8")
    r = compile_program(program, target=None)
    assert r.ok, [(d.code, d.message) for d in r.diagnostics]
    model = ir_of(program, warnings=warned(program.stem))["final_model"]["prisme"]
    report = execute(r.ir, r.world, Options(), model_dir=tmp_path)
    assert report.status == "ok", report.failure
    pose = lambda d: Pose.from_quaternion(d["quaternion"], d["position"])  # noqa: E731
    true, coin, m = pose(report.true_final["prisme"]), pose(report.true_final["coin"]), pose(model)
    cos = (float(np.trace(true.R.T @ m.R)) - 1.0) / 2.0
    (corps,) = next(s for s in r.world.solids if s.name == "prisme").components
    skew = math.radians(10.0 if "coin-80" in program.name else -10.0)  # the third wall's turn (the .lmw)
    heights = {}  # F1 (the prism's face 0) on the floor, F2 (face 2) on x = 0, F3 (face 3) on the third wall
    for face, normal in ((0, (0, 0, 1)), (2, (1, 0, 0)), (3, (-math.sin(skew), math.cos(skew), 0))):
        n = coin.R @ np.asarray(normal, float)
        heights[face] = [float(n @ (true.apply(corps.vertices[i]) - coin.t)) for i in corps.faces[face]]
    return float(np.linalg.norm(true.t - m.t)), math.degrees(math.acos(max(-1.0, min(1.0, cos)))), heights


def test_a_wall_kept_in_an_obtuse_corner_does_not_stop_the_last_contact(tmp_path):
    """100° corner, the skewed wall kept while the wall x = 0 is sought along −x: the seek and the
    re-making slide on the kept planes (before, the seek pressed into the obtuse wall and stopped on it,
    0.5 mm off the wall x = 0), and every face ends on its wall, released as the model says."""
    dist, ang, heights = true_against_model(HERE / "coin-100-oblique.lmo", tmp_path)
    assert dist < 0.1 and ang < 0.1, (dist, ang)
    assert all(abs(h) < 0.1 for hs in heights.values() for h in hs), heights


@pytest.mark.parametrize("program", CORNERS[2:] + [pytest.param(p, marks=pytest.mark.slow) for p in CORNERS[:2]])
def test_the_kept_faces_stay_flat_while_held(program, tmp_path):
    """Each contact made keeping others turns only about what they leave free (a face kept on the floor:
    about the floor's normal; two walls: not at all), so the faces kept stay flat: pressed, before the
    release, the prism is within 0.2° of the model (before: up to 0.84°); its position is off by the
    simulated contacts' interpenetration under the pressing force (0.1–0.4 mm, docs/runtime.md)."""
    dist, ang, heights = true_against_model(HERE / f"{program}.lmo", tmp_path, held=True)
    assert ang < 0.2, (dist, ang, heights)
    assert all(-0.45 < h < 0.05 for hs in heights.values() for h in hs), heights  # on (into) each wall


@pytest.mark.slow
@pytest.mark.parametrize("program", CORNERS)
def test_the_prism_released_in_a_skewed_corner_is_where_the_model_says(program, tmp_path):
    dist, ang, heights = true_against_model(HERE / f"{program}.lmo", tmp_path)
    assert dist < 0.1 and ang < 0.1, (dist, ang)
    assert all(abs(h) < 0.1 for hs in heights.values() for h in hs), heights


@pytest.mark.slow
def test_the_wedge_lands_on_the_pushed_block_in_simulation(tmp_path):
    from lmobj.runtime.executor import Options
    from lmobj.runtime.run import execute

    r = compile_program(CONF / "pousse-oblique.lmo", target=None)
    for seed in (0, 1):
        report = execute(r.ir, r.world, Options(uncertainty=(1.0, 1.0), seed=seed), model_dir=tmp_path)
        assert report.status == "ok", report.failure
        bloc = np.array(report.true_final["bloc"]["position"])
        cale = np.array(report.true_final["cale"]["position"])
        assert abs(bloc[0] + 20 - report.true_start["butee"]["position"][0] + 10) < 1.0  # against the stop
        assert np.linalg.norm((cale - bloc)[:2]) < 2.0 and abs(cale[2] - bloc[2] - 30) < 0.5
