"""The code's tolerances are named, with their units, in one module (``compiler/tolerances.py``).

A small literal (at most 1e-3 in magnitude, not zero) in the package is a tolerance written in place:
it must be a name of :mod:`lmobj.compiler.tolerances` instead. The input limits (``compiler/limits.py``)
and the solver's relative scales (``compiler/nearest.py``, beside the formulas they serve, docs/solver.md)
are the two documented exceptions.
"""

import ast
from pathlib import Path

from conftest import ROOT

PACKAGE = ("compiler", "runtime", "targets", "grammar")
ELSEWHERE = {Path("compiler/tolerances.py"), Path("compiler/limits.py"), Path("compiler/nearest.py")}


def small_literals(path: Path) -> list[tuple[int, float]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [(n.lineno, n.value) for n in ast.walk(tree)
            if isinstance(n, ast.Constant) and type(n.value) is float and 0.0 < abs(n.value) <= 1e-3]


def test_tolerances_are_named_in_one_module():
    found = [f"{p.relative_to(ROOT)}:{line}: {value!r}"
             for d in PACKAGE for p in sorted((ROOT / d).rglob("*.py"))
             if p.relative_to(ROOT) not in ELSEWHERE for line, value in small_literals(p)]
    assert not found, "tolerances written in place (name them in compiler/tolerances.py):\n" + "\n".join(found)


def test_the_scan_sees_a_literal(tmp_path):
    """The scan is not blind: a comparison with 1e-9 and a default of 1e-4 are found, 1e9 and 0.5 are not."""
    f = tmp_path / "m.py"
    f.write_text("def f(x, eps=1e-4):\n    return x < 1e-9 or x > 1e9 or x == 0.5\n")
    assert sorted(small_literals(f)) == [(1, 1e-4), (2, 1e-9)]


def test_every_tolerance_says_its_unit():
    """Each constant of the module has a ``#:`` comment above it (what it compares, in which unit)."""
    lines = (ROOT / "compiler" / "tolerances.py").read_text(encoding="utf-8").splitlines()
    tree = ast.parse("\n".join(lines))
    for node in tree.body:
        if isinstance(node, ast.Assign):
            above = lines[node.lineno - 2].strip()
            previous = lines[node.lineno - 3].strip() if node.lineno >= 3 else ""
            assert above.startswith("#:") or (previous.startswith("#:") and isinstance(
                next((n for n in tree.body if isinstance(n, ast.Assign) and n.lineno == node.lineno - 1), None),
                ast.Assign)), f"line {node.lineno}: {lines[node.lineno - 1]} has no #: comment"
