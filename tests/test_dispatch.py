"""Every IR node type has a handler in every consumer: the executor (its table and its control flow), the
LM writer (its table), the text printer, and the JSON writer and reader (a round trip keeps the node's
type). A node added to compiler/ir.py fails here until each consumer handles it and it has a sample.
Upstream, every instruction node type of compiler/ast.py has its lowering in the lowering's table."""

from __future__ import annotations

import dataclasses
import inspect
import io
import re
import typing

import numpy as np
import pytest

from lmobj.compiler import ast, ir
from lmobj.compiler.geometry import Pose

#: every concrete node type of the IR (the classes of compiler/ir.py deriving from Node, but Motion)
NODE_TYPES = {c for _, c in inspect.getmembers(ir, inspect.isclass)
              if issubclass(c, ir.Node) and c not in (ir.Node, ir.Motion) and c.__module__ == ir.__name__}
CONTROL_FLOW = {ir.While, ir.Cond}  # the executor runs these itself (Executor.node), before its table

_point = ir.EntityRef("bloc.face-F1", "bloc", "plane", True, np.zeros(3), np.array([0.0, 0.0, -1.0]))
_plane = ir.EntityRef("table.dessus", "table", "plane", True, np.zeros(3), np.array([0.0, 0.0, 1.0]))
_rel = ir.RelRef("(face-F1 SUR dessus)", _point, _plane)
_motion = dict(mover=("robot",), solved=ir.Solved(None, "runtime"))  # the reader makes a Solved of a missing one
SAMPLES = {
    ir.MoveFrame: ir.MoveFrame(instr="REALISER-S", target=Pose.identity(), **_motion),
    ir.MoveJoints: ir.MoveJoints(instr="REALISER-S", values=(0.0,) * 6, **_motion),
    ir.Gripper: ir.Gripper(instr="SAISIR", action="FERMER"),
    ir.Bind: ir.Bind(instr="SAISIR", obj="bloc", to="robot"),
    ir.Unbind: ir.Unbind(instr="LACHER", obj="bloc", from_="robot"),
    ir.Contact: ir.Contact(instr="REALISER-C", threshold=-15.0, dis_max=10.0, **_motion),
    ir.Effort: ir.Effort(instr="REALISER-C", conditions=((2, ir.ENum(20.0)),), dis_max=5.0),
    ir.BreakContact: ir.BreakContact(instr="SUPPRIMER-C", distance=5.0, **_motion),
    ir.Correct: ir.Correct(instr="CORRIGER", direction=ir.EVec(ir.ENum(0.0), ir.ENum(1.0), ir.ENum(0.0)),
                           amplitude=ir.ENum(1.0), relations=(_rel,), corrects=("table",), **_motion),
    ir.RuntimeSolve: ir.RuntimeSolve(instr="REALISER-S", relations=(_rel,), **_motion),
    ir.Save: ir.Save(instr="SAUVEGARDE-BASE", path="m.json"),
    ir.Restore: ir.Restore(instr="RESTAURATION-BASE", path="m.json"),
    ir.WriteHistory: ir.WriteHistory(instr="ECRIRE-HISTORIQUE", entries=("(LIER bloc robot)",)),
    ir.Assign: ir.Assign(instr="AFFECTER", var="i", value=ir.ENum(1.0)),
    ir.Verify: ir.Verify(instr="VRF-SITUATION", test=ir.EVerify((_rel,), 0.1, 0.01)),
    ir.While: ir.While(instr="TANTQUE", condition=ir.ECmp("<", ir.EVar("i"), ir.ENum(3.0)),
                       body=(ir.Assign(instr="AFFECTER", var="i", value=ir.ENum(3.0)),)),
    ir.Cond: ir.Cond(instr="COND", clauses=((ir.ETrue(), (ir.Gripper(instr="LACHER", action="OUVRIR"),)),)),
}


def program(*body) -> ir.Program:
    solids = (("robot", Pose.identity(), False), ("bloc", Pose.from_translation([0, 0, 10]), False),
              ("table", Pose.identity(), True))
    return ir.Program(name="p", world=None, body=tuple(body), solids=solids, frames=(), final_model=None,
                      history=(), tool="robot", tool_frame="r-robot", uncertainty=(0.0, 0.0),
                      variables=(("i", "number"),))


def test_the_node_types_are_found_and_each_has_a_sample():
    assert {ir.MoveFrame, ir.Contact, ir.While, ir.Cond} <= NODE_TYPES
    assert set(SAMPLES) == NODE_TYPES
    ir.verify(program(*SAMPLES.values()))


def test_the_executor_handles_every_node():
    from lmobj.runtime.executor import _HANDLERS, Executor

    assert set(_HANDLERS) | CONTROL_FLOW == NODE_TYPES and not set(_HANDLERS) & CONTROL_FLOW
    assert all(h is getattr(Executor, h.__name__) for h in _HANDLERS.values())
    control = inspect.getsource(Executor.node)
    assert all(f"isinstance(n, ir.{c.__name__})" in control for c in CONTROL_FLOW)


def test_the_lm_writer_handles_every_node():
    from lmobj.targets import lm

    assert set(lm._HANDLERS) == NODE_TYPES
    for t, sample in SAMPLES.items():
        diagnostics = lm.emit(program(sample), io.StringIO())
        # what LM cannot say is refused with a diagnostic (E901/E906), never a crash
        assert all(d.code in ("E901", "E906") for d in diagnostics), (t.__name__, diagnostics)


