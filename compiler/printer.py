"""AST -> source text: ``format_program(program)`` and ``format_world(world_file)``.

The output is canonical (keywords in capitals without accents, one top-level form per line, nested
instruction bodies indented, clauses in the order of the thesis's grammar) and parses back to an equal
AST: ``parse(format(ast)) == ast``. Names and numbers keep their spelling.
"""

from __future__ import annotations

from . import ast

_PREC = {"+": 1, "-": 1, "*": 2, "/": 2}


def format_program(program: ast.Program) -> str:
    return "".join(_instruction(i, 0) + "\n" for i in program.instructions)


def format_world(world: ast.WorldFile) -> str:
    return "".join(_world_form(f) + "\n" for f in world.forms)


# -- leaves ----------------------------------------------------------------------------------------

def _number(n: ast.Number) -> str:
    if n.text:
        return n.text
    v = n.value
    return str(int(v)) if v == int(v) and abs(v) < 1e15 else repr(v)


def _string(s: ast.StringLit) -> str:
    return '"' + s.value.replace("\\", "\\\\").replace('"', '\\"') + '"'


# -- expressions -----------------------------------------------------------------------------------

def _prec(e: ast.Expr) -> int:
    if isinstance(e, ast.Compare):
        return 0
    if isinstance(e, ast.BinOp):
        return _PREC[e.op]
    return 3


def expr(e: ast.Expr) -> str:
    """An expression where the grammar accepts a whole ``expr`` (infix allowed)."""
    if isinstance(e, ast.Compare):
        return f"{_operand(e.left, 1)} {e.op} {_operand(e.right, 1)}"
    if isinstance(e, ast.BinOp):
        p = _PREC[e.op]
        return f"{_operand(e.left, p)} {e.op} {_operand(e.right, p + 1)}"
    return atom(e)


def _operand(e: ast.Expr, min_prec: int) -> str:
    return expr(e) if _prec(e) >= min_prec else f"({expr(e)})"


def atom(e: ast.Expr) -> str:
    """An expression written so that it stands alone (parenthesised when infix)."""
    if isinstance(e, ast.Number):
        return _number(e)
    if isinstance(e, ast.Var):
        return e.name.text
    if isinstance(e, ast.Sensor):
        return e.axis
    if isinstance(e, ast.TrueLit):
        return "T"
    if isinstance(e, ast.GuardActive):
        return "(GARDE-ACTIVE)"
    if isinstance(e, ast.VectorLit):
        return "(" + " ".join(atom(c) for c in e.items) + ")"
    if isinstance(e, ast.Not):
        return f"(NON {atom(e.operand)})"
    if isinstance(e, ast.And):
        return "(ET " + " ".join(atom(o) for o in e.operands) + ")"
    if isinstance(e, ast.Or):
        return "(OU " + " ".join(atom(o) for o in e.operands) + ")"
    if isinstance(e, ast.Vrf):
        return f"(VRF-SITUATION {situation(e.situation)})"
    return f"({expr(e)})"


# -- situations, transformations, directions -------------------------------------------------------

def situation(s: ast.Situation) -> str:
    if isinstance(s, ast.Relation):
        return f"({s.left.text} SUR {s.right.text})"
    if isinstance(s, ast.RelationList):
        return "(" + " ".join(situation(r) for r in s.relations) + ")"
    if isinstance(s, ast.SituationRef):
        return s.name.text
    if isinstance(s, ast.JointCoords):
        return "(" + " ".join(_number(v) for v in s.values) + ")"
    return f"({s.frame.text} {transform(s.transform)})"


def transform(t: ast.Transform) -> str:
    if isinstance(t, ast.Translat):
        return f"(TRANSLAT {atom(t.vector)} {atom(t.distance)})"
    if isinstance(t, ast.Rot):
        return f"(ROT {atom(t.vector)} {atom(t.angle)})"
    if isinstance(t, ast.Trsf):
        return f"(TRSF {atom(t.translation)} (" + " ".join(atom(q) for q in t.quaternion) + "))"
    return "(COMPOSE " + " ".join(transform(i) for i in t.items) + ")"


