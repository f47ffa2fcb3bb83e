"""Malformed programs and worlds, with the expected diagnostics written next to the offending line.

In a case file under tests/diagnostics/, a comment ``; expect CODE COL: message`` expects a diagnostic
with that code, at that column of the same line, with exactly that message. A line holding only
``;^ CODE COL: message`` expects one on the nearest line above that is not such a line. ``{dir}`` in a
message stands for the case's folder. Every diagnostic produced must be expected, and vice versa.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lmobj.compiler.pipeline import check_program, check_world

CASES = Path(__file__).parent / "diagnostics"
_EXPECT = re.compile(r";\s*expect\s+([EW]\d{3})\s+(\d+):\s*(.*?)\s*$")
_EXPECT_ABOVE = re.compile(r"^\s*;\^\s*([EW]\d{3})\s+(\d+):\s*(.*?)\s*$")


def expectations(path: Path) -> set[tuple[str, int, int, str]]:
    out = set()
    code_line = 0
    for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        above = _EXPECT_ABOVE.match(line)
        if above:
            code, col, msg = above.groups()
            out.add((code, code_line, int(col), msg.replace("{dir}", str(path.parent))))
            continue
        code_line = n
        m = _EXPECT.search(line)
        if m:
            code, col, msg = m.groups()
            out.add((code, n, int(col), msg.replace("{dir}", str(path.parent))))
    return out


def case_files() -> list[Path]:
    return sorted(p for p in CASES.iterdir() if p.suffix in (".lmo", ".lmw") and p.name != "world.lmw")


def actual(path: Path) -> set[tuple[str, int, int, str]]:
    result = check_world(path) if path.suffix == ".lmw" else check_program(path)
    out = set()
    for d in result.diagnostics:
        assert d.span is not None, f"diagnostic without a position: {d}"
        line, col = d.span.file.line_col(d.span.start)
        assert Path(d.span.file.name) == path, f"diagnostic in another file: {d.span.file.name}"
        out.add((d.code, line, col, d.message))
    return out


def test_there_are_enough_cases():
    assert len(case_files()) >= 40


@pytest.mark.parametrize("path", case_files(), ids=lambda p: p.stem)
def test_case(path: Path):
    expected = expectations(path.resolve())
    assert expected, f"{path.name} expects nothing"
    assert actual(path.resolve()) == expected
