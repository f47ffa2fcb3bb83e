"""The LM interpreter: runs a checked LM program (:mod:`.lm_syntax`, :mod:`.lm_check`) on the simulated
controller (:mod:`.controller`), the same one the IR executor drives.

``LMRun(program, symbols, world, client, options).run() -> Report``. Semantics (docs/lm.md):

- ``ROBOT`` is the *measured* tool frame at the last reading; ``DEPLACER f DE t`` moves from the
  *commanded* pose (the controller's). A frame ``LIER``-ed to another follows it (``f = g * t``);
  ``DEPLACER`` moves a frame that is ``ROBOT`` or bound to it, by moving the robot.
- An ``OBJET`` is the frame of a solid of the cell: its value is the run-time model of that solid (a
  :class:`lmobj.compiler.model.Model`, as in the IR executor), initially the world's pose. ``LIER obj A
  ROBOT`` grasps it (the simulator welds the part to the gripper where it is: a rigid grasp, thesis
  §4.1.1), ``LIER b A a`` assembles two objects, ``DELIER obj`` releases it; ``SAUVER``/``CHARGER``
  save and restore that model (``lmobj-model/1`` files), ``HISTORIQUE`` records its history (§4.2.1).
- The contact functions run the primitives of §4.3.1 (:mod:`.primitives`) and return 1, or 0 when
  the contact was not made (the program then usually calls ``ECHEC``, which stops it with the
  LM-OBJ line it names). ``dplgarde`` returns 1 when a guard stopped the move.
- The controller's own faults (a force above its limit, a target out of reach, an index out of an
  array's bounds, a division by zero) stop the program at the statement.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Any, Callable

import numpy as np

from lmobj.compiler import lm_dialect as D
from lmobj.compiler.geometry import Pose, axis_angle_to_matrix, concat
from lmobj.compiler.limits import MIN_SPEED
from lmobj.compiler.model import Model

from . import lm_syntax as S
from . import primitives
from .controller import Controller, ContactFailure, GuardStop, Options, Report, RunFailure, pose_json, signal_name

MAX_LOOP = 10_000  # a TANTQUE that runs this many times stops the program (the LM has no bound of its own)


class Frame:
    """A REPERE value: frame2world."""

    __slots__ = ("pose",)

    def __init__(self, pose: Pose):
        self.pose = pose


class Trsf:
    """A TRANSFORMATION value: a rigid displacement (a matrix [R t])."""

    __slots__ = ("pose",)

    def __init__(self, pose: Pose):
        self.pose = pose


@dataclass(frozen=True)
class Site:
    """Where a failure happened: what the report and the error message show."""

    span: object
    instr: str
    source_line: int | None = None


def _unit(v) -> np.ndarray | None:
    v = np.asarray(v, float)
    n = float(np.linalg.norm(v))
    return None if n == 0 or not math.isfinite(n) else v / n


class LMRun:
    def __init__(self, program: S.Program, symbols, world, client: int, options: Options, *, model_dir=None,
                 recorder=None):
        self.program, self.sym, self.world = program, symbols, world
        self.model_dir = model_dir
        self.ctl = ctl = Controller(world, client, options, recorder=recorder, program_name=program.name)
        ctl.report.input = "lm"
        tool = world.robot.tool
        self.tool_key = tool.name.lower()
        names = {s.name.lower(): s.name for s in world.solids}
        self.model = Model(self.tool_key, names, {s.name.lower(): s.pose for s in world.solids if s is not tool},
                           ctl.measured_tool())
        ctl.listeners.append(lambda pose: self.model.place_tool(pose))
        self.objects = {key: solid.lower() for key, solid in symbols.objects.items()}  # variable -> solid key
        self.fixed = {s.name.lower() for s in world.solids if s.is_fixed}
        self.values: dict = {}
        for key, var in symbols.vars.items():
            if var.type == "TABLEAU" and not var.predefined:
                self.values[key] = [None] * (var.high - var.low + 1)
        self.binds: dict[str, tuple[str, Pose]] = {}  # frame variable -> (parent, frame2parent)
        self.speed, self.mode = 1.0, "LIBRE"
        self.last_failure: str | None = None
        self.armed: list = []  # armer's guards, for the next motion function
        self.planes: tuple | None = None  # plans()'s planes, for the next contact function
        self.stmt: S.Stmt | None = None
        ctl.start(())

    # -- running -------------------------------------------------------------------------------------
    def run(self) -> Report:
        started = time.perf_counter()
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

    def block(self, stmts) -> None:
        for s in stmts:
            self.statement(s)

    def site(self, node=None, instr: str | None = None) -> Site:
        s = self.stmt
        assert s is not None  # a statement is running
        return Site((node or s).span, instr or s.instr, s.source_line)

    def fault(self, message: str) -> RunFailure:
        return RunFailure(message, self.site())

    def statement(self, s: S.Stmt) -> None:
        self.stmt = s
        self.ctl.current = self.site()
        handler = _STATEMENTS[type(s)]
        if type(s) in _ACTIONS:
            self.act(s, _ACTIONS[type(s)], lambda rec: handler(self, s))
        else:
            handler(self, s)

    def act(self, node, kind: str, body, *, instr: str | None = None, threshold=None, ghosts=None):
        """Run ``body(record)`` as one entry of the report (an instruction that acts on the cell)."""
        s = self.stmt
        assert s is not None  # a statement is running
        site = self.site(node, instr)
        text = " ".join(node.span.text.split())
        if len(text) > 100:
            text = text[:99] + "…"
        rec = self.ctl.begin(node.line, site.instr, kind, site, source_line=s.source_line, text=text,
                             threshold=threshold, ghosts=ghosts)
        failure = None
        try:
            return body(rec)
        except RunFailure as f:
            rec.outcome, f.recorded, failure = "failed", True, f.message
            raise
        except KeyboardInterrupt:
            rec.outcome = "interrupted"
            raise
        finally:
            self.ctl.end(rec, text, failure)
            self.ctl.current = self.site()

    # -- statements ----------------------------------------------------------------------------------
    def s_assign(self, s: S.Assign) -> None:
        value = self.value(s.value)
        key = s.target.key
        if s.index is not None:
            table = self.values[key]
            table[self.slot(s.target, s.index)] = value
            return
        var = self.sym.vars[key]
        if var.type == D.NUM:
            value = self.integer(value, s.value)
        if key in self.objects:
            self.set_object(self.objects[key], value.pose)
        elif key in self.binds:  # a bound frame stays bound, where it is assigned
            parent, _ = self.binds[key]
            self.binds[key] = (parent, concat(value.pose, self.frame_value(parent).inverse()))
        else:
            self.values[key] = value

    def set_object(self, solid: str, pose: Pose) -> None:
        m = self.model
        if solid in m.attached:
            assert m.tool is not None  # the run-time model's: placed after every move
            m.attached[solid] = concat(pose, m.tool.inverse())
        else:
            m.poses[solid] = pose

    def s_move_to(self, s: S.MoveTo) -> None:
        offset = self.movable(s.frame)
        goal = self.value(s.goal).pose
        targets = [concat(offset.inverse(), self.frame_value(v.key)) for v in s.via]
        targets.append(concat(offset.inverse(), goal))
        self.ghost(targets[-1])
        self.ctl.move(targets, self.mode, self.speed)

    def s_move_by(self, s: S.MoveBy) -> None:
        offset = self.movable(s.frame)
        t = self.value(s.transform).pose
        F = concat(offset, self.ctl.tool_cmd)  # the moved frame, from the commanded pose
        target = concat(offset.inverse(), concat(t, F))
        self.ghost(target)
        self.ctl.move([target], self.mode, self.speed)

    def s_move_axis(self, s: S.MoveAxis) -> None:
        arm = self.ctl.arm
        if s.axis > arm.dof:
            raise self.fault(f"the robot has {arm.dof} axes, not {s.axis}")
        q = np.array(self.ctl.q_cmd, float)
        q[s.axis - 1] = arm.from_program([0.0] * (s.axis - 1) + [float(self.value(s.value))])[s.axis - 1]
        self.ctl.transfer(None, "LIBRE", self.speed, q_goal=q)

    def s_move_axes(self, s: S.MoveAxes) -> None:
        values = [float(self.value(v)) for v in s.values]
        if len(values) != self.ctl.arm.dof:
            raise self.fault(f"DEPLACER-AXES needs {self.ctl.arm.dof} values (the robot's axes), given {len(values)}")
        self.ctl.move_joints(values, self.speed)

    def s_bind(self, s: S.Bind) -> None:
        child, parent = s.frame.key, s.to.key
        if child in self.objects:
            solid = self.objects[child]
            if parent == "robot":
                if solid in self.fixed:
                    raise self.fault(f"{self.model.names[solid]} is a fixed solid: it cannot be grasped")
                if self.model.held is not None:
                    raise self.fault(f"the gripper holds {self.model.names[self.model.held]} already")
                self.ctl.attach(self.model.names[solid], None)
                self.model.grasp(solid)
            elif parent in self.objects:
                other = self.objects[parent]
                self.ctl.attach(self.model.names[solid], self.model.names[other])
                self.model.assemble([other, solid])
            else:
                raise self.fault("an OBJET is bound to ROBOT (a grasp) or to another OBJET (an assembly)")
            return
        if self.depends_on(parent, child):
            raise self.fault(f"{s.to.span.text} is bound to {s.frame.span.text}: the binding would go round")
        if s.by is not None:
            offset = self.value(s.by).pose
        else:
            offset = concat(self.frame_value(child), self.frame_value(parent).inverse())
        self.binds[child] = (parent, offset)

    def s_unbind(self, s: S.Unbind) -> None:
        key = s.frame.key
        if key in self.objects:
            solid = self.objects[key]
            if self.model.held != solid:
                raise self.fault(f"{self.model.names[solid]} is not held: only a grasp can be undone")
            self.ctl.detach(self.model.names[solid])
            self.model.release()
            return
        if key in self.binds:
            self.values[key] = Frame(self.frame_value(key))
            del self.binds[key]

    def s_speed(self, s: S.Speed) -> None:
        v = float(self.value(s.value))
        if not MIN_SPEED <= v <= 1.0:
            raise self.fault(f"VITESSE({v:g}) is outside [0.001, 1]")
        self.speed = v

    def s_mode(self, s: S.Mode) -> None:
        self.mode = s.mode

    def s_gripper(self, s: S.Gripper) -> None:
        self.ctl.gripper(s.action == "FERMER")

    def s_if(self, s: S.If) -> None:
        self.block(s.then if self.truth(s.test) else s.else_)

    def s_while(self, s: S.While) -> None:
        n = 0
        while self.truth(s.test):
            n += 1
            if n > MAX_LOOP:
                raise self.fault(f"TANTQUE ran {MAX_LOOP} times")
            self.block(s.body)
            self.stmt = s

    def s_fail(self, s: S.Fail) -> None:
        where = int(self.integer(self.value(s.where), s.where))
        message = f"ECHEC({where}): {s.message}"
        if self.last_failure:
            message += f": {self.last_failure}"
        raise RunFailure(message, Site(s.span, "ECHEC", where))

    def s_save(self, s: S.Save) -> None:
        from .modelfile import save

        self.model.saves[s.path] = self.model.copy()
        if s.path is not None and self.model_dir is not None:
            save(self.model_dir / s.path, self.model)

    def s_load(self, s: S.Load) -> None:
        from .modelfile import load

        saved = self.model.saves.get(s.path)
        if saved is None and s.path is not None and self.model_dir is not None:
            try:
                saved = load(self.model_dir / s.path, self.model)
            except ValueError as e:
                raise self.fault(str(e)) from None
        if saved is None:
            where = f" and there is no file {self.model_dir / s.path}" if s.path and self.model_dir else ""
            raise self.fault(f"no saved model `{s.path}`: this run did not save it{where}")
        tool, saves = self.model.tool, self.model.saves
        self.model = saved.copy()
        self.model.tool, self.model.saves = tool, saves

    def s_history(self, s: S.History) -> None:
        self.model.flush_all()
        self.ctl.report.history = list(self.model.history)

    def s_call(self, s: S.CallStmt) -> None:
        self.value(s.call)

    # -- frames --------------------------------------------------------------------------------------
    def frame_value(self, key: str) -> Pose:
        """frame2world of a frame variable (or ROBOT, STATION, an OBJET)."""
        if key == "robot":
            assert self.model.tool is not None  # the run-time model's: placed after every move
            return self.model.tool
        if key == "station":
            return Pose.identity()
        if key in self.objects:
            pose = self.model.pose(self.objects[key])
            if pose is None:
                raise self.fault(f"the pose of {self.model.names[self.objects[key]]} is unknown")
            return pose
        if key in self.binds:
            parent, offset = self.binds[key]
            return concat(offset, self.frame_value(parent))
        v = self.values.get(key)
        if v is None:
            raise self.fault(f"frame `{self.sym.vars[key].name}` has no value")
        return v.pose

    def depends_on(self, key: str, other: str) -> bool:
        while key in self.binds:
            key = self.binds[key][0]
            if key == other:
                return True
        return key == other

    def offset_to_robot(self, key: str) -> Pose | None:
        """frame2tool of a frame that moves with the robot, or None."""
        if key == "robot":
            return Pose.identity()
        if key in self.objects:
            return self.model.attached.get(self.objects[key])
        if key in self.binds:
            parent, offset = self.binds[key]
            up = self.offset_to_robot(parent)
            return None if up is None else concat(offset, up)
        return None

    def movable(self, n: S.Name) -> Pose:
        offset = self.offset_to_robot(n.key)
        if offset is None:
            raise self.fault(f"{n.span.text} is not bound to ROBOT: DEPLACER moves ROBOT or a frame bound to it")
        return offset

    def ghost(self, tool2world: Pose) -> None:
        ghosts = {self.ctl.tool_name: tool2world}
        for key, obj2tool in self.model.attached.items():
            if obj2tool is not None:
                ghosts[self.model.names[key]] = concat(obj2tool, tool2world)
        self.ctl.ghost(ghosts)

    # -- values --------------------------------------------------------------------------------------
    def truth(self, e) -> bool:
        return bool(self.value(e))

    def integer(self, v, node) -> float:
        f = float(v)
        if not f.is_integer():
            raise RunFailure(f"an ENTIER cannot hold {f:g}", self.site(node))
        return f

    def slot(self, name: S.Name, index) -> int:
        var = self.sym.vars[name.key]
        i = self.integer(self.value(index), index)
        if not var.low <= i <= var.high:
            raise RunFailure(f"{var.name}[{i:g}] is outside its bounds [{var.low}..{var.high}]", self.site(index))
        return int(i) - var.low

    def value(self, e):
        if isinstance(e, S.Num):
            return e.value
        if isinstance(e, S.Str):
            return e.value
        if isinstance(e, S.Name):
            return self.name(e)
        if isinstance(e, S.Index):
            v = self.values[e.name.key][self.slot(e.name, e.index)]
            if v is None:
                raise RunFailure(f"{self.sym.vars[e.name.key].name}[…] has no value", self.site(e))
            return v
        if isinstance(e, S.Neg):
            return -self.value(e.operand)
        if isinstance(e, S.Not):
            return not self.truth(e.operand)
        if isinstance(e, S.Bin):
            return self.binary(e)
        if isinstance(e, S.Call):
            return self.call(e)
        raise AssertionError(type(e))  # pragma: no cover

    def name(self, e: S.Name):
        key = e.key
        if key in ("robot", "station") or key in self.objects or key in self.binds:
            return Frame(self.frame_value(key))
        if key in _SENSOR:
            return float(self.ctl.wrench[_SENSOR[key]])
        if key in _CONSTANTS:
            return _CONSTANTS[key]()
        v = self.values.get(key)
        if v is None:
            raise RunFailure(f"`{e.span.text}` has no value", self.site(e))
        return v

    def binary(self, e: S.Bin):
        op = e.op
        if op == "ET":
            return self.truth(e.left) and self.truth(e.right)
        if op == "OU":
            return self.truth(e.left) or self.truth(e.right)
        a, b = self.value(e.left), self.value(e.right)
        if op in _COMPARE:
            return _COMPARE[op](a, b)
        if op == "*" and isinstance(a, (Frame, Trsf)):
            product = concat(b.pose, a.pose)  # the matrix product a·b
            return Frame(product) if isinstance(a, Frame) else Trsf(product)
        if op == "+":
            return a + b
        if op == "-":
            return a - b
        if op == "*":
            return a * b
        if isinstance(b, np.ndarray) or b == 0:
            raise RunFailure("division by zero", self.site(e))
        return a / b

    # -- functions -----------------------------------------------------------------------------------
    def call(self, e: S.Call):
        f = e.name.key
        if f in D.MOTION_FUNCTIONS:
            return self.motion_function(e)
        args = [self.value(a) for a in e.args]
        if f == "armer":  # armer(n, tabcapt, tabseuil): the guards the next motion function watches
            self.armed = self.guards(args, 0)
            return 1.0
        if f == "plans":  # plans(VECT(n), k, tabnrm, m, tabbloq): the planes the next contact function keeps
            self.planes = self.plane_tables(e, args)
            return 1.0
        if f == "vect":
            return np.array([float(a) for a in args])
        if f == "quat":
            return np.array([float(a) for a in args])
        if f == "repere":
            q = args[1]
            if float(np.linalg.norm(q)) == 0:
                raise RunFailure("QUAT(0, 0, 0, 0) is not a rotation", self.site(e))
            return Frame(Pose.from_quaternion(q / np.linalg.norm(q), args[0]))
        if f == "translat":
            u = _unit(args[0])
            return Trsf(Pose.identity() if u is None else Pose.from_translation(u * float(args[1])))
        if f == "rot":
            u = _unit(args[0])
            R = np.eye(3) if u is None else axis_angle_to_matrix(u, math.radians(float(args[1])))
            return Trsf(Pose(R, np.zeros(3)))
        if f == "inverse":
            return Trsf(args[0].pose.inverse())
        if f == "norme":
            return float(np.linalg.norm(args[0]))
        if f == "direction":  # a vector given in a frame, as the tool frame sees it now
            assert self.model.tool is not None  # the run-time model's: placed after every move
            return self.model.tool.R.T @ (args[0].pose.R @ np.asarray(args[1], float))
        if f == "vrfrel":
            return self.vrfrel(e, args)
        raise AssertionError(f)  # pragma: no cover - the checker knows every function

    def vrfrel(self, e: S.Call, args) -> bool:
        from lmobj.compiler.situations import Geo, Rel, relation_residual

        geos = []
        for (kind, frame, point, direction), side in ((args[0:4], "mover"), (args[4:8], "fixed")):
            if kind not in D.ENTITY_KINDS:
                raise RunFailure(f"VRFREL: unknown entity kind '{kind}' (one of {', '.join(D.ENTITY_KINDS)})",
                                 self.site(e))
            k, real = D.ENTITY_KINDS[kind]
            pose = frame.pose
            d = None if k in ("point", "frame") else _unit(pose.R @ np.asarray(direction, float))
            if k not in ("point", "frame") and d is None:
                raise RunFailure("VRFREL: a zero direction", self.site(e))
            geos.append(Geo(kind, k, real, side, pose.apply(np.asarray(point, float)), d,
                            rotation=pose.R if k == "frame" else None))
        r = relation_residual(Rel(geos[0], geos[1], f"{args[0]}-{args[4]}"))
        return r.distance <= float(args[8]) and r.angle <= float(args[9])

    # -- the motion functions ------------------------------------------------------------------------
    def motion_function(self, e: S.Call):
        """A contact function, dplgarde, effort or sprctct: one entry of the report."""
        f = e.name.key
        args = [self.value(a) for a in e.args]
        if D.FUNCTIONS[f][0][0] == D.FRAME:  # the frame that moves: ROBOT or a frame bound to it
            args[0] = self.robot_frame(e.args[0])
        armed, self.armed = self.armed, []
        planes, self.planes = self.planes, None
        if f == "dplgarde":
            return self.dplgarde(e, args, armed)
        action = self.contact_function(f, args)
        if planes is not None and isinstance(action, primitives.ContactSpec):
            action = self.on_planes(e, action, planes)
        kind = "effort" if f == "effort" else "retreat" if f == "sprctct" else "contact"
        spec = action if isinstance(action, primitives.ContactSpec) else None

        def body(rec):
            try:
                with self.ctl.watching(armed):
                    detail = primitives.contact(self.ctl, spec) if spec is not None else action()
                if detail:
                    rec.detail.update(detail)
            except GuardStop as stop:  # an armed guard stopped it: 2
                rec.outcome = "guard"
                rec.detail["guard"] = [_guard_text(armed[i]) for i in stop.fired]
                self.last_failure = None
                return 2.0
            except ContactFailure as c:  # the function returns 0: the program decides (ECHEC)
                rec.outcome = "failed"
                rec.detail["failure"] = c.message
                self.last_failure = c.message
                return 0.0
            self.last_failure = None
            return 1.0
        threshold = (spec.sensor, spec.threshold) if spec is not None else None
        return self.act(e, kind, body, instr=f, threshold=threshold)

    def contact_function(self, f: str, a: list):
        """The ContactSpec of a contact function (or the action of effort / sprctct); ``a[0]`` is the
        moved frame's pose in the tool frame for the functions that take one."""
        if f == "fcorf":  # fcorf(frame, capteur, axe, seuil, dismax, eps)
            return primitives.ContactSpec(self.seek(a[2], a[3]), self.sensor(a[1]), float(a[3]), float(a[5]),
                                          float(a[4]), what=f)
        if f == "fcorfv":  # fcorfv(frame, capteur, VECT, seuil, dismax, eps, n, tabs)
            return primitives.ContactSpec(self.seek(a[2], a[3]), self.sensor(a[1]), float(a[3]), float(a[5]),
                                          float(a[4]), kept=self.kept(a, 6), what=f)
        if f == "ctcptpl":  # ctcptpl(capteur, seuil, dismax, n, tabs)
            k = self.force_sensor(a[0])
            return primitives.ContactSpec(self.seek(np.eye(3)[k], a[1]), k, float(a[1]), D.EPS, float(a[2]),
                                          kept=self.kept(a, 3), what=f)
        if f.startswith("drtepl") and f != "drteplv":  # drteplIJ(t, seuil, dismax)
            i, j = "xyz".index(f[6]), "xyz".index(f[7])
            return self.turning(a[0], i, np.eye(3)[i], a[1], a[2], (j,), (), f)
        if f == "ctctdrpl":  # ctctdrpl(t, seuil, dismax, irot, n, tabs)
            i, j = self.irot(a[3])
            return self.turning(a[0], i, np.eye(3)[i], a[1], a[2], (j,), self.kept(a, 4), f)
        if f == "drteplv":  # drteplv(t, capteur, VECT, seuil, dismax, irot, n, tabs)
            _, j = self.irot(a[5])
            return self.turning(a[0], self.force_sensor(a[1]), a[2], a[3], a[4], (j,), self.kept(a, 6), f)
        if f.startswith("contact") and f != "contactv":  # contactK(t, seuil, dismax)
            k = "xyz".index(f[7])
            return self.turning(a[0], k, np.eye(3)[k], a[1], a[2], _others(k), (), f)
        if f == "ctctplpl":  # ctctplpl(t, capteur, seuil, dismax, n, tabs)
            k = self.force_sensor(a[1])
            return self.turning(a[0], k, np.eye(3)[k], a[2], a[3], _others(k), self.kept(a, 4), f)
        if f == "contactv":  # contactv(t, capteur, VECT, seuil, dismax, n, tabs)
            k = self.force_sensor(a[1])
            return self.turning(a[0], k, a[2], a[3], a[4], _others(k), self.kept(a, 5), f)
        if f == "fcorr":  # fcorr(frame bound to ROBOT, capteur, seuil, amplitude (deg), eps, n, tabs)
            frame = a[0]  # turn about its z axis, through its origin (tool frame)
            return primitives.ContactSpec(np.zeros(3), self.sensor(a[1]), self.nonzero(a[2]), float(a[4]),
                                          math.radians(float(a[3])), rotation=(frame.R[:, 2], frame.t),
                                          kept=self.kept(a, 5), what=f)
        if f == "effort":  # effort(frame, VECT, n, tabcapt, tabseuil, dismax)
            d = self.direction(a[1])
            conditions = self.guards(a, 2)
            return lambda: primitives.effort(self.ctl, d, conditions, float(a[5]))
        if f == "sprctct":  # sprctct(VECT, distance, n, tabs)
            d = self.direction(a[0])
            kept = self.kept(a, 2)
            return lambda: primitives.break_contact(self.ctl, d, float(a[1]), kept, D.EPS, f)
        raise AssertionError(f)  # pragma: no cover

    def turning(self, t, sensor: int, axis, seuil, dismax, turn_axes, kept, what) -> primitives.ContactSpec:
        """A contact made along ``axis``, then turned flat about ``turn_axes`` through the frame ``t``."""
        return primitives.ContactSpec(self.seek(axis, seuil), sensor, self.nonzero(seuil), D.EPS, float(dismax),
                                      tuple(turn_axes), np.asarray(t.pose.t, float), D.MOMENT, kept=tuple(kept),
                                      what=what)

    def dplgarde(self, e: S.Call, a: list, armed: list):
        """dplgarde(frame, goal | displacement, n, tabcapt, tabseuil): 1 when one of its guards stopped
        the move, 2 when one of ``armed`` (armer's) did, 0 when it was not stopped."""
        offset = a[0]
        if isinstance(a[1], Frame):
            target = concat(offset.inverse(), a[1].pose)
        else:
            F = concat(offset, self.ctl.tool_cmd)
            target = concat(offset.inverse(), concat(a[1].pose, F))
        own = self.guards(a, 2)
        guards = own + armed

        def body(rec):
            self.ghost(target)
            fired = self.ctl.guarded([target], guards)
            if fired is None:
                return 0.0
            rec.outcome = "guard"
            rec.detail["guard"] = [_guard_text(guards[i]) for i in fired]
            return 2.0 if any(i >= len(own) for i in fired) else 1.0
        return self.act(e, "guarded", body, instr="dplgarde", threshold=guards[0] if guards else None)

    # -- arguments -----------------------------------------------------------------------------------
    def robot_frame(self, arg) -> Pose:
        """frame2tool of the frame a motion function moves (its first argument): ROBOT, or a frame
        bound to it, named."""
        offset = self.offset_to_robot(arg.key) if isinstance(arg, S.Name) else None
        if offset is None:
            raise RunFailure("the frame a contact function moves is ROBOT or a frame bound to it, by name",
                             self.site(arg))
        return offset

    def _entries(self, args, n_at: int, width: int) -> list:
        n = float(args[n_at])
        if not n.is_integer() or n < 0:
            raise self.fault(f"{n:g} contacts: a count is a natural number")
        tables = args[n_at + 1:n_at + 1 + width]
        if int(n) > min(len(t) for t in tables):
            raise self.fault(f"{n:g} contacts asked for, the tables hold {min(len(t) for t in tables)}")
        rows = []
        for i in range(int(n)):
            row = [t[i] for t in tables]
            if any(v is None for v in row):
                raise self.fault(f"entry {i + 1} of the tables has no value")
            rows.append((self.sensor(row[0]), float(row[1]), *row[2:]))
        return rows

    def guards(self, args, n_at: int) -> list:
        """(sensor, threshold) of the first n entries of tabcapt and tabseuil."""
        return [(s, t) for s, t in self._entries(args, n_at, 2)]

    def kept(self, args, n_at: int) -> tuple:
        """The contacts to keep: the first n entries of tabcapt, tabseuil, tabvap (§4.3.1)."""
        out = []
        for s, t, v in self._entries(args, n_at, 3):
            d = _unit(v)
            if d is None:
                raise self.fault("a contact to keep along a zero vector (tabvap)")
            out.append(primitives.Kept(s, t, d))
        return tuple(out)

    def plane_tables(self, e: S.Call, a: list) -> tuple:
        """(the contact's normal, the k kept contacts' normals, the m locked rotations): unit vectors."""
        normal = _unit(a[0])
        if normal is None:
            raise RunFailure("plans: the contact's normal is a zero vector", self.site(e))
        out = []
        for n_at in (1, 3):
            n = float(a[n_at])
            table = a[n_at + 1]
            if not n.is_integer() or n < 0:
                raise self.fault(f"plans: {n:g} entries: a count is a natural number")
            if int(n) > len(table):
                raise self.fault(f"plans: {n:g} entries asked for, the table holds {len(table)}")
            vs = []
            for i in range(int(n)):
                v = None if table[i] is None else _unit(table[i])
                if v is None:
                    raise self.fault(f"plans: entry {i + 1} of the table has no direction")
                vs.append(v)
            out.append(tuple(vs))
        return normal, out[0], out[1]

    def on_planes(self, e: S.Call, spec: primitives.ContactSpec, planes: tuple) -> primitives.ContactSpec:
        """The contact function's spec with plans()'s planes: one per kept contact, in the tables' order."""
        normal, normals, locked = planes
        if len(normals) != len(spec.kept):
            raise RunFailure(f"plans gives the planes of {len(normals)} kept contacts, {spec.what} keeps "
                             f"{len(spec.kept)}", self.site(e))
        kept = tuple(replace(m, normal=v) for m, v in zip(spec.kept, normals))
        return replace(spec, kept=kept, normal=normal, locked=locked)

    def sensor(self, v) -> int:
        s = float(v)
        if s not in (0.0, 1.0, 2.0, 3.0, 4.0, 5.0):
            raise self.fault(f"sensor {s:g}: sensors are 0 … 5 (FX … MZ)")
        return int(s)

    def force_sensor(self, v) -> int:
        k = self.sensor(v)
        if k > 2:
            raise self.fault(f"sensor {k} is a moment: this function moves along a force sensor's axis (0 … 2)")
        return k

    def seek(self, axis, seuil) -> np.ndarray:
        if _unit(axis) is None:
            raise self.fault("a contact sought along a zero vector")
        return D.seek_direction(axis, self.nonzero(seuil))

    def nonzero(self, seuil) -> float:
        s = float(seuil)
        if s == 0:
            raise self.fault("a contact threshold of 0: its sign says which way to go")
        return s

    def direction(self, v) -> np.ndarray:
        d = _unit(v)
        if d is None:
            raise self.fault("a move along a zero vector")
        return d

    def irot(self, v) -> tuple[int, int]:
        k = float(v)
        if k not in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0):
            raise self.fault(f"irot {k:g}: it is 1 … 6 (thesis §4.3.1)")
        return primitives.IROT[int(k)]


