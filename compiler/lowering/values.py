"""Values the lowering needs before the program runs: constants (E904 when they are not, E508 out of
range, E507 for a zero direction), the transformations of §3.2 (TRANSLAT, ROT, TRSF and their
composition), vectors and points in the tool frame (SUIVANT's and CORRIGER's directions and axes)."""

from __future__ import annotations

import math

import numpy as np

from .. import ast, codes, ir
from ..geometry import Pose, axis_angle_to_matrix, concat
from ..limits import MAX_MAGNITUDE, MIN_DIRECTION, in_range, range_message
from ..world import Feature
from .context import Lowering, NotConstant, Unknown, error


def within_range(v, e: ast.Expr):
    """``v``, the value of ``e``, when finite and at most MAX_MAGNITUDE (else E508 at ``e``)."""
    if not in_range(v):
        raise error(codes.CONSTANT_OUT_OF_RANGE, range_message(v), e.span,
                    help=f"numbers are finite and at most {MAX_MAGNITUDE:g} in magnitude, computed ones too")
    return v


def const(cx: Lowering, e: ast.Expr) -> float:
    """A number known before the program runs."""
    v = ir.constant(cx.expr(e))
    if v is None or isinstance(v, np.ndarray):
        raise NotConstant(e)
    return within_range(float(v), e)


def const_vector(cx: Lowering, e: ast.Expr) -> np.ndarray:
    """A vector known before the program runs (a named vector: its world direction)."""
    x = cx.expr(e)
    v = ir.constant(x)
    if isinstance(x, ir.EEntityVector):
        return np.asarray(x.entity.direction, float)
    if v is None or not isinstance(v, np.ndarray):
        raise NotConstant(e)
    return within_range(v, e)


def direction(cx: Lowering, e: ast.Expr, what: str) -> np.ndarray:
    """A constant direction, as a unit vector (E507 for the zero vector)."""
    v = const_vector(cx, e)
    n = float(np.linalg.norm(v))
    if n <= MIN_DIRECTION:
        raise error(codes.ZERO_DIRECTION, f"{what} is the zero vector", e.span, help="give a direction, e.g. (0 0 1)")
    return v / n


def check_constant(cx: Lowering, e: ast.Expr | None, what: str | None = None) -> None:
    """When ``e`` is known before the program runs: E508 if it is out of range and, for a direction
    (``what``), E507 if it is the zero vector. Run-time expressions are the run's to check."""
    if e is None:
        return
    v = ir.constant(cx.expr(e))
    if v is None:
        return
    within_range(v, e)
    if what is not None and isinstance(v, np.ndarray) and float(np.linalg.norm(v)) <= MIN_DIRECTION:
        raise error(codes.ZERO_DIRECTION, f"{what} is the zero vector", e.span, help="give a direction, e.g. (0 0 1)")


def transform(cx: Lowering, t: ast.Transform) -> Pose:
    """A constant transformation (the checker typed it; world vectors are in the world frame)."""
    if isinstance(t, ast.Translat):
        return Pose.from_translation(direction(cx, t.vector, "the direction") * const(cx, t.distance))
    if isinstance(t, ast.Rot):
        return Pose(axis_angle_to_matrix(direction(cx, t.vector, "the rotation axis"),
                                         math.radians(const(cx, t.angle))), np.zeros(3))
    if isinstance(t, ast.Trsf):
        q = np.array([const(cx, c) for c in t.quaternion])
        if float(np.linalg.norm(q)) <= MIN_DIRECTION:
            raise error(codes.ZERO_DIRECTION, "the quaternion is zero", t.quaternion[0].span.to(t.quaternion[-1].span),
                        help="a rotation quaternion is (w x y z) with w² + x² + y² + z² = 1, e.g. (1 0 0 0)")
        return Pose.from_quaternion(q, const_vector(cx, t.translation))
    out = Pose.identity()
    for item in t.items:
        out = concat(transform(cx, item), out)
    return out


def axis_parts(d) -> tuple[ast.Expr, ast.Expr]:
    """(point, direction) of a rotation's axis: ``((P) (V))``, ``(MAKE-AXE :PT p :VECT v)``, or a named
    axis, edge or line, which is both (:func:`in_tool` takes its point or its direction)."""
    if isinstance(d, ast.DirAxis):
        return d.point, d.vector
    if isinstance(d.axis, ast.MakeAxe):
        return d.axis.point, d.axis.vector
    return d.axis, d.axis


def in_tool(cx: Lowering, e: ast.Expr, tool_fixed: Pose, *, point: bool = False) -> np.ndarray:
    """A vector (or a point) in the tool frame. Literal vectors are in the tool frame already, like the
    sensor's readings; an entity of the mover moves with the tool, so its tool coordinates are the
    current ones; any other entity is seen from the tool pose ``tool_fixed``."""
    if isinstance(e, ast.Var) and e.name.key not in cx.typed.variables:
        ent = cx.typed.entities[e.name.span]
        owner = cx.owner(ent)
        moving = owner in cx.model.mover_keys()
        pose = cx.pose_of(owner, moving, hint=True)  # a mover's entity: the same in any tool pose
        ref = (cx.model.tool or cx.hint) if moving else tool_fixed
        if point:
            return ref.inverse().apply(pose.apply(ent.point))
        return ref.R.T @ (pose.R @ (ent.vector if isinstance(ent, Feature) else ent.value))
    v = ir.constant(cx.expr(e))
    if not isinstance(v, np.ndarray):
        raise NotConstant(e)
    return np.asarray(v, float)


def vec(v) -> ir.EVec:
    """A constant vector as an IR expression."""
    return ir.EVec(*(ir.ENum(float(c)) for c in np.asarray(v, float)))


def runtime_or_tool(cx: Lowering, e: ast.Expr, tool: Pose | None, *, point: bool = False) -> ir.Expr:
    """``e`` as a tool-frame constant when it can be computed now, else as a run-time expression (a
    named entity's point is always a constant: from the last known pose if need be)."""
    if point and isinstance(e, ast.Var) and e.name.key not in cx.typed.variables:
        try:
            return vec(in_tool(cx, e, tool or cx.hint, point=True))
        except Unknown:
            raise error(codes.CONTACT_POSE_NOT_STATIC,
                        f"the point of `{e.name.text}` is needed before the program runs; its "
                        "pose is known only at run time here", e.span) from None
    if tool is not None:
        try:
            return vec(in_tool(cx, e, tool, point=point))
        except (NotConstant, Unknown):
            pass
    return cx.expr(e)
