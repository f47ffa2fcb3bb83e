"""REALISER-C and SUPPRIMER-C (thesis §4.3), and the contacts GARDE watches (§2.3.3).

REALISER-C follows §4.3.2: TR1 solves the contact situation (it updates the model); TR2 retreats by
2 × INCERTITUDE along the seek direction; without MAINTENIR (and from a known pose) the mover first goes
to TR1∘TR2, the approach; then the contact primitive (§4.3.1), with its parameters computed there
(the pure computations: :mod:`lmobj.compiler.contact`). Each further relation of the contact situation
that is itself a contact is sought after the first, keeping the ones before. EFFORT adds a compliant
move; GARDE guards every motion of the instruction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import ast, codes, contact, ir
from ..arm import CART_STEP_DEG, CART_STEP_MM, pose_steps, slerp_poses
from ..diagnostics import Label
from ..geometry import Pose, axis_angle_to_matrix, concat, normalize
from ..solve import Motion, Rel, Residual, Solution, relation_residual, solve
from ..source import Span
from ..tolerances import SAME_MM, SMALL_ROTATION_RAD
from ..world import Feature
from .context import EPS, FORCE, MOMENT, SPEED_APPROACH, Lowering, Unknown
from .values import axis_parts, check_constant, in_tool


#: the most poses sampled on each line of a guarded move, to bound a contact's range after it
PATH_SAMPLES = 64


# == GARDE and MAINTENIR: which sensor axis watches a contact, with which signed threshold ==========
def guards(cx: Lowering, sit, view: Pose) -> tuple:
    """GARDE's contacts to stop on, seen from ``view``, the pose the move goes to (where they would occur)."""
    base = cx.model.tool or cx.hint
    out = []
    try:
        rels = cx.rels(sit, hint=True)
    except Unknown:
        cx.diags.error(codes.CONTACT_POSE_NOT_STATIC,
                       "GARDE needs the poses of its contacts before the program runs, to know which "
                       "sensor to watch; they are known only at run time here", getattr(sit, "span", None),
                       help="guard contacts with solids whose poses the program knows (not after "
                            "RESTAURATION-BASE of a model saved by another session)")
        return ()
    for rel in rels:
        k, s, _, _ = contact.contact_frame(rel, view, base)
        out.append(ir.Guard(rel.text, k, s * FORCE))
    return tuple(out)


def kept_triple(rel: Rel, tool: Pose, *, plane: bool = True) -> ir.Maintained:
    """A contact kept (§4.3.1's triples: axis, signed force, the direction it is made again along), and,
    with ``plane``, its plane and the rotations it forbids (the contact primitive slides on it and does
    not turn off it)."""
    k, s, _, _ = contact.contact_frame(rel, tool)
    if not plane:
        return ir.Maintained(rel.text, k, s * FORCE, -s * np.eye(3)[k])
    normal, locked = contact.plane_seen(rel, tool)
    return ir.Maintained(rel.text, k, s * FORCE, -s * np.eye(3)[k], normal, locked)


def maintained(cx: Lowering, sit, tool: Pose, *, hint: bool = False) -> tuple:
    """MAINTENIR's contacts, seen from ``tool`` (SUPPRIMER-C's: it only makes them again)."""
    if sit is None:
        return ()
    return tuple(kept_triple(rel, tool, plane=False) for rel in cx.rels(sit, hint=hint))


