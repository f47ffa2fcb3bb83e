"""The world model, built from a ``.lmw`` file (docs/world.md): ``build_world(world_file, diags) -> World``.

After this pass every entity has numeric geometry in its owner's frame (a solid's frame, or the world
frame for entities declared at top level), unit normals and directions, face polygons counter-clockwise
about their outward normal, and a unique qualified name. Components give *derived, canonically named*
features (``docs/world.md`` lists them):

* ``BOITE`` (centred box): faces ``face-xp`` … ``face-zm`` (``p`` = +, ``m`` = −), vertices
  ``sommet-ppp`` … (signs of x, y, z), edges ``arete-xp-yp`` … (the two faces they join), the point
  ``centre`` and the axes ``axe-x``, ``axe-y``, ``axe-z``;
* ``CYLINDRE`` (axis z, centred): ``axe``, the end faces ``face-zp``, ``face-zm`` (circular extent),
  ``centre``, ``centre-zp``, ``centre-zm``;
* ``POLYEDRE``: ``sommet-I``, ``face-J`` (in the order given), ``arete-I-K`` (I < K).

Names: each entity has a path ``(solid, [component,] local)``. ``a.b`` names an entity whose local name is
``b`` with ``a`` among its owners; a short name must be unique in the world (docs/world.md, "Names").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, TypeVar

import numpy as np

from . import ast, codes
from .diagnostics import Diagnostics, Label, LanguageError, Diagnostic, Severity
from .files import named_file_problem
from .geometry import Pose, axis_angle_to_matrix, concat, newell_normal
from .names import did_you_mean, name_key
from .limits import MAX_MAGNITUDE, MIN_DIRECTION, MIN_LENGTH, in_range, range_message
from .robot import DEFAULT_URDF, RobotDescription, RobotError, describe_robot, resolve_urdf
from .source import SourceFile, Span
from .tolerances import DEGENERATE_AREA, FLAT, JOIN_MM, JOINT_SLACK, SAME_MM, UNIT_WRITTEN

# Phases of the work that waits for every name: edges need their vertices, faces their edges,
# aliases the finished geometry of what they name.
_EDGE_ENDS, _FACES_FROM_EDGES, _ALIASES = 0, 1, 2
DEFAULT_UNCERTAINTY = (1.0, 1.0)  # mm, degrees (docs/world.md, INCERTITUDE)
MAX_UNCERTAINTY_DEG = 180.0  # an orientation uncertainty beyond a half turn means nothing
DEFAULT_MAX_ITERATIONS = 100  # a TANTQUE stops the program after this many iterations
MAX_MAX_ITERATIONS = 1_000_000
DEFAULT_COLLISION = 30.0  # N: twice the contact threshold of the contact functions (15 N, thesis §4.3.1)


class Kind(str, Enum):
    FACE = "FACE"
    ARETE = "ARETE"
    SOMMET = "SOMMET"
    PLAN = "PLAN"
    DROITE = "DROITE"
    POINT = "POINT"
    AXE = "AXE"
    REPERE = "REPERE"
    VECTEUR = "VECTEUR"
    CONFIG = "CONFIG"
    SOLIDE = "SOLIDE"
    COMPOSANT = "COMPOSANT"

    @property
    def article(self) -> str:
        return _ARTICLES[self]


_ARTICLES = {
    Kind.FACE: "a face", Kind.ARETE: "an edge", Kind.SOMMET: "a vertex", Kind.PLAN: "a plane",
    Kind.DROITE: "a line", Kind.POINT: "a point", Kind.AXE: "an axis", Kind.REPERE: "a frame",
    Kind.VECTEUR: "a vector", Kind.CONFIG: "a joint configuration", Kind.SOLIDE: "a solid",
    Kind.COMPOSANT: "a component",
}

REAL = frozenset({Kind.FACE, Kind.ARETE, Kind.SOMMET})
VIRTUAL = frozenset({Kind.PLAN, Kind.DROITE, Kind.POINT, Kind.AXE})
FEATURES = REAL | VIRTUAL
POINT_LIKE = frozenset({Kind.SOMMET, Kind.POINT})
LINE_LIKE = frozenset({Kind.ARETE, Kind.DROITE, Kind.AXE})
PLANE_LIKE = frozenset({Kind.FACE, Kind.PLAN})
#: what a relation may relate (frames only with frames, docs/language.md)
RELATABLE = FEATURES | {Kind.REPERE}
#: what may stand for a vector (its direction), docs/language.md's <vecteur>
VECTOR_LIKE = frozenset({Kind.VECTEUR}) | LINE_LIKE


@dataclass(frozen=True, eq=False)
class Entity:
    kind: Kind
    name: str  # local name as written
    path: tuple[str, ...]  # name keys: (solid, [component,] local) or (local,) at top level
    solid: Solid | None  # owner; None: the world itself (fixed)
    span: Span | None  # where it is declared (None: built in)
    derived: bool
    names: tuple[str, ...] = ()  # ``path`` as written

    @property
    def qualified(self) -> str:
        return ".".join(self.names)

    @property
    def real(self) -> bool:
        return self.kind in REAL

    @property
    def fixed(self) -> bool:
        """Fixed in the world for the whole program (the world, or a FIXE solid)."""
        return self.solid is None or self.solid.is_fixed


@dataclass(frozen=True, eq=False)
class Feature(Entity):
    """A face, edge, vertex, plane, line, point or axis, in its owner's frame (mm)."""

    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vector: np.ndarray | None = None  # unit: outward normal (planes), direction (lines)
    polygon: np.ndarray | None = None  # (k, 3) face extent, counter-clockwise about the normal
    disk_radius: float | None = None  # circular face extent centred on ``point``
    segment: np.ndarray | None = None  # (2, 3) edge end points
    alias_of: Feature | None = None


@dataclass(frozen=True, eq=False)
class Frame(Entity):
    pose: Pose = field(default_factory=Pose.identity)  # frame2owner


@dataclass(frozen=True, eq=False)
class Vector(Entity):
    value: np.ndarray = field(default_factory=lambda: np.zeros(3))  # in the owner's frame


