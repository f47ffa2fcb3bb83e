"""The IR: what a program does, as frame moves, joint moves, gripper actions, binds, contact primitives,
checks and control flow (docs/ir.md). Built by :mod:`.lowering`; read by the targets.

Nodes are frozen dataclasses sharing :class:`Node` (the source keyword ``instr`` and the ``span`` of the
instruction that made them). Geometry is in millimetres; vectors of a contact primitive are in the tool
frame (the robot frame of LM, in which the wrist sensor reads). :func:`verify` checks the invariants the
targets rely on; :func:`format_ir` is the stable text form (``lmobjc --target ir-text``).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Iterator, Union

import numpy as np

from .geometry import Pose
from .limits import MIN_SPEED
from .source import SourceFile, Span
from .tolerances import UNIT_IR

SENSORS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
AXES = "xyz"
SPEED_FINE = 0.05  # the speed of contact, correction and retreat moves: minimal (thesis §2.3.3)


# -- expressions (run-time values) -----------------------------------------------------------------

@dataclass(frozen=True)
class ENum:
    value: float


@dataclass(frozen=True)
class EVar:
    name: str  # the variable's key (lower case)


@dataclass(frozen=True)
class ESensor:
    index: int  # 0..5: Fx Fy Fz Mx My Mz, tool frame


@dataclass(frozen=True)
class ETrue:
    pass


@dataclass(frozen=True)
class EGuard:
    """(GARDE-ACTIVE): did a GARDE contact stop the last motion that watched one (a MoveFrame or a
    Contact whose guards include a GARDE contact)? False before any."""


@dataclass(frozen=True)
class EBin:
    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True)
class ECmp:
    op: str
    left: Expr
    right: Expr


@dataclass(frozen=True)
class ENot:
    operand: Expr


@dataclass(frozen=True)
class EAnd:
    operands: tuple


@dataclass(frozen=True)
class EOr:
    operands: tuple


@dataclass(frozen=True)
class EVec:
    x: Expr
    y: Expr
    z: Expr


@dataclass(frozen=True, eq=False)
class EntityRef:
    """A feature of a solid (or of the world, ``solid`` None), in that solid's frame."""

    name: str  # qualified
    solid: str | None
    kind: str  # point | line | axis | plane | frame
    real: bool
    point: np.ndarray  # a frame's origin
    direction: np.ndarray | None
    quaternion: np.ndarray | None = None  # a frame's orientation (w, x, y, z)
    segment: np.ndarray | None = None  # (2, 3) an edge's end points
    polygon: np.ndarray | None = None  # (k, 3) a face's extent
    disk_radius: float | None = None  # a circular face's extent, centred on ``point``


@dataclass(frozen=True, eq=False)
class RelRef:
    """A relation to check or solve at run time: ``a`` on the mover, ``b`` fixed."""

    text: str
    a: EntityRef
    b: EntityRef


@dataclass(frozen=True, eq=False)
class EVerify:
    """VRF-SITUATION on the run-time model, within the world's INCERTITUDE."""

    relations: tuple
    tol_mm: float
    tol_rad: float


@dataclass(frozen=True, eq=False)
class EEntityVector:
    """A named vector, or an edge's, line's or axis's direction, as the tool frame sees it at run time."""

    entity: EntityRef


Expr = Union[ENum, EVar, ESensor, ETrue, EGuard, EBin, ECmp, ENot, EAnd, EOr, EVec, EVerify, EEntityVector]


def constant(e: Expr):
    """The value of an expression without run-time inputs (a float or an array), else None."""
    if isinstance(e, ENum):
        return e.value
    if isinstance(e, EVec):
        parts = [constant(c) for c in (e.x, e.y, e.z)]
        return None if any(p is None or isinstance(p, np.ndarray) for p in parts) else np.array(parts, float)
    if isinstance(e, EBin):
        a, b = constant(e.left), constant(e.right)
        if a is None or b is None:
            return None
        return arith(e.op, a, b)
    return None


def arith(op: str, a, b):
    """``a op b`` for the infix operators (numbers or vectors); None for a division by zero."""
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    return None if (not isinstance(b, np.ndarray) and b == 0) else a / b


