"""REALISER-S, SAISIR and LACHER: moves that make a situation hold (thesis §3.2, §2.3.2, §4.2.1).

REALISER-S solves its situation and moves the *repère déplaçable* (the tool frame, translated onto the
rotation centre when the motion rotates: §4.2.1 *nv-rep-dep*) by the transform expressed in that frame;
frame on frame, joint coordinates and frame + transformation lower as §3.2 lists them; VIA's points are
passed near. SAISIR approaches at reduced speed, closes (or opens) and binds the object; LACHER opens (or
closes), unbinds, and moves away. After control flow that leaves the mover's pose unknown, a situation
that fixes all six degrees of freedom lowers to an absolute target, any other to a run-time Solve node.
"""

from __future__ import annotations

from dataclasses import replace

from .. import ast, codes, ir
from ..geometry import Pose, concat
from ..kinematics import tool_pose
from ..solve import solve
from ..world import Config, Frame, Solid
from .context import SPEED_APPROACH, SPEED_TRANSFER, Lowering, Unknown, error
from .contacts import guards as garde_guards
from .values import transform


def lower_realiser_s(cx: Lowering, ins: ast.RealiserS) -> list:
    before = cx.model.tool
    out = reach(cx, ins.situation, ins, speed=SPEED_TRANSFER, mode="LIBRE", via=ins.via, garde=ins.garde)
    if ins.garde is not None and out and cx.model.tool is not None:
        # a guard stops the move wherever its contact is made: after it the mover's pose is known
        # only at run time (what follows solves from the target, and lowers to absolute targets); it
        # is somewhere on the guarded move (a contact sought next covers all of it)
        cx.hint = cx.model.tool
        if before is not None:
            cx.guarded = (cx.hint, (before,) + tuple(getattr(out[-1], "via", ())) + (cx.hint,))
        cx.model.forget_mover()
        out[-1] = replace(out[-1], model_after=None)
    return out


def lower_saisir(cx: Lowering, ins: ast.Saisir) -> list:
    """§2.3.2: DEPLACER at the approach speed, the gripper, LIER (§4.2.1)."""
    kw = cx.kw(ins)
    out = reach(cx, ins.situation, ins, speed=SPEED_APPROACH, mode="CARTESIEN")
    obj: Solid = cx.typed.grasped[ins.span]
    out.append(ir.Gripper(action=ins.gripper_action, **kw))
    cx.model.grasp(obj.path[0])
    out.append(ir.Bind(obj=obj.name, to=cx.tool_name, **kw))
    return out


def lower_lacher(cx: Lowering, ins: ast.Lacher) -> list:
    """§2.3.2: the gripper, DELIER (§4.2.1), DEPLACER away."""
    kw = cx.kw(ins)
    out: list[ir.Node] = [ir.Gripper(action=ins.gripper_action, **kw)]
    key = cx.model.release(hint=cx.hint)  # an unknown pose: released where it was last known
    if key is not None:
        out.append(ir.Unbind(obj=cx.model.names[key], from_=cx.tool_name, **kw))
    return out + reach(cx, ins.situation, ins, speed=SPEED_TRANSFER, mode="LIBRE")


def reach(cx: Lowering, sit, ins, *, speed: float, mode: str, via=None, garde=None) -> list:
    """Move the mover so that ``sit`` holds (REALISER-S, SAISIR's approach, LACHER's move away)."""
    kw = cx.kw(ins)
    sit = cx.situation(sit)
    garde_sit = garde.situation if garde is not None else None
    if isinstance(sit, ast.JointCoords) or (isinstance(sit, ast.SituationRef)):
        values = tuple(v.value for v in sit.values) if isinstance(sit, ast.JointCoords) else \
            _config(cx, sit.name).values
        out = [_joints(cx, c, kw, speed) for c in _via_configs(cx, via)]
        out.append(_joints(cx, values, kw, speed))
        return out
    if isinstance(sit, ast.FrameTransform):
        return [_frame_transform(cx, sit, kw, speed, mode, garde_sit)]
    via_poses = tuple(p for item in via.items for p in _via_poses(cx, item)) if via is not None else ()
    try:
        rels = cx.rels(sit)
    except Unknown as u:
        if u.moving:
            return [_reach_absolute(cx, sit, kw, speed, mode, garde_sit)]
        return [_reach_runtime(cx, sit, kw, speed, mode, garde_sit)]
    sol = solve(rels)
    if not sol.ok:
        cx.inconsistent(sol, sit, ins)
        return []
    tool = cx.model.tool
    assert tool is not None  # the relations were found from it (the mover's pose is known)
    target = concat(tool, sol.motion.pose())
    guards = garde_guards(cx, garde_sit, target) if garde_sit is not None else ()
    if len(rels) == 1 and rels[0].type == "frame-frame":  # §3.2: DEPLACER repère-1 A repère-2
        frames = _frame_pair(cx, sit)
        frame_in_tool = concat(frames[0][1], tool.inverse())
        anchor = _anchor(cx, sit)
        cx.model.move(sol.motion.pose())
        return [ir.MoveFrame(frame=frames[0][0], frame_in_tool=frame_in_tool, target=target, mode=mode,
                             speed=speed, via=via_poses, guards=guards, target_frame=frames[1][0],
                             target_frame_pose=frames[1][1], mover=cx.mover_names(),
                             solved=cx.solved(sol), model_after=cx.model_after(), **anchor, **kw)]
    if via_poses or cx.fixed_keys(sit) & cx.model.floating:
        # an absolute target (LM's DEPLACER r A r2 VIA …); on a solid the run may find elsewhere (placed by
        # a contact, corrected) it follows that solid's model: the contact or the correction left the
        # mover, relative to it, where the model says (up to what the mover was off before), so this is
        # the pose a run-time solve would find
        anchor = _anchor(cx, sit)
        cx.model.move(sol.motion.pose())
        return [ir.MoveFrame(frame="robot", target=target, mode=mode, speed=speed, via=via_poses, guards=guards,
                             relations=cx.relrefs(sit), mover=cx.mover_names(), solved=cx.solved(sol),
                             model_after=cx.model_after(), **anchor, **kw)]
    return [cx.frame_move(sol.motion, kw, solved=cx.solved(sol), speed=speed, mode=mode, guards=guards)]


