"""Expressions and the clauses made of them: their types (number, boolean, vector), definite assignment of
variables, directions (SUIVANT), transformations (TRANSLAT, ROT, TRSF), EFFORT conditions (thesis §2.3.4).

A name that is no variable may denote an entity of the world: a vector (its direction) or a point (its
position). A VRF-SITUATION inside an expression is a situation, checked through ``Context.situation``.
"""

from __future__ import annotations

from .. import ast, codes
from ..diagnostics import Label
from ..names import did_you_mean, name_key
from ..world import LINE_LIKE, POINT_LIKE, VECTOR_LIKE
from .context import Context
from .state import State, Type, Use


def direction(cx: Context, d: ast.Direction, state: State) -> None:
    if isinstance(d, (ast.DirVector, ast.DirTranslation)):
        expect(cx, d.vector, Type.VECTOR, state, "a direction")
    elif isinstance(d, ast.DirAxis):
        point(cx, d.point, state)
        expect(cx, d.vector, Type.VECTOR, state, "a rotation axis")
    else:  # DirRotation
        if isinstance(d.axis, ast.MakeAxe):
            point(cx, d.axis.point, state)
            expect(cx, d.axis.vector, Type.VECTOR, state, "a rotation axis")
        elif isinstance(d.axis, ast.Var):
            cx.resolve(d.axis.name, LINE_LIKE, "an axis, a line or an edge")
        else:
            cx.diags.error(codes.TYPE_MISMATCH, "expected an axis: `(MAKE-AXE :PT p :VECT v)` or the name of an axis",
                           d.axis.span)


def point(cx: Context, e: ast.Expr, state: State) -> None:
    expect(cx, e, Type.VECTOR, state, "a point", names=POINT_LIKE)


def transform(cx: Context, t: ast.Transform, state: State | None) -> None:
    st = state or State(frozenset(), frozenset(cx.var_types))
    if isinstance(t, (ast.Translat, ast.Rot)):
        expect(cx, t.vector, Type.VECTOR, st, "a direction" if isinstance(t, ast.Translat) else "a rotation axis")
        expect(cx, t.distance if isinstance(t, ast.Translat) else t.angle, Type.NUMBER, st,
               "a distance" if isinstance(t, ast.Translat) else "an angle")
    elif isinstance(t, ast.Trsf):
        expect(cx, t.translation, Type.VECTOR, st, "a translation")
        for q in t.quaternion:
            expect(cx, q, Type.NUMBER, st, "a quaternion component")
    else:
        for item in t.items:
            transform(cx, item, state)


def effort_condition(cx: Context, cond: ast.Expr, state: State) -> None:
    if not isinstance(cond, ast.Compare):
        cx.diags.error(codes.MALFORMED_EFFORT, "an EFFORT condition is `(F > value)`", cond.span,
                       help="F is one of Fx Fy Fz Mx My Mz")
        return
    if not isinstance(cond.left, ast.Sensor):
        cx.diags.error(codes.MALFORMED_EFFORT, "an EFFORT condition compares a force or a moment", cond.left.span,
                       help="write `(Fz > 15)`: the left side is one of Fx Fy Fz Mx My Mz")
    elif cond.op != ">":
        cx.diags.error(codes.MALFORMED_EFFORT, f"EFFORT conditions use `>`, not `{cond.op}`", cond.span,
                       help="the robot pushes until the force exceeds the value (thesis §2.3.4)")
    expect(cx, cond.right, Type.NUMBER, state, "a force threshold")


def expect(cx: Context, e: ast.Expr, want: Type, state: State, where: str, names=VECTOR_LIKE) -> None:
    t = expr(cx, e, state, names)
    if t is not None and t is not want:
        cx.diags.error(codes.TYPE_MISMATCH, f"{where} must be a {want.value}, found a {t.value}", e.span)


