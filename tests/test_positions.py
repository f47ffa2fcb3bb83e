"""Source positions: every node's span covers its text; line and column are 1-based characters."""

from __future__ import annotations

from lmobj.compiler import ast
from lmobj.compiler.diagnostics import Diagnostics
from lmobj.compiler.parse import parse_program
from lmobj.compiler.source import SourceFile

TEXT = """\
; positions
(INIT-GEO "w.lmw")
(RÉALISER-C (arête-A1 SUR face-B1)
  (SUIVANT (rotation :axe (make-axe :pt point-P1 :vect vecteur-V2)))
  (MAINTENIR ((point-P1 SUR face-B1))))
(TANTQUE (NON (VRF-SITUATION s)) FAIRE
   (I = (I / 2)))
"""


def program():
    diags = Diagnostics()
    p = parse_program(SourceFile.from_text("p.lmo", TEXT), diags)
    assert not diags.has_errors
    return p


def at(span):
    return span.file.line_col(span.start), span.text


def test_instruction_spans():
    init, contact, loop = program().instructions
    assert at(init.span) == ((2, 1), '(INIT-GEO "w.lmw")')
    assert at(init.path.span) == ((2, 11), '"w.lmw"')
    assert contact.span.text.startswith("(RÉALISER-C") and contact.span.text.endswith("face-B1))))")
    assert at(loop.span)[0] == (6, 1)


def test_name_spans_are_in_characters_with_accents():
    _, contact, _ = program().instructions
    assert at(contact.contact.span) == ((3, 13), "(arête-A1 SUR face-B1)")
    assert at(contact.contact.left.span) == ((3, 14), "arête-A1")
    assert at(contact.contact.right.span) == ((3, 27), "face-B1")


def test_nested_spans():
    _, contact, loop = program().instructions
    axis = contact.suivant.direction.axis
    assert at(contact.suivant.span) == ((4, 3), "(SUIVANT (rotation :axe (make-axe :pt point-P1 :vect vecteur-V2)))")
    assert at(axis.span) == ((4, 27), "(make-axe :pt point-P1 :vect vecteur-V2)")
    assert at(axis.point.span) == ((4, 41), "point-P1")
    (rel,) = contact.maintenir.situation.relations
    assert at(rel.span) == ((5, 15), "(point-P1 SUR face-B1)")
    assign = loop.body[0]
    assert at(assign.value.span) == ((7, 9), "(I / 2)")
    assert at(assign.value.left.span) == ((7, 10), "I")
    assert isinstance(loop.condition, ast.Not) and at(loop.condition.span) == ((6, 10), "(NON (VRF-SITUATION s))")


def test_line_col_of_windows_newlines_and_end_of_file():
    src = SourceFile.from_text("x", "a\r\nbc\r\n")
    assert src.text == "a\nbc\n"
    assert src.line_col(2) == (2, 1)
    assert src.line_col(len(src.text)) == (3, 1)
    assert src.line_col(10_000) == (3, 1)
