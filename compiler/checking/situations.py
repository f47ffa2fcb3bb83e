"""Situations where they are used: named situations, relations and their entities, the contact rules
(real entities, the primitive types of thesis §4.3.2), the mover rule of §3.5 ("relations réorganisées":
one side moves with the robot, the other does not, on every path), and the consistency of situations of
several relations whose poses are known statically (E801, through the solver)."""

from __future__ import annotations

from ..diagnostics import Label
from .. import ast, codes
from ..names import did_you_mean
from ..world import LINE_LIKE, PLANE_LIKE, POINT_LIKE, RELATABLE, Config, Entity, Kind
from .context import Context
from .expressions import transform
from .state import Resolved, Use

#: the roles whose situation the robot must reach, and which must therefore have a solution
SOLVED = ("motion", "grasp", "release", "contact", "correct")
_FORM_NAMES = {ast.JointCoords: "joint coordinates", ast.FrameTransform: "a frame and a transformation"}
_ROLE_NEEDS = {"contact": "contact relations", "maintain": "contact relations to keep",
               "guard": "contact relations to watch for", "correct": "the relations it corrects",
               "verify": "relations to verify"}


def unref(cx: Context, sit):
    """The situation a (chain of) named situation(s) stands for, as far as it is defined."""
    seen = set()
    while isinstance(sit, ast.SituationRef):
        d = cx.situations.get(sit.name.key)
        if d is None or sit.name.key in seen:
            return sit
        seen.add(sit.name.key)
        sit = d.situation
    return sit


def is_config_ref(cx: Context, sit) -> bool:
    return isinstance(sit, ast.SituationRef) and sit.name.key not in cx.situations and any(
        e.kind is Kind.CONFIG for e in cx.world.lookup((sit.name.text,)))


def situation(cx: Context, sit, use: Use, span=None) -> list[Resolved]:
    """Check one situation in its context; the relations it resolves to. ``span`` is where the
    situation is used, when it is a named one."""
    if isinstance(sit, ast.SituationRef):
        return _situation_ref(cx, sit, use)
    if isinstance(sit, ast.Relation):
        r = relation(cx, sit, use, first=True)
        return [r] if r else []
    if isinstance(sit, ast.RelationList):
        out = []
        for i, rel in enumerate(sit.relations):
            r = relation(cx, rel, use, first=i == 0)
            if r:
                out.append(r)
        if len(out) == len(sit.relations) >= 2 and use.role in SOLVED:
            consistency(cx, out, use, span or sit.span)
        return out
    if use.geometric_only:
        cx.diags.error(codes.SITUATION_FORM_NOT_ALLOWED,
                       f"{use.instr} needs {_ROLE_NEEDS[use.role]}, not {_FORM_NAMES[type(sit)]}",
                       sit.span)
        return []
    if isinstance(sit, ast.JointCoords):
        cx.joint_values(tuple(v.value for v in sit.values), tuple(v.span for v in sit.values), sit.span)
        return []
    # FrameTransform: a frame that moves with the robot, moved by a transformation in that frame.
    frame = cx.resolve(sit.frame, frozenset({Kind.REPERE}), "a frame")
    if frame is not None and use.state is not None:
        moving = [p for p in use.state.possibilities if cx.owner_key(frame) in cx.mover(p)]
        if len(moving) < len(use.state.possibilities):
            cx.diags.error(codes.NEITHER_SIDE_MOVES,
                           f"frame `{sit.frame.text}` does not move with the robot", sit.frame.span,
                           help="(repère transformation) moves a frame of the robot's tool or of the object it "
                                "holds")
    transform(cx, sit.transform, use.state)
    return []