def direction(d: ast.Direction) -> str:
    if isinstance(d, ast.DirVector):
        return expr(d.vector)
    if isinstance(d, ast.DirAxis):
        return f"({atom(d.point)} {atom(d.vector)})"
    if isinstance(d, ast.DirTranslation):
        return f"(TRANSLATION :VECT {atom(d.vector)})"
    axis = d.axis
    if isinstance(axis, ast.MakeAxe):
        return f"(ROTATION :AXE (MAKE-AXE :PT {atom(axis.point)} :VECT {atom(axis.vector)}))"
    return f"(ROTATION :AXE {atom(axis)})"


def _via_item(item) -> str:
    if isinstance(item, ast.ConfigList):
        return "(" + " ".join(n.text for n in item.names) + ")"
    return situation(item)


# -- instructions ----------------------------------------------------------------------------------

def _clauses(ins) -> list[str]:
    out = []
    via = getattr(ins, "via", None)
    if via is not None:
        out.append("(VIA " + " ".join(_via_item(i) for i in via.items) + ")")
    suivant = getattr(ins, "suivant", None)
    if suivant is not None:
        out.append(f"(SUIVANT {direction(suivant.direction)})")
    maintenir = getattr(ins, "maintenir", None)
    if maintenir is not None:
        out.append(f"(MAINTENIR {situation(maintenir.situation)})")
    effort = getattr(ins, "effort", None)
    if effort is not None:
        out.append("(EFFORT (" + " ".join(f"({expr(c)})" for c in effort.conditions) + "))")
    amplitude = getattr(ins, "amplitude", None)
    if amplitude is not None:
        out.append(f"(AMPLITUDE {expr(amplitude.value)})")
    garde = getattr(ins, "garde", None)
    if garde is not None:
        out.append(f"(GARDE {situation(garde.situation)})")
    return out


def _test(e: ast.Expr) -> str:
    return atom(e)


def _instruction(ins: ast.Instruction, indent: int) -> str:
    pad = " " * indent
    keyword = ast.KEYWORDS[type(ins)]
    if isinstance(ins, (ast.InitGeo, ast.SauvegardeBase, ast.RestaurationBase)):
        return pad + f"({keyword}" + (f" {_string(ins.path)}" if ins.path else "") + ")"
    if isinstance(ins, ast.FinGeo):
        return pad + "(FIN-GEO)"
    if isinstance(ins, ast.Assign):
        return pad + f"({ins.target.text} = {expr(ins.value)})"
    if isinstance(ins, ast.SituationDef):
        return pad + f"(SITUATION {ins.name.text} {situation(ins.situation)})"
    if isinstance(ins, ast.VrfStatement):
        return pad + f"(VRF-SITUATION {situation(ins.situation)})"
    if isinstance(ins, ast.Assembler):
        return pad + "(ASSEMBLER (" + " ".join(n.text for n in ins.objects) + "))"
    if isinstance(ins, ast.TantQue):
        head = pad + f"(TANTQUE {_test(ins.condition)} FAIRE"
        return _block(head, ins.body, indent + 2) + ")"
    if isinstance(ins, ast.Cond):
        lines = []
        for k, clause in enumerate(ins.clauses):
            lead = pad + "(COND " if k == 0 else pad + "      "
            test = "SINON" if clause.test is None else _test(clause.test)
            lines.append(_block(lead + "(" + test, clause.body, indent + 8) + ")")
        return "\n".join(lines) + ")"
    sit = ins.contact if isinstance(ins, (ast.RealiserC, ast.SupprimerC)) else ins.situation
    parts = [f"({keyword}", situation(sit)]
    if isinstance(ins, ast.Saisir) and ins.object is not None:
        parts.append(ins.object.text)
    if isinstance(ins, (ast.Saisir, ast.Lacher)) and ins.action is not None:
        parts.append(ins.action)
    parts.extend(_clauses(ins))
    return pad + " ".join(parts) + ")"


def _block(head: str, body, indent: int) -> str:
    if not body:
        return head
    return head + "\n" + "\n".join(_instruction(i, indent) for i in body)


# -- worlds ----------------------------------------------------------------------------------------

def _pose(p: ast.Pose) -> str:
    if isinstance(p, ast.PoseTranslation):
        return atom(p.translation)
    if isinstance(p, ast.PoseQuaternion):
        return atom(p.translation) + " (" + " ".join(atom(q) for q in p.quaternion) + ")"
    if isinstance(p, ast.PoseRotation):
        return atom(p.translation) + " " + transform(p.rotation)
    return transform(p.transform)


