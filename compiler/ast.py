"""The syntax trees of LM-OBJ programs and worlds: frozen dataclasses built by :mod:`.parse`.

Every node carries the :class:`~lmobj.compiler.source.Span` of the text it came from. Spans are excluded
from equality, so ``parse(print(ast)) == ast`` compares structure (see :mod:`.printer`). Clauses of an
instruction are stored in named fields whatever order they were written in.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Union

if TYPE_CHECKING:  # mypy's own typing_extensions (TypeIs is typing's only from Python 3.13)
    from typing_extensions import TypeIs

from .names import name_key
from .source import SourceFile, Span


@dataclass(frozen=True)
class Node:
    span: Span = field(compare=False, repr=False, kw_only=True)


# -- leaves ----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Name(Node):
    """An identifier as written; ``parts`` splits a qualified name ``bloc.face-F1``."""

    text: str

    @property
    def key(self) -> str:
        return name_key(self.text)

    @property
    def parts(self) -> tuple[str, ...]:
        return tuple(self.text.split("."))

    def __str__(self) -> str:
        return self.text


@dataclass(frozen=True)
class StringLit(Node):
    value: str


# -- expressions (docs/language.md) --------------------------------------------------------------------

@dataclass(frozen=True)
class Number(Node):
    value: float
    text: str = field(compare=False, default="")


@dataclass(frozen=True)
class Var(Node):
    name: Name


@dataclass(frozen=True)
class Sensor(Node):
    """A force/torque reading in the robot frame: ``axis`` is one of Fx Fy Fz Mx My Mz."""

    axis: str


@dataclass(frozen=True)
class TrueLit(Node):
    pass


@dataclass(frozen=True)
class GuardActive(Node):
    """``(GARDE-ACTIVE)``: did a guard (GARDE) stop the last guarded motion?"""


@dataclass(frozen=True)
class BinOp(Node):
    op: str  # + - * /
    left: Expr
    right: Expr


@dataclass(frozen=True)
class Compare(Node):
    op: str  # > < >= <= =
    left: Expr
    right: Expr


@dataclass(frozen=True)
class Not(Node):
    operand: Expr


@dataclass(frozen=True)
class And(Node):
    operands: tuple[Expr, ...]


@dataclass(frozen=True)
class Or(Node):
    operands: tuple[Expr, ...]


@dataclass(frozen=True)
class VectorLit(Node):
    x: Expr
    y: Expr
    z: Expr

    @property
    def items(self) -> tuple[Expr, Expr, Expr]:
        return (self.x, self.y, self.z)


@dataclass(frozen=True)
class Vrf(Node):
    """``(VRF-SITUATION s)`` as a boolean expression."""

    situation: Situation


Expr = Union[Number, Var, Sensor, TrueLit, GuardActive, BinOp, Compare, Not, And, Or, VectorLit, Vrf]


# -- transformations -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Translat(Node):
    vector: Expr
    distance: Expr  # mm


@dataclass(frozen=True)
class Rot(Node):
    vector: Expr
    angle: Expr  # degrees


@dataclass(frozen=True)
class Trsf(Node):
    translation: Expr  # (tx ty tz), mm
    quaternion: tuple[Expr, Expr, Expr, Expr]  # (qw qx qy qz)


@dataclass(frozen=True)
class Compose(Node):
    items: tuple[Transform, ...]


Transform = Union[Translat, Rot, Trsf, Compose]


# -- situations (docs/language.md) ---------------------------------------------------------------------

@dataclass(frozen=True)
class Relation(Node):
    """``(left SUR right)``."""

    left: Name
    right: Name


@dataclass(frozen=True)
class RelationList(Node):
    relations: tuple[Relation, ...]


@dataclass(frozen=True)
class SituationRef(Node):
    """A bare name: a named situation (``SITUATION``) or a named configuration (``CONFIG``)."""

    name: Name


@dataclass(frozen=True)
class JointCoords(Node):
    values: tuple[Number, ...]  # degrees


@dataclass(frozen=True)
class FrameTransform(Node):
    """``(repère transformation)``: move a frame by a transformation expressed in it (§2.3.1)."""

    frame: Name
    transform: Transform


Situation = Union[Relation, RelationList, SituationRef, JointCoords, FrameTransform]


# -- directions and clauses ------------------------------------------------------------------------

@dataclass(frozen=True)
class MakeAxe(Node):
    point: Expr
    vector: Expr


@dataclass(frozen=True)
class DirVector(Node):
    """``(Vx Vy Vz)`` or a named vector: a translation direction."""

    vector: Expr


@dataclass(frozen=True)
class DirAxis(Node):
    """``((Px Py Pz) (Vx Vy Vz))``: a rotation axis."""

    point: Expr
    vector: Expr


@dataclass(frozen=True)
class DirTranslation(Node):
    """``(TRANSLATION :VECT v)``."""

    vector: Expr


@dataclass(frozen=True)
class DirRotation(Node):
    """``(ROTATION :AXE (MAKE-AXE :PT p :VECT v))`` or ``(ROTATION :AXE axis-name)``."""

    axis: MakeAxe | Expr


Direction = Union[DirVector, DirAxis, DirTranslation, DirRotation]


def is_rotation(d: Direction) -> TypeIs[DirAxis | DirRotation]:
    return isinstance(d, (DirAxis, DirRotation))


@dataclass(frozen=True)
class ConfigList(Node):
    """``(c0 c1 c2)`` inside VIA: named joint configurations."""

    names: tuple[Name, ...]


@dataclass(frozen=True)
class Via(Node):
    items: tuple[Situation | ConfigList, ...]


@dataclass(frozen=True)
class Garde(Node):
    situation: Situation


@dataclass(frozen=True)
class Suivant(Node):
    direction: Direction


@dataclass(frozen=True)
class Maintenir(Node):
    situation: Situation


@dataclass(frozen=True)
class Effort(Node):
    conditions: tuple[Expr, ...]  # each ``(F > value)``, checked by the type checker


@dataclass(frozen=True)
class Amplitude(Node):
    value: Expr  # mm for a translation, radians for a rotation (§2.3.4)


# -- instructions (docs/language.md) -------------------------------------------------------------------

@dataclass(frozen=True)
class InitGeo(Node):
    path: StringLit | None


@dataclass(frozen=True)
class FinGeo(Node):
    pass


@dataclass(frozen=True)
class SauvegardeBase(Node):
    path: StringLit | None


@dataclass(frozen=True)
class RestaurationBase(Node):
    path: StringLit | None


@dataclass(frozen=True)
class RealiserS(Node):
    situation: Situation
    via: Via | None = None
    garde: Garde | None = None


@dataclass(frozen=True)
class Saisir(Node):
    situation: Situation
    object: Name | None = None
    action: str | None = None  # "OUVRIR" | "FERMER"; None means the default, FERMER

    @property
    def gripper_action(self) -> str:
        return self.action or "FERMER"


@dataclass(frozen=True)
class Lacher(Node):
    situation: Situation
    action: str | None = None  # None means the default, OUVRIR

    @property
    def gripper_action(self) -> str:
        return self.action or "OUVRIR"


@dataclass(frozen=True)
class RealiserC(Node):
    contact: Situation
    suivant: Suivant | None = None
    maintenir: Maintenir | None = None
    effort: Effort | None = None
    garde: Garde | None = None


@dataclass(frozen=True)
class SupprimerC(Node):
    contact: Situation
    suivant: Suivant | None = None
    maintenir: Maintenir | None = None


@dataclass(frozen=True)
class Corriger(Node):
    situation: Situation
    suivant: Suivant | None = None
    amplitude: Amplitude | None = None


@dataclass(frozen=True)
class VrfStatement(Node):
    situation: Situation


@dataclass(frozen=True)
class Assembler(Node):
    objects: tuple[Name, ...]


@dataclass(frozen=True)
class TantQue(Node):
    condition: Expr
    body: tuple[Instruction, ...]


@dataclass(frozen=True)
class CondClause(Node):
    test: Expr | None  # None: SINON
    body: tuple[Instruction, ...]


@dataclass(frozen=True)
class Cond(Node):
    clauses: tuple[CondClause, ...]


@dataclass(frozen=True)
class SituationDef(Node):
    name: Name
    situation: Situation


@dataclass(frozen=True)
class Assign(Node):
    target: Name
    value: Expr


Instruction = Union[InitGeo, FinGeo, SauvegardeBase, RestaurationBase, RealiserS, Saisir, Lacher,
                    RealiserC, SupprimerC, Corriger, VrfStatement, Assembler, TantQue, Cond,
                    SituationDef, Assign]

MOTIONS = (RealiserS, Saisir, Lacher, RealiserC, SupprimerC, Corriger)

#: the source keyword of each instruction node, as the IR and diagnostics name it
KEYWORDS: dict[type, str] = {
    InitGeo: "INIT-GEO", FinGeo: "FIN-GEO", SauvegardeBase: "SAUVEGARDE-BASE",
    RestaurationBase: "RESTAURATION-BASE", RealiserS: "REALISER-S", Saisir: "SAISIR", Lacher: "LACHER",
    RealiserC: "REALISER-C", SupprimerC: "SUPPRIMER-C", Corriger: "CORRIGER",
    VrfStatement: "VRF-SITUATION", Assembler: "ASSEMBLER", TantQue: "TANTQUE", Cond: "COND",
    SituationDef: "SITUATION", Assign: "=",
}


@dataclass(frozen=True)
class Program(Node):
    instructions: tuple[Instruction, ...]
    source: SourceFile = field(compare=False, repr=False, kw_only=True)


def walk_instructions(instructions: tuple[Instruction, ...]):
    """Every instruction, nested bodies included, in source order."""
    for ins in instructions:
        yield ins
        if isinstance(ins, TantQue):
            yield from walk_instructions(ins.body)
        elif isinstance(ins, Cond):
            for clause in ins.clauses:
                yield from walk_instructions(clause.body)


# == worlds (docs/world.md) =========================================================================

@dataclass(frozen=True)
class PoseTranslation(Node):
    translation: Expr


@dataclass(frozen=True)
class PoseQuaternion(Node):
    translation: Expr
    quaternion: tuple[Expr, Expr, Expr, Expr]  # (qw qx qy qz)


@dataclass(frozen=True)
class PoseRotation(Node):
    translation: Expr
    rotation: Transform


@dataclass(frozen=True)
class PoseTransform(Node):
    transform: Transform


Pose = Union[PoseTranslation, PoseQuaternion, PoseRotation, PoseTransform]


@dataclass(frozen=True)
class WFace(Node):
    name: Name
    point: Expr
    normal: Expr
    polygon: tuple[Expr, ...] | None = None
    edges: tuple[Name, ...] | None = None


@dataclass(frozen=True)
class WEdge(Node):
    name: Name
    a: Expr  # a point or the name of a SOMMET
    b: Expr


@dataclass(frozen=True)
class WVertex(Node):
    name: Name
    point: Expr


@dataclass(frozen=True)
class WPlane(Node):
    name: Name
    point: Expr
    normal: Expr


@dataclass(frozen=True)
class WLine(Node):
    name: Name
    point: Expr
    direction: Expr


@dataclass(frozen=True)
class WPoint(Node):
    name: Name
    point: Expr


@dataclass(frozen=True)
class WAxis(Node):
    name: Name
    point: Expr
    direction: Expr


@dataclass(frozen=True)
class WFrame(Node):
    name: Name
    pose: Pose


@dataclass(frozen=True)
class WVector(Node):
    name: Name
    value: Expr


@dataclass(frozen=True)
class WAlias(Node):
    name: Name
    target: Name


Declaration = Union[WFace, WEdge, WVertex, WPlane, WLine, WPoint, WAxis, WFrame, WVector, WAlias]
DECLARATIONS = (WFace, WEdge, WVertex, WPlane, WLine, WPoint, WAxis, WFrame, WVector, WAlias)


@dataclass(frozen=True)
class WPose(Node):
    pose: Pose


@dataclass(frozen=True)
class WFixe(Node):
    pass


@dataclass(frozen=True)
class WMobile(Node):
    pass


@dataclass(frozen=True)
class WMesh(Node):
    path: StringLit


@dataclass(frozen=True)
class WDimensions(Node):
    values: tuple[Expr, ...]


@dataclass(frozen=True)
class WRadius(Node):
    value: Expr


@dataclass(frozen=True)
class WHeight(Node):
    value: Expr


@dataclass(frozen=True)
class WVertices(Node):
    points: tuple[Expr, ...]


@dataclass(frozen=True)
class WFaces(Node):
    faces: tuple[tuple[Number, ...], ...]


ComponentItem = Union[WPose, WDimensions, WRadius, WHeight, WVertices, WFaces]


@dataclass(frozen=True)
class WComponent(Node):
    kind: str  # "BOITE" | "CYLINDRE" | "POLYEDRE"
    name: Name
    items: tuple[ComponentItem, ...]


SolidItem = Union[WPose, WFixe, WMobile, WMesh, WComponent, Declaration]


@dataclass(frozen=True)
class WSolid(Node):
    name: Name
    items: tuple[SolidItem, ...]


@dataclass(frozen=True)
class WUrdf(Node):
    path: StringLit


@dataclass(frozen=True)
class WToolLink(Node):
    link: StringLit


@dataclass(frozen=True)
class WBase(Node):
    pose: Pose


@dataclass(frozen=True)
class WTool(Node):
    frame: Name
    pose: Pose | None = None  # the tool frame in the URDF tool link


@dataclass(frozen=True)
class WInitialConfig(Node):
    config: Name | tuple[Expr, ...]


RobotItem = Union[WUrdf, WToolLink, WBase, WTool, WInitialConfig, Declaration]


@dataclass(frozen=True)
class WRobot(Node):
    name: Name | None
    items: tuple[RobotItem, ...]


@dataclass(frozen=True)
class WIncertitude(Node):
    position: Expr  # mm
    angle: Expr  # degrees


@dataclass(frozen=True)
class WLoopBound(Node):
    """(TANTQUE-MAX n): a TANTQUE stops the program after n iterations."""

    value: Expr


@dataclass(frozen=True)
class WCollision(Node):
    """(SEUIL-COLLISION n): a transfer that meets a force above n newtons stops the program."""

    value: Expr


@dataclass(frozen=True)
class WConfig(Node):
    name: Name
    values: tuple[Expr, ...]  # degrees


WorldForm = Union[WSolid, WRobot, WIncertitude, WLoopBound, WCollision, WConfig, Declaration]


@dataclass(frozen=True)
class WorldFile(Node):
    forms: tuple[WorldForm, ...]
    source: SourceFile = field(compare=False, repr=False, kw_only=True)