@dataclass(frozen=True, eq=False)
class Config(Entity):
    values: tuple[float, ...] = ()  # degrees (mm for prismatic joints)
    value_spans: tuple[Span, ...] = ()


@dataclass(frozen=True, eq=False)
class Component(Entity):
    shape: str = "BOITE"  # BOITE | CYLINDRE | POLYEDRE
    pose: Pose = field(default_factory=Pose.identity)  # component2solid
    size: tuple[float, ...] = ()  # BOITE: (dx, dy, dz); CYLINDRE: (radius, height)
    vertices: np.ndarray | None = None  # POLYEDRE (n, 3), component frame
    faces: tuple[tuple[int, ...], ...] = ()


@dataclass(frozen=True, eq=False)
class Solid(Entity):
    is_fixed: bool = False
    pose: Pose | None = None  # solid2world at the start; None for the robot's tool (kinematics)
    is_tool: bool = False
    mesh: Path | None = None
    components: tuple[Component, ...] = ()


@dataclass(frozen=True, eq=False)
class Robot:
    """The robot declaration: its URDF, the tool solid and frame, base pose, start configuration."""

    tool: Solid
    tool_frame: Frame
    urdf_spec: str
    urdf_span: Span | None
    tool_link: str | None
    tcp2link: Pose
    base2world: Pose
    initial_config: tuple[float, ...] | ast.Name | None
    initial_config_span: Span | None
    base_dir: Path
    span: Span | None
    roots: tuple = ()  # the folders its URDF may be in (the world's, the program's, --allow-path)

    @cached_property
    def description(self) -> RobotDescription:
        """Joints and limits from the URDF; raises :class:`LanguageError` (E403) when unusable."""
        try:
            path, default_link = resolve_urdf(self.urdf_spec, self.base_dir, self.roots or (self.base_dir,))
            return describe_robot(path, self.tool_link or default_link)
        except RobotError as e:
            raise LanguageError(Diagnostic(Severity.ERROR, codes.UNUSABLE_ROBOT, str(e), self.urdf_span or self.span,
                                           help="check the `(URDF \"…\")` and `(LIEN \"…\")` of the ROBOT")) from None


class Namespace:
    """Name resolution over a set of entities (docs/world.md, "Names")."""

    def __init__(self, entities: Iterable[Entity]):
        self.entities = list(entities)
        self._index: dict[str, list[Entity]] = {}
        for e in self.entities:
            self._index.setdefault(e.path[-1], []).append(e)
        #: lookups already made: a program names the same features again and again (the entities are
        #: fixed once the namespace is built; the world's builder makes a new one when it declares more)
        self._found: dict[tuple[tuple[str, ...], Solid | None], tuple[Entity, ...]] = {}

    def lookup(self, parts: tuple[str, ...], within: Solid | None = None) -> list[Entity]:
        """Entities whose local name is ``parts[-1]`` and whose owners include ``parts[:-1]`` in order;
        only those owned by ``within`` when given."""
        hit = self._found.get((parts, within))
        if hit is None:
            keys = [name_key(p) for p in parts]
            found = []
            for e in self._index.get(keys[-1], ()):
                if within is not None and e.solid is not within:
                    continue
                owners = iter(e.path[:-1])
                if all(any(o == k for o in owners) for k in keys[:-1]):
                    found.append(e)
            hit = self._found[(parts, within)] = tuple(found)
        return list(hit)

    def names_of(self, kinds: Iterable[Kind], within: Solid | None = None) -> list[str]:
        """Spellings a user could write for entities of these kinds (for suggestions)."""
        kinds = set(kinds)
        out = []
        for e in self.entities:
            if e.kind not in kinds or (within is not None and e.solid is not within):
                continue
            if len(self._index.get(e.path[-1], ())) == 1:
                out.append(e.name)
            out.append(e.qualified)
        return out

    def resolve(self, name: ast.Name, kinds: frozenset[Kind], diags: Diagnostics, what: str,
                within: Solid | None = None) -> Entity | None:
        """The entity ``name`` denotes among ``kinds``; reports E101/E102/E104/E105 and returns None."""
        parts = name.parts
        if "" in parts:
            diags.error(codes.MALFORMED_QUALIFIED_NAME, f"malformed name `{name.text}`", name.span,
                        help="a qualified name is `solid.name` or `solid.component.name`")
            return None
        found = self.lookup(parts, within)
        ok = [e for e in found if e.kind in kinds]
        if len(ok) == 1:
            return ok[0]
        if len(ok) > 1:
            shown = sorted(ok, key=lambda e: e.qualified)
            diags.error(codes.AMBIGUOUS_NAME,
                        f"`{name.text}` is ambiguous: {len(ok)} entities have this name", name.span,
                        labels=[Label(e.span, f"`{e.qualified}` is declared here") for e in shown[:4] if e.span],
                        help="qualify it: " + " or ".join(f"`{e.qualified}`" for e in shown[:4]))
            return None
        if found:
            e = found[0]
            diags.error(codes.WRONG_KIND, f"`{name.text}` is {e.kind.article}; expected {what}", name.span,
                        labels=[Label(e.span, "declared here")] if e.span else ())
            return None
        diags.error(codes.UNKNOWN_NAME, f"unknown name `{name.text}`", name.span,
                    help=did_you_mean(name.text, self.names_of(kinds, within)))
        return None


@dataclass(eq=False)
class World(Namespace):
    """Every entity of a world, its robot and its uncertainty."""

    source: SourceFile | None
    base_dir: Path
    entity_list: list[Entity]
    robot: Robot
    uncertainty: tuple[float, float] = DEFAULT_UNCERTAINTY  # mm, degrees
    max_iterations: int = DEFAULT_MAX_ITERATIONS  # (TANTQUE-MAX n): a TANTQUE stops the program after n
    collision_threshold: float = DEFAULT_COLLISION  # N, (SEUIL-COLLISION n): an unexpected contact in a transfer

    def __post_init__(self) -> None:
        Namespace.__init__(self, self.entity_list)

    @property
    def solids(self) -> list[Solid]:
        return [e for e in self.entities if isinstance(e, Solid)]

    def solid(self, name: str) -> Solid | None:
        found = [e for e in self.lookup((name,)) if isinstance(e, Solid)]
        return found[0] if found else None