def _anchor(cx: Lowering, sit) -> dict:
    """An absolute target on a floating solid (a CORRIGER may have corrected it, or a contact placed it
    where it was found) follows that solid's model at run time: the MoveFrame fields that say so."""
    corrected = sorted(cx.fixed_keys(sit) & cx.model.floating)
    if not corrected:
        return {}
    if len(corrected) > 1:
        names = ", ".join(cx.model.names[k] for k in corrected)
        cx.diags.error(codes.SEVERAL_CORRECTED_SOLIDS,
                       f"this target depends on several solids whose poses are known only at run "
                       f"time ({names}: corrected, or placed where a contact found them)",
                       getattr(sit, "span", None),
                       help="give the target relative to one of them")
        return {}
    pose = cx.model.pose(corrected[0])
    return {} if pose is None else {"anchor": cx.model.names[corrected[0]], "anchor_pose": pose}


def _frame_pair(cx: Lowering, sit) -> tuple:
    """((mover frame name, its pose), (fixed frame name, its pose)) of a frame-on-frame situation."""
    rel = sit if isinstance(sit, ast.Relation) else sit.relations[0]
    a, b = cx.entity(rel.left), cx.entity(rel.right)
    if cx.owner(a) not in cx.model.mover_keys():
        a, b = b, a
    assert isinstance(a, Frame) and isinstance(b, Frame)  # the checker: frames relate only with frames
    return ((a.name, concat(a.pose, cx.pose_of(cx.owner(a), True))),
            (b.qualified, concat(b.pose, cx.pose_of(cx.owner(b), False))))


def _reach_absolute(cx: Lowering, sit, kw, speed, mode, garde_sit):
    """A situation solved from the last known pose (``hint``): an absolute target when it fixes the
    pose (anchored to a floating fixed side), otherwise a run-time solve."""
    try:
        rels = cx.rels(sit, hint=True)
    except Unknown:
        rels = None
    if rels is not None:
        sol = solve(rels)
        if sol.ok and sol.dof_left == 0:  # the situation fixes the pose: an absolute target
            target = concat(cx.hint, sol.motion.pose())
            guards = garde_guards(cx, garde_sit, target) if garde_sit is not None else ()
            anchor = _anchor(cx, sit)
            cx.model.place_tool(target)
            solved = ir.Solved(None, sol.method, tuple((r.relation, r.distance, r.angle)
                                                       for r in sol.residuals), 0, tuple(sol.warnings))
            return ir.MoveFrame(frame="robot", target=target, mode=mode, speed=speed, guards=guards,
                                relations=cx.relrefs(sit), mover=cx.mover_names(), solved=solved,
                                model_after=cx.model_after(), **anchor, **kw)
    return _reach_runtime(cx, sit, kw, speed, mode, garde_sit)


def _reach_runtime(cx: Lowering, sit, kw, speed, mode, garde_sit):
    """A situation solved at run time (RuntimeSolve), from wherever the mover is then."""
    guards = garde_guards(cx, garde_sit, cx.hint) if garde_sit is not None else ()
    cx.model.forget_mover()
    return ir.RuntimeSolve(relations=cx.relrefs(sit), mode=mode, speed=speed, guards=guards,
                           mover=cx.mover_names(), solved=ir.Solved(None, "runtime"), **kw)


