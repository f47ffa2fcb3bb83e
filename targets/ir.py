"""``--target ir``: the IR as JSON, format ``lmobj-ir/1`` (docs/ir.md), and back: ``lmobj run prog.json``
runs the IR a compiler wrote (:func:`load`).

Every instruction's nodes carry ``instr``, ``line``, ``column`` and ``span`` (character offsets into the
program text, which the document carries as ``source``, so that a run names the source line of what
failed); every motion carries ``mover``, ``transform_world`` (4×4, mm; null when known only at run
time), ``method``, ``residuals``, ``dof_left`` and ``model_after``; the top level has ``final_model``.
Poses are ``{"position": [x, y, z] (mm), "quaternion": [w, x, y, z]}``. Floats are rounded to
``DECIMALS`` places (1e-10 mm, 1e-10 rad: far below any tolerance, and it turns rounding noise such as
8e-17 into 0) and written by ``repr``, so two runs give the same bytes. The document holds everything a
run needs except the world, which ``world`` names relative to the document.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

from lmobj.compiler import ir
from lmobj.compiler.geometry import Pose, pose_from_json, pose_to_json
from lmobj.compiler.limits import MIN_DIRECTION
from lmobj.compiler.source import SourceFile, Span

FORMAT = "lmobj-ir/1"
DECIMALS = 10

#: a JSON object as :mod:`json` reads and writes it
JSON = dict[str, Any]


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
    return pose_to_json(p)  # rounded with the document (_rounded)


def expr(e) -> dict:
    if isinstance(e, ir.ENum):
        return {"num": e.value}
    if isinstance(e, ir.EVar):
        return {"var": e.name}
    if isinstance(e, ir.ESensor):
        return {"sensor": ir.SENSORS[e.index]}
    if isinstance(e, ir.ETrue):
        return {"true": True}
    if isinstance(e, ir.EGuard):
        return {"guard_active": True}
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


def entity(e: ir.EntityRef) -> JSON:
    out: JSON = {"name": e.name, "solid": e.solid, "kind": e.kind, "real": e.real, "point": _v(e.point)}
    if e.direction is not None:
        out["direction"] = _v(e.direction)
    if e.quaternion is not None:
        out["quaternion"] = _v(e.quaternion)
    if e.segment is not None:
        out["segment"] = [_v(p) for p in e.segment]
    if e.polygon is not None:
        out["polygon"] = [_v(p) for p in e.polygon]
    if e.disk_radius is not None:
        out["disk_radius"] = float(e.disk_radius)
    return out


def relation(r: ir.RelRef) -> dict:
    return {"relation": r.text, "mover": entity(r.a), "fixed": entity(r.b)}


def guard(g: ir.Guard) -> dict:
    return {"relation": g.text, "sensor": ir.SENSORS[g.sensor], "threshold": g.threshold, "garde": g.garde}


def node(n: ir.Node) -> JSON:
    out: JSON = {"node": type(n).__name__, "instr": n.instr, "line": n.line, "column": n.column,
                 "span": None if n.span is None else [n.span.start, n.span.end]}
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
                    "guards": [guard(g) for g in n.guards], "target_frame": n.target_frame,
                    "target_frame_pose": pose(n.target_frame_pose),
                    "relations": [relation(r) for r in n.relations],
                    "anchor": n.anchor, "anchor_pose": pose(n.anchor_pose)})
        if n.contact_start:
            out["contact_start"] = True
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
            "maintained": [maintained(m) for m in n.maintained], "suivant": n.suivant,
            "guards": [guard(g) for g in n.guards], "sought": n.sought})
        if n.normal is not None:
            out["normal"] = _v(n.normal)
        if n.places:
            out.update({"places": list(n.places), "nominal": pose(n.nominal), "approach": n.approach})
    elif isinstance(n, ir.Effort):
        out.update({"direction": _v(n.direction), "dis_max": n.dis_max,
                    "conditions": [{"sensor": ir.SENSORS[s], "above": expr(v)} for s, v in n.conditions]})
    elif isinstance(n, ir.BreakContact):
        out.update({"direction": _v(n.direction), "distance": n.distance, "eps": n.eps,
                    "maintained": [maintained(m) for m in n.maintained]})
    elif isinstance(n, ir.Correct):
        out.update({"kind": "rotation" if n.rotation else "translation", "direction": expr(n.direction),
                    "amplitude": expr(n.amplitude), "point": expr(n.point) if n.point is not None else None,
                    "relations": [relation(r) for r in n.relations], "corrects": list(n.corrects),
                    "back_off_above": n.back_off_above, "back_off_mm": n.back_off_mm})
    elif isinstance(n, ir.RuntimeSolve):
        out.update({"relations": [relation(r) for r in n.relations], "mode": n.mode, "speed": n.speed,
                    "guards": [guard(g) for g in n.guards]})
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
    out = {"relation": m.text, "sensor": ir.SENSORS[m.sensor], "threshold": m.threshold,
           "direction": _v(m.direction)}
    if m.normal is not None:
        out.update({"normal": _v(m.normal), "locked": [_v(v) for v in m.locked]})
    return out


def to_json(program: ir.Program, *, out_dir=None) -> dict:
    source = program.source
    return {
        "format": FORMAT,
        "program": program.name,
        "world": ir.world_reference(program, out_dir),
        "tool": program.tool,
        "tool_frame": program.tool_frame,
        "uncertainty": {"position_mm": program.uncertainty[0], "angle_deg": program.uncertainty[1]},
        "solids": {name: dict(pose(p) or {}, fixed=fixed) for name, p, fixed in program.solids},
        "variables": [[k, t] for k, t in program.variables],
        "instructions": [node(n) for n in program.body],
        "final_model": None if program.final_model is None else {name: pose(p) for name, p in program.final_model},
        "history": list(program.history),
        "source": None if source is None else {"name": ir.source_reference(program, out_dir), "text": source.text},
    }


def emit(program: ir.Program, out, *, emit_src: bool = False, out_dir=None) -> list:
    out.write(json.dumps(_rounded(to_json(program, out_dir=out_dir)), indent=1, ensure_ascii=False) + "\n")
    return []


# == reading it back ==================================================================================

class FormatError(ValueError):
    """The document is not an ``lmobj-ir/1`` IR that this version can run; the message says where."""


def load(text: str, name: str = "program.json") -> ir.Program:
    """The IR of a ``--target ir`` document; :class:`FormatError` for anything else. The program's
    spans point into the source text the document carries (named ``name``'s folder + its name)."""
    def no_constant(c):
        raise FormatError(f"{c} is not a number a program can hold")

    try:
        data = json.loads(text, parse_constant=no_constant)
    except json.JSONDecodeError as e:
        raise FormatError(f"not JSON: {e.msg} at line {e.lineno}, column {e.colno}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise FormatError(f"not an {FORMAT} document (its \"format\" is {data.get('format')!r})"
                          if isinstance(data, dict) else f"not an {FORMAT} document")
    reader = _Reader(data, name)
    try:
        program = reader.program()
        ir.verify(program)
    except FormatError:
        raise
    except ir.IRError as e:
        raise FormatError(f"the IR breaks an invariant: {e}") from None
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as e:
        raise FormatError(f"malformed {reader.where}: {type(e).__name__}: {e}") from None
    return program


class _Reader:
    def __init__(self, data: dict, name: str):
        self.data = data
        self.where = "document"
        src = data.get("source")
        self.source = None
        if isinstance(src, dict) and isinstance(src.get("text"), str):
            folder = os.path.dirname(name)
            path = os.path.normpath(os.path.join(folder, str(src.get("name") or "program.lmo")))
            self.source = SourceFile.from_text(path, src["text"])

    def program(self) -> ir.Program:
        d = self.data
        solids = tuple((str(n), self.pose(p), bool(p["fixed"])) for n, p in d["solids"].items())
        body = tuple(self.node(n) for n in d["instructions"])
        final = None if d.get("final_model") is None else tuple(
            (str(n), self.pose(p)) for n, p in d["final_model"].items())
        u = d["uncertainty"]
        return ir.Program(str(d["program"]), d.get("world"), body, solids, (), final,
                          tuple(str(e) for e in d.get("history", [])), str(d["tool"]), str(d["tool_frame"]),
                          (self.num(u["position_mm"]), self.num(u["angle_deg"])),
                          tuple((str(k), str(t)) for k, t in d.get("variables", [])), None, self.source)

    # -- values ---------------------------------------------------------------------------------------
    @staticmethod
    def num(x) -> float:
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise FormatError(f"{x!r} is not a finite number")
        return float(x)

    def vec(self, v, n: int = 3) -> np.ndarray:
        if not isinstance(v, list) or len(v) != n:
            raise FormatError(f"{v!r} is not a list of {n} numbers")
        return np.array([self.num(x) for x in v])

    def unit(self, v) -> np.ndarray:
        """A unit vector (a plane's normal, a locked rotation): normalised; a zero one is an error."""
        a = self.vec(v)
        norm = float(np.linalg.norm(a))
        if norm <= MIN_DIRECTION:
            raise FormatError(f"{v!r} is not a direction (zero)")
        return a / norm

    def pose(self, p) -> Pose | None:
        try:
            return pose_from_json(p)
        except ValueError as e:
            raise FormatError(str(e)) from None

    def given_pose(self, p, what: str) -> Pose:
        """A pose that may not be null (``what`` it is, for the message)."""
        pose = self.pose(p)
        if pose is None:
            raise FormatError(f"{self.where}: {what} is null")
        return pose

    def sensor(self, s) -> int:
        if s not in ir.SENSORS:
            raise FormatError(f"{s!r} is not a sensor ({', '.join(ir.SENSORS)})")
        return ir.SENSORS.index(s)

    def span(self, d: dict) -> Span | None:
        sp = d.get("span")
        if sp is None or self.source is None:
            return None
        start, end = int(sp[0]), int(sp[1])
        if not 0 <= start <= end <= len(self.source.text):
            raise FormatError(f"span {sp} is outside the source text")
        return Span(self.source, start, end)

    def expr(self, e) -> ir.Expr:
        if "num" in e:
            return ir.ENum(self.num(e["num"]))
        if "var" in e:
            return ir.EVar(str(e["var"]))
        if "sensor" in e:
            return ir.ESensor(self.sensor(e["sensor"]))
        if "true" in e:
            return ir.ETrue()
        if "guard_active" in e:
            return ir.EGuard()
        if "op" in e:
            op = e["op"]
            cls = ir.EBin if op in ("+", "-", "*", "/") else ir.ECmp if op in ("=", "<", ">", "<=", ">=") else None
            if cls is None:
                raise FormatError(f"unknown operator {op!r}")
            return cls(op, self.expr(e["left"]), self.expr(e["right"]))
        if "not" in e:
            return ir.ENot(self.expr(e["not"]))
        if "and" in e:
            return ir.EAnd(tuple(self.expr(o) for o in e["and"]))
        if "or" in e:
            return ir.EOr(tuple(self.expr(o) for o in e["or"]))
        if "vector" in e:
            x, y, z = (self.expr(c) for c in e["vector"])
            return ir.EVec(x, y, z)
        if "verify" in e:
            return ir.EVerify(tuple(self.relation(r) for r in e["verify"]), self.num(e["tol_mm"]),
                              self.num(e["tol_rad"]))
        if "direction_of" in e:
            return ir.EEntityVector(self.entity(e["direction_of"]))
        raise FormatError(f"unknown expression {sorted(e)}")

    def entity(self, e) -> ir.EntityRef:
        kind = e["kind"]
        if kind not in ("point", "line", "axis", "plane", "frame", "vector"):
            raise FormatError(f"unknown entity kind {kind!r}")
        if kind in ("line", "axis", "plane") and e.get("direction") is None:
            raise FormatError(f"{kind} {e.get('name')!r} has no direction")
        if kind == "frame" and e.get("quaternion") is None:
            raise FormatError(f"frame {e.get('name')!r} has no quaternion")
        return ir.EntityRef(str(e["name"]), None if e["solid"] is None else str(e["solid"]), kind, bool(e["real"]),
                            self.vec(e["point"]), None if e.get("direction") is None else self.vec(e["direction"]),
                            None if e.get("quaternion") is None else self.vec(e["quaternion"], 4),
                            segment=self.points(e.get("segment"), 2, 2),
                            polygon=self.points(e.get("polygon"), 3, None),
                            disk_radius=None if e.get("disk_radius") is None else self.num(e["disk_radius"]))

    def points(self, ps, least: int, most: int | None):
        """An (n, 3) array of points, least <= n <= most; None when absent."""
        if ps is None:
            return None
        if not isinstance(ps, list) or len(ps) < least or (most is not None and len(ps) > most):
            raise FormatError(f"expected {least}{'' if most == least else ' or more'} points, got {ps!r}")
        return np.array([self.vec(p) for p in ps])

    def relation(self, r) -> ir.RelRef:
        return ir.RelRef(str(r["relation"]), self.entity(r["mover"]), self.entity(r["fixed"]))

    def guard(self, g) -> ir.Guard:
        return ir.Guard(str(g["relation"]), self.sensor(g["sensor"]), self.num(g["threshold"]),
                        bool(g.get("garde", True)))

    def maintained(self, m) -> ir.Maintained:
        normal = m.get("normal")
        return ir.Maintained(str(m["relation"]), self.sensor(m["sensor"]), self.num(m["threshold"]),
                             self.vec(m["direction"]), None if normal is None else self.unit(normal),
                             tuple(self.unit(v) for v in m.get("locked", [])) if normal is not None else ())

    def solved(self, d) -> ir.Solved:
        m = d.get("transform_world")
        transform = None
        if m is not None:
            M = np.array([self.vec(row, 4) for row in m])
            transform = Pose(M[:3, :3], M[:3, 3])
        return ir.Solved(transform, str(d.get("method")), tuple(
            (str(r["relation"]), self.num(r["distance_mm"]), self.num(r["angle_rad"])) for r in d.get("residuals", [])),
            int(d["dof_left"]) if d.get("dof_left") is not None else 0, tuple(str(w) for w in d.get("warnings", [])))

    # -- nodes ----------------------------------------------------------------------------------------
    def node(self, d) -> ir.Node:
        kind = d["node"]
        self.where = f"{kind} node (line {d.get('line')})"
        kw: JSON = {"instr": str(d["instr"]), "span": self.span(d)}
        if kind in _MOTIONS:
            mover = tuple(str(m) for m in d["mover"])
            after = d.get("model_after")
            kw.update(mover=mover, solved=self.solved(d), model_after=None if after is None else tuple(
                (str(n), self.pose(p)) for n, p in after.items()))
        if kind == "MoveFrame":
            return ir.MoveFrame(
                frame=str(d["frame"]), frame_in_tool=self.given_pose(d["frame_in_tool"], "frame_in_tool"),
                relative=self.pose(d["relative"]), target=self.pose(d["target"]), mode=str(d["mode"]),
                speed=self.num(d["speed"]), via=tuple(self.given_pose(p, "a via pose") for p in d["via"]),
                guards=tuple(self.guard(g) for g in d["guards"]),
                target_frame=d.get("target_frame"), target_frame_pose=self.pose(d.get("target_frame_pose")),
                relations=tuple(self.relation(r) for r in d["relations"]), anchor=d.get("anchor"),
                anchor_pose=self.pose(d.get("anchor_pose")), contact_start=bool(d.get("contact_start", False)), **kw)
        if kind == "MoveJoints":
            return ir.MoveJoints(values=tuple(self.num(v) for v in d["joints_deg"]), speed=self.num(d["speed"]), **kw)
        if kind == "Gripper":
            return ir.Gripper(action=str(d["action"]), **kw)
        if kind == "Bind":
            return ir.Bind(obj=str(d["object"]), to=str(d["to"]), **kw)
        if kind == "Unbind":
            return ir.Unbind(obj=str(d["object"]), from_=str(d["from"]), **kw)
        if kind == "Contact":
            rot = d.get("rotation")
            axis = d.get("axis")
            return ir.Contact(
                kind=str(d["kind"]), direction=self.vec(d["direction"]), axis=None if axis is None else "xyz".index(axis),
                sensor=self.sensor(d["sensor"]), threshold=self.num(d["threshold"]), dis_max=self.num(d["dis_max"]),
                eps=self.num(d["eps"]), irot=None if d.get("irot") is None else int(d["irot"]),
                rotation_frame=self.vec(d["rotation_frame"]), moment_limit=self.num(d["moment_limit"]),
                rotation=None if rot is None else self.vec(rot["axis"]),
                rotation_point=None if rot is None else self.vec(rot["point"]),
                maintained=tuple(self.maintained(m) for m in d["maintained"]), suivant=bool(d["suivant"]),
                guards=tuple(self.guard(g) for g in d.get("guards", [])),
                normal=None if d.get("normal") is None else self.unit(d["normal"]),
                sought=int(d.get("sought", 0)),
                places=tuple(str(c) for c in d.get("places", [])), nominal=self.pose(d.get("nominal")),
                approach=bool(d.get("approach", False)),
                **kw)
        if kind == "Effort":
            return ir.Effort(direction=self.vec(d["direction"]), dis_max=self.num(d["dis_max"]), conditions=tuple(
                (self.sensor(c["sensor"]), self.expr(c["above"])) for c in d["conditions"]), **kw)
        if kind == "BreakContact":
            return ir.BreakContact(direction=self.vec(d["direction"]), distance=self.num(d["distance"]),
                                   eps=self.num(d["eps"]), maintained=tuple(self.maintained(m) for m in d["maintained"]),
                                   **kw)
        if kind == "Correct":
            return ir.Correct(direction=self.expr(d["direction"]), amplitude=self.expr(d["amplitude"]),
                              rotation=d["kind"] == "rotation",
                              point=None if d.get("point") is None else self.expr(d["point"]),
                              relations=tuple(self.relation(r) for r in d["relations"]),
                              corrects=tuple(str(c) for c in d["corrects"]),
                              back_off_above=self.num(d["back_off_above"]), back_off_mm=self.num(d["back_off_mm"]), **kw)
        if kind == "RuntimeSolve":
            return ir.RuntimeSolve(relations=tuple(self.relation(r) for r in d["relations"]), mode=str(d["mode"]),
                                   speed=self.num(d["speed"]), guards=tuple(self.guard(g) for g in d.get("guards", [])),
                                   **kw)
        if kind in ("Save", "Restore"):
            path = d.get("path")
            return (ir.Save if kind == "Save" else ir.Restore)(path=None if path is None else str(path), **kw)
        if kind == "WriteHistory":
            return ir.WriteHistory(entries=tuple(str(e) for e in d["entries"]), **kw)
        if kind == "Assign":
            return ir.Assign(var=str(d["var"]), value=self.expr(d["value"]), **kw)
        if kind == "Verify":
            test = self.expr(d["test"])
            if not isinstance(test, ir.EVerify):
                raise FormatError("a Verify node tests a VRF-SITUATION")
            return ir.Verify(test=test, **kw)
        if kind == "While":
            n = int(d["max_iterations"])
            if n < 0:
                raise FormatError(f"max_iterations {n}")
            return ir.While(condition=self.expr(d["condition"]), body=tuple(self.node(b) for b in d["body"]),
                            max_iterations=n, **kw)
        if kind == "Cond":
            return ir.Cond(clauses=tuple((None if c["test"] is None else self.expr(c["test"]),
                                          tuple(self.node(b) for b in c["body"])) for c in d["clauses"]), **kw)
        raise FormatError(f"unknown node {kind!r}")


_MOTIONS = {"MoveFrame", "MoveJoints", "Contact", "BreakContact", "Correct", "RuntimeSolve"}
