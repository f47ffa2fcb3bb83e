"""The lower pass: ``lower(typed_program, diags) -> ir.Program`` (docs/ir.md, thesis §3.2, §4.2–4.4).

After this pass every instruction is a sequence of IR nodes; every motion carries the solver's account
(method, residuals, degrees of freedom, the rigid motion of the mover in world coordinates) and the
poses of what moved; the static model (:mod:`lmobj.compiler.model`) has been tracked with nominal
outcomes.

Each instruction node type of :mod:`lmobj.compiler.ast` is lowered by the function of :data:`HANDLERS`
named after it (``lower_<instruction>``), in the module of its family: :mod:`.motions` (REALISER-S,
SAISIR, LACHER), :mod:`.contacts` (REALISER-C, SUPPRIMER-C), :mod:`.corrections` (CORRIGER),
:mod:`.control` (TANTQUE, COND, assignments, VRF-SITUATION, SITUATION), :mod:`.bases` (INIT-GEO,
FIN-GEO, SAUVEGARDE-BASE, RESTAURATION-BASE, ASSEMBLER). :mod:`.context` holds the state of a lowering
and what every instruction needs; :mod:`.values` the constants, transformations and tool-frame vectors.
"""

from __future__ import annotations

from .. import ast, ir
from ..check import TypedProgram
from ..diagnostics import Diagnostics
from . import bases, contacts, control, corrections, motions
from .context import BACK_OFF_ABOVE, BACK_OFF_MM, EPS, FORCE, MOMENT, SPEED_APPROACH, SPEED_TRANSFER, Handler, Lowering

__all__ = ["lower", "HANDLERS", "Lowering", "FORCE", "EPS", "MOMENT", "SPEED_TRANSFER", "SPEED_APPROACH",
           "BACK_OFF_ABOVE", "BACK_OFF_MM"]

#: the lowering of each instruction node type
HANDLERS: dict[type[ast.Node], Handler] = {
    ast.RealiserS: motions.lower_realiser_s,
    ast.Saisir: motions.lower_saisir,
    ast.Lacher: motions.lower_lacher,
    ast.RealiserC: contacts.lower_realiser_c,
    ast.SupprimerC: contacts.lower_supprimer_c,
    ast.Corriger: corrections.lower_corriger,
    ast.TantQue: control.lower_tant_que,
    ast.Cond: control.lower_cond,
    ast.Assign: control.lower_assign,
    ast.VrfStatement: control.lower_vrf_statement,
    ast.SituationDef: control.lower_situation_def,
    ast.InitGeo: bases.lower_init_geo,
    ast.FinGeo: bases.lower_fin_geo,
    ast.SauvegardeBase: bases.lower_sauvegarde_base,
    ast.RestaurationBase: bases.lower_restauration_base,
    ast.Assembler: bases.lower_assembler,
}


def lower(typed: TypedProgram, diags: Diagnostics, *, max_iterations: int | None = None) -> ir.Program:
    """``max_iterations``: the bound of every TANTQUE (default: the world's TANTQUE-MAX, 100)."""
    return Lowering(typed, diags, HANDLERS, max_iterations).run()