# -- motions ---------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class Solved:
    """The solver's account of a motion of the mover (docs/ir.md)."""

    transform_world: Pose | None  # None: known only at run time
    method: str
    residuals: tuple = ()  # (relation, mm, rad)
    dof_left: int = 0
    warnings: tuple = ()


@dataclass(frozen=True, eq=False)
class Node:
    instr: str = field(kw_only=True)  # the source keyword (REALISER-S, SAISIR, …)
    span: Span | None = field(kw_only=True, default=None, repr=False)

    @property
    def line(self) -> int | None:
        return self.span.file.line_col(self.span.start)[0] if self.span is not None else None

    @property
    def column(self) -> int | None:
        return self.span.file.line_col(self.span.start)[1] if self.span is not None else None


@dataclass(frozen=True, eq=False)
class Motion(Node):
    """Fields shared by the nodes that move the mover."""

    mover: tuple = field(kw_only=True, default=())  # names of the solids that move
    solved: Solved | None = field(kw_only=True, default=None)
    model_after: tuple | None = field(kw_only=True, default=None)  # ((solid, Pose), …) of those that moved


@dataclass(frozen=True, eq=False)
class Guard:
    """A contact to watch for during a move: stop when ``sensor`` exceeds ``threshold`` (signed).
    ``garde``: one of the program's GARDE contacts (it sets ``(GARDE-ACTIVE)`` when it stops the move);
    otherwise the instruction's own (an approach that meets its contact early)."""

    text: str
    sensor: int
    threshold: float
    garde: bool = True


@dataclass(frozen=True, eq=False)
class MoveFrame(Motion):
    """Move the *repère déplaçable*: ``frame`` is the tool frame or, when the motion rotates, the tool frame
    translated onto the rotation centre (``frame_in_tool``, §4.2.1 nv-rep-dep). Either ``relative`` (the
    transform in that frame: LM's ``rep * t``) or ``target`` (where the frame must go, world)."""

    frame: str = "robot"
    frame_in_tool: Pose = field(default_factory=Pose.identity)
    relative: Pose | None = None
    target: Pose | None = None
    mode: str = "LIBRE"  # LIBRE | CARTESIEN
    speed: float = 1.0  # 0.001 .. 1 (Annexe C code 6)
    via: tuple = ()  # tool poses (world) to pass near
    guards: tuple = ()
    target_frame: str | None = None  # frame on frame (§3.2): the frame ``frame`` goes onto
    target_frame_pose: Pose | None = None  # that frame's pose (world)
    relations: tuple = ()  # RelRefs of the situation an absolute target after control flow solved
    anchor: str | None = None  # a solid that CORRIGER may correct: the target follows its model
    anchor_pose: Pose | None = None  # the anchor's pose the target was computed with (world)
    contact_start: bool = False  # a contact's approach: the tool's pose where it starts is the contact's start


@dataclass(frozen=True, eq=False)
class MoveJoints(Motion):
    values: tuple = ()  # degrees (mm for prismatic joints)
    speed: float = 1.0


@dataclass(frozen=True, eq=False)
class Gripper(Node):
    action: str = "FERMER"  # OUVRIR | FERMER


@dataclass(frozen=True, eq=False)
class Bind(Node):
    """LIER ``obj`` A ``to``: ``obj`` moves with ``to`` from now on."""

    obj: str = ""
    to: str = ""


@dataclass(frozen=True, eq=False)
class Unbind(Node):
    obj: str = ""
    from_: str = ""


@dataclass(frozen=True, eq=False)
class Maintained:
    """A contact kept during a compliant move (thesis §4.3.1's tabcapt, tabseuil, tabvap)."""

    text: str
    sensor: int
    threshold: float
    direction: np.ndarray  # the direction the contact was made in (tool frame)
    # the contact's plane, seen from the tool (unit, the way the mover leaves it): the other motions of
    # the primitive slide along it; None (an IR without it): they do not
    normal: np.ndarray | None = None
    # the rotations it forbids (tool frame, unit): a face on a face turns only about the normal, an
    # edge on a face about the normal and the edge; the primitive's turns leave these components out
    locked: tuple = ()


