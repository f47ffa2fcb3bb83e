"""The check pass: ``check(program, world, diags) -> TypedProgram``.

After this pass, in a program without errors:

* every name denotes one entity of the right kind (a relation relates features, or frames with frames;
  directions are vectors; SAISIR names a solid), and contact relations are between real entities with
  a contact primitive for their type (point–plane, line–plane, plane–plane, §4.3.2);
* in every relation one side moves with the robot and the other does not (thesis §3.5), on every path;
* SAISIR never happens while holding and LACHER never with empty hands, on any path through TANTQUE
  and COND; SAISIR's object is known (inferred from the fixed side, or named) and not fixed;
* variables are assigned on every path before use, keep the type of their first assignment, and
  every expression has the type its place needs (number, boolean, vector);
* joint coordinates match the robot's joints and their limits (from the URDF);
* INIT-GEO comes first, FIN-GEO last, RESTAURATION-BASE has something to restore, and named situations
  are defined once, before use.

Checks that need the solver (inconsistent situations, unreachable poses) belong to the solve pass.

The flow analysis runs the program over a set of abstract states (what is held, which solids are
ASSEMBLER-ed, what was saved); a TANTQUE body is iterated to a fixpoint before it is checked.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, replace
from enum import Enum
from pathlib import PurePosixPath
from typing import Iterator

from . import ast
from .diagnostics import Diagnostics, Label, LanguageError
from .names import did_you_mean, name_key
from .world import (LINE_LIKE, PLANE_LIKE, POINT_LIKE, RELATABLE, VECTOR_LIKE, Config, Entity, Kind, Solid,
                    World, check_joint_values)


class Type(str, Enum):
    NUMBER = "number"
    BOOL = "boolean"
    VECTOR = "vector"


@dataclass(frozen=True)
class TypedProgram:
    """A checked program: the AST, its world, and what the checker resolved."""

    program: ast.Program
    world: World
    entities: dict  # Span of a name occurrence -> Entity
    situations: dict  # key -> ast.SituationDef
    variables: dict  # key -> Type
    grasped: dict  # Span of a SAISIR -> Solid it grasps


# -- abstract state --------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Possibility:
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
class _State:
    possibilities: frozenset
    assigned: frozenset  # variables assigned on every path

    def join(self, other: _State) -> _State:
        return _State(_bounded(self.possibilities | other.possibilities), self.assigned & other.assigned)

    def map(self, f) -> _State:
        return _State(frozenset(f(p) for p in self.possibilities), self.assigned)

    def flat_map(self, f) -> _State:
        return _State(_bounded(frozenset(q for p in self.possibilities for q in f(p))), self.assigned)


#: possibilities kept apart; beyond, those holding the same solids in the same groups merge (what they
#: saved becomes alternatives), so that n COND in a row cost n steps, not 2ⁿ possibilities
MAX_POSSIBILITIES = 32


def _bounded(possibilities: frozenset) -> frozenset:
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
        out.add(_Possibility(held, groups, frozenset().union(*(p.saved for p in ps)),
                             frozenset().union(*(p.moved for p in ps)),
                             frozenset().union(*(p.unsaved for p in ps)) | (some - every)))
    return frozenset(out)


# -- situation contexts ----------------------------------------------------------------------------

@dataclass(frozen=True)
class _Ctx:
    instr: str  # the instruction's keyword, for messages
    role: str  # motion | grasp | release | contact | maintain | guard | correct | verify
    state: _State | None  # None: no mover rule (VRF-SITUATION)

    @property
    def geometric_only(self) -> bool:
        return self.role in ("contact", "maintain", "guard", "correct", "verify")


@dataclass
class _Resolved:
    relation: ast.Relation
    left: Entity
    right: Entity


#: the roles whose situation the robot must reach, and which must therefore have a solution
_SOLVED = ("motion", "grasp", "release", "contact", "correct")
_FORM_NAMES = {ast.JointCoords: "joint coordinates", ast.FrameTransform: "a frame and a transformation"}
_ROLE_NEEDS = {"contact": "contact relations", "maintain": "contact relations to keep",
               "guard": "contact relations to watch for", "correct": "the relations it corrects",
               "verify": "relations to verify"}


def check(program: ast.Program, world: World, diags: Diagnostics) -> TypedProgram:
    checker = _Checker(program, world, diags)
    checker.run()
    return TypedProgram(program, world, checker.entities, checker.situations,
                        {k: t for k, (t, _) in checker.var_types.items()}, checker.grasped)


class _Checker:
    def __init__(self, program: ast.Program, world: World, diags: Diagnostics):
        self.program = program
        self.world = world
        self.diags = diags
        self.tool_key = world.robot.tool.path[0]
        self.entities: dict = {}
        self.situations: dict[str, ast.SituationDef] = {}
        self.var_types: dict[str, tuple[Type, ast.Name]] = {}
        self.grasped: dict = {}
        self._quiet = False  # inside the silent fixpoint run of a loop
        self._solved: dict = {}  # situations already solved for consistency
        self._tool_pose = None
        self._loop_heads: dict = {}  # (id of a TANTQUE, entry state) -> state at its head
        self.assigned_anywhere = {i.target.key: i.target for i in ast.walk_instructions(program.instructions)
                                  if isinstance(i, ast.Assign)}
        self.defined_anywhere = {i.name.key: i for i in ast.walk_instructions(program.instructions)
                                 if isinstance(i, ast.SituationDef)}

    @contextmanager
    def silent(self) -> Iterator[None]:
        saved, quiet = self.diags, self._quiet
        self.diags, self._quiet = Diagnostics(), True
        try:
            yield
        finally:
            self.diags, self._quiet = saved, quiet

    # -- program structure -------------------------------------------------------------------------
    def run(self) -> None:
        top = self.program.instructions
        init_seen = None
        for i, ins in enumerate(top):
            if isinstance(ins, ast.InitGeo):
                if init_seen is not None:
                    self.diags.error("E701", "INIT-GEO given twice", ins.span,
                                     labels=[Label(init_seen.span, "first given here")])
                elif i != 0:
                    self.diags.error("E701", "INIT-GEO must be the first instruction", ins.span,
                                     labels=[Label(top[0].span, "the program starts here")])
                init_seen = ins
            if isinstance(ins, ast.FinGeo) and i != len(top) - 1:
                self.diags.error("E702", f"{ast.KEYWORDS[type(top[i + 1])]} after FIN-GEO", top[i + 1].span,
                                 labels=[Label(ins.span, "the session ends here")],
                                 help="FIN-GEO ends the session: it must be the last instruction")
        top_ids = {id(i) for i in top}
        for ins in ast.walk_instructions(top):
            if id(ins) not in top_ids and isinstance(ins, (ast.InitGeo, ast.FinGeo)):
                self.diags.error("E701" if isinstance(ins, ast.InitGeo) else "E702",
                                 f"{ast.KEYWORDS[type(ins)]} must be at the top level of the program", ins.span)
        start = _State(frozenset({_Possibility()}), frozenset())
        self.block(top, start)

    def block(self, instructions, state: _State) -> _State:
        for ins in instructions:
            state = self.instruction(ins, state)
        return state

    def instruction(self, ins, state: _State) -> _State:
        method = getattr(self, "i_" + type(ins).__name__)
        try:
            return method(ins, state)
        except LanguageError as e:
            self.diags.items.append(e.diagnostic)
            return state
        except RecursionError:  # the innermost instruction whose nesting exhausts the stack
            what = f"the assignment to `{ins.target.text}`" if isinstance(ins, ast.Assign) else ast.KEYWORDS[type(ins)]
            self.diags.error("E017", f"{what} is nested too deeply to check", ins.span,
                             help="split deeply nested expressions and loops, e.g. into assignments")
            return state

    # -- instructions ------------------------------------------------------------------------------
    def i_InitGeo(self, ins: ast.InitGeo, state: _State) -> _State:
        return state

    def i_FinGeo(self, ins: ast.FinGeo, state: _State) -> _State:
        return state

    def _model_file(self, ins) -> None:
        """A model file's name stays in the model folder (``--model-dir``, default the program's): a
        relative path without ``..``, without a NUL byte (E607)."""
        if ins.path is None:
            return
        name = ins.path.value
        parts = PurePosixPath(name.replace("\\", "/")).parts
        if "\0" in name or not name or name.startswith(("/", "\\")) or ".." in parts or \
                (len(name) > 1 and name[1] == ":"):
            shown = name.replace("\0", "\\0")
            self.diags.error("E607", f"the model file `{shown}` is not a name inside the "
                             "model folder", ins.path.span,
                             help="model files are read and written in --model-dir (default: the program's "
                                  "folder): give a relative name such as \"depart.lmm\"")

    def i_SauvegardeBase(self, ins: ast.SauvegardeBase, state: _State) -> _State:
        self._model_file(ins)
        key = ins.path.value if ins.path else None
        return state.map(lambda p: replace(p, saved=frozenset(
            {s for s in p.saved if s[0] != key} | {(key, p.held, p.groups, p.moved)}), unsaved=p.unsaved - {key}))

    def i_RestaurationBase(self, ins: ast.RestaurationBase, state: _State) -> _State:
        self._model_file(ins)
        key = ins.path.value if ins.path else None
        missing = [p for p in state.possibilities if key in p.unsaved or not any(s[0] == key for s in p.saved)]
        if missing:
            if key is None:
                some = len(missing) < len(state.possibilities) or \
                    any(s[0] == key for p in missing for s in p.saved)
                self.diags.error("E703", "RESTAURATION-BASE with nothing saved" + (" on some paths" if some else ""),
                                 ins.span, help="save the model first with (SAUVEGARDE-BASE)")
            else:
                self.diags.warning("W004", f"`{key}` is not written by a SAUVEGARDE-BASE of this program", ins.span,
                                   notes=["it is read at run time; the checker assumes the gripper keeps what it "
                                          "holds"])

        def restore(p: _Possibility) -> list[_Possibility]:
            out = [replace(p, held=held, groups=groups, moved=moved) for k, held, groups, moved in p.saved if k == key]
            return out if out and key not in p.unsaved else out + [p]
        return state.flat_map(restore)

    def i_RealiserS(self, ins: ast.RealiserS, state: _State) -> _State:
        ctx = _Ctx("REALISER-S", "motion", state)
        self.situation(ins.situation, ctx)
        if ins.via is not None:
            for item in ins.via.items:
                if isinstance(item, ast.ConfigList):
                    for n in item.names:
                        self.resolve(n, frozenset({Kind.CONFIG}), "a joint configuration (CONFIG)")
                else:
                    self.situation(item, ctx)
        if ins.garde is not None:
            self.situation(ins.garde.situation, _Ctx("GARDE", "guard", state))
        return state

    def i_Saisir(self, ins: ast.Saisir, state: _State) -> _State:
        holding = sorted({p.held for p in state.possibilities if p.held is not None})
        if holding:
            some = any(p.held is None for p in state.possibilities)
            self.diags.error("E301", f"SAISIR while {'perhaps ' if some else ''}holding `{self._display(holding[0])}`",
                             ins.span, help="release it first with LACHER" +
                             ("; on some paths through the loops and conditions above it is still held" if some else ""))
        grasp_state = state.map(lambda p: replace(p, held=None))
        resolved = self.situation(ins.situation, _Ctx("SAISIR", "grasp", grasp_state))
        obj = self._grasped_object(ins, resolved, grasp_state)
        if obj is None:
            return state.map(lambda p: replace(p, held=None))
        self.grasped[ins.span] = obj
        for p in grasp_state.possibilities:
            group = [self.world.lookup((k,))[0] for k in sorted(p.group_of(obj.path[0]))]
            fixed = [s for s in group if isinstance(s, Solid) and s.is_fixed]
            if obj.is_fixed:
                self.diags.error("E304", f"`{obj.name}` is FIXE and cannot be grasped", ins.span,
                                 labels=[Label(obj.span, "declared FIXE here")] if obj.span else ())
                break
            if fixed:
                self.diags.error("E304", f"`{obj.name}` is assembled to the fixed solid `{fixed[0].name}`",
                                 ins.span, help="an ASSEMBLER-ed group moves as one; it cannot leave a fixed solid")
                break
        key = obj.path[0]
        return state.map(lambda p: replace(p, held=key, moved=p.moved | p.group_of(key)))

    def _grasped_object(self, ins: ast.Saisir, resolved: list[_Resolved], state: _State) -> Solid | None:
        candidates: dict[str, Solid] = {}
        for r in resolved:
            for e in (r.left, r.right):
                if e.solid is not None and not e.solid.is_tool:
                    candidates[e.solid.path[0]] = e.solid
        named = None
        if ins.object is not None:
            named = self.resolve(ins.object, frozenset({Kind.SOLIDE}), "a solid")
            if named is None:
                return None
            if named.is_tool:
                self.diags.error("E304", "the robot cannot grasp its own tool", ins.object.span)
                return None
            if candidates and named.path[0] not in candidates:
                inferred = ", ".join(f"`{s.name}`" for s in candidates.values())
                self.diags.error("E305", f"SAISIR names `{ins.object.text}` but its situation is about {inferred}",
                                 ins.object.span)
                return None
            return named
        if len(candidates) == 1:
            return next(iter(candidates.values()))
        if not candidates:
            if resolved or isinstance(self._unref(ins.situation), (ast.JointCoords, ast.FrameTransform)) or \
                    self._is_config_ref(ins.situation):
                self.diags.error("E303", "which object does SAISIR grasp?", ins.situation.span,
                                 notes=["its situation relates the robot to no movable solid"],
                                 help="name the object after the situation: `(SAISIR … bloc)`")
            return None
        names = " and ".join(f"`{s.name}`" for s in sorted(candidates.values(), key=lambda s: s.name))
        self.diags.error("E303", f"SAISIR could grasp {names}", ins.situation.span,
                         help="name the object after the situation: `(SAISIR … name)`")
        return None

    def i_Lacher(self, ins: ast.Lacher, state: _State) -> _State:
        empty = [p for p in state.possibilities if p.held is None]
        if empty:
            some = len(empty) < len(state.possibilities)
            self.diags.error("E302", "LACHER while holding nothing" + (" on some paths" if some else ""), ins.span,
                             help="grasp an object first with SAISIR" if not some else
                             "on some paths through the loops and conditions above nothing is grasped")
        after = state.map(lambda p: replace(p, held=None))
        self.situation(ins.situation, _Ctx("LACHER", "release", after))
        return after

    def _contact_clauses(self, keyword: str, ins, state: _State) -> None:
        self.situation(ins.contact, _Ctx(keyword, "contact", state))
        if ins.suivant is not None:
            self.direction(ins.suivant.direction, state)
        if ins.maintenir is not None:
            self.situation(ins.maintenir.situation, _Ctx("MAINTENIR", "maintain", state))

    def i_RealiserC(self, ins: ast.RealiserC, state: _State) -> _State:
        self._contact_clauses("REALISER-C", ins, state)
        if ins.effort is not None:
            for cond in ins.effort.conditions:
                self.effort_condition(cond, state)
        if ins.garde is not None:
            self.situation(ins.garde.situation, _Ctx("GARDE", "guard", state))
        return state

    def i_SupprimerC(self, ins: ast.SupprimerC, state: _State) -> _State:
        self._contact_clauses("SUPPRIMER-C", ins, state)
        return state

    def i_Corriger(self, ins: ast.Corriger, state: _State) -> _State:
        self.situation(ins.situation, _Ctx("CORRIGER", "correct", state))
        missing = [k for k, v in (("SUIVANT", ins.suivant), ("AMPLITUDE", ins.amplitude)) if v is None]
        if missing:
            self.diags.error("E504", f"CORRIGER without {' and '.join(missing)}", ins.span,
                             help="write `(CORRIGER situation (SUIVANT direction) (AMPLITUDE value))`")
        if ins.suivant is not None:
            self.direction(ins.suivant.direction, state)
        if ins.amplitude is not None:
            self.expect(ins.amplitude.value, Type.NUMBER, state, "AMPLITUDE")
        return state

    def i_VrfStatement(self, ins: ast.VrfStatement, state: _State) -> _State:
        self.diags.warning("W002", "the value of VRF-SITUATION is not used", ins.span,
                           help="use it as a test: `(TANTQUE (NON (VRF-SITUATION …)) FAIRE …)`")
        self.situation(ins.situation, _Ctx("VRF-SITUATION", "verify", None))
        return state

    def i_Assembler(self, ins: ast.Assembler, state: _State) -> _State:
        solids = []
        for n in ins.objects:
            s = self.resolve(n, frozenset({Kind.SOLIDE}), "a solid")
            if s is not None and s not in solids:
                solids.append(s)
        if any(s.is_tool for s in solids):
            self.diags.error("E306", "the robot's tool cannot be assembled to an object", ins.span,
                             help="grasp the object with SAISIR instead")
            return state
        if len(solids) < 2:
            if len(solids) == len(ins.objects):
                self.diags.error("E306", "ASSEMBLER needs at least two different solids", ins.span)
            return state
        keys = [s.path[0] for s in solids]

        def merge(p: _Possibility) -> _Possibility:
            merged = frozenset().union(*(p.group_of(k) for k in keys))
            fixed = [k for k in merged if self._solid(k).is_fixed]
            if fixed and p.held is not None and p.held in merged:
                self.diags.error("E306", f"ASSEMBLER would bind the held `{self._display(p.held)}` to the fixed "
                                 f"solid `{self._display(sorted(fixed)[0])}`", ins.span,
                                 help="release it with LACHER first")
            groups = frozenset(g for g in p.groups if not (g & merged)) | {merged}
            return replace(p, groups=groups, moved=p.moved | merged if p.held in merged else p.moved)
        return state.map(merge)

    def i_TantQue(self, ins: ast.TantQue, state: _State) -> _State:
        # The state at the loop head: the fixpoint of running the body from it (the body may run any
        # number of times). It is computed silently, memoised, and the body is then checked once from it,
        # with reporting; loops nested in a silent run skip that last run, so nesting stays linear.
        key = (id(ins), state)
        entry = self._loop_heads.get(key)
        if entry is None:
            entry = state
            with self.silent():
                for _ in range(32):
                    self.expect(ins.condition, Type.BOOL, entry, "the TANTQUE condition")
                    joined = entry.join(self.block(ins.body, entry))
                    if joined == entry:
                        break
                    entry = joined
            self._loop_heads[key] = entry
        if not self._quiet:
            self.expect(ins.condition, Type.BOOL, entry, "the TANTQUE condition")
            self.block(ins.body, entry)
        return entry

    def i_Cond(self, ins: ast.Cond, state: _State) -> _State:
        result = None
        exhaustive = False
        for clause in ins.clauses:
            if clause.test is None or isinstance(clause.test, ast.TrueLit):
                exhaustive = True
            else:
                self.expect(clause.test, Type.BOOL, state, "a COND test")
            out = self.block(clause.body, state)
            result = out if result is None else result.join(out)
            if exhaustive:
                break
        if not exhaustive:
            result = state if result is None else result.join(state)
        return result

    def i_SituationDef(self, ins: ast.SituationDef, state: _State) -> _State:
        key = ins.name.key
        first = self.situations.get(key)
        if first is not None and first is not ins:
            self.diags.error("E704", f"situation `{ins.name.text}` is defined twice", ins.name.span,
                             labels=[Label(first.name.span, "first defined here")])
            return state
        if any(e.kind is Kind.CONFIG for e in self.world.lookup(ins.name.parts)):
            self.diags.error("E103", f"`{ins.name.text}` is already a configuration of the world", ins.name.span)
        self.situations[key] = ins
        # Names are checked here; who moves is checked where the situation is used.
        self.situation(ins.situation, _Ctx("SITUATION", "define", None))
        return state

    def i_Assign(self, ins: ast.Assign, state: _State) -> _State:
        t = self.expr(ins.value, state)
        key = ins.target.key
        if t is not None:
            known = self.var_types.get(key)
            if known is None:
                self.var_types[key] = (t, ins.target)
            elif known[0] is not t:
                self.diags.error("E505", f"`{ins.target.text}` is a {known[0].value}; it cannot be assigned a "
                                 f"{t.value}", ins.value.span,
                                 labels=[Label(known[1].span, f"first assigned a {known[0].value} here")])
        return _State(state.possibilities, state.assigned | {key})

    # -- situations --------------------------------------------------------------------------------
    def _unref(self, sit):
        seen = set()
        while isinstance(sit, ast.SituationRef):
            d = self.situations.get(sit.name.key)
            if d is None or sit.name.key in seen:
                return sit
            seen.add(sit.name.key)
            sit = d.situation
        return sit

    def _is_config_ref(self, sit) -> bool:
        return isinstance(sit, ast.SituationRef) and sit.name.key not in self.situations and any(
            e.kind is Kind.CONFIG for e in self.world.lookup((sit.name.text,)))

    def situation(self, sit, ctx: _Ctx, span=None) -> list[_Resolved]:
        """Check one situation in its context; the relations it resolves to. ``span`` is where the
        situation is used, when it is a named one."""
        if isinstance(sit, ast.SituationRef):
            return self._situation_ref(sit, ctx)
        if isinstance(sit, ast.Relation):
            r = self.relation(sit, ctx, first=True)
            return [r] if r else []
        if isinstance(sit, ast.RelationList):
            out = []
            for i, rel in enumerate(sit.relations):
                r = self.relation(rel, ctx, first=i == 0)
                if r:
                    out.append(r)
            if len(out) == len(sit.relations) >= 2 and ctx.role in _SOLVED:
                self._consistency(out, ctx, span or sit.span)
            return out
        if ctx.geometric_only:
            self.diags.error("E207", f"{ctx.instr} needs {_ROLE_NEEDS[ctx.role]}, not {_FORM_NAMES[type(sit)]}",
                             sit.span)
            return []
        if isinstance(sit, ast.JointCoords):
            self.joint_values(tuple(v.value for v in sit.values), tuple(v.span for v in sit.values), sit.span)
            return []
        # FrameTransform: a frame that moves with the robot, moved by a transformation in that frame.
        frame = self.resolve(sit.frame, frozenset({Kind.REPERE}), "a frame")
        if frame is not None and ctx.state is not None:
            moving = [p for p in ctx.state.possibilities if self._owner_key(frame) in self._mover(p)]
            if len(moving) < len(ctx.state.possibilities):
                self.diags.error("E202", f"frame `{sit.frame.text}` does not move with the robot", sit.frame.span,
                                 help="(repère transformation) moves a frame of the robot's tool or of the object it "
                                      "holds")
        self.transform(sit.transform, ctx.state)
        return []

    def _situation_ref(self, sit: ast.SituationRef, ctx: _Ctx) -> list[_Resolved]:
        key = sit.name.key
        d = self.situations.get(key)
        if d is not None and d.span.end <= sit.span.start:  # defined before this use: no cycle possible
            return self.situation(d.situation, ctx, sit.span)
        later = self.defined_anywhere.get(key)
        if later is not None:
            self.diags.error("E704", f"situation `{sit.name.text}` is used before its definition", sit.span,
                             labels=[Label(later.name.span, "defined here")])
            return []
        found = self.world.lookup(sit.name.parts)
        configs = [e for e in found if isinstance(e, Config)]
        if configs:
            if ctx.geometric_only:
                self.diags.error("E207", f"{ctx.instr} needs {_ROLE_NEEDS[ctx.role]}, not the joint "
                                 f"configuration `{sit.name.text}`", sit.span)
                return []
            self.entities[sit.name.span] = configs[0]
            self.joint_values(configs[0].values, (sit.span,) * len(configs[0].values), sit.span)
            return []
        if found:
            self.diags.error("E104", f"`{sit.name.text}` is {found[0].kind.article}, not a situation", sit.span,
                             help=f"a relation is written `({sit.name.text} SUR other)`")
            return []
        candidates = [d.name.text for d in self.situations.values()] + self.world.names_of({Kind.CONFIG})
        self.diags.error("E101", f"unknown situation `{sit.name.text}`", sit.span,
                         help=did_you_mean(sit.name.text, candidates) or
                         "define it first with (SITUATION name situation)")
        return []

    def relation(self, rel: ast.Relation, ctx: _Ctx, *, first: bool) -> _Resolved | None:
        left = self.resolve(rel.left, RELATABLE, "a face, edge, vertex, plane, line, point, axis or frame")
        right = self.resolve(rel.right, RELATABLE, "a face, edge, vertex, plane, line, point, axis or frame")
        if left is None or right is None:
            return None
        frames = (left.kind is Kind.REPERE, right.kind is Kind.REPERE)
        if frames[0] != frames[1]:
            frame, other = (left, right) if frames[0] else (right, left)
            self.diags.error("E204", f"frame `{frame.name}` is related to {other.kind.article} (`{other.name}`)",
                             rel.span, help="a frame can only be placed on a frame: (repère SUR repère)")
            return None
        if frames[0] and ctx.geometric_only:
            self.diags.error("E207", f"{ctx.instr} needs {_ROLE_NEEDS[ctx.role]}, not frames", rel.span)
            return None
        lo, ro = self._owner_key(left), self._owner_key(right)
        if lo is not None and lo == ro:
            self.diags.error("E203", f"`{rel.left.text}` and `{rel.right.text}` both belong to `{left.solid.name}`",
                             rel.span, help="a relation places one solid relative to another")
            return None
        if ctx.role in ("contact", "maintain", "guard"):
            virtual = [e for e in (left, right) if not e.real]
            if virtual and (first or ctx.role != "contact"):
                e = virtual[0]
                self.diags.error("E205", f"`{e.name}` is {e.kind.article}, a virtual entity: a contact is between "
                                 "faces, edges and vertices", rel.span,
                                 labels=[Label(e.span, "declared here")] if e.span else ())
                return None
            if first or ctx.role == "maintain":
                kinds = {self._shape(left), self._shape(right)}
                if "plane" not in kinds:
                    a, b = self._shape(left), self._shape(right)
                    self.diags.error("E206", f"no contact primitive for a {a}–{b} contact", rel.span,
                                     help="the contact functions of §4.3.1 make point–plane, line–plane and "
                                          "plane–plane contacts")
                    return None
        if ctx.state is not None:
            self._mover_rule(rel, left, right, ctx)
        return _Resolved(rel, left, right)

    @staticmethod
    def _shape(e: Entity) -> str:
        if e.kind in POINT_LIKE:
            return "point"
        if e.kind in LINE_LIKE:
            return "line"
        if e.kind in PLANE_LIKE:
            return "plane"
        return "frame"

    def _mover_rule(self, rel: ast.Relation, left: Entity, right: Entity, ctx: _Ctx) -> None:
        both, neither = [], []
        for p in ctx.state.possibilities:
            mover = self._mover(p)
            lm, rm = self._owner_key(left) in mover, self._owner_key(right) in mover
            if lm and rm:
                both.append(p)
            elif not lm and not rm:
                neither.append(p)
        total = len(ctx.state.possibilities)
        if both:
            some = " on some paths" if len(both) < total else ""
            self.diags.error("E201", f"both `{rel.left.text}` and `{rel.right.text}` move with the robot{some}",
                             rel.span, notes=[self._holding_note(both)],
                             help="one side of a relation must stay where it is (thesis §3.5)")
        if neither:
            some = " on some paths" if len(neither) < total else ""
            held = sorted({p.held for p in neither if p.held})
            if ctx.role == "grasp":
                hint = "SAISIR relates the robot's tool to the object it grasps"
            elif held:
                hint = f"one side must belong to the robot's tool or to the object it holds (`{self._display(held[0])}`)"
            else:
                hint = "the robot holds nothing here: one side must belong to its tool (grasp an object with SAISIR)"
            self.diags.error("E202", f"neither `{rel.left.text}` nor `{rel.right.text}` moves with the robot{some}",
                             rel.span, notes=[self._owner_note(left), self._owner_note(right)], help=hint)

    def _consistency(self, resolved: list[_Resolved], ctx: _Ctx, span) -> None:
        """A situation of several relations must have a solution (the solver's E801, docs/diagnostics.md). It is
        checked here when its poses are known statically: the moving side is one solid, and the fixed
        side is made of solids the program has not moved yet (later passes check the others)."""
        possibilities = sorted(ctx.state.possibilities, key=repr)
        mover = self._mover(possibilities[0])
        moved = frozenset().union(*(p.moved for p in possibilities))
        pairs = []
        for r in resolved:
            if (self._owner_key(r.left) in mover) == (self._owner_key(r.right) in mover):
                return  # the mover rule has already reported it
            pairs.append((r.left, r.right, r.relation) if self._owner_key(r.left) in mover
                         else (r.right, r.left, r.relation))
        if len({self._owner_key(m) for m, _, _ in pairs}) != 1:
            return
        if any(self._owner_key(f) in moved for _, f, _ in pairs):
            return
        key = tuple((id(m), id(f)) for m, f, _ in pairs)
        if key not in self._solved:
            from .situations import geo
            from .solve import Rel, solve
            rels = [Rel(geo(m, "mover", self._start_pose(m)), geo(f, "fixed", self._start_pose(f)),
                        rel.span.text, rel.span) for m, f, rel in pairs]
            self._solved[key] = solve(rels)
        sol = self._solved[key]
        if not sol.ok:
            spans = {id(rel): rel.span for _, _, rel in pairs}
            labels = [Label(spans[id(rel)], f"off by {res.distance:.3g} mm and {res.angle:.3g} rad")
                      for (_, _, rel), res in zip(pairs, sol.residuals) if not res.ok]
            self.diags.error("E801", "no motion satisfies every relation of this situation", span, labels=labels,
                             notes=["the residuals are those of the motion that comes nearest"])

    def _start_pose(self, e: Entity):
        from .geometry import Pose
        if e.solid is None:
            return Pose.identity()
        if not e.solid.is_tool:
            return e.solid.pose
        if self._tool_pose is None:
            from .kinematics import initial_configuration, tool_pose
            self._tool_pose = tool_pose(self.world.robot, initial_configuration(self.world))
        return self._tool_pose

    def _owner_note(self, e: Entity) -> str:
        if e.solid is None:
            return f"`{e.name}` belongs to the world"
        return f"`{e.name}` belongs to `{e.solid.name}`" + (" (FIXE)" if e.solid.is_fixed else "")

    def _holding_note(self, possibilities) -> str:
        held = sorted({p.held for p in possibilities if p.held})
        if held:
            return f"the robot holds `{self._display(held[0])}` here"
        return "the robot holds nothing here"

    def _mover(self, p: _Possibility) -> frozenset:
        if p.held is None:
            return frozenset({self.tool_key})
        return p.group_of(p.held) | {self.tool_key}

    def _owner_key(self, e: Entity) -> str | None:
        return e.solid.path[0] if e.solid is not None else None

    def _solid(self, key: str) -> Solid:
        return next(e for e in self.world.lookup((key,)) if isinstance(e, Solid))

    def _display(self, key: str) -> str:
        return self._solid(key).name

    # -- names -------------------------------------------------------------------------------------
    def resolve(self, name: ast.Name, kinds: frozenset, what: str) -> Entity | None:
        before = len(self.diags.items)
        e = self.world.resolve(name, kinds, self.diags, what)
        if e is not None:
            self.entities[name.span] = e
        elif self.world.source is None and len(self.diags.items) > before:
            d = self.diags.items[-1]
            if d.code == "E101":
                self.diags.items[-1] = type(d)(d.severity, d.code, d.message, d.span, d.labels,
                                               d.notes + ("no world file is loaded: give --world W.lmw or "
                                                          "(INIT-GEO \"W.lmw\")",), d.help)
        return e

    def joint_values(self, values: tuple[float, ...], spans: tuple, span) -> None:
        desc = self.world.robot.description  # raises LanguageError (E403)
        check_joint_values(values, spans, span, desc, self.diags)

    # -- directions, transformations, expressions -------------------------------------------------
    def direction(self, d: ast.Direction, state: _State) -> None:
        if isinstance(d, (ast.DirVector, ast.DirTranslation)):
            self.expect(d.vector, Type.VECTOR, state, "a direction")
        elif isinstance(d, ast.DirAxis):
            self.point(d.point, state)
            self.expect(d.vector, Type.VECTOR, state, "a rotation axis")
        else:  # DirRotation
            if isinstance(d.axis, ast.MakeAxe):
                self.point(d.axis.point, state)
                self.expect(d.axis.vector, Type.VECTOR, state, "a rotation axis")
            elif isinstance(d.axis, ast.Var):
                self.resolve(d.axis.name, LINE_LIKE, "an axis, a line or an edge")
            else:
                self.diags.error("E502", "expected an axis: `(MAKE-AXE :PT p :VECT v)` or the name of an axis",
                                 d.axis.span)

    def point(self, e: ast.Expr, state: _State) -> None:
        self.expect(e, Type.VECTOR, state, "a point", names=POINT_LIKE)

    def transform(self, t: ast.Transform, state: _State | None) -> None:
        st = state or _State(frozenset(), frozenset(self.var_types))
        if isinstance(t, (ast.Translat, ast.Rot)):
            self.expect(t.vector, Type.VECTOR, st, "a direction" if isinstance(t, ast.Translat) else "a rotation axis")
            self.expect(t.distance if isinstance(t, ast.Translat) else t.angle, Type.NUMBER, st,
                        "a distance" if isinstance(t, ast.Translat) else "an angle")
        elif isinstance(t, ast.Trsf):
            self.expect(t.translation, Type.VECTOR, st, "a translation")
            for q in t.quaternion:
                self.expect(q, Type.NUMBER, st, "a quaternion component")
        else:
            for item in t.items:
                self.transform(item, state)

    def effort_condition(self, cond: ast.Expr, state: _State) -> None:
        if not isinstance(cond, ast.Compare):
            self.diags.error("E503", "an EFFORT condition is `(F > value)`", cond.span,
                             help="F is one of Fx Fy Fz Mx My Mz")
            return
        if not isinstance(cond.left, ast.Sensor):
            self.diags.error("E503", "an EFFORT condition compares a force or a moment", cond.left.span,
                             help="write `(Fz > 15)`: the left side is one of Fx Fy Fz Mx My Mz")
        elif cond.op != ">":
            self.diags.error("E503", f"EFFORT conditions use `>`, not `{cond.op}`", cond.span,
                             help="the robot pushes until the force exceeds the value (thesis §2.3.4)")
        self.expect(cond.right, Type.NUMBER, state, "a force threshold")

    def expect(self, e: ast.Expr, want: Type, state: _State, where: str, names=VECTOR_LIKE) -> None:
        t = self.expr(e, state, names)
        if t is not None and t is not want:
            self.diags.error("E502", f"{where} must be a {want.value}, found a {t.value}", e.span)

    def expr(self, e: ast.Expr, state: _State, names: frozenset = VECTOR_LIKE) -> Type | None:
        """The type of ``e``; a name that is no variable may denote an entity of kind ``names`` (a vector:
        its direction, or a point: its position)."""
        if isinstance(e, ast.Number) or isinstance(e, ast.Sensor):
            return Type.NUMBER
        if isinstance(e, (ast.TrueLit, ast.GuardActive)):
            return Type.BOOL
        if isinstance(e, ast.Var):
            return self.var(e, state, names)
        if isinstance(e, ast.VectorLit):
            ok = True
            for c in e.items:
                t = self.expr(c, state)
                if t is not None and t is not Type.NUMBER:
                    self.diags.error("E502", f"a vector component must be a number, found a {t.value}", c.span)
                    ok = False
            return Type.VECTOR if ok else None
        if isinstance(e, ast.BinOp):
            a, b = self.expr(e.left, state), self.expr(e.right, state)
            if a is None or b is None:
                return None
            if Type.BOOL in (a, b):
                bad = e.left if a is Type.BOOL else e.right
                self.diags.error("E502", f"`{e.op}` needs numbers or vectors, found a boolean", bad.span)
                return None
            if e.op in "+-":
                if a is not b:
                    self.diags.error("E502", f"`{e.op}` between a {a.value} and a {b.value}", e.span)
                    return None
                return a
            if e.op == "*":
                if a is Type.VECTOR and b is Type.VECTOR:
                    self.diags.error("E502", "`*` between two vectors", e.span)
                    return None
                return Type.VECTOR if Type.VECTOR in (a, b) else Type.NUMBER
            if b is Type.VECTOR:
                self.diags.error("E502", "division by a vector", e.right.span)
                return None
            return a
        if isinstance(e, ast.Compare):
            a, b = self.expr(e.left, state), self.expr(e.right, state)
            for t, side in ((a, e.left), (b, e.right)):
                if t is not None and t is not Type.NUMBER:
                    self.diags.error("E502", f"`{e.op}` compares numbers, found a {t.value}", side.span)
                    return Type.BOOL
            return Type.BOOL
        if isinstance(e, (ast.Not, ast.And, ast.Or)):
            operands = (e.operand,) if isinstance(e, ast.Not) else e.operands
            keyword = {ast.Not: "NON", ast.And: "ET", ast.Or: "OU"}[type(e)]
            for o in operands:
                t = self.expr(o, state)
                if t is not None and t is not Type.BOOL:
                    self.diags.error("E502", f"{keyword} needs booleans, found a {t.value}", o.span)
            return Type.BOOL
        if isinstance(e, ast.Vrf):
            self.situation(e.situation, _Ctx("VRF-SITUATION", "verify", None))
            return Type.BOOL
        raise AssertionError(e)  # pragma: no cover

    def var(self, e: ast.Var, state: _State, names: frozenset) -> Type | None:
        key = e.name.key
        if key in self.var_types:
            if key not in state.assigned:
                self.diags.error("E501", f"`{e.name.text}` may be used before it is assigned", e.span,
                                 labels=[Label(self.var_types[key][1].span, "assigned here")],
                                 help="assign it on every path before this point (a TANTQUE body may run zero "
                                      "times; a COND without SINON may run no clause)")
            return self.var_types[key][0]
        if key in self.assigned_anywhere:
            self.diags.error("E501", f"`{e.name.text}` is used before it is assigned", e.span,
                             labels=[Label(self.assigned_anywhere[key].span, "assigned here")])
            return None
        what = "a point or a vertex" if names == POINT_LIKE else "a vector, an edge, a line or an axis"
        if self.world.lookup(e.name.parts):
            return Type.VECTOR if self.resolve(e.name, names, what) is not None else None
        candidates = [n.text for _, n in self.var_types.values()] + self.world.names_of(names)
        hint = did_you_mean(e.name.text, candidates)
        if hint is None and "-" in e.name.text:
            left, _, right = e.name.text.partition("-")
            if left and (name_key(left) in self.var_types or right[:1].isdigit()):
                hint = f"binary minus needs spaces: `{left} - {right}`"
        self.diags.error("E101", f"unknown name `{e.name.text}`", e.span, help=hint)
        return None