def expr(cx: Context, e: ast.Expr, state: State, names: frozenset = VECTOR_LIKE) -> Type | None:
    """The type of ``e``; a name that is no variable may denote an entity of kind ``names`` (a vector:
    its direction, or a point: its position)."""
    if isinstance(e, ast.Number) or isinstance(e, ast.Sensor):
        return Type.NUMBER
    if isinstance(e, (ast.TrueLit, ast.GuardActive)):
        return Type.BOOL
    if isinstance(e, ast.Var):
        return var(cx, e, state, names)
    if isinstance(e, ast.VectorLit):
        ok = True
        for c in e.items:
            t = expr(cx, c, state)
            if t is not None and t is not Type.NUMBER:
                cx.diags.error(codes.TYPE_MISMATCH, f"a vector component must be a number, found a {t.value}", c.span)
                ok = False
        return Type.VECTOR if ok else None
    if isinstance(e, ast.BinOp):
        a, b = expr(cx, e.left, state), expr(cx, e.right, state)
        if a is None or b is None:
            return None
        if Type.BOOL in (a, b):
            bad = e.left if a is Type.BOOL else e.right
            cx.diags.error(codes.TYPE_MISMATCH, f"`{e.op}` needs numbers or vectors, found a boolean", bad.span)
            return None
        if e.op in "+-":
            if a is not b:
                cx.diags.error(codes.TYPE_MISMATCH, f"`{e.op}` between a {a.value} and a {b.value}", e.span)
                return None
            return a
        if e.op == "*":
            if a is Type.VECTOR and b is Type.VECTOR:
                cx.diags.error(codes.TYPE_MISMATCH, "`*` between two vectors", e.span)
                return None
            return Type.VECTOR if Type.VECTOR in (a, b) else Type.NUMBER
        if b is Type.VECTOR:
            cx.diags.error(codes.TYPE_MISMATCH, "division by a vector", e.right.span)
            return None
        return a
    if isinstance(e, ast.Compare):
        a, b = expr(cx, e.left, state), expr(cx, e.right, state)
        for t, side in ((a, e.left), (b, e.right)):
            if t is not None and t is not Type.NUMBER:
                cx.diags.error(codes.TYPE_MISMATCH, f"`{e.op}` compares numbers, found a {t.value}", side.span)
                return Type.BOOL
        return Type.BOOL
    if isinstance(e, (ast.Not, ast.And, ast.Or)):
        operands = (e.operand,) if isinstance(e, ast.Not) else e.operands
        keyword = {ast.Not: "NON", ast.And: "ET", ast.Or: "OU"}[type(e)]
        for o in operands:
            t = expr(cx, o, state)
            if t is not None and t is not Type.BOOL:
                cx.diags.error(codes.TYPE_MISMATCH, f"{keyword} needs booleans, found a {t.value}", o.span)
        return Type.BOOL
    if isinstance(e, ast.Vrf):
        cx.situation(e.situation, Use("VRF-SITUATION", "verify", None))
        return Type.BOOL
    raise AssertionError(e)  # pragma: no cover


def var(cx: Context, e: ast.Var, state: State, names: frozenset) -> Type | None:
    key = e.name.key
    if key in cx.var_types:
        if key not in state.assigned:
            cx.diags.error(codes.UNASSIGNED_VARIABLE, f"`{e.name.text}` may be used before it is assigned", e.span,
                           labels=[Label(cx.var_types[key][1].span, "assigned here")],
                           help="assign it on every path before this point (a TANTQUE body may run zero "
                                "times; a COND without SINON may run no clause)")
        return cx.var_types[key][0]
    if key in cx.assigned_anywhere:
        cx.diags.error(codes.UNASSIGNED_VARIABLE, f"`{e.name.text}` is used before it is assigned", e.span,
                       labels=[Label(cx.assigned_anywhere[key].span, "assigned here")])
        return None
    what = "a point or a vertex" if names == POINT_LIKE else "a vector, an edge, a line or an axis"
    if cx.world.lookup(e.name.parts):
        return Type.VECTOR if cx.resolve(e.name, names, what) is not None else None
    candidates = [n.text for _, n in cx.var_types.values()] + cx.world.names_of(names)
    hint = did_you_mean(e.name.text, candidates)
    if hint is None and "-" in e.name.text:
        left, _, right = e.name.text.partition("-")
        if left and (name_key(left) in cx.var_types or right[:1].isdigit()):
            hint = f"binary minus needs spaces: `{left} - {right}`"
    cx.diags.error(codes.UNKNOWN_NAME, f"unknown name `{e.name.text}`", e.span, help=hint)
    return None
