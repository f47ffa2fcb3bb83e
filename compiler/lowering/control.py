"""Control flow and values (thesis §2.3.4, Annexe B): TANTQUE (the model at the loop head is a
fixpoint), COND (the model joins its paths), assignments, VRF-SITUATION as an instruction, and
SITUATION definitions (nothing to lower: their uses are)."""

from __future__ import annotations

from .. import ast, ir
from ..geometry import concat
from ..model import Model, pose_fingerprint
from ..solve import solve
from .context import Lowering, Unknown

#: at most this many silent runs of a loop body to reach the model's fixpoint at its head
FIXPOINT_RUNS = 16


def lower_tant_que(cx: Lowering, ins: ast.TantQue) -> list:
    """The model at the loop head is a fixpoint of "run the body once more", computed by silent runs
    of the body; the body is then lowered once from it. A loop met inside another's silent run does
    not iterate to its own fixpoint: one silent run of its body, joined with its entry, stands for
    it (the outer iteration runs it again until nothing changes). So each loop runs its body a
    bounded number of times per run of the loop around it, not that many times per level."""
    entry = cx.model.copy()
    if cx.silent:  # memoised: the fixpoint runs around it meet the same states again and again
        # (the last known pose matters only while the pose is unknown)
        key = (id(ins), entry.fingerprint(), pose_fingerprint(cx.hint) if entry.tool is None else None)
        known = cx.silent_loops.get(key)
        if known is None:
            cx.block(ins.body)
            known = cx.silent_loops[key] = (entry.join(cx.model), cx.hint)
        cx.model, cx.hint = known[0].copy(), known[1]
        return []
    head = cx.hint, cx.guarded  # each run of the body starts from the loop head's last known pose
    for _ in range(FIXPOINT_RUNS):
        cx.model = entry.copy()
        cx.hint, cx.guarded = head
        with cx.quiet():
            cx.block(ins.body)
        joined = entry.join(cx.model)
        if joined.same(entry):
            break
        entry = joined
    cx.model = entry.copy()
    cx.hint, cx.guarded = head
    body = cx.block(ins.body)
    cx.model = entry.join(cx.model)
    _after_loop(cx, ins.condition)
    return [ir.While(condition=cx.expr(ins.condition), body=tuple(body), max_iterations=cx.max_iterations,
                     **cx.kw(ins))]


def _after_loop(cx: Lowering, condition) -> None:
    """A loop `TANTQUE (NON (VRF-SITUATION s))` ends where ``s`` holds: when ``s`` fixes the mover's
    pose, that is where the mover is."""
    if not (isinstance(condition, ast.Not) and isinstance(condition.operand, ast.Vrf)) or \
            cx.model.tool is not None:
        return
    sit = cx.situation(condition.operand.situation)
    if not isinstance(sit, (ast.Relation, ast.RelationList)):
        return
    try:
        rels = cx.rels(sit, hint=True)
    except Unknown:
        return
    sol = solve(rels)
    if sol.ok and sol.dof_left == 0:
        cx.model.place_tool(concat(cx.hint, sol.motion.pose()))


def lower_cond(cx: Lowering, ins: ast.Cond) -> list:
    """Each clause from the model before the COND; after it, the join of the clauses' models (and of the
    model before, unless a clause always runs)."""
    start = cx.model.copy()
    clauses = []
    result: Model | None = None
    exhaustive = False
    head = cx.hint, cx.guarded
    for clause in ins.clauses:
        cx.model = start.copy()
        cx.hint, cx.guarded = head  # each clause from the last known pose before the COND
        body = cx.block(clause.body)
        result = cx.model if result is None else result.join(cx.model)
        exhaustive = clause.test is None or isinstance(clause.test, ast.TrueLit)
        clauses.append((None if clause.test is None else cx.expr(clause.test), tuple(body)))
        if exhaustive:
            break
    if exhaustive:
        assert result is not None  # the clause that always runs ran
        cx.model = result
    else:
        cx.model = start if result is None else result.join(start)
    return [ir.Cond(clauses=tuple(clauses), **cx.kw(ins))]


def lower_assign(cx: Lowering, ins: ast.Assign) -> list:
    return [ir.Assign(var=ins.target.key, value=cx.expr(ins.value), **cx.kw(ins))]


def lower_vrf_statement(cx: Lowering, ins: ast.VrfStatement) -> list:
    return [ir.Verify(test=cx.verify(ins.situation), **cx.kw(ins))]


def lower_situation_def(cx: Lowering, ins: ast.SituationDef) -> list:
    return []
