"""Every example under examples/ parses and checks, without errors or warnings."""

from __future__ import annotations

import pytest

from conftest import EXAMPLES, example_programs, example_worlds
from lmobj.compiler import ast
from lmobj.compiler.diagnostics import render_human
from lmobj.compiler.pipeline import check_program, check_world

SCENARIOS = ["annexe-a", "bas-niveau", "cube", "figure-3-2", "figure-3-4", "goujon"]


def test_every_scenario_of_spec_section_10_is_shipped():
    assert sorted(p.name for p in EXAMPLES.iterdir() if p.is_dir()) == SCENARIOS
    for name in SCENARIOS:
        assert list((EXAMPLES / name).glob("*.lmw")), name
        assert list((EXAMPLES / name).glob("*.lmo")), name


@pytest.mark.parametrize("path", example_programs(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_program_checks(path):
    result = check_program(path)
    assert result.diagnostics == [], render_human(result.diagnostics)
    assert result.typed is not None


@pytest.mark.parametrize("path", example_worlds(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_world_checks(path):
    result = check_world(path)
    assert result.diagnostics == [], render_human(result.diagnostics)


def test_annexe_a_has_both_programs_of_the_annex():
    planned = check_program(EXAMPLES / "annexe-a" / "planifie.lmo")
    simple = check_program(EXAMPLES / "annexe-a" / "simplifie.lmo")
    kinds = [type(i).__name__ for i in planned.program.instructions]
    assert kinds.count("RealiserC") == 6 and kinds.count("Saisir") == 1 and kinds.count("Lacher") == 1
    assert [type(i).__name__ for i in simple.program.instructions].count("RealiserC") == 3
    # SAISIR infers the cube from the fixed side of its situation (thesis §2.3.2).
    (grasp,) = [i for i in planned.program.instructions if isinstance(i, ast.Saisir)]
    assert planned.typed.grasped[grasp.span].name == "bloc"


def test_goujon_has_the_loop_of_section_2_3_4():
    result = check_program(EXAMPLES / "goujon" / "goujon.lmo")
    loops = [i for i in result.program.instructions if isinstance(i, ast.TantQue)]
    assert len(loops) == 1
    (cond,) = loops[0].body
    assert isinstance(cond, ast.Cond)
    corriger, assign, retry = cond.clauses[0].body
    assert isinstance(corriger, ast.Corriger)
    assert corriger.suivant.direction.vector == ast.VectorLit(ast.Sensor("Fx", span=None), ast.Sensor("Fy", span=None),
                                                             ast.Number(0.0, span=None), span=None)
    assert corriger.amplitude.value == ast.BinOp("/", ast.Var(ast.Name("I", span=None), span=None),
                                                 ast.Number(2.0, span=None), span=None)
    assert isinstance(retry, ast.RealiserS) and retry.garde is not None
