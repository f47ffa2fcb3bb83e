"""The simulated robot controller: what a program — the IR (:mod:`.executor`) or an LM text
(:mod:`.lm_exec`) — commands, and the only thing that touches the cell.

``Controller(world, client, options)`` builds the cell (:mod:`.sim`) with the non-robot solids at their
*true* poses (the world's, displaced by ``options.uncertainty`` with ``options.seed``, see
:func:`true_poses`) and puts the arm in its start configuration. It offers the controller's
instructions, the same for both programs:

- :meth:`Controller.move` — ``DEPLACER``: a transfer timed by toppra through VIA poses (LIBRE: joint
  interpolation, CARTESIEN: the straight line), or, at fine speed (``VITESSE ≤ SPEED_FINE``) in
  CARTESIEN mode, small servo steps of ``FINE_MOVE_MM`` (thesis §2.3.3: fine motions at minimal speed);
  :meth:`Controller.move_joints` — ``DEPLACER-AXES``;
- :meth:`Controller.guarded` — a guarded move (``dplgarde``): servo steps of ``FINE_STEP_MM`` until a
  watched sensor passes its threshold; :meth:`Controller.watching` — the same guards watched during a
  contact primitive's servo steps (GARDE on REALISER-C): :class:`GuardStop` ends the primitive;
- :meth:`Controller.gripper`, :meth:`Controller.attach`, :meth:`Controller.detach` — the fingers and the
  rigid grasp (thesis §4.1.1) or assembly welds;
- :meth:`Controller.sense` — one control step's wrist reading (``SETTLE`` physics steps, 10 ms), read
  after every servo step and every 10 ms of a transfer; the contact primitives (:mod:`.primitives`) are
  built on :meth:`Controller.servo` and it.

A force above ``FORCE_LIMIT`` on the wrist, an unreachable target or a failed primitive raises
:class:`RunFailure`; the :class:`Report` (per-instruction records, the force trace, final poses) is the
controller's, complete up to the failure.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lmobj.compiler.geometry import (Pose, axis_angle_to_matrix, concat, matrix_to_quaternion, pose_to_json,
                                     quaternion_to_matrix)
from lmobj.compiler.ir import SPEED_FINE  # a Cartesian move this slow or slower is a fine motion
from lmobj.compiler.tolerances import JOINT_SLACK, ZERO

from .arm import Arm, Unreachable
from .motion import ACCELERATION, joint_path, pose_steps, slerp_poses, time_path
from .sim import TIME_STEP, SimWorld
from .summary import pose_error

SETTLE = 5  # physics steps after each servo step: one control step of 10 ms
FINE_STEP_MM = 0.2  # guarded moves (0.2 mm per 10 ms: 20 mm/s)
FINE_STEP_DEG = 0.5
FINE_MOVE_MM = 0.1  # fine-speed Cartesian moves (CORRIGER, SUPPRIMER-C, backing off a contact)
GRIPPER_STEPS = 150  # 0.3 s to open or close
FORCE_LIMIT = 250.0  # N
COLLISION_MARGIN = 3.0  # N: a transfer's force must grow by more than this past its start to be a collision
ARRIVAL_MM, ARRIVAL_DEG = 0.5, 0.5  # a transfer ends this close to its target at least (or INCERTITUDE)
SETPOINT_DECIMALS = 6, 10  # the resolution of a Cartesian setpoint: 1e-6 mm, 1e-10 per quaternion component


def setpoint(pose: Pose) -> Pose:
    """``pose`` as the controller takes it: its position rounded to 1 nm and its orientation's unit
    quaternion to 10 decimals (about 2e-10 rad). A program computes a target by its own chain of
    products (the LM by its expressions, the IR executor by its model), and two chains that are equal
    in exact arithmetic differ in the last bits; a contact is chaotic enough that the bits show in the
    end (a goujon loop: 0.3 mm after a few corrections). Rounded, equal targets are the same setpoint,
    as on a controller whose setpoints have a finite resolution (docs/runtime.md)."""
    t = np.round(np.asarray(pose.t, float), SETPOINT_DECIMALS[0]) + 0.0
    q = np.round(matrix_to_quaternion(pose.R), SETPOINT_DECIMALS[1])
    return Pose(quaternion_to_matrix(q), t)


@dataclass
class Options:
    uncertainty: tuple[float, float] = (0.0, 0.0)  # mm, degrees
    seed: int = 0
    noise: float = 0.0  # N (and N·m / 10): standard deviation of the sensor noise
    acceleration: float = ACCELERATION
    gui: bool = False
    displace: tuple = ()  # (solid, (dx, dy, dz) mm): move a solid's true pose on top of the uncertainty
    grasp_error: tuple[float, float] = (0.0, 0.0)  # mm, degrees: the part off in the gripper at each grasp


class OptionError(ValueError):
    """An option names something the world does not have (``--displace nowhere=…``)."""


class RunFailure(Exception):
    """The program stops (thesis §4.4): a primitive failed, a target was out of reach, the wrist was
    overloaded. ``where`` is what was running: an IR node or an LM statement (anything with ``span``)."""

    def __init__(self, message: str, where=None):
        super().__init__(message)
        self.message, self.where = message, where
        self.recorded = False  # the failing instruction's report entry says so already

    @property
    def node(self):
        return self.where


class GuardStop(Exception):
    """A guard watched during a contact primitive (:meth:`Controller.watching`) passed its threshold: the
    primitive stops there. ``fired``: the indices of the guards past their thresholds."""

    def __init__(self, fired: list[int]):
        super().__init__(f"guards {fired} passed")
        self.fired = fired


class ContactFailure(RunFailure):
    """A contact function did not make its contact (thesis §4.3.1: within dis-max, or its moment did
    not vanish). The IR stops the program; an LM contact function returns 0 instead."""


@dataclass
class InstrRecord:
    line: int | None
    instr: str
    node: str
    outcome: str = "ok"
    duration_s: float = 0.0
    peak_force: float = 0.0
    detail: dict = field(default_factory=dict)
    source_line: int | None = None  # the LM-OBJ line an LM statement comes from, when known
    column: int | None = None  # where the instruction (IR) or statement (LM) starts on ``line``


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
    input: str = "lmo"  # what ran: lmo (compiled now), ir (an IR file) or lm (an LM file)
    interrupted: dict | None = None  # status "interrupted": the signal, and where (Controller.interrupt)

    def to_json(self, *, with_trace: bool = False) -> dict:
        def entry(r: InstrRecord) -> dict:
            out: dict[str, Any] = {"line": r.line, "instr": r.instr, "node": r.node, "outcome": r.outcome,
                   "duration_s": round(r.duration_s, 6), "peak_force": round(r.peak_force, 6)}
            if r.source_line is not None:
                out["source_line"] = r.source_line
            if r.detail:
                out["detail"] = r.detail
            return out

        out = {"format": "lmobj-run/1", "program": self.program, "input": self.input, "status": self.status,
               "failure": self.failure, "sim_time_s": round(self.sim_time_s, 6),
               "wall_time_s": round(self.wall_time_s, 3),
               "instructions": [entry(r) for r in self.instructions],
               "model_final": self.model_final, "true_final": self.true_final, "true_start": self.true_start,
               "history": self.history}
        if self.interrupted is not None:
            out["interrupted"] = self.interrupted
        if with_trace:
            out["trace"] = self.trace
        return out


def signal_name(e: KeyboardInterrupt) -> str:
    """SIGINT or SIGTERM: the signal that interrupted a run."""
    import signal

    from lmobj.compiler.command import signal_of

    return signal.Signals(signal_of(e)).name


def pose_json(p: Pose | None) -> dict | None:
    """A pose in a run report: 1e-6 mm, 8 decimals of the quaternion."""
    return pose_to_json(p, (6, 8))


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / float(np.linalg.norm(v))


def displaced(pose: Pose, rng: np.random.Generator, pos_mm: float, ang_deg: float) -> Pose:
    """``pose`` in all six degrees of freedom: moved by a length uniform in [0, ``pos_mm``] along a
    direction uniform on the sphere (x, y and z), and turned by an angle uniform in [−``ang_deg``,
    ``ang_deg``] about an axis uniform on the sphere through its origin. A movable part is then raised
    where that would put it lower than the model does (into its support) and settles on its support
    before the program starts (:func:`true_poses`)."""
    d, r = _unit(rng), rng.uniform(0.0, pos_mm)
    axis, angle = _unit(rng), math.radians(rng.uniform(-ang_deg, ang_deg))
    return Pose(axis_angle_to_matrix(axis, angle) @ pose.R, pose.t + r * d)


def grasp_shift(rng: np.random.Generator, pos_mm: float, ang_deg: float) -> Pose:
    """A grasp error, in the tool frame: the part slid in the gripper by a length uniform in [0,
    ``pos_mm``] in a uniform direction of the tool's x-y plane and turned by an angle uniform in
    [−``ang_deg``, ``ang_deg``] about the tool's z (between the fingers: not into the part's support)."""
    phi, r = rng.uniform(0.0, 2.0 * math.pi), rng.uniform(0.0, pos_mm)
    angle = math.radians(rng.uniform(-ang_deg, ang_deg))
    return Pose(axis_angle_to_matrix([0.0, 0.0, 1.0], angle), np.array([r * math.cos(phi), r * math.sin(phi), 0.0]))


def true_poses(world, options: Options, rng: np.random.Generator) -> dict[str, Pose]:
    """Where the non-robot solids really are: the world's poses, displaced (in the world's order, so
    that a seed always gives the same cell), then moved by ``options.displace``."""
    pos_mm, ang_deg = options.uncertainty
    tool = world.robot.tool
    out = {s.name: (displaced(s.pose, rng, pos_mm, ang_deg) if (pos_mm or ang_deg) else s.pose)
           for s in world.solids if s is not tool}
    for s in world.solids:  # a movable part is never put into its support: at most as low as the model says
        if s is not tool and not s.is_fixed and out[s.name] is not s.pose:
            lift = _lowest(s, s.pose) - _lowest(s, out[s.name])
            if lift > 0:
                out[s.name] = Pose(out[s.name].R, out[s.name].t + np.array([0.0, 0.0, lift]))
    for name, d in options.displace:
        if name not in out:
            raise OptionError(f"no solid `{name}` to displace (solids: {', '.join(sorted(out))})")
        p0 = out[name]
        out[name] = Pose(p0.R, p0.t + np.asarray(d, float))
    return out


def _lowest(solid, pose: Pose) -> float:
    """The lowest z (mm) of ``solid``'s components placed at ``pose`` (+inf when it has none)."""
    from lmobj.compiler.convex import component_piece

    low = math.inf
    for c in solid.components:
        piece = component_piece(c)
        if piece is not None:
            R, t = pose.R @ c.pose.R, pose.R @ c.pose.t + pose.t
            low = min(low, float((piece.vertices @ R.T + t)[:, 2].min()))
    return low if low < math.inf else 0.0