def _others(k: int) -> tuple:
    return tuple(i for i in range(3) if i != k)


_SENSOR = {s.lower(): i for i, s in enumerate(D.SENSORS)}
_CONSTANTS = {"vx": lambda: np.array([1.0, 0.0, 0.0]), "vy": lambda: np.array([0.0, 1.0, 0.0]),
              "vz": lambda: np.array([0.0, 0.0, 1.0]), "vrai": lambda: True, "faux": lambda: False,
              "identite": lambda: Trsf(Pose.identity())}
_COMPARE = {"=": lambda a, b: a == b, "<>": lambda a, b: a != b, "<": lambda a, b: a < b, ">": lambda a, b: a > b,
            "<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b}
#: the rule of each statement type (each takes its own type: Any, as the table's values must all fit one type)
_STATEMENTS: dict[type[S.Stmt], Callable[[LMRun, Any], None]] = {
    S.Assign: LMRun.s_assign, S.MoveTo: LMRun.s_move_to, S.MoveBy: LMRun.s_move_by,
    S.MoveAxis: LMRun.s_move_axis, S.MoveAxes: LMRun.s_move_axes, S.Bind: LMRun.s_bind,
    S.Unbind: LMRun.s_unbind, S.Speed: LMRun.s_speed, S.Mode: LMRun.s_mode, S.Gripper: LMRun.s_gripper,
    S.If: LMRun.s_if, S.While: LMRun.s_while, S.Fail: LMRun.s_fail, S.Save: LMRun.s_save,
    S.Load: LMRun.s_load, S.History: LMRun.s_history, S.CallStmt: LMRun.s_call}
#: statements that act on the cell, and their kind in the report (contact functions make their own entry)
_ACTIONS = {S.MoveTo: "move", S.MoveBy: "move", S.MoveAxis: "joints", S.MoveAxes: "joints", S.Bind: "bind",
            S.Unbind: "unbind", S.Gripper: "gripper", S.Save: "save", S.Load: "load", S.History: "history"}


def _guard_text(guard) -> str:
    """A guard in a report: its sensor and threshold (the LM knows no relation names)."""
    sensor, threshold = guard
    return f"{D.SENSORS[sensor]} {threshold:+g}"
