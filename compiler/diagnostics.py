"""Diagnostics as data: the code registry, the :class:`Diagnostic` record and its two renderings.

Passes never print. They append :class:`Diagnostic` values to a :class:`Diagnostics` collector; the driver
(:mod:`lmobj.compiler.pipeline`) stops at a pass boundary when errors were collected, and the CLI renders
them with :func:`render_human` (``file:line:col: error[E101]: message``, the source line, a caret
underline, ``note:`` and ``help:`` lines) or :func:`render_json`.

Every code is declared once, in :data:`CODES`, with a one-line description; ``docs/diagnostics.md``
documents each with a bad and a fixed example (a test keeps the two in step).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from enum import Enum
from typing import Iterable, Iterator

from .limits import LINE_WINDOW, MAX_ERRORS
from .source import Span


class Severity(str, Enum):
    ERROR = "error"
    WARNING = "warning"


#: code -> one-line description. Codes are stable: never renumber, only add.
CODES: dict[str, str] = {
    # -- syntax (the parse pass) ------------------------------------------------------------------
    "E001": "invalid character or token",
    "E002": "unexpected token",
    "E003": "unclosed parenthesis",
    "E004": "unmatched closing parenthesis",
    "E006": "unknown instruction",
    "E007": "relation without SUR",
    "E008": "clause not allowed in this instruction",
    "E009": "clause given twice",
    "E010": "operator needs spaces around it",
    "E011": "unterminated string",
    "E012": "malformed number",
    "E013": "unknown or repeated keyword argument",
    "E014": "wrong number of components",
    "E015": "unknown clause or keyword",
    "E016": "text outside any form",
    "E017": "nested too deeply",
    # -- names ------------------------------------------------------------------------------------
    "E101": "unknown name",
    "E102": "ambiguous short name",
    "E103": "name declared twice",
    "E104": "wrong kind of entity",
    "E105": "malformed qualified name",
    # -- relations and who moves (thesis §3.5) -----------------------------------------------------
    "E201": "both sides of a relation move",
    "E202": "neither side of a relation moves",
    "E203": "both sides of a relation belong to the same solid",
    "E204": "a frame related to something that is not a frame",
    "E205": "contact relation between entities that are not both real",
    "E206": "contact type has no contact primitive",
    "E207": "situation form not allowed here",
    # -- holding (flow-sensitive) -----------------------------------------------------------------
    "E301": "SAISIR while already holding an object",
    "E302": "LACHER while holding nothing",
    "E303": "object of SAISIR cannot be inferred",
    "E304": "grasping a fixed solid",
    "E305": "named object does not match the situation",
    "E306": "ASSEMBLER of solids that cannot move together",
    # -- robot and joints -------------------------------------------------------------------------
    "E401": "wrong number of joint coordinates",
    "E402": "joint coordinate outside the joint's limits",
    "E403": "robot description cannot be used",
    # -- expressions and variables ----------------------------------------------------------------
    "E501": "variable used before assignment",
    "E502": "type mismatch",
    "E503": "malformed EFFORT condition",
    "E504": "CORRIGER without SUIVANT or AMPLITUDE",
    "E505": "variable assigned a value of another type",
    "E506": "world values must be constants",
    "E507": "a direction that is the zero vector",
    "E508": "a constant out of range",
    # -- world files ------------------------------------------------------------------------------
    "E601": "invalid geometry",
    "E602": "face polygon not on its plane",
    "E603": "malformed polyhedron",
    "E604": "missing or repeated declaration",
    "E605": "world file cannot be found or read",
    "E606": "input file cannot be read",
    "E607": "a file outside the folders a program may read",
    # -- program structure ------------------------------------------------------------------------
    "E701": "INIT-GEO misplaced or repeated",
    "E702": "instruction after FIN-GEO",
    "E703": "RESTAURATION-BASE with nothing saved",
    "E704": "named situation used before its definition or defined twice",
    # -- solving (docs/solver.md) ----------------------------------------------------------------------
    "E801": "inconsistent situation",
    "E802": "the chosen solver method finds no solution",
    # -- lowering and targets --------------------------------------------------------------------
    "E901": "the LM target cannot express a run-time solve",
    "E903": "contact parameters need a pose known before the program runs",
    "E904": "a constant value is needed",
    "E905": "a target depends on several corrected solids",
    "E906": "the LM target cannot express this motion",
    "E907": "a contact incompatible with a kept one",
    # -- static checks of the IR before running (compiler/static_checks.py) ------------------------
    "E951": "tool target out of the robot's reach",
    "E952": "transfer through a fixed solid",
    "E953": "contact made off the bounded face",
    "E954": "the robot starts inside a fixed solid",
    # -- warnings ---------------------------------------------------------------------------------
    "W001": "vector normalised",
    "W002": "value of VRF-SITUATION unused",
    "W003": "polyhedron is not convex",
    "W004": "model restored from a file not written by this program",
    "W005": "mesh file not found",
    "W006": "contact parameters from the last known pose",
    "W007": "a contact move cannot reach the situation's pose",
    "W951": "contact sought nearly parallel to its plane",
    "W952": "implausibly large dis-max",
    # -- LM programs (`lmobj run prog.lm`) ---------------------------------------------------------
    "L001": "LM syntax error",
    "L002": "LM comment never closed",
    "L101": "LM name not declared",
    "L102": "LM name declared twice",
    "L103": "LM name cannot be assigned",
    "L201": "LM type mismatch",
    "L202": "unknown LM function",
    "L203": "wrong number of arguments to an LM function",
    "L301": "no world for the LM program",
    "L302": "LM OBJET names no solid of the world",
    # -- compiler bugs ----------------------------------------------------------------------------
    "E999": "internal compiler error",
}


@dataclass(frozen=True, slots=True)
class Label:
    """A secondary span with a short message (``note`` under a second caret)."""

    span: Span
    message: str


@dataclass(frozen=True, slots=True)
class Diagnostic:
    severity: Severity
    code: str
    message: str
    span: Span | None
    labels: tuple[Label, ...] = ()
    notes: tuple[str, ...] = ()
    help: str | None = None

    def __post_init__(self) -> None:
        if self.code not in CODES:
            raise ValueError(f"undeclared diagnostic code {self.code}")

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def sort_key(self) -> tuple:
        if self.span is None:
            return ("", -1, self.code)
        return (self.span.file.name, self.span.start, self.code, self.message)


@dataclass
class Diagnostics:
    """Collector passed to every pass."""

    items: list[Diagnostic] = field(default_factory=list)

    def error(self, code: str, message: str, span: Span | None, *, labels: Iterable[Label] = (),
              notes: Iterable[str] = (), help: str | None = None) -> None:
        self.items.append(Diagnostic(Severity.ERROR, code, message, span, tuple(labels), tuple(notes), help))

    def warning(self, code: str, message: str, span: Span | None, *, labels: Iterable[Label] = (),
                notes: Iterable[str] = (), help: str | None = None) -> None:
        self.items.append(Diagnostic(Severity.WARNING, code, message, span, tuple(labels), tuple(notes), help))

    def extend(self, other: Iterable[Diagnostic]) -> None:
        self.items.extend(other)

    @property
    def has_errors(self) -> bool:
        return any(d.is_error for d in self.items)

    def __iter__(self) -> Iterator[Diagnostic]:
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)

    def sorted(self) -> list[Diagnostic]:
        """Deduplicated, in source order."""
        seen: set[tuple] = set()
        out = []
        for d in sorted(self.items, key=Diagnostic.sort_key):
            key = (d.severity, d.code, d.message, d.span.start if d.span else None,
                   d.span.file.name if d.span else None)
            if key not in seen:
                seen.add(key)
                out.append(d)
        return out


class LanguageError(Exception):
    """Raised by helpers deep inside a pass to abandon one construct with a user error.

    The pass catches it at a construct boundary and records :attr:`diagnostic`.
    """

    def __init__(self, diagnostic: Diagnostic):
        super().__init__(diagnostic.message)
        self.diagnostic = diagnostic


def internal_error(exc: BaseException, where: str) -> Diagnostic:
    """The E999 diagnostic of a bug (any exception a pass or a command did not expect): what it was doing,
    where it was raised, and a request for a report. ``LMOBJ_DEBUG`` set: the traceback goes to standard
    error too. A bug never reaches the user as a traceback."""
    import os
    import sys
    import traceback
    from pathlib import Path

    frame = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    if os.environ.get("LMOBJ_DEBUG"):
        traceback.print_exception(exc, file=sys.stderr)
    return Diagnostic(Severity.ERROR, "E999", f"internal compiler error while {where}: {type(exc).__name__}: {exc}",
                      None, notes=(f"raised at {Path(frame.filename).name}:{frame.lineno}",) if frame else (),
                      help="this is a bug in lmobj, not in your program: please report it with the input files "
                           "(set LMOBJ_DEBUG=1 to see the traceback)")


# -- rendering ------------------------------------------------------------------------------------

def _underline(line: str, col_start: int, col_end: int) -> str:
    # Keep tabs so that the caret lines up under the source line.
    prefix = "".join("\t" if c == "\t" else " " for c in line[:col_start - 1])
    return prefix + "^" * max(1, col_end - col_start)


def _window(text: str, col: int, end_col: int) -> tuple[str, int, int]:
    """At most LINE_WINDOW characters of a long line around columns [col, end_col), with ``…`` where it
    is cut, and the columns in the window."""
    if len(text) <= LINE_WINDOW:
        return text, col, end_col
    start = max(0, min(col - 1 - LINE_WINDOW // 4, len(text) - LINE_WINDOW))
    end = start + LINE_WINDOW
    head, tail = ("…" if start > 0 else ""), ("…" if end < len(text) else "")
    shift = start - len(head)
    return head + text[start:end] + tail, col - shift, min(end_col, end + 1) - shift


def _snippet(span: Span, message: str | None = None) -> list[str]:
    line, col = span.file.line_col(span.start)
    end_line, end_col = span.file.line_col(max(span.start, span.end))
    text = span.file.line_text(line)
    if end_line != line:
        end_col = len(text) + 1
    text, col, end_col = _window(text, col, end_col)
    gutter = str(line)
    pad = " " * len(gutter)
    mark = _underline(text, col, max(end_col, col + 1))
    if message:
        mark += " " + message
    return [f"{pad} |", f"{gutter} | {text}", f"{pad} | {mark}"]


def render_human(diagnostics: Iterable[Diagnostic], *, max_shown: int = MAX_ERRORS) -> str:
    """rustc/GCC style; the first line of each diagnostic is ``file:line:col: severity[code]: message``.
    After ``max_shown`` diagnostics, one line says how many more errors and warnings there are."""
    out: list[str] = []
    diagnostics = list(diagnostics)
    rest = diagnostics[max_shown:]
    for d in diagnostics[:max_shown]:
        where = d.span.location() + ": " if d.span else ""
        out.append(f"{where}{d.severity.value}[{d.code}]: {d.message}")
        if d.span is not None:
            out.extend(_snippet(d.span))
        for label in d.labels:
            out.append(f"{label.span.location()}: note: {label.message}")
            out.extend(_snippet(label.span))
        for note in d.notes:
            out.append(f"  = note: {note}")
        if d.help:
            out.append(f"  = help: {d.help}")
        out.append("")
    if rest:
        errors = sum(d.is_error for d in rest)
        more = [f"{n} more {what}{'s' * (n != 1)}" for n, what in ((errors, "error"), (len(rest) - errors, "warning"))
                if n]
        out.append(f"… {' and '.join(more)} not shown (the first {max_shown} are)")
        out.append("")
    return "\n".join(out)


def _span_json(span: Span) -> dict:
    line, col = span.file.line_col(span.start)
    end_line, end_col = span.file.line_col(span.end)
    return {"file": span.file.name, "line": line, "column": col, "end_line": end_line,
            "end_column": end_col, "offset": span.start, "length": span.end - span.start}


def diagnostic_to_json(d: Diagnostic) -> dict:
    obj: dict = {"severity": d.severity.value, "code": d.code, "message": d.message}
    if d.span is not None:
        obj.update(_span_json(d.span))
    obj["labels"] = [dict(_span_json(lab.span), message=lab.message) for lab in d.labels]
    obj["notes"] = list(d.notes)
    obj["help"] = d.help
    return obj


def render_json(diagnostics: Iterable[Diagnostic]) -> str:
    """One JSON document: ``{"diagnostics": [...]}``, each with file, line, column, code, message."""
    return json.dumps({"diagnostics": [diagnostic_to_json(d) for d in diagnostics]},
                      ensure_ascii=False, indent=2) + "\n"