# == REALISER-C =====================================================================================
def lower_realiser_c(cx: Lowering, ins: ast.RealiserC) -> list:
    """§4.3.2. The contact situation's first relation is the contact sought; each further relation
    that is itself a contact (real faces, edges or vertices, one a face) is sought after it, in turn,
    keeping the ones before; the others only place the approach (TR1). MAINTENIR's contacts are kept
    throughout. The model ends where the robot ends (:mod:`lmobj.compiler.contact`). GARDE's contacts
    are watched by every motion of the instruction (§2.3.3: they stop the motion): the first that stops
    one ends the instruction — what is left of it runs only while ``(GARDE-ACTIVE)`` is false — and the
    mover's pose is then known only at run time."""
    kw = cx.kw(ins)
    relations = cx.relations(ins.contact)
    sensed = [0] + [i for i, r in enumerate(relations) if i > 0 and _is_contact(cx, r)]
    out: list = []
    for step, index in enumerate(sensed):
        out += contact_step(cx, ins, index, sensed[:step], approach=step == 0)
        if step == 0 and not out:
            return []
    if ins.effort is not None and out:
        seek = out[-1].direction
        conds = tuple(_effort_condition(cx, c) for c in ins.effort.conditions)
        out.append(ir.Effort(direction=seek, conditions=conds, dis_max=2.0 * cx.inc_mm, **kw))
    if ins.garde is not None and out:
        out = guarded(out, kw)
        if cx.model.tool is not None:
            cx.hint = cx.model.tool
        cx.model.forget_mover()
    return out


def _effort_condition(cx: Lowering, c: ast.Expr) -> tuple[int, ir.Expr]:
    """EFFORT's ``(F > value)``: (the sensor's index, the value)."""
    assert isinstance(c, ast.Compare) and isinstance(c.left, ast.Sensor)  # the checker: E503 otherwise
    return ir.SENSORS.index(c.left.axis), cx.expr(c.right)


def guarded(nodes: list, kw: dict) -> list:
    """A guarded instruction's motions: each after the first runs only if no GARDE contact stopped
    the one before it."""
    if len(nodes) < 2:
        return nodes
    return [nodes[0], ir.Cond(clauses=((ir.ENot(ir.EGuard()), tuple(guarded(nodes[1:], kw))),), **kw)]


def _is_contact(cx: Lowering, r: ast.Relation) -> bool:
    """A relation between real entities one of which is a face: a contact a primitive can make."""
    a, b = cx.entity(r.left), cx.entity(r.right)
    if not (isinstance(a, Feature) and isinstance(b, Feature) and a.real and b.real):
        return False
    return "FACE" in (a.kind.value, b.kind.value)


@dataclass(frozen=True)
class Primitive:
    """What a contact primitive is computed from (§4.3.2 step 5)."""

    rel: Rel  # the contact sought
    rels: list  # every relation that must hold after it (the contact situation's and those kept)
    sol: Solution  # TR1: the nearest motion that satisfies ``rels``
    tool0: Pose  # the tool pose ``rels`` were computed at: the model's, or the last known one
    start: Pose  # where the primitive starts
    seek: np.ndarray  # the direction (tool frame) the contact is sought along
    rotation: tuple | None  # SUIVANT's imposed rotation (axis, point), tool frame
    maintained: tuple  # the contacts kept (ir.Maintained)
    known: bool = True  # ``tool0`` is the model's pose (false: the last known one)
    rest: Pose | None = None  # the nominal motion from ``start`` to where TR1 leaves the mover (world)
    guards: tuple = ()  # GARDE's
    normal: np.ndarray | None = None  # the contact's plane seen from ``start`` (with contacts to keep)
    path: tuple = ()  # the guarded move the primitive may start anywhere on (its poses: start, VIA, end)
    fixed: str | None = None  # the solid of the contact's fixed side
    sought: int = 0  # the index of ``rel`` in the contact situation


