"""Fuzzing the front end: whatever the input, no internal error, and every error is a located diagnostic.

Token soups (hypothesis), mutations of every example (delete, insert, swap tokens and parentheses) and
truncations of every example at every offset go through the whole pipeline (parse, world, check).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from conftest import example_programs, example_worlds, sampled
from lmobj.compiler.pipeline import Result, check_program, check_world
from lmobj.compiler.source import SourceFile

TOKEN = re.compile(r'"(?:[^"\\\n]|\\.)*"|;[^\n]*|[()]|[^\s()";]+')
VOCABULARY = [
    "(", ")", "(", ")", "((", "))", "SUR", "REALISER-S", "RÉALISER-C", "SAISIR", "LACHER", "SUPPRIMER-C",
    "CORRIGER", "VRF-SITUATION", "ASSEMBLER", "TANTQUE", "FAIRE", "COND", "SINON", "T", "SITUATION", "VIA",
    "GARDE", "SUIVANT", "MAINTENIR", "EFFORT", "AMPLITUDE", "OUVRIR", "FERMER", "TRANSLATION", "ROTATION",
    "MAKE-AXE", ":vect", ":axe", ":pt", ":x", "TRANSLAT", "ROT", "TRSF", "COMPOSE", "NON", "ET", "OU", "Fx", "Mz",
    "INIT-GEO", "FIN-GEO", "SAUVEGARDE-BASE", "RESTAURATION-BASE", "=", "+", "-", "*", "/", ">", "<=", "1", "-2.5",
    "1e-3", "12abc", "3-2", ".", "...", '"w.lmw"', '"x', "face-F1", "face-B1", "r-robot", "r0", "bloc", "I",
    "arête-A1", "a.b", "a..b", "SOLIDE", "ROBOT", "BOITE", "CYLINDRE", "POLYEDRE", "FACE", "ARETE", "SOMMET",
    "PLAN", "DROITE", "POINT", "AXE", "REPERE", "VECTEUR", "CONFIG", "POSE", "FIXE", "DIMENSIONS", "RAYON",
    "HAUTEUR", "SOMMETS", "FACES", "ALIAS", "POLYGONE", "URDF", "OUTIL", "INCERTITUDE", "\n", "; c\n", "#", "ü",
    "\t", "0", "(0 0 1)", "(1 0 0 0)",
]


def assert_well_behaved(result: Result) -> None:
    assert not result.internal_error, [d.message for d in result.diagnostics]
    assert all(d.code != "E999" for d in result.diagnostics)
    errors = [d for d in result.diagnostics if d.is_error]
    assert result.ok == (not errors)
    for d in result.diagnostics:
        assert d.span is not None, d
        line, col = d.span.file.line_col(d.span.start)
        assert line >= 1 and col >= 1
        assert d.message


def run(text: str, path: Path, world: bool) -> Result:
    source = SourceFile.from_text(str(path), text)
    if world:
        return check_world(path, source=source)
    return check_program(path, source=source)


@settings(max_examples=examples(400))
@given(st.lists(st.sampled_from(VOCABULARY), max_size=40), st.booleans())
def test_token_soup(tokens, world):
    text = " ".join(tokens)
    assert_well_behaved(run(text, Path("soup.lmw" if world else "soup.lmo"), world))


@settings(max_examples=examples(200))
@given(st.binary(max_size=200))
def test_arbitrary_text(data):
    text = data.decode("utf-8", errors="replace")
    assert_well_behaved(run(text, Path("bytes.lmo"), False))


EXAMPLES = example_programs() + example_worlds()
#: the default suite mutates and cuts these (a program with control flow, one with contacts, a world); -m slow all
SAMPLE = sampled(EXAMPLES, lambda p: p.name in ("goujon.lmo", "simplifie.lmo", "annexe-a.lmw"))


def mutate(tokens: list[str], ops, rng_tokens) -> list[str]:
    out = list(tokens)
    for op, i, j, extra in ops:
        if not out:
            break
        i %= len(out)
        j %= len(out)
        if op == "delete":
            del out[i]
        elif op == "insert":
            out.insert(i, extra)
        elif op == "swap":
            out[i], out[j] = out[j], out[i]
        elif op == "duplicate":
            out.insert(i, out[j])
        elif op == "paren":
            out.insert(i, "(" if extra == "(" else ")")
    return out


operations = st.lists(st.tuples(st.sampled_from(["delete", "insert", "swap", "duplicate", "paren"]),
                                st.integers(0, 10_000), st.integers(0, 10_000), st.sampled_from(VOCABULARY)),
                      min_size=1, max_size=4)


@pytest.mark.parametrize("path", SAMPLE, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_mutations_of_examples(path):
    tokens = TOKEN.findall(path.read_text(encoding="utf-8"))

    @settings(max_examples=examples(60))
    @given(operations)
    def check(ops):
        text = " ".join(mutate(tokens, ops, VOCABULARY))
        assert_well_behaved(run(text, path, path.suffix == ".lmw"))

    check()


def _truncations(path, every: int):
    """Cut the example at offsets: every ``every``-th one, and every one within two characters of a
    form's start or end (where a cut changes the meaning); ``every`` 1: all of them."""
    text = path.read_text(encoding="utf-8")
    world = path.suffix == ".lmw"
    full = run(text, path, world)
    forms = full.program.instructions if not world else ()
    inside = {i for f in forms for i in range(f.span.start + 1, f.span.end)}
    near = {k for f in forms for b in (f.span.start, f.span.end) for k in range(b - 2, b + 3)}
    for end in sorted({k for k in near if 0 <= k < len(text)} | set(range(0, len(text), every))):
        result = run(text[:end], path, world)
        assert_well_behaved(result)
        if not world:
            # A cut inside a form is an error; a cut between forms keeps the first instructions.
            assert result.ok == (end not in inside)
            if result.ok:
                n = len(result.program.instructions)
                assert result.program.instructions == full.program.instructions[:n]


