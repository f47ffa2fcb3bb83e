"""``--target lm``: an LM program (the dialect is documented in docs/lm.md, its vocabulary is
:mod:`lmobj.compiler.lm_dialect`), which ``lmobj run prog.lm`` executes on the same simulated controller
as the IR.

Each IR node becomes the LM statements that do what the IR executor does for it (runtime/executor.py):
the same controller instructions, in the same order, with the same parameters. In particular:

- ``VITESSE`` and ``MODE`` are written wherever they change on some path: the state is forgotten at the
  start of every branch and loop body and after every ``SI`` and ``TANTQUE``;
- a ``CORRIGER`` that corrects the model of its fixed side writes that correction (``f := ROBOT *
  (INVERSE(avant) * f)``), and absolute targets on a corrected solid are written relative to its frame
  (``DEPLACER ROBOT A f * t``), so that they follow it; a contact that places its fixed side's model
  keeps ``pdep := ROBOT`` where it starts and writes ``f := ROBOT * (INVERSE(pdep) * (n * f))`` after
  the contact function (``n``: the inverse of the motion the model expects);
- maintained plane and line contacts turn about the rotation frame the IR gives, like the free ones.

Where LM cannot say what the IR does the target refuses with a diagnostic: E901 for a run-time solve,
E906 otherwise. The output is deterministic: numbers have six decimals, names are sanitised the same
way every time, declarations come in a fixed order. After every contact call the program checks
``iret`` and stops (``ECHEC``) when the contact failed (thesis §4.4).
"""

from __future__ import annotations

import math
import re
import unicodedata
from typing import Any, Callable

import numpy as np

from lmobj.compiler import codes
from lmobj.compiler import ir
from lmobj.compiler import lm_dialect as D
from lmobj.compiler.diagnostics import Diagnostic, Severity
from lmobj.compiler.geometry import Pose, concat, rotation_between
from lmobj.compiler.tolerances import IDENTITY_MM, SAME_DIRECTION, SAME_MM, SAME_POSE, ZERO

RAD = 180.0 / math.pi
DECIMALS = 10  # as the IR JSON's (targets/ir.py)


def num(x: float) -> str:
    """``x`` with the IR's 10 decimals (targets/ir.py), trailing zeros dropped down to 6: the LM and the
    IR JSON carry the same numbers, so that running either commands the same setpoints."""
    s = f"{float(x):.{DECIMALS}f}"
    s = s[:len(s) - min(len(s) - len(s.rstrip("0")), DECIMALS - 6)]
    return s[1:] if s.startswith("-") and not s.strip("-0.") else s


def vect(v) -> str:
    return "VECT(" + ", ".join(num(c) for c in np.asarray(v, float).ravel()) + ")"


def quat(q) -> str:
    return "QUAT(" + ", ".join(num(c) for c in np.asarray(q, float).ravel()) + ")"


def string(text: str) -> str:
    return "'" + text.replace("'", "''").replace("{", "(").replace("}", ")").replace("\n", " ") + "'"


def _is_identity(p: Pose) -> bool:
    return float(np.linalg.norm(p.t)) < IDENTITY_MM and float(np.abs(p.R - np.eye(3)).max()) < SAME_POSE


class _Names:
    """Source names to LM identifiers: accents stripped, `-` and `.` become `_`, collisions numbered."""

    def __init__(self) -> None:
        self.by_source: dict[str, str] = {}
        self.used: set[str] = set(D.KEYWORDS)

    def __call__(self, name: str) -> str:
        if name in self.by_source:
            return self.by_source[name]
        base = unicodedata.normalize("NFD", name)
        base = "".join(c for c in base if not unicodedata.combining(c))
        base = re.sub(r"[^A-Za-z0-9_]", "_", base).lower().strip("_") or "r"
        if base[0].isdigit():
            base = "r_" + base
        candidate, k = base, 2
        while candidate in self.used:
            candidate, k = f"{base}_{k}", k + 1
        self.used.add(candidate)
        self.by_source[name] = candidate
        return candidate


