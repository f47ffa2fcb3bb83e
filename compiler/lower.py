"""The lower pass: ``lower(typed_program, diags) -> ir.Program`` (docs/ir.md, thesis §3.2, §4.2–4.4).

After this pass every instruction is a sequence of IR nodes; every motion carries the solver's account
(method, residuals, degrees of freedom, the rigid motion of the mover in world coordinates) and the
poses of what moved; the static model (:mod:`.model`) has been tracked with nominal outcomes.

- REALISER-S solves its situation and moves the *repère déplaçable* (the tool frame, translated onto the
  rotation centre when the motion rotates: §4.2.1 *nv-rep-dep*) by the transform expressed in that frame;
  frame on frame, joint coordinates and frame + transformation lower as §3.2 lists them.
- SAISIR approaches at reduced speed, closes (or opens) and binds the object; LACHER opens (or closes),
  unbinds, and moves away.
- REALISER-C follows §4.3.2: TR1 solves the contact situation (it updates the model); TR2 retreats by
  2 × INCERTITUDE along the principal axis of the contact normal in the tool frame; without MAINTENIR
  the mover first goes to TR1∘TR2; then the contact primitive, with its parameters computed there.
- After control flow that leaves the mover's pose unknown, a situation that fixes all six degrees of
  freedom lowers to an absolute target, any other to a run-time Solve node.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from . import ast, contact, ir
from .check import TypedProgram
from .diagnostics import Diagnostic, Diagnostics, Label, LanguageError, Severity
from .geometry import Pose, axis_angle_to_matrix, concat, normalize
from .kinematics import initial_configuration, tool_pose
from .limits import MAX_MAGNITUDE, MIN_DIRECTION, in_range, range_message
from .model import Model, pose_fingerprint
from .nearest import Rows, quaternion
from .situations import entity_ref, geo
from .solve import Motion, Rel, Solution, relation_residual, solve
from .world import Config, Entity, Feature, Frame, Solid

FORCE = 15.0  # N: contact threshold (the thesis's values, §4.3.1 examples)
EPS = 3.0  # N: margin on the threshold
MOMENT = 0.05  # N·m: moments below this are "cancelled" (§2.4.2); 15 N 3 mm off the rotation centre
SPEED_TRANSFER, SPEED_APPROACH = 1.0, 0.2
BACK_OFF_ABOVE, BACK_OFF_MM = 2.0, 0.4  # CORRIGER first leaves a contact pressing harder than 2 N by 0.4 mm
SNAP_MAX_DEG = 10.0  # a SUIVANT translation this close to a tool axis may be sought along the axis
_ANGLE_EPS = 1e-12


class _Unknown(Exception):
    """A pose needed here is known only at run time."""

    def __init__(self, key, moving: bool):
        super().__init__(key)
        self.moving = moving


def lower(typed: TypedProgram, diags: Diagnostics, *, max_iterations: int | None = None) -> ir.Program:
    """``max_iterations``: the bound of every TANTQUE (default: the world's TANTQUE-MAX, 100)."""
    return _Lowerer(typed, diags, max_iterations).run()


class _Lowerer:
    def __init__(self, typed: TypedProgram, diags: Diagnostics, max_iterations: int | None = None):
        self.typed = typed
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
        self._silent = False  # inside the silent runs of a loop body (its fixpoint)
        self._silent_loops: dict = {}  # (loop, model, hint) -> (model, hint) after a silent run of a loop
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
            import os                      # on where the compiler runs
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

    def block(self, instructions) -> list:
        out: list = []
        for ins in instructions:
            out += self.instruction(ins)
            if self.model.tool is not None:
                self.hint = self.model.tool
        return out

    def instruction(self, ins) -> list:
        try:
            return getattr(self, "i_" + type(ins).__name__)(ins)
        except LanguageError as e:
            self.diags.items.append(e.diagnostic)
            return []
        except RecursionError:  # the innermost instruction whose nesting exhausts the stack
            self.diags.error("E017", f"{ast.KEYWORDS.get(type(ins), 'this instruction')} is nested too deeply to "
                             "lower", ins.span, help="split deeply nested expressions and loops, e.g. into "
                                                     "assignments")
            return []
        except _NotConstant as e:
            self.diags.error("E904", "a value known before the program runs is needed here", e.expr.span,
                             help="sensor readings and variables are known only at run time; CORRIGER takes "
                                  "them, transformations and contact directions do not")
            return []

    def _kw(self, ins) -> dict:
        return {"instr": ast.KEYWORDS[type(ins)], "span": ins.span}

    # == geometry of the current model =============================================================
    def _pose_of(self, key, moving: bool, hint: bool = False) -> Pose:
        if key == self.tool_key or key in self.model.attached:
            tool = None if self.model.mover_floating else self.model.tool  # floating: solve from the hint
            tool = tool or (self.hint if hint else None)
            if tool is None:
                raise _Unknown(key, True)
            if key == self.tool_key:
                return tool
            rel = self.model.attached[key]
            if rel is None:
                raise _Unknown(key, True)
            return concat(rel, tool)
        p = self.model.pose(key)
        if p is None:
            raise _Unknown(key, moving)
        return p

    def _owner(self, e: Entity):
        return e.solid.path[0] if e.solid is not None else None

    def _situation(self, sit):
        """The underlying situation of a named one."""
        while isinstance(sit, ast.SituationRef) and sit.name.key in self.typed.situations:
            sit = self.typed.situations[sit.name.key].situation
        return sit

    def _entity(self, name: ast.Name) -> Entity:
        return self.typed.entities[name.span]

    def _sides(self, sit):
        """(relation, mover's entity, other entity) for each relation of a situation."""
        sit = self._situation(sit)
        mover = self.model.mover_keys()
        for r in [sit] if isinstance(sit, ast.Relation) else sit.relations:
            left, right = self._entity(r.left), self._entity(r.right)
            if self._owner(left) not in mover and self._owner(right) in mover:
                left, right = right, left
            yield r, left, right

    def _rels(self, sit, *, hint: bool = False) -> list[Rel]:
        """The relations of a situation, mover first, in the current model (raises _Unknown)."""
        return [Rel(geo(a, "mover", self._pose_of(self._owner(a), True, hint)),
                    geo(b, "fixed", self._pose_of(self._owner(b), False, hint)), r.span.text, r.span)
                for r, a, b in self._sides(sit)]

    def _relrefs(self, sit) -> tuple:
        return tuple(ir.RelRef(r.span.text, entity_ref(a), entity_ref(b)) for r, a, b in self._sides(sit))

    def _model_after(self) -> tuple:
        return tuple((self.model.names[k], self.model.pose(k)) for k in sorted(self.model.mover_keys(),
                                                                             key=lambda k: self.model.names[k]))

    def _mover_names(self) -> tuple:
        return tuple(sorted(self.model.names[k] for k in self.model.mover_keys()))

    @staticmethod
    def _solved(sol: Solution, transform: Pose | None = None) -> ir.Solved:
        return ir.Solved(sol.motion.pose() if transform is None else transform, sol.method,
                         tuple((r.relation, r.distance, r.angle) for r in sol.residuals), sol.dof_left,
                         tuple(sol.warnings))

    # == moves =====================================================================================
    def _frame_move(self, m: Motion, kw: dict, *, solved: ir.Solved, speed: float, mode: str,
                    guards: tuple = ()) -> ir.MoveFrame:
        """The move of the repère déplaçable for a world motion ``m`` of the mover (known tool pose)."""
        tool = self.model.tool
        offset = tool.inverse().apply(m.C)
        if m.angle > _ANGLE_EPS and np.linalg.norm(offset) > 1e-9:  # §4.2.1 nv-rep-dep: the tool frame
            frame_in_tool = Pose(np.eye(3), offset)                  # translated onto the rotation centre
            frame = "nv-rep-dep"
        else:
            frame_in_tool = Pose.identity()
            frame = "robot"
        F = concat(frame_in_tool, tool)
        relative = concat(concat(F, m.pose()), F.inverse())
        self.model.move(m.pose())
        return ir.MoveFrame(frame=frame, frame_in_tool=frame_in_tool, relative=relative, mode=mode, speed=speed,
                            guards=guards, mover=self._mover_names(), solved=solved, model_after=self._model_after(),
                            **kw)

    def _reach(self, sit, ins, *, speed: float, mode: str, via=None, garde=None) -> list:
        """Move the mover so that ``sit`` holds (REALISER-S, SAISIR's approach, LACHER's move away)."""
        kw = self._kw(ins)
        sit = self._situation(sit)
        garde_sit = garde.situation if garde is not None else None
        if isinstance(sit, ast.JointCoords) or (isinstance(sit, ast.SituationRef)):
            values = tuple(v.value for v in sit.values) if isinstance(sit, ast.JointCoords) else \
                self._config(sit.name).values
            out = [self._joints(c, kw, speed) for c in self._via_configs(via)]
            out.append(self._joints(values, kw, speed))
            return out
        if isinstance(sit, ast.FrameTransform):
            return [self._frame_transform(sit, kw, speed, mode, garde_sit)]
        via_poses = tuple(p for item in via.items for p in self._via_poses(item)) if via is not None else ()
        try:
            rels = self._rels(sit)
        except _Unknown as u:
            return [self._reach_unknown(sit, u, kw, speed, mode, garde_sit)]
        sol = solve(rels)
        if not sol.ok:
            self._inconsistent(sol, sit, ins)
            return []
        target = concat(self.model.tool, sol.motion.pose())
        guards = self._guards(garde_sit, target) if garde_sit is not None else ()
        if len(rels) == 1 and rels[0].type == "frame-frame":  # §3.2: DEPLACER repère-1 A repère-2
            frames = self._frame_pair(sit)
            frame_in_tool = concat(frames[0][1], self.model.tool.inverse())
            anchor = self._anchor(sit)
            self.model.move(sol.motion.pose())
            return [ir.MoveFrame(frame=frames[0][0], frame_in_tool=frame_in_tool, target=target, mode=mode,
                                 speed=speed, via=via_poses, guards=guards, target_frame=frames[1][0],
                                 target_frame_pose=frames[1][1], mover=self._mover_names(),
                                 solved=self._solved(sol), model_after=self._model_after(), **anchor, **kw)]
        if self._fixed_keys(sit) & self.model.floating and not via_poses:
            # on a solid the run may find elsewhere: a move relative to the model's pose would not follow it
            self.hint = self.model.tool
            return [self._reach_absolute(sit, kw, speed, mode, garde_sit)]
        if via_poses:  # LM's DEPLACER r A r2 VIA …: an absolute target
            anchor = self._anchor(sit)
            self.model.move(sol.motion.pose())
            return [ir.MoveFrame(frame="robot", target=target, mode=mode, speed=speed, via=via_poses, guards=guards,
                                 relations=self._relrefs(sit), mover=self._mover_names(), solved=self._solved(sol),
                                 model_after=self._model_after(), **anchor, **kw)]
        return [self._frame_move(sol.motion, kw, solved=self._solved(sol), speed=speed, mode=mode, guards=guards)]

    def _anchor(self, sit) -> dict:
        """An absolute target on a floating solid (a CORRIGER may have corrected it, or a contact placed it
        where it was found) follows that solid's model at run time: the MoveFrame fields that say so."""
        corrected = sorted(self._fixed_keys(sit) & self.model.floating)
        if not corrected:
            return {}
        if len(corrected) > 1:
            names = ", ".join(self.model.names[k] for k in corrected)
            self.diags.error("E905", f"this target depends on several solids whose poses are known only at run "
                             f"time ({names}: corrected, or placed where a contact found them)",
                             getattr(sit, "span", None),
                             help="give the target relative to one of them")
            return {}
        pose = self.model.pose(corrected[0])
        return {} if pose is None else {"anchor": self.model.names[corrected[0]], "anchor_pose": pose}

    def _fixed_keys(self, sit) -> set:
        return {self._owner(b) for _, _, b in self._sides(sit)} - {None}

    def _frame_pair(self, sit) -> tuple:
        """((mover frame name, its pose), (fixed frame name, its pose)) of a frame-on-frame situation."""
        rel = sit if isinstance(sit, ast.Relation) else sit.relations[0]
        a, b = self._entity(rel.left), self._entity(rel.right)
        if self._owner(a) not in self.model.mover_keys():
            a, b = b, a
        return ((a.name, concat(a.pose, self._pose_of(self._owner(a), True))),
                (b.qualified, concat(b.pose, self._pose_of(self._owner(b), False))))

    def _reach_unknown(self, sit, u: _Unknown, kw, speed, mode, garde_sit):
        if u.moving:
            return self._reach_absolute(sit, kw, speed, mode, garde_sit)
        return self._reach_runtime(sit, kw, speed, mode, garde_sit)

    def _reach_absolute(self, sit, kw, speed, mode, garde_sit):
        """A situation solved from the last known pose (``hint``): an absolute target when it fixes the
        pose (anchored to a floating fixed side), otherwise a run-time solve."""
        try:
            rels = self._rels(sit, hint=True)
        except _Unknown:
            rels = None
        if rels is not None:
            sol = solve(rels)
            if sol.ok and sol.dof_left == 0:  # the situation fixes the pose: an absolute target
                target = concat(self.hint, sol.motion.pose())
                guards = self._guards(garde_sit, target) if garde_sit is not None else ()
                anchor = self._anchor(sit)
                self.model.place_tool(target)
                solved = ir.Solved(None, sol.method, tuple((r.relation, r.distance, r.angle)
                                                           for r in sol.residuals), 0, tuple(sol.warnings))
                return ir.MoveFrame(frame="robot", target=target, mode=mode, speed=speed, guards=guards,
                                    relations=self._relrefs(sit), mover=self._mover_names(), solved=solved,
                                    model_after=self._model_after(), **anchor, **kw)
        return self._reach_runtime(sit, kw, speed, mode, garde_sit)

    def _reach_runtime(self, sit, kw, speed, mode, garde_sit):
        guards = self._guards(garde_sit, self.hint) if garde_sit is not None else ()
        self.model.forget_mover()
        return ir.RuntimeSolve(relations=self._relrefs(sit), mode=mode, speed=speed, guards=guards,
                               mover=self._mover_names(), solved=ir.Solved(None, "runtime"), **kw)

    def _joints(self, values, kw, speed) -> ir.MoveJoints:
        new = tool_pose(self.robot, values)
        old = self.model.tool
        motion = None if old is None else concat(old.inverse(), new)
        self.model.place_tool(new)
        return ir.MoveJoints(values=tuple(float(v) for v in values), speed=speed, mover=self._mover_names(),
                             solved=ir.Solved(motion, "joints"), model_after=self._model_after(), **kw)

    def _config(self, name: ast.Name) -> Config:
        e = self.typed.entities.get(name.span)
        if isinstance(e, Config):
            return e
        return next(x for x in self.world.lookup(name.parts) if isinstance(x, Config))

    def _via_configs(self, via):
        if via is None:
            return []
        out = []
        for item in via.items:
            names = item.names if isinstance(item, ast.ConfigList) else \
                [item.name] if isinstance(item, ast.SituationRef) else []
            out += [self._config(n).values for n in names]
        return out

    def _via_poses(self, item) -> tuple:
        """A tool pose (world) to pass near: a configuration through forward kinematics, or where a
        situation would put the tool from the current pose."""
        if isinstance(item, ast.ConfigList):
            return tuple(tool_pose(self.robot, self._config(n).values) for n in item.names)
        sit = self._situation(item)
        if isinstance(item, ast.SituationRef) and not isinstance(sit, (ast.Relation, ast.RelationList)):
            return (tool_pose(self.robot, self._config(item.name).values),)
        if isinstance(sit, ast.JointCoords):
            return (tool_pose(self.robot, tuple(v.value for v in sit.values)),)
        tool = self.model.tool or self.hint  # after a guarded move: from the last known pose, as the target
        if isinstance(sit, ast.FrameTransform):
            motion = self._frame_motion(sit, tool)
            if motion is None:
                raise _error("E903", "this VIA point needs the pose of its frame before the program runs",
                             sit.span)
            return (concat(tool, motion),)
        try:
            rels = self._rels(sit, hint=True)
        except _Unknown:
            raise _error("E903", "this VIA point needs poses known before the program runs; they are known "
                         "only at run time here", sit.span,
                         help="pass through joint configurations (CONFIG) or frames of solids whose poses the "
                              "program knows") from None
        sol = solve(rels)
        if not sol.ok:
            raise _error("E801", "no motion satisfies every relation of this VIA situation", sit.span)
        return (concat(tool, sol.motion.pose()),)

    def _frame_transform(self, sit: ast.FrameTransform, kw, speed, mode, garde_sit) -> ir.Node:
        """(repère transformation): the frame, on the mover, moves by the transformation expressed in it
        (§3.2: LIER repère A ROBOT; DEPLACER repère DE transformation)."""
        frame: Frame = self._entity(sit.frame)
        T = self._transform(sit.transform)
        frame_in_tool = self._frame_in_tool(frame)
        motion = self._frame_motion(sit, self.model.tool)
        view = concat(self.model.tool, motion) if motion is not None else self.hint
        guards = self._guards(garde_sit, view) if garde_sit is not None else ()
        self.model.move(motion)
        return ir.MoveFrame(frame=frame.name, frame_in_tool=frame_in_tool or Pose.identity(), relative=T, mode=mode,
                            speed=speed, guards=guards, mover=self._mover_names(),
                            solved=ir.Solved(motion, "transform"), model_after=self._model_after(), **kw)

    def _frame_in_tool(self, frame: Frame) -> Pose | None:
        owner = self._owner(frame)
        rel = Pose.identity() if owner == self.tool_key else self.model.attached.get(owner)
        return None if rel is None else concat(frame.pose, rel)

    def _frame_motion(self, sit: ast.FrameTransform, tool: Pose | None) -> Pose | None:
        """The world motion of the mover that moves ``sit``'s frame by its transformation, the tool at
        ``tool`` (None: not known before the program runs)."""
        frame_in_tool = self._frame_in_tool(self._entity(sit.frame))
        if tool is None or frame_in_tool is None:
            return None
        frame2world = concat(frame_in_tool, tool)
        return concat(concat(frame2world.inverse(), self._transform(sit.transform)), frame2world)

    def _transform(self, t: ast.Transform) -> Pose:
        """A constant transformation (the checker typed it; world vectors are in the world frame)."""
        if isinstance(t, ast.Translat):
            return Pose.from_translation(self._direction(t.vector, "the direction") * self._const(t.distance))
        if isinstance(t, ast.Rot):
            return Pose(axis_angle_to_matrix(self._direction(t.vector, "the rotation axis"),
                                             math.radians(self._const(t.angle))), np.zeros(3))
        if isinstance(t, ast.Trsf):
            q = np.array([self._const(c) for c in t.quaternion])
            if float(np.linalg.norm(q)) <= MIN_DIRECTION:
                raise _error("E507", "the quaternion is zero", t.quaternion[0].span.to(t.quaternion[-1].span),
                             help="a rotation quaternion is (w x y z) with w² + x² + y² + z² = 1, e.g. (1 0 0 0)")
            return Pose.from_quaternion(q, self._const_vector(t.translation))
        out = Pose.identity()
        for item in t.items:
            out = concat(self._transform(item), out)
        return out

    def _const(self, e: ast.Expr) -> float:
        v = ir.constant(self.expr(e))
        if v is None or isinstance(v, np.ndarray):
            raise _NotConstant(e)
        return _in_range(float(v), e)

    def _const_vector(self, e: ast.Expr) -> np.ndarray:
        x = self.expr(e)
        v = ir.constant(x)
        if isinstance(x, ir.EEntityVector):
            return np.asarray(x.entity.direction, float)
        if v is None or not isinstance(v, np.ndarray):
            raise _NotConstant(e)
        return _in_range(v, e)

    def _direction(self, e: ast.Expr, what: str) -> np.ndarray:
        """A constant direction, as a unit vector (E507 for the zero vector)."""
        v = self._const_vector(e)
        n = float(np.linalg.norm(v))
        if n <= MIN_DIRECTION:
            raise _error("E507", f"{what} is the zero vector", e.span, help="give a direction, e.g. (0 0 1)")
        return v / n

    def _check_constant(self, e: ast.Expr | None, what: str | None = None) -> None:
        """When ``e`` is known before the program runs: E508 if it is out of range and, for a direction
        (``what``), E507 if it is the zero vector. Run-time expressions are the run's to check."""
        if e is None:
            return
        v = ir.constant(self.expr(e))
        if v is None:
            return
        _in_range(v, e)
        if what is not None and isinstance(v, np.ndarray) and float(np.linalg.norm(v)) <= MIN_DIRECTION:
            raise _error("E507", f"{what} is the zero vector", e.span, help="give a direction, e.g. (0 0 1)")

    def _inconsistent(self, sol: Solution, sit, ins) -> None:
        bad = [r for r in sol.residuals if not r.ok]
        self.diags.error("E801", "no motion satisfies every relation of this situation", ins.span,
                         notes=[f"{r.relation} is off by {r.distance:.3g} mm and {r.angle:.3g} rad" for r in bad])

    # == contacts (§4.3) ===========================================================================
    def _contact_frame(self, rel: Rel, tool: Pose, base: Pose | None = None) -> tuple[int, float, np.ndarray, tuple]:
        """(principal axis k, sign s, away direction (world), the contact plane (point, normal)) of a
        contact relation seen from the tool pose ``tool``: the mover leaves the contact along ``away``,
        whose principal component in the tool frame is s·e_k (§4.3.2). ``base`` is the tool pose the
        relation's mover side was computed at (default: ``tool``); a mover's normal moves with it."""
        base = tool if base is None else base
        kind = rel.type
        if kind in ("point-plane", "line-plane", "plane-plane"):
            plane = (rel.b.point, rel.b.direction)
            away = rel.b.direction
            d = tool.R.T @ away
        else:  # plane-point, plane-line: the plane is the mover's, fixed in the tool frame
            plane = (rel.a.point, rel.a.direction)
            d = base.R.T @ -rel.a.direction
            away = tool.R @ d
        k = int(np.argmax(np.abs(d)))
        return k, (1.0 if d[k] > 0 else -1.0), away, plane

    def _maintained(self, sit, tool: Pose, *, hint: bool = False) -> tuple:
        if sit is None:
            return ()
        out = []
        for rel in self._rels(sit, hint=hint):
            k, s, _, _ = self._contact_frame(rel, tool)
            out.append(ir.Maintained(rel.text, k, s * FORCE, -s * np.eye(3)[k]))
        return tuple(out)

    def _guards(self, sit, view: Pose) -> tuple:
        """Contacts to stop on, seen from ``view``, the pose the move goes to (where they would occur)."""
        base = self.model.tool or self.hint
        out = []
        try:
            rels = self._rels(sit, hint=True)
        except _Unknown:
            self.diags.error("E903", "GARDE needs the poses of its contacts before the program runs, to know which "
                             "sensor to watch; they are known only at run time here", getattr(sit, "span", None),
                             help="guard contacts with solids whose poses the program knows (not after "
                                  "RESTAURATION-BASE of a model saved by another session)")
            return ()
        for rel in rels:
            k, s, _, _ = self._contact_frame(rel, view, base)
            out.append(ir.Guard(rel.text, k, s * FORCE))
        return tuple(out)

    def i_RealiserC(self, ins: ast.RealiserC) -> list:
        """§4.3.2. The contact situation's first relation is the contact sought; each further relation
        that is itself a contact (real faces, edges or vertices, one a face) is sought after it, in turn,
        keeping the ones before; the others only place the approach (TR1). MAINTENIR's contacts are kept
        throughout. The model ends where the robot ends (:mod:`.contact`). GARDE's contacts are watched
        by every motion of the instruction (§2.3.3: they stop the motion): the first that stops one
        ends the instruction — what is left of it runs only while ``(GARDE-ACTIVE)`` is false — and the
        mover's pose is then known only at run time."""
        kw = self._kw(ins)
        relations = self._relations(ins.contact)
        sensed = [0] + [i for i, r in enumerate(relations) if i > 0 and self._is_contact(r)]
        out: list = []
        for step, index in enumerate(sensed):
            out += self._contact_step(ins, kw, index, sensed[:step], approach=step == 0)
            if step == 0 and not out:
                return []
        if ins.effort is not None and out:
            seek = out[-1].direction
            conds = tuple((ir.SENSORS.index(c.left.axis), self.expr(c.right)) for c in ins.effort.conditions)
            out.append(ir.Effort(direction=seek, conditions=conds, dis_max=2.0 * self.inc_mm, **kw))
        if ins.garde is not None and out:
            out = self._guarded(out, kw)
            if self.model.tool is not None:
                self.hint = self.model.tool
            self.model.forget_mover()
        return out

    @staticmethod
    def _guarded(nodes: list, kw: dict) -> list:
        """A guarded instruction's motions: each after the first runs only if no GARDE contact stopped
        the one before it."""
        if len(nodes) < 2:
            return nodes
        return [nodes[0], ir.Cond(clauses=((ir.ENot(ir.EGuard()), tuple(_Lowerer._guarded(nodes[1:], kw))),), **kw)]

    def _relations(self, sit) -> list:
        sit = self._situation(sit)
        return [sit] if isinstance(sit, ast.Relation) else list(sit.relations)

    def _is_contact(self, r: ast.Relation) -> bool:
        """A relation between real entities one of which is a face: a contact a primitive can make."""
        a, b = self._entity(r.left), self._entity(r.right)
        if not (isinstance(a, Feature) and isinstance(b, Feature) and a.real and b.real):
            return False
        return "FACE" in (a.kind.value, b.kind.value)

    def _contact_step(self, ins, kw, index: int, before: list, *, approach: bool) -> list:
        """One contact primitive: the contact relation ``index`` of the situation, keeping MAINTENIR's
        contacts and the relations ``before`` (sought already); with ``approach``, the approach move of
        §4.3.2 steps 3-4 when there is no contact to keep."""
        keep = ins.maintenir.situation if ins.maintenir else None
        known = True
        try:
            rels, kept = self._contact_rels(ins.contact, keep, before)
            tool0 = self.model.tool
        except _Unknown as u:
            rels = None
            if u.moving and self.hint is not None:  # from the last known pose (after control flow)
                try:
                    rels, kept = self._contact_rels(ins.contact, keep, before, hint=True)
                    tool0, known = self.hint, False
                except _Unknown:
                    rels = None
            if rels is None:
                self.diags.error("E903", "REALISER-C needs the poses of its contact before the program runs, to "
                                 "compute its parameters (§4.3.2); they are known only at run time here", ins.span,
                                 help="contact solids whose poses the program knows (not after RESTAURATION-BASE "
                                      "of a model saved by another session)")
                self.model.forget_mover()
                return []
            if approach:
                self.diags.warning("W006", "the mover's pose is known only at run time here: the contact's "
                                   "parameters are computed from its last known pose, and the contact is sought from "
                                   "where the robot is, with no approach move", ins.span,
                                   help="precede the REALISER-C with a REALISER-S that fixes the pose, or keep the "
                                        "corrections before it small")
        sol = solve(rels + kept)  # TR1: the contact situation with the contacts kept (the model's update)
        if not sol.ok:
            if kept and solve(rels).ok:
                self._incompatible(ins, rels, kept)
            else:
                self._inconsistent(sol, ins.contact, ins)
            return []
        rel = rels[index]
        maintained = tuple(self._kept_triple(r, tool0) for r in kept)
        tr1 = sol.motion
        tool1 = concat(tool0, tr1.pose())
        out = []
        # the parameters are those of the pose the primitive starts from (§4.3.2 step 5): TR1∘TR2 has
        # TR1's orientation; with contacts to keep (or an unknown pose) there is no approach, the
        # primitive starts where the tool is
        direct = bool(maintained) or not known or not approach
        garde = self._guards(ins.garde.situation, tool1) if ins.garde else ()  # TR1's orientation: the approach's
        seek, rotation = self._seek(ins, rel, tool0 if direct else tool1, tool0, direct)
        if not direct:  # §4.3.2 steps 3-4: go near the contact first, at TR1∘TR2
            tr2 = Pose.from_translation(-2.0 * self.inc_mm * (tool1.R @ seek))
            approach_move = Motion.from_pose(concat(tr1.pose(), tr2), tr1.C)
            # the approach stops early if the contact is made on the way (the fixture nearer than the model
            # says: within the uncertainty); then the primitive starts in contact
            k = int(np.argmax(np.abs(seek)))
            own = ir.Guard(rel.text, k, FORCE if seek[k] < 0 else -FORCE, garde=False)
            guards = (own,) + garde
            saved = self.model.copy()
            out.append(self._frame_move(approach_move, kw, solved=ir.Solved(approach_move.pose(), "approach"),
                                        speed=SPEED_APPROACH, mode="CARTESIEN", guards=guards))
            start = self.model.tool
            self.model = saved  # the model follows TR1, the nominal outcome of the whole instruction
            rest = concat(approach_move.pose().inverse(), tr1.pose())  # the primitive's own: TR1 ∘ (TR1∘TR2)⁻¹
        else:
            start, rest = tool0, None
        out.append(self._primitive(ins, rel, rels + kept, sol, tool0, start, seek, rotation, maintained, kw, known,
                                   rest, garde))
        return out

    def _contact_rels(self, contact, keep, before: list, *, hint: bool = False) -> tuple[list, list]:
        """(the contact situation's relations, the relations to keep: MAINTENIR's and those sought before)."""
        rels = self._rels(contact, hint=hint)
        kept = (self._rels(keep, hint=hint) if keep is not None else []) + [rels[i] for i in before]
        return rels, kept

    def _kept_triple(self, rel: Rel, tool: Pose) -> ir.Maintained:
        k, s, _, _ = self._contact_frame(rel, tool)
        return ir.Maintained(rel.text, k, s * FORCE, -s * np.eye(3)[k])

    def _incompatible(self, ins, rels: list, kept: list) -> None:
        """MAINTENIR's contacts cannot all hold once the new contact is made: the contact alone would break
        the ones it is not compatible with."""
        alone = solve(rels).motion
        broken = [r for r in kept if not relation_residual(r, alone).ok] or kept
        labels = [Label(r.span, "kept here") for r in broken if r.span is not None]
        self.diags.error("E907", "this contact cannot be made while keeping the contacts of MAINTENIR",
                         rels[0].span or ins.span, labels=labels,
                         notes=[f"making {rels[0].text} breaks {r.text}" for r in broken],
                         help="keep only the contacts the new one is compatible with, or break them first "
                              "(SUPPRIMER-C)")

    def _seek(self, ins, rel: Rel, tool1: Pose, tool0: Pose, direct: bool) -> tuple[np.ndarray, tuple | None]:
        """The direction (tool frame) the contact is sought along, and an imposed rotation (axis, point),
        seen from the pose ``tool1`` the contact is solved at (``tool0``: the pose ``rel`` was computed
        at; ``direct``: the primitive starts there, with no approach move)."""
        if ins.suivant is not None:
            d = ins.suivant.direction
            if not ast.is_rotation(d):
                self._check_constant(d.vector, "the direction")
                v = normalize(self._in_tool(d.vector, tool1))
                travel = self._travel(rel, tool0, tool1, v) if direct else 2.0 * self.inc_mm
                return self._snapped(v, travel), None
            point, vector = _axis_parts(d)
            self._check_constant(vector, "the rotation axis")
            self._check_constant(point)
            axis = normalize(self._in_tool(vector, tool1))
            return self._principal_seek(rel, tool1), (axis, self._in_tool(point, tool1, point=True))
        return self._principal_seek(rel, tool1), None

    def _snapped(self, v: np.ndarray, travel: float) -> np.ndarray:
        """A SUIVANT direction near a tool axis is sought along that axis, by the thesis's own contact
        functions (§4.3.1 take an axis), when that stays within the world's INCERTITUDE: the angle is
        within its angle, or (up to ``SNAP_MAX_DEG``) the contact is met within its distance of where
        the direction leads, ``travel`` mm away."""
        k = int(np.argmax(np.abs(v)))
        angle = math.acos(min(1.0, abs(float(v[k]))))
        if angle < _ANGLE_EPS:
            return v
        near = angle <= math.radians(self.inc_deg) + 1e-12 or \
            (angle <= math.radians(SNAP_MAX_DEG) and travel * math.sin(angle) <= self.inc_mm + 1e-12)
        return np.sign(v[k]) * np.eye(3)[k] if near else v

    def _travel(self, rel: Rel, tool0: Pose, start: Pose, seek: np.ndarray) -> float:
        """How far the mover goes along ``seek`` (tool frame) from ``start`` to make the contact ``rel``
        (computed with the tool at ``tool0``): the distance to the plane along that direction."""
        a_start = rel.a.moved(Motion.from_pose(concat(tool0.inverse(), start), np.zeros(3)))
        seek_world = start.R @ seek
        if rel.type in ("plane-point", "plane-line"):
            p_m, q_f, normal = rel.b.point, a_start.point, a_start.direction
        else:
            p_m, q_f, normal = a_start.point, rel.b.point, rel.b.direction
        dn = float(np.dot(normal, seek_world))
        return abs(float(np.dot(normal, q_f - p_m)) / dn) if abs(dn) > 1e-9 else 0.0

    def _principal_seek(self, rel: Rel, tool: Pose) -> np.ndarray:
        k, s, _, _ = self._contact_frame(rel, tool)
        return -s * np.eye(3)[k]

    def _in_tool(self, e: ast.Expr, tool_fixed: Pose, *, point: bool = False) -> np.ndarray:
        """A vector (or a point) in the tool frame. Literal vectors are in the tool frame already, like the
        sensor's readings; an entity of the mover moves with the tool, so its tool coordinates are the
        current ones; any other entity is seen from the tool pose ``tool_fixed``."""
        if isinstance(e, ast.Var) and e.name.key not in self.typed.variables:
            ent = self.typed.entities[e.name.span]
            owner = self._owner(ent)
            moving = owner in self.model.mover_keys()
            pose = self._pose_of(owner, moving, hint=True)  # a mover's entity: the same in any tool pose
            ref = (self.model.tool or self.hint) if moving else tool_fixed
            if point:
                return ref.inverse().apply(pose.apply(ent.point))
            return ref.R.T @ (pose.R @ (ent.vector if isinstance(ent, Feature) else ent.value))
        v = ir.constant(self.expr(e))
        if not isinstance(v, np.ndarray):
            raise _NotConstant(e)
        return np.asarray(v, float)

    def _primitive(self, ins, rel: Rel, rels, sol: Solution, tool0: Pose, start: Pose, seek, rotation, maintained,
                   kw, known: bool = True, rest: Pose | None = None, guards: tuple = ()):
        """The contact primitive from ``start``; ``rels`` were computed with the tool at ``tool0`` (the
        model's pose, or the last known one when ``known`` is false). ``rest`` is its nominal motion, from
        ``start`` to where TR1 leaves the mover (world)."""
        kind = {"point-plane": "point-plane", "line-plane": "line-plane", "plane-plane": "plane-plane",
                "plane-point": "point-plane", "plane-line": "line-plane"}[rel.type]
        # The mover's feature where the primitive starts.
        a_start = rel.a.moved(Motion.from_pose(concat(tool0.inverse(), start), np.zeros(3)))
        k_axis = int(np.argmax(np.abs(seek)))
        threshold = FORCE if seek[k_axis] < 0 else -FORCE  # fcorf: > 0 moves against its axis
        # §4.3.2: twice the distance to the contact ("cette valeur est doublée"), that distance counted with
        # the world's INCERTITUDE: the fixture may be that much farther, and tilted
        dis_max = 2.0 * (self._travel(rel, tool0, start, seek) + self.inc_mm)
        irot = None
        if kind == "line-plane":
            line = a_start.direction if rel.type == "line-plane" else rel.b.direction
            j = int(np.argmax(np.abs(start.R.T @ line)))
            irot = {0: 1 if j == 2 else 2, 1: 3 if j == 2 else 4, 2: 5 if j == 1 else 6}[k_axis]
        rotation_frame = np.zeros(3)
        origin = start.t
        # The turns cancel the moment about the middle of the moving feature (a real face's centroid, an
        # edge's midpoint), where the contact's pressure centres once it is made; a virtual feature has
        # no middle: the tool frame's projection onto it
        normal = a_start.direction if rel.type in ("plane-point", "plane-line") else rel.b.direction
        if rel.type in ("plane-plane", "plane-point", "plane-line"):
            pp = a_start.point
            nn = a_start.direction
            if a_start.polygon is not None:
                rotation_frame = start.inverse().apply(np.mean(a_start.polygon, axis=0))
            else:
                rotation_frame = start.inverse().apply(origin - float(np.dot(origin - pp, nn)) * nn)
        elif rel.type == "line-plane":
            if a_start.segment is not None:
                rotation_frame = start.inverse().apply(np.mean(a_start.segment, axis=0))
            else:
                along = float(np.dot(origin - a_start.point, a_start.direction))
                rotation_frame = start.inverse().apply(a_start.point + along * a_start.direction)
        rot_axis = rot_point = None
        if rotation is not None:
            rot_axis, rot_point = rotation
            angle = self._rotation_angle(rel, tool0, start, rot_axis, rot_point)
            if angle < 0:  # orient the axis so that the contact is made turning positively about it
                rot_axis, angle = -rot_axis, -angle
            dis_max = 2.0 * (angle + math.radians(self.inc_deg))
        motion = sol.motion  # with an approach move, the primitive comes back to TR1 (module contact)
        if rest is None:  # from where the tool is: along the seek direction, turning about the rotation
            if rotation is not None:  # frame, the kept contacts made again along their directions
                R = axis_angle_to_matrix(start.R @ rot_axis, angle)
                centre, dirs = start.apply(rot_point), []
            else:
                R, centre, dirs = sol.motion.R, start.apply(rotation_frame), [start.R @ seek]
            dirs = [R @ d for d in dirs + [start.R @ m.direction for m in maintained]]
            reached = contact.reached(rels, R, centre, dirs)
            if reached is None:
                self.diags.warning("W007", "the contact primitive's moves cannot reach the pose that satisfies this "
                                   "situation: the model takes the nearest pose", ins.span,
                                   help="seek the contact along a direction that can reach it (SUIVANT), or keep "
                                        "fewer contacts")
            else:
                motion = reached
            rest = motion.pose()
        oblique = rotation is None and contact.oblique(start.R @ seek, normal)
        if known:
            self.model.move(motion.pose())
            solved = ir.Solved(rest, sol.method, tuple((r.relation, r.distance, r.angle) for r in sol.residuals),
                               sol.dof_left, tuple(sol.warnings))
            if oblique:  # where the contact is found decides where the mover ends: known at run time; the
                self.hint = self.model.tool  # model keeps the nominal outcome, and what is solved from it
                self.model.mover_floating = True  # becomes an absolute target or a run-time solve
        else:  # where the contact leaves the mover is known only if the contact situation fixes it
            if sol.dof_left == 0:
                self.model.place_tool(concat(tool0, motion.pose()))
            elif self.model.mover_floating:  # a nominal pose, still floating
                self.model.move(motion.pose())
            solved = ir.Solved(None, sol.method, tuple((r.relation, r.distance, r.angle) for r in sol.residuals),
                               sol.dof_left, tuple(sol.warnings))
        node = ir.Contact(kind=kind, direction=seek, axis=k_axis, sensor=k_axis, threshold=threshold,
                          dis_max=dis_max, eps=EPS, irot=irot, rotation_frame=rotation_frame, rotation=rot_axis,
                          rotation_point=rot_point, moment_limit=MOMENT, maintained=maintained,
                          suivant=ins.suivant is not None, guards=guards, mover=self._mover_names(), solved=solved,
                          model_after=self._model_after() if self.model.tool is not None else None, **kw)
        return node

    def _rotation_angle(self, rel: Rel, tool0: Pose, start: Pose, axis_tool, point_tool) -> float:
        """The signed angle (radians, within ±90°) about an imposed axis, from ``start``, that makes the
        contact; the smallest one when several do.

        In closed form: turned by θ about a fixed axis, every row of the relation (compiler/nearest.py)
        is affine in (sin θ, cos θ), g(θ) = A₀ + sin θ A₁ + cos θ A₂ (three evaluations give A₀, A₁, A₂),
        so |g|² is a trigonometric polynomial of degree 2 whose stationary points are the roots of a
        quartic in e^{iθ}; they, 0 and ±90° are the candidates, the relation's residual picks one."""
        axis_w, point_w = start.R @ axis_tool, start.apply(point_tool)
        a0 = rel.a.moved(Motion.from_pose(concat(tool0.inverse(), start), np.zeros(3)))
        moved = replace(rel, a=a0)
        rows = Rows([moved])
        arm = np.array(rows.c) - point_w

        def g(theta: float) -> np.ndarray:  # the rows turned by θ about the axis (v: the centre's motion)
            R = axis_angle_to_matrix(axis_w, theta)
            return rows.eval(quaternion(R), tuple(R @ arm - arm))[0][:, 6]

        def err(theta: float) -> float:
            r = relation_residual(moved, Motion(axis_angle_to_matrix(axis_w, theta), point_w, np.zeros(3)))
            return r.distance + r.angle * 100.0

        g0, g1, g2 = g(0.0), g(math.pi / 2), g(math.pi)
        A0, A2 = (g0 + g2) / 2.0, (g0 - g2) / 2.0
        A1 = g1 - A0
        # |g|² = k + p1 sin θ + p2 cos θ + p3 cos 2θ + p4 sin 2θ
        p1, p2 = 2.0 * float(A0 @ A1), 2.0 * float(A0 @ A2)
        p3, p4 = (float(A2 @ A2) - float(A1 @ A1)) / 2.0, float(A1 @ A2)
        candidates = [0.0, -math.pi / 2, math.pi / 2]
        coefficients = [p4 + 1j * p3, (p1 + 1j * p2) / 2.0, 0.0, (p1 - 1j * p2) / 2.0, p4 - 1j * p3]
        if max(abs(p1), abs(p2), abs(p3), abs(p4)) > 1e-300:
            for z in np.roots(coefficients):
                theta = math.atan2(z.imag, z.real)
                for _ in range(3):  # Newton on the derivative, to the last digits
                    s1, c1, s2, c2 = math.sin(theta), math.cos(theta), math.sin(2 * theta), math.cos(2 * theta)
                    d1 = p1 * c1 - p2 * s1 - 2.0 * p3 * s2 + 2.0 * p4 * c2
                    d2 = -p1 * s1 - p2 * c1 - 4.0 * p3 * c2 - 4.0 * p4 * s2
                    if d2 == 0.0:
                        break
                    theta -= d1 / d2
                theta = math.remainder(theta, 2.0 * math.pi)
                if abs(theta) <= math.pi / 2:
                    candidates.append(theta)
        scored = [(err(t), abs(t), t) for t in candidates]
        best = min(e for e, _, _ in scored)
        return min((a, t) for e, a, t in scored if e <= best + 1e-9)[1]

    def i_SupprimerC(self, ins: ast.SupprimerC) -> list:
        kw = self._kw(ins)
        keep = ins.maintenir.situation if ins.maintenir else None
        tool = self.model.tool
        try:
            rels = self._rels(ins.contact)
            maintained = self._maintained(keep, tool)
        except _Unknown as u:
            rels = None
            if u.moving and self.hint is not None:  # the away direction from the last known pose
                try:
                    rels = self._rels(ins.contact, hint=True)
                    maintained = self._maintained(keep, self.hint, hint=True)
                    tool = self.hint
                except _Unknown:
                    rels = None
            if rels is None:
                self.diags.error("E903", "SUPPRIMER-C needs the poses of its contact before the program runs, to "
                                 "know which way to move away", ins.span,
                                 help="give the direction: (SUIVANT (x y z)), in the tool frame")
                self.model.forget_mover()
                return []
        if ins.suivant is not None and not ast.is_rotation(ins.suivant.direction):
            away = normalize(self._in_tool(ins.suivant.direction.vector, tool))
        else:
            away = -self._principal_seek(rels[0], tool)
        distance = 2.0 * self.inc_mm
        motion = None
        if self.model.tool is not None:
            motion = Pose.from_translation(tool.R @ away * distance)
            self.model.move(motion)
        return [ir.BreakContact(direction=away, distance=distance, maintained=maintained, eps=EPS,
                                mover=self._mover_names(),
                                solved=ir.Solved(motion, "retreat"),
                                model_after=self._model_after() if motion is not None else None, **kw)]

    # == the other instructions ====================================================================
    def i_RealiserS(self, ins: ast.RealiserS) -> list:
        out = self._reach(ins.situation, ins, speed=SPEED_TRANSFER, mode="LIBRE", via=ins.via, garde=ins.garde)
        if ins.garde is not None and out and self.model.tool is not None:
            # a guard stops the move wherever its contact is made: after it the mover's pose is known
            # only at run time (what follows solves from the target, and lowers to absolute targets)
            self.hint = self.model.tool
            self.model.forget_mover()
            out[-1] = replace(out[-1], model_after=None)
        return out

    def i_Saisir(self, ins: ast.Saisir) -> list:
        kw = self._kw(ins)
        out = self._reach(ins.situation, ins, speed=SPEED_APPROACH, mode="CARTESIEN")
        obj: Solid = self.typed.grasped[ins.span]
        out.append(ir.Gripper(action=ins.gripper_action, **kw))
        self.model.grasp(obj.path[0])
        out.append(ir.Bind(obj=obj.name, to=self.tool_name, **kw))
        return out

    def i_Lacher(self, ins: ast.Lacher) -> list:
        kw = self._kw(ins)
        out = [ir.Gripper(action=ins.gripper_action, **kw)]
        key = self.model.release(hint=self.hint)  # an unknown pose: released where it was last known
        if key is not None:
            out.append(ir.Unbind(obj=self.model.names[key], from_=self.tool_name, **kw))
        return out + self._reach(ins.situation, ins, speed=SPEED_TRANSFER, mode="LIBRE")

    def i_Corriger(self, ins: ast.Corriger) -> list:
        """A small move along a direction by an amplitude (mm), or about an axis by an amplitude (degrees),
        in the tool frame. Named entities become tool-frame constants when the pose is known; sensor
        readings and variables stay run-time expressions, and the model then forgets the mover's pose."""
        kw = self._kw(ins)
        d = ins.suivant.direction
        rotation = ast.is_rotation(d)
        point, vector = _axis_parts(d) if rotation else (None, d.vector)
        self._check_constant(vector, "the rotation axis" if rotation else "the direction")
        self._check_constant(point)
        self._check_constant(ins.amplitude.value)
        tool = self.model.tool
        direction = self._runtime_or_tool(vector, tool)
        where = self._runtime_or_tool(point, tool, point=True) if point is not None else None
        amplitude = self.expr(ins.amplitude.value)
        v, a = ir.constant(direction), ir.constant(amplitude)
        c = ir.constant(where) if where is not None else np.zeros(3)
        motion = None
        known = (tool is not None and isinstance(v, np.ndarray) and a is not None and not isinstance(a, np.ndarray)
                 and isinstance(c, np.ndarray) and float(np.linalg.norm(v)) > 1e-12)
        if known and not rotation:
            motion = Pose.from_translation(tool.R @ normalize(v) * float(a))
        elif known:  # AMPLITUDE of a rotation is in radians (thesis §2.3.4, Annexe B)
            R = axis_angle_to_matrix(tool.R @ normalize(v), float(a))
            centre = tool.apply(c)
            motion = Pose(R, centre - R @ centre)
        sit = self._situation(ins.situation)
        fixed = sorted({self._owner(b) for _, _, b in self._sides(sit)} - {None})
        if motion is None:
            self.model.forget_mover()
        else:
            self.model.move(motion)
            for k in fixed:  # the fixed side was found where the mover's motion says (§2.1)
                if self.model.poses.get(k) is not None:
                    self.model.poses[k] = concat(self.model.poses[k], motion)
        self.model.floating = self.model.floating | frozenset(fixed)
        return [ir.Correct(direction=direction, amplitude=amplitude, rotation=rotation, point=where,
                           relations=self._relrefs(sit), corrects=tuple(self.model.names[k] for k in fixed),
                           back_off_above=BACK_OFF_ABOVE, back_off_mm=BACK_OFF_MM, mover=self._mover_names(),
                           solved=ir.Solved(motion, "correction"),
                           model_after=self._model_after() if motion is not None else None, **kw)]

    def _runtime_or_tool(self, e: ast.Expr, tool: Pose | None, *, point: bool = False) -> ir.Expr:
        """``e`` as a tool-frame constant when it can be computed now, else as a run-time expression (a
        named entity's point is always a constant: from the last known pose if need be)."""
        if point and isinstance(e, ast.Var) and e.name.key not in self.typed.variables:
            try:
                return _vec(self._in_tool(e, tool or self.hint, point=True))
            except _Unknown:
                raise _error("E903", f"the point of `{e.name.text}` is needed before the program runs; its "
                             "pose is known only at run time here", e.span) from None
        if tool is not None:
            try:
                return _vec(self._in_tool(e, tool, point=point))
            except (_NotConstant, _Unknown):
                pass
        return self.expr(e)

    def i_VrfStatement(self, ins: ast.VrfStatement) -> list:
        return [ir.Verify(test=self._verify(ins.situation), **self._kw(ins))]

    def i_Assembler(self, ins: ast.Assembler) -> list:
        kw = self._kw(ins)
        solids = [self._entity(n) for n in ins.objects]
        self.model.assemble([s.path[0] for s in solids])
        return [ir.Bind(obj=s.name, to=solids[0].name, **kw) for s in solids[1:]]

    def i_InitGeo(self, ins) -> list:
        return []

    def i_FinGeo(self, ins) -> list:
        self.model.flush_all()
        return [ir.WriteHistory(entries=tuple(self.model.history), **self._kw(ins))]

    def i_SauvegardeBase(self, ins) -> list:
        path = ins.path.value if ins.path else None
        self.model.saves[path] = self.model.copy()
        return [ir.Save(path=path, **self._kw(ins))]

    def i_RestaurationBase(self, ins) -> list:
        path = ins.path.value if ins.path else None
        saved = self.model.saves.get(path)
        if saved is not None:  # the solids, links and history as saved; the robot stays where it is
            tool, saves = self.model.tool, self.model.saves
            self.model = saved.copy()
            self.model.tool, self.model.saves = tool, saves
        else:  # a model written outside this program: read at run time (FIXE solids cannot have moved)
            for k in list(self.model.poses):
                if k not in self.fixed:
                    self.model.poses[k] = None
            self.model.forget_mover()
        return [ir.Restore(path=path, **self._kw(ins))]

    def i_SituationDef(self, ins) -> list:
        return []

    def i_Assign(self, ins: ast.Assign) -> list:
        return [ir.Assign(var=ins.target.key, value=self.expr(ins.value), **self._kw(ins))]

    def i_TantQue(self, ins: ast.TantQue) -> list:
        """The model at the loop head is a fixpoint of "run the body once more", computed by silent runs
        of the body; the body is then lowered once from it. A loop met inside another's silent run does
        not iterate to its own fixpoint: one silent run of its body, joined with its entry, stands for
        it (the outer iteration runs it again until nothing changes). So each loop runs its body a
        bounded number of times per run of the loop around it, not that many times per level."""
        entry = self.model.copy()
        if self._silent:  # memoised: the fixpoint runs around it meet the same states again and again
            # (the last known pose matters only while the pose is unknown)
            key = (id(ins), entry.fingerprint(), pose_fingerprint(self.hint) if entry.tool is None else None)
            known = self._silent_loops.get(key)
            if known is None:
                self.block(ins.body)
                known = self._silent_loops[key] = (entry.join(self.model), self.hint)
            self.model, self.hint = known[0].copy(), known[1]
            return []
        for _ in range(16):
            self.model = entry.copy()
            with _quiet(self):
                self.block(ins.body)
            joined = entry.join(self.model)
            if joined.same(entry):
                break
            entry = joined
        self.model = entry.copy()
        body = self.block(ins.body)
        self.model = entry.join(self.model)
        self._after_loop(ins.condition)
        return [ir.While(condition=self.expr(ins.condition), body=tuple(body), max_iterations=self.max_iterations,
                         **self._kw(ins))]

    def _after_loop(self, condition) -> None:
        """A loop `TANTQUE (NON (VRF-SITUATION s))` ends where ``s`` holds: when ``s`` fixes the mover's
        pose, that is where the mover is."""
        if not (isinstance(condition, ast.Not) and isinstance(condition.operand, ast.Vrf)) or \
                self.model.tool is not None:
            return
        sit = self._situation(condition.operand.situation)
        if not isinstance(sit, (ast.Relation, ast.RelationList)):
            return
        try:
            rels = self._rels(sit, hint=True)
        except _Unknown:
            return
        sol = solve(rels)
        if sol.ok and sol.dof_left == 0:
            self.model.place_tool(concat(self.hint, sol.motion.pose()))

    def i_Cond(self, ins: ast.Cond) -> list:
        start = self.model.copy()
        clauses = []
        result = None
        exhaustive = False
        for clause in ins.clauses:
            self.model = start.copy()
            body = self.block(clause.body)
            result = self.model if result is None else result.join(self.model)
            exhaustive = clause.test is None or isinstance(clause.test, ast.TrueLit)
            clauses.append((None if clause.test is None else self.expr(clause.test), tuple(body)))
            if exhaustive:
                break
        self.model = result if exhaustive else (start if result is None else result.join(start))
        return [ir.Cond(clauses=tuple(clauses), **self._kw(ins))]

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
            return ir.EBin(e.op, self.expr(e.left), self.expr(e.right))
        if isinstance(e, ast.Compare):
            return ir.ECmp(e.op, self.expr(e.left), self.expr(e.right))
        if isinstance(e, ast.Not):
            return ir.ENot(self.expr(e.operand))
        if isinstance(e, ast.And):
            return ir.EAnd(tuple(self.expr(o) for o in e.operands))
        if isinstance(e, ast.Or):
            return ir.EOr(tuple(self.expr(o) for o in e.operands))
        if isinstance(e, ast.Vrf):
            return self._verify(e.situation)
        raise TypeError(e)  # pragma: no cover

    def _verify(self, sit) -> ir.EVerify:
        return ir.EVerify(self._relrefs(sit), self.inc_mm, math.radians(self.inc_deg))


def _axis_parts(d) -> tuple[ast.Expr, ast.Expr]:
    """(point, direction) of a rotation's axis: ``((P) (V))``, ``(MAKE-AXE :PT p :VECT v)``, or a named
    axis, edge or line, which is both (:meth:`_Lowerer._in_tool` takes its point or its direction)."""
    if isinstance(d, ast.DirAxis):
        return d.point, d.vector
    if isinstance(d.axis, ast.MakeAxe):
        return d.axis.point, d.axis.vector
    return d.axis, d.axis


def _error(code: str, message: str, span, **kw) -> LanguageError:
    return LanguageError(Diagnostic(Severity.ERROR, code, message, span, help=kw.get("help")))


def _in_range(v, e: ast.Expr):
    """``v``, the value of ``e``, when finite and at most MAX_MAGNITUDE (else E508 at ``e``)."""
    if not in_range(v):
        raise _error("E508", range_message(v), e.span,
                     help=f"numbers are finite and at most {MAX_MAGNITUDE:g} in magnitude, computed ones too")
    return v


def _vec(v) -> ir.EVec:
    return ir.EVec(*(ir.ENum(float(c)) for c in np.asarray(v, float)))


class _NotConstant(Exception):
    def __init__(self, e):
        super().__init__("not constant")
        self.expr = e


class _quiet:
    """Lower without keeping diagnostics (the fixpoint runs of a loop body)."""

    def __init__(self, lowerer: _Lowerer):
        self.lowerer = lowerer

    def __enter__(self):
        self.saved = self.lowerer.diags, self.lowerer._silent
        self.lowerer.diags, self.lowerer._silent = Diagnostics(), True

    def __exit__(self, *exc):
        self.lowerer.diags, self.lowerer._silent = self.saved
        return False

