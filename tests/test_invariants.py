"""Claims that fail when the rule breaks, without a golden file: the IR verifier rejects what the targets
cannot take, the contact test reads the sensor's sign, every threshold has the sign of the force the
contact exerts, and CORRIGER moves the fixed side's model with the mover (benchmarks/mutations.py applies
the mutations these tests are meant to catch, docs/design.md says which)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT
from lmobj.compiler import ir
from lmobj.compiler.geometry import Pose
from lmobj.compiler.pipeline import compile_program
from lmobj.runtime.controller import passed

# -- the verifier -------------------------------------------------------------------------------------

SOLIDS = (("robot", Pose.identity(), False), ("bloc", Pose.from_translation([0, 0, 10]), False),
          ("table", Pose.identity(), True))


def program(*body) -> ir.Program:
    return ir.Program(name="p", world=None, body=tuple(body), solids=SOLIDS, frames=(), final_model=None,
                      history=(), tool="robot", tool_frame="r-robot", uncertainty=(0.0, 0.0))


def move(**kw) -> ir.MoveFrame:
    fields = dict(instr="REALISER-S", mover=("robot",), target=Pose.identity(), speed=0.5, mode="LIBRE")
    fields.update(kw)
    return ir.MoveFrame(**fields)


def contact(**kw) -> ir.Contact:
    fields = dict(instr="REALISER-C", mover=("robot",), kind="plane-plane", sensor=2, threshold=-15.0,
                  dis_max=10.0, direction=np.array([0.0, 0.0, 1.0]))
    fields.update(kw)
    return ir.Contact(**fields)


def test_the_verifier_accepts_a_well_formed_program():
    ir.verify(program(move(), contact(), contact(places=("table",), nominal=Pose.identity()), ir.Gripper(instr="SAISIR", action="FERMER"),
                      ir.Bind(instr="SAISIR", obj="bloc", to="robot"),
                      ir.While(instr="TANTQUE", condition=ir.ETrue(), body=(contact(kind="line-plane", irot=3),)),
                      ir.Correct(instr="CORRIGER", mover=("robot",), direction=ir.ENum(1.0),
                                 amplitude=ir.ENum(1.0), corrects=("table",))))


@pytest.mark.parametrize("node,message", [
    (move(mover=("nobody",)), "unknown mover nobody"),
    (move(relative=Pose.identity()), "a relative transform or a target, not both"),
    (move(target=None), "a relative transform or a target, not both"),
    (move(anchor="table"), "an anchored MoveFrame needs"),
    (move(speed=0.0), "speed 0.0 outside [0.001, 1]"),
    (move(speed=1.5), "speed 1.5 outside [0.001, 1]"),
    (move(mode="VOLANT"), "mode VOLANT"),
    (contact(kind="point-point"), "contact kind point-point"),
    (contact(threshold=0.0), "contact parameters"),
    (contact(sensor=6), "contact parameters"),
    (contact(dis_max=0.0), "contact parameters"),
    (contact(direction=np.array([0.0, 0.0, 2.0])), "direction not unit"),
    (contact(kind="line-plane", irot=None), "irot None"),
    (contact(kind="line-plane", irot=7), "irot 7"),
    (contact(sought=-1), "sought -1"),
    (contact(places=("table",)), "a contact places known solids that do not move with it"),
    (contact(places=("nowhere",), nominal=Pose.identity()), "a contact places known solids that do not move"),
    (contact(places=("robot",), nominal=Pose.identity()), "a contact places known solids that do not move"),
    (ir.Correct(instr="CORRIGER", mover=("robot",), direction=ir.ENum(1.0), amplitude=ir.ENum(1.0),
                corrects=("nowhere",)), "corrects an unknown solid"),
    (ir.Gripper(instr="SAISIR", action="SERRER"), "gripper SERRER"),
    (ir.Bind(instr="SAISIR", obj="fantome", to="robot"), "unknown solid fantome"),
    (ir.Unbind(instr="LACHER", obj="fantome", from_="robot"), "unknown solid fantome"),
])
def test_the_verifier_rejects_each_broken_invariant_also_inside_control_flow(node, message):
    for body in ((node,), (ir.While(instr="TANTQUE", condition=ir.ETrue(), body=(node,)),),
                 (ir.Cond(instr="COND", clauses=((ir.ETrue(), (move(), node)),)),)):
        with pytest.raises(ir.IRError, match=message.replace("[", r"\[").replace("(", r"\(")):
            ir.verify(program(*body))


def test_an_ir_file_that_breaks_an_invariant_is_refused(tmp_path):
    from lmobj.targets.ir import FormatError, load

    r = compile_program(EXAMPLES / "annexe-a" / "simplifie.lmo", target="ir", out_dir=tmp_path)
    assert r.ok, r.diagnostics
    load(r.output, str(tmp_path / "simplifie.json"))  # the untouched file reads back
    data = json.loads(r.output)
    node = next(n for n in data["instructions"] if n["node"] == "Contact")
    node["dis_max"] = 0.0
    with pytest.raises(FormatError, match="the IR breaks an invariant: .*contact parameters"):
        load(json.dumps(data), str(tmp_path / "simplifie.json"))


@pytest.mark.parametrize("break_it, message", [
    (lambda d: _first(d, "MoveFrame").update(frame_in_tool=None), "frame_in_tool is null"),
    (lambda d: _first(d, "MoveFrame").update(via=[None]), "a via pose is null"),
    (lambda d: d["instructions"].append(_verify({"name": "cube.r-prise", "solid": "cube", "kind": "frame",
                                                 "real": False, "point": [0, 0, 25]})),
     "frame 'cube.r-prise' has no quaternion"),
    (lambda d: d["instructions"].append(_verify({"name": "table.dessus", "solid": "table", "kind": "plane",
                                                 "real": True, "point": [0, 0, 20]})),
     "plane 'table.dessus' has no direction"),
], ids=["frame_in_tool", "via", "frame quaternion", "plane direction"])
def test_an_ir_file_without_a_pose_or_a_direction_that_a_run_needs_is_refused(tmp_path, break_it, message):
    """Before, these read back and the run ended in an internal error (a None pose or quaternion)."""
    from lmobj.targets.ir import FormatError, load

    r = compile_program(EXAMPLES / "cube" / "cube.lmo", target="ir", out_dir=tmp_path)
    assert r.ok, r.diagnostics
    data = json.loads(r.output)
    break_it(data)
    with pytest.raises(FormatError, match=message):
        load(json.dumps(data), str(tmp_path / "cube.json"))


def _first(data: dict, kind: str) -> dict:
    return next(n for n in data["instructions"] if n["node"] == kind)


def _verify(entity: dict) -> dict:
    return {"node": "Verify", "instr": "VRF-SITUATION", "line": None, "column": None, "span": None,
            "test": {"verify": [{"relation": "(a SUR b)", "mover": entity, "fixed": entity}], "tol_mm": 1.0,
                     "tol_rad": 0.01}}


def test_the_compiler_verifies_what_it_lowers(monkeypatch):
    """A lowering that made a broken node is an internal error (E999), not an output."""
    from lmobj.compiler import lowering

    real = lowering.lower

    def broken(*args, **kwargs):
        p = real(*args, **kwargs)
        return dataclasses.replace(p, body=p.body + (ir.Gripper(instr="LACHER", action="LACHER"),))

    monkeypatch.setattr(lowering, "lower", broken)
    r = compile_program(EXAMPLES / "cube" / "cube.lmo", target="lm")
    assert not r.ok and r.output is None
    assert [d.code for d in r.diagnostics if d.is_error] == ["E999"]
    assert "gripper LACHER" in r.diagnostics[-1].message


# -- the sign of a contact ------------------------------------------------------------------------------

@pytest.mark.parametrize("value,threshold,eps,made", [
    (20.0, 15.0, 0.0, True), (-20.0, 15.0, 0.0, False),  # the reading must have the threshold's sign
    (-20.0, -15.0, 0.0, True), (20.0, -15.0, 0.0, False),
    (14.9, 15.0, 0.0, False), (15.0, 15.0, 0.0, True), (-15.0, -15.0, 0.0, True),
    (17.0, 15.0, 3.0, False), (18.0, 15.0, 3.0, True),  # |value| ≥ |seuil ± eps|
    (-17.0, -15.0, 3.0, False), (-18.0, -15.0, 3.0, True), (-18.0, 15.0, 3.0, False),
])
def test_a_contact_is_made_when_the_reading_has_the_thresholds_sign_and_size(value, threshold, eps, made):
    assert passed(value, threshold, eps) is made


PROGRAMS = sorted(EXAMPLES.glob("*/*.lmo")) + sorted((ROOT / "tests" / "conformance").glob("*.lmo"))


def _contacts_and_guards(path: Path):
    r = compile_program(path, target=None)
    assert r.ok, r.diagnostics
    return list(ir.walk(r.ir.body))


@pytest.fixture(scope="module")
def compiled() -> dict[str, list]:
    return {p.name: _contacts_and_guards(p) for p in PROGRAMS}


def test_a_contact_threshold_has_the_sign_of_the_reaction(compiled):
    """The sensor reads the force the fixed side exerts on the mover, against the seek motion: the
    threshold's sign is the opposite of the seek direction's component on the sensor's axis (§4.3.2)."""
    seen = set()
    for name, nodes in compiled.items():
        for n in nodes:
            if isinstance(n, ir.Contact) and n.rotation is None:
                seen.add((n.sensor, np.sign(n.threshold)))
                assert abs(n.direction[n.sensor]) > 0.1, (name, n.line)
                assert np.sign(n.threshold) == -np.sign(n.direction[n.sensor]), (name, n.line, n.threshold)
                for g in n.guards:  # a GARDE contact the push runs into
                    if abs(n.direction[g.sensor]) > 0.1:
                        assert np.sign(g.threshold) == -np.sign(n.direction[g.sensor]), (name, n.line, g.text)
    # the examples and conformance programs seek contacts along the three axes, both ways
    assert {k for k, _ in seen} == {0, 1, 2} and {s for _, s in seen} == {-1.0, 1.0}


