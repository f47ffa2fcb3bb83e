"""``--target lm``: an LM program (SPEC §6.1; the dialect is documented in docs/lm.md).

The output is deterministic: numbers have six decimals, names are sanitised the same way every time,
declarations come in a fixed order. ``ROBOT`` is the tool frame. After every contact call the program
checks ``iret`` and stops (``ECHEC``) when the contact failed (thesis §4.4: the next motion runs only if
the previous one succeeded). A run-time Solve cannot be written in LM: it is diagnostic E901.
"""

from __future__ import annotations

import math
import re
import unicodedata

import numpy as np

from lmobj.compiler import ir
from lmobj.compiler.diagnostics import Diagnostic, Severity
from lmobj.compiler.geometry import Pose

RAD = 180.0 / math.pi
SPEED_FINE = 0.05  # fine motions run at minimal speed (thesis §2.3.3)
IRS = {1: ("x", "y"), 2: ("x", "z"), 3: ("y", "x"), 4: ("y", "z"), 5: ("z", "x"), 6: ("z", "y")}
LM_KEYWORDS = {"robot", "station", "iret", "nvrep", "tabcapt", "tabseuil", "tabvap", "vx", "vy", "vz", "fx", "fy",
               "fz", "mx", "my", "mz", "et", "ou", "non", "vrai", "faux", "debut", "fin", "var", "programme", "si",
               "alors", "sinon", "finsi", "tantque", "faire", "finfaire"}


def num(x: float) -> str:
    s = f"{float(x):.6f}"
    return "0.000000" if s == "-0.000000" else s


def vect(v) -> str:
    return "VECT(" + ", ".join(num(c) for c in np.asarray(v, float).ravel()) + ")"


def quat(q) -> str:
    return "QUAT(" + ", ".join(num(c) for c in np.asarray(q, float).ravel()) + ")"


def _is_identity(p: Pose) -> bool:
    return float(np.linalg.norm(p.t)) < 5e-7 and float(np.abs(p.R - np.eye(3)).max()) < 1e-9


class _Names:
    """Source names to LM identifiers: accents stripped, `-` and `.` become `_`, collisions numbered."""

    def __init__(self):
        self.by_source: dict[str, str] = {}
        self.used: set[str] = set(LM_KEYWORDS)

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
    if d > 1e-9:
        parts.append(f"TRANSLAT({vect(t / d)}, {num(d)})")
    if angle > 1e-12:
        parts.append(f"ROT({vect(q[1:] / s)}, {num(angle * RAD)})")
    return " * ".join(parts) if parts else "IDENTITE"