def contact_step(cx: Lowering, ins: ast.RealiserC, index: int, before: list, *, approach: bool) -> list:
    """One contact primitive: the contact relation ``index`` of the situation, keeping MAINTENIR's
    contacts and the relations ``before`` (sought already); with ``approach``, the approach move of
    §4.3.2 steps 3-4 when there is no contact to keep."""
    kw = cx.kw(ins)
    found = _step_relations(cx, ins, before, approach=approach)
    if found is None:
        return []
    rels, kept, tool0, known = found
    if approach and known and not _kept_made(cx, kept):
        return []
    path = cx.guarded_path() if approach and not known else ()
    sol = solve(rels + kept)  # TR1: the contact situation with the contacts kept (the model's update)
    if not sol.ok:
        if not (kept and solve(rels).ok):
            cx.inconsistent(sol, ins.contact, ins)
            return []
        if not _within_uncertainty(cx, ins, sol):
            _incompatible(cx, ins, rels, kept)
            return []
    rel = rels[index]
    kept_triples = tuple(kept_triple(r, tool0) for r in kept)
    tr1 = sol.motion
    tool1 = concat(tool0, tr1.pose())
    out: list[ir.Node] = []
    # the parameters are those of the pose the primitive starts from (§4.3.2 step 5): TR1∘TR2 has
    # TR1's orientation; with contacts to keep (or an unknown pose) there is no approach, the
    # primitive starts where the tool is
    direct = bool(kept_triples) or not known or not approach
    garde = guards(cx, ins.garde.situation, tool1) if ins.garde else ()  # TR1's orientation: the approach's
    seek, rotation = _seek(cx, ins, rel, tool0 if direct else tool1, tool0, direct)
    if not direct:  # §4.3.2 steps 3-4: go near the contact first, at TR1∘TR2
        tr2 = Pose.from_translation(-2.0 * cx.inc_mm * (tool1.R @ seek))
        approach_move = Motion.from_pose(concat(tr1.pose(), tr2), tr1.C)
        # the approach stops early if the contact is made on the way (the fixture nearer than the model
        # says: within the uncertainty); then the primitive starts in contact
        k = int(np.argmax(np.abs(seek)))
        own = ir.Guard(rel.text, k, FORCE if seek[k] < 0 else -FORCE, garde=False)
        saved = cx.model.copy()
        out.append(cx.frame_move(approach_move, kw, solved=ir.Solved(approach_move.pose(), "approach"),
                                 speed=SPEED_APPROACH, mode="CARTESIEN", guards=(own,) + garde))
        start = cx.model.tool
        assert start is not None  # the approach moved the model from its known pose
        cx.model = saved  # the model follows TR1, the nominal outcome of the whole instruction
        rest = concat(approach_move.pose().inverse(), tr1.pose())  # the primitive's own: TR1 ∘ (TR1∘TR2)⁻¹
    else:
        start, rest = tool0, None
    normal = contact.plane_seen(rel, tool0)[0] if kept_triples else None  # direct: ``start`` is ``tool0``
    fixed = cx.owner(list(cx.sides(ins.contact))[index][2])
    node = primitive(cx, ins, Primitive(rel, rels + kept, sol, tool0, start, seek, rotation, kept_triples,
                                        known, rest, garde, normal, path, fixed, index))
    if node.approach:  # the contact's motion is counted from where its approach starts
        move = out[-1]
        assert isinstance(move, ir.MoveFrame)  # the approach, made above
        out[-1] = replace(move, contact_start=True)
    return out + [node]


def _step_relations(cx: Lowering, ins: ast.RealiserC, before: list, *,
                    approach: bool) -> tuple[list[Rel], list[Rel], Pose, bool] | None:
    """(the contact situation's relations, those to keep, the tool pose they were computed at, whether
    that is the model's pose) — from the last known pose when the mover's is known only at run time
    (W006); None after E903, when the poses of the contact are not known at all."""
    keep = ins.maintenir.situation if ins.maintenir else None
    try:
        rels, kept = _contact_rels(cx, ins.contact, keep, before)
        assert cx.model.tool is not None  # the relations were found from it (the mover's pose is known)
        return rels, kept, cx.model.tool, True
    except Unknown as u:
        found = None
        if u.moving and cx.hint is not None:  # from the last known pose (after control flow)
            try:
                found = _contact_rels(cx, ins.contact, keep, before, hint=True)
            except Unknown:
                found = None
        if found is None:
            cx.diags.error(codes.CONTACT_POSE_NOT_STATIC,
                           "REALISER-C needs the poses of its contact before the program runs, to "
                           "compute its parameters (§4.3.2); they are known only at run time here", ins.span,
                           help="contact solids whose poses the program knows (not after RESTAURATION-BASE "
                                "of a model saved by another session)")
            cx.model.forget_mover()
            return None
        if approach:
            guarded = bool(cx.guarded_path())
            where = (", wherever the guard of the move before stopped it: the contact's parameters are computed "
                     "from that move's target, its range covers the whole guarded move," if guarded else
                     ": the contact's parameters are computed from its last known pose,")
            cx.diags.warning(codes.CONTACT_FROM_LAST_POSE,
                             f"the mover's pose is known only at run time here{where} and the contact is sought "
                             "from where the robot is, with no approach move", ins.span,
                             help="precede the REALISER-C with a REALISER-S that fixes the pose, or "
                                  + ("test (GARDE-ACTIVE) first" if guarded else "keep the corrections before it small"))
        return found[0], found[1], cx.hint, False


