"""Golden outputs: every example program compiled to every target, compared with tests/golden/.

``pytest --update-goldens`` rewrites them; review the diff before committing (``git diff tests/golden``).
A missing golden fails. Numbers are compared to 1e-5 (relative for large ones) so that a last-digit
difference between platforms' floating point does not fail the test; all other text must match exactly.
"""

from __future__ import annotations

import re

import pytest

from conftest import EXAMPLES, ROOT, example_programs
from lmobj.compiler.pipeline import compile_program

GOLDEN = ROOT / "tests" / "golden"
SUFFIX = {"lm": ".lm", "ir": ".json", "ir-text": ".ir.txt", "history": ".history.txt"}
NUMBER = re.compile(r"-?\d+\.\d+(?:[eE][-+]?\d+)?|-?\d+[eE][-+]?\d+")


def golden_path(program, target: str):
    return GOLDEN / program.parent.name / (program.stem + SUFFIX[target])


def same_up_to_rounding(expected: str, actual: str, tol: float = 1e-5) -> bool:
    if NUMBER.sub("#", expected) != NUMBER.sub("#", actual):
        return False
    for e, a in zip(NUMBER.findall(expected), NUMBER.findall(actual)):
        x, y = float(e), float(a)
        if abs(x - y) > tol * max(1.0, abs(x)):
            return False
    return True


CASES = [(p, t) for p in example_programs() for t in SUFFIX]


@pytest.mark.parametrize("program,target", CASES,
                         ids=[f"{p.parent.name}/{p.stem}-{t}" for p, t in CASES])
def test_golden(program, target, update_goldens):
    result = compile_program(program, target=target)
    assert result.ok and result.output is not None, [(d.code, d.message) for d in result.diagnostics]
    path = golden_path(program, target)
    if update_goldens:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(result.output, encoding="utf-8", newline="\n")
        return
    assert path.is_file(), f"missing golden {path.relative_to(ROOT)}: run pytest --update-goldens and review it"
    expected = path.read_text(encoding="utf-8")
    if result.output != expected:
        assert same_up_to_rounding(expected, result.output), (
            f"{path.relative_to(ROOT)} differs: run pytest --update-goldens and review `git diff`")


def test_every_golden_belongs_to_an_example():
    wanted = {golden_path(p, t) for p, t in CASES}
    stale = sorted(str(p.relative_to(ROOT)) for p in GOLDEN.rglob("*") if p.is_file() and p not in wanted)
    assert not stale, f"goldens without an example (delete them): {stale}"


def test_tolerant_comparison_is_not_lax():
    assert same_up_to_rounding("A 1.000000 B", "A 1.000001 B")
    assert not same_up_to_rounding("A 1.000000 B", "A 1.000100 B")
    assert not same_up_to_rounding("A 1.000000 B", "A 1.000000 C")
    assert not same_up_to_rounding("DEPLACER 1.0 ;", "DEPLACER 1.0 1.0 ;")
    assert EXAMPLES.is_dir()
