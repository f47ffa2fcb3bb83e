"""The grammar: LALR with a contextual lexer, keyword spelling rules, the builder's coverage of its rules."""

from __future__ import annotations

import pytest
from lark.exceptions import UnexpectedInput

from lmobj.compiler import ast
from lmobj.compiler.diagnostics import Diagnostics
from lmobj.compiler.parse import _Builder, parse_program, parse_world
from lmobj.compiler.source import SourceFile
from lmobj.grammar import build_parser
from lmobj.grammar.syntax_errors import EXAMPLES


def parse(text: str) -> ast.Program:
    diags = Diagnostics()
    program = parse_program(SourceFile.from_text("t.lmo", text), diags)
    assert not diags.has_errors, [d.message for d in diags]
    return program


def test_parser_is_lalr_with_contextual_lexer():
    parser = build_parser()
    assert parser.options.parser == "lalr"
    assert parser.options.lexer == "contextual"


def test_builder_handles_every_tree_the_parser_makes():
    # A tree is named by its alternative's alias, else by its rule; `?` rules inline single children.
    names = set()
    for rule in build_parser().rules:
        if rule.alias:
            names.add(rule.alias)
        elif not rule.origin.name.startswith("_") and not (rule.options.expand1 and len(rule.expansion) == 1):
            names.add(rule.origin.name)
    assert "relation" in names and "compare" in names
    for name in sorted(names):
        assert callable(getattr(_Builder, name, None)), f"no builder method for rule `{name}`"


@pytest.mark.parametrize("spelling", ["REALISER-S", "realiser-s", "RÉALISER-S", "réaliser-s", "Réaliser-S"])
def test_keywords_ignore_case_and_accents(spelling):
    (ins,) = parse(f"({spelling} (a SUR b))").instructions
    assert isinstance(ins, ast.RealiserS)


def test_accented_keywords_of_the_thesis():
    program = parse("(LÂCHER (r SUR r3)) (réaliser-s (r (ROT (0 0 1) 3))) (SAISIR (a sûr b) fermer)")
    assert [type(i) for i in program.instructions] == [ast.Lacher, ast.RealiserS, ast.Saisir]


def test_names_are_case_insensitive_but_keep_accents_and_spelling():
    (ins,) = parse("(REALISER-S (Arête-A1 SUR FACE-b1))").instructions
    assert ins.situation.left.text == "Arête-A1"
    assert ins.situation.left.key == ast.Name("ARÊTE-a1", span=None).key
    assert ins.situation.left.key != ast.Name("arete-a1", span=None).key


def test_keywords_are_contextual():
    # `garde`, `sur`, `axe`, `t` are keywords only where the grammar accepts them.
    program = parse("(sur = 1) (REALISER-S garde (GARDE (face SUR axe)))")
    assign, move = program.instructions
    assert assign.target.text == "sur"
    assert move.situation == ast.SituationRef(ast.Name("garde", span=None), span=None)
    assert move.garde.situation == ast.Relation(ast.Name("face", span=None), ast.Name("axe", span=None), span=None)


def test_spacing_rule_for_operators():
    program = parse("(I = 4) (J = I/2) (K = I - 1) (L = I-1) (M = -1)")
    j, k, ell, m = [i.value for i in program.instructions[1:]]
    assert isinstance(j, ast.BinOp) and j.op == "/"
    assert isinstance(k, ast.BinOp) and k.op == "-"
    assert isinstance(ell, ast.Var) and ell.name.text == "I-1"  # one name: `-` belongs to names
    assert isinstance(m, ast.Number) and m.value == -1


def test_precedence_and_associativity():
    (a,) = parse("(X = 1 - 2 - 3 * 4 / 5)").instructions
    v = a.value  # (1 - 2) - ((3 * 4) / 5)
    assert v.op == "-" and v.left.op == "-" and v.right.op == "/" and v.right.left.op == "*"


def test_numbers():
    program = parse("(A = 12) (B = -3.5) (C = 1e-3) (D = .5) (E = 2.)")
    assert [i.value.value for i in program.instructions] == [12, -3.5, 1e-3, 0.5, 2.0]


def test_comments_and_strings():
    (ins,) = parse('; a comment\n(INIT-GEO "mon \\"monde\\".lmw") ; another\n').instructions
    assert ins.path.value == 'mon "monde".lmw'


@pytest.mark.parametrize("start", sorted(EXAMPLES))
def test_every_syntax_error_snippet_fails(start):
    parser = build_parser()
    for _, snippets in EXAMPLES[start]:
        for snippet in snippets:
            with pytest.raises(UnexpectedInput):
                parser.parse(snippet, start=start)


def test_world_language_parses():
    diags = Diagnostics()
    world = parse_world(SourceFile.from_text("w.lmw", """
        (INCERTITUDE 0.5 2) (CONFIG c (0 0 0 0 0 0))
        (ROBOT (URDF "builtin:lmobj-arm6") (LIEN "tool0") (BASE (0 0 0) (1 0 0 0)) (OUTIL r (0 0 10))
               (CONFIG-INITIALE c) (AXE a (0 0 0) (0 0 1)))
        (SOLIDE s FIXE (POSE (TRSF (1 2 3) (1 0 0 0))) (MAILLAGE "s.obj")
          (BOITE b (DIMENSIONS 1 2 3) (POSE (0 0 1) (ROT (0 0 1) 90)))
          (CYLINDRE c (RAYON 1) (HAUTEUR 2))
          (POLYEDRE p (SOMMETS (0 0 0) (1 0 0) (0 1 0) (0 0 1)) (FACES (0 2 1) (0 1 3) (0 3 2) (1 2 3)))
          (FACE f (0 0 0) (0 0 1) (POLYGONE (0 0 0) (1 0 0) (0 1 0))) (ARETE e (0 0 0) (1 0 0))
          (SOMMET v (0 0 0)) (PLAN pl (0 0 0) (0 0 1)) (DROITE d (0 0 0) (1 0 0)) (POINT pt (1 1 1))
          (AXE ax (0 0 0) (0 0 1)) (REPERE r (COMPOSE (TRANSLAT (1 0 0) 5) (ROT (0 1 0) 3)))
          (VECTEUR vv (1 0 0)) (ALIAS top b.face-zp))
    """), diags)
    assert not diags.has_errors, [d.message for d in diags]
    kinds = [type(f).__name__ for f in world.forms]
    assert kinds == ["WIncertitude", "WConfig", "WRobot", "WSolid"]


# -- the parse pauses the garbage collector (parse time linear in program size) ---------------------

def test_the_parse_runs_with_the_garbage_collector_paused_and_restores_it(monkeypatch):
    # Python's collector runs ever longer passes over the ever larger AST: 33-39 % of the parse time of a
    # 30,000-instruction program, per-instruction time growing with size (docs/performance.md)
    import gc

    from lmobj.compiler import parse as P
    seen = []
    number = P._Builder._number

    def spy(self, tok):
        seen.append(gc.isenabled())
        return number(self, tok)
    monkeypatch.setattr(P._Builder, "_number", spy)
    assert gc.isenabled()
    parse("(I = 2.0)\n(J = 3.0)")
    assert seen and not any(seen)
    assert gc.isenabled()
    # also after a syntax error, and left off when the caller had turned it off
    diags = Diagnostics()
    assert parse_program(SourceFile.from_text("t.lmo", "(I = 2.0))((J"), diags) is None
    assert gc.isenabled()
    gc.disable()
    try:
        parse("(I = 2.0)")
        assert not gc.isenabled()
    finally:
        gc.enable()
