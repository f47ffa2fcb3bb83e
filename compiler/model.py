"""The static model the lowering pass tracks through a program (thesis §2.1, §4.2.1; docs/ir.md).

Where every solid is (``None``: not known before the program runs), the tool's pose, which solids move
with the tool (the grasped object and what is ASSEMBLER-ed to it, with their poses relative to the tool),
the ASSEMBLER groups, the saved models, and the model-update history of §4.2.1: ``(LIER a b)``,
``(DELIER a b)`` and ``(DEPLACER objet transformation)``, the moves of an object being composed between two
changes of state. Outcomes are nominal: a contact move ends in contact, a guard does not fire.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .geometry import Pose, concat
from .tolerances import SAME_POSE, ZERO


def same_pose(a: Pose | None, b: Pose | None) -> bool:
    if a is None or b is None:
        return a is b
    return bool(np.allclose(a.t, b.t, atol=SAME_POSE, rtol=0) and np.allclose(a.R, b.R, atol=SAME_POSE, rtol=0))


def pose_fingerprint(p: Pose | None) -> tuple | None:
    """A hashable image of a pose, equal for poses equal to well within SAME_POSE (rounded: the same
    pose reached along two paths differs in its last bits)."""
    if p is None:
        return None
    return tuple(np.round(p.R, 10).ravel().tolist()) + tuple(np.round(p.t, 7).tolist())


def pose_sexpr(p: Pose) -> str:
    t = " ".join(_n(x) for x in p.t)
    q = " ".join(_n(x) for x in p.quaternion())
    return f"(TRSF ({t}) ({q}))"


def _n(x: float) -> str:
    s = f"{x:.6f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


@dataclass
class Model:
    tool_key: str
    names: dict  # solid key -> name as written
    poses: dict  # solid key -> solid2world (Pose) or None, for the solids that do not move with the tool
    tool: Pose | None  # tool2world
    attached: dict = field(default_factory=dict)  # key -> solid2tool, for the solids that move with the tool
    held: str | None = None  # the grasped solid
    groups: frozenset = frozenset()  # ASSEMBLER groups (frozensets of keys)
    history: list = field(default_factory=list)
    flushed: dict = field(default_factory=dict)  # key -> the pose at the last history entry of that solid
    saves: dict = field(default_factory=dict)  # file (or None) -> Model
    floating: frozenset = frozenset()  # solids whose pose here is only their last known one: a CORRIGER
    # may have corrected them, or they were released where a contact found them; their run-time model
    # says where they are, and targets on them follow it (the IR's anchors)
    mover_floating: bool = False  # the tool's pose is the nominal outcome of a contact whose real outcome
    # depends on where it was found: situations solved from it become absolute targets or run-time solves

    def copy(self) -> Model:
        return Model(self.tool_key, self.names, dict(self.poses), self.tool, dict(self.attached), self.held,
                     self.groups, list(self.history), dict(self.flushed), dict(self.saves), self.floating,
                     self.mover_floating)

    def fingerprint(self, _seen: dict | None = None) -> tuple:
        """A hashable image of everything the model holds (equal models, bit for bit, give equal ones)."""
        seen = {} if _seen is None else _seen
        if id(self) in seen:
            return seen[id(self)]

        def poses(d: dict) -> tuple:
            return tuple(sorted((k, pose_fingerprint(v)) for k, v in d.items()))
        saves = tuple(sorted(((k is None, k or ""), m.fingerprint(seen)) for k, m in self.saves.items()))
        out = (pose_fingerprint(self.tool), poses(self.poses), poses(self.attached), self.held,
               tuple(sorted(tuple(sorted(g)) for g in self.groups)), tuple(self.history), poses(self.flushed),
               saves, tuple(sorted(self.floating)), self.mover_floating)
        seen[id(self)] = out
        return out

    # -- where things are -----------------------------------------------------------------------------
    def pose(self, key: str | None) -> Pose | None:
        """solid2world of a solid (the world itself for None)."""
        if key is None:
            return Pose.identity()
        if key == self.tool_key:
            return self.tool
        if key in self.attached:
            rel = self.attached[key]
            return None if rel is None or self.tool is None else concat(rel, self.tool)
        return self.poses.get(key)

    def group_of(self, key: str) -> frozenset:
        for g in self.groups:
            if key in g:
                return g
        return frozenset({key})

    def mover_keys(self) -> frozenset:
        return frozenset({self.tool_key}) | frozenset(self.attached)

    # -- what happens ----------------------------------------------------------------------------------
    def move(self, motion_world: Pose | None) -> None:
        """The mover (tool and attached solids) moves by ``motion_world`` (None: to a pose known only at
        run time)."""
        if motion_world is None or self.tool is None:
            self.tool = None
            return
        tool = concat(self.tool, motion_world)
        # a rotation solved from a drifted one doubles its drift: past rounding, take the nearest rotation
        # (only then: re-orthonormalising an exact rotation would make exactly parallel faces not quite)
        drifted = float(np.max(np.abs(tool.R.T @ tool.R - np.eye(3)))) > ZERO
        self.tool = tool.orthonormalized() if drifted else tool

    def place_tool(self, tool2world: Pose | None) -> None:
        self.tool = tool2world
        self.mover_floating = False

    def grasp(self, key: str) -> None:
        """SAISIR: ``key`` and its ASSEMBLER group move with the tool from now on (LIER, §4.2.1); their
        poses relative to the tool are unknown if their poses or the tool's were."""
        self.held = key
        for k in sorted(self.group_of(key)):
            self._flush(k)
            p = self.poses.pop(k, None)
            self.attached[k] = None if (p is None or self.tool is None) else concat(p, self.tool.inverse())
        self.history.append(f"(LIER {self.names[self.tool_key]} {self.names[key]})")

    def release(self, hint: Pose | None = None) -> str | None:
        """LACHER: the held object and its group stay where they are (DELIER, §4.2.1). When the tool's
        pose is known only at run time, ``hint`` (its last known pose) places them: they float."""
        key = self.held
        if key is None:
            return None
        tool = self.tool if self.tool is not None else hint
        for k in sorted(self.attached):
            rel = self.attached[k]
            self.poses[k] = None if rel is None or tool is None else concat(rel, tool)
            if (self.tool is None or self.mover_floating) and self.poses[k] is not None:
                self.floating = self.floating | {k}
            self._flush(k)
        self.attached = {}
        self.held = None
        self.history.append(f"(DELIER {self.names[self.tool_key]} {self.names[key]})")
        return key

    def assemble(self, keys: list[str]) -> None:
        merged = frozenset().union(*(self.group_of(k) for k in keys))
        self.groups = frozenset(g for g in self.groups if not (g & merged)) | {merged}
        first = keys[0]
        for k in keys[1:]:
            self._flush(k)
            self.history.append(f"(LIER {self.names[first]} {self.names[k]})")
        if self.held is not None and self.held in merged:
            for k in merged:
                if k not in self.attached:
                    p = self.poses.pop(k, None)
                    self.attached[k] = None if (p is None or self.tool is None) else concat(p, self.tool.inverse())

    def forget_mover(self) -> None:
        """The mover ends at a pose known only at run time."""
        self.tool = None
        self.mover_floating = False

    def _flush(self, key: str) -> None:
        """Write the composed move of ``key`` since its last entry (§4.2.1 *transf-histo*)."""
        now = self.pose(key)
        before = self.flushed.get(key)
        if key not in self.flushed:
            self.flushed[key] = now
            return
        if now is None or before is None:
            if not same_pose(now, before):
                self.history.append(f"(DEPLACER {self.names[key]} :EXECUTION)")
        elif not same_pose(now, before):
            self.history.append(f"(DEPLACER {self.names[key]} {pose_sexpr(concat(before.inverse(), now))})")
        self.flushed[key] = now

    def flush_all(self) -> None:
        for key in sorted(self.names):
            if key != self.tool_key:
                self._flush(key)

    # -- control flow --------------------------------------------------------------------------------
    def join(self, other: Model) -> Model:
        """The model after paths ending in ``self`` and ``other``: what differs becomes unknown. Solids
        moving with the tool are compared by their pose relative to it (a grasp is rigid)."""
        out = self.copy()
        floating = self.floating | other.floating
        for k in set(self.poses) | set(other.poses):
            if not same_pose(self.poses.get(k), other.poses.get(k)):
                # a floating solid is known up to what the run finds: the pose of one path stands for it
                # (its contact parameters), and targets on it follow its run-time model
                keep = k in floating and self.poses.get(k) is not None and other.poses.get(k) is not None
                out.poses[k] = self.poses[k] if keep else None
        for k in set(self.attached) | set(other.attached):
            if not same_pose(self.attached.get(k), other.attached.get(k)):
                out.attached[k] = None
        if not same_pose(self.tool, other.tool):
            out.tool = None
        if self.held != other.held:  # the checker rejects programs where this matters
            out.held = self.held or other.held
        out.groups = self.groups | other.groups
        out.floating = self.floating | other.floating
        out.mover_floating = self.mover_floating or other.mover_floating
        return out

    def same(self, other: Model) -> bool:
        return same_pose(self.tool, other.tool) and self.held == other.held and self.floating == other.floating and \
            self.mover_floating == other.mover_floating and \
            set(self.poses) == set(other.poses) and set(self.attached) == set(other.attached) and \
            all(same_pose(self.poses[k], other.poses[k]) for k in self.poses) and \
            all(same_pose(self.attached[k], other.attached[k]) for k in self.attached)
