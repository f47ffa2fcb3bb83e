"""``--target ir-text``: the IR's stable text form (:func:`lmobj.compiler.ir.format_ir`)."""

from __future__ import annotations

from lmobj.compiler.ir import format_ir


def emit(program, out, *, emit_src: bool = False, out_dir=None) -> list:
    out.write(format_ir(program))
    return []
