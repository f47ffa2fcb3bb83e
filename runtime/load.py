"""What ``lmobj run`` runs: ``load(path, world=None) -> Loaded``.

Three inputs, told apart by their suffix (docs/runtime.md):

- ``prog.lmo`` — an LM-OBJ program, compiled now (check, lower: :func:`lmobj.compiler.pipeline.compile_program`);
- ``prog.json`` — the IR a compiler wrote (``lmobjc --target ir``), read back by :func:`lmobj.targets.ir.load`;
- ``prog.lm`` — an LM program (``lmobjc``'s default target, or written by hand), parsed and checked by
  :mod:`.lm_syntax` and :mod:`.lm_check`;
- ``-`` — an LM-OBJ program read from standard input (named ``<stdin>``; INIT-GEO's path is relative
  to the current folder), compiled as a ``.lmo``.

The cell is the world file: ``--world``, else the one the input names (the IR's ``world``, the LM's
``MONDE``), relative to the input's folder. Nothing here imports the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from lmobj.compiler import codes
from lmobj.compiler.diagnostics import Diagnostic, Diagnostics
from lmobj.compiler.files import is_stdio
from lmobj.compiler.pipeline import compile_program, load_world, read_source

if TYPE_CHECKING:
    from lmobj.compiler import ir as ir_
    from lmobj.compiler.world import World

    from . import lm_check, lm_syntax

KINDS = {".lmo": "lmo", ".json": "ir", ".lm": "lm"}


@dataclass
class Loaded:
    kind: str  # lmo | ir | lm
    diagnostics: list[Diagnostic] = field(default_factory=list)
    ir: ir_.Program | None = None  # lmo, ir
    lm: lm_syntax.Program | None = None
    symbols: lm_check.Symbols | None = None  # the LM program's
    world: World | None = None
    internal_error: bool = False
    error: str | None = None  # a problem with the file itself (not located in it)
    world_path: Path | None = None  # the world file read (outputs must not overwrite it)

    @property
    def ok(self) -> bool:
        return self.error is None and not any(d.is_error for d in self.diagnostics) and self.world is not None

    @property
    def name(self) -> str:
        if self.ir is not None:
            return self.ir.name
        return self.lm.name if self.lm is not None else "program"


def kind_of(path: Path) -> str | None:
    if is_stdio(path):
        return "lmo"
    return KINDS.get(path.suffix.lower())


def load(path: Path, world: Path | None = None, *, max_iterations: int | None = None,
         allow: tuple[Path, ...] = ()) -> Loaded:
    """``max_iterations``: the TANTQUE bound an LM-OBJ program is compiled with (the compiled inputs
    carry their own); ``allow``: the --allow-path folders of the files it names."""
    kind = kind_of(path)
    if kind == "lmo":
        r = compile_program(path, target=None, world=world, max_iterations=max_iterations, allow=allow)
        return Loaded("lmo", r.diagnostics, ir=r.ir if r.ok else None, world=r.world, internal_error=r.internal_error,
                      world_path=r.world_path)
    if kind == "ir":
        return _load_ir(path, world)
    if kind == "lm":
        return _load_lm(path, world)
    raise ValueError(f"{path}: not a program lmobj run knows (.lmo, .json, .lm)")


def _load_ir(path: Path, world: Path | None) -> Loaded:
    from lmobj.targets.ir import FormatError, load as load_ir

    out = Loaded("ir")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        out.error = f"cannot read {path}: {getattr(e, 'strerror', None) or e}"
        return out
    try:
        out.ir = load_ir(text, str(path))
    except FormatError as e:
        out.error = f"{path}: {e}"
        return out
    diags = Diagnostics()
    where = world if world is not None else (path.parent / out.ir.world if out.ir.world else None)
    if where is None:
        out.error = f"{path} names no world file: give it with --world"
        return out
    out.world = load_world(where, diags)
    out.world_path = where
    out.diagnostics = diags.sorted()
    return out


def _load_lm(path: Path, world: Path | None) -> Loaded:
    from .lm_check import check_lm
    from .lm_syntax import parse_lm

    out = Loaded("lm")
    diags = Diagnostics()
    source = read_source(path, diags, what="LM program")
    if source is None:
        out.diagnostics = diags.sorted()
        return out
    try:
        out.lm = parse_lm(source, diags)
        if out.lm is not None:
            span = out.lm.world_span
            where = world if world is not None else path.parent / out.lm.world if out.lm.world is not None else None
            if where is None:
                diags.error(codes.LM_NO_WORLD, "this LM program names no world (MONDE 'file.lmw' ;)", out.lm.span,
                            help="give the cell with --world W.lmw")
            else:
                out.world = load_world(where, diags, None if world is not None else span)
                out.world_path = where
            out.symbols = check_lm(out.lm, diags, out.world)
    except RecursionError:
        diags.error(codes.NESTED_TOO_DEEPLY, "the LM program is nested too deeply", None)
    out.diagnostics = diags.sorted()
    return out