@pytest.mark.parametrize("t", sorted(NODE_TYPES, key=lambda c: c.__name__), ids=lambda c: c.__name__)
def test_the_text_printer_and_the_json_writer_and_reader_handle_every_node(t):
    from lmobj.targets.ir import load, to_json

    p = program(SAMPLES[t])
    text = ir.format_ir(p)
    assert f"\n{t.__name__.lower()} " in text or f"\n{t.__name__.lower()}\n" in text, text
    import json

    back = load(json.dumps(to_json(p)), "p.json")
    assert [type(n) for n in back.body] == [t]
    assert ir.format_ir(back) == text
    for f in dataclasses.fields(t):  # every field of the node made it through
        if f.name != "span":
            assert repr(getattr(back.body[0], f.name)) == repr(getattr(SAMPLES[t], f.name)), f.name


# -- the checker: one rule per instruction -------------------------------------------------------------

#: the instructions whose rule is not named after their keyword (`=` has no letters; SITUATION defines one)
_CHECK_NAMES = {"Assign": "check_assign", "SituationDef": "check_situation_def"}


def test_the_checker_has_a_rule_for_every_instruction():
    """compiler/check.py's HANDLERS has one rule for every instruction node of compiler/ast.py (the
    Instruction union, the KEYWORDS table) and nothing else; each is ``check_<keyword>``, found in the
    module of its family under compiler/checking/."""
    import typing

    from lmobj.compiler import ast
    from lmobj.compiler.check import HANDLERS

    instructions = set(typing.get_args(ast.Instruction))
    assert {ast.RealiserS, ast.TantQue, ast.Assign} <= instructions
    assert instructions == set(ast.KEYWORDS)
    assert set(HANDLERS) == instructions
    for t, rule in HANDLERS.items():
        name = _CHECK_NAMES.get(t.__name__) or "check_" + ast.KEYWORDS[t].lower().replace("-", "_")
        assert rule.__name__ == name, t.__name__
        assert rule.__module__.startswith("lmobj.compiler.checking."), rule.__module__
        module = inspect.getmodule(rule)
        assert getattr(module, name) is rule


def test_the_checker_dispatches_through_its_table(monkeypatch):
    """Context.instruction finds the rule in the table (a rule replaced there is the one that runs)."""
    from lmobj.compiler import ast
    from lmobj.compiler.check import HANDLERS
    from lmobj.compiler.pipeline import check_program
    from lmobj.compiler.source import SourceFile
    from pathlib import Path

    seen = []

    def counted(cx, ins, state):
        seen.append(type(ins))
        return state
    monkeypatch.setitem(HANDLERS, ast.Assign, counted)
    text = "(X = 1)\n(TANTQUE (X > 0) FAIRE (X = 0))\n"
    check_program(Path("p.lmo"), source=SourceFile.from_text("p.lmo", text))
    assert seen.count(ast.Assign) >= 2


# -- the lowering: one function per instruction node type ------------------------------------------------

#: every instruction node type (what a program's instructions, and a TANTQUE's or COND's body, hold)
INSTRUCTION_TYPES = set(typing.get_args(ast.Instruction))


def test_the_instruction_types_are_found():
    assert {ast.RealiserS, ast.RealiserC, ast.TantQue, ast.Assign} <= INSTRUCTION_TYPES
    assert INSTRUCTION_TYPES == set(ast.KEYWORDS)  # every instruction has its keyword, and only they
    assert all(issubclass(t, ast.Node) for t in INSTRUCTION_TYPES)


def test_the_lowering_handles_every_instruction_and_nothing_else():
    from lmobj.compiler import lower as compat
    from lmobj.compiler import lowering

    assert set(lowering.HANDLERS) == INSTRUCTION_TYPES
    assert not {ast.Program, ast.CondClause, ast.Relation, ast.Via, ast.Garde, ast.Number} & set(lowering.HANDLERS)
    assert compat.HANDLERS is lowering.HANDLERS and compat.lower is lowering.lower


@pytest.mark.parametrize("t", sorted(INSTRUCTION_TYPES, key=lambda c: c.__name__), ids=lambda c: c.__name__)
def test_each_instruction_is_lowered_by_the_function_named_after_it(t):
    """``lower_<instruction>`` (RealiserC: lower_realiser_c), in a module of the lowering package, taking
    the lowering's state and the instruction."""
    from lmobj.compiler import lowering

    handler = lowering.HANDLERS[t]
    snake = re.sub(r"(?<!^)(?=[A-Z])", "_", t.__name__).lower()
    assert handler.__name__ == f"lower_{snake}"
    assert handler.__module__.startswith("lmobj.compiler.lowering.")
    assert getattr(inspect.getmodule(handler), handler.__name__) is handler
    assert list(inspect.signature(handler).parameters) == ["cx", "ins"]


def test_the_lowering_dispatches_through_its_table(monkeypatch):
    """Lowering the examples calls the table's function for each of their instructions (nested ones
    too), in source order; they hold every instruction type but two."""
    from conftest import example_programs
    from lmobj.compiler import lowering
    from lmobj.compiler.pipeline import compile_program

    seen = []
    for t, handler in list(lowering.HANDLERS.items()):
        def traced(cx, ins, handler=handler):
            if not cx.silent:  # not the silent runs of a loop body
                seen.append(ins)
            return handler(cx, ins)
        monkeypatch.setitem(lowering.HANDLERS, t, traced)
    met = set()
    for path in example_programs():
        seen.clear()
        result = compile_program(path, target=None, stop_after="lower")
        assert result.ok, (path, result.diagnostics)
        expected = list(ast.walk_instructions(result.typed.program.instructions))
        assert [id(i) for i in seen] == [id(i) for i in expected], path
        met |= {type(i) for i in expected}
    assert INSTRUCTION_TYPES - met <= {ast.SupprimerC, ast.VrfStatement}, met  # no example has these
