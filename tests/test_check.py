"""The checker's flow analysis: holding, ASSEMBLER groups, saved models, assignments, named situations."""

from __future__ import annotations

from pathlib import Path

import pytest

from lmobj.compiler.pipeline import check_program
from lmobj.compiler.source import SourceFile
from lmobj.compiler.world import Kind

WORLD = Path(__file__).parent / "diagnostics" / "world.lmw"


def codes(text: str) -> list[str]:
    path = WORLD.parent / "case.lmo"
    result = check_program(path, world=WORLD, source=SourceFile.from_text(str(path), text))
    assert not result.internal_error
    return [d.code for d in result.diagnostics]


def test_grasp_on_every_branch_then_release():
    assert codes("""
      (I = 1)
      (COND ((I > 0) (SAISIR (r-robot SUR r-prise)))
            (SINON (SAISIR (r-robot SUR r-prise2))))
      (LACHER (r-robot SUR r1))
    """) == []


def test_cond_without_else_may_skip_every_clause():
    assert codes("""
      (I = 1)
      (COND ((I > 0) (SAISIR (r-robot SUR r-prise))) (T (SAISIR (r-robot SUR r-prise2))))
      (LACHER (r-robot SUR r1))
    """) == []  # T as a test is an else
    assert codes("""
      (I = 1)
      (COND ((I > 0) (SAISIR (r-robot SUR r-prise))) ((I < 0) (SAISIR (r-robot SUR r-prise2))))
      (LACHER (r-robot SUR r1))
    """) == ["E302"]


def test_grasp_and_release_inside_a_loop():
    assert codes("""
      (I = 3)
      (TANTQUE (I > 0) FAIRE
        (SAISIR (r-robot SUR r-prise))
        (REALISER-S (r-robot SUR r1))
        (LACHER (r-robot SUR r-dessus))
        (I = I - 1))
      (SAISIR (r-robot SUR r-prise2))
    """) == []


def test_release_inside_loop_that_grasps_outside():
    # The second iteration releases with empty hands.
    assert codes("""
      (SAISIR (r-robot SUR r-prise))
      (I = 3)
      (TANTQUE (I > 0) FAIRE (LACHER (r-robot SUR r1)) (I = I - 1))
    """) == ["E302"]


def test_mover_depends_on_what_is_held():
    held_relation = "(REALISER-S (face-F1 SUR dessus))"
    assert codes(held_relation) == ["E202"]
    assert codes("(SAISIR (r-robot SUR r-prise))" + held_relation) == []
    assert codes("(SAISIR (r-robot SUR r-prise)) (LACHER (r-robot SUR r1))" + held_relation) == ["E202"]


def test_relation_may_be_written_either_way_round():
    assert codes("(SAISIR (r-robot SUR r-prise)) (REALISER-S (dessus SUR face-F1))") == []


def test_named_situation_checked_where_used():
    define = "(SITUATION pose (face-F1 SUR dessus))"
    assert codes(define) == []
    assert codes(define + "(REALISER-S pose)") == ["E202"]
    assert codes(define + "(SAISIR (r-robot SUR r-prise)) (REALISER-S pose) (REALISER-C pose (GARDE pose))") == []


def test_assembled_objects_move_together():
    base = "(ASSEMBLER (bloc cube2)) (SAISIR (r-robot SUR r-prise))"
    assert codes(base + "(REALISER-S (cube2.corps.face-zm SUR dessus))") == []
    assert codes(base + "(REALISER-S (cube2.corps.face-zm SUR face-F1))") == ["E201"]


def test_assembling_the_held_object_to_a_fixed_one():
    assert codes("(SAISIR (r-robot SUR r-prise)) (ASSEMBLER (bloc socle))") == ["E306"]


def test_restoring_the_model_restores_what_is_held():
    assert codes("(SAUVEGARDE-BASE) (SAISIR (r-robot SUR r-prise)) (RESTAURATION-BASE) (LACHER (r-robot SUR r1))") \
        == ["E302"]
    assert codes('(SAUVEGARDE-BASE "a") (SAISIR (r-robot SUR r-prise)) (SAUVEGARDE-BASE "b") (LACHER (r-robot SUR r1))'
                 ' (RESTAURATION-BASE "b") (LACHER (r-robot SUR r1))') == []
    assert codes('(RESTAURATION-BASE "ailleurs.lmm")') == ["W004"]