# == building ======================================================================================

def build_world(wf: ast.WorldFile | None, diags: Diagnostics, *, base_dir: Path,
                roots: tuple[Path, ...] = ()) -> World:
    """``roots``: the folders, besides ``base_dir`` (the world's), that its URDF and meshes may be in."""
    builder = _WorldBuilder(wf, diags, base_dir, roots)
    return builder.build()


class _WorldBuilder:
    def __init__(self, wf: ast.WorldFile | None, diags: Diagnostics, base_dir: Path, roots: tuple[Path, ...] = ()):
        self.wf = wf
        self.diags = diags
        self.base_dir = base_dir
        self.roots = (base_dir, *roots)
        self.entities: list[Entity] = []
        self.scopes: dict[tuple[str, ...], dict[str, Entity]] = {}  # owner path -> local key -> entity
        self.pending: list = []  # (phase, callback): run once every name is declared, by phase
        self._namespace: Namespace | None = None

    # -- names -------------------------------------------------------------------------------------
    def _declare(self, e: Entity) -> bool:
        scope = self.scopes.setdefault(e.path[:-1], {})
        key = e.path[-1]
        if key in scope:
            first = scope[key]
            where = "in the world" if not e.path[:-1] else f"in `{e.solid.name if e.solid else ''}`"
            self.diags.error(codes.DECLARED_TWICE, f"`{e.name}` is declared twice {where}", e.span,
                             labels=[Label(first.span, "first declared here")] if first.span else ())
            return False
        scope[key] = e
        self.entities.append(e)
        return True

    # -- constants ---------------------------------------------------------------------------------
    def _error(self, code: str, message: str, span: Span, **kw) -> LanguageError:
        return LanguageError(Diagnostic(Severity.ERROR, code, message, span, tuple(kw.get("labels", ())),
                                        tuple(kw.get("notes", ())), kw.get("help")))

    def num(self, e: ast.Expr) -> float:
        v = self._const(e)
        if isinstance(v, np.ndarray):
            raise self._error(codes.TYPE_MISMATCH, "expected a number, found a vector", e.span)
        return v

    def vec(self, e: ast.Expr) -> np.ndarray:
        v = self._const(e)
        if not isinstance(v, np.ndarray):
            raise self._error(codes.TYPE_MISMATCH, "expected a vector `(x y z)`, found a number", e.span)
        return v

    def unit(self, e: ast.Expr, what: str) -> np.ndarray:
        v = self.vec(e)
        n = float(np.linalg.norm(v))
        if n <= MIN_DIRECTION:
            raise self._error(codes.INVALID_GEOMETRY, f"{what} is the zero vector", e.span)
        if abs(n - 1.0) > UNIT_WRITTEN and what in ("the normal", "the quaternion"):
            self.diags.warning(codes.VECTOR_NORMALISED, f"{what} has length {n:g}; it is normalised", e.span)
        return v / n

    def _const(self, e: ast.Expr):
        v = self._fold(e)
        if not in_range(v):
            raise self._error(codes.INVALID_GEOMETRY, range_message(v), e.span,
                              notes=(f"numbers are finite and at most {MAX_MAGNITUDE:g} in magnitude",))
        return v

    def _fold(self, e: ast.Expr):
        if isinstance(e, ast.Number):
            return float(e.value)
        if isinstance(e, ast.VectorLit):
            return np.array([self.num(c) for c in e.items])
        if isinstance(e, ast.BinOp):
            a, b = self._const(e.left), self._const(e.right)
            va, vb = isinstance(a, np.ndarray), isinstance(b, np.ndarray)
            if e.op in "+-":
                if va != vb:
                    raise self._error(codes.TYPE_MISMATCH, f"`{e.op}` between a number and a vector", e.span)
                return a + b if e.op == "+" else a - b
            if e.op == "*":
                if va and vb:
                    raise self._error(codes.TYPE_MISMATCH, "`*` between two vectors", e.span)
                return a * b
            if vb:
                raise self._error(codes.TYPE_MISMATCH, "division by a vector", e.span)
            if b == 0:
                raise self._error(codes.INVALID_GEOMETRY, "division by zero", e.span)
            return a / b
        what = {ast.Var: "a name", ast.Sensor: "a sensor reading"}.get(type(e), "this expression")
        raise self._error(codes.WORLD_VALUE_NOT_CONSTANT,
                          f"{what} cannot be used in a world file: values must be constants", e.span,
                          help="world files hold numbers, vectors `(x y z)` and arithmetic on them")

    def transform(self, t: ast.Transform) -> Pose:
        if isinstance(t, ast.Translat):
            return Pose.from_translation(self.unit(t.vector, "the direction") * self.num(t.distance))
        if isinstance(t, ast.Rot):
            return Pose(axis_angle_to_matrix(self.unit(t.vector, "the rotation axis"),
                                             math.radians(self.num(t.angle))), np.zeros(3))
        if isinstance(t, ast.Trsf):
            q = self._quaternion(t.quaternion, t.span)
            return Pose.from_quaternion(q, self.vec(t.translation))
        out = Pose.identity()
        for item in t.items:  # (COMPOSE a b): the matrix product a · b, as LM's `rep * a * b`
            out = concat(self.transform(item), out)
        return out

    def _quaternion(self, q: tuple[ast.Expr, ...], span: Span) -> np.ndarray:
        v = np.array([self.num(c) for c in q])
        n = float(np.linalg.norm(v))
        if n <= MIN_DIRECTION:
            raise self._error(codes.INVALID_GEOMETRY, "the quaternion is zero", span)
        if abs(n - 1.0) > UNIT_WRITTEN:
            self.diags.warning(codes.VECTOR_NORMALISED, f"the quaternion has length {n:g}; it is normalised", span)
        return v / n

    def pose(self, p: ast.Pose) -> Pose:
        if isinstance(p, ast.PoseTranslation):
            return Pose.from_translation(self.vec(p.translation))
        if isinstance(p, ast.PoseQuaternion):
            return Pose.from_quaternion(self._quaternion(p.quaternion, p.span), self.vec(p.translation))
        if isinstance(p, ast.PoseRotation):
            return concat(self.transform(p.rotation), Pose.from_translation(self.vec(p.translation)))
        return self.transform(p.transform)

    # -- the whole file ----------------------------------------------------------------------------
    def build(self) -> World:
        robot_form = None
        uncertainty = DEFAULT_UNCERTAINTY
        seen_unc: ast.WIncertitude | None = None
        seen_bound: ast.WLoopBound | None = None
        max_iterations = DEFAULT_MAX_ITERATIONS
        seen_collision: ast.WCollision | None = None
        collision = DEFAULT_COLLISION
        forms = self.wf.forms if self.wf is not None else ()
        for form in forms:
            if isinstance(form, ast.WRobot):
                if robot_form is not None:
                    self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION, "a world has one ROBOT", form.span,
                                     labels=[Label(robot_form.span, "first ROBOT here")])
                    continue
                robot_form = form
        robot = self._robot(robot_form)
        for form in forms:
            try:
                if isinstance(form, ast.WSolid):
                    self._solid(form)
                elif isinstance(form, ast.WIncertitude):
                    if seen_unc is not None:
                        self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION, "INCERTITUDE given twice", form.span,
                                         labels=[Label(seen_unc.span, "first given here")])
                        continue
                    seen_unc = form
                    pos, ang = self.num(form.position), self.num(form.angle)
                    if not (pos > 0 and 0 < ang <= MAX_UNCERTAINTY_DEG):
                        raise self._error(codes.INVALID_GEOMETRY,
                                          "uncertainties are a distance above 0 mm and an angle above 0 "
                                          f"and at most {MAX_UNCERTAINTY_DEG:g} degrees", form.span,
                                          help="contact searches go 2 × INCERTITUDE past the modelled contact: "
                                               "they need a distance to search")
                    uncertainty = (pos, ang)
                elif isinstance(form, ast.WLoopBound):
                    if seen_bound is not None:
                        self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION, "TANTQUE-MAX given twice", form.span,
                                         labels=[Label(seen_bound.span, "first given here")])
                        continue
                    seen_bound = form
                    n = self.num(form.value)
                    if not (n >= 1 and float(n).is_integer() and n <= MAX_MAX_ITERATIONS):
                        raise self._error(codes.INVALID_GEOMETRY,
                                          f"TANTQUE-MAX is a whole number of iterations from 1 to "
                                          f"{MAX_MAX_ITERATIONS}, not {n:g}", form.span)
                    max_iterations = int(n)
                elif isinstance(form, ast.WCollision):
                    if seen_collision is not None:
                        self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION,
                                         "SEUIL-COLLISION given twice", form.span,
                                         labels=[Label(seen_collision.span, "first given here")])
                        continue
                    seen_collision = form
                    n = self.num(form.value)
                    if not 0 < n <= 250:
                        raise self._error(codes.INVALID_GEOMETRY,
                                          f"SEUIL-COLLISION is a force in newtons above 0 and at most the "
                                          f"wrist's 250 N limit, not {n:g}", form.span)
                    collision = float(n)
                elif isinstance(form, ast.WConfig):
                    self._config(form)
                elif not isinstance(form, ast.WRobot):
                    self._declaration(form, None)
            except LanguageError as e:
                self.diags.items.append(e.diagnostic)
            except RecursionError:
                self.diags.error(codes.NESTED_TOO_DEEPLY, "declaration nested too deeply", form.span,
                                 help="world values are numbers and vectors; simplify the expression")
        for _, resolve_later in sorted(self.pending, key=lambda p: p[0]):
            try:
                resolve_later()
            except LanguageError as e:
                self.diags.items.append(e.diagnostic)
        world = World(self.wf.source if self.wf else None, self.base_dir, self.entities, robot, uncertainty,
                      max_iterations, collision)
        if not self.diags.has_errors:
            self._check_configs(world)
        return world

    # -- robot -------------------------------------------------------------------------------------
    def _robot(self, form: ast.WRobot | None) -> Robot:
        span = form.span if form else None
        name = form.name.text if form and form.name else "robot"
        tool_solid = Solid(Kind.SOLIDE, name, (name_key(name),), None, form.name.span if form and form.name else span,
                           form is None or form.name is None, names=(name,), is_fixed=False, is_tool=True)
        self._declare(tool_solid)
        object.__setattr__(tool_solid, "solid", tool_solid)
        urdf, urdf_span, link, tcp, base, init_span = DEFAULT_URDF, None, None, None, Pose.identity(), None
        init: tuple[float, ...] | ast.Name | None = None
        tool_frame_name, tool_frame_span, tool_frame_pose = "r-robot", None, Pose.identity()
        seen: dict[type, ast.Node] = {}
        for item in form.items if form else ():
            try:
                if not isinstance(item, ast.DECLARATIONS):
                    if type(item) in seen:
                        self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION,
                                         f"{_ROBOT_ITEMS[type(item)]} given twice in ROBOT", item.span,
                                         labels=[Label(seen[type(item)].span, "first given here")])
                        continue
                    seen[type(item)] = item
                if isinstance(item, ast.WUrdf):
                    urdf, urdf_span = item.path.value, item.span
                elif isinstance(item, ast.WToolLink):
                    link = item.link.value
                elif isinstance(item, ast.WBase):
                    base = self.pose(item.pose)
                elif isinstance(item, ast.WTool):
                    tool_frame_name, tool_frame_span = item.frame.text, item.frame.span
                    tcp = self.pose(item.pose) if item.pose is not None else None
                elif isinstance(item, ast.WInitialConfig):
                    init_span = item.span
                    if isinstance(item.config, ast.Name):
                        init = item.config
                    else:
                        init = tuple(self.num(v) for v in item.config)
                else:
                    self._declaration(item, tool_solid)
            except LanguageError as e:
                self.diags.items.append(e.diagnostic)
        frame = Frame(Kind.REPERE, tool_frame_name, (tool_solid.path[0], name_key(tool_frame_name)), tool_solid,
                      tool_frame_span, tool_frame_span is None, names=(name, tool_frame_name), pose=tool_frame_pose)
        self._declare(frame)
        return Robot(tool_solid, frame, urdf, urdf_span, link, tcp or Pose.identity(), base, init, init_span,
                     self.base_dir, span, self.roots)

    # -- solids ------------------------------------------------------------------------------------
    def _solid(self, form: ast.WSolid) -> None:
        pose = None
        fixed = None
        mesh = None
        for item in form.items:
            if isinstance(item, ast.WPose):
                if pose is not None:
                    self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION, "POSE given twice in SOLIDE", item.span)
                    continue
                try:
                    pose = self.pose(item.pose)
                except LanguageError as e:
                    self.diags.items.append(e.diagnostic)
                    pose = Pose.identity()
            elif isinstance(item, (ast.WFixe, ast.WMobile)):
                flag = isinstance(item, ast.WFixe)
                if fixed is not None:
                    self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION,
                                     "FIXE or MOBILE given twice in SOLIDE", item.span)
                fixed = flag
            elif isinstance(item, ast.WMesh):
                mesh = (self.base_dir / item.path.value)
                problem = named_file_problem(mesh, self.roots)
                shown = item.path.value.replace("\0", "\\0")
                if problem is not None and "outside" in problem:
                    self.diags.error(codes.FILE_OUTSIDE_ALLOWED_FOLDERS,
                                     f"mesh file `{shown}`: {problem}", item.path.span)
                    mesh = None
                elif problem is not None:  # the run shows the solid's own shapes instead
                    self.diags.warning(codes.MESH_NOT_FOUND,
                                       f"mesh file `{shown}` not found" if problem == "not found" else
                                       f"mesh file `{shown}`: {problem}", item.path.span,
                                       notes=["the mesh is only used for display"])
                    mesh = None
        name = form.name.text
        solid = Solid(Kind.SOLIDE, name, (name_key(name),), None, form.name.span, False,
                      names=(name,), is_fixed=bool(fixed), pose=pose or Pose.identity(), mesh=mesh)
        object.__setattr__(solid, "solid", solid)
        if not self._declare(solid):
            return
        components = []
        for item in form.items:
            try:
                if isinstance(item, ast.WComponent):
                    components.append(self._component(item, solid))
                elif isinstance(item, ast.DECLARATIONS):
                    self._declaration(item, solid)
            except LanguageError as e:
                self.diags.items.append(e.diagnostic)
        object.__setattr__(solid, "components", tuple(c for c in components if c is not None))

    def _component(self, form: ast.WComponent, solid: Solid) -> Component | None:
        items: dict[type, ast.ComponentItem] = {}
        for item in form.items:
            if type(item) in items:
                self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION,
                                 f"{_COMPONENT_ITEMS[type(item)]} given twice in {form.kind}", item.span,
                                 labels=[Label(items[type(item)].span, "first given here")])
                continue
            items[type(item)] = item
        wanted = {"BOITE": (ast.WDimensions,), "CYLINDRE": (ast.WRadius, ast.WHeight),
                  "POLYEDRE": (ast.WVertices, ast.WFaces)}[form.kind]
        for t, item in items.items():
            if t is not ast.WPose and t not in wanted:
                self.diags.error(codes.MISSING_OR_REPEATED_DECLARATION,
                                 f"{form.kind} takes no {_COMPONENT_ITEMS[t]}", item.span,
                                 help=f"{form.kind} takes " + ", ".join(_COMPONENT_ITEMS[w] for w in wanted) + " and POSE")
        for w in wanted:
            if w not in items:
                raise self._error(codes.MISSING_OR_REPEATED_DECLARATION,
                                  f"{form.kind} `{form.name.text}` needs {_COMPONENT_ITEMS[w]}", form.span)
        c2s = self.pose(_item(items, ast.WPose).pose) if ast.WPose in items else Pose.identity()
        cname = form.name.text
        path = (solid.path[0], name_key(cname))
        names = (solid.name, cname)
        if form.kind == "BOITE":
            dims = _item(items, ast.WDimensions)
            if len(dims.values) != 3:
                raise self._error(codes.WRONG_COMPONENT_COUNT,
                                  f"DIMENSIONS needs 3 values (dx dy dz), found {len(dims.values)}", dims.span)
            size = tuple(self.num(v) for v in dims.values)
            if min(size) < MIN_LENGTH:
                raise self._error(codes.INVALID_GEOMETRY, "box dimensions must be positive", dims.span,
                                  notes=(f"the smallest dimension is {MIN_LENGTH:g} mm",))
            comp = Component(Kind.COMPOSANT, cname, path, solid, form.name.span, False, names=names,
                             shape="BOITE", pose=c2s, size=size)
            if self._declare(comp):
                self._box_features(comp, form.span)
            return comp
        if form.kind == "CYLINDRE":
            r, h = self.num(_item(items, ast.WRadius).value), self.num(_item(items, ast.WHeight).value)
            if r < MIN_LENGTH or h < MIN_LENGTH:
                raise self._error(codes.INVALID_GEOMETRY, "cylinder radius and height must be positive", form.span,
                                  notes=(f"the smallest radius or height is {MIN_LENGTH:g} mm",))
            comp = Component(Kind.COMPOSANT, cname, path, solid, form.name.span, False, names=names,
                             shape="CYLINDRE", pose=c2s, size=(r, h))
            if self._declare(comp):
                self._cylinder_features(comp, form.span)
            return comp
        verts = np.array([self.vec(p) for p in _item(items, ast.WVertices).points]).reshape(-1, 3)
        faces = self._polyhedron_faces(_item(items, ast.WFaces), len(verts))
        comp = Component(Kind.COMPOSANT, cname, path, solid, form.name.span, False, names=names,
                         shape="POLYEDRE", pose=c2s, vertices=verts, faces=faces)
        self._check_polyhedron(verts, faces, form)
        if self._declare(comp):
            self._polyhedron_features(comp, form.span)
        return comp

    def _polyhedron_faces(self, wf: ast.WFaces, nverts: int) -> tuple[tuple[int, ...], ...]:
        faces = []
        for face in wf.faces:
            idx = []
            for num in face:
                if num.value != int(num.value) or not 0 <= num.value < nverts:
                    raise self._error(codes.MALFORMED_POLYHEDRON,
                                      f"vertex index `{num.text}` is not one of 0 … {nverts - 1}", num.span)
                idx.append(int(num.value))
            span = face[0].span.to(face[-1].span)
            if len(idx) < 3:
                raise self._error(codes.MALFORMED_POLYHEDRON,
                                  f"a face needs at least 3 vertices, found {len(idx)}", span)
            if len(set(idx)) != len(idx):
                raise self._error(codes.MALFORMED_POLYHEDRON, "a face lists a vertex twice", span)
            faces.append(tuple(idx))
        return tuple(faces)

    def _check_polyhedron(self, verts: np.ndarray, faces, form: ast.WComponent) -> None:
        if len(verts) < 4 or len(faces) < 4:
            raise self._error(codes.MALFORMED_POLYHEDRON,
                              "a polyhedron needs at least 4 vertices and 4 faces", form.span)
        scale = max(1.0, float(np.ptp(verts, axis=0).max()))
        directed: dict[tuple[int, int], int] = {}
        for j, face in enumerate(faces):
            pts = verts[list(face)]
            n = newell_normal(pts)
            if np.linalg.norm(n) < DEGENERATE_AREA * scale * scale:
                raise self._error(codes.MALFORMED_POLYHEDRON, f"face {j} is degenerate (zero area)", form.span)
            n = n / np.linalg.norm(n)
            off = np.abs((pts - pts.mean(axis=0)) @ n).max()
            if off > FLAT * scale:
                raise self._error(codes.MALFORMED_POLYHEDRON,
                                  f"face {j} is not planar (a vertex is {off:.3g} mm off its plane)", form.span)
            for a, b in zip(face, face[1:] + face[:1]):
                if (a, b) in directed:
                    raise self._error(codes.MALFORMED_POLYHEDRON,
                                      f"faces {directed[(a, b)]} and {j} run along edge {a}–{b} in the "
                                      "same direction", form.span,
                                      help="list every face's vertices counter-clockwise seen from outside")
                directed[(a, b)] = j
        for (a, b) in directed:
            if (b, a) not in directed:
                raise self._error(codes.MALFORMED_POLYHEDRON,
                                  f"the polyhedron is not closed: edge {a}–{b} belongs to one face only",
                                  form.span)
        volume = 0.0
        for face in faces:
            p0 = verts[face[0]]
            for k in range(1, len(face) - 1):
                volume += float(np.dot(p0, np.cross(verts[face[k]], verts[face[k + 1]])))
        if volume <= 0:
            raise self._error(codes.MALFORMED_POLYHEDRON, "the polyhedron's faces are wound inward", form.span,
                              help="list every face's vertices counter-clockwise seen from outside")
        for j, face in enumerate(faces):
            pts = verts[list(face)]
            n = newell_normal(pts)
            n = n / np.linalg.norm(n)
            if ((verts - pts[0]) @ n).max() > FLAT * scale:
                self.diags.warning(codes.NOT_CONVEX,
                                   f"POLYEDRE `{form.name.text}` is not convex (at face {j})", form.span,
                                   notes=["collision geometry uses its convex hull; split it into convex pieces"])
                break

    # -- derived features --------------------------------------------------------------------------
    def _derived(self, comp: Component, kind: Kind, local: str, point, vector=None, polygon=None,
                 segment=None, disk_radius=None) -> None:
        c2s = comp.pose
        f = Feature(kind, local, comp.path + (name_key(local),), comp.solid, comp.span, True,
                    names=comp.names + (local,),
                    point=c2s.apply(np.asarray(point, float)),
                    vector=None if vector is None else c2s.rotate(np.asarray(vector, float)),
                    polygon=None if polygon is None else c2s.apply(np.asarray(polygon, float)),
                    segment=None if segment is None else c2s.apply(np.asarray(segment, float)),
                    disk_radius=disk_radius)
        self._declare(f)

    def _box_features(self, comp: Component, span: Span) -> None:
        h = np.array(comp.size) / 2
        axes = "xyz"
        e = np.eye(3)
        sign = {1: "p", -1: "m"}
        for i in range(3):
            j, k = (i + 1) % 3, (i + 2) % 3
            for s in (1, -1):
                corners = [s * h[i] * e[i] + a * h[j] * e[j] + b * h[k] * e[k]
                           for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
                if s < 0:
                    corners.reverse()
                self._derived(comp, Kind.FACE, f"face-{axes[i]}{sign[s]}", s * h[i] * e[i], s * e[i], corners)
        for sx in (1, -1):
            for sy in (1, -1):
                for sz in (1, -1):
                    self._derived(comp, Kind.SOMMET, f"sommet-{sign[sx]}{sign[sy]}{sign[sz]}", h * (sx, sy, sz))
        for i in range(3):  # edge direction
            j, k = sorted(((i + 1) % 3, (i + 2) % 3))
            for sj in (1, -1):
                for sk in (1, -1):
                    mid = sj * h[j] * e[j] + sk * h[k] * e[k]
                    start = mid - h[i] * e[i]  # an edge's point is its first end, as for explicit edges
                    self._derived(comp, Kind.ARETE, f"arete-{axes[j]}{sign[sj]}-{axes[k]}{sign[sk]}", start, e[i],
                                  segment=[start, mid + h[i] * e[i]])
        self._derived(comp, Kind.POINT, "centre", np.zeros(3))
        for i in range(3):
            self._derived(comp, Kind.AXE, f"axe-{axes[i]}", np.zeros(3), e[i])

    def _cylinder_features(self, comp: Component, span: Span) -> None:
        r, h = comp.size
        z = np.array([0.0, 0.0, 1.0])
        self._derived(comp, Kind.AXE, "axe", np.zeros(3), z)
        self._derived(comp, Kind.FACE, "face-zp", z * h / 2, z, disk_radius=r)
        self._derived(comp, Kind.FACE, "face-zm", -z * h / 2, -z, disk_radius=r)
        self._derived(comp, Kind.POINT, "centre", np.zeros(3))
        self._derived(comp, Kind.POINT, "centre-zp", z * h / 2)
        self._derived(comp, Kind.POINT, "centre-zm", -z * h / 2)

    def _polyhedron_features(self, comp: Component, span: Span) -> None:
        verts = comp.vertices
        assert verts is not None  # a POLYEDRE component has its vertices
        for i, v in enumerate(verts):
            self._derived(comp, Kind.SOMMET, f"sommet-{i}", v)
        edges = set()
        for j, face in enumerate(comp.faces):
            pts = verts[list(face)]
            n = newell_normal(pts)
            self._derived(comp, Kind.FACE, f"face-{j}", pts.mean(axis=0), n / np.linalg.norm(n), pts)
            for a, b in zip(face, face[1:] + face[:1]):
                edges.add((min(a, b), max(a, b)))
        for a, b in sorted(edges):
            d = verts[b] - verts[a]
            self._derived(comp, Kind.ARETE, f"arete-{a}-{b}", verts[a], d / np.linalg.norm(d),
                          segment=[verts[a], verts[b]])

    # -- explicit declarations ---------------------------------------------------------------------
    def _owner_path(self, solid: Solid | None) -> tuple[tuple[str, ...], tuple[str, ...]]:
        return ((solid.path[0],), (solid.name,)) if solid is not None else ((), ())

    def _declaration(self, d: ast.Declaration, solid: Solid | None) -> None:
        opath, onames = self._owner_path(solid)
        name = d.name.text
        common: dict[str, Any] = dict(kind=None, name=name, path=opath + (name_key(name),), solid=solid,
                                      span=d.name.span, derived=False, names=onames + (name,))

        def feature(kind: Kind, **geo) -> Feature:
            f = Feature(**dict(common, kind=kind), **geo)
            self._declare(f)
            return f

        if isinstance(d, ast.WFace):
            point, normal = self.vec(d.point), self.unit(d.normal, "the normal")
            if d.polygon is not None and d.edges is not None:
                raise self._error(codes.MISSING_OR_REPEATED_DECLARATION,
                                  "give either POLYGONE or ARETES, not both", d.span)
            polygon = None
            if d.polygon is not None:
                polygon = self._face_polygon([self.vec(p) for p in d.polygon], point, normal,
                                             [p.span for p in d.polygon])
            f = feature(Kind.FACE, point=point, vector=normal, polygon=polygon)
            if d.edges is not None:
                self.pending.append((_FACES_FROM_EDGES, lambda: self._face_from_edges(f, d)))
        elif isinstance(d, ast.WEdge):
            f = Feature(**dict(common, kind=Kind.ARETE))
            self._declare(f)
            self.pending.append((_EDGE_ENDS, lambda: self._edge_endpoints(f, d, solid)))
        elif isinstance(d, ast.WVertex):
            feature(Kind.SOMMET, point=self.vec(d.point))
        elif isinstance(d, ast.WPoint):
            feature(Kind.POINT, point=self.vec(d.point))
        elif isinstance(d, ast.WPlane):
            feature(Kind.PLAN, point=self.vec(d.point), vector=self.unit(d.normal, "the normal"))
        elif isinstance(d, ast.WLine):
            feature(Kind.DROITE, point=self.vec(d.point), vector=self.unit(d.direction, "the direction"))
        elif isinstance(d, ast.WAxis):
            feature(Kind.AXE, point=self.vec(d.point), vector=self.unit(d.direction, "the direction"))
        elif isinstance(d, ast.WFrame):
            self._declare(Frame(**dict(common, kind=Kind.REPERE), pose=self.pose(d.pose)))
        elif isinstance(d, ast.WVector):
            v = self.vec(d.value)
            if np.linalg.norm(v) <= MIN_DIRECTION:
                raise self._error(codes.INVALID_GEOMETRY, f"vector `{name}` is zero", d.value.span)
            self._declare(Vector(**dict(common, kind=Kind.VECTEUR), value=v))
        elif isinstance(d, ast.WAlias):
            self.pending.append((_ALIASES, lambda: self._alias(d, solid, common)))
        else:  # pragma: no cover - the grammar has no other declaration
            raise AssertionError(d)

    def _face_polygon(self, pts: list[np.ndarray], point: np.ndarray, normal: np.ndarray,
                      spans: list[Span]) -> np.ndarray:
        poly = np.array(pts)
        span = spans[0].to(spans[-1])
        if len(poly) < 3:
            raise self._error(codes.INVALID_GEOMETRY,
                              f"a face polygon needs at least 3 points, found {len(poly)}", span)
        scale = max(1.0, float(np.ptp(poly, axis=0).max()))
        off = np.abs((poly - point) @ normal)
        if off.max() > FLAT * scale:
            k = int(off.argmax())
            raise self._error(codes.FACE_OFF_PLANE,
                              f"polygon point {k + 1} is {off[k]:.3g} mm off the face's plane", spans[k],
                              help="the polygon must lie in the plane through the face's point, normal to its normal")
        n = newell_normal(poly)
        if np.linalg.norm(n) < DEGENERATE_AREA * scale * scale:
            raise self._error(codes.INVALID_GEOMETRY, "the face polygon has zero area", span)
        return poly if float(n @ normal) > 0 else poly[::-1].copy()

    def _local(self, solid: Solid | None, name: ast.Name, kinds: frozenset[Kind], what: str) -> Entity:
        """Resolve a name used inside a declaration: among the entities of ``solid`` when given."""
        if self._namespace is None or len(self._namespace.entities) != len(self.entities):
            self._namespace = Namespace(self.entities)
        diags = Diagnostics()
        found = self._namespace.resolve(name, kinds, diags, what, within=solid)
        if found is None:
            raise LanguageError(diags.items[0])
        return found

    def _edge_endpoints(self, f: Feature, d: ast.WEdge, solid: Solid | None) -> None:
        ends = []
        for e in (d.a, d.b):
            if isinstance(e, ast.Var):
                v = self._local(solid, e.name, frozenset({Kind.SOMMET}), "a vertex")
                assert isinstance(v, Feature)  # a SOMMET
                ends.append(v.point)
            else:
                ends.append(self.vec(e))
        a, b = ends
        length = float(np.linalg.norm(b - a))
        if length < SAME_MM:
            raise self._error(codes.INVALID_GEOMETRY, f"edge `{f.name}` has both ends at the same point", d.span)
        object.__setattr__(f, "point", a)
        object.__setattr__(f, "vector", (b - a) / length)
        object.__setattr__(f, "segment", np.array([a, b]))

    def _face_from_edges(self, f: Feature, d: ast.WFace) -> None:
        assert d.edges is not None and f.vector is not None  # a FACE with ARETES has its normal
        edges = [self._local(f.solid, n, frozenset({Kind.ARETE}), "an edge") for n in d.edges]
        if len(edges) < 3:
            raise self._error(codes.INVALID_GEOMETRY, "a face needs at least 3 bounding edges", d.span)
        segments = []
        for e in edges:
            assert isinstance(e, Feature)  # an ARETE
            if e.segment is None:
                return  # an edge whose ends were in error (reported with the edge)
            segments.append(e.segment)
        # Chain the edges into a loop.
        segs = [list(s) for s in segments]
        loop = [segs[0][0], segs[0][1]]
        rest = segs[1:]
        while rest:
            for i, (a, b) in enumerate(rest):
                if np.linalg.norm(a - loop[-1]) < JOIN_MM:
                    loop.append(b)
                elif np.linalg.norm(b - loop[-1]) < JOIN_MM:
                    loop.append(a)
                else:
                    continue
                rest.pop(i)
                break
            else:
                raise self._error(codes.FACE_OFF_PLANE, "the edges of ARETES do not form a closed loop", d.span)
        if np.linalg.norm(loop[-1] - loop[0]) > JOIN_MM:
            raise self._error(codes.FACE_OFF_PLANE, "the edges of ARETES do not form a closed loop", d.span)
        poly = self._face_polygon(loop[:-1], f.point, f.vector, [d.span])
        object.__setattr__(f, "polygon", poly)

    def _alias(self, d: ast.WAlias, solid: Solid | None, common: dict[str, Any]) -> None:
        target = self._local(solid, d.target, FEATURES | {Kind.REPERE}, "a feature or a frame")
        while isinstance(target, Feature) and target.alias_of is not None:
            target = target.alias_of
        common = dict(common, kind=target.kind)
        e: Entity
        if isinstance(target, Feature):
            e = Feature(**common, point=target.point, vector=target.vector, polygon=target.polygon,
                        disk_radius=target.disk_radius, segment=target.segment, alias_of=target)
        else:
            assert isinstance(target, Frame)  # a REPERE
            e = Frame(**common, pose=target.pose)
        if target.solid is not solid:
            raise self._error(codes.MISSING_OR_REPEATED_DECLARATION,
                              f"ALIAS `{d.name.text}` names `{d.target.text}` of another solid", d.span)
        self._declare(e)

    # -- configurations ----------------------------------------------------------------------------
    def _config(self, form: ast.WConfig) -> None:
        values = tuple(self.num(v) for v in form.values)
        name = form.name.text
        self._declare(Config(Kind.CONFIG, name, (name_key(name),), None, form.name.span, False,
                             names=(name,), values=values, value_spans=tuple(v.span for v in form.values)))

    def _check_configs(self, world: World) -> None:
        configs = [e for e in world.entities if isinstance(e, Config)]
        robot = world.robot
        init = robot.initial_config
        if not configs and init is None and robot.urdf_spec == DEFAULT_URDF:
            return  # the built-in arm is known good; any other URDF is read here, not first when lowering
        try:
            desc = robot.description
        except LanguageError as e:
            self.diags.items.append(e.diagnostic)
            return
        for c in configs:
            whole = c.value_spans[0].to(c.value_spans[-1]) if c.value_spans else c.span
            check_joint_values(c.values, c.value_spans, whole, desc, self.diags)
        if isinstance(init, tuple):
            check_joint_values(init, (robot.initial_config_span,) * len(init), robot.initial_config_span, desc,
                               self.diags)
        elif isinstance(init, ast.Name):
            world.resolve(init, frozenset({Kind.CONFIG}), self.diags, "a joint configuration")


def check_joint_values(values: tuple[float, ...], spans: tuple[Span | None, ...], span: Span | None,
                       desc: RobotDescription, diags: Diagnostics) -> None:
    """E401 / E402 for joint coordinates against the robot's arm joints."""
    if len(values) != desc.dof:
        diags.error(codes.JOINT_COUNT, f"{len(values)} joint coordinates for a robot with {desc.dof} joints", span,
                    notes=[f"the joints are {', '.join(j.name for j in desc.arm_joints)}"])
        return
    for v, s, j in zip(values, spans, desc.arm_joints):
        if not (j.lower - JOINT_SLACK <= v <= j.upper + JOINT_SLACK):
            unit = "mm" if j.type == "prismatic" else "°"
            diags.error(codes.JOINT_OUT_OF_LIMITS, f"{v:g}{unit} is outside the limits of {j.name} "
                        f"[{j.lower:.6g}{unit}, {j.upper:.6g}{unit}]", s)


_T = TypeVar("_T")


def _item(items: dict[type, ast.ComponentItem], t: type[_T]) -> _T:
    """``items[t]``, the item of type ``t`` (the table is keyed by its items' types)."""
    item = items[t]
    assert isinstance(item, t)
    return item


_ROBOT_ITEMS = {ast.WUrdf: "URDF", ast.WToolLink: "LIEN", ast.WBase: "BASE", ast.WTool: "OUTIL",
                ast.WInitialConfig: "CONFIG-INITIALE"}
_COMPONENT_ITEMS = {ast.WPose: "POSE", ast.WDimensions: "DIMENSIONS", ast.WRadius: "RAYON",
                    ast.WHeight: "HAUTEUR", ast.WVertices: "SOMMETS", ast.WFaces: "FACES"}