def _contact_rels(cx: Lowering, contact_sit, keep, before: list, *,
                  hint: bool = False) -> tuple[list[Rel], list[Rel]]:
    """(the contact situation's relations, the relations to keep: MAINTENIR's and those sought before)."""
    rels = cx.rels(contact_sit, hint=hint)
    kept = (cx.rels(keep, hint=hint) if keep is not None else []) + [rels[i] for i in before]
    return rels, kept


def _off(cx: Lowering, res: Residual) -> tuple[bool, bool]:
    """(the distance, the angle) of a residual beyond the world's INCERTITUDE."""
    return res.distance > cx.inc_mm + SAME_MM, res.angle > math.radians(cx.inc_deg) + SMALL_ROTATION_RAD


def _kept_made(cx: Lowering, kept: list[Rel]) -> bool:
    """MAINTENIR keeps contacts already made (thesis §4.3.2: the robot keeps them while it makes the new
    one): each must hold where the instruction starts, within the world's INCERTITUDE (E908 otherwise)."""
    loose = []
    for r in kept:
        res = relation_residual(r)
        far, turned = _off(cx, res)
        if (far and _gap(r) > 0.0) or turned:  # pushed into the face: the transfer's collision (E952)
            loose.append((r, res))
    if not loose:
        return True
    first, others = loose[0][0], loose[1:]
    span = first.span if isinstance(first.span, Span) else None  # a relation from the source has its span
    cx.diags.error(codes.KEPT_CONTACT_NOT_MADE, f"MAINTENIR keeps {first.text}, which is not made here", span,
                   labels=[Label(r.span, "not made either") for r, _ in others if isinstance(r.span, Span)],
                   notes=[f"{r.text} is off by {x.distance:.1f} mm and {math.degrees(x.angle):.1f}° where the "
                          f"instruction starts (INCERTITUDE: {cx.inc_mm:g} mm, {cx.inc_deg:g}°)" for r, x in loose],
                   help="make the contact first (a REALISER-C), then keep it")
    return False


def _gap(r: Rel) -> float:
    """How far the feature is outside a kept contact's face (mm; negative: into it), along the face's
    outward normal; +inf for a relation without a face."""
    if r.type in ("point-plane", "line-plane", "plane-plane") and r.b.direction is not None:
        return float(np.dot(r.b.direction, r.a.point - r.b.point))
    if r.type in ("plane-point", "plane-line") and r.a.direction is not None:
        return float(np.dot(r.a.direction, r.b.point - r.a.point))
    return math.inf


def _within_uncertainty(cx: Lowering, ins: ast.RealiserC, sol: Solution) -> bool:
    """The new contact and the kept ones cannot all hold exactly: when the solver's nearest compromise
    keeps each within the world's INCERTITUDE, the cell may well be so (a stop leaning 0.1°): the model
    takes that compromise (W008); beyond it, the new contact breaks a kept one (E907)."""
    if any(any(_off(cx, r)) for r in sol.residuals):
        return False
    cx.diags.warning(codes.CONTACTS_WITHIN_UNCERTAINTY,
                     "this contact and the contacts kept hold together only within the world's INCERTITUDE: "
                     "the model takes the pose nearest to all of them", ins.span,
                     notes=[f"{r.relation} is off by {r.distance:.3f} mm and {math.degrees(r.angle):.3f}°"
                            for r in sol.residuals if not r.ok],
                     help="if the faces should meet exactly, check their poses in the world file")
    return True