class _Writer:
    def __init__(self, program: ir.Program, emit_src: bool):
        self.program = program
        self.emit_src = emit_src
        self.names = _Names()
        self.lines: list[str] = []
        self.frames: dict[str, Pose] = {}  # declared frames and their initial poses
        self.diagnostics: list[Diagnostic] = []
        self.max_table = 1
        self.counters: list[str] = []
        self.saves = 0
        self.last_save: dict = {}
        self.speed = None
        self.mode = None
        self.indent = 1
        self.solid_names = {name for name, _, _ in program.solids}

    # -- output helpers --------------------------------------------------------------------------
    def say(self, text: str) -> None:
        self.lines.append("  " * self.indent + text)

    def frame(self, name: str, pose: Pose | None = None) -> str:
        ident = self.names(name)
        if ident not in self.frames:
            self.frames[ident] = pose
        return ident

    def target(self, pose: Pose) -> str:
        return self.frame(f"cible{len([f for f in self.frames if f.startswith('cible')]) + 1}", pose)

    def source_comment(self, n: ir.Node) -> None:
        if self.emit_src and n.span is not None:
            text = " ".join(re.sub(r";[^\n]*", " ", n.span.text).split())
            if len(text) > 100:
                text = text[:99] + "…"
            self.say(f"{{ ligne {n.line}: {text.replace('{', '(').replace('}', ')')} }}")

    def settings(self, speed: float, mode: str) -> None:
        if speed != self.speed:
            self.say(f"VITESSE({num(speed)}) ;")
            self.speed = speed
        if mode != self.mode:
            self.say(f"MODE {mode} ;")
            self.mode = mode

    def check(self, n: ir.Node, what: str) -> None:
        self.say(f"SI iret = 0 ALORS ECHEC({n.line or 0}, '{what}') FINSI ;")

    def tables(self, triples) -> str:
        """Fill tabcapt/tabseuil/tabvap; the count to pass (thesis §4.3.1)."""
        self.max_table = max(self.max_table, len(triples))
        for i, m in enumerate(triples, start=1):
            self.say(f"tabcapt[{i}] := {m.sensor} ; tabseuil[{i}] := {num(m.threshold)} ; tabvap[{i}] := "
                     f"{vect(m.direction)} ;")
        return str(len(triples))

    # -- expressions -------------------------------------------------------------------------------
    def expr(self, e) -> str:
        if isinstance(e, ir.ENum):
            return num(e.value)
        if isinstance(e, ir.EVar):
            return self.var(e.name)
        if isinstance(e, ir.ESensor):
            return ir.SENSORS[e.index].upper()
        if isinstance(e, ir.ETrue):
            return "VRAI"
        if isinstance(e, (ir.EBin, ir.ECmp)):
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
            owner = self.frame(ent.solid) if ent.solid is not None else "STATION"
            return f"DIRECTION({owner}, {vect(ent.direction)})"
        raise TypeError(e)  # pragma: no cover

    def var(self, key: str) -> str:
        return self.names("var " + key)

    def verify(self, r: ir.RelRef, e: ir.EVerify) -> str:
        def ref(ent: ir.EntityRef) -> str:
            owner = self.frame(ent.solid) if ent.solid is not None else "STATION"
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
            getattr(self, "n_" + type(n).__name__)(n)

    def n_MoveFrame(self, n: ir.MoveFrame) -> None:
        self.settings(n.speed, n.mode)
        if n.guards:  # dplgarde stops when a sensor passes its threshold (no directions: nothing is kept)
            self.max_table = max(self.max_table, len(n.guards))
            for i, g in enumerate(n.guards, start=1):
                self.say(f"tabcapt[{i}] := {g.sensor} ; tabseuil[{i}] := {num(g.threshold)} ;")
        if n.target is not None:
            if n.target_frame is not None:  # frame on frame, as §3.2 writes it
                mobile = "ROBOT" if n.frame == self.program.tool_frame else self.frame(n.frame)
                goal = self.frame(n.target_frame, n.target_frame_pose)
            else:  # an absolute target of the tool frame
                mobile, goal = "ROBOT", self.target(n.target)
            via = ""
            if n.via:
                via = " VIA " + " ".join(self.frame(f"{goal}_via{i}", p) for i, p in enumerate(n.via, start=1))
            self._move(n, mobile, "A", goal, via)
            return
        if n.relative is not None and _is_identity(n.relative):
            self.say("{ deja en situation : pas de mouvement }")
            return
        mobile = "ROBOT"
        if n.frame not in ("robot", self.program.tool_frame):
            mobile = "nvrep" if n.frame == "nv-rep-dep" else self.frame(n.frame)
        self._move(n, mobile, "DE", transform(n.relative))

    def _move(self, n: ir.MoveFrame, mobile: str, verb: str, goal: str, via: str = "") -> None:
        """``DEPLACER mobile A|DE goal`` (or ``dplgarde`` with guards), the moved frame bound to the robot
        for the move when it is not the robot's own (§3.2, §4.2.1)."""
        if mobile != "ROBOT":
            self.say(f"LIER {mobile} A ROBOT PAR {transform(n.frame_in_tool)} ;")
        if n.guards:
            self.say(f"iret := dplgarde({mobile}, {goal}, {len(n.guards)}, tabcapt, tabseuil) ;")
        else:
            self.say(f"DEPLACER {mobile} {verb} {goal}{via} ;")
        if mobile != "ROBOT":
            self.say(f"DELIER {mobile} ;")

    def n_MoveJoints(self, n: ir.MoveJoints) -> None:
        self.settings(n.speed, self.mode or "LIBRE")
        for i, v in enumerate(n.values, start=1):  # §3.2
            self.say(f"DEPLACER-AXE {i} A {num(v)} ;")

    def n_Gripper(self, n: ir.Gripper) -> None:
        self.say(f"{n.action} ;")

    def n_Bind(self, n: ir.Bind) -> None:
        to = "ROBOT" if n.to == self.program.tool else self.frame(n.to)
        self.say(f"LIER {self.frame(n.obj)} A {to} ;")

    def n_Unbind(self, n: ir.Unbind) -> None:
        self.say(f"DELIER {self.frame(n.obj)} ;")

    def n_Contact(self, n: ir.Contact) -> None:
        self.settings(SPEED_FINE, "CARTESIEN")
        count = self.tables(n.maintained) if n.maintained else "0"
        seuil, dismax, eps = num(n.threshold), num(n.dis_max), num(n.eps)
        axis_aligned = n.axis is not None and abs(abs(float(n.direction[n.axis])) - 1.0) < 1e-9
        if n.rotation is not None:  # SUIVANT imposed a rotation: about nvrep's z axis, placed on it
            z = np.array([0.0, 0.0, 1.0])
            from lmobj.compiler.geometry import rotation_between
            R, _, _ = rotation_between(z, np.asarray(n.rotation, float))
            place = Pose(R, np.asarray(n.rotation_point, float))
            self.say(f"LIER nvrep A ROBOT PAR {transform(place)} ;")
            self.say(f"iret := fcorr(nvrep, {n.sensor}, {seuil}, {num(n.dis_max * RAD)}, {eps}, {count}, tabcapt, "
                     "tabseuil, tabvap) ;")
            self.say("DELIER nvrep ;")
        elif not axis_aligned:
            self.say(f"iret := fcorfv(ROBOT, {n.sensor}, {vect(n.direction)}, {seuil}, {dismax}, {eps}, {count}, "
                     "tabcapt, tabseuil, tabvap) ;")
        elif n.kind == "point-plane":
            if n.maintained:
                self.say(f"iret := ctcptpl({n.sensor}, {seuil}, {dismax}, {count}, tabcapt, tabseuil, tabvap) ;")
            else:
                self.say(f"iret := fcorf(ROBOT, {n.sensor}, V{'XYZ'[n.axis]}, {seuil}, {dismax}, {eps}) ;")
        elif n.kind == "line-plane":
            if n.maintained:
                self.say(f"iret := ctctdrpl({seuil}, {dismax}, {n.irot}, {count}, tabcapt, tabseuil, tabvap) ;")
            else:
                i, j = IRS[n.irot]
                self.say(f"iret := drtepl{i}{j}({transform(Pose.from_translation(n.rotation_frame))}, {seuil}, "
                         f"{dismax}) ;")
        else:
            if n.maintained:
                self.say(f"iret := ctctplpl({n.sensor}, {seuil}, {dismax}, {count}, tabcapt, tabseuil, tabvap) ;")
            else:
                self.say(f"iret := contact{'xyz'[n.axis]}({transform(Pose.from_translation(n.rotation_frame))}, "
                         f"{seuil}, {dismax}) ;")
        self.check(n, f"contact {n.solved.residuals[0][0] if n.solved and n.solved.residuals else n.kind}")

    def n_Effort(self, n: ir.Effort) -> None:
        self.max_table = max(self.max_table, len(n.conditions))
        for i, (sensor, value) in enumerate(n.conditions, start=1):
            self.say(f"tabcapt[{i}] := {sensor} ; tabseuil[{i}] := {self.expr(value)} ;")
        self.say(f"iret := effort(ROBOT, {vect(n.direction)}, {len(n.conditions)}, tabcapt, tabseuil, "
                 f"{num(n.dis_max)}) ;")
        self.check(n, "EFFORT")

    def n_BreakContact(self, n: ir.BreakContact) -> None:
        self.settings(SPEED_FINE, "CARTESIEN")
        if n.maintained:
            count = self.tables(n.maintained)
            self.say(f"iret := sprctct({vect(n.direction)}, {num(n.distance)}, {count}, tabcapt, tabseuil, tabvap) ;")
            self.check(n, "SUPPRIMER-C")
        else:
            self.say(f"DEPLACER ROBOT DE TRANSLAT({vect(n.direction)}, {num(n.distance)}) ;")

    def n_Correct(self, n: ir.Correct) -> None:
        self.settings(SPEED_FINE, "CARTESIEN")
        if n.rotation:
            if n.point is None:
                self.say("LIER nvrep A ROBOT PAR IDENTITE ;")
            elif isinstance(ir.constant(n.point), np.ndarray):
                self.say(f"LIER nvrep A ROBOT PAR {transform(Pose.from_translation(ir.constant(n.point)))} ;")
            else:
                point = self.expr(n.point)
                self.say(f"LIER nvrep A ROBOT PAR TRANSLAT({point}, NORME({point})) ;")
            self.say(f"DEPLACER nvrep DE ROT({self.expr(n.direction)}, {self.expr(n.amplitude)}) ;")
            self.say("DELIER nvrep ;")
        else:
            self.say(f"DEPLACER ROBOT DE TRANSLAT({self.expr(n.direction)}, {self.expr(n.amplitude)}) ;")

    def n_RuntimeSolve(self, n: ir.RuntimeSolve) -> None:
        self.diagnostics.append(Diagnostic(
            Severity.ERROR, "E901", "the LM target cannot solve a situation at run time", n.span,
            notes=("after the loops and conditions before it the mover's pose is known only at run time, and "
                   "this situation leaves it some freedom",),
            help="add relations until the situation fixes all six degrees of freedom (then it is an absolute "
                 "target), or compile with --target ir for the simulator"))

    def n_Save(self, n: ir.Save) -> None:
        self.saves += 1
        for name, _, _ in self.program.solids:
            if name != self.program.tool:
                self.say(f"{self.frame(f'save{self.saves}_{name}')} := {self.frame(name)} ;")
        self.last_save[n.path] = self.saves

    def n_Restore(self, n: ir.Restore) -> None:
        k = self.last_save.get(n.path)
        if k is None:
            self.say(f"CHARGER('{n.path}') ;")  # a model file of an earlier session (docs/lm.md)
            return
        for name, _, _ in self.program.solids:
            if name != self.program.tool:
                self.say(f"{self.frame(name)} := {self.frame(f'save{k}_{name}')} ;")

    def n_WriteHistory(self, n: ir.WriteHistory) -> None:
        self.say("{ FIN-GEO: fin de session }")

    def n_Assign(self, n: ir.Assign) -> None:
        self.say(f"{self.var(n.var)} := {self.expr(n.value)} ;")

    def n_Verify(self, n: ir.Verify) -> None:
        self.say(f"iret := {self.expr(n.test)} ;")

    def n_While(self, n: ir.While) -> None:
        counter = self.names(f"nit{len(self.counters) + 1}")
        self.counters.append(counter)
        cond = self.expr(n.condition)
        self.say(f"{counter} := 0 ;")
        self.say(f"TANTQUE {cond} ET ({counter} < {n.max_iterations}) FAIRE")
        self.indent += 1
        self.say(f"{counter} := {counter} + 1 ;")
        self.nodes(n.body)
        self.indent -= 1
        self.say("FINFAIRE ;")
        self.say(f"SI {cond} ALORS ECHEC({n.line or 0}, 'TANTQUE: {n.max_iterations} iterations') FINSI ;")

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
            self.nodes(body)
            self.indent -= 1
        self.say("FINSI" + " FINSI" * depth + " ;")

    # -- the whole program -----------------------------------------------------------------------
    def write(self) -> str:
        for name, pose, _ in self.program.solids:
            if name != self.program.tool:
                self.frame(name, pose)
        self.nodes(self.program.body)
        body, self.lines = self.lines, []
        p = self.program
        self.indent = 0
        self.say(f"{{ LM program written by lmobjc from {p.name}.lmo, world {p.world or '(none)'} }}")
        self.say("{ lengths in mm, angles in degrees; frames relative to STATION; ROBOT is the tool frame }")
        self.say(f"PROGRAMME {self.names('prog ' + p.name)} ;")
        self.say("VAR")
        self.indent = 1
        self.say("iret : ENTIER ;")
        for counter in self.counters:
            self.say(f"{counter} : ENTIER ;")
        for key, kind in p.variables:
            self.say(f"{self.var(key)} : {_TYPES[kind]} ;")
        self.say(f"tabcapt : TABLEAU [1..{self.max_table}] DE ENTIER ;")
        self.say(f"tabseuil : TABLEAU [1..{self.max_table}] DE REEL ;")
        self.say(f"tabvap : TABLEAU [1..{self.max_table}] DE VECTEUR ;")
        frames = list(self.frames)
        self.say("nvrep : REPERE ;")
        for f in frames:
            self.say(f"{f} : REPERE ;")
        self.indent = 0
        self.say("DEBUT")
        self.indent = 1
        for f in frames:
            pose = self.frames[f]
            if pose is not None:
                self.say(f"{f} := REPERE({vect(pose.t)}, {quat(pose.quaternion())}) ;")
        header = self.lines
        return "\n".join(header + body + ["FIN ."]) + "\n"


_TYPES = {"number": "REEL", "boolean": "BOOLEEN", "vector": "VECTEUR"}
#: VRFREL's entity kinds: a real face's normal is oriented, an AXE's direction too
_KIND_NAMES = {("point", True): "sommet", ("point", False): "point", ("line", True): "arete",
               ("line", False): "droite", ("axis", False): "axe", ("axis", True): "axe",
               ("plane", True): "face", ("plane", False): "plan"}


def emit(program: ir.Program, out, *, emit_src: bool = False) -> list:
    w = _Writer(program, emit_src)
    text = w.write()
    if any(d.is_error for d in w.diagnostics):
        return w.diagnostics
    out.write(text)
    return w.diagnostics
