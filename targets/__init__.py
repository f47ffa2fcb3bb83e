"""The back ends. Each target module has ``emit(program, out, *, emit_src=False, out_dir=None) ->
list[Diagnostic]`` writing one IR program (``lmobj.compiler.ir.Program``) to the text stream ``out``
(``out_dir``: the folder the output goes to, which the files it names are relative to); targets are
imported only when used (the LM target must not import the simulation stack).

| name | module | output |
|---|---|---|
| lm | ``lmobj.targets.lm`` | the LM program (docs/lm.md) |
| ir | ``lmobj.targets.ir`` | the IR as JSON, format ``lmobj-ir/1`` (docs/ir.md) |
| ir-text | ``lmobj.targets.ir_text`` | the IR's stable text form |
| history | ``lmobj.targets.history`` | the nominal model-update history (thesis §4.2.1, docs/ir.md) |
"""

from __future__ import annotations

import importlib

TARGETS = {"lm": "lmobj.targets.lm", "ir": "lmobj.targets.ir", "ir-text": "lmobj.targets.ir_text",
           "history": "lmobj.targets.history"}


def target(name: str):
    """The module of a target (``KeyError`` for an unknown name)."""
    return importlib.import_module(TARGETS[name])
