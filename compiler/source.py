"""Source files and spans.

A :class:`SourceFile` holds the text of one program or world file, NFC-normalised so that a letter and
its accent are one character. A :class:`Span` is a half-open range of character offsets into one file.
Line and column numbers are computed only when a diagnostic is rendered (:meth:`SourceFile.line_col`),
1-based, columns counted in characters.
"""

from __future__ import annotations

import bisect
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple


@dataclass(frozen=True, eq=False)
class SourceFile:
    """The text of one input file; compared by identity."""

    name: str
    text: str
    _line_starts: list[int] = field(default_factory=list, repr=False, compare=False)

    @classmethod
    def from_text(cls, name: str, text: str) -> SourceFile:
        return cls(name, unicodedata.normalize("NFC", text.replace("\r\n", "\n")))

    @classmethod
    def read(cls, path: str | Path, display_name: str | None = None) -> SourceFile:
        """Read a UTF-8 file. Raises ``OSError`` / ``UnicodeDecodeError`` for the caller to report."""
        from .files import read_bounded

        data = read_bounded(path)
        return cls.from_text(display_name or str(path), data.decode("utf-8-sig"))

    def _starts(self) -> list[int]:
        if not self._line_starts:
            starts = [0]
            find = self.text.find
            i = find("\n")
            while i >= 0:
                starts.append(i + 1)
                i = find("\n", i + 1)
            self._line_starts.extend(starts)
        return self._line_starts

    def line_col(self, offset: int) -> tuple[int, int]:
        """1-based (line, column) of a character offset (clamped to the text)."""
        offset = max(0, min(offset, len(self.text)))
        starts = self._starts()
        line = bisect.bisect_right(starts, offset) - 1
        return line + 1, offset - starts[line] + 1

    def line_text(self, line: int) -> str:
        """The text of a 1-based line, without its newline."""
        starts = self._starts()
        if not 1 <= line <= len(starts):
            return ""
        end = starts[line] - 1 if line < len(starts) else len(self.text)
        return self.text[starts[line - 1]:end]

    @property
    def line_count(self) -> int:
        return len(self._starts())


class Span(NamedTuple):
    """Characters ``[start, end)`` of ``file`` (a named tuple: spans are made for every token)."""

    file: SourceFile
    start: int
    end: int

    def to(self, other: Span) -> Span:
        """The span from the start of ``self`` to the end of ``other`` (same file)."""
        return Span(self.file, min(self.start, other.start), max(self.end, other.end))

    @property
    def text(self) -> str:
        return self.file.text[self.start:self.end]

    @property
    def line(self) -> int:
        """The line (from 1) the span starts on."""
        return self.file.line_col(self.start)[0]

    def location(self) -> str:
        line, col = self.file.line_col(self.start)
        return f"{self.file.name}:{line}:{col}"