@dataclass(frozen=True, eq=False)
class Contact(Motion):
    """A contact primitive of §4.3.1. ``kind``: point-plane (fcorf, ctcptpl), line-plane (drteplIJ,
    ctctdrpl), plane-plane (contactK, ctctplpl). The translation that seeks the contact is along
    ``direction`` (tool frame; a principal axis unless SUIVANT imposed another), watched by ``sensor``
    with the signed ``threshold`` (§4.3.2: positive when the contact normal's principal component is);
    line-plane and plane-plane contacts then turn about the axes given by ``irot`` / the two other axes,
    about the tool frame translated by ``rotation_frame``. ``rotation`` set: SUIVANT imposed a rotation
    about (``rotation_point``, ``rotation``), tool frame, up to ``dis_max`` radians."""

    kind: str = "point-plane"
    direction: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    axis: int | None = 2  # the principal axis of ``direction`` (0 x, 1 y, 2 z)
    sensor: int = 2
    threshold: float = 15.0
    dis_max: float = 0.0  # mm; radians with an imposed ``rotation`` (turned positively about that axis)
    eps: float = 3.0
    irot: int | None = None
    rotation_frame: np.ndarray = field(default_factory=lambda: np.zeros(3))  # tool frame
    rotation: np.ndarray | None = None
    rotation_point: np.ndarray | None = None
    moment_limit: float = 2.0
    maintained: tuple = ()
    suivant: bool = False
    guards: tuple = ()  # GARDE: the primitive stops when one of these contacts is made (Guard)
    normal: np.ndarray | None = None  # the contact's plane, seen from the tool (unit, away): kept contacts slide on it
    sought: int = 0  # which relation of the contact situation it makes (the others placed the approach, or come after)
    places: tuple = ()  # the contact's fixed side (with what is assembled to it): the model the contact places
    nominal: Pose | None = None  # the world motion the model expects of the contact, from where it starts
    approach: bool = False  # it starts where its approach (the MoveFrame before it, ``contact_start``) starts


@dataclass(frozen=True, eq=False)
class Effort(Node):
    """Push along ``direction`` (tool frame) until every ``(sensor, threshold)`` holds (EFFORT)."""

    direction: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    conditions: tuple = ()  # (sensor index, Expr)
    dis_max: float = 0.0


@dataclass(frozen=True, eq=False)
class BreakContact(Motion):
    """SUPPRIMER-C: move away along ``direction`` (tool frame) by ``distance``, keeping ``maintained``."""

    direction: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    distance: float = 0.0
    maintained: tuple = ()
    eps: float = 3.0  # N: margin on the thresholds of the contacts made again


@dataclass(frozen=True, eq=False)
class Correct(Motion):
    """CORRIGER: a small move along ``direction`` (tool frame) by ``amplitude`` (mm), or a rotation
    about the axis (``point`` in the tool frame, ``direction``) by ``amplitude`` radians, at fine speed.
    In order: the direction and the amplitude are evaluated; a zero direction or amplitude is no move;
    a contact pressing harder than ``back_off_above`` N is first left by ``back_off_mm`` along the force
    it exerts (§4.3.1: break a contact lightly before moving); the mover moves; the model of each solid
    of ``corrects`` moves with the mover's measured motion (the sensor found it there, §2.1)."""

    direction: Expr
    amplitude: Expr
    rotation: bool = False
    point: Expr | None = None
    relations: tuple = ()  # RelRefs of the corrected situation
    corrects: tuple = ()  # names of the solids whose model the correction moves: its fixed side's
    back_off_above: float = 2.0
    back_off_mm: float = 0.4


@dataclass(frozen=True, eq=False)
class RuntimeSolve(Motion):
    """Solve ``relations`` on the run-time model, then move there (a situation that does not fix the
    pose, reached after control flow that leaves the mover's pose unknown)."""

    relations: tuple = ()
    mode: str = "LIBRE"
    speed: float = 1.0
    guards: tuple = ()


@dataclass(frozen=True, eq=False)
class Save(Node):
    path: str | None = None


@dataclass(frozen=True, eq=False)
class Restore(Node):
    path: str | None = None


@dataclass(frozen=True, eq=False)
class WriteHistory(Node):
    entries: tuple = ()  # the nominal history at that point (S-expressions)


@dataclass(frozen=True, eq=False)
class Assign(Node):
    var: str
    value: Expr


