"""The printer writes an AST back as source that parses to an equal AST."""

from __future__ import annotations

import string

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis_profiles import examples

from conftest import example_programs, example_worlds
from lmobj.compiler import ast
from lmobj.compiler.diagnostics import Diagnostics, render_human
from lmobj.compiler.limits import MAX_MAGNITUDE
from lmobj.compiler.names import fold_accents
from lmobj.compiler.parse import parse_program, parse_world
from lmobj.compiler.printer import format_program, format_world
from lmobj.compiler.source import SourceFile
from lmobj.grammar import build_parser, keyword_spelling

KEYWORDS = {keyword_spelling(t.name).lower() for t in build_parser().terminals if t.priority == 2}


def reparse(text: str, parse=parse_program):
    diags = Diagnostics()
    tree = parse(SourceFile.from_text("printed", text), diags)
    assert not diags.has_errors, render_human(diags.sorted()) + "\n" + text
    return tree


@pytest.mark.parametrize("path", example_programs() + example_worlds(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_examples_round_trip(path):
    parse, fmt = (parse_program, format_program) if path.suffix == ".lmo" else (parse_world, format_world)
    original = reparse(path.read_text(encoding="utf-8"), parse)
    printed = fmt(original)
    assert reparse(printed, parse) == original
    assert fmt(reparse(printed, parse)) == printed  # the canonical form is a fixed point


def test_world_settings_round_trip():
    """TANTQUE-MAX and SEUIL-COLLISION were printed as declarations (an AttributeError: they have no name)."""
    text = "(TANTQUE-MAX 5)\n(SEUIL-COLLISION 40)\n(INCERTITUDE 1 2)\n"
    original = reparse(text, parse_world)
    printed = format_world(original)
    assert printed == text
    assert reparse(printed, parse_world) == original


# -- generated programs ----------------------------------------------------------------------------

def _is_name(text: str) -> bool:
    folded = fold_accents(text).lower()
    return all(part and part not in KEYWORDS and not (len(part) == 2 and part[0] in "fm" and part[1] in "xyz")
               for part in [folded]) and not folded[0].isdigit()


names_text = st.builds(
    lambda head, tail, dotted: head + tail + (("." + dotted) if dotted else ""),
    st.sampled_from(list(string.ascii_letters) + ["é", "ê", "È", "ç"]),
    st.text(alphabet=string.ascii_lowercase + string.digits + "-_éâ", max_size=8),
    st.one_of(st.none(), st.text(alphabet=string.ascii_lowercase, min_size=1, max_size=5)),
).filter(_is_name)
names = names_text.map(lambda t: ast.Name(t, span=None))
# the numbers a program may write: finite, at most 1e9 in magnitude (compiler/limits.py; E012 beyond)
numbers = st.floats(min_value=-MAX_MAGNITUDE, max_value=MAX_MAGNITUDE, allow_nan=False, allow_infinity=False,
                    width=64).map(lambda v: ast.Number(v, span=None))
S = dict(span=None)


leaves = st.one_of(numbers, names.map(lambda n: ast.Var(n, **S)),
                   st.sampled_from(["Fx", "Fy", "Fz", "Mx", "My", "Mz"]).map(lambda a: ast.Sensor(a, **S)),
                   st.just(ast.TrueLit(**S)))
non_compare = st.deferred(lambda: exprs.filter(lambda e: not isinstance(e, ast.Compare)))
exprs = st.deferred(lambda: st.one_of(
    leaves, leaves, leaves,
    st.builds(lambda o, a, b: ast.BinOp(o, a, b, **S), st.sampled_from("+-*/"), exprs, exprs),
    st.builds(lambda o, a, b: ast.Compare(o, a, b, **S), st.sampled_from([">", "<", ">=", "<=", "="]),
              non_compare, non_compare),
    st.builds(lambda e: ast.Not(e, **S), exprs),
    st.builds(lambda es: ast.And(tuple(es), **S), st.lists(exprs, min_size=1, max_size=3)),
    st.builds(lambda es: ast.Or(tuple(es), **S), st.lists(exprs, min_size=1, max_size=3)),
    st.builds(lambda x, y, z: ast.VectorLit(x, y, z, **S), exprs, exprs, exprs),
    st.builds(lambda s: ast.Vrf(s, **S), situations),
))

relations = st.builds(lambda a, b: ast.Relation(a, b, **S), names, names)

transforms = st.deferred(lambda: st.one_of(
    st.builds(lambda v, d: ast.Translat(v, d, **S), exprs, exprs),
    st.builds(lambda v, d: ast.Rot(v, d, **S), exprs, exprs),
    st.builds(lambda t, q: ast.Trsf(t, tuple(q), **S), exprs, st.lists(exprs, min_size=4, max_size=4)),
    st.builds(lambda ts: ast.Compose(tuple(ts), **S), st.lists(transforms, min_size=1, max_size=3)),
))

situations = st.deferred(lambda: st.one_of(
    relations,
    st.builds(lambda rs: ast.RelationList(tuple(rs), **S), st.lists(relations, min_size=1, max_size=3)),
    names.map(lambda n: ast.SituationRef(n, **S)),
    st.builds(lambda vs: ast.JointCoords(tuple(vs), **S), st.lists(numbers, min_size=1, max_size=7)),
    st.builds(lambda f, t: ast.FrameTransform(f, t, **S), names, transforms),
))

directions = st.one_of(
    st.builds(lambda v: ast.DirVector(v, **S), exprs),
    st.builds(lambda p, v: ast.DirAxis(p, v, **S), exprs, exprs),
    st.builds(lambda v: ast.DirTranslation(v, **S), exprs),
    st.builds(lambda a: ast.DirRotation(a, **S),
              st.one_of(exprs, st.builds(lambda p, v: ast.MakeAxe(p, v, **S), exprs, exprs))),
)


def opt(strategy):
    return st.one_of(st.none(), strategy)


strings = st.text(alphabet=string.ascii_letters + ' ."\\é', max_size=10).map(lambda v: ast.StringLit(v, **S))
via = st.builds(lambda items: ast.Via(tuple(items), **S), st.lists(
    st.one_of(situations, st.builds(lambda ns: ast.ConfigList(tuple(ns), **S), st.lists(names, min_size=1, max_size=3))),
    min_size=1, max_size=3))
garde = st.builds(lambda s: ast.Garde(s, **S), situations)
suivant = st.builds(lambda d: ast.Suivant(d, **S), directions)
maintenir = st.builds(lambda s: ast.Maintenir(s, **S), situations)
effort = st.builds(lambda cs: ast.Effort(tuple(cs), **S), st.lists(exprs, min_size=1, max_size=2))
amplitude = st.builds(lambda v: ast.Amplitude(v, **S), exprs)
action = st.sampled_from([None, "OUVRIR", "FERMER"])
simple_instructions = st.one_of(
    st.builds(lambda p: ast.InitGeo(p, **S), opt(strings)),
    st.just(ast.FinGeo(**S)),
    st.builds(lambda p: ast.SauvegardeBase(p, **S), opt(strings)),
    st.builds(lambda p: ast.RestaurationBase(p, **S), opt(strings)),
    st.builds(lambda s, v, g: ast.RealiserS(s, v, g, **S), situations, opt(via), opt(garde)),
    st.builds(lambda s, o, a: ast.Saisir(s, o, a, **S), situations, opt(names), action),
    st.builds(lambda s, a: ast.Lacher(s, a, **S), situations, action),
    st.builds(lambda s, d, m, f, g: ast.RealiserC(s, d, m, f, g, **S), situations, opt(suivant), opt(maintenir),
              opt(effort), opt(garde)),
    st.builds(lambda s, d, m: ast.SupprimerC(s, d, m, **S), situations, opt(suivant), opt(maintenir)),
    st.builds(lambda s, d, a: ast.Corriger(s, d, a, **S), situations, opt(suivant), opt(amplitude)),
    st.builds(lambda s: ast.VrfStatement(s, **S), situations),
    st.builds(lambda ns: ast.Assembler(tuple(ns), **S), st.lists(names, min_size=1, max_size=3)),
    st.builds(lambda n, s: ast.SituationDef(n, s, **S), names, situations),
    st.builds(lambda n, v: ast.Assign(n, v, **S), names, exprs),
)
bodies = st.deferred(lambda: st.lists(instructions, max_size=3).map(tuple))
instructions = st.deferred(lambda: st.one_of(
    simple_instructions, simple_instructions, simple_instructions,
    st.builds(lambda c, b: ast.TantQue(c, b, **S), exprs, bodies),
    st.builds(lambda cs: ast.Cond(tuple(cs), **S),
              st.lists(st.builds(lambda t, b: ast.CondClause(t, b, **S), opt(exprs), bodies), min_size=1, max_size=3)),
))


programs = st.lists(instructions, max_size=5).map(
    lambda items: ast.Program(tuple(items), span=None, source=None))


@settings(max_examples=examples(100))
@given(programs)
def test_generated_programs_round_trip(program):
    printed = format_program(program)
    assert reparse(printed) == program
