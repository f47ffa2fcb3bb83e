"""Typical malformed snippets and the specific message each deserves.

Used with Lark's ``match_examples``: when a syntax error happens in the same parser state as one of
these snippets, the diagnostic gets that snippet's code, message and help. The snippets are parsed with
the start symbol they are listed under (``instruction`` for programs, ``world_form`` for worlds); each
must fail (a test checks it). Messages may use ``{found}`` for the unexpected token.
"""

from __future__ import annotations

from typing import NamedTuple

from lmobj.compiler import codes


class Explanation(NamedTuple):
    code: str
    message: str
    help: str | None


#: start symbol -> [(explanation, snippets)]
EXAMPLES: dict[str, list[tuple[Explanation, list[str]]]] = {
    "instruction": [
        (Explanation(codes.UNEXPECTED_TOKEN, "EFFORT takes a list of conditions",
                     "write `(EFFORT ((Fz > 15)))`, one `(F > value)` per condition"),
         ["(realiser-c (a sur b) (effort (fz > 1)))", "(realiser-c (a sur b) (effort fz))",
          "(realiser-c (a sur b) (effort ()))"]),
        (Explanation(codes.UNEXPECTED_TOKEN, "a situation is missing here",
                     "write a relation `(a SUR b)`, a list of relations, joint coordinates `(θ1 … θn)`, "
                     "a frame and a transformation, or the name of a SITUATION"),
         ["(realiser-s)", "(saisir)", "(lacher)", "(realiser-c)", "(supprimer-c)", "(corriger)",
          "(vrf-situation)", "(situation s)", "(realiser-s (garde (a sur b)))"]),
        (Explanation(codes.UNEXPECTED_TOKEN, "TANTQUE needs `FAIRE` after its condition",
                     "write `(TANTQUE condition FAIRE instruction …)`"),
         ["(tantque x (y = 1))", "(tantque (non x) (y = 1))", "(tantque x)"]),
        (Explanation(codes.UNEXPECTED_TOKEN, "COND needs at least one clause `(test instruction …)`",
                     "write `(COND ((VRF-SITUATION s) …) (SINON …))`"),
         ["(cond)"]),
        (Explanation(codes.UNEXPECTED_TOKEN, "an assignment needs a value", "write `(name = expression)`"),
         ["(x =)", "(x = )"]),
        (Explanation(codes.WRONG_COMPONENT_COUNT,
                     "a rotation axis is written `((Px Py Pz) (Vx Vy Vz))` and a direction `(Vx Vy Vz)`",
                     None),
         ["(corriger s (suivant (1 2 3 4)))", "(corriger s (suivant (1 2 3) (4 5 6)))"]),
        (Explanation(codes.WRONG_COMPONENT_COUNT, "a quaternion has four components `(qw qx qy qz)`", None),
         ["(realiser-s (r (trsf (0 0 0) (1 0 0))))", "(realiser-s (r (trsf (0 0 0) (1 0 0 0 0))))",
          "(realiser-s (r (trsf (0 0 0) (1))))"]),
        (Explanation(codes.UNEXPECTED_TOKEN, "a relation is `(entity SUR entity)`", None),
         ["(realiser-s (a sur))", "(realiser-s (a sur b c))", "(realiser-s ((a sur b) c))"]),
        (Explanation(codes.UNEXPECTED_TOKEN,
                     "ASSEMBLER needs the names of the objects to bind", "write `(ASSEMBLER (a b))`"),
         ["(assembler)", "(assembler ())"]),
    ],
    "world_form": [
        (Explanation(codes.UNEXPECTED_TOKEN, "a SOLIDE needs a name", "write `(SOLIDE name (POSE …) …)`"),
         ["(solide)", "(solide (pose (0 0 0)))"]),
        (Explanation(codes.UNEXPECTED_TOKEN,
                     "a pose is `(x y z)`, optionally followed by `(qw qx qy qz)` or `(ROT (x y z) deg)`",
                     None),
         ["(solide s (pose))", "(repere r)", "(solide s (pose (0 0 0) (1 0 0)))"]),
        (Explanation(codes.WRONG_COMPONENT_COUNT, "a quaternion has four components `(qw qx qy qz)`", None),
         ["(solide s (pose (0 0 0) (1 0 0 0 0)))"]),
        (Explanation(codes.UNEXPECTED_TOKEN,
                     "a FACE is `(FACE name (x y z) (nx ny nz) [(POLYGONE …)] [(ARETES …)])`", None),
         ["(face f)", "(face f (0 0 0))", "(solide s (face f (0 0 0)))"]),
    ],
}