@dataclass(frozen=True, eq=False)
class Verify(Node):
    """VRF-SITUATION as an instruction (its value unused)."""

    test: EVerify


@dataclass(frozen=True, eq=False)
class While(Node):
    condition: Expr
    body: tuple = ()
    max_iterations: int = 100


@dataclass(frozen=True, eq=False)
class Cond(Node):
    clauses: tuple = ()  # (test Expr or None for SINON, body)


@dataclass(frozen=True, eq=False)
class Program:
    name: str
    world: str | None
    body: tuple
    solids: tuple  # (name, Pose at the start, fixed) of every solid, the tool first
    frames: tuple  # (name, Pose) of the named frames the program moves to, world
    final_model: tuple | None  # (name, Pose) at the end, when static
    history: tuple  # the nominal model-update history (§4.2.1)
    tool: str
    tool_frame: str
    uncertainty: tuple
    variables: tuple = ()  # (key, "number" | "boolean" | "vector")
    world_file: str | None = None  # the world file's absolute path (``world`` is relative to the program)
    source: SourceFile | None = None  # the program's SourceFile (the IR JSON carries its text, for locations)


def world_reference(program: Program, out_dir) -> str | None:
    """The world file as an output names it: relative to ``out_dir`` (the output's folder), or as the
    program names it (relative to the program) without one."""
    if program.world_file is None or out_dir is None:
        return program.world
    return os.path.relpath(program.world_file, os.path.abspath(out_dir)).replace(os.sep, "/")


def source_reference(program: Program, out_dir) -> str | None:
    """The program's file as an output names it: relative to ``out_dir``, or its bare name."""
    if program.source is None:
        return None
    if out_dir is None:
        return os.path.basename(program.source.name)
    return os.path.relpath(os.path.abspath(program.source.name), os.path.abspath(out_dir)).replace(os.sep, "/")


def walk(nodes) -> Iterator[Node]:
    for n in nodes:
        yield n
        if isinstance(n, While):
            yield from walk(n.body)
        elif isinstance(n, Cond):
            for _, body in n.clauses:
                yield from walk(body)


# -- checks ----------------------------------------------------------------------------------------

class IRError(AssertionError):
    """An IR invariant does not hold: a compiler bug."""


def verify(program: Program) -> None:
    """Raise :class:`IRError` if an invariant the targets rely on does not hold."""
    names = {s[0] for s in program.solids}
    for n in walk(program.body):
        where = f"{n.instr} (line {n.line})"
        if isinstance(n, Motion):
            for m in n.mover:
                if m not in names:
                    raise IRError(f"{where}: unknown mover {m}")
        if isinstance(n, MoveFrame):
            if (n.relative is None) == (n.target is None):
                raise IRError(f"{where}: a MoveFrame has a relative transform or a target, not both")
            if n.anchor is not None and (n.target is None or n.anchor_pose is None or n.anchor not in names):
                raise IRError(f"{where}: an anchored MoveFrame needs a target, the anchor's pose and a known solid")
            if not MIN_SPEED <= n.speed <= 1.0:
                raise IRError(f"{where}: speed {n.speed} outside [0.001, 1]")
            if n.mode not in ("LIBRE", "CARTESIEN"):
                raise IRError(f"{where}: mode {n.mode}")
        if isinstance(n, Contact):
            if n.kind not in ("point-plane", "line-plane", "plane-plane"):
                raise IRError(f"{where}: contact kind {n.kind}")
            if not 0 <= n.sensor <= 5 or n.threshold == 0 or n.dis_max <= 0:
                raise IRError(f"{where}: contact parameters {n.sensor} {n.threshold} {n.dis_max}")
            if abs(float(np.linalg.norm(n.direction)) - 1.0) > UNIT_IR:
                raise IRError(f"{where}: direction not unit")
            if n.kind == "line-plane" and n.irot not in range(1, 7):
                raise IRError(f"{where}: irot {n.irot}")
            if n.sought < 0:
                raise IRError(f"{where}: sought {n.sought}")
            if n.places and (any(s not in names or s in n.mover for s in n.places) or n.nominal is None):
                raise IRError(f"{where}: a contact places known solids that do not move with it, by its nominal motion")
        if isinstance(n, Correct) and any(c not in names for c in n.corrects):
            raise IRError(f"{where}: CORRIGER corrects an unknown solid {n.corrects}")
        if isinstance(n, Gripper) and n.action not in ("OUVRIR", "FERMER"):
            raise IRError(f"{where}: gripper {n.action}")
        if isinstance(n, (Bind, Unbind)):
            obj = n.obj
            if obj not in names:
                raise IRError(f"{where}: unknown solid {obj}")