def test_definite_assignment():
    assert codes("(I = 1) (COND ((I > 0) (J = 1)) (SINON (J = 2))) (K = J)") == []
    assert codes("(I = 1) (COND ((I > 0) (J = 1))) (K = J)") == ["E501"]
    assert codes("(I = 1) (TANTQUE (I > 0) FAIRE (I = I - 1)) (K = I)") == []


def test_vectors_from_the_world_and_variables():
    assert codes("(SAISIR (r-robot SUR r-prise)) (V = (0 0 -1))"
                 "(REALISER-C (face-F1 SUR dessus) (SUIVANT V))"
                 "(REALISER-C (face-F1 SUR dessus) (SUIVANT bas))"
                 "(REALISER-C (face-F1 SUR dessus) (SUIVANT (TRANSLATION :VECT arête-A1)))"
                 "(REALISER-C (face-F1 SUR dessus) (SUIVANT (ROTATION :AXE (MAKE-AXE :PT point-P1 :VECT bas))))"
                 "(CORRIGER (face-F1 SUR dessus) (SUIVANT (Fx Fy 0)) (AMPLITUDE 2 * 0.5))") == []
    # a face is not a direction, a vector is not a point
    assert codes("(SAISIR (r-robot SUR r-prise)) (REALISER-C (face-F1 SUR dessus) (SUIVANT dessus))") == ["E104"]
    assert codes("(SAISIR (r-robot SUR r-prise))"
                 "(REALISER-C (face-F1 SUR dessus) (SUIVANT (ROTATION :AXE (MAKE-AXE :PT bas :VECT bas))))") \
        == ["E104"]


def test_verify_has_no_mover_rule():
    assert codes("(B = (VRF-SITUATION (face-F1 SUR dessus)))") == []


def test_saisir_object_inference():
    two = "((axe-pince SUR bloc.corps.arete-xp-yp) (face-pince SUR cube2.corps.face-zp))"
    assert codes(f"(SAISIR {two})") == ["E303"]
    # Two candidate solids: the name is required, and it picks one of them (thesis §3.5).
    assert codes(f"(SAISIR {two} bloc)") == []
    # A situation that relates the tool to two solids inconsistently is an error too.
    assert codes("(SAISIR ((r-robot SUR r-prise) (axe-pince SUR cube2.corps.axe-z)) bloc)") == ["E801"]
    assert codes("(SAISIR (r-robot SUR r-prise) socle)") == ["E305"]
    assert codes("(SAISIR (0 30 100 0 50 0) bloc) (LACHER (r-robot SUR r1))") == []


def test_typed_program_records_resolutions():
    path = WORLD.parent / "case.lmo"
    text = "(SAISIR (r-robot SUR r-prise)) (REALISER-S (face-F1 SUR dessus) (VIA (c0)))"
    result = check_program(path, world=WORLD, source=SourceFile.from_text(str(path), text))
    resolved = {span.text: e for span, e in result.typed.entities.items()}
    assert resolved["face-F1"].qualified == "bloc.face-F1"
    assert resolved["dessus"].qualified == "table.dessus"
    assert resolved["c0"].kind is Kind.CONFIG
    (grasped,) = result.typed.grasped.values()
    assert grasped.name == "bloc"


@pytest.mark.parametrize("text", [
    "(X = (1 0 0) * (0 1 0))",
    "(X = 1 + (1 0 0))",
    "(X = (NON 1))",
    "(X = (1 > (1 0 0)))",
    "(X = (ET T 1))",
    "(X = (1 (1 0 0) 3))",
])
def test_expression_type_errors(text):
    assert codes(text) == ["E502"]


def test_nested_loops_are_analysed_in_linear_work(monkeypatch):
    from lmobj.compiler.checking.context import Context

    calls = 0
    original = Context.block

    def counting(self, instructions, state):
        nonlocal calls
        calls += 1
        return original(self, instructions, state)

    monkeypatch.setattr(Context, "block", counting)
    depth = 30
    text = "(I = 1)" + "(TANTQUE (I > 0) FAIRE (SAISIR (r-robot SUR r-prise)) (LACHER (r-robot SUR r1)) " * depth + \
        "(I = 0)" + ")" * depth
    assert codes(text) == []
    assert calls < 20 * depth  # without memoised loop heads it grows like 2 ** depth