def _incompatible(cx: Lowering, ins, rels: list, kept: list) -> None:
    """MAINTENIR's contacts cannot all hold once the new contact is made: the contact alone would break
    the ones it is not compatible with."""
    alone = solve(rels).motion
    broken = [r for r in kept if not relation_residual(r, alone).ok] or kept
    labels = [Label(r.span, "kept here") for r in broken if r.span is not None]
    cx.diags.error(codes.INCOMPATIBLE_CONTACT, "this contact cannot be made while keeping the contacts of MAINTENIR",
                   rels[0].span or ins.span, labels=labels,
                   notes=[f"making {rels[0].text} breaks {r.text}" for r in broken],
                   help="keep only the contacts the new one is compatible with, or break them first "
                        "(SUPPRIMER-C)")


def _seek(cx: Lowering, ins, rel: Rel, tool1: Pose, tool0: Pose, direct: bool) -> tuple[np.ndarray, tuple | None]:
    """The direction (tool frame) the contact is sought along, and an imposed rotation (axis, point),
    seen from the pose ``tool1`` the contact is solved at (``tool0``: the pose ``rel`` was computed
    at; ``direct``: the primitive starts there, with no approach move)."""
    if ins.suivant is not None:
        d = ins.suivant.direction
        if not ast.is_rotation(d):
            check_constant(cx, d.vector, "the direction")
            v = normalize(in_tool(cx, d.vector, tool1))
            travel = contact.travel(rel, tool0, tool1, v) if direct else 2.0 * cx.inc_mm
            return contact.snapped(v, travel, cx.inc_mm, cx.inc_deg), None
        point, vector = axis_parts(d)
        check_constant(cx, vector, "the rotation axis")
        check_constant(cx, point)
        axis = normalize(in_tool(cx, vector, tool1))
        return contact.principal_seek(rel, tool1), (axis, in_tool(cx, point, tool1, point=True))
    return contact.principal_seek(rel, tool1), None


def primitive(cx: Lowering, ins: ast.RealiserC, p: Primitive) -> ir.Contact:
    """The contact primitive from ``p.start`` (§4.3.1, its parameters §4.3.2 step 5), and the model
    where it leaves the mover."""
    rel, seek, start = p.rel, p.seek, p.start
    a_start = contact.mover_at(rel, p.tool0, start)  # the mover's feature where the primitive starts
    k_axis = int(np.argmax(np.abs(seek)))
    threshold = FORCE if seek[k_axis] < 0 else -FORCE  # fcorf: > 0 moves against its axis
    # §4.3.2: twice the distance to the contact ("cette valeur est doublée"), that distance counted with
    # the world's INCERTITUDE: the fixture may be that much farther, and tilted
    sought = contact.seek_direction(seek, p.maintained, p.normal)  # slid on the kept contacts' planes
    starts = _starts(start, p.path)  # where the primitive may start: after a guard, anywhere on its move
    dis_max = 2.0 * (max(contact.travel(rel, p.tool0, s, sought) for s in starts) + cx.inc_mm)
    rotation_frame = contact.rotation_frame(rel, a_start, start)
    rot_axis = rot_point = angle = None
    if p.rotation is not None:
        rot_axis, rot_point = p.rotation
        angle = contact.rotation_angle(rel, p.tool0, start, rot_axis, rot_point)
        if angle < 0:  # orient the axis so that the contact is made turning positively about it
            rot_axis, angle = -rot_axis, -angle
        farthest = max(abs(contact.rotation_angle(rel, p.tool0, s, rot_axis, rot_point)) for s in starts)
        dis_max = 2.0 * (farthest + math.radians(cx.inc_deg))
    motion, rest = p.sol.motion, p.rest  # with an approach, the primitive comes back to TR1 (module contact)
    if rest is None:
        motion = _reached(cx, ins, p, rotation_frame, (rot_axis, rot_point, angle))
        rest = motion.pose()
    normal = a_start.direction if rel.type in ("plane-point", "plane-line") else rel.b.direction
    assert normal is not None  # the plane's: a contact relates a plane (a face) with something
    oblique = p.rotation is None and contact.oblique(start.R @ sought, normal)
    solved = _update_model(cx, p, motion, rest, oblique)
    places = _places(cx, p)
    return ir.Contact(kind=contact.PRIMITIVE_KIND[rel.type], direction=seek, axis=k_axis, sensor=k_axis,
                      threshold=threshold, dis_max=dis_max, eps=EPS, irot=contact.irot(rel, a_start, start, k_axis),
                      rotation_frame=rotation_frame, rotation=rot_axis, rotation_point=rot_point,
                      moment_limit=MOMENT, maintained=p.maintained, suivant=ins.suivant is not None,
                      guards=p.guards, normal=p.normal, sought=p.sought, mover=cx.mover_names(), solved=solved,
                      model_after=cx.model_after() if cx.model.tool is not None else None, **places, **cx.kw(ins))


