"""The IR executor: runs a lowered program (:mod:`lmobj.compiler.ir`) on the simulated controller
(:mod:`.controller`).

``Executor(program, world, client, options).run() -> Report``. What holds while it runs:

- The run-time model (thesis §2.1) is a :class:`lmobj.compiler.model.Model`: the tool's pose is the
  *measured* one at every reading, so the held object's model follows the robot (its grasp is the
  model's, taken at LIER); solids that do not move keep their model pose, except those a ``Correct``
  node names (``corrects``): their model moves with the correction (the sensor found them there),
  and those a ``Contact`` places once made (``places``): they move by the mover's measured motion over
  the contact against the ``nominal`` one (§4.3.2 step 1: what the contact found).
  VRF-SITUATION, run-time solves and the history are computed on it; an absolute target ``anchor``-ed
  to a solid follows that solid's model.
- Every node is one or a few of the controller's instructions, the same the LM program of the node
  runs (:mod:`lmobj.targets.lm` writes them, :mod:`.lm_exec` runs them): transfers, guarded moves,
  fine moves, the contact functions of §4.3.1 (:mod:`.primitives`), the gripper, welds.
- A failure raises :class:`RunFailure` with the node; the report is complete up to it.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import numpy as np

from lmobj.compiler import ir
from lmobj.compiler.geometry import Pose, axis_angle_to_matrix, concat, normalize
from lmobj.compiler.model import Model

from . import primitives
from .controller import (SPEED_FINE, Controller, GuardStop, InstrRecord, Options, OptionError, Report,  # noqa: F401
                         RunFailure, displaced, pose_json, signal_name)

__all__ = ["Executor", "Options", "OptionError", "Report", "RunFailure", "InstrRecord", "pose_json", "displaced",
           "format_history", "contact_spec"]


def contact_spec(n: ir.Contact) -> primitives.ContactSpec:
    """The contact function a Contact node stands for (the same as its LM call, docs/lm.md)."""
    turn_axes: tuple[int, ...]
    if n.kind == "line-plane":
        assert n.irot is not None  # ir.verify: a line-plane contact has its irot
        turn_axes = (primitives.IROT[n.irot][1],)
    elif n.kind == "plane-plane":
        k = n.axis if n.axis is not None else int(np.argmax(np.abs(n.direction)))
        turn_axes = tuple(i for i in range(3) if i != k)
    else:
        turn_axes = ()
    rotation = None if n.rotation is None else (np.asarray(n.rotation, float), np.asarray(n.rotation_point, float))
    kept = tuple(primitives.Kept(m.sensor, m.threshold, np.asarray(m.direction, float), m.text,
                                 None if m.normal is None else np.asarray(m.normal, float)) for m in n.maintained)
    locked = tuple(np.asarray(v, float) for m in n.maintained for v in m.locked)
    return primitives.ContactSpec(np.asarray(n.direction, float), n.sensor, n.threshold, n.eps, n.dis_max,
                                  turn_axes, np.asarray(n.rotation_frame, float), n.moment_limit, rotation, kept,
                                  n.instr, None if n.normal is None else np.asarray(n.normal, float), locked)


class Executor:
    def __init__(self, program: ir.Program, world, client: int, options: Options, *, model_dir=None,
                 recorder=None):
        self.program, self.world, self.options = program, world, options
        self.model_dir = model_dir
        self.ctl = ctl = Controller(world, client, options, recorder=recorder, program_name=program.name)
        self.tool_name = program.tool
        names = {name.lower(): name for name, _, _ in program.solids}
        nominal = {name: pose for name, pose, _ in program.solids}
        self.model = Model(self.tool_name.lower(), names,
                           {k: nominal[n] for k, n in names.items() if n != self.tool_name}, ctl.measured_tool())
        ctl.listeners.append(lambda tool: self.model.place_tool(tool))
        self.vars: dict[str, object] = {}
        self.guard_active = False  # (GARDE-ACTIVE)
        self.contact_start: Pose | None = None  # where the last approach of a contact started (x_MoveFrame)
        from lmobj.compiler.ir import feature_names

        ctl.start(feature_names(program) if recorder is not None else ())

    # -- what the tests and the recorder look at ---------------------------------------------------------
    @property
    def report(self) -> Report:
        return self.ctl.report

    @property
    def sim(self):
        return self.ctl.sim

    @property
    def wrench(self) -> np.ndarray:
        return self.ctl.wrench

    @property
    def tool_cmd(self) -> Pose:
        return self.ctl.tool_cmd

    def servo(self, pose: Pose) -> np.ndarray:
        return self.ctl.servo(pose)

    def failure(self, message: str) -> RunFailure:
        return self.ctl.failure(message)

    # -- running -------------------------------------------------------------------------------------
    def run(self) -> Report:
        started = time.perf_counter()
        self.ctl.current = None
        try:
            try:
                self.block(self.program.body)
            except RunFailure as f:
                self.ctl.fail(f)
            self.ctl.settle()
            return self.ctl.finish(self._model_final(), list(self.model.history), started)
        except KeyboardInterrupt as e:  # SIGINT or SIGTERM (lmobj.compiler.command.interruptible)
            # any KeyboardInterrupt (a plain one from Ctrl-C too) takes the attribute; lmobj run reads it with getattr
            e.report = self.ctl.interrupt(  # type: ignore[attr-defined]
                signal_name(e), self._model_final(), list(self.model.history), started)
            raise

    def _model_final(self) -> dict:
        self.model.flush_all()
        return {n: pose_json(self.model.pose(k)) for k, n in sorted(self.model.names.items())}

    def block(self, nodes) -> None:
        for n in nodes:
            self.node(n)

    def node(self, n: ir.Node) -> None:
        if isinstance(n, ir.While):
            self.ctl.current = n
            for _ in range(n.max_iterations):
                if not self.truth(n.condition):
                    return
                self.block(n.body)
            if self.truth(n.condition):
                raise RunFailure(f"TANTQUE still true after {n.max_iterations} iterations", n)
            return
        if isinstance(n, ir.Cond):
            self.ctl.current = n
            for test, body in n.clauses:
                if test is None or self.truth(test):
                    self.block(body)
                    return
            return
        text = _source_text(n)
        rec = self.ctl.begin(n.line, n.instr, type(n).__name__, n, text=text, threshold=self._threshold(n),
                             ghosts=self._ghosts(n))
        self.record = rec
        failure = None
        try:
            _HANDLERS[type(n)](self, n)
        except RunFailure as f:
            rec.outcome, f.recorded, failure = "failed", True, f.message
            raise
        except KeyboardInterrupt:
            rec.outcome = "interrupted"
            raise
        finally:
            self.ctl.end(rec, text, failure)

    def _threshold(self, n: ir.Node):
        """The threshold the recording plots with the node's forces: (sensor, value) or None."""
        if isinstance(n, ir.Contact):
            return n.sensor, n.threshold
        if isinstance(n, ir.MoveFrame) and n.guards:
            return n.guards[0].sensor, n.guards[0].threshold
        if isinstance(n, ir.Effort) and n.conditions:
            return n.conditions[0][0], float(self.value(n.conditions[0][1]))
        return None

    def _ghosts(self, n: ir.Node) -> dict:
        """The compiler's target of a motion: where it leaves the tool and what moves with it."""
        if isinstance(n, ir.Motion) and n.model_after:
            return dict(n.model_after)
        return {}

    def _runtime_target(self, tool2world: Pose) -> None:
        """A target known only at run time: the ghost of the tool there, and of what it carries (with the
        model's grasp)."""
        ghosts = {self.tool_name: tool2world}
        for key, obj2tool in self.model.attached.items():
            if obj2tool is not None:
                ghosts[self.model.names[key]] = concat(obj2tool, tool2world)
        self.ctl.ghost(ghosts)

    # -- values --------------------------------------------------------------------------------------
    def value(self, e: ir.Expr):
        if isinstance(e, ir.ENum):
            return e.value
        if isinstance(e, ir.EVar):
            if e.name not in self.vars:
                raise RunFailure(f"variable `{e.name}` has no value", self.ctl.current)
            return self.vars[e.name]
        if isinstance(e, ir.ESensor):
            return float(self.ctl.wrench[e.index])
        if isinstance(e, ir.ETrue):
            return True
        if isinstance(e, ir.EGuard):
            return self.guard_active
        if isinstance(e, ir.EBin):
            out = ir.arith(e.op, self.value(e.left), self.value(e.right))
            if out is None:
                raise RunFailure("division by zero", self.ctl.current)
            return out
        if isinstance(e, ir.ECmp):
            a, b = self.value(e.left), self.value(e.right)
            return {"<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b, "=": a == b}[e.op]
        if isinstance(e, ir.ENot):
            return not self.truth(e.operand)
        if isinstance(e, ir.EAnd):
            return all(self.truth(o) for o in e.operands)
        if isinstance(e, ir.EOr):
            return any(self.truth(o) for o in e.operands)
        if isinstance(e, ir.EVec):
            return np.array([float(self.value(c)) for c in (e.x, e.y, e.z)])
        if isinstance(e, ir.EVerify):
            return self.verify(e)
        if isinstance(e, ir.EEntityVector):
            ref = e.entity
            owner = self.model.pose(ref.solid.lower()) if ref.solid else Pose.identity()
            if owner is None:  # as rels() says it
                raise RunFailure(f"the pose of {ref.solid} is unknown", self.ctl.current)
            v = ref.direction if ref.direction is not None else ref.point
            return self.ctl.measured_tool().R.T @ (owner.R @ np.asarray(v, float))
        raise TypeError(e)  # pragma: no cover

    def truth(self, e: ir.Expr) -> bool:
        return bool(self.value(e))

    def rels(self, refs) -> list:
        """The run-time model's relations (mover side first) of RelRefs (compiler/situations.py, as the
        compiler builds them)."""
        from lmobj.compiler.situations import relations_of_refs

        def pose_of(solid):
            owner = self.model.pose(solid.lower()) if solid else Pose.identity()
            if owner is None:
                raise RunFailure(f"the pose of {solid} is unknown", self.ctl.current)
            return owner
        return relations_of_refs(refs, pose_of)

    def verify(self, e: ir.EVerify) -> bool:
        from lmobj.compiler.situations import relation_residual

        res = [relation_residual(r) for r in self.rels(e.relations)]
        ok = all(r.distance <= e.tol_mm and r.angle <= e.tol_rad for r in res)
        rec = self.ctl.record
        if rec is not None:
            rec.detail.setdefault("verify", []).append(
                {"relations": [r.relation for r in res], "value": ok,
                 "residuals": [[round(r.distance, 4), round(r.angle, 6)] for r in res]})
        return ok

    # -- nodes ---------------------------------------------------------------------------------------
    def _resolve(self, refs) -> Pose:
        """The tool's target for a situation solved on the run-time model."""
        from lmobj.compiler.situations import solve

        sol = solve(self.rels(refs))
        if not sol.ok:
            raise RunFailure("the situation has no solution on the run-time model: " + (sol.failure or ""),
                             self.ctl.current)
        assert self.model.tool is not None  # the run-time model's: placed after every move
        return concat(self.model.tool, sol.motion.pose())

    def x_MoveFrame(self, n: ir.MoveFrame) -> None:
        ctl = self.ctl
        if n.contact_start:  # a contact's approach: the contact's motion is counted from here
            self.contact_start = ctl.measured_tool()
        if n.target is not None:
            target = n.target
            if n.anchor is not None:  # where the anchor's model is now, not where it was (a correction)
                now = self.model.pose(n.anchor.lower())
                if now is None:
                    raise RunFailure(f"the pose of {n.anchor} is unknown", n)
                assert n.anchor_pose is not None  # ir.verify: an anchored MoveFrame has the anchor's pose
                target = concat(concat(n.target, n.anchor_pose.inverse()), now)
        else:  # LM's rep * t: the repère déplaçable moves by ``relative`` expressed in itself
            assert n.relative is not None  # ir.verify: a relative transform or a target
            F = concat(n.frame_in_tool, ctl.tool_cmd)
            target = concat(n.frame_in_tool.inverse(), concat(n.relative, F))
        if n.anchor is not None or n.model_after is None:  # not the compiler's target
            self._runtime_target(target)
        self._go(list(n.via) + [target], n.mode, n.speed, n.guards)

    def _go(self, targets, mode, speed, guards) -> None:
        if guards:
            self._stopped(guards, self.ctl.guarded(targets, [(g.sensor, g.threshold) for g in guards]))
            return
        self.ctl.move(targets, mode, speed)

    def _stopped(self, guards, fired: list[int] | None) -> None:
        """A motion watching ``guards`` ended, stopped by the guards ``fired`` (None: it was not).
        ``(GARDE-ACTIVE)`` follows the motions that watch a GARDE contact: true when one of them stopped
        it (the instruction's own guard, an approach meeting its contact early, does not count)."""
        if fired is not None:
            self.record.outcome = "guard"
            self.record.detail["guard"] = [guards[i].text for i in fired]
        if any(g.garde for g in guards):
            self.guard_active = fired is not None and any(guards[i].garde for i in fired)

    def x_MoveJoints(self, n: ir.MoveJoints) -> None:
        self.ctl.move_joints(n.values, n.speed)

    def x_RuntimeSolve(self, n: ir.RuntimeSolve) -> None:
        target = self._resolve(n.relations)
        self._runtime_target(target)
        self._go([target], n.mode, n.speed, n.guards)

    def x_Gripper(self, n: ir.Gripper) -> None:
        self.ctl.gripper(n.action == "FERMER")

    def x_Bind(self, n: ir.Bind) -> None:
        if n.to == self.tool_name:
            self.ctl.attach(n.obj, None)
            self.model.grasp(n.obj.lower())
        else:
            self.ctl.attach(n.obj, n.to)
            self.model.assemble([n.to.lower(), n.obj.lower()])

    def x_Unbind(self, n: ir.Unbind) -> None:
        self.ctl.detach(n.obj)
        if n.from_ == self.tool_name:
            self.model.release()

    def x_Contact(self, n: ir.Contact) -> None:
        """The contact primitive; under GARDE its guards are watched at every step and stop it. A contact
        made moves the model of what it ``places`` by the motion it found beyond its ``nominal`` one."""
        start = self.contact_start if n.approach and self.contact_start is not None else self.ctl.measured_tool()
        try:
            with self.ctl.watching([(g.sensor, g.threshold) for g in n.guards]):
                self.record.detail.update(primitives.contact(self.ctl, contact_spec(n)))
        except GuardStop as stop:
            self._stopped(n.guards, stop.fired)
            return
        self._stopped(n.guards, None)
        if n.places:  # §4.3.2: the contact is made; its fixed side is where the mover found it
            assert n.nominal is not None  # ir.verify
            found = concat(n.nominal.inverse(), concat(start.inverse(), self.ctl.measured_tool()))
            for name in n.places:
                key = name.lower()
                if self.model.poses.get(key) is not None:
                    self.model.poses[key] = concat(self.model.poses[key], found)

    def x_Effort(self, n: ir.Effort) -> None:
        conditions = [(s, float(self.value(v))) for s, v in n.conditions]
        self.record.detail.update(primitives.effort(self.ctl, n.direction, conditions, n.dis_max))

    def x_BreakContact(self, n: ir.BreakContact) -> None:
        """SUPPRIMER-C: move away along the direction; the contacts to keep are then made again (§4.3.1)."""
        kept = [primitives.Kept(m.sensor, m.threshold, np.asarray(m.direction, float), m.text) for m in n.maintained]
        primitives.break_contact(self.ctl, n.direction, n.distance, kept, n.eps, n.instr)

    def x_Correct(self, n: ir.Correct) -> None:
        ctl = self.ctl
        direction = np.asarray(self.value(n.direction), float)
        amplitude = float(self.value(n.amplitude))
        if float(np.linalg.norm(direction)) == 0 or amplitude == 0:
            self.record.outcome = "no-move"
            self.record.detail["direction"] = direction.tolist()
            return
        force = ctl.wrench[:3]
        if float(np.linalg.norm(force)) > n.back_off_above:  # §4.3.1: break the contact lightly before
            tool = ctl.tool_cmd                               # moving, back along the force it exerts
            away = tool.R @ normalize(force) * n.back_off_mm
            ctl.move([Pose(tool.R, tool.t + away)], "CARTESIEN", SPEED_FINE)
        before = ctl.measured_tool()
        d = normalize(direction)
        tool = ctl.tool_cmd
        if n.rotation:
            point = np.asarray(self.value(n.point), float) if n.point is not None else np.zeros(3)
            R = axis_angle_to_matrix(tool.R @ d, amplitude)  # radians
            c = tool.apply(point)
            target = Pose(R @ tool.R, R @ (tool.t - c) + c)
        else:
            target = Pose(tool.R, tool.t + tool.R @ d * amplitude)
        ctl.move([target], "CARTESIEN", SPEED_FINE)
        motion = concat(before.inverse(), ctl.measured_tool())  # world displacement of the mover
        self.record.detail.update({"direction_tool": [round(float(v), 6) for v in d], "amplitude": amplitude})
        for name in n.corrects:  # the fixed side is where the sensor found it (module docstring)
            key = name.lower()
            pose = self.model.poses.get(key)
            if pose is not None:
                self.model.poses[key] = concat(pose, motion)

    def x_Verify(self, n: ir.Verify) -> None:
        self.record.outcome = "true" if self.verify(n.test) else "false"

    def x_Assign(self, n: ir.Assign) -> None:
        self.vars[n.var] = self.value(n.value)

    def x_Save(self, n: ir.Save) -> None:
        from .modelfile import save

        self.model.saves[n.path] = self.model.copy()
        if n.path is not None and self.model_dir is not None:
            save(self.model_dir / n.path, self.model)

    def x_Restore(self, n: ir.Restore) -> None:
        from .modelfile import load

        saved = self.model.saves.get(n.path)
        if saved is None and n.path is not None and self.model_dir is not None:
            try:
                saved = load(self.model_dir / n.path, self.model)
            except ValueError as e:
                raise RunFailure(str(e), n) from None
        if saved is None:
            where = f" and there is no file {self.model_dir / n.path}" if n.path and self.model_dir else ""
            raise RunFailure(f"no saved model `{n.path}`: this run did not save it{where}", n)
        tool, saves = self.model.tool, self.model.saves
        self.model = saved.copy()
        self.model.tool, self.model.saves = tool, saves

    def x_WriteHistory(self, n: ir.WriteHistory) -> None:
        self.model.flush_all()
        self.ctl.report.history = list(self.model.history)


#: the handler of every node type that is not control flow (tests/test_dispatch.py checks it is complete)
#: (each takes its own node type: Any, as the table's values must all fit one type)
_HANDLERS: dict[type[ir.Node], Callable[[Executor, Any], None]] = {
    ir.MoveFrame: Executor.x_MoveFrame, ir.MoveJoints: Executor.x_MoveJoints,
    ir.RuntimeSolve: Executor.x_RuntimeSolve, ir.Gripper: Executor.x_Gripper, ir.Bind: Executor.x_Bind,
    ir.Unbind: Executor.x_Unbind, ir.Contact: Executor.x_Contact, ir.Effort: Executor.x_Effort,
    ir.BreakContact: Executor.x_BreakContact, ir.Correct: Executor.x_Correct, ir.Verify: Executor.x_Verify,
    ir.Assign: Executor.x_Assign, ir.Save: Executor.x_Save, ir.Restore: Executor.x_Restore,
    ir.WriteHistory: Executor.x_WriteHistory}


def _source_text(node: ir.Node) -> str:
    """The instruction as written, its first line without a comment ("…" when it goes on)."""
    if node.span is None:
        return node.instr
    lines = node.span.text.splitlines()
    first = lines[0].split(";")[0].rstrip()
    return first + (" …" if len(lines) > 1 else "")


def format_history(entries) -> str:
    return "; model-update history (measured)\n" + "".join(e + "\n" for e in entries)
