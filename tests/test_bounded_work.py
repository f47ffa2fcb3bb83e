"""Bounded work: lowering, the static checks and the checker grow linearly with the nesting of TANTQUE
and with the number of COND in a row (they doubled per level: 50 nested loops never ended, 19 COND took
21 s and half a gigabyte)."""

from __future__ import annotations

import shutil
from pathlib import Path
import time

import pytest

from conftest import EXAMPLES
from lmobj.compiler import ast, lowering
from lmobj.compiler import check as check_module
from lmobj.compiler.checking import state as check_state
from lmobj.compiler import static_checks
from lmobj.compiler.pipeline import compile_program

HEAD = '(INIT-GEO "annexe-a.lmw")\n(SAISIR (r-robot SUR r-prise0))\n'


def nested_loops(depth: int) -> str:
    body = "(REALISER-S (r-robot (TRANSLAT (0 0 1) 1)))"
    for i in range(depth):
        body = f"(TANTQUE (Fz > {i}) FAIRE (REALISER-S (r-robot SUR r1)) {body})"
    return HEAD + body + "\n"


def conds(n: int) -> str:
    return HEAD + "".join(f'(COND ((Fz > 1) (SAUVEGARDE-BASE "f{k}.lmm")))\n' for k in range(n)) + \
        '(RESTAURATION-BASE "f0.lmm")\n'


def _compile(tmp_path, text):
    shutil.copy(EXAMPLES / "annexe-a" / "annexe-a.lmw", tmp_path / "annexe-a.lmw")
    path = tmp_path / "p.lmo"
    path.write_text(text, encoding="utf-8")
    return compile_program(path, target="lm")


def _count(monkeypatch, cls, name) -> list:
    """Counts the calls of ``cls.name``, or of ``cls[name]`` when ``cls`` is a table of handlers."""
    calls = [0]
    original = cls[name] if isinstance(cls, dict) else getattr(cls, name)

    def counted(*args, **kw):
        calls[0] += 1
        return original(*args, **kw)
    if isinstance(cls, dict):
        monkeypatch.setitem(cls, name, counted)
    else:
        monkeypatch.setattr(cls, name, counted)
    return calls


@pytest.mark.parametrize("where, cls, name", [
    ("lowering", lowering.HANDLERS, ast.RealiserS),
    ("static checks", static_checks._Checker, "_reach"),
    ("checker", check_module.HANDLERS, ast.RealiserS),
])
def test_work_is_linear_in_the_nesting_of_loops(tmp_path, monkeypatch, where, cls, name):
    counts = {}
    for depth in (6, 12, 24):
        calls = _count(monkeypatch, cls, name)
        result = _compile(tmp_path, nested_loops(depth))
        assert result.ok, [(d.code, d.message) for d in result.diagnostics]
        counts[depth] = calls[0]
        monkeypatch.undo()
    # linear: twice the depth, at most about twice the work (exponential: 64 times, then 4096)
    assert counts[24] <= 2.5 * counts[12] <= 2.5 * 2.5 * counts[6], (where, counts)


def test_fifty_nested_loops_compile_in_seconds(tmp_path):
    start = time.perf_counter()
    result = _compile(tmp_path, nested_loops(50))
    assert result.ok and result.output is not None
    assert time.perf_counter() - start < 30  # it never ended; about 5 s on a loaded machine


def test_forty_conds_in_a_row(tmp_path):
    start = time.perf_counter()
    result = _compile(tmp_path, conds(40))
    assert time.perf_counter() - start < 15  # 2⁴⁰ possibilities before
    # f0.lmm is saved on some paths only: read at run time, with a warning, as before the bound
    assert [d.code for d in result.diagnostics] == ["W004"]


