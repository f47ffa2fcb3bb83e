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

Each instruction is checked by one function, ``check_<instruction>(cx, ins, state) -> State``, in the module
of its family under ``compiler/checking/`` (``files``, ``motions``, ``contacts``, ``control``) and registered
in :data:`HANDLERS`; ``checking/context.py`` is what they share.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

from . import ast
from .checking import contacts, control, files, motions, situations
from .checking.context import Context
from .checking.state import START, State, Type
from .diagnostics import Diagnostics
from .world import World

__all__ = ["HANDLERS", "Type", "TypedProgram", "check"]


@dataclass(frozen=True)
class TypedProgram:
    """A checked program: the AST, its world, and what the checker resolved."""

    program: ast.Program
    world: World
    entities: dict  # Span of a name occurrence -> Entity
    situations: dict  # key -> ast.SituationDef
    variables: dict  # key -> Type
    grasped: dict  # Span of a SAISIR -> Solid it grasps


#: the checking rule of each instruction (tests/test_dispatch.py: one for every instruction, nothing else);
#: each takes its own node type (Any: a checker of ast.Saisir is not a checker of every node)
HANDLERS: dict[type[ast.Node], Callable[[Context, Any, State], State]] = {
    ast.InitGeo: files.check_init_geo,
    ast.FinGeo: files.check_fin_geo,
    ast.SauvegardeBase: files.check_sauvegarde_base,
    ast.RestaurationBase: files.check_restauration_base,
    ast.RealiserS: motions.check_realiser_s,
    ast.Saisir: motions.check_saisir,
    ast.Lacher: motions.check_lacher,
    ast.Assembler: motions.check_assembler,
    ast.RealiserC: contacts.check_realiser_c,
    ast.SupprimerC: contacts.check_supprimer_c,
    ast.Corriger: contacts.check_corriger,
    ast.TantQue: control.check_tantque,
    ast.Cond: control.check_cond,
    ast.Assign: control.check_assign,
    ast.VrfStatement: control.check_vrf_situation,
    ast.SituationDef: control.check_situation_def,
}


def check(program: ast.Program, world: World, diags: Diagnostics) -> TypedProgram:
    cx = Context(program, world, diags, HANDLERS, situations.situation)
    files.check_placement(cx)
    cx.block(program.instructions, START)
    return TypedProgram(program, world, cx.entities, cx.situations,
                        {k: t for k, (t, _) in cx.var_types.items()}, cx.grasped)