@pytest.mark.parametrize("path", SAMPLE, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_truncations_of_examples(path):
    _truncations(path, every=23)


@pytest.mark.slow
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_truncation_of_examples(path):
    _truncations(path, every=1)


def test_parentheses_around_an_atom_leave_no_depth():
    result = run("(X = " + "(" * 3000 + "1" + ")" * 3000 + ")", Path("deep.lmo"), False)
    assert result.ok


@pytest.mark.parametrize("text", [
    "(X = " + "(NON " * 3000 + "T" + ")" * 3000 + ")",
    "(X = " + " + ".join(["1"] * 5000) + ")",
    "(TANTQUE T FAIRE " * 400 + "(X = 1)" + ")" * 400,
], ids=["not-chain", "plus-chain", "loops"])
def test_deep_nesting_is_a_diagnostic(text):
    result = run(text, Path("deep.lmo"), False)
    assert_well_behaved(result)
    assert "E017" in [d.code for d in result.diagnostics]


@pytest.mark.slow
def test_cli_on_mutated_examples(tmp_path):
    """The real command on a sample of broken inputs: exit 0 or 1, never a traceback, and every
    diagnostic's first line is `file:line:col: severity[code]: message`."""
    import random
    import subprocess
    import sys

    rng = random.Random(0)
    head = re.compile(r"^(?P<file>[^\s:][^:]*):(\d+):(\d+): (error|warning)\[[EW]\d{3}\]: .+$")
    for k in range(24):
        path = EXAMPLES[k % len(EXAMPLES)]
        tokens = TOKEN.findall(path.read_text(encoding="utf-8"))
        ops = [(rng.choice(["delete", "insert", "swap", "paren"]), rng.randrange(10_000), rng.randrange(10_000),
                rng.choice(VOCABULARY)) for _ in range(rng.randint(1, 3))]
        case = tmp_path / f"case{k}{path.suffix}"
        case.write_text(" ".join(mutate(tokens, ops, VOCABULARY)), encoding="utf-8")
        r = subprocess.run([sys.executable, "-m", "lmobj.compiler.cli", "--check", "--world",
                            str(path.parent / (path.parent.name + ".lmw")), str(case)],
                           capture_output=True, text=True, cwd=path.parent, timeout=120)
        assert r.returncode in (0, 1), r.stderr
        assert "Traceback" not in r.stderr + r.stdout
        firsts = [line for line in r.stderr.splitlines() if "error[" in line or "warning[" in line]
        if r.returncode == 1:
            assert firsts, r.stderr
        for line in firsts:
            if ": note:" not in line:
                assert head.match(line), line