def passed(value: float, threshold: float, eps: float = 0.0) -> bool:
    """A contact is made (thesis §4.3.1 CORF): the reading has the threshold's sign and
    ``|value| ≥ |seuil ± eps|``."""
    s = threshold + eps if threshold > 0 else threshold - eps
    return value * threshold > 0 and abs(value) >= abs(s)


class Controller:
    def __init__(self, world, client: int, options: Options, *, recorder=None, program_name: str = "program"):
        from lmobj.compiler.kinematics import initial_configuration

        self.world, self.options = world, options
        self.recorder = recorder  # runtime.record.Recorder or None
        self.rng = np.random.default_rng(options.seed)
        self.tool_name = world.robot.tool.name
        self.true_start = true_poses(world, options, self.rng)
        self.sim = SimWorld(world, client, self.true_start)
        self.arm = Arm(world.robot)
        q0 = self.arm.from_program(initial_configuration(world))
        self.sim.reset_joints(q0)
        self.q_cmd = q0
        self.tool_cmd = setpoint(self.arm.fk(q0))
        self.report = Report(program_name)
        self.record: InstrRecord | None = None
        self._open: InstrRecord | None = None  # begun, not yet ended
        self.current: object = None  # the instruction running (for failures): an IR node, an LM statement's site
        self._watch = None  # (guards, stop) watched at every servo step (watching)
        self.wrench = np.zeros(6)
        self.listeners: list = []  # callables(tool2world) told the measured tool pose at every reading
        self.released: set[str] = set()  # let go since the last transfer: free to fall (not "pushed")
        # the solids settle on their supports: the program starts where they came to rest
        bodies = self.sim.bodies  # a solid without components (a frame alone) has no body
        self.sim.settle([s.name for s in world.solids if not s.is_fixed and s.name in bodies])
        self.report.true_start = {n: pose_json(self.sim.solid_pose(n) if n in bodies else p)
                                  for n, p in self.true_start.items()}

    def start(self, features=()) -> None:
        """The first reading (and the recording's static scene)."""
        if self.recorder is not None:
            self.recorder.start(self, features)
        self.sense()

    def failure(self, message: str) -> RunFailure:
        return RunFailure(message, self.current)

    def contact_failure(self, message: str) -> ContactFailure:
        return ContactFailure(message, self.current)

    # -- sensing and servoing ----------------------------------------------------------------------
    def measured_tool(self) -> Pose:
        return concat(self.world.robot.tcp2link, self.sim.link_pose())

    def sense(self) -> np.ndarray:
        """One control step's reading: the wrench on the mover (plus noise), logged; the listeners
        follow the measured tool; a force above ``FORCE_LIMIT`` stops the program."""
        tool = self.measured_tool()
        for listener in self.listeners:
            listener(tool)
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
            raise self.failure(f"the wrist sensor read {force:.0f} N, above the {FORCE_LIMIT:.0f} N limit "
                               "(an unexpected collision?)")
        return w

    def servo(self, tool_target: Pose) -> np.ndarray:
        """Command the tool to ``tool_target`` (a small step), let it settle for one control step, sense."""
        tool_target = setpoint(tool_target)
        try:
            q = self.arm.ik(tool_target, self.q_cmd)
        except Unreachable as e:
            raise self.failure(str(e)) from None
        self.q_cmd, self.tool_cmd = q, tool_target
        self.sim.command(q)
        self.sim.step(SETTLE)
        w = self.sense()
        if self._watch is not None:
            guards, stop = self._watch
            if stop(w):
                raise GuardStop([i for i, (s, t) in enumerate(guards) if passed(w[s], t)])
        return w

    def transfer(self, targets: list[Pose] | None, mode: str, speed: float, q_goal=None) -> None:
        """A timed move through ``targets`` (tool poses; the last is the goal), or to joints ``q_goal``;
        the sensor is read every control step on the way. A transfer expects no contact: a force above
        the world's collision threshold (SEUIL-COLLISION, 30 N), beyond what was read when the move
        started (a contact it moves away from), stops the program, as an industrial controller's
        collision detection does; so does a move that ends away from its target (it was blocked)."""
        if q_goal is not None:
            self._within_limits(q_goal)
            waypoints = [self.q_cmd, q_goal]
        else:
            assert targets is not None  # a move through poses (to joints: q_goal)
            targets = [setpoint(t) for t in targets]
            try:
                waypoints = joint_path(self.arm, self.q_cmd, self.tool_cmd, targets, mode)
            except Unreachable as e:
                raise self.failure(str(e)) from None
        others = self._loose_poses()
        v = self.arm.velocity * speed
        a = np.full(self.arm.dof, self.options.acceleration * speed)
        qs, qds = time_path(waypoints, v, a, TIME_STEP)
        start = float(np.linalg.norm(self.wrench[:3]))
        for i, (q, qd) in enumerate(zip(qs, qds), start=1):
            self.sim.command(q, qd)
            self.sim.step(1)
            if i % SETTLE == 0:
                self._collision(self.sense(), start)
        self.q_cmd = np.asarray(waypoints[-1], float)
        self.tool_cmd = targets[-1] if q_goal is None and targets is not None else setpoint(self.arm.fk(self.q_cmd))
        self.sim.command(self.q_cmd)
        for _ in range(2):  # let it come to rest
            self.sim.step(SETTLE)
            self._collision(self.sense(), start)
        self._arrived()
        self._nothing_pushed(others)

    def _loose_poses(self) -> dict[str, Pose]:
        """The true poses of the movable solids that the robot does not carry, but for those let go
        since the last transfer (a part released where it does not rest falls: not a collision)."""
        skip, self.released = self.sim.carried() | self.released, set()
        return {s.name: self.sim.solid_pose(s.name) for s in self.world.solids
                if not s.is_fixed and s.name in self.sim.bodies and s.name not in skip}

    def _nothing_pushed(self, before: dict[str, Pose]) -> None:
        """A transfer moves nothing but what the robot carries: a movable solid it pushed or knocked
        (a light part can be shoved along at a force the collision threshold never sees) stops the
        program, as an unexpected contact."""
        pos_mm, ang_deg = self.world.uncertainty
        for name, pose in before.items():
            dist, ang = pose_error(self.sim.solid_pose(name), pose)
            if dist > max(pos_mm, ARRIVAL_MM) or ang > max(ang_deg, ARRIVAL_DEG):
                raise self.failure(f"an unexpected contact: the transfer moved `{name}` by {dist:.1f} mm and "
                                   f"{ang:.1f}° (it is in the way)")

    def _within_limits(self, q) -> None:
        """A joint goal (DEPLACER-AXES, DEPLACER-AXE, an IR MoveJoints) within the robot's joint limits,
        else the program stops: an LM or IR file may hold any number (the compiler checks its own, E402)."""
        arm = self.arm
        q = np.asarray(q, float)
        for i, (v, lo, hi, kind) in enumerate(zip(q, arm.lower, arm.upper, arm.types), start=1):
            if not (math.isfinite(v) and lo - JOINT_SLACK <= v <= hi + JOINT_SLACK):
                scale, unit = (1000.0, " mm") if kind == "prismatic" else (180.0 / math.pi, "°")
                raise self.failure(f"axis {i} to {v * scale:g}{unit} is outside its limits "
                                   f"[{lo * scale:g}{unit}, {hi * scale:g}{unit}]")

    def _collision(self, w: np.ndarray, start: float) -> None:
        force = float(np.linalg.norm(w[:3]))
        limit = self.world.collision_threshold
        if force > limit and force > start + COLLISION_MARGIN:
            raise self.failure(f"an unexpected contact: the wrist read {force:.0f} N during a transfer (collision "
                               f"threshold {limit:g} N)")

    def _arrived(self) -> None:
        """A move ends at its target, within the world's INCERTITUDE (else something blocked it)."""
        pos_mm, ang_deg = self.world.uncertainty
        dist, ang = pose_error(self.measured_tool(), self.tool_cmd)
        if dist > max(pos_mm, ARRIVAL_MM) or ang > max(ang_deg, ARRIVAL_DEG):
            raise self.failure(f"the move ended {dist:.2f} mm and {ang:.2f}° from its target (blocked?)")

    def fine_path(self, target: Pose, stop=None, step_mm: float = FINE_STEP_MM, step_deg: float = FINE_STEP_DEG):
        """Go to ``target`` in small steps; ``stop(wrench)`` true ends the move early (returns True)."""
        target = setpoint(target)
        n = pose_steps(self.tool_cmd, target, step_mm, step_deg)
        for pose in slerp_poses(self.tool_cmd, target, n):
            w = self.servo(pose)
            if stop is not None and stop(w):
                return True
        return False

    # -- the controller's instructions -----------------------------------------------------------------
    def move(self, targets: list[Pose], mode: str, speed: float) -> None:
        """DEPLACER to ``targets`` (VIA poses, then the goal; tool poses in the world)."""
        if mode == "CARTESIEN" and speed <= SPEED_FINE + ZERO:
            for target in targets:
                self.fine_path(target, step_mm=FINE_MOVE_MM)
            return
        self.transfer(targets, mode, speed)

    def move_joints(self, values, speed: float) -> None:
        """DEPLACER-AXES: every arm joint to ``values`` (degrees, mm for prismatic joints) at once."""
        self.transfer(None, "LIBRE", speed, q_goal=self.arm.from_program(values))

    def guarded(self, targets: list[Pose], guards) -> list[int] | None:
        """A guarded move through ``targets``: stop as soon as one of ``guards`` ((sensor, threshold),
        signed) passes. A guard whose contact is already made when the move starts is armed once its
        reading has fallen back below the threshold. The indices of the guards past their threshold
        when it stopped, or None when the move completed."""
        stop = self._guard_test(guards)
        for target in targets:
            if self.fine_path(target, stop):
                return [i for i, (s, t) in enumerate(guards) if passed(self.wrench[s], t)]
        return None

    def _guard_test(self, guards):
        """``stop(wrench)`` for ``guards``: true when an armed guard passes (see :meth:`guarded`)."""
        armed = [not passed(self.wrench[s], t) for s, t in guards]

        def stop(w):
            fired = False
            for i, (s, t) in enumerate(guards):
                past = passed(w[s], t)
                fired = fired or (past and armed[i])
                armed[i] = armed[i] or not past
            return fired
        return stop

    @contextmanager
    def watching(self, guards):
        """Watch ``guards`` ((sensor, threshold), armed as in :meth:`guarded`) at every servo step of the
        block: the first that passes raises :class:`GuardStop` there (a contact primitive under GARDE)."""
        if not guards:
            yield
            return
        outer, self._watch = self._watch, (guards, self._guard_test(guards))
        try:
            yield
        finally:
            self._watch = outer

    def gripper(self, close: bool) -> None:
        self.sim.fingers(close)
        for _ in range(GRIPPER_STEPS // SETTLE):
            self.sim.step(SETTLE)
            self.sense()

    def attach(self, obj: str, to: str | None) -> None:
        """Weld ``obj`` at its current pose to the gripper (``to`` None: a grasp, off by ``--grasp-error``)
        or to solid ``to``."""
        shift = None
        if to is None and any(self.options.grasp_error):
            shift = grasp_shift(self.rng, *self.options.grasp_error)
        self.sim.attach(obj, to, shift=shift, tool2world=self.measured_tool())

    def detach(self, obj: str) -> None:
        carried = self.sim.carried()
        self.released |= carried if obj in carried else {obj}  # falls or settles in the next transfer
        self.sim.detach(obj)

    # -- instructions in the report --------------------------------------------------------------------
    def begin(self, line: int | None, instr: str, kind: str, where, *, source_line: int | None = None,
              text: str = "", threshold=None, ghosts=None) -> InstrRecord:
        """Open the report entry of an instruction that acts on the cell."""
        self.current = where
        rec = InstrRecord(line, instr, kind, source_line=source_line)
        span = getattr(where, "span", None)
        if span is not None:  # tells two instructions on one line apart (the summary's count)
            rec.column = span.file.line_col(span.start)[1]
        self.record = self._open = rec
        self.report.instructions.append(rec)
        rec._t0 = self.sim.time  # type: ignore[attr-defined]
        if self.recorder is not None:
            self.recorder.begin(self, rec, text, threshold, ghosts or {})
        return rec

    def end(self, rec: InstrRecord, text: str = "", failure: str | None = None) -> None:
        rec.duration_s = self.sim.time - rec._t0  # type: ignore[attr-defined]
        self._open = None
        if self.recorder is not None:
            self.recorder.end(self, rec, text, failure)

    def ghost(self, ghosts: dict) -> None:
        """Targets known only at run time, for the recording (name -> pose)."""
        if self.recorder is not None:
            self.recorder.target(self, ghosts)

    def settle(self) -> None:
        """At the end: let what was released settle; the listeners see the final tool pose."""
        self.sim.step(100)
        tool = self.measured_tool()
        for listener in self.listeners:
            listener(tool)

    def finish(self, model_final: dict, history: list, started: float) -> Report:
        """The final poses in the report; the recording's end (after :meth:`settle`)."""
        import time

        self.report.sim_time_s = self.sim.time
        self.report.wall_time_s = time.perf_counter() - started
        self.report.model_final = model_final
        self.report.true_final = {n: pose_json(self.sim.solid_pose(n)) for n in sorted(self.sim.bodies)}
        self.report.true_final[self.tool_name] = pose_json(self.measured_tool())
        self.report.history = history
        if self.recorder is not None:
            self.recorder.finish(self, self.report)
        return self.report

    def interrupt(self, signal_name: str, model_final: dict, history: list, started: float) -> Report:
        """The run stops on a signal (SIGINT, SIGTERM): the report says so, and where (what was running,
        which is marked ``interrupted`` if it had begun); the poses are those of this moment (nothing is
        settled); the recording ends as :meth:`finish` ends it."""
        self.report.status = "interrupted"
        if self._open is not None:  # the signal came as it began (the executors mark those it came in)
            self._open.outcome = "interrupted"
            self.end(self._open)
        self.report.interrupted = {"signal": signal_name, **_location(self.current)}
        return self.finish(model_final, history, started)

    def fail(self, f: RunFailure) -> None:
        """Record a failure in the report (the failing instruction's entry, its location)."""
        self.report.status = "failed"
        where = f.where
        loc = _location(where)
        line = loc["line"]
        self.report.failure = {"message": f.message, **loc}
        if not f.recorded and where is not None:  # e.g. a TANTQUE over its bound: the loop's own entry
            rec = self.begin(line, getattr(where, "instr", "?"), type(where).__name__, where,
                             text=getattr(where, "instr", ""))
            rec.outcome = "failed"
            self.end(rec, getattr(where, "instr", ""), f.message)


def _location(where) -> dict:
    """Where an instruction (an IR node, an LM statement's site) is: ``line``, ``column``, ``instr``,
    ``file`` (None when unknown), and ``source_line`` when an LM statement has one."""
    span = getattr(where, "span", None)
    line = col = file = None
    if span is not None:
        line, col = span.file.line_col(span.start)
        file = span.file.name
    out = {"line": line, "column": col, "instr": getattr(where, "instr", None), "file": file}
    if getattr(where, "source_line", None) is not None:
        out["source_line"] = where.source_line
    return out
