"""``--target ir``: the IR as JSON, format ``lmobj-ir/1`` (SPEC §6.2, docs/ir.md).

Every instruction's nodes carry ``instr`` and ``line``; every motion carries ``mover``,
``transform_world`` (4×4, mm; null when known only at run time), ``method``, ``residuals``, ``dof_left``
and ``model_after``; the top level has ``final_model``. Poses are ``{"position": [x, y, z] (mm),
"quaternion": [w, x, y, z]}``. Floats are rounded to ``DECIMALS`` places (1e-10 mm, 1e-10 rad: far
below any tolerance, and it turns rounding noise such as 8e-17 into 0) and written by ``repr``, so two
runs give the same bytes.
"""

from __future__ import annotations

import json

import numpy as np

from lmobj.compiler import ir
from lmobj.compiler.geometry import Pose

FORMAT = "lmobj-ir/1"
DECIMALS = 10


def _rounded(x):
    """``x`` with every float rounded to ``DECIMALS`` places (and no ``-0.0``)."""
    if isinstance(x, float):
        return round(x, DECIMALS) + 0.0
    if isinstance(x, dict):
        return {k: _rounded(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_rounded(v) for v in x]
    return x


def _v(a) -> list:
    return [float(x) for x in np.asarray(a).ravel()]


def pose(p: Pose | None):
    if p is None:
        return None
    return {"position": _v(p.t), "quaternion": _v(p.quaternion())}


def expr(e) -> dict:
    if isinstance(e, ir.ENum):
        return {"num": e.value}
    if isinstance(e, ir.EVar):
        return {"var": e.name}
    if isinstance(e, ir.ESensor):
        return {"sensor": ir.SENSORS[e.index]}
    if isinstance(e, ir.ETrue):
        return {"true": True}
    if isinstance(e, (ir.EBin, ir.ECmp)):
        return {"op": e.op, "left": expr(e.left), "right": expr(e.right)}
    if isinstance(e, ir.ENot):
        return {"not": expr(e.operand)}
    if isinstance(e, (ir.EAnd, ir.EOr)):
        return {"and" if isinstance(e, ir.EAnd) else "or": [expr(o) for o in e.operands]}
    if isinstance(e, ir.EVec):
        return {"vector": [expr(e.x), expr(e.y), expr(e.z)]}
    if isinstance(e, ir.EVerify):
        return {"verify": [relation(r) for r in e.relations], "tol_mm": e.tol_mm, "tol_rad": e.tol_rad}
    if isinstance(e, ir.EEntityVector):
        return {"direction_of": entity(e.entity)}
    raise TypeError(e)  # pragma: no cover


def entity(e: ir.EntityRef) -> dict:
    out = {"name": e.name, "solid": e.solid, "kind": e.kind, "real": e.real, "point": _v(e.point)}
    if e.direction is not None:
        out["direction"] = _v(e.direction)
    if e.quaternion is not None:
        out["quaternion"] = _v(e.quaternion)
    return out


def relation(r: ir.RelRef) -> dict:
    return {"relation": r.text, "mover": entity(r.a), "fixed": entity(r.b)}


def node(n: ir.Node) -> dict:
    out = {"node": type(n).__name__, "instr": n.instr, "line": n.line}
    if isinstance(n, ir.Motion):
        s = n.solved
        out.update({
            "mover": list(n.mover),
            "transform_world": None if s is None or s.transform_world is None
            else [_v(row) for row in s.transform_world.matrix()],
            "method": s.method if s else None,
            "residuals": [{"relation": r, "distance_mm": d, "angle_rad": a} for r, d, a in (s.residuals if s else ())],
            "dof_left": s.dof_left if s else None,
            "warnings": list(s.warnings) if s else [],
            "model_after": None if n.model_after is None or any(p is None for _, p in n.model_after)
            else {name: pose(p) for name, p in n.model_after},
        })
    if isinstance(n, ir.MoveFrame):
        out.update({"frame": n.frame, "frame_in_tool": pose(n.frame_in_tool), "relative": pose(n.relative),
                    "target": pose(n.target), "mode": n.mode, "speed": n.speed, "via": [pose(p) for p in n.via],
                    "guards": [{"relation": g.text, "sensor": ir.SENSORS[g.sensor], "threshold": g.threshold}
                               for g in n.guards],
                    "relations": [relation(r) for r in n.relations]})
    elif isinstance(n, ir.MoveJoints):
        out.update({"joints_deg": list(n.values), "speed": n.speed})
    elif isinstance(n, ir.Gripper):
        out["action"] = n.action
    elif isinstance(n, ir.Bind):
        out.update({"object": n.obj, "to": n.to})
    elif isinstance(n, ir.Unbind):
        out.update({"object": n.obj, "from": n.from_})
    elif isinstance(n, ir.Contact):
        out.update({
            "kind": n.kind, "direction": _v(n.direction), "axis": "xyz"[n.axis] if n.axis is not None else None,
            "sensor": ir.SENSORS[n.sensor], "threshold": n.threshold, "dis_max": n.dis_max, "eps": n.eps,
            "irot": n.irot, "rotation_frame": _v(n.rotation_frame), "moment_limit": n.moment_limit,
            "rotation": None if n.rotation is None else {"axis": _v(n.rotation), "point": _v(n.rotation_point)},
            "maintained": [maintained(m) for m in n.maintained], "suivant": n.suivant})
    elif isinstance(n, ir.Effort):
        out.update({"direction": _v(n.direction), "dis_max": n.dis_max,
                    "conditions": [{"sensor": ir.SENSORS[s], "above": expr(v)} for s, v in n.conditions]})
    elif isinstance(n, ir.BreakContact):
        out.update({"direction": _v(n.direction), "distance": n.distance,
                    "maintained": [maintained(m) for m in n.maintained]})
    elif isinstance(n, ir.Correct):
        out.update({"kind": "rotation" if n.rotation else "translation", "direction": expr(n.direction),
                    "amplitude": expr(n.amplitude), "point": expr(n.point) if n.point is not None else None,
                    "relations": [relation(r) for r in n.relations]})
    elif isinstance(n, ir.RuntimeSolve):
        out.update({"relations": [relation(r) for r in n.relations], "mode": n.mode, "speed": n.speed})
    elif isinstance(n, (ir.Save, ir.Restore)):
        out["path"] = n.path
    elif isinstance(n, ir.WriteHistory):
        out["entries"] = list(n.entries)
    elif isinstance(n, ir.Assign):
        out.update({"var": n.var, "value": expr(n.value)})
    elif isinstance(n, ir.Verify):
        out["test"] = expr(n.test)
    elif isinstance(n, ir.While):
        out.update({"condition": expr(n.condition), "max_iterations": n.max_iterations,
                    "body": [node(b) for b in n.body]})
    elif isinstance(n, ir.Cond):
        out["clauses"] = [{"test": None if t is None else expr(t), "body": [node(b) for b in body]}
                          for t, body in n.clauses]
    return out


def maintained(m: ir.Maintained) -> dict:
    return {"relation": m.text, "sensor": ir.SENSORS[m.sensor], "threshold": m.threshold,
            "direction": _v(m.direction)}


def to_json(program: ir.Program) -> dict:
    return {
        "format": FORMAT,
        "program": program.name,
        "world": program.world,
        "tool": program.tool,
        "tool_frame": program.tool_frame,
        "uncertainty": {"position_mm": program.uncertainty[0], "angle_deg": program.uncertainty[1]},
        "solids": {name: dict(pose(p) or {}, fixed=fixed) for name, p, fixed in program.solids},
        "instructions": [node(n) for n in program.body],
        "final_model": None if program.final_model is None else {name: pose(p) for name, p in program.final_model},
        "history": list(program.history),
    }


def emit(program: ir.Program, out, *, emit_src: bool = False) -> list:
    out.write(json.dumps(_rounded(to_json(program)), indent=1, ensure_ascii=False) + "\n")
    return []
