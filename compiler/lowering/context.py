"""The state of one lowering (:class:`Lowering`): the typed program, the diagnostics, the static model of
the cell (:mod:`..model`) with the last known tool pose, the loop bound, and what every instruction's
lowering needs — the poses of the current model, a situation's relations mover first (thesis §3.5
"relations réorganisées"), the solver's account of a motion, the move of the *repère déplaçable*
(§4.2.1 *nv-rep-dep*), expressions and VRF-SITUATION.

The instructions themselves are lowered by the functions of the table it is given
(:data:`lmobj.compiler.lowering.HANDLERS`), one per instruction node type.
"""

from __future__ import annotations

import contextlib
import math
import os
from typing import Any, Callable

import numpy as np

from .. import ast, codes, ir
from ..check import TypedProgram
from ..contact import ANGLE_EPS, EPS, FORCE, MOMENT  # noqa: F401 - re-exported by lowering
from ..diagnostics import Diagnostic, Diagnostics, LanguageError, Severity
from ..geometry import Pose, concat
from ..kinematics import initial_configuration, tool_pose
from ..model import Model
from ..situations import entity_ref, geo
from ..tolerances import SAME_MM
from ..solve import Motion, Rel, Solution
from ..world import Entity

SPEED_TRANSFER, SPEED_APPROACH = 1.0, 0.2
BACK_OFF_ABOVE, BACK_OFF_MM = 2.0, 0.4  # CORRIGER first leaves a contact pressing harder than 2 N by 0.4 mm

#: an instruction's lowering: the IR nodes of one instruction node, in the state of a lowering. Each
#: handler takes its own node type, which a Callable type can only say as Any (its parameters are
#: contravariant: a handler of ast.Saisir is not a handler of every ast.Node)
Handler = Callable[["Lowering", Any], list]


class Unknown(Exception):
    """A pose needed here is known only at run time."""

    def __init__(self, key, moving: bool):
        super().__init__(key)
        self.moving = moving


class NotConstant(Exception):
    """A value needed before the program runs is known only at run time (E904)."""

    def __init__(self, e):
        super().__init__("not constant")
        self.expr = e


def error(code: str, message: str, span, **kw) -> LanguageError:
    return LanguageError(Diagnostic(Severity.ERROR, code, message, span, help=kw.get("help")))


