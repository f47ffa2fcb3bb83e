"""The simulator: executes a lowered program (:mod:`lmobj.compiler.ir`) in PyBullet.

``run(program, world, options) -> Report`` builds the cell (:mod:`.sim`) with the non-robot solids at
their *true* poses (the model's, displaced by ``options.uncertainty`` with ``options.seed``), then runs
every node. What holds while it runs:

- The run-time model (thesis §2.1) is a :class:`lmobj.compiler.model.Model`: the tool's pose is the
  *measured* one after every motion, so the held object's model follows the robot (its grasp is the
  model's, taken at LIER); solids that do not move keep their model pose, except that CORRIGER moves
  the model of the corrected situation's fixed side with the correction (the sensor found it there).
  VRF-SITUATION, run-time solves and the history are computed on it.
- Transfers (MoveFrame, MoveJoints) follow toppra-timed joint paths (:mod:`.motion`); a guarded move
  (GARDE) and every fine motion go in small steps, each followed by ``SETTLE`` physics steps and a
  reading of the wrist sensor.
- Contact primitives follow thesis §4.3.1 (:mod:`.primitives`). A failure raises :class:`RunFailure`
  with the instruction's span; the report is complete up to it.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from lmobj.compiler import ir
from lmobj.compiler.geometry import Pose, axis_angle_to_matrix, concat, normalize
from lmobj.compiler.model import Model

from .arm import Arm, Unreachable
from .motion import ACCELERATION, joint_path, pose_steps, slerp_poses, time_path
from .sim import TIME_STEP, SimWorld

SETTLE = 5  # physics steps after each fine step (10 ms)
FINE_STEP_MM = 0.2  # guarded moves (0.2 mm per 10 ms: 20 mm/s)
FINE_STEP_DEG = 0.5
GRIPPER_STEPS = 150  # 0.3 s to open or close
FORCE_LIMIT = 250.0  # N
BREAK_FORCE = 2.0  # N: CORRIGER first backs off a contact pressing harder than this


@dataclass
class Options:
    uncertainty: tuple[float, float] = (0.0, 0.0)  # mm, degrees
    seed: int = 0
    noise: float = 0.0  # N (and N·m / 10): standard deviation of the sensor noise
    acceleration: float = ACCELERATION
    gui: bool = False
    displace: tuple = ()  # (solid, (dx, dy, dz) mm): move a solid's true pose on top of the uncertainty


class OptionError(ValueError):
    """An option names something the world does not have (``--displace nowhere=…``)."""


class RunFailure(Exception):
    """A primitive failed (thesis §4.4: the program stops); ``node`` is the IR node that failed."""

    def __init__(self, message: str, node: ir.Node | None):
        super().__init__(message)
        self.message, self.node = message, node
        self.recorded = False  # the failing node's report entry says so already


@dataclass
class InstrRecord:
    line: int | None
    instr: str
    node: str
    outcome: str = "ok"
    duration_s: float = 0.0
    peak_force: float = 0.0
    detail: dict = field(default_factory=dict)


@dataclass
class Report:
    program: str
    status: str = "ok"
    failure: dict | None = None
    instructions: list = field(default_factory=list)
    model_final: dict = field(default_factory=dict)
    true_final: dict = field(default_factory=dict)
    true_start: dict = field(default_factory=dict)
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    history: list = field(default_factory=list)
    trace: list = field(default_factory=list)  # (sim time, line, Fx … Mz) per control step

    def to_json(self, *, with_trace: bool = False) -> dict:
        out = {"format": "lmobj-run/1", "program": self.program, "status": self.status, "failure": self.failure,
               "sim_time_s": round(self.sim_time_s, 6), "wall_time_s": round(self.wall_time_s, 3),
               "instructions": [{"line": r.line, "instr": r.instr, "node": r.node, "outcome": r.outcome,
                                 "duration_s": round(r.duration_s, 6), "peak_force": round(r.peak_force, 6),
                                 **({"detail": r.detail} if r.detail else {})} for r in self.instructions],
               "model_final": self.model_final, "true_final": self.true_final, "true_start": self.true_start,
               "history": self.history}
        if with_trace:
            out["trace"] = self.trace
        return out


def pose_json(p: Pose | None) -> dict | None:
    if p is None:
        return None
    return {"position": [round(float(v), 6) for v in p.t], "quaternion": [round(float(v), 8) for v in p.quaternion()]}


def displaced(pose: Pose, rng: np.random.Generator, pos_mm: float, ang_deg: float) -> Pose:
    """``pose`` moved by at most ``pos_mm`` in the horizontal plane and turned by at most ``ang_deg``
    about the vertical through its origin (solids stand on their supports: their uncertainty is in the
    support's plane)."""
    phi = rng.uniform(0.0, 2.0 * math.pi)
    r = rng.uniform(0.0, pos_mm)
    angle = math.radians(rng.uniform(-ang_deg, ang_deg))
    R = axis_angle_to_matrix([0.0, 0.0, 1.0], angle)
    return Pose(R @ pose.R, pose.t + np.array([r * math.cos(phi), r * math.sin(phi), 0.0]))


class Executor:
    def __init__(self, program: ir.Program, world, client: int, options: Options, *, model_dir=None,
                 recorder=None):
        from lmobj.compiler.kinematics import initial_configuration

        self.program, self.world, self.options = program, world, options
        self.model_dir = model_dir
        self.recorder = recorder  # runtime.record.Recorder or None: start, step, begin, end, finish
        self.rng = np.random.default_rng(options.seed)
        self.tool_name = program.tool
        names = {name.lower(): name for name, _, _ in program.solids}
        nominal = {name: pose for name, pose, _ in program.solids}
        pos_mm, ang_deg = options.uncertainty
        self.true_start = {name: (displaced(pose, self.rng, pos_mm, ang_deg) if (pos_mm or ang_deg) else pose)
                           for name, pose in nominal.items() if name != self.tool_name}
        for name, d in options.displace:
            if name not in self.true_start:
                raise OptionError(f"no solid `{name}` to displace (solids: {', '.join(sorted(self.true_start))})")
            p0 = self.true_start[name]
            self.true_start[name] = Pose(p0.R, p0.t + np.asarray(d, float))
        self.sim = SimWorld(world, client, self.true_start)
        self.arm = Arm(world.robot)
        q0 = self.arm.from_program(initial_configuration(world))
        self.sim.reset_joints(q0)
        self.q_cmd = q0
        self.tool_cmd = self.arm.fk(q0)
        self.model = Model(self.tool_name.lower(), names,
                           {k: nominal[n] for k, n in names.items() if n != self.tool_name}, self.measured_tool())
        self.vars: dict[str, object] = {}
        self.corrections: set[str] = set()  # solids whose model CORRIGER has corrected
        self.report = Report(program.name, true_start={n: pose_json(p) for n, p in self.true_start.items()})
        self.record: InstrRecord | None = None
        self.current: ir.Node | None = None
        self.wrench = np.zeros(6)
        self.sim.step(50)  # let the solids settle on their supports
        if recorder is not None:
            recorder.start(self)
        self.sense()

    def failure(self, message: str) -> RunFailure:
        return RunFailure(message, self.current)

    # -- sensing and servoing ----------------------------------------------------------------------
    def measured_tool(self) -> Pose:
        return concat(self.world.robot.tcp2link, self.sim.link_pose())

    def sense(self) -> np.ndarray:
        """One control step's reading: the wrench on the mover (plus noise), logged; the model follows
        the measured tool; a force above ``FORCE_LIMIT`` stops the program (the wrist protects itself)."""
        tool = self.measured_tool()
        self.model.place_tool(tool)
        w = self.sim.wrench(tool)
        if self.options.noise:
            w = w + self.rng.normal(0.0, self.options.noise, 6) * np.array([1, 1, 1, 0.1, 0.1, 0.1])
        self.wrench = w
        force = float(np.linalg.norm(w[:3]))
        rec = self.record
        if rec is not None:
            rec.peak_force = max(rec.peak_force, force)
        self.report.trace.append((round(self.sim.time, 6), rec.line if rec else None,
                                  *[round(float(v), 6) for v in w]))
        if self.recorder is not None:
            self.recorder.step(self)
        if force > FORCE_LIMIT:
            raise RunFailure(f"the wrist sensor read {force:.0f} N, above the {FORCE_LIMIT:.0f} N limit "
                             "(an unexpected collision?)", self.current)
        return w

    def servo(self, tool_target: Pose) -> np.ndarray:
        """Command the tool to ``tool_target`` (a small step), let it settle for one control step, sense."""
        try:
            q = self.arm.ik(tool_target, self.q_cmd)
        except Unreachable as e:
            raise RunFailure(str(e), self.current) from None
        self.q_cmd, self.tool_cmd = q, tool_target
        self.sim.command(q)
        self.sim.step(SETTLE)
        return self.sense()

    def transfer(self, targets: list[Pose] | None, mode: str, speed: float, q_goal=None) -> None:
        """A timed move through ``targets`` (tool poses; the last is the goal), or to joints ``q_goal``;
        the sensor is read every control step (``SETTLE`` physics steps) on the way."""
        if q_goal is not None:
            waypoints = [self.q_cmd, q_goal]
        else:
            try:
                waypoints = joint_path(self.arm, self.q_cmd, self.tool_cmd, targets, mode)
            except Unreachable as e:
                raise RunFailure(str(e), self.current) from None
        v = self.arm.velocity * speed
        a = np.full(self.arm.dof, self.options.acceleration * speed)
        qs, qds = time_path(waypoints, v, a, TIME_STEP)
        for i, (q, qd) in enumerate(zip(qs, qds), start=1):
            self.sim.command(q, qd)
            self.sim.step(1)
            if i % SETTLE == 0:
                self.sense()
        self.q_cmd = np.asarray(waypoints[-1], float)
        self.tool_cmd = targets[-1] if q_goal is None else self.arm.fk(self.q_cmd)
        self.sim.command(self.q_cmd)
        for _ in range(2):  # let it come to rest
            self.sim.step(SETTLE)
            self.sense()

    def fine_path(self, target: Pose, stop=None, step_mm: float = FINE_STEP_MM, step_deg: float = FINE_STEP_DEG):
        """Go to ``target`` in small steps; ``stop(wrench)`` true ends the move early (returns True)."""
        n = pose_steps(self.tool_cmd, target, step_mm, step_deg)
        for pose in slerp_poses(self.tool_cmd, target, n):
            w = self.servo(pose)
            if stop is not None and stop(w):
                return True
        return False

    # -- running -------------------------------------------------------------------------------------
    def run(self) -> Report:
        from . import primitives

        self.primitives = primitives
        started = time.perf_counter()
        self.current = None
        try:
            self.block(self.program.body)
        except RunFailure as f:
            self.report.status = "failed"
            node = f.node
            line = col = None
            if node is not None and node.span is not None:
                line, col = node.span.file.line_col(node.span.start)
            self.report.failure = {"message": f.message, "line": line, "column": col,
                                   "instr": node.instr if node is not None else None,
                                   "file": node.span.file.name if node is not None and node.span else None}
            if not f.recorded and node is not None:  # a TANTQUE over its bound: the loop's own entry
                rec = InstrRecord(node.line, node.instr, type(node).__name__, outcome="failed")
                self.report.instructions.append(rec)
                if self.recorder is not None:
                    self.recorder.begin(self, node, rec)
                    self.recorder.end(self, rec, node, f.message)
        self.sim.step(100)  # what was released settles
        self.model.place_tool(self.measured_tool())
        self.report.sim_time_s = self.sim.time
        self.report.wall_time_s = time.perf_counter() - started
        self.report.model_final = {n: pose_json(self.model.pose(k)) for k, n in sorted(self.model.names.items())}
        self.report.true_final = {n: pose_json(self.sim.solid_pose(n)) for n in sorted(self.sim.bodies)}
        self.report.true_final[self.tool_name] = pose_json(self.measured_tool())
        self.model.flush_all()
        self.report.history = list(self.model.history)
        if self.recorder is not None:
            self.recorder.finish(self, self.report)
        return self.report

    def block(self, nodes) -> None:
        for n in nodes:
            self.node(n)

    def node(self, n: ir.Node) -> None:
        if isinstance(n, ir.While):
            self.current = n
            for _ in range(n.max_iterations):
                if not self.truth(n.condition):
                    return
                self.block(n.body)
            if self.truth(n.condition):
                raise RunFailure(f"TANTQUE still true after {n.max_iterations} iterations", n)
            return
        if isinstance(n, ir.Cond):
            self.current = n
            for test, body in n.clauses:
                if test is None or self.truth(test):
                    self.block(body)
                    return
            return
        self.current = n
        rec = InstrRecord(n.line, n.instr, type(n).__name__)
        self.record = rec
        self.report.instructions.append(rec)
        t0 = self.sim.time
        if self.recorder is not None:
            self.recorder.begin(self, n, rec)
        failure = None
        try:
            getattr(self, "x_" + type(n).__name__)(n)
        except RunFailure as f:
            rec.outcome, f.recorded, failure = "failed", True, f.message
            raise
        finally:
            rec.duration_s = self.sim.time - t0
            if self.recorder is not None:
                self.recorder.end(self, rec, n, failure)

    # -- values --------------------------------------------------------------------------------------
    def value(self, e: ir.Expr):
        if isinstance(e, ir.ENum):
            return e.value
        if isinstance(e, ir.EVar):
            if e.name not in self.vars:
                raise RunFailure(f"variable `{e.name}` has no value", self.current)
            return self.vars[e.name]
        if isinstance(e, ir.ESensor):
            return float(self.wrench[e.index])
        if isinstance(e, ir.ETrue):
            return True
        if isinstance(e, ir.EBin):
            out = ir.arith(e.op, self.value(e.left), self.value(e.right))
            if out is None:
                raise RunFailure("division by zero", self.current)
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
            v = ref.direction if ref.direction is not None else ref.point
            return self.measured_tool().R.T @ (owner.R @ np.asarray(v, float))
        raise TypeError(e)  # pragma: no cover

    def truth(self, e: ir.Expr) -> bool:
        return bool(self.value(e))

    def rels(self, refs) -> list:
        """The run-time model's relations (mover side first) of RelRefs."""
        from lmobj.compiler.solve import Geo, Rel

        out = []
        for r in refs:
            geos = []
            for ref, side in ((r.a, "mover"), (r.b, "fixed")):
                owner = self.model.pose(ref.solid.lower()) if ref.solid else Pose.identity()
                if owner is None:
                    raise RunFailure(f"the pose of {ref.solid} is unknown", self.current)
                rot = None
                if ref.kind == "frame":
                    rot = owner.R @ Pose.from_quaternion(ref.quaternion).R
                geos.append(Geo(ref.name, ref.kind, ref.real, side, owner.apply(ref.point),
                                None if ref.direction is None else owner.R @ ref.direction, rotation=rot))
            out.append(Rel(geos[0], geos[1], r.text))
        return out

    def verify(self, e: ir.EVerify) -> bool:
        from lmobj.compiler.solve import relation_residual

        res = [relation_residual(r) for r in self.rels(e.relations)]
        ok = all(r.distance <= e.tol_mm and r.angle <= e.tol_rad for r in res)
        if self.record is not None:
            self.record.detail.setdefault("verify", []).append(
                {"relations": [r.relation for r in res], "value": ok,
                 "residuals": [[round(r.distance, 4), round(r.angle, 6)] for r in res]})
        return ok

    # -- nodes ---------------------------------------------------------------------------------------
    def _resolve(self, refs) -> Pose:
        """The tool's target for a situation solved on the run-time model."""
        from lmobj.compiler.solve import solve

        sol = solve(self.rels(refs))
        if not sol.ok:
            raise RunFailure("the situation has no solution on the run-time model: " + (sol.failure or ""),
                             self.current)
        return concat(self.model.tool, sol.motion.pose())

    def x_MoveFrame(self, n: ir.MoveFrame) -> None:
        resolved = bool(n.relations) and self._corrected(n.relations)
        if resolved:
            target = self._resolve(n.relations)
        elif n.target is not None:
            target = n.target
        else:  # LM's rep * t: the repère déplaçable moves by ``relative`` expressed in itself
            F = concat(n.frame_in_tool, self.tool_cmd)
            target = concat(n.frame_in_tool.inverse(), concat(n.relative, F))
        if self.recorder is not None and (resolved or n.model_after is None):  # not the compiler's target
            self.recorder.target(self, target)
        self._go(n, list(n.via) + [target], n.mode, n.speed, n.guards)

    def _go(self, n, targets, mode, speed, guards) -> None:
        if guards:
            # GARDE watches for a contact made during the move: a guard whose contact is already made
            # when the move starts is armed once its reading has fallen back below the threshold
            # (docs/runtime.md: why not also when the reading grows beyond its start)
            armed = {id(g): not self.primitives.passed(self.wrench[g.sensor], g.threshold) for g in guards}

            def stop(w):
                fired = False
                for g in guards:
                    past = self.primitives.passed(w[g.sensor], g.threshold)
                    fired = fired or (past and armed[id(g)])
                    armed[id(g)] = armed[id(g)] or not past
                return fired
            for target in targets:
                if self.fine_path(target, stop):
                    self.record.outcome = "guard"
                    self.record.detail["guard"] = [g.text for g in guards
                                                   if self.primitives.passed(self.wrench[g.sensor], g.threshold)]
                    return
            return
        self.transfer(targets, mode, speed)

    def _corrected(self, refs) -> bool:
        return any(r.b.solid is not None and r.b.solid in self.corrections for r in refs)

    def x_MoveJoints(self, n: ir.MoveJoints) -> None:
        self.transfer(None, "LIBRE", n.speed, q_goal=self.arm.from_program(n.values))

    def x_RuntimeSolve(self, n: ir.RuntimeSolve) -> None:
        target = self._resolve(n.relations)
        if self.recorder is not None:
            self.recorder.target(self, target)
        self._go(n, [target], n.mode, n.speed, n.guards)

    def x_Gripper(self, n: ir.Gripper) -> None:
        self.sim.fingers(n.action == "FERMER")
        for _ in range(GRIPPER_STEPS // SETTLE):
            self.sim.step(SETTLE)
            self.sense()

    def x_Bind(self, n: ir.Bind) -> None:
        if n.to == self.tool_name:
            self.sim.attach(n.obj, None)
            self.model.grasp(n.obj.lower())
        else:
            self.sim.attach(n.obj, n.to)
            self.model.assemble([n.to.lower(), n.obj.lower()])

    def x_Unbind(self, n: ir.Unbind) -> None:
        self.sim.detach(n.obj)
        if n.from_ == self.tool_name:
            self.model.release()

    def x_Contact(self, n: ir.Contact) -> None:
        self.primitives.contact(self, n)

    def x_Effort(self, n: ir.Effort) -> None:
        self.primitives.effort(self, n)

    def x_BreakContact(self, n: ir.BreakContact) -> None:
        """SUPPRIMER-C: move away along the direction; the contacts to keep are then made again (§4.3.1)."""
        from lmobj.compiler.lower import EPS

        d = self.tool_cmd.R @ np.asarray(n.direction, float) * n.distance
        self.fine_path(Pose(self.tool_cmd.R, self.tool_cmd.t + d), step_mm=0.1)
        for m in n.maintained:
            self.primitives.remake(self, m.direction, m.sensor, m.threshold, EPS, n.distance + 2.0,
                                   f"{n.instr}, keeping {m.text}")

    def x_Correct(self, n: ir.Correct) -> None:
        direction = np.asarray(self.value(n.direction), float)
        amplitude = float(self.value(n.amplitude))
        if float(np.linalg.norm(direction)) < 1e-9 or amplitude == 0:
            self.record.outcome = "no-move"
            self.record.detail["direction"] = direction.tolist()
            return
        force = self.wrench[:3]
        if float(np.linalg.norm(force)) > BREAK_FORCE:  # §4.3.1: break the contact lightly before moving,
            tool = self.tool_cmd                          # back along the force it exerts
            away = tool.R @ normalize(force) * self.primitives.BREAK_MM
            self.fine_path(Pose(tool.R, tool.t + away), step_mm=0.1)
        before = self.measured_tool()
        d = normalize(direction)
        tool = self.tool_cmd
        if n.rotation:
            point = np.asarray(self.value(n.point), float) if n.point is not None else np.zeros(3)
            R = axis_angle_to_matrix(tool.R @ d, math.radians(amplitude))
            c = tool.apply(point)
            target = Pose(R @ tool.R, R @ (tool.t - c) + c)
        else:
            target = Pose(tool.R, tool.t + tool.R @ d * amplitude)
        self.fine_path(target, step_mm=0.1)
        motion = concat(before.inverse(), self.measured_tool())  # world displacement of the mover
        self.record.detail.update({"direction_tool": [round(float(v), 6) for v in d], "amplitude": amplitude})
        for r in n.relations:  # the fixed side is where the sensor found it (module docstring)
            if r.b.solid is not None:
                key = r.b.solid.lower()
                pose = self.model.poses.get(key)
                if pose is not None:
                    self.model.poses[key] = concat(pose, motion)
                    self.corrections.add(r.b.solid)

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
            saved = load(self.model_dir / n.path, self.model)
        if saved is None:
            where = f" and there is no file {self.model_dir / n.path}" if n.path and self.model_dir else ""
            raise RunFailure(f"no saved model `{n.path}`: this run did not save it{where}", n)
        tool, saves = self.model.tool, self.model.saves
        self.model = saved.copy()
        self.model.tool, self.model.saves = tool, saves

    def x_WriteHistory(self, n: ir.WriteHistory) -> None:
        self.model.flush_all()
        self.report.history = list(self.model.history)


def format_history(entries) -> str:
    return "; model-update history (measured)\n" + "".join(e + "\n" for e in entries)


