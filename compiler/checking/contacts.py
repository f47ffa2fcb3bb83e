"""Contacts (thesis §4.3.2): REALISER-C (its contact, SUIVANT, MAINTENIR, EFFORT, GARDE), SUPPRIMER-C,
CORRIGER (§2.3.4: the relations it corrects, SUIVANT and AMPLITUDE). Which relations make a contact is
``situations.relation``'s, under the roles ``contact``, ``maintain``, ``guard`` and ``correct``."""

from __future__ import annotations

from .. import ast, codes
from .context import Context
from .expressions import direction, effort_condition, expect
from .state import State, Type, Use


def contact_clauses(cx: Context, keyword: str, ins, state: State) -> None:
    """The clauses REALISER-C and SUPPRIMER-C share: the contact, SUIVANT, MAINTENIR."""
    cx.situation(ins.contact, Use(keyword, "contact", state))
    if ins.suivant is not None:
        direction(cx, ins.suivant.direction, state)
    if ins.maintenir is not None:
        cx.situation(ins.maintenir.situation, Use("MAINTENIR", "maintain", state))


def check_realiser_c(cx: Context, ins: ast.RealiserC, state: State) -> State:
    contact_clauses(cx, "REALISER-C", ins, state)
    if ins.effort is not None:
        for cond in ins.effort.conditions:
            effort_condition(cx, cond, state)
    if ins.garde is not None:
        cx.situation(ins.garde.situation, Use("GARDE", "guard", state))
    return state


def check_supprimer_c(cx: Context, ins: ast.SupprimerC, state: State) -> State:
    contact_clauses(cx, "SUPPRIMER-C", ins, state)
    return state


def check_corriger(cx: Context, ins: ast.Corriger, state: State) -> State:
    cx.situation(ins.situation, Use("CORRIGER", "correct", state))
    missing = [k for k, v in (("SUIVANT", ins.suivant), ("AMPLITUDE", ins.amplitude)) if v is None]
    if missing:
        cx.diags.error(codes.UNBOUNDED_CORRECTION, f"CORRIGER without {' and '.join(missing)}", ins.span,
                       help="write `(CORRIGER situation (SUIVANT direction) (AMPLITUDE value))`")
    if ins.suivant is not None:
        direction(cx, ins.suivant.direction, state)
    if ins.amplitude is not None:
        expect(cx, ins.amplitude.value, Type.NUMBER, state, "AMPLITUDE")
    return state
