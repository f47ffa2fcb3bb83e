"""Diagnostics as data: the code registry, the :class:`Diagnostic` record and its two renderings.

Passes never print. They append :class:`Diagnostic` values to a :class:`Diagnostics` collector; the driver
(:mod:`lmobj.compiler.pipeline`) stops at a pass boundary when errors were collected, and the CLI renders
them with :func:`render_human` (``file:line:col: error[E101]: message``, the source line, a caret
underline, ``note:`` and ``help:`` lines) or :func:`render_json`.

Every code is declared once, in :mod:`lmobj.compiler.codes` (a named constant and a one-line description,
:data:`CODES` here); ``docs/diagnostics.md`` documents each with a bad and a fixed example (a test keeps the
two in step).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from enum import Enum
from typing import Iterable, Iterator

from . import codes
from .limits import LINE_WINDOW, MAX_ERRORS
from .source import Span


class Severity(str, Enum):
    ERROR = "error"
    WARNING = "warning"


#: code -> one-line description: :data:`lmobj.compiler.codes.REGISTRY`, where every code is declared.
CODES: dict[str, str] = codes.REGISTRY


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
    return Diagnostic(Severity.ERROR, codes.INTERNAL_ERROR,
                      f"internal compiler error while {where}: {type(exc).__name__}: {exc}",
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