def test_merged_possibilities_keep_what_they_saved():
    """Past the bound, possibilities merge; a file saved on every merged path is still saved, one saved
    on some is "maybe", and restoring it gives both outcomes."""
    ps = frozenset(check_state.Possibility(held=None, saved=frozenset({("a", None, frozenset(), frozenset())}
                                                                        | ({(f"f{i}", None, frozenset(), frozenset())}
                                                                           if i % 2 else set())),
                                           moved=frozenset({f"s{i}"}))
                   for i in range(check_state.MAX_POSSIBILITIES + 1))
    (merged,) = check_state.bounded(ps)
    assert "a" not in merged.unsaved
    assert {f"f{i}" for i in range(1, check_state.MAX_POSSIBILITIES + 1, 2)} <= merged.unsaved
    assert merged.moved == frozenset(f"s{i}" for i in range(check_state.MAX_POSSIBILITIES + 1))


# -- diagnostics of huge inputs -------------------------------------------------------------------

def test_a_long_line_is_shown_as_a_window_around_the_span():
    from lmobj.compiler.diagnostics import render_human
    from lmobj.compiler.limits import LINE_WINDOW
    from lmobj.compiler.pipeline import check_program
    from lmobj.compiler.source import SourceFile

    text = " ".join(["(FOO)"] * 2000)  # 12 KB on one line, 2000 errors
    result = check_program(Path("long.lmo"), source=SourceFile.from_text("long.lmo", text))
    assert len(result.diagnostics) == 2000
    out = render_human(result.diagnostics)
    assert len(out) < 60_000  # it was every error with the whole line: 24 MB
    assert "… 1900 more errors not shown (the first 100 are)" in out
    lines = out.splitlines()
    source_lines = [ln for ln in lines if ln.startswith("1 | ")]
    assert len(source_lines) == 100 and all(len(ln) <= LINE_WINDOW + 8 for ln in source_lines)
    # the caret is still under the span: the 51st FOO, at column 302
    first = lines.index(next(ln for ln in lines if ln.startswith("long.lmo:1:302:")))
    window, caret = lines[first + 2], lines[first + 3]
    assert window[caret.index("^"):caret.index("^") + 3] == "FOO"


def test_deep_expressions_in_lowering_are_E017_with_a_span(tmp_path):
    text = HEAD + "(REALISER-S (r-robot (TRANSLAT (0 0 1) " + "(1 + " * 400 + "1" + ")" * 400 + ")))\n"
    result = _compile(tmp_path, text)
    assert not result.internal_error
    assert all(d.span is not None for d in result.diagnostics), [(d.code, d.message) for d in result.diagnostics]


def test_a_huge_part_samples_its_sweeps_within_the_cap(tmp_path, monkeypatch):
    """The fuzz campaign's slowest inputs (5–6 s): a movable box 1e9 mm long. The sweep's step count
    (one sample per 2 mm of its travel) reached 2e8 before the cap on samples applied; now no sample
    array is longer than the cap."""
    import numpy as np

    from lmobj.compiler.static_checks import MAX_SAMPLES

    world = (EXAMPLES / "annexe-a" / "annexe-a.lmw").read_text(encoding="utf-8")
    assert "(BOITE corps (DIMENSIONS 40 40 40))" in world
    (tmp_path / "annexe-a.lmw").write_text(world.replace("(BOITE corps (DIMENSIONS 40 40 40))",
                                                         "(BOITE corps (DIMENSIONS 1e9 40 40))"), encoding="utf-8")
    path = tmp_path / "simplifie.lmo"
    shutil.copy(EXAMPLES / "annexe-a" / "simplifie.lmo", path)
    longest, linspace = [0], np.linspace

    def counted(start, stop, num=50, *args, **kw):
        longest[0] = max(longest[0], int(num))
        return linspace(start, stop, num, *args, **kw)
    monkeypatch.setattr(static_checks.np, "linspace", counted)
    result = compile_program(path, target="lm")
    assert "E952" in [d.code for d in result.diagnostics]  # the 1e9 mm cube goes through the corner
    assert 0 < longest[0] <= MAX_SAMPLES + 1