def _situation_ref(cx: Context, sit: ast.SituationRef, use: Use) -> list[Resolved]:
    key = sit.name.key
    d = cx.situations.get(key)
    if d is not None and d.span.end <= sit.span.start:  # defined before this use: no cycle possible
        return situation(cx, d.situation, use, sit.span)
    later = cx.defined_anywhere.get(key)
    if later is not None:
        cx.diags.error(codes.SITUATION_ORDER, f"situation `{sit.name.text}` is used before its definition", sit.span,
                       labels=[Label(later.name.span, "defined here")])
        return []
    found = cx.world.lookup(sit.name.parts)
    configs = [e for e in found if isinstance(e, Config)]
    if configs:
        if use.geometric_only:
            cx.diags.error(codes.SITUATION_FORM_NOT_ALLOWED,
                           f"{use.instr} needs {_ROLE_NEEDS[use.role]}, not the joint "
                           f"configuration `{sit.name.text}`", sit.span)
            return []
        cx.entities[sit.name.span] = configs[0]
        cx.joint_values(configs[0].values, (sit.span,) * len(configs[0].values), sit.span)
        return []
    if found:
        cx.diags.error(codes.WRONG_KIND, f"`{sit.name.text}` is {found[0].kind.article}, not a situation", sit.span,
                       help=f"a relation is written `({sit.name.text} SUR other)`")
        return []
    candidates = [d.name.text for d in cx.situations.values()] + cx.world.names_of({Kind.CONFIG})
    cx.diags.error(codes.UNKNOWN_NAME, f"unknown situation `{sit.name.text}`", sit.span,
                   help=did_you_mean(sit.name.text, candidates) or
                   "define it first with (SITUATION name situation)")
    return []


def relation(cx: Context, rel: ast.Relation, use: Use, *, first: bool) -> Resolved | None:
    left = cx.resolve(rel.left, RELATABLE, "a face, edge, vertex, plane, line, point, axis or frame")
    right = cx.resolve(rel.right, RELATABLE, "a face, edge, vertex, plane, line, point, axis or frame")
    if left is None or right is None:
        return None
    frames = (left.kind is Kind.REPERE, right.kind is Kind.REPERE)
    if frames[0] != frames[1]:
        frame, other = (left, right) if frames[0] else (right, left)
        cx.diags.error(codes.FRAME_TO_NON_FRAME,
                       f"frame `{frame.name}` is related to {other.kind.article} (`{other.name}`)",
                       rel.span, help="a frame can only be placed on a frame: (repère SUR repère)")
        return None
    if frames[0] and use.geometric_only:
        cx.diags.error(codes.SITUATION_FORM_NOT_ALLOWED,
                       f"{use.instr} needs {_ROLE_NEEDS[use.role]}, not frames", rel.span)
        return None
    lo, ro = cx.owner_key(left), cx.owner_key(right)
    if lo is not None and lo == ro and left.solid is not None:  # (a key: the entity has a solid)
        cx.diags.error(codes.SAME_SOLID_RELATION,
                       f"`{rel.left.text}` and `{rel.right.text}` both belong to `{left.solid.name}`",
                       rel.span, help="a relation places one solid relative to another")
        return None
    if use.role in ("contact", "maintain", "guard"):
        virtual = [e for e in (left, right) if not e.real]
        if virtual and (first or use.role != "contact"):
            e = virtual[0]
            cx.diags.error(codes.CONTACT_NOT_REAL,
                           f"`{e.name}` is {e.kind.article}, a virtual entity: a contact is between "
                           "faces, edges and vertices", rel.span,
                           labels=[Label(e.span, "declared here")] if e.span else ())
            return None
        if first or use.role == "maintain":
            kinds = {_shape(left), _shape(right)}
            if "plane" not in kinds:
                a, b = _shape(left), _shape(right)
                cx.diags.error(codes.NO_CONTACT_PRIMITIVE, f"no contact primitive for a {a}–{b} contact", rel.span,
                               help="the contact functions of §4.3.1 make point–plane, line–plane and "
                                    "plane–plane contacts")
                return None
    if use.state is not None:
        mover_rule(cx, rel, left, right, use)
    return Resolved(rel, left, right)


def _shape(e: Entity) -> str:
    if e.kind in POINT_LIKE:
        return "point"
    if e.kind in LINE_LIKE:
        return "line"
    if e.kind in PLANE_LIKE:
        return "plane"
    return "frame"


