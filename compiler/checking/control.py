"""Control flow and definitions: TANTQUE (its body iterated silently to a fixpoint, then checked once),
COND (the join of its clauses, and of no clause without SINON), assignments (definite assignment, one
type per variable), VRF-SITUATION as a statement (W002), SITUATION definitions (once, before use)."""

from __future__ import annotations

from .. import ast, codes
from ..diagnostics import Label
from ..world import Kind
from .context import Context
from .expressions import expect, expr
from .state import State, Type, Use


def check_tantque(cx: Context, ins: ast.TantQue, state: State) -> State:
    # The state at the loop head: the fixpoint of running the body from it (the body may run any
    # number of times). It is computed silently, memoised, and the body is then checked once from it,
    # with reporting; loops nested in a silent run skip that last run, so nesting stays linear.
    key = (id(ins), state)
    entry = cx.loop_heads.get(key)
    if entry is None:
        entry = state
        with cx.silent():
            for _ in range(32):
                expect(cx, ins.condition, Type.BOOL, entry, "the TANTQUE condition")
                joined = entry.join(cx.block(ins.body, entry))
                if joined == entry:
                    break
                entry = joined
        cx.loop_heads[key] = entry
    if not cx.quiet:
        expect(cx, ins.condition, Type.BOOL, entry, "the TANTQUE condition")
        cx.block(ins.body, entry)
    return entry


def check_cond(cx: Context, ins: ast.Cond, state: State) -> State:
    result: State | None = None
    exhaustive = False
    for clause in ins.clauses:
        if clause.test is None or isinstance(clause.test, ast.TrueLit):
            exhaustive = True
        else:
            expect(cx, clause.test, Type.BOOL, state, "a COND test")
        out = cx.block(clause.body, state)
        result = out if result is None else result.join(out)
        if exhaustive:
            break
    if not exhaustive:
        result = state if result is None else result.join(state)
    assert result is not None  # the clause that always runs ran
    return result


def check_assign(cx: Context, ins: ast.Assign, state: State) -> State:
    t = expr(cx, ins.value, state)
    key = ins.target.key
    if t is not None:
        known = cx.var_types.get(key)
        if known is None:
            cx.var_types[key] = (t, ins.target)
        elif known[0] is not t:
            cx.diags.error(codes.VARIABLE_TYPE_CHANGED,
                           f"`{ins.target.text}` is a {known[0].value}; it cannot be assigned a "
                           f"{t.value}", ins.value.span,
                           labels=[Label(known[1].span, f"first assigned a {known[0].value} here")])
    return State(state.possibilities, state.assigned | {key})


def check_vrf_situation(cx: Context, ins: ast.VrfStatement, state: State) -> State:
    cx.diags.warning(codes.SITUATION_VALUE_UNUSED, "the value of VRF-SITUATION is not used", ins.span,
                     help="use it as a test: `(TANTQUE (NON (VRF-SITUATION …)) FAIRE …)`")
    cx.situation(ins.situation, Use("VRF-SITUATION", "verify", None))
    return state


def check_situation_def(cx: Context, ins: ast.SituationDef, state: State) -> State:
    key = ins.name.key
    first = cx.situations.get(key)
    if first is not None and first is not ins:
        cx.diags.error(codes.SITUATION_ORDER, f"situation `{ins.name.text}` is defined twice", ins.name.span,
                       labels=[Label(first.name.span, "first defined here")])
        return state
    if any(e.kind is Kind.CONFIG for e in cx.world.lookup(ins.name.parts)):
        cx.diags.error(codes.DECLARED_TWICE,
                       f"`{ins.name.text}` is already a configuration of the world", ins.name.span)
    cx.situations[key] = ins
    # Names are checked here; who moves is checked where the situation is used.
    cx.situation(ins.situation, Use("SITUATION", "define", None))
    return state
