"""What the check pass's flow analysis tracks, and the small records its rules pass around.

The analysis runs the program over a set of abstract states (:class:`Possibility`: what is held, which
solids are ASSEMBLER-ed, what was saved); :class:`State` is the set of them at one point of the program,
with the variables assigned on every path, joined at the ends of COND and TANTQUE.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from .. import ast
from ..world import Entity


class Type(str, Enum):
    NUMBER = "number"
    BOOL = "boolean"
    VECTOR = "vector"


@dataclass(frozen=True)
class Possibility:
    held: str | None = None  # key of the solid held by the gripper
    groups: frozenset = frozenset()  # frozensets of solid keys bound by ASSEMBLER (size >= 2)
    saved: frozenset = frozenset()  # (file key or None, held, groups, moved); one key more than once: either
    moved: frozenset = frozenset()  # keys of the solids that have moved since the start
    unsaved: frozenset = frozenset()  # file keys (or None) that may not be saved (merged possibilities)

    def group_of(self, key: str) -> frozenset:
        for g in self.groups:
            if key in g:
                return g
        return frozenset({key})


@dataclass(frozen=True)
class State:
    possibilities: frozenset
    assigned: frozenset  # variables assigned on every path

    def join(self, other: State) -> State:
        return State(bounded(self.possibilities | other.possibilities), self.assigned & other.assigned)

    def map(self, f) -> State:
        return State(frozenset(f(p) for p in self.possibilities), self.assigned)

    def flat_map(self, f) -> State:
        return State(bounded(frozenset(q for p in self.possibilities for q in f(p))), self.assigned)


#: the state at the start of a program: holding nothing, nothing assembled, saved or assigned
START = State(frozenset({Possibility()}), frozenset())

#: possibilities kept apart; beyond, those holding the same solids in the same groups merge (what they
#: saved becomes alternatives), so that n COND in a row cost n steps, not 2ⁿ possibilities
MAX_POSSIBILITIES = 32


def bounded(possibilities: frozenset) -> frozenset:
    if len(possibilities) <= MAX_POSSIBILITIES:
        return possibilities
    by_hold: dict = {}
    for p in possibilities:
        by_hold.setdefault((p.held, p.groups), []).append(p)
    out = set()
    for (held, groups), ps in by_hold.items():
        keys = [frozenset(s[0] for s in p.saved) for p in ps]
        every = frozenset.intersection(*keys)
        some = frozenset.union(*keys)
        out.add(Possibility(held, groups, frozenset().union(*(p.saved for p in ps)),
                            frozenset().union(*(p.moved for p in ps)),
                            frozenset().union(*(p.unsaved for p in ps)) | (some - every)))
    return frozenset(out)


# -- where a situation is used ---------------------------------------------------------------------

@dataclass(frozen=True)
class Use:
    """Where a situation is checked: the instruction, the role the situation plays there, and the state
    (None: no mover rule, as in VRF-SITUATION and SITUATION definitions)."""

    instr: str  # the instruction's keyword, for messages
    role: str  # motion | grasp | release | contact | maintain | guard | correct | verify | define
    state: State | None

    @property
    def geometric_only(self) -> bool:
        return self.role in ("contact", "maintain", "guard", "correct", "verify")


@dataclass
class Resolved:
    relation: ast.Relation
    left: Entity
    right: Entity