def mover_rule(cx: Context, rel: ast.Relation, left: Entity, right: Entity, use: Use) -> None:
    """One side of the relation moves with the robot and the other does not, on every path (thesis §3.5)."""
    assert use.state is not None  # the caller checks it
    both, neither = [], []
    for p in use.state.possibilities:
        mover = cx.mover(p)
        lm, rm = cx.owner_key(left) in mover, cx.owner_key(right) in mover
        if lm and rm:
            both.append(p)
        elif not lm and not rm:
            neither.append(p)
    total = len(use.state.possibilities)
    if both:
        some = " on some paths" if len(both) < total else ""
        cx.diags.error(codes.BOTH_SIDES_MOVE,
                       f"both `{rel.left.text}` and `{rel.right.text}` move with the robot{some}",
                       rel.span, notes=[_holding_note(cx, both)],
                       help="one side of a relation must stay where it is (thesis §3.5)")
    if neither:
        some = " on some paths" if len(neither) < total else ""
        held = sorted({p.held for p in neither if p.held})
        if use.role == "grasp":
            hint = "SAISIR relates the robot's tool to the object it grasps"
        elif held:
            hint = f"one side must belong to the robot's tool or to the object it holds (`{cx.display(held[0])}`)"
        else:
            hint = "the robot holds nothing here: one side must belong to its tool (grasp an object with SAISIR)"
        cx.diags.error(codes.NEITHER_SIDE_MOVES,
                       f"neither `{rel.left.text}` nor `{rel.right.text}` moves with the robot{some}",
                       rel.span, notes=[_owner_note(left), _owner_note(right)], help=hint)


def consistency(cx: Context, resolved: list[Resolved], use: Use, span) -> None:
    """A situation of several relations must have a solution (the solver's E801, docs/diagnostics.md). It is
    checked here when its poses are known statically: the moving side is one solid, and the fixed
    side is made of solids the program has not moved yet (later passes check the others)."""
    assert use.state is not None  # the roles of SOLVED have one
    possibilities = sorted(use.state.possibilities, key=repr)
    mover = cx.mover(possibilities[0])
    moved = frozenset().union(*(p.moved for p in possibilities))
    pairs = []
    for r in resolved:
        if (cx.owner_key(r.left) in mover) == (cx.owner_key(r.right) in mover):
            return  # the mover rule has already reported it
        pairs.append((r.left, r.right, r.relation) if cx.owner_key(r.left) in mover
                     else (r.right, r.left, r.relation))
    if len({cx.owner_key(m) for m, _, _ in pairs}) != 1:
        return
    if any(cx.owner_key(f) in moved for _, f, _ in pairs):
        return
    key = tuple((id(m), id(f)) for m, f, _ in pairs)
    if key not in cx.solved:
        from ..situations import geo
        from ..solve import Rel, solve
        rels = [Rel(geo(m, "mover", _start_pose(cx, m)), geo(f, "fixed", _start_pose(cx, f)),
                    rel.span.text, rel.span) for m, f, rel in pairs]
        cx.solved[key] = solve(rels)
    sol = cx.solved[key]
    if not sol.ok:
        spans = {id(rel): rel.span for _, _, rel in pairs}
        labels = [Label(spans[id(rel)], f"off by {res.distance:.3g} mm and {res.angle:.3g} rad")
                  for (_, _, rel), res in zip(pairs, sol.residuals) if not res.ok]
        cx.diags.error(codes.INCONSISTENT_SITUATION,
                       "no motion satisfies every relation of this situation", span, labels=labels,
                       notes=["the residuals are those of the motion that comes nearest"])


def _start_pose(cx: Context, e: Entity):
    from ..geometry import Pose
    if e.solid is None:
        return Pose.identity()
    if not e.solid.is_tool:
        return e.solid.pose
    if cx.tool_pose is None:
        from ..kinematics import initial_configuration, tool_pose
        cx.tool_pose = tool_pose(cx.world.robot, initial_configuration(cx.world))
    return cx.tool_pose


def _owner_note(e: Entity) -> str:
    if e.solid is None:
        return f"`{e.name}` belongs to the world"
    return f"`{e.name}` belongs to `{e.solid.name}`" + (" (FIXE)" if e.solid.is_fixed else "")


def _holding_note(cx: Context, possibilities) -> str:
    held = sorted({p.held for p in possibilities if p.held})
    if held:
        return f"the robot holds `{cx.display(held[0])}` here"
    return "the robot holds nothing here"