def transform(p: Pose) -> str:
    """A rigid transform: TRANSLAT, ROT, or their product (translation first, as the matrix [R t])."""
    t = np.asarray(p.t, float)
    d = float(np.linalg.norm(t))
    q = p.quaternion()
    s = float(np.linalg.norm(q[1:]))
    angle = 2.0 * math.atan2(s, q[0])
    parts = []
    if d > SAME_MM:
        parts.append(f"TRANSLAT({vect(t / d)}, {num(d)})")
    if angle > ZERO:
        parts.append(f"ROT({vect(q[1:] / s)}, {num(angle * RAD)})")
    return " * ".join(parts) if parts else "IDENTITE"


class _Refuse(Exception):
    """LM cannot say what this node does (E906)."""


class _Writer:
    def __init__(self, program: ir.Program, emit_src: bool):
        self.program = program
        self.emit_src = emit_src
        self.names = _Names()
        self.lines: list[str] = []
        self.frames: dict[str, Pose | None] = {}  # declared REPERE variables and their initial poses
        self.objects: dict[str, str] = {}  # OBJET variable -> solid
        self.scratch: dict[str, str] = {}  # other variables the writer needs -> type
        self.diagnostics: list[Diagnostic] = []
        self.max_table = 1
        self.max_planes = self.max_locked = 0  # plans()'s tables: declared when used
        self.counters: list[str] = []
        self.speed: float | None = None
        self.mode: str | None = None
        self.indent = 1

    # -- output helpers --------------------------------------------------------------------------
    def say(self, text: str) -> None:
        self.lines.append("  " * self.indent + text)

    def frame(self, name: str, pose: Pose | None = None) -> str:
        ident = self.names(name)
        if ident not in self.frames and ident not in self.objects:
            self.frames[ident] = pose
        return ident

    def solid(self, name: str) -> str:
        """The OBJET variable of a solid."""
        ident = self.names(name)
        self.objects.setdefault(ident, name)
        return ident

    def var_scratch(self, name: str, typ: str) -> str:
        ident = self.names(name)
        self.scratch.setdefault(ident, typ)
        return ident

    def target(self, pose: Pose) -> str:
        return self.frame(f"cible{len([f for f in self.frames if f.startswith('cible')]) + 1}", pose)

    def source_comment(self, n: ir.Node) -> None:
        if self.emit_src and n.span is not None:
            text = " ".join(re.sub(r";[^\n]*", " ", n.span.text).split())
            if len(text) > 100:
                text = text[:99] + "…"
            self.say(f"{{ ligne {n.line}: {text.replace('{', '(').replace('}', ')')} }}")

    def settings(self, speed: float, mode: str | None) -> None:
        if speed != self.speed:
            self.say(f"VITESSE({num(speed)}) ;")
            self.speed = speed
        if mode is not None and mode != self.mode:
            self.say(f"MODE {mode} ;")
            self.mode = mode

    def forget_settings(self) -> None:
        """Control flow: the speed and mode here depend on the path taken."""
        self.speed = self.mode = None

    def check(self, n: ir.Node, what: str) -> None:
        self.say(f"SI iret = 0 ALORS ECHEC({n.line or 0}, {string(what)}) FINSI ;")

    def arm(self, guards) -> bool:
        """``armer``: the GARDE contacts among ``guards``, watched by the next motion function (which
        returns 2 when one of them stops it); whether there were any."""
        garde = [g for g in guards if g.garde]
        if not garde:
            return False
        self.max_table = max(self.max_table, len(garde))
        for i, g in enumerate(garde, start=1):
            self.say(f"tabcapt[{i}] := {g.sensor} ; tabseuil[{i}] := {num(g.threshold)} ;")
        self.say(f"armer({len(garde)}, tabcapt, tabseuil) ;")
        return True

    def guard_var(self) -> str:
        """The BOOLEEN that ``(GARDE-ACTIVE)`` reads (FAUX until a GARDE contact stops a motion)."""
        return self.var_scratch("garde", D.BOOL)

    def tables(self, triples) -> str:
        """Fill tabcapt/tabseuil/tabvap; the count to pass (thesis §4.3.1)."""
        self.max_table = max(self.max_table, len(triples))
        for i, m in enumerate(triples, start=1):
            self.say(f"tabcapt[{i}] := {m.sensor} ; tabseuil[{i}] := {num(m.threshold)} ; tabvap[{i}] := "
                     f"{vect(m.direction)} ;")
        return str(len(triples))

    def planes(self, n: ir.Contact) -> None:
        """``plans``: the planes of the contact and of the kept ones, and the rotations these forbid, for
        the next contact function (docs/lm.md)."""
        kept = n.maintained
        if n.normal is None or not kept or any(m.normal is None for m in kept):
            return
        locked = [v for m in kept for v in m.locked]
        self.max_planes = max(self.max_planes, len(kept))
        self.max_locked = max(self.max_locked, len(locked))
        for i, m in enumerate(kept, start=1):
            self.say(f"tabnrm[{i}] := {vect(m.normal)} ;")
        for i, v in enumerate(locked, start=1):
            self.say(f"tabbloq[{i}] := {vect(v)} ;")
        self.say(f"plans({vect(n.normal)}, {len(kept)}, tabnrm, {len(locked)}, tabbloq) ;")

    def owner(self, solid: str | None) -> str:
        return self.solid(solid) if solid is not None else "STATION"

    # -- expressions -------------------------------------------------------------------------------
    def expr(self, e) -> str:
        if isinstance(e, ir.ENum):
            return num(e.value)
        if isinstance(e, ir.EVar):
            return self.var(e.name)
        if isinstance(e, ir.ESensor):
            return D.SENSORS[e.index]
        if isinstance(e, ir.ETrue):
            return "VRAI"
        if isinstance(e, ir.EGuard):
            return self.guard_var()
        if isinstance(e, ir.EBin):
            return f"({self.expr(e.left)} {e.op} {self.expr(e.right)})"
        if isinstance(e, ir.ECmp):
            return f"({self.expr(e.left)} {e.op} {self.expr(e.right)})"
        if isinstance(e, ir.ENot):
            return f"(NON {self.expr(e.operand)})"
        if isinstance(e, (ir.EAnd, ir.EOr)):
            op = " ET " if isinstance(e, ir.EAnd) else " OU "
            return "(" + op.join(self.expr(o) for o in e.operands) + ")"
        if isinstance(e, ir.EVec):
            return f"VECT({self.expr(e.x)}, {self.expr(e.y)}, {self.expr(e.z)})"
        if isinstance(e, ir.EVerify):
            return "(" + " ET ".join(self.verify(r, e) for r in e.relations) + ")"
        if isinstance(e, ir.EEntityVector):
            ent = e.entity
            v = ent.direction if ent.direction is not None else ent.point
            return f"DIRECTION({self.owner(ent.solid)}, {vect(v)})"
        raise TypeError(e)  # pragma: no cover

    def var(self, key: str) -> str:
        return self.names("var " + key)

    def verify(self, r: ir.RelRef, e: ir.EVerify) -> str:
        def ref(ent: ir.EntityRef) -> str:
            owner = self.owner(ent.solid)
            if ent.kind == "frame":  # the frame itself: its pose in its solid
                assert ent.quaternion is not None  # a frame's orientation
                frame = Pose.from_quaternion(ent.quaternion, ent.point)
                return f"'repere', {owner} * {transform(frame)}, {vect(np.zeros(3))}, {vect(np.zeros(3))}"
            d = ent.direction if ent.direction is not None else np.zeros(3)
            return f"'{_KIND_NAMES[ent.kind, ent.real]}', {owner}, {vect(ent.point)}, {vect(d)}"
        return f"VRFREL({ref(r.a)}, {ref(r.b)}, {num(e.tol_mm)}, {num(e.tol_rad)})"

    # -- nodes -------------------------------------------------------------------------------------
    def nodes(self, nodes) -> None:
        last = None
        for n in nodes:
            if n.span is not None and (last is None or n.span != last):
                self.source_comment(n)
                last = n.span
            try:
                _HANDLERS[type(n)](self, n)
            except _Refuse as r:
                self.diagnostics.append(Diagnostic(
                    Severity.ERROR, codes.LM_CANNOT_EXPRESS_MOTION, f"the LM target cannot express this: {r}", n.span,
                    help="compile with --target ir for the simulator"))

    def n_MoveFrame(self, n: ir.MoveFrame) -> None:
        self.settings(n.speed, n.mode)
        if n.contact_start:  # a contact's approach: the contact's motion is counted from here
            self.say(f"{self.var_scratch('pdep', D.FRAME)} := ROBOT ;")
        mobile = "ROBOT"
        fit = n.frame_in_tool
        if n.frame not in ("robot", self.program.tool_frame):
            mobile = "nvrep" if n.frame == "nv-rep-dep" else self.frame(n.frame)
        if n.target is not None:
            if n.target_frame is not None:  # frame on frame, as §3.2 writes it: where the mobile frame goes
                goal_pose = n.target_frame_pose
                assert goal_pose is not None  # the lowering gives the target frame's pose with its name
            else:  # an absolute target of the mobile frame
                goal_pose = concat(fit, n.target)
            if n.anchor is not None:  # relative to a solid CORRIGER may correct: it follows that solid
                assert n.anchor_pose is not None  # ir.verify: an anchored MoveFrame has the anchor's pose
                goal = f"{self.solid(n.anchor)} * {transform(concat(goal_pose, n.anchor_pose.inverse()))}"
            elif n.target_frame is not None:
                goal = self.frame(n.target_frame, goal_pose)
            else:
                goal = self.target(goal_pose)
            stem = goal if n.anchor is None else "cible"
            vias = [self.frame(f"{stem}_via{i}", concat(fit, p)) for i, p in enumerate(n.via, start=1)]
            self._move(n, mobile, "A", goal, vias)
            return
        assert n.relative is not None  # ir.verify: a relative transform or a target
        if _is_identity(n.relative) and not n.guards:
            self.say("{ deja en situation : pas de mouvement }")
            return
        self._move(n, mobile, "DE", transform(n.relative))

    def _move(self, n: ir.MoveFrame, mobile: str, verb: str, goal: str, vias=()) -> None:
        """``DEPLACER mobile A|DE goal`` (or ``dplgarde`` with guards), the moved frame bound to the robot
        for the move when it is not the robot's own (§3.2, §4.2.1)."""
        if mobile != "ROBOT":
            self.say(f"LIER {mobile} A ROBOT PAR {transform(n.frame_in_tool)} ;")
        if n.guards:  # dplgarde stops when a sensor passes its threshold; through each VIA frame in turn
            own = [g for g in n.guards if not g.garde]
            # a motion guarded by its GARDE alone passes the GARDE as its own guards (dplgarde returns 1
            # when one stops it); with an approach's own guard as well, the GARDE is armed (returns 2)
            only_garde = not own
            steps = list(vias) + [goal]
            for k, step in enumerate(steps):
                armed = False if only_garde else self.arm(n.guards)
                mine = list(n.guards) if only_garde else own
                self.max_table = max(self.max_table, len(mine))
                for i, g in enumerate(mine, start=1):
                    self.say(f"tabcapt[{i}] := {g.sensor} ; tabseuil[{i}] := {num(g.threshold)} ;")
                self.say(f"iret := dplgarde({mobile}, {step}, {len(mine)}, tabcapt, tabseuil) ;")
                if only_garde:
                    self.say(f"{self.guard_var()} := (iret = 1) ;")
                elif armed:
                    self.say(f"{self.guard_var()} := (iret = 2) ;")
                if k + 1 < len(steps):
                    self.say("SI iret = 0 ALORS")
                    self.indent += 1
            for _ in steps[1:]:
                self.indent -= 1
                self.say("FINSI ;")
        else:
            via = (" VIA " + " ".join(vias)) if vias else ""
            self.say(f"DEPLACER {mobile} {verb} {goal}{via} ;")
        if mobile != "ROBOT":
            self.say(f"DELIER {mobile} ;")

    def n_MoveJoints(self, n: ir.MoveJoints) -> None:
        self.settings(n.speed, None)
        self.say("DEPLACER-AXES A " + ", ".join(num(v) for v in n.values) + " ;")

    def n_Gripper(self, n: ir.Gripper) -> None:
        self.say(f"{n.action} ;")

    def n_Bind(self, n: ir.Bind) -> None:
        to = "ROBOT" if n.to == self.program.tool else self.solid(n.to)
        self.say(f"LIER {self.solid(n.obj)} A {to} ;")

    def n_Unbind(self, n: ir.Unbind) -> None:
        self.say(f"DELIER {self.solid(n.obj)} ;")

    def n_Contact(self, n: ir.Contact) -> None:
        self.settings(ir.SPEED_FINE, "CARTESIEN")
        start = self.var_scratch("pdep", D.FRAME) if n.places else None
        if start and not n.approach:
            self.say(f"{start} := ROBOT ;")
        direction = np.asarray(n.direction, float)
        k = int(np.argmax(np.abs(direction)))
        aligned = abs(abs(float(direction[k])) - 1.0) < SAME_DIRECTION
        if n.rotation is None and aligned and (direction[k] > 0) == (n.threshold > 0):
            raise _Refuse(f"a threshold of {n.threshold:g} seeks the contact the other way (docs/lm.md, the sign rule)")
        if n.moment_limit != D.MOMENT:
            raise _Refuse(f"the contact functions cancel moments below {D.MOMENT:g} N·m, not {n.moment_limit:g}")
        seuil, dismax = num(n.threshold), num(n.dis_max)
        armed = self.arm(n.guards)
        count = self.tables(n.maintained) if n.maintained else "0"
        self.planes(n)
        tabs = f"{count}, tabcapt, tabseuil, tabvap"
        frame = transform(Pose.from_translation(n.rotation_frame))
        axis = vect(D.axis_of(direction, n.threshold))  # the sign rule: motion = −sign(seuil)·axis
        thesis_eps = n.eps == D.EPS
        if n.rotation is not None:  # SUIVANT imposed a rotation: about nvrep's z axis, placed on it
            R, _, _ = rotation_between(np.array([0.0, 0.0, 1.0]), np.asarray(n.rotation, float))
            place = Pose(R, np.asarray(n.rotation_point, float))
            self.say(f"LIER nvrep A ROBOT PAR {transform(place)} ;")
            self.say(f"iret := fcorr(nvrep, {n.sensor}, {seuil}, {num(n.dis_max * RAD)}, {num(n.eps)}, {tabs}) ;")
            self.say("DELIER nvrep ;")
        elif n.kind == "point-plane":
            if not aligned or n.sensor != k or (n.maintained and not thesis_eps):
                self.say(f"iret := fcorfv(ROBOT, {n.sensor}, {axis}, {seuil}, {dismax}, {num(n.eps)}, {tabs}) ;")
            elif n.maintained:
                self.say(f"iret := ctcptpl({n.sensor}, {seuil}, {dismax}, {tabs}) ;")
            else:
                self.say(f"iret := fcorf(ROBOT, {n.sensor}, V{'XYZ'[k]}, {seuil}, {dismax}, {num(n.eps)}) ;")
        else:
            if not thesis_eps:
                raise _Refuse(f"line and plane contacts use a margin of {D.EPS:g} N, not {n.eps:g}")
            if n.sensor != k and aligned:
                raise _Refuse(f"a contact along {'xyz'[k]} watched by sensor {n.sensor}")
            if n.kind == "line-plane":
                assert n.irot is not None  # ir.verify: a line-plane contact has its irot
                i, j = D.IRS[n.irot]
                if not aligned or "xyz".index(i) != k:
                    self.say(f"iret := drteplv({frame}, {n.sensor}, {axis}, {seuil}, {dismax}, {n.irot}, {tabs}) ;")
                elif n.maintained:
                    self.say(f"iret := ctctdrpl({frame}, {seuil}, {dismax}, {n.irot}, {tabs}) ;")
                else:
                    self.say(f"iret := drtepl{i}{j}({frame}, {seuil}, {dismax}) ;")
            else:
                turn = n.axis if n.axis is not None else k
                if not aligned or turn != k:
                    self.say(f"iret := contactv({frame}, {n.sensor}, {axis}, {seuil}, {dismax}, {tabs}) ;")
                elif n.maintained:
                    self.say(f"iret := ctctplpl({frame}, {n.sensor}, {seuil}, {dismax}, {tabs}) ;")
                else:
                    self.say(f"iret := contact{'xyz'[k]}({frame}, {seuil}, {dismax}) ;")
        if armed:
            self.say(f"{self.guard_var()} := (iret = 2) ;")
        sought = n.solved.residuals[n.sought][0] if n.solved and len(n.solved.residuals) > n.sought else n.kind
        self.check(n, f"contact {sought}")
        if n.places:  # the contact is made: its fixed side moves by what the mover found beyond its nominal motion
            assert n.nominal is not None  # ir.verify
            back = transform(n.nominal.inverse())
            placed = " ; ".join(f"{self.solid(s)} := ROBOT * (INVERSE({start}) * ({back} * {self.solid(s)}))"
                                for s in n.places)
            self.say(f"SI iret = 1 ALORS {placed} FINSI ;" if armed else f"{placed} ;")

    def n_Effort(self, n: ir.Effort) -> None:
        self.max_table = max(self.max_table, len(n.conditions))
        for i, (sensor, value) in enumerate(n.conditions, start=1):
            self.say(f"tabcapt[{i}] := {sensor} ; tabseuil[{i}] := {self.expr(value)} ;")
        self.say(f"iret := effort(ROBOT, {vect(n.direction)}, {len(n.conditions)}, tabcapt, tabseuil, "
                 f"{num(n.dis_max)}) ;")
        self.check(n, "EFFORT")

    def n_BreakContact(self, n: ir.BreakContact) -> None:
        self.settings(ir.SPEED_FINE, "CARTESIEN")
        if n.maintained and n.eps != D.EPS:
            raise _Refuse(f"sprctct makes its contacts again with a margin of {D.EPS:g} N, not {n.eps:g}")
        count = self.tables(n.maintained)
        self.say(f"iret := sprctct({vect(n.direction)}, {num(n.distance)}, {count}, tabcapt, tabseuil, tabvap) ;")
        if n.maintained:
            self.check(n, "SUPPRIMER-C")

    def n_Correct(self, n: ir.Correct) -> None:
        """The sequence of docs/ir.md: evaluate, no move if zero, back off, move, correct the model."""
        direction, amplitude = ir.constant(n.direction), ir.constant(n.amplitude)
        point = ir.constant(n.point) if n.point is not None else np.zeros(3)
        known = isinstance(direction, np.ndarray) and amplitude is not None and not isinstance(amplitude, np.ndarray)
        known = known and isinstance(point, np.ndarray)
        if known and (float(np.linalg.norm(direction)) == 0 or amplitude == 0):
            self.say("{ CORRIGER d'amplitude nulle : pas de mouvement }")
            return
        if known:
            d, a, p = vect(direction), num(amplitude), vect(point)
        else:  # evaluated before anything moves: the readings are those of now
            d = self.var_scratch("dcorr", D.VEC)
            a = self.var_scratch("acorr", D.REAL)
            self.say(f"{d} := {self.expr(n.direction)} ;")
            self.say(f"{a} := {self.expr(n.amplitude)} ;")
            p = "VECT(0.000000, 0.000000, 0.000000)"
            if n.point is not None:
                p = self.var_scratch("pcorr", D.VEC)
                self.say(f"{p} := {self.expr(n.point)} ;")
            self.say(f"SI (NORME({d}) > 0.000000) ET ({a} <> 0.000000) ALORS")
            self.indent += 1
        self.settings(ir.SPEED_FINE, "CARTESIEN")
        self.say(f"SI NORME(VECT(FX, FY, FZ)) > {num(n.back_off_above)} ALORS")
        self.say(f"  DEPLACER ROBOT DE TRANSLAT(VECT(FX, FY, FZ), {num(n.back_off_mm)}) ;")
        self.say("FINSI ;")
        before = self.var_scratch("avant", D.FRAME) if n.corrects else None
        if before:
            self.say(f"{before} := ROBOT ;")
        if n.rotation:
            self.say(f"LIER nvrep A ROBOT PAR TRANSLAT({p}, NORME({p})) ;")
            degrees = num(amplitude * RAD) if known else f"({a} * {num(RAD)})"  # ROT takes degrees
            self.say(f"DEPLACER nvrep DE ROT({d}, {degrees}) ;")
            self.say("DELIER nvrep ;")
        else:
            self.say(f"DEPLACER ROBOT DE TRANSLAT({d}, {a}) ;")
        for name in n.corrects:  # the fixed side is where the correction found it
            f = self.solid(name)
            self.say(f"{f} := ROBOT * (INVERSE({before}) * {f}) ;")
        if not known:  # a zero direction or amplitude read at run time moves nothing and sets no speed
            self.indent -= 1
            self.say("FINSI ;")
            self.forget_settings()

    def n_RuntimeSolve(self, n: ir.RuntimeSolve) -> None:
        self.diagnostics.append(Diagnostic(
            Severity.ERROR, codes.LM_CANNOT_SOLVE_AT_RUN_TIME,
            "the LM target cannot solve a situation at run time", n.span,
            notes=("after the loops and conditions before it the mover's pose is known only at run time, and "
                   "this situation leaves it some freedom",),
            help="add relations until the situation fixes all six degrees of freedom (then it is an absolute "
                 "target), or compile with --target ir for the simulator"))

    def n_Save(self, n: ir.Save) -> None:
        self.say(f"SAUVER({string(n.path)}) ;" if n.path is not None else "SAUVER ;")

    def n_Restore(self, n: ir.Restore) -> None:
        self.say(f"CHARGER({string(n.path)}) ;" if n.path is not None else "CHARGER ;")

    def n_WriteHistory(self, n: ir.WriteHistory) -> None:
        self.say("HISTORIQUE ;  { FIN-GEO : fin de session }")

    def n_Assign(self, n: ir.Assign) -> None:
        self.say(f"{self.var(n.var)} := {self.expr(n.value)} ;")

    def n_Verify(self, n: ir.Verify) -> None:
        self.say(f"{self.var_scratch('vrf', D.BOOL)} := {self.expr(n.test)} ;")

    def n_While(self, n: ir.While) -> None:
        counter = self.names(f"nit{len(self.counters) + 1}")
        self.counters.append(counter)
        cond = self.expr(n.condition)
        self.say(f"{counter} := 0 ;")
        self.say(f"TANTQUE {cond} ET ({counter} < {n.max_iterations}) FAIRE")
        self.indent += 1
        self.forget_settings()  # the body also starts where its last iteration left them
        self.say(f"{counter} := {counter} + 1 ;")
        self.nodes(n.body)
        self.indent -= 1
        self.say("FINFAIRE ;")
        self.forget_settings()
        self.say(f"SI {cond} ALORS ECHEC({n.line or 0}, {string(f'TANTQUE: {n.max_iterations} iterations')}) FINSI ;")

    def n_Cond(self, n: ir.Cond) -> None:
        depth = 0
        for k, (test, body) in enumerate(n.clauses):
            if test is None:
                self.say("SINON")
            else:
                self.say(("SI " if k == 0 else "SINON SI ") + f"{self.expr(test)} ALORS")
                if k > 0:
                    depth += 1
            self.indent += 1
            self.forget_settings()
            self.nodes(body)
            self.indent -= 1
        self.say("FINSI" + " FINSI" * depth + " ;")
        self.forget_settings()

    # -- the whole program -----------------------------------------------------------------------
    def write(self, world: str | None) -> str:
        for name, _pose, _ in self.program.solids:
            if name != self.program.tool:
                self.solid(name)
        self.nodes(self.program.body)
        body, self.lines = self.lines, []
        p = self.program
        self.indent = 0
        self.say(f"{{ LM program written by lmobjc from {p.name}.lmo }}")
        self.say("{ lengths in mm, angles in degrees; frames relative to STATION; ROBOT is the tool frame }")
        self.say(f"PROGRAMME {self.names('prog ' + p.name)} ;")
        if world is not None:
            self.say(f"MONDE {string(world)} ;")
        self.say("VAR")
        self.indent = 1
        self.say("iret : ENTIER ;")
        for counter in self.counters:
            self.say(f"{counter} : ENTIER ;")
        for key, kind in p.variables:
            self.say(f"{self.var(key)} : {_TYPES[kind]} ;")
        for ident, typ in self.scratch.items():
            self.say(f"{ident} : {typ} ;")
        self.say(f"tabcapt : TABLEAU [1..{self.max_table}] DE ENTIER ;")
        self.say(f"tabseuil : TABLEAU [1..{self.max_table}] DE REEL ;")
        self.say(f"tabvap : TABLEAU [1..{self.max_table}] DE VECTEUR ;")
        if self.max_planes:
            self.say(f"tabnrm : TABLEAU [1..{self.max_planes}] DE VECTEUR ;")
            self.say(f"tabbloq : TABLEAU [1..{max(1, self.max_locked)}] DE VECTEUR ;")
        self.say("nvrep : REPERE ;")
        for ident, solid in self.objects.items():
            self.say(f"{ident} : OBJET {string(solid)} ;")
        frames = list(self.frames)
        for f in frames:
            self.say(f"{f} : REPERE ;")
        self.indent = 0
        self.say("DEBUT")
        self.indent = 1
        starts = {name: pose for name, pose, _ in p.solids}
        for ident, solid in self.objects.items():  # the model the program was compiled with
            self.say(f"{ident} := REPERE({vect(starts[solid].t)}, {quat(starts[solid].quaternion())}) ;")
        for f in frames:
            pose = self.frames[f]
            if pose is not None:
                self.say(f"{f} := REPERE({vect(pose.t)}, {quat(pose.quaternion())}) ;")
        if "garde" in self.names.by_source and self.names("garde") in self.scratch:
            self.say(f"{self.names('garde')} := FAUX ;")
        header = self.lines
        return "\n".join(header + body + ["FIN ."]) + "\n"


