"""The diagnostic codes are named in one place, lmobj/compiler/codes.py: the sources use its constants, never
a bare code string; each code has one constant and one meaning; every code that the tests' expectations or the
docs mention is declared there (docs/diagnostics.md's sections are kept in step by tests/test_docs.py)."""

from __future__ import annotations

import re

import pytest

from conftest import ROOT
from lmobj.compiler import codes
from lmobj.compiler.diagnostics import CODES

#: a code as a string literal in Python source (what the constants replace)
BARE = re.compile(r"""["'][EWL][0-9]{3}["']""")
#: a code mentioned in text (docs, expectations)
MENTION = re.compile(r"\b[EWL][0-9]{3}\b")
SOURCES = ("compiler", "runtime", "targets", "grammar")


def constants() -> dict[str, str]:
    """Every code constant of lmobj.compiler.codes: ``NAME -> code``."""
    return {n: v for n, v in vars(codes).items() if n.isupper() and isinstance(v, str)}


def test_the_sources_name_codes_by_their_constants():
    found = [f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
             for folder in SOURCES for p in sorted((ROOT / folder).rglob("*.py"))
             if p != ROOT / "compiler" / "codes.py"
             for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1) if BARE.search(line)]
    assert found == []


def test_the_scan_sees_a_bare_code():
    assert BARE.search('cx.diags.error("E101", f"unknown name")')
    assert BARE.search("(codes.UNKNOWN_NAME, 'W006')")
    assert not BARE.search("cx.diags.error(codes.UNKNOWN_NAME, ...)  # E101")


def test_every_constant_is_a_code_once():
    names = constants()
    assert len(names) == len(CODES)
    assert all(re.fullmatch(r"[EWL][0-9]{3}", v) for v in names.values())
    by_code: dict[str, list[str]] = {}
    for name, code in names.items():
        by_code.setdefault(code, []).append(name)
    assert {c: n for c, n in by_code.items() if len(n) > 1} == {}


def test_the_registry_is_the_constants():
    assert set(codes.REGISTRY) == set(constants().values())
    assert CODES is codes.REGISTRY
    assert all(meaning and "\n" not in meaning for meaning in codes.REGISTRY.values())


def test_codes_are_stable():
    """The constants name the codes users see and docs/diagnostics.md documents: renaming one is fine,
    renumbering is not."""
    assert (codes.UNKNOWN_NAME, codes.UNREACHABLE, codes.CONTACT_FROM_LAST_POSE, codes.LM_SYNTAX_ERROR,
            codes.INTERNAL_ERROR) == ("E101", "E951", "W006", "L001", "E999")


@pytest.mark.parametrize("where", ["docs", "tests/golden", "tests/diagnostics"])
def test_every_code_mentioned_is_declared(where):
    files = [p for p in sorted((ROOT / where).rglob("*")) if p.is_file()]
    assert files
    mentioned = {(str(p.relative_to(ROOT)), c) for p in files
                 for c in MENTION.findall(p.read_text(encoding="utf-8", errors="replace"))}
    assert {(f, c) for f, c in mentioned if c not in codes.REGISTRY} == set()


def test_every_code_is_documented():
    text = (ROOT / "docs" / "diagnostics.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^### ([EWL][0-9]{3}) — ", text, re.M))
    assert documented == set(codes.REGISTRY)