# -- what a program names ---------------------------------------------------------------------------

def feature_names(program: Program) -> set[str]:
    """Names of the features the program's relations name (as written in the IR's relation texts)."""
    import re

    texts: set[str] = set()
    for n in walk(program.body):
        if isinstance(n, Motion) and n.solved is not None:
            texts.update(r[0] for r in n.solved.residuals)
        for attr in ("guards", "maintained"):
            texts.update(g.text for g in getattr(n, attr, ()) or ())
        for attr in ("relations",):
            texts.update(r.text for r in getattr(n, attr, ()) or ())
        for e in _exprs(n):
            if isinstance(e, EVerify):
                texts.update(r.text for r in e.relations)
    names: set[str] = set()
    for t in texts:
        m = re.match(r"\(\s*(\S+)\s+SUR\s+(\S+?)\s*\)\s*$", t, re.I)
        if m:
            names.update(m.groups())
    return names


def _exprs(n):
    for attr in ("condition", "test"):
        e = getattr(n, attr, None)
        if e is not None:
            yield from _walk_expr(e)
    if isinstance(n, Cond):
        for test, _ in n.clauses:
            if test is not None:
                yield from _walk_expr(test)


def _walk_expr(e):
    yield e
    for attr in ("left", "right", "operand", "x", "y", "z"):
        c = getattr(e, attr, None)
        if c is not None:
            yield from _walk_expr(c)
    for c in getattr(e, "operands", ()) or ():
        yield from _walk_expr(c)


# -- the stable text form --------------------------------------------------------------------------

def _num(x: float) -> str:
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def _vec(v) -> str:
    return "(" + " ".join(_num(float(x)) for x in np.asarray(v).ravel()) + ")"


def _pose(p: Pose) -> str:
    return f"{_vec(p.t)} {_vec(p.quaternion())}"


def format_expr(e: Expr) -> str:
    if isinstance(e, ENum):
        return _num(e.value)
    if isinstance(e, EVar):
        return e.name
    if isinstance(e, ESensor):
        return SENSORS[e.index]
    if isinstance(e, ETrue):
        return "T"
    if isinstance(e, EGuard):
        return "(GARDE-ACTIVE)"
    if isinstance(e, (EBin, ECmp)):
        return f"({format_expr(e.left)} {e.op} {format_expr(e.right)})"
    if isinstance(e, ENot):
        return f"(not {format_expr(e.operand)})"
    if isinstance(e, (EAnd, EOr)):
        op = "and" if isinstance(e, EAnd) else "or"
        return f"({op} " + " ".join(format_expr(o) for o in e.operands) + ")"
    if isinstance(e, EVec):
        return f"(vec {format_expr(e.x)} {format_expr(e.y)} {format_expr(e.z)})"
    if isinstance(e, EVerify):
        return "(verify " + " ".join(r.text for r in e.relations) + f" tol {_num(e.tol_mm)} mm {_num(e.tol_rad)} rad)"
    if isinstance(e, EEntityVector):
        return f"(direction {e.entity.name})"
    raise TypeError(e)  # pragma: no cover


def _solved(n: Motion) -> str:
    if n.solved is None:
        return ""
    s = n.solved
    parts = [f"method {s.method}", f"dof {s.dof_left}"]
    if s.transform_world is not None:
        parts.append(f"world {_pose(s.transform_world)}")
    return "  ; " + ", ".join(parts)


