"""What every rule of the check pass needs: :class:`Context`.

It holds the program, the world and the diagnostics, what the pass has resolved so far (entities,
situations, variable types, grasped solids, the TypedProgram's content), the caches of the analysis
(loop heads, solved situations, the tool's start pose), and the two entries every rule calls back into:
:meth:`Context.block` (a sequence of instructions, through the ``HANDLERS`` table of ``compiler/check.py``)
and :meth:`Context.situation` (``checking/situations.py``'s ``situation``, given at construction so that
the expressions, which VRF-SITUATION makes contain situations, need not import it).
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Callable, Iterator

from .. import ast, codes
from ..diagnostics import Diagnostics, LanguageError
from ..geometry import Pose
from ..world import Entity, Solid, World, check_joint_values
from .state import Possibility, Resolved, State, Type, Use


class Context:
    def __init__(self, program: ast.Program, world: World, diags: Diagnostics, handlers: dict,
                 situation: Callable[..., list[Resolved]]):
        self.program = program
        self.world = world
        self.diags = diags
        self.handlers = handlers  # instruction type -> check_<instruction>(cx, ins, state) -> State
        self._situation = situation
        self.tool_key = world.robot.tool.path[0]
        self.entities: dict = {}
        self.situations: dict[str, ast.SituationDef] = {}
        self.var_types: dict[str, tuple[Type, ast.Name]] = {}
        self.grasped: dict = {}
        self.quiet = False  # inside the silent fixpoint run of a loop
        self.solved: dict = {}  # situations already solved for consistency
        self.tool_pose: Pose | None = None  # the tool's pose in the initial configuration, when needed
        self.loop_heads: dict = {}  # (id of a TANTQUE, entry state) -> state at its head
        self.assigned_anywhere = {i.target.key: i.target for i in ast.walk_instructions(program.instructions)
                                  if isinstance(i, ast.Assign)}
        self.defined_anywhere = {i.name.key: i for i in ast.walk_instructions(program.instructions)
                                 if isinstance(i, ast.SituationDef)}

    @contextmanager
    def silent(self) -> Iterator[None]:
        saved, quiet = self.diags, self.quiet
        self.diags, self.quiet = Diagnostics(), True
        try:
            yield
        finally:
            self.diags, self.quiet = saved, quiet

    # -- instructions ------------------------------------------------------------------------------
    def block(self, instructions, state: State) -> State:
        for ins in instructions:
            state = self.instruction(ins, state)
        return state

    def instruction(self, ins, state: State) -> State:
        handler = self.handlers[type(ins)]
        try:
            return handler(self, ins, state)
        except LanguageError as e:
            self.diags.items.append(e.diagnostic)
            return state
        except RecursionError:  # the innermost instruction whose nesting exhausts the stack
            what = f"the assignment to `{ins.target.text}`" if isinstance(ins, ast.Assign) else ast.KEYWORDS[type(ins)]
            self.diags.error(codes.NESTED_TOO_DEEPLY, f"{what} is nested too deeply to check", ins.span,
                             help="split deeply nested expressions and loops, e.g. into assignments")
            return state

    def situation(self, sit, use: Use, span=None) -> list[Resolved]:
        """Check one situation where it is used; the relations it resolves to (``checking/situations.py``)."""
        return self._situation(self, sit, use, span)

    # -- names -------------------------------------------------------------------------------------
    def resolve(self, name: ast.Name, kinds: frozenset, what: str) -> Entity | None:
        before = len(self.diags.items)
        e = self.world.resolve(name, kinds, self.diags, what)
        if e is not None:
            self.entities[name.span] = e
        elif self.world.source is None and len(self.diags.items) > before:
            d = self.diags.items[-1]
            if d.code == codes.UNKNOWN_NAME:
                self.diags.items[-1] = type(d)(d.severity, d.code, d.message, d.span, d.labels,
                                               d.notes + ("no world file is loaded: give --world W.lmw or "
                                                          "(INIT-GEO \"W.lmw\")",), d.help)
        return e

    def joint_values(self, values: tuple[float, ...], spans: tuple, span) -> None:
        desc = self.world.robot.description  # raises LanguageError (E403)
        check_joint_values(values, spans, span, desc, self.diags)

    # -- who moves ---------------------------------------------------------------------------------
    def mover(self, p: Possibility) -> frozenset:
        """The keys of the solids that move with the robot in ``p``: its tool, what it holds and the
        solids ASSEMBLER-ed to that."""
        if p.held is None:
            return frozenset({self.tool_key})
        return p.group_of(p.held) | {self.tool_key}

    @staticmethod
    def owner_key(e: Entity) -> str | None:
        return e.solid.path[0] if e.solid is not None else None

    def solid(self, key: str) -> Solid:
        return next(e for e in self.world.lookup((key,)) if isinstance(e, Solid))

    def display(self, key: str) -> str:
        return self.solid(key).name
