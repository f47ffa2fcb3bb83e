"""``--target history``: the model-update history of thesis §4.2.1 as S-expressions, nominal (what the
program does when every primitive succeeds): ``(LIER a b)``, ``(DELIER a b)``, ``(DEPLACER objet
(TRSF (tx ty tz) (qw qx qy qz)))``, the moves of an object composed between two changes of state. A
move known only at run time is written ``(DEPLACER objet :EXECUTION)``."""

from __future__ import annotations


def emit(program, out, *, emit_src: bool = False, out_dir=None) -> list:
    out.write(f"; model-update history of {program.name} (nominal)\n")
    for entry in program.history:
        out.write(entry + "\n")
    return []