def test_an_approach_stops_on_its_contact_as_the_primitive_does(compiled):
    """The approach move of REALISER-C watches the contact the primitive then seeks: same sensor, same
    signed threshold (the same contact, met early)."""
    pairs = 0
    for name, nodes in compiled.items():
        for a, b in zip(nodes, nodes[1:]):
            own = [g for g in getattr(a, "guards", ()) if not g.garde] if isinstance(a, ir.MoveFrame) else []
            if own and isinstance(b, ir.Contact):
                pairs += 1
                assert (own[0].sensor, own[0].threshold) == (b.sensor, b.threshold), (name, a.line)
    assert pairs >= 5


# -- CORRIGER's correction -----------------------------------------------------------------------------

def test_corriger_moves_the_fixed_sides_model_with_the_mover(tmp_path):
    """§2.1: the sensor found the fixed side where the mover is; the run-time model of the table follows
    the measured correction (3 mm along tool y, which is world −y with the tool upside down on r-prise),
    its true pose stays."""
    from test_lower import WORLD
    from lmobj.runtime.executor import Options
    from lmobj.runtime.run import execute

    (tmp_path / "p.lmw").write_text(WORLD, encoding="utf-8")
    (tmp_path / "p.lmo").write_text('(INIT-GEO "p.lmw")\n(SAISIR (r-robot SUR r-prise))\n'
                                    "(CORRIGER (face-F1 SUR dessus) (SUIVANT (0 1 0)) (AMPLITUDE 3))\n",
                                    encoding="utf-8")
    r = compile_program(tmp_path / "p.lmo", target=None)
    assert r.ok, r.diagnostics
    (correct,) = [n for n in r.ir.body if isinstance(n, ir.Correct)]
    assert correct.corrects == ("table",)
    report = execute(r.ir, r.world, Options(), model_dir=tmp_path)
    assert report.status == "ok", report.failure
    moved = np.subtract(report.model_final["table"]["position"], [550, 0, -20])
    assert np.allclose(moved, [0, -3, 0], atol=0.3), moved
    assert np.allclose(report.true_final["table"]["position"], [550, 0, -20], atol=1e-6)