def _places(cx: Lowering, p: Primitive) -> dict:
    """§4.3.2 step 1: TR1 updates the model once the contact is made. The mover's pose is measured at
    run time, so the contact places the model of its fixed side (and of what is assembled to it): that
    model moves by the difference between the motion the mover really made, from where the contact
    starts (its approach's start, if it has one) to where it ends, and the motion the model expects
    (``nominal``) — what the sensor found, as CORRIGER's correction is. Only when both ends are known
    here (not from a pose known only at run time, nor after an oblique push, whose end depends on where
    the contact is found), and not for a turn about an imposed axis (SUIVANT's rotation: it stops when
    the turning feature first touches, an edge's far end, which is not the relation's pose: planifie's
    corner turned 1.2° in the model). Those solids' poses here become their last known ones, and
    absolute targets on them follow them (``anchor``)."""
    if p.fixed is None or not p.known or cx.model.tool is None or cx.model.mover_floating or p.rotation is not None:
        return {}
    group = sorted(k for k in cx.model.group_of(p.fixed) if cx.model.poses.get(k) is not None)
    if not group or set(group) & set(cx.model.mover_keys()):
        return {}
    cx.model.floating = cx.model.floating | frozenset(group)
    return {"places": tuple(cx.model.names[k] for k in group), "nominal": concat(p.tool0.inverse(), cx.model.tool),
            "approach": p.rest is not None}


def _starts(start: Pose, path: tuple) -> list[Pose]:
    """``start`` and, after a guarded move (``path``: its poses), the poses it passes through, sampled
    on the straight lines between them every ``CART_STEP_MM`` / ``CART_STEP_DEG`` (at most
    ``PATH_SAMPLES`` a line: the distance to a plane is affine along a line, its direction turning
    smoothly with the tool): the guard may stop the mover at any of them."""
    out = [start]
    for a, b in zip(path, path[1:]):
        out += [a] + list(slerp_poses(a, b, min(PATH_SAMPLES, pose_steps(a, b, CART_STEP_MM, CART_STEP_DEG))))
    return out


