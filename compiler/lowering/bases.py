"""The instructions of the geometric model itself (thesis §4.2): INIT-GEO and FIN-GEO (FIN-GEO writes
the model-update history, §4.2.1), SAUVEGARDE-BASE and RESTAURATION-BASE (the model's files), ASSEMBLER
(LIER of solids to one another, §4.2.1)."""

from __future__ import annotations

from .. import ast, ir
from .context import Lowering


def lower_init_geo(cx: Lowering, ins: ast.InitGeo) -> list:
    return []


def lower_fin_geo(cx: Lowering, ins: ast.FinGeo) -> list:
    cx.model.flush_all()
    return [ir.WriteHistory(entries=tuple(cx.model.history), **cx.kw(ins))]


def lower_sauvegarde_base(cx: Lowering, ins: ast.SauvegardeBase) -> list:
    path = ins.path.value if ins.path else None
    cx.model.saves[path] = cx.model.copy()
    return [ir.Save(path=path, **cx.kw(ins))]


def lower_restauration_base(cx: Lowering, ins: ast.RestaurationBase) -> list:
    path = ins.path.value if ins.path else None
    saved = cx.model.saves.get(path)
    if saved is not None:  # the solids, links and history as saved; the robot stays where it is
        tool, saves = cx.model.tool, cx.model.saves
        cx.model = saved.copy()
        cx.model.tool, cx.model.saves = tool, saves
    else:  # a model written outside this program: read at run time (FIXE solids cannot have moved)
        for k in list(cx.model.poses):
            if k not in cx.fixed:
                cx.model.poses[k] = None
        cx.model.forget_mover()
    return [ir.Restore(path=path, **cx.kw(ins))]


def lower_assembler(cx: Lowering, ins: ast.Assembler) -> list:
    kw = cx.kw(ins)
    solids = [cx.entity(n) for n in ins.objects]
    cx.model.assemble([s.path[0] for s in solids])
    return [ir.Bind(obj=s.name, to=solids[0].name, **kw) for s in solids[1:]]
