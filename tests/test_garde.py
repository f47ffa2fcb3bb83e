"""GARDE on REALISER-C (thesis §2.3.3: the guard stops the motion when one of its contacts occurs): every
motion of the instruction watches the guards — the approach and the contact primitive, with MAINTENIR
too; the first guard that stops a motion ends the instruction, and ``(GARDE-ACTIVE)`` tells the program.
The IR, the LM (``armer``, a motion function returning 2) and their runs agree."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from conftest import ROOT, sampled
from lmobj.compiler import ir
from lmobj.compiler.pipeline import compile_program
from lmobj.targets.ir import load as load_ir
from test_conformance import assert_conform, run_both

CONF = ROOT / "tests" / "conformance"
PROGRAM = CONF / "pousse-garde.lmo"
NEAR, FAR = CONF / "pousse-mur.lmw", CONF / "pousse-mur-loin.lmw"


def compiled(path, target="ir", **kw):
    r = compile_program(path, target=target, **kw)
    assert r.ok and not r.diagnostics, [(d.code, d.message) for d in r.diagnostics]
    return r


def push_node(ir_json: dict) -> dict:
    return next(n for n in ir_json["instructions"] if n["node"] == "Contact" and n["line"] == 10)


def test_a_contact_move_with_maintenir_watches_the_guards():
    """The push keeps the table (no approach move): before, its GARDE was dropped silently."""
    push = push_node(json.loads(compiled(PROGRAM).output))
    assert push["maintained"] and push["guards"] == [
        {"relation": "(face-cote SUR face-mur)", "sensor": "Fy", "threshold": 15.0, "garde": True}]


def test_the_approach_watches_its_own_contact_and_the_guards_and_the_rest_waits_on_them(tmp_path):
    src = tmp_path / "p.lmo"
    shutil.copy(NEAR, tmp_path / NEAR.name)
    src.write_text(f'(INIT-GEO "{NEAR.name}")\n(SAISIR (r-robot SUR bloc.r-prise))\n'
                   "(REALISER-S (r-robot (TRANSLAT (0 0 -1) 30)))\n(REALISER-S (r-robot SUR r-dessus))\n"
                   "(REALISER-S (r-robot SUR r-depart))\n"
                   "(REALISER-C (face-F1 SUR dessus) (GARDE (face-F1 SUR dessus)) (EFFORT ((Fz > 20))))\n",
                   encoding="utf-8")
    program = compiled(src, target=None).ir
    approach, rest = program.body[-2:]
    assert [g.garde for g in approach.guards] == [False, True]
    assert isinstance(rest, ir.Cond) and rest.clauses[0][0] == ir.ENot(ir.EGuard())
    contact, cond = rest.clauses[0][1]
    assert isinstance(contact, ir.Contact) and contact.guards[0].garde
    assert isinstance(cond.clauses[0][1][0], ir.Effort)
    lm = compiled(src, target="lm").output
    assert "armer(1, tabcapt, tabseuil) ;" in lm and "garde := (iret = 2) ;" in lm and "SI (NON garde) ALORS" in lm


def test_guards_and_guard_active_round_trip_through_the_ir_json(tmp_path):
    program = load_ir(compiled(PROGRAM, out_dir=tmp_path).output, str(tmp_path / "p.json"))
    push = next(n for n in program.body if isinstance(n, ir.Contact) and n.line == 10)
    assert [(g.text, g.sensor, g.threshold, g.garde) for g in push.guards] == [("(face-cote SUR face-mur)", 1, 15.0, True)]
    cond = next(n for n in program.body if isinstance(n, ir.Cond))
    assert cond.clauses[0][0] == ir.EGuard()


def test_unguarded_instructions_are_unchanged():
    program = compiled(CONF / "pousse-oblique.lmo", target=None).ir
    assert not any(isinstance(n, ir.Cond) for n in program.body)
    assert all(not n.guards for n in program.body if isinstance(n, ir.Contact))


@pytest.mark.parametrize("world,fired", sampled([(NEAR, True), (FAR, False)], lambda v: v[1]), ids=["wall-near", "wall-far"])
def test_the_guard_stops_the_push_and_the_program_reads_it(world, fired, tmp_path):
    """Near: the block's side meets the wall 5 mm into the push (2.5 mm of y): the push stops there and
    the program, reading (GARDE-ACTIVE), backs off 5 mm; far: the push reaches the stop (8 mm, 4 mm)."""
    ir_report, lm_report = run_both(PROGRAM, tmp_path, world=world)
    assert ir_report.status == "ok", ir_report.failure
    assert_conform(ir_report, lm_report)
    outcomes = [r.outcome for r in ir_report.instructions]
    assert ("guard" in outcomes) == fired
    assert ("guard" in [r.outcome for r in lm_report.instructions]) == fired
    bloc = np.array(ir_report.true_final["bloc"]["position"])
    expected = [487.0, 22.5 - 5.0] if fired else [490.0, 24.0]
    assert np.allclose(bloc[:2], expected, atol=0.5), bloc


def test_a_guard_fired_in_the_approach_skips_the_primitive(tmp_path):
    """The stop 5 mm nearer than the model says: the approach (to 2 mm of the contact) meets it; the guard
    is the contact itself, so (GARDE-ACTIVE) is true and the contact primitive does not run."""
    src = tmp_path / "p.lmo"
    shutil.copy(NEAR, tmp_path / NEAR.name)
    src.write_text(f'(INIT-GEO "{NEAR.name}")\n(SAISIR (r-robot SUR bloc.r-prise))\n'
                   "(REALISER-S (r-robot (TRANSLAT (0 0 -1) 30)))\n(REALISER-S (r-robot SUR r-dessus))\n"
                   "(REALISER-S (r-robot SUR r-depart))\n"
                   "(REALISER-C (face-avant SUR face-butee) (GARDE (face-avant SUR face-butee)))\n"
                   "(COND ((GARDE-ACTIVE) (LACHER (r-robot (TRANSLAT (0 0 -1) 40)))))\n", encoding="utf-8")
    ir_report, lm_report = run_both(src, tmp_path, displace=(("butee", (-5.0, 0.0, 0.0)),))
    assert ir_report.status == "ok", ir_report.failure
    assert_conform(ir_report, lm_report)
    kinds = [(r.line, r.outcome) for r in ir_report.instructions]
    assert (6, "guard") in kinds and not any(r.node == "Contact" for r in ir_report.instructions), kinds
    assert not any(r.node == "contact" for r in lm_report.instructions)
    assert any(r.instr == "LACHER" for r in ir_report.instructions)