# == joint coordinates, VIA (§2.3.1, §3.2) ===========================================================
def _joints(cx: Lowering, values, kw, speed) -> ir.MoveJoints:
    new = tool_pose(cx.robot, values)
    old = cx.model.tool
    motion = None if old is None else concat(old.inverse(), new)
    cx.model.place_tool(new)
    return ir.MoveJoints(values=tuple(float(v) for v in values), speed=speed, mover=cx.mover_names(),
                         solved=ir.Solved(motion, "joints"), model_after=cx.model_after(), **kw)


def _config(cx: Lowering, name: ast.Name) -> Config:
    e = cx.typed.entities.get(name.span)
    if isinstance(e, Config):
        return e
    return next(x for x in cx.world.lookup(name.parts) if isinstance(x, Config))


def _via_configs(cx: Lowering, via):
    if via is None:
        return []
    out = []
    for item in via.items:
        names = item.names if isinstance(item, ast.ConfigList) else \
            [item.name] if isinstance(item, ast.SituationRef) else []
        out += [_config(cx, n).values for n in names]
    return out


def _via_poses(cx: Lowering, item) -> tuple:
    """A tool pose (world) to pass near: a configuration through forward kinematics, or where a
    situation would put the tool from the current pose."""
    if isinstance(item, ast.ConfigList):
        return tuple(tool_pose(cx.robot, _config(cx, n).values) for n in item.names)
    sit = cx.situation(item)
    if isinstance(item, ast.SituationRef) and not isinstance(sit, (ast.Relation, ast.RelationList)):
        return (tool_pose(cx.robot, _config(cx, item.name).values),)
    if isinstance(sit, ast.JointCoords):
        return (tool_pose(cx.robot, tuple(v.value for v in sit.values)),)
    tool = cx.model.tool or cx.hint  # after a guarded move: from the last known pose, as the target
    if isinstance(sit, ast.FrameTransform):
        motion = _frame_motion(cx, sit, tool)
        if motion is None:
            raise error(codes.CONTACT_POSE_NOT_STATIC,
                        "this VIA point needs the pose of its frame before the program runs",
                        sit.span)
        return (concat(tool, motion),)
    try:
        rels = cx.rels(sit, hint=True)
    except Unknown:
        raise error(codes.CONTACT_POSE_NOT_STATIC,
                    "this VIA point needs poses known before the program runs; they are known "
                    "only at run time here", sit.span,
                    help="pass through joint configurations (CONFIG) or frames of solids whose poses the "
                         "program knows") from None
    sol = solve(rels)
    if not sol.ok:
        raise error(codes.INCONSISTENT_SITUATION, "no motion satisfies every relation of this VIA situation", sit.span)
    return (concat(tool, sol.motion.pose()),)


# == frame + transformation (§3.2) ===================================================================
def _frame_transform(cx: Lowering, sit: ast.FrameTransform, kw, speed, mode, garde_sit) -> ir.Node:
    """(repère transformation): the frame, on the mover, moves by the transformation expressed in it
    (§3.2: LIER repère A ROBOT; DEPLACER repère DE transformation)."""
    frame = cx.entity(sit.frame)
    assert isinstance(frame, Frame)  # the checker: a REPERE
    T = transform(cx, sit.transform)
    frame_in_tool = _frame_in_tool(cx, frame)
    tool = cx.model.tool
    motion = _frame_motion(cx, sit, tool)
    if motion is None and tool is None:  # from a pose known only at run time: its nominal outcome
        nominal = _frame_motion(cx, sit, cx.hint)
        if nominal is not None:
            cx.shift_hint(nominal)
    view = concat(tool, motion) if tool is not None and motion is not None else cx.hint
    guards = garde_guards(cx, garde_sit, view) if garde_sit is not None else ()
    cx.model.move(motion)
    return ir.MoveFrame(frame=frame.name, frame_in_tool=frame_in_tool or Pose.identity(), relative=T, mode=mode,
                        speed=speed, guards=guards, mover=cx.mover_names(),
                        solved=ir.Solved(motion, "transform"), model_after=cx.model_after(), **kw)


def _frame_in_tool(cx: Lowering, frame: Frame) -> Pose | None:
    owner = cx.owner(frame)
    rel = Pose.identity() if owner == cx.tool_key else cx.model.attached.get(owner)
    return None if rel is None else concat(frame.pose, rel)


def _frame_motion(cx: Lowering, sit: ast.FrameTransform, tool: Pose | None) -> Pose | None:
    """The world motion of the mover that moves ``sit``'s frame by its transformation, the tool at
    ``tool`` (None: not known before the program runs)."""
    frame = cx.entity(sit.frame)
    assert isinstance(frame, Frame)  # the checker: a REPERE
    frame_in_tool = _frame_in_tool(cx, frame)
    if tool is None or frame_in_tool is None:
        return None
    frame2world = concat(frame_in_tool, tool)
    return concat(concat(frame2world.inverse(), transform(cx, sit.transform)), frame2world)
