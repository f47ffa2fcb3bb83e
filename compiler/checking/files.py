"""The session and its model files: INIT-GEO first and FIN-GEO last, at the top level; SAUVEGARDE-BASE
and RESTAURATION-BASE (what a restore brings back, on every path, and whether there is something to
restore); model file names stay inside the model folder."""

from __future__ import annotations

from dataclasses import replace
from pathlib import PurePosixPath

from .. import ast, codes
from ..diagnostics import Label
from .context import Context
from .state import Possibility, State


def check_placement(cx: Context) -> None:
    """INIT-GEO is the program's first instruction and FIN-GEO its last, both at the top level."""
    top = cx.program.instructions
    init_seen = None
    for i, ins in enumerate(top):
        if isinstance(ins, ast.InitGeo):
            if init_seen is not None:
                cx.diags.error(codes.INIT_GEO_MISPLACED, "INIT-GEO given twice", ins.span,
                               labels=[Label(init_seen.span, "first given here")])
            elif i != 0:
                cx.diags.error(codes.INIT_GEO_MISPLACED, "INIT-GEO must be the first instruction", ins.span,
                               labels=[Label(top[0].span, "the program starts here")])
            init_seen = ins
        if isinstance(ins, ast.FinGeo) and i != len(top) - 1:
            cx.diags.error(codes.AFTER_FIN_GEO, f"{ast.KEYWORDS[type(top[i + 1])]} after FIN-GEO", top[i + 1].span,
                           labels=[Label(ins.span, "the session ends here")],
                           help="FIN-GEO ends the session: it must be the last instruction")
    top_ids = {id(i) for i in top}
    for ins in ast.walk_instructions(top):
        if id(ins) not in top_ids and isinstance(ins, (ast.InitGeo, ast.FinGeo)):
            cx.diags.error(codes.INIT_GEO_MISPLACED if isinstance(ins, ast.InitGeo) else codes.AFTER_FIN_GEO,
                           f"{ast.KEYWORDS[type(ins)]} must be at the top level of the program", ins.span)


def check_init_geo(cx: Context, ins: ast.InitGeo, state: State) -> State:
    return state  # its world file is read by the driver; its place is checked by check_placement


def check_fin_geo(cx: Context, ins: ast.FinGeo, state: State) -> State:
    return state


def model_file(cx: Context, ins) -> None:
    """A model file's name stays in the model folder (``--model-dir``, default the program's): a
    relative path without ``..``, without a NUL byte (E607)."""
    if ins.path is None:
        return
    name = ins.path.value
    parts = PurePosixPath(name.replace("\\", "/")).parts
    if "\0" in name or not name or name.startswith(("/", "\\")) or ".." in parts or \
            (len(name) > 1 and name[1] == ":"):
        shown = name.replace("\0", "\\0")
        cx.diags.error(codes.FILE_OUTSIDE_ALLOWED_FOLDERS, f"the model file `{shown}` is not a name inside the "
                       "model folder", ins.path.span,
                       help="model files are read and written in --model-dir (default: the program's "
                            "folder): give a relative name such as \"depart.lmm\"")


def check_sauvegarde_base(cx: Context, ins: ast.SauvegardeBase, state: State) -> State:
    model_file(cx, ins)
    key = ins.path.value if ins.path else None
    return state.map(lambda p: replace(p, saved=frozenset(
        {s for s in p.saved if s[0] != key} | {(key, p.held, p.groups, p.moved)}), unsaved=p.unsaved - {key}))


def check_restauration_base(cx: Context, ins: ast.RestaurationBase, state: State) -> State:
    model_file(cx, ins)
    key = ins.path.value if ins.path else None
    missing = [p for p in state.possibilities if key in p.unsaved or not any(s[0] == key for s in p.saved)]
    if missing:
        if key is None:
            some = len(missing) < len(state.possibilities) or \
                any(s[0] == key for p in missing for s in p.saved)
            cx.diags.error(codes.NOTHING_SAVED,
                           "RESTAURATION-BASE with nothing saved" + (" on some paths" if some else ""),
                           ins.span, help="save the model first with (SAUVEGARDE-BASE)")
        else:
            cx.diags.warning(codes.FOREIGN_MODEL_FILE,
                             f"`{key}` is not written by a SAUVEGARDE-BASE of this program", ins.span,
                             notes=["it is read at run time; the checker assumes the gripper keeps what it "
                                    "holds"])

    def restore(p: Possibility) -> list[Possibility]:
        out = [replace(p, held=held, groups=groups, moved=moved) for k, held, groups, moved in p.saved if k == key]
        return out if out and key not in p.unsaved else out + [p]
    return state.flat_map(restore)
