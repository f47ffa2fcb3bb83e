"""The lower pass, as it was imported before it became a package: :mod:`lmobj.compiler.lowering` (the
``lower`` entry point, the table of the instructions' lowerings, the constants)."""

from __future__ import annotations

from .lowering import (BACK_OFF_ABOVE, BACK_OFF_MM, EPS, FORCE, HANDLERS, MOMENT, SPEED_APPROACH, SPEED_TRANSFER,
                       Lowering, lower)

__all__ = ["lower", "HANDLERS", "Lowering", "FORCE", "EPS", "MOMENT", "SPEED_TRANSFER", "SPEED_APPROACH",
           "BACK_OFF_ABOVE", "BACK_OFF_MM"]
