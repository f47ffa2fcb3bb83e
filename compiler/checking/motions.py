"""Motions and what the robot holds: REALISER-S (VIA, GARDE), SAISIR (thesis §2.3.2: never while holding;
its object inferred from the situation or named, never fixed), LACHER (never with empty hands), ASSEMBLER
(groups that move as one)."""

from __future__ import annotations

from dataclasses import replace

from .. import ast, codes
from ..diagnostics import Label
from ..world import Kind, Solid
from .context import Context
from .situations import is_config_ref, unref
from .state import Possibility, Resolved, State, Use


def check_realiser_s(cx: Context, ins: ast.RealiserS, state: State) -> State:
    use = Use("REALISER-S", "motion", state)
    cx.situation(ins.situation, use)
    if ins.via is not None:
        for item in ins.via.items:
            if isinstance(item, ast.ConfigList):
                for n in item.names:
                    cx.resolve(n, frozenset({Kind.CONFIG}), "a joint configuration (CONFIG)")
            else:
                cx.situation(item, use)
    if ins.garde is not None:
        cx.situation(ins.garde.situation, Use("GARDE", "guard", state))
    return state


def check_saisir(cx: Context, ins: ast.Saisir, state: State) -> State:
    holding = sorted({p.held for p in state.possibilities if p.held is not None})
    if holding:
        some = any(p.held is None for p in state.possibilities)
        cx.diags.error(codes.ALREADY_HOLDING,
                       f"SAISIR while {'perhaps ' if some else ''}holding `{cx.display(holding[0])}`",
                       ins.span, help="release it first with LACHER" +
                       ("; on some paths through the loops and conditions above it is still held" if some else ""))
    grasp_state = state.map(lambda p: replace(p, held=None))
    resolved = cx.situation(ins.situation, Use("SAISIR", "grasp", grasp_state))
    obj = grasped_object(cx, ins, resolved, grasp_state)
    if obj is None:
        return state.map(lambda p: replace(p, held=None))
    cx.grasped[ins.span] = obj
    for p in grasp_state.possibilities:
        group = [cx.world.lookup((k,))[0] for k in sorted(p.group_of(obj.path[0]))]
        fixed = [s for s in group if isinstance(s, Solid) and s.is_fixed]
        if obj.is_fixed:
            cx.diags.error(codes.GRASPING_FIXED_SOLID, f"`{obj.name}` is FIXE and cannot be grasped", ins.span,
                           labels=[Label(obj.span, "declared FIXE here")] if obj.span else ())
            break
        if fixed:
            cx.diags.error(codes.GRASPING_FIXED_SOLID,
                           f"`{obj.name}` is assembled to the fixed solid `{fixed[0].name}`",
                           ins.span, help="an ASSEMBLER-ed group moves as one; it cannot leave a fixed solid")
            break
    key = obj.path[0]
    return state.map(lambda p: replace(p, held=key, moved=p.moved | p.group_of(key)))


def grasped_object(cx: Context, ins: ast.Saisir, resolved: list[Resolved], state: State) -> Solid | None:
    """The solid SAISIR grasps: the one its situation relates the tool to, or the one it names (§2.3.2)."""
    candidates: dict[str, Solid] = {}
    for r in resolved:
        for e in (r.left, r.right):
            if e.solid is not None and not e.solid.is_tool:
                candidates[e.solid.path[0]] = e.solid
    named = None
    if ins.object is not None:
        named = cx.resolve(ins.object, frozenset({Kind.SOLIDE}), "a solid")
        if not isinstance(named, Solid):  # None: not found (reported); a SOLIDE otherwise
            return None
        if named.is_tool:
            cx.diags.error(codes.GRASPING_FIXED_SOLID, "the robot cannot grasp its own tool", ins.object.span)
            return None
        if candidates and named.path[0] not in candidates:
            inferred = ", ".join(f"`{s.name}`" for s in candidates.values())
            cx.diags.error(codes.OBJECT_MISMATCH,
                           f"SAISIR names `{ins.object.text}` but its situation is about {inferred}",
                           ins.object.span)
            return None
        return named
    if len(candidates) == 1:
        return next(iter(candidates.values()))
    if not candidates:
        if resolved or isinstance(unref(cx, ins.situation), (ast.JointCoords, ast.FrameTransform)) or \
                is_config_ref(cx, ins.situation):
            cx.diags.error(codes.GRASPED_OBJECT_UNKNOWN, "which object does SAISIR grasp?", ins.situation.span,
                           notes=["its situation relates the robot to no movable solid"],
                           help="name the object after the situation: `(SAISIR … bloc)`")
        return None
    names = " and ".join(f"`{s.name}`" for s in sorted(candidates.values(), key=lambda s: s.name))
    cx.diags.error(codes.GRASPED_OBJECT_UNKNOWN, f"SAISIR could grasp {names}", ins.situation.span,
                   help="name the object after the situation: `(SAISIR … name)`")
    return None


def check_lacher(cx: Context, ins: ast.Lacher, state: State) -> State:
    empty = [p for p in state.possibilities if p.held is None]
    if empty:
        some = len(empty) < len(state.possibilities)
        cx.diags.error(codes.HOLDING_NOTHING,
                       "LACHER while holding nothing" + (" on some paths" if some else ""), ins.span,
                       help="grasp an object first with SAISIR" if not some else
                       "on some paths through the loops and conditions above nothing is grasped")
    after = state.map(lambda p: replace(p, held=None))
    cx.situation(ins.situation, Use("LACHER", "release", after))
    return after


def check_assembler(cx: Context, ins: ast.Assembler, state: State) -> State:
    solids = []
    for n in ins.objects:
        s = cx.resolve(n, frozenset({Kind.SOLIDE}), "a solid")
        if isinstance(s, Solid) and s not in solids:  # None: not found (reported); a SOLIDE otherwise
            solids.append(s)
    if any(s.is_tool for s in solids):
        cx.diags.error(codes.CANNOT_ASSEMBLE, "the robot's tool cannot be assembled to an object", ins.span,
                       help="grasp the object with SAISIR instead")
        return state
    if len(solids) < 2:
        if len(solids) == len(ins.objects):
            cx.diags.error(codes.CANNOT_ASSEMBLE, "ASSEMBLER needs at least two different solids", ins.span)
        return state
    keys = [s.path[0] for s in solids]

    def merge(p: Possibility) -> Possibility:
        merged = frozenset().union(*(p.group_of(k) for k in keys))
        fixed = [k for k in merged if cx.solid(k).is_fixed]
        if fixed and p.held is not None and p.held in merged:
            cx.diags.error(codes.CANNOT_ASSEMBLE, f"ASSEMBLER would bind the held `{cx.display(p.held)}` to the fixed "
                           f"solid `{cx.display(sorted(fixed)[0])}`", ins.span,
                           help="release it with LACHER first")
        groups = frozenset(g for g in p.groups if not (g & merged)) | {merged}
        return replace(p, groups=groups, moved=p.moved | merged if p.held in merged else p.moved)
    return state.map(merge)