def _node(n: Node, indent: int) -> list[str]:
    pad = "  " * indent
    head = f"{pad}{type(n).__name__.lower()}"
    line = f"  @{n.line}" if n.line else ""
    if isinstance(n, MoveFrame):
        if n.relative is not None:
            what = f"by {_pose(n.relative)}"
        else:
            assert n.target is not None  # verify: a MoveFrame has a relative transform or a target
            what = f"to {_pose(n.target)}"
        extra = f" frame {n.frame} at {_vec(n.frame_in_tool.t)}" if n.frame != "robot" else ""
        via = f" via {len(n.via)}" if n.via else ""
        guards = " guards " + ",".join(f"{SENSORS[g.sensor]}>{_num(g.threshold)}" for g in n.guards) if n.guards else ""
        anchor = f" following {n.anchor}" if n.anchor is not None else ""
        start = " starts contact" if n.contact_start else ""
        return [f"{head} {what}{extra}{anchor} {n.mode.lower()} speed {_num(n.speed)}{via}{guards}{start}{line}"
                f"{_solved(n)}"]
    if isinstance(n, MoveJoints):
        return [f"{head} {_vec(n.values)} speed {_num(n.speed)}{line}{_solved(n)}"]
    if isinstance(n, Gripper):
        return [f"{head} {n.action.lower()}{line}"]
    if isinstance(n, Bind):
        return [f"{head} {n.obj} to {n.to}{line}"]
    if isinstance(n, Unbind):
        return [f"{head} {n.obj} from {n.from_}{line}"]
    if isinstance(n, Contact):
        extra = f" irot {n.irot}" if n.irot else ""
        rot = f" rotation {_vec(n.rotation)} at {_vec(n.rotation_point)}" if n.rotation is not None else ""
        keep = ""
        if n.maintained:
            keep = " keep " + ",".join(f"{SENSORS[m.sensor]}:{_num(m.threshold)}" for m in n.maintained)
        places = f" places {','.join(n.places)}" if n.places else ""
        return [f"{head} {n.kind} dir {_vec(n.direction)} sensor {SENSORS[n.sensor]} threshold {_num(n.threshold)} "
                f"dismax {_num(n.dis_max)} eps {_num(n.eps)}{extra}{rot} frame {_vec(n.rotation_frame)}{keep}"
                f"{places}{line}{_solved(n)}"]
    if isinstance(n, Effort):
        conds = ",".join(f"{SENSORS[s]}>{format_expr(v)}" for s, v in n.conditions)
        return [f"{head} dir {_vec(n.direction)} {conds} dismax {_num(n.dis_max)}{line}"]
    if isinstance(n, BreakContact):
        return [f"{head} dir {_vec(n.direction)} by {_num(n.distance)}{line}{_solved(n)}"]
    if isinstance(n, Correct):
        kind = "rotation" if n.rotation else "translation"
        at = f" at {format_expr(n.point)}" if n.point is not None else ""
        corrects = f" corrects {','.join(n.corrects)}" if n.corrects else ""
        return [f"{head} {kind} {format_expr(n.direction)}{at} by {format_expr(n.amplitude)}{corrects}{line}"
                f"{_solved(n)}"]
    if isinstance(n, RuntimeSolve):
        return [f"{head} " + " ".join(r.text for r in n.relations) + f"{line}"]
    if isinstance(n, (Save, Restore)):
        return [f"{head} {n.path or '-'}{line}"]
    if isinstance(n, WriteHistory):
        return [f"{head} {len(n.entries)} entries{line}"]
    if isinstance(n, Assign):
        return [f"{head} {n.var} {format_expr(n.value)}{line}"]
    if isinstance(n, Verify):
        return [f"{head} {format_expr(n.test)}{line}"]
    if isinstance(n, While):
        out = [f"{head} {format_expr(n.condition)} max {n.max_iterations}{line}"]
        for b in n.body:
            out += _node(b, indent + 1)
        return out
    if isinstance(n, Cond):
        out = [f"{head}{line}"]
        for test, body in n.clauses:
            out.append(f"{pad}  when {format_expr(test) if test is not None else 'else'}")
            for b in body:
                out += _node(b, indent + 2)
        return out
    raise TypeError(n)  # pragma: no cover


def format_ir(program: Program) -> str:
    lines = [f"program {program.name} world {program.world or '-'}"]
    for name, pose, fixed in program.solids:
        lines.append(f"solid {name} {_pose(pose) if pose is not None else '?'}{' fixed' if fixed else ''}")
    for n in program.body:
        lines += _node(n, 0)
    if program.final_model is not None:
        for name, pose in program.final_model:
            lines.append(f"final {name} {_pose(pose) if pose is not None else '?'}")
    return "\n".join(lines) + "\n"
