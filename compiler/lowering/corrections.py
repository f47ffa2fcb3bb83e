"""CORRIGER (thesis §2.3.4, Annexe B): a small move of the mover in the tool frame, and the correction of
the model: the fixed side of its situation was found where the mover's motion says (§2.1)."""

from __future__ import annotations

import numpy as np

from .. import ast, ir
from ..geometry import Pose, axis_angle_to_matrix, concat, normalize
from ..tolerances import ZERO
from .context import BACK_OFF_ABOVE, BACK_OFF_MM, Lowering
from .values import axis_parts, check_constant, runtime_or_tool


def lower_corriger(cx: Lowering, ins: ast.Corriger) -> list:
    """A small move along a direction by an amplitude (mm), or about an axis by an amplitude (degrees),
    in the tool frame. Named entities become tool-frame constants when the pose is known; sensor
    readings and variables stay run-time expressions, and the model then forgets the mover's pose."""
    kw = cx.kw(ins)
    assert ins.suivant is not None and ins.amplitude is not None  # the checker: E504 without them
    d = ins.suivant.direction
    rotation = ast.is_rotation(d)
    point, vector = axis_parts(d) if ast.is_rotation(d) else (None, d.vector)
    check_constant(cx, vector, "the rotation axis" if rotation else "the direction")
    check_constant(cx, point)
    check_constant(cx, ins.amplitude.value)
    tool = cx.model.tool
    direction = runtime_or_tool(cx, vector, tool)
    where = runtime_or_tool(cx, point, tool, point=True) if point is not None else None
    amplitude = cx.expr(ins.amplitude.value)
    motion = _motion(tool, direction, amplitude, where, rotation)
    sit = cx.situation(ins.situation)
    fixed = sorted(cx.fixed_keys(sit))
    if motion is None:
        nominal = _motion(cx.hint, direction, amplitude, where, rotation) if tool is None else None
        if nominal is not None:  # a constant move from a pose known only at run time: its nominal outcome
            cx.shift_hint(nominal)
        cx.model.forget_mover()
    else:
        cx.model.move(motion)
        for k in fixed:  # the fixed side was found where the mover's motion says (§2.1)
            if cx.model.poses.get(k) is not None:
                cx.model.poses[k] = concat(cx.model.poses[k], motion)
    cx.model.floating = cx.model.floating | frozenset(fixed)
    return [ir.Correct(direction=direction, amplitude=amplitude, rotation=rotation, point=where,
                       relations=cx.relrefs(sit), corrects=tuple(cx.model.names[k] for k in fixed),
                       back_off_above=BACK_OFF_ABOVE, back_off_mm=BACK_OFF_MM, mover=cx.mover_names(),
                       solved=ir.Solved(motion, "correction"),
                       model_after=cx.model_after() if motion is not None else None, **kw)]


def _motion(tool: Pose | None, direction: ir.Expr, amplitude: ir.Expr, where: ir.Expr | None,
            rotation: bool) -> Pose | None:
    """The world motion of the correction when everything it depends on is known now, else None."""
    v, a = ir.constant(direction), ir.constant(amplitude)
    c = ir.constant(where) if where is not None else np.zeros(3)
    known = (tool is not None and isinstance(v, np.ndarray) and a is not None and not isinstance(a, np.ndarray)
             and isinstance(c, np.ndarray) and float(np.linalg.norm(v)) > ZERO)
    if not known:
        return None
    assert tool is not None  # known
    if not rotation:
        return Pose.from_translation(tool.R @ normalize(v) * float(a))
    # AMPLITUDE of a rotation is in radians (thesis §2.3.4, Annexe B)
    R = axis_angle_to_matrix(tool.R @ normalize(v), float(a))
    centre = tool.apply(c)
    return Pose(R, centre - R @ centre)