def _declaration(d: ast.Declaration) -> str:
    n = d.name.text
    if isinstance(d, ast.WFace):
        out = f"(FACE {n} {atom(d.point)} {atom(d.normal)}"
        if d.polygon is not None:
            out += " (POLYGONE " + " ".join(atom(p) for p in d.polygon) + ")"
        if d.edges is not None:
            out += " (ARETES " + " ".join(e.text for e in d.edges) + ")"
        return out + ")"
    if isinstance(d, ast.WFrame):
        return f"(REPERE {n} {_pose(d.pose)})"
    if isinstance(d, ast.WAlias):
        return f"(ALIAS {n} {d.target.text})"
    keyword, fields = _SIMPLE_DECLARATIONS[type(d)]
    return f"({keyword} {n} " + " ".join(atom(getattr(d, f)) for f in fields) + ")"


#: declarations written `(KEYWORD name value…)`
_SIMPLE_DECLARATIONS = {
    ast.WEdge: ("ARETE", ("a", "b")), ast.WVertex: ("SOMMET", ("point",)), ast.WPoint: ("POINT", ("point",)),
    ast.WPlane: ("PLAN", ("point", "normal")), ast.WLine: ("DROITE", ("point", "direction")),
    ast.WAxis: ("AXE", ("point", "direction")), ast.WVector: ("VECTEUR", ("value",)),
}


def _component_item(i) -> str:
    if isinstance(i, ast.WPose):
        return f"(POSE {_pose(i.pose)})"
    if isinstance(i, ast.WDimensions):
        return "(DIMENSIONS " + " ".join(atom(v) for v in i.values) + ")"
    if isinstance(i, ast.WRadius):
        return f"(RAYON {atom(i.value)})"
    if isinstance(i, ast.WHeight):
        return f"(HAUTEUR {atom(i.value)})"
    if isinstance(i, ast.WVertices):
        return "(SOMMETS " + " ".join(atom(p) for p in i.points) + ")"
    return "(FACES " + " ".join("(" + " ".join(_number(k) for k in f) + ")" for f in i.faces) + ")"


def _solid_item(i) -> str:
    if isinstance(i, ast.WPose):
        return f"(POSE {_pose(i.pose)})"
    if isinstance(i, ast.WFixe):
        return "FIXE"
    if isinstance(i, ast.WMobile):
        return "MOBILE"
    if isinstance(i, ast.WMesh):
        return f"(MAILLAGE {_string(i.path)})"
    if isinstance(i, ast.WComponent):
        return f"({i.kind} {i.name.text}" + "".join(" " + _component_item(c) for c in i.items) + ")"
    return _declaration(i)


def _robot_item(i) -> str:
    if isinstance(i, ast.WUrdf):
        return f"(URDF {_string(i.path)})"
    if isinstance(i, ast.WToolLink):
        return f"(LIEN {_string(i.link)})"
    if isinstance(i, ast.WBase):
        return f"(BASE {_pose(i.pose)})"
    if isinstance(i, ast.WTool):
        return f"(OUTIL {i.frame.text}" + (f" {_pose(i.pose)}" if i.pose is not None else "") + ")"
    if isinstance(i, ast.WInitialConfig):
        if isinstance(i.config, ast.Name):
            return f"(CONFIG-INITIALE {i.config.text})"
        return "(CONFIG-INITIALE (" + " ".join(atom(v) for v in i.config) + "))"
    return _declaration(i)


def _world_form(f: ast.WorldForm) -> str:
    if isinstance(f, ast.WSolid):
        return f"(SOLIDE {f.name.text}" + "".join("\n  " + _solid_item(i) for i in f.items) + ")"
    if isinstance(f, ast.WRobot):
        head = "(ROBOT" + (f" {f.name.text}" if f.name else "")
        return head + "".join("\n  " + _robot_item(i) for i in f.items) + ")"
    if isinstance(f, ast.WIncertitude):
        return f"(INCERTITUDE {atom(f.position)} {atom(f.angle)})"
    if isinstance(f, ast.WLoopBound):
        return f"(TANTQUE-MAX {atom(f.value)})"
    if isinstance(f, ast.WCollision):
        return f"(SEUIL-COLLISION {atom(f.value)})"
    if isinstance(f, ast.WConfig):
        return f"(CONFIG {f.name.text} (" + " ".join(atom(v) for v in f.values) + "))"
    return _declaration(f)