def _reached(cx: Lowering, ins, p: Primitive, rotation_frame: np.ndarray, rotation: tuple) -> Motion:
    """Where the primitive leaves the mover, from where the tool is: along the seek direction, turning
    about the rotation frame (or SUIVANT's ``rotation``: axis, point, angle), the kept contacts made
    again along their directions (:func:`lmobj.compiler.contact.reached`); TR1 when it cannot (W007)."""
    start = p.start
    if p.rotation is not None:
        rot_axis, rot_point, angle = rotation
        R = axis_angle_to_matrix(start.R @ rot_axis, angle)
        centre, dirs = start.apply(rot_point), []
    else:  # the seek is made before the turn (runtime/primitives.py): along the tool's direction then;
        # turning about the rotation frame carried by the seek composes to R (x − c) + c + t, t along it
        R, centre = p.sol.motion.R, start.apply(rotation_frame)
        dirs = [start.R @ contact.seek_direction(p.seek, p.maintained, p.normal)]
    # the kept contacts: after the turn, each along its direction slid on the other contacts' planes
    dirs = dirs + [R @ (start.R @ d) for d in contact.remake_directions(p.maintained, p.normal)]
    reached = contact.reached(p.rels, R, centre, dirs, within=None if p.sol.ok else p.sol.residuals)  # W008
    if reached is None:
        cx.diags.warning(codes.CONTACT_MOVE_MISSES_POSE,
                         "the contact primitive's moves cannot reach the pose that satisfies this "
                         "situation: the model takes the nearest pose", ins.span,
                         help="seek the contact along a direction that can reach it (SUIVANT), or keep "
                              "fewer contacts")
        return p.sol.motion
    return reached


def _update_model(cx: Lowering, p: Primitive, motion: Motion, rest: Pose, oblique: bool) -> ir.Solved:
    """The model after the primitive, and the solver's account of it."""
    sol = p.sol
    residuals = tuple((r.relation, r.distance, r.angle) for r in sol.residuals)
    if p.known:
        cx.model.move(motion.pose())
        if oblique:  # where the contact is found decides where the mover ends: known at run time; the
            assert cx.model.tool is not None  # moved from the model's pose (known)
            cx.hint = cx.model.tool  # model keeps the nominal outcome, and what is solved from it
            cx.model.mover_floating = True  # becomes an absolute target or a run-time solve
        return ir.Solved(rest, sol.method, residuals, sol.dof_left, tuple(sol.warnings))
    # where the contact leaves the mover is known only if the contact situation fixes it
    if sol.dof_left == 0:
        cx.model.place_tool(concat(p.tool0, motion.pose()))
    elif cx.model.mover_floating:  # a nominal pose, still floating
        cx.model.move(motion.pose())
    return ir.Solved(None, sol.method, residuals, sol.dof_left, tuple(sol.warnings))


# == SUPPRIMER-C ====================================================================================
def lower_supprimer_c(cx: Lowering, ins: ast.SupprimerC) -> list:
    """Leave a contact (§4.3): by 2 × INCERTITUDE along the contact's away axis (or SUIVANT's
    direction), keeping MAINTENIR's contacts."""
    kw = cx.kw(ins)
    keep = ins.maintenir.situation if ins.maintenir else None
    tool = cx.model.tool
    rels: list[Rel] | None
    try:
        rels = cx.rels(ins.contact)
        assert tool is not None  # the relations were found from it (the mover's pose is known)
        kept = maintained(cx, keep, tool)
    except Unknown as u:
        rels = None
        if u.moving and cx.hint is not None:  # the away direction from the last known pose
            try:
                rels = cx.rels(ins.contact, hint=True)
                kept = maintained(cx, keep, cx.hint, hint=True)
                tool = cx.hint
            except Unknown:
                rels = None
        if rels is None:
            cx.diags.error(codes.CONTACT_POSE_NOT_STATIC,
                           "SUPPRIMER-C needs the poses of its contact before the program runs, to "
                           "know which way to move away", ins.span,
                           help="give the direction: (SUIVANT (x y z)), in the tool frame")
            cx.model.forget_mover()
            return []
    assert tool is not None  # the relations were found from it
    if ins.suivant is not None and not ast.is_rotation(ins.suivant.direction):
        away = normalize(in_tool(cx, ins.suivant.direction.vector, tool))
    else:
        away = -contact.principal_seek(rels[0], tool)
    distance = 2.0 * cx.inc_mm
    motion = None
    if cx.model.tool is not None:
        motion = Pose.from_translation(tool.R @ away * distance)
        cx.model.move(motion)
    return [ir.BreakContact(direction=away, distance=distance, maintained=kept, eps=EPS,
                            mover=cx.mover_names(), solved=ir.Solved(motion, "retreat"),
                            model_after=cx.model_after() if motion is not None else None, **kw)]