class Lowering:
    """One lowering of a checked program; ``handlers`` lowers each instruction node type."""

    def __init__(self, typed: TypedProgram, diags: Diagnostics, handlers: dict[type, Handler],
                 max_iterations: int | None = None):
        self.typed = typed
        self.handlers = handlers
        self.max_iterations = max_iterations if max_iterations is not None else typed.world.max_iterations
        self.world = world = typed.world
        self.diags = diags
        self.robot = world.robot
        self.tool_key = self.robot.tool.path[0]
        self.tool_name = self.robot.tool.name
        self.inc_mm, self.inc_deg = world.uncertainty
        self.solids = [s for s in world.solids if not s.is_tool]
        self.fixed = {s.path[0] for s in self.solids if s.is_fixed}
        names = {s.path[0]: s.name for s in world.solids}
        self.q0 = initial_configuration(world)
        tool0 = tool_pose(self.robot, self.q0)
        self.model = Model(self.tool_key, names, {s.path[0]: s.pose for s in self.solids}, tool0)
        self.hint = tool0  # the last known tool pose, to solve from when the pose is unknown
        # after a guarded move, the poses it passes through (start, VIA, end): the guard may have stopped
        # the mover anywhere on it. Valid while ``hint`` is that move's end (the same object)
        self.guarded: tuple[Pose, tuple[Pose, ...]] | None = None
        self.silent = False  # inside the silent runs of a loop body (its fixpoint)
        self.silent_loops: dict = {}  # (loop, model, hint) -> (model, hint) after a silent run of a loop
        self.start = ((self.tool_name, tool0, False),) + tuple((s.name, s.pose, s.is_fixed) for s in self.solids)

    # == the program ===============================================================================
    def run(self) -> ir.Program:
        body = self.block(self.typed.program.instructions)
        self.model.flush_all()
        final = tuple((name, self.model.pose(key)) for key, name in self._solid_names())
        program = self.typed.program
        name = program.source.name.rsplit("/", 1)[-1].rsplit(".", 1)[0] if program.source else "program"
        world = world_file = None
        if self.world.source is not None:  # relative to the program, so that the output does not depend
            # on where the compiler runs
            here = os.path.dirname(os.path.abspath(program.source.name)) if program.source else "."
            world_file = os.path.abspath(self.world.source.name)
            world = os.path.relpath(world_file, here).replace(os.sep, "/")
        variables = tuple(sorted((k, t.value) for k, t in self.typed.variables.items()))
        return ir.Program(name, world, tuple(body), self.start, (), final, tuple(self.model.history),
                          self.tool_name, self.robot.tool_frame.name, (self.inc_mm, self.inc_deg), variables,
                          world_file, program.source)

    def _solid_names(self):
        yield self.tool_key, self.tool_name
        for s in self.solids:
            yield s.path[0], s.name

    def guarded_path(self) -> tuple[Pose, ...]:
        """The poses of the guarded move the mover may have stopped on (its start, VIA, end): () unless
        the mover's pose is unknown because a guard may have stopped it, with no move since."""
        if self.guarded is None or self.model.tool is not None or self.guarded[0] is not self.hint:
            return ()
        return self.guarded[1]

    def shift_hint(self, motion: Pose) -> None:
        """A relative move made while the mover's pose is unknown (``motion``: its world motion from the
        last known pose): written in the tool frame, it goes the same way from wherever the tool is, so
        the last known pose, and a guarded move the mover may have stopped on, move with it."""
        relative = concat(concat(self.hint, motion), self.hint.inverse())  # in the tool frame
        path = self.guarded_path()
        self.hint = concat(self.hint, motion)
        if path:
            self.guarded = (self.hint, tuple(concat(relative, p) for p in path))

    def block(self, instructions) -> list:
        out: list = []
        for ins in instructions:
            out += self.instruction(ins)
            if self.model.tool is not None:
                self.hint = self.model.tool
        return out

    def instruction(self, ins) -> list:
        """The IR nodes of one instruction, by its handler; a user error becomes its diagnostic."""
        try:
            return self.handlers[type(ins)](self, ins)
        except LanguageError as e:
            self.diags.items.append(e.diagnostic)
            return []
        except RecursionError:  # the innermost instruction whose nesting exhausts the stack
            self.diags.error(codes.NESTED_TOO_DEEPLY,
                             f"{ast.KEYWORDS.get(type(ins), 'this instruction')} is nested too deeply to "
                             "lower", ins.span, help="split deeply nested expressions and loops, e.g. into "
                                                     "assignments")
            return []
        except NotConstant as e:
            self.diags.error(codes.CONSTANT_NEEDED, "a value known before the program runs is needed here", e.expr.span,
                             help="sensor readings and variables are known only at run time; CORRIGER takes "
                                  "them, transformations and contact directions do not")
            return []

    @contextlib.contextmanager
    def quiet(self):
        """Lower without keeping diagnostics (the fixpoint runs of a loop body)."""
        saved = self.diags, self.silent
        self.diags, self.silent = Diagnostics(), True
        try:
            yield
        finally:
            self.diags, self.silent = saved

    def kw(self, ins) -> dict:
        """The fields every IR node of ``ins`` has: its keyword and its span."""
        return {"instr": ast.KEYWORDS[type(ins)], "span": ins.span}

    # == geometry of the current model =============================================================
    def pose_of(self, key, moving: bool, hint: bool = False) -> Pose:
        """The pose of a solid in the model (``hint``: the mover's from the last known pose if need be);
        raises :class:`Unknown` when it is known only at run time."""
        if key == self.tool_key or key in self.model.attached:
            tool = None if self.model.mover_floating else self.model.tool  # floating: solve from the hint
            tool = tool or (self.hint if hint else None)
            if tool is None:
                raise Unknown(key, True)
            if key == self.tool_key:
                return tool
            rel = self.model.attached[key]
            if rel is None:
                raise Unknown(key, True)
            return concat(rel, tool)
        p = self.model.pose(key)
        if p is None:
            raise Unknown(key, moving)
        return p

    def owner(self, e: Entity):
        return e.solid.path[0] if e.solid is not None else None

    def situation(self, sit):
        """The underlying situation of a named one."""
        while isinstance(sit, ast.SituationRef) and sit.name.key in self.typed.situations:
            sit = self.typed.situations[sit.name.key].situation
        return sit

    def entity(self, name: ast.Name) -> Entity:
        return self.typed.entities[name.span]

    def relations(self, sit) -> list:
        """The relations (AST) of a situation."""
        sit = self.situation(sit)
        return [sit] if isinstance(sit, ast.Relation) else list(sit.relations)

    def sides(self, sit):
        """(relation, mover's entity, other entity) for each relation of a situation."""
        sit = self.situation(sit)
        mover = self.model.mover_keys()
        for r in [sit] if isinstance(sit, ast.Relation) else sit.relations:
            left, right = self.entity(r.left), self.entity(r.right)
            if self.owner(left) not in mover and self.owner(right) in mover:
                left, right = right, left
            yield r, left, right

    def fixed_keys(self, sit) -> set:
        """The solids on the fixed side of a situation's relations."""
        return {self.owner(b) for _, _, b in self.sides(sit)} - {None}

    def rels(self, sit, *, hint: bool = False) -> list[Rel]:
        """The relations of a situation, mover first, in the current model (raises :class:`Unknown`)."""
        return [Rel(geo(a, "mover", self.pose_of(self.owner(a), True, hint)),
                    geo(b, "fixed", self.pose_of(self.owner(b), False, hint)), r.span.text, r.span)
                for r, a, b in self.sides(sit)]

    def relrefs(self, sit) -> tuple:
        """The IR's references to a situation's relations (for a run-time solve or check)."""
        return tuple(ir.RelRef(r.span.text, entity_ref(a), entity_ref(b)) for r, a, b in self.sides(sit))

    def model_after(self) -> tuple:
        return tuple((self.model.names[k], self.model.pose(k)) for k in sorted(self.model.mover_keys(),
                                                                             key=lambda k: self.model.names[k]))

    def mover_names(self) -> tuple:
        return tuple(sorted(self.model.names[k] for k in self.model.mover_keys()))

    @staticmethod
    def solved(sol: Solution, transform: Pose | None = None) -> ir.Solved:
        """The solver's account of a motion (its transform: the solution's, unless given)."""
        return ir.Solved(sol.motion.pose() if transform is None else transform, sol.method,
                         tuple((r.relation, r.distance, r.angle) for r in sol.residuals), sol.dof_left,
                         tuple(sol.warnings))

    def inconsistent(self, sol: Solution, sit, ins) -> None:
        """E801: no motion satisfies every relation of the situation."""
        bad = [r for r in sol.residuals if not r.ok]
        self.diags.error(codes.INCONSISTENT_SITUATION, "no motion satisfies every relation of this situation", ins.span,
                         notes=[f"{r.relation} is off by {r.distance:.3g} mm and {r.angle:.3g} rad" for r in bad])

    # == the move of the repère déplaçable ==========================================================
    def frame_move(self, m: Motion, kw: dict, *, solved: ir.Solved, speed: float, mode: str,
                   guards: tuple = ()) -> ir.MoveFrame:
        """The move of the repère déplaçable for a world motion ``m`` of the mover (known tool pose)."""
        tool = self.model.tool
        assert tool is not None  # the callers move from a known pose
        offset = tool.inverse().apply(m.C)
        if m.angle > ANGLE_EPS and np.linalg.norm(offset) > SAME_MM:  # §4.2.1 nv-rep-dep: the tool frame
            frame_in_tool = Pose(np.eye(3), offset)                  # translated onto the rotation centre
            frame = "nv-rep-dep"
        else:
            frame_in_tool = Pose.identity()
            frame = "robot"
        F = concat(frame_in_tool, tool)
        relative = concat(concat(F, m.pose()), F.inverse())
        self.model.move(m.pose())
        return ir.MoveFrame(frame=frame, frame_in_tool=frame_in_tool, relative=relative, mode=mode, speed=speed,
                            guards=guards, mover=self.mover_names(), solved=solved, model_after=self.model_after(),
                            **kw)

    # == expressions ===============================================================================
    def expr(self, e: ast.Expr) -> ir.Expr:
        if isinstance(e, ast.Number):
            return ir.ENum(float(e.value))
        if isinstance(e, ast.Sensor):
            return ir.ESensor(ir.SENSORS.index(e.axis))
        if isinstance(e, ast.TrueLit):
            return ir.ETrue()
        if isinstance(e, ast.GuardActive):
            return ir.EGuard()
        if isinstance(e, ast.Var):
            if e.name.key in self.typed.variables:
                return ir.EVar(e.name.key)
            return ir.EEntityVector(entity_ref(self.typed.entities[e.name.span]))
        if isinstance(e, ast.VectorLit):
            return ir.EVec(self.expr(e.x), self.expr(e.y), self.expr(e.z))
        if isinstance(e, ast.BinOp):
            right = self.expr(e.right)
            if e.op == "/" and ir.constant(right) is not None and np.all(ir.constant(right) == 0):
                raise error(codes.DIVISION_BY_ZERO, "division by zero: the divisor is 0 before the program runs",
                            e.right.span, help="divide by a number that is not zero")
            return ir.EBin(e.op, self.expr(e.left), right)
        if isinstance(e, ast.Compare):
            return ir.ECmp(e.op, self.expr(e.left), self.expr(e.right))
        if isinstance(e, ast.Not):
            return ir.ENot(self.expr(e.operand))
        if isinstance(e, ast.And):
            return ir.EAnd(tuple(self.expr(o) for o in e.operands))
        if isinstance(e, ast.Or):
            return ir.EOr(tuple(self.expr(o) for o in e.operands))
        if isinstance(e, ast.Vrf):
            return self.verify(e.situation)
        raise TypeError(e)  # pragma: no cover

    def verify(self, sit) -> ir.EVerify:
        """VRF-SITUATION (§2.3.4): the situation's relations within the world's INCERTITUDE, at run time."""
        return ir.EVerify(self.relrefs(sit), self.inc_mm, math.radians(self.inc_deg))