_TYPES = {"number": "REEL", "boolean": "BOOLEEN", "vector": "VECTEUR"}
#: VRFREL's entity kinds (a real face's normal is oriented, an AXE's direction too)
_KIND_NAMES = {(ir_kind, real): name for name, (ir_kind, real) in D.ENTITY_KINDS.items() if name != "repere"}
_KIND_NAMES["axis", True] = "axe"
#: the writer of each node type (each takes its own type: Any, as the table's values must all fit one type)
_HANDLERS: dict[type[ir.Node], Callable[[_Writer, Any], None]] = {
    ir.MoveFrame: _Writer.n_MoveFrame, ir.MoveJoints: _Writer.n_MoveJoints, ir.Gripper: _Writer.n_Gripper,
    ir.Bind: _Writer.n_Bind, ir.Unbind: _Writer.n_Unbind, ir.Contact: _Writer.n_Contact,
    ir.Effort: _Writer.n_Effort, ir.BreakContact: _Writer.n_BreakContact, ir.Correct: _Writer.n_Correct,
    ir.RuntimeSolve: _Writer.n_RuntimeSolve, ir.Save: _Writer.n_Save, ir.Restore: _Writer.n_Restore,
    ir.WriteHistory: _Writer.n_WriteHistory, ir.Assign: _Writer.n_Assign, ir.Verify: _Writer.n_Verify,
    ir.While: _Writer.n_While, ir.Cond: _Writer.n_Cond}


def emit(program: ir.Program, out, *, emit_src: bool = False, out_dir=None) -> list:
    w = _Writer(program, emit_src)
    text = w.write(ir.world_reference(program, out_dir))
    if any(d.is_error for d in w.diagnostics):
        return w.diagnostics
    out.write(text)
    return w.diagnostics
