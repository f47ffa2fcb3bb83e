"""The parse pass: source text -> :mod:`.ast`, or syntax diagnostics.

``parse_program(source, diags) -> Program | None`` and ``parse_world(source, diags) -> WorldFile | None``.

After this pass every node has a span, clauses sit in their instruction's named fields (a clause given
to an instruction that does not take it, or given twice, is an error here), and numbers are finite. It
does not resolve names.

The whole file is parsed in one go. When that fails, the file is cut into its top-level forms by
balancing parentheses (strings and comments skipped; a `(` at the start of a line while a form is still
open is taken as the start of the next form), and each form is parsed on its own, so that every form's
first syntax error is reported.
"""

from __future__ import annotations

import dataclasses
import gc
import math
import re
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache

import lark
from lark import Token, Transformer
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from lmobj.grammar import (INSTRUCTION_KEYWORDS, build_parser, describe_terminal, is_keyword_terminal,
                           keyword_spelling)
from lmobj.grammar.syntax_errors import EXAMPLES, Explanation

from . import ast, codes
from .diagnostics import Diagnostics, Label
from .names import did_you_mean, fold_accents
from .source import SourceFile, Span
from .limits import MAX_MAGNITUDE



def parse_program(source: SourceFile, diags: Diagnostics) -> ast.Program | None:
    items = _parse(source, diags, whole="program", form="instruction")
    if items is None:
        return None
    return ast.Program(tuple(items), span=Span(source, 0, len(source.text)), source=source)


def parse_world(source: SourceFile, diags: Diagnostics) -> ast.WorldFile | None:
    items = _parse(source, diags, whole="world", form="world_form")
    if items is None:
        return None
    return ast.WorldFile(tuple(items), span=Span(source, 0, len(source.text)), source=source)


def parse_situation(source: SourceFile, diags: Diagnostics):
    """One situation, as `lmobj solve` takes it on its command line."""
    folded = fold_accents(source.text)
    try:
        return _parse_text(folded, "situation", source, 0, diags)
    except UnexpectedInput as e:
        before = len(diags.items)
        _scan_forms(source, folded, diags)  # unbalanced parentheses say it best
        if len(diags.items) == before:
            _explain(e, source, folded, 0, "situation", diags)
        return None


@contextmanager
def _collector_paused():
    """The cyclic garbage collector off while the AST is built: its passes over the ever larger tree made
    the parse time per instruction grow with the program (a third of the parse of 30,000 instructions).
    The parse makes no garbage cycles worth collecting; the collector is left as the caller had it."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _parse(source: SourceFile, diags: Diagnostics, *, whole: str, form: str) -> list | None:
    with _collector_paused():
        return _parse_forms(source, diags, whole=whole, form=form)


def _parse_forms(source: SourceFile, diags: Diagnostics, *, whole: str, form: str) -> list | None:
    folded = fold_accents(source.text)
    had_errors = diags.has_errors
    try:
        items = _parse_text(folded, whole, source, 0, diags)
        return items if had_errors or not diags.has_errors else None
    except UnexpectedInput:
        pass
    # Error path: form by form, so that every form's first error is reported.
    items = []
    for start, end in _scan_forms(source, folded, diags):
        text = folded[start:end]
        try:
            items.append(_parse_text(text, form, source, start, diags))
        except UnexpectedInput as e:
            _explain(e, source, text, start, form, diags)
    return items if not diags.has_errors else None


_lock = threading.Lock()


@lru_cache(maxsize=1)
def _parser() -> tuple[lark.Lark, _Builder]:
    builder = _Builder()
    return build_parser(builder), builder


def _parse_text(text: str, start: str, source: SourceFile, offset: int, diags: Diagnostics):
    """Parse folded ``text`` (which begins at ``offset`` of ``source``) straight into AST nodes."""
    parser, builder = _parser()
    with _lock:
        builder.bind(source, offset, diags)
        try:
            return parser.parse(text, start=start)
        finally:
            builder.unbind()


# == splitting into forms ==========================================================================

_INTERESTING = re.compile(r'[()";]')


def _scan_forms(source: SourceFile, folded: str, diags: Diagnostics) -> list[tuple[int, int]]:
    """Top-level forms as (start, end) offsets; reports unbalanced parentheses and stray text."""
    text = folded
    n = len(text)
    forms: list[tuple[int, int]] = []
    stack: list[int] = []  # offsets of open parentheses of the current form
    form_start = None
    pos = 0
    top_text_start = 0

    def stray(a: int, b: int) -> None:
        chunk = text[a:b]
        for m in re.finditer(r"\S+", chunk):
            s = a + m.start()
            diags.error(codes.TEXT_OUTSIDE_FORM,
                        f"`{source.text[s:a + m.end()]}` outside any form", Span(source, s, a + m.end()),
                        help="every instruction and declaration is a parenthesised form: `(KEYWORD …)`")
            return

    def close_unclosed(at: int) -> None:
        nonlocal form_start, top_text_start
        inner = stack[-1]
        outer = stack[0]
        labels = []
        if outer != inner:
            labels.append(Label(Span(source, outer, outer + 1), "the form that is still open starts here"))
        diags.error(codes.UNCLOSED_PAREN, "unclosed `(`", Span(source, inner, inner + 1), labels=labels,
                    notes=[f"{len(stack)} `)` missing before {_where(source, at)}"],
                    help="add the missing `)`; a new form starting at the beginning of a line is taken as "
                         "the end of the previous one")
        stack.clear()
        form_start = None
        top_text_start = at

    while pos < n:
        m = _INTERESTING.search(text, pos)
        if m is None:
            break
        i = m.start()
        c = text[i]
        if c == ";":
            nl = text.find("\n", i)
            pos = n if nl < 0 else nl
            if not stack:
                top_text_start = pos
            continue
        if c == '"':
            j = i + 1
            while j < n and text[j] not in '"\n':
                j += 2 if text[j] == "\\" else 1
            # An unterminated string is left to the per-form parse (E011); its quote is then just a
            # character, so the parentheses after it still count.
            pos = j + 1 if j < n and text[j] == '"' else i + 1
            continue
        if c == "(":
            at_line_start = i == 0 or text[i - 1] == "\n"
            if stack and at_line_start:
                close_unclosed(i)
            if not stack:
                stray(top_text_start, i)
                form_start = i
            stack.append(i)
            pos = i + 1
            continue
        # c == ")"
        if not stack:
            stray(top_text_start, i)
            diags.error(codes.UNMATCHED_CLOSING_PAREN, "unmatched `)`", Span(source, i, i + 1),
                        help="remove it, or add the `(` it was meant to close")
            pos = top_text_start = i + 1
            continue
        stack.pop()
        pos = i + 1
        if not stack:
            assert form_start is not None  # set when the stack was last empty
            forms.append((form_start, pos))
            form_start = None
            top_text_start = pos
    if stack:
        close_unclosed(n)
    else:
        stray(top_text_start, n)
    return forms


def _where(source: SourceFile, offset: int) -> str:
    if offset >= len(source.text):
        return "the end of the file"
    line, col = source.line_col(offset)
    return f"line {line}"


# == syntax error messages =========================================================================

_TOKEN_RE = re.compile(r'"(?:[^"\\\n]|\\.)*"|;[^\n]*|[()]|>=|<=|[=<>+*/]|[^\s()";]+')


def _previous_tokens(text: str, pos: int, count: int = 3) -> list[str]:
    toks = [t for t in _TOKEN_RE.findall(text[:pos]) if not t.startswith(";")]
    return toks[-count:]


def _explain(e: UnexpectedInput, source: SourceFile, text: str, base: int, start: str,
             diags: Diagnostics) -> None:
    """Turn one Lark error into the most specific diagnostic we can."""
    if isinstance(e, UnexpectedCharacters):
        _explain_characters(e, source, text, base, diags)
        return
    if isinstance(e, UnexpectedEOF) or (isinstance(e, UnexpectedToken) and e.token.type == "$END"):
        # Forms reach the parser balanced (the scanner reports E003), so this is a form cut short
        # inside, e.g. by a stray keyword: name the end of the form.
        end = base + len(text)
        diags.error(codes.UNEXPECTED_TOKEN, "unexpected end of form", Span(source, end - 1, end))
        return
    assert isinstance(e, UnexpectedToken)
    tok = e.token
    span = Span(source, base + tok.start_pos, base + tok.end_pos)
    found = source.text[span.start:span.end]
    expected = set(e.expected) | set(getattr(e, "accepts", None) or ())
    prev = _previous_tokens(text, tok.start_pos)
    folded_found = fold_accents(found).lower()

    # (x y) where an instruction was expected: `x` is an unknown instruction keyword.
    if expected <= {"EQ"} and len(prev) >= 2 and prev[-2] == "(" and _is_name(prev[-1]):
        word = prev[-1]
        wstart = base + tok.start_pos - _distance_back(text, tok.start_pos, word)
        wspan = Span(source, wstart, wstart + len(word))
        hint = did_you_mean(source.text[wspan.start:wspan.end],
                            [keyword_spelling(k) for k in INSTRUCTION_KEYWORDS])
        diags.error(codes.UNKNOWN_INSTRUCTION, f"unknown instruction `{source.text[wspan.start:wspan.end]}`", wspan,
                    help=hint or "an instruction starts with a keyword such as REALISER-S, or is an "
                                 "assignment `(name = expression)`")
        return

    # A relation without SUR: (a b), or SUR misspelled: (a SRU b).
    if "SUR" in expected and prev and _is_name(prev[-1]) and len(prev) >= 2 and prev[-2] == "(":
        if tok.type == "NAME" and did_you_mean(found, ["SUR"]) and folded_found != "sur":
            diags.error(codes.RELATION_WITHOUT_SUR, f"expected `SUR`, found `{found}`", span, help="write `(a SUR b)`")
        elif tok.type == "NAME":
            diags.error(codes.RELATION_WITHOUT_SUR, f"missing `SUR` between `{prev[-1]}` and `{found}`", span,
                        help=f"write `({prev[-1]} SUR {found})`")
        else:
            diags.error(codes.RELATION_WITHOUT_SUR, "a relation needs `SUR` and a second entity", span,
                        help=f"write `({prev[-1]} SUR other-entity)`")
        return

    # `I -1`: a negative number right after an operand, where an operator or `)` was expected.
    if tok.type == "NUMBER" and found.startswith("-") and prev and prev[-1] not in ("(",) and \
            ("MINUS" in expected or "RPAR" in expected):
        diags.error(codes.OPERATOR_WITHOUT_SPACES, f"`{found}` is read as a negative number", span,
                    help=f"binary minus needs spaces on both sides: write `- {found[1:]}`")
        return

    keywords = sorted(k for k in expected if is_keyword_terminal(k))
    # A misspelled keyword where only keywords (and perhaps names) were possible.
    if tok.type == "NAME" and keywords and prev and prev[-1] == "(":
        hint = did_you_mean(found, [keyword_spelling(k) for k in keywords])
        if hint or "NAME" not in expected:
            diags.error(codes.UNKNOWN_CLAUSE, f"unknown keyword `{found}`", span,
                        notes=[_expected_note(expected)], help=hint)
            return

    matched = _match_examples(e, start)
    if matched is not None:
        diags.error(matched.code, matched.message.format(found=found), span,
                    notes=[f"found {_describe_found(tok, found)}"], help=matched.help)
        return

    diags.error(codes.UNEXPECTED_TOKEN,
                f"unexpected {_describe_found(tok, found)}", span, notes=[_expected_note(expected)])


def _distance_back(text: str, pos: int, word: str) -> int:
    idx = text.rfind(word, 0, pos)
    return pos - idx if idx >= 0 else 0


def _is_name(tok: str) -> bool:
    return bool(re.fullmatch(r"[^\W\d][\w.\-]*", tok))


def _describe_found(tok: Token, found: str) -> str:
    if tok.type in ("LPAR", "RPAR"):
        return f"`{found}`"
    if tok.type == "NAME":
        return f"name `{found}`"
    if tok.type == "NUMBER":
        return f"number `{found}`"
    if tok.type == "STRING":
        return f"string {found}"
    if is_keyword_terminal(tok.type):
        return f"keyword `{found}`"
    return f"`{found}`"


def _expected_note(expected: set[str]) -> str:
    names = sorted({describe_terminal(t) for t in expected})
    if len(names) > 8:
        names = names[:8] + ["…"]
    return "expected " + (names[0] if len(names) == 1 else "one of: " + ", ".join(names))


@lru_cache(maxsize=None)
def _example_index(start: str) -> dict[tuple[int, frozenset[str]], Explanation]:
    """(LALR state, accepted terminals) of each snippet's error -> its explanation.

    Lark's own ``match_examples`` also compares the depth of the parser stack, which would make a
    snippet match only at the nesting depth it was written at; the state alone is what identifies the
    mistake.
    """
    scratch = SourceFile.from_text("<snippet>", "")
    index: dict[tuple[int, frozenset[str]], Explanation] = {}
    for explanation, snippets in EXAMPLES.get(start, ()):
        for snippet in snippets:
            try:
                _parse_text(snippet, start, scratch, 0, Diagnostics())
            except UnexpectedToken as ut:
                index.setdefault((ut.state.position, frozenset(ut.accepts or ut.expected)), explanation)
            except UnexpectedInput:
                continue
    return index


def _match_examples(e: UnexpectedToken, start: str) -> Explanation | None:
    if e.state is None:
        return None
    return _example_index(start).get((e.state.position, frozenset(e.accepts or e.expected)))


def _explain_characters(e: UnexpectedCharacters, source: SourceFile, text: str, base: int,
                        diags: Diagnostics) -> None:
    pos = e.pos_in_stream
    assert pos is not None  # an UnexpectedCharacters has its position
    at = base + pos
    word_m = re.match(r"[^\s()\";]+", text[pos:])
    word = source.text[at:at + word_m.end()] if word_m else source.text[at:at + 1]
    span = Span(source, at, at + max(1, len(word)))
    c = text[pos] if pos < len(text) else ""
    if c == '"':
        nl = text.find("\n", pos)
        end = base + (len(text) if nl < 0 else nl)
        diags.error(codes.UNTERMINATED_STRING, "unterminated string", Span(source, at, max(end, at + 1)),
                    help='close it with `"` on the same line')
        return
    if re.match(r"-?\.?\d", word):
        if re.fullmatch(r"-?[\d.]+-[\w.]+", word) or re.fullmatch(r"-?\d[\d.]*[+*/<>=].*", word):
            diags.error(codes.OPERATOR_WITHOUT_SPACES, f"`{word}` is not a number", span,
                        help="put spaces around binary operators: `3 - 2`, not `3-2`")
        else:
            diags.error(codes.MALFORMED_NUMBER, f"malformed number `{word}`", span,
                        help="numbers are written `12`, `-3.5` or `1e-3`; names cannot start with a digit")
        return
    if c == "-":
        diags.error(codes.OPERATOR_WITHOUT_SPACES, f"`{word}` cannot start with `-`", span,
                    help="binary minus needs spaces on both sides (`I - 1`); names cannot start with `-`")
        return
    if word.startswith("..."):
        diags.error(codes.INVALID_TOKEN, "`...` is not LM-OBJ", span,
                    help="the thesis writes `...` for 'and so on': list every item instead")
        return
    if c == ":":
        diags.error(codes.INVALID_TOKEN, f"malformed keyword argument `{word}`", span,
                    help="keyword arguments are `:VECT`, `:AXE` and `:PT`")
        return
    diags.error(codes.INVALID_TOKEN, f"unexpected character `{source.text[at:at + 1]}`", Span(source, at, at + 1))


# == building the AST ==============================================================================

#: instruction -> the clauses it accepts (thesis Annexe B)
ALLOWED_CLAUSES: dict[str, tuple[str, ...]] = {
    "REALISER-S": ("VIA", "GARDE"),
    "SAISIR": ("object", "action"),
    "LACHER": ("action",),
    "REALISER-C": ("SUIVANT", "MAINTENIR", "EFFORT", "GARDE"),
    "SUPPRIMER-C": ("SUIVANT", "MAINTENIR"),
    "CORRIGER": ("SUIVANT", "AMPLITUDE"),
}


@dataclass
class _Arg:
    kind: str  # a clause keyword, "object" or "action"
    value: object
    span: Span


class _Builder(Transformer):
    """Builds AST nodes while Lark parses (an inline transformer) accent-folded text; names are spelled
    as in the original text. :meth:`bind` gives it the file, offset and collector of one parse."""

    # the file and the collector of the parse in progress (unbound between parses: the builder is cached)
    source: SourceFile
    diags: Diagnostics

    def __init__(self):
        super().__init__(visit_tokens=False)
        self.offset = 0

    def bind(self, source: SourceFile, offset: int, diags: Diagnostics) -> None:
        self.source = source
        self.offset = offset
        self.diags = diags

    def unbind(self) -> None:
        """Let go of the parse's file and collector."""
        del self.source, self.diags
        self.offset = 0

    # -- helpers -----------------------------------------------------------------------------------
    def _tspan(self, tok: Token) -> Span:
        return Span(self.source, self.offset + tok.start_pos, self.offset + tok.end_pos)

    def _span(self, first, last) -> Span:
        """From the start of ``first`` to the end of ``last`` (tokens or nodes); written out, without
        the two spans :meth:`Span.to` would join (this runs for every node)."""
        off = self.offset
        if isinstance(first, Token):
            a0, a1 = off + first.start_pos, off + first.end_pos
        else:
            a0, a1 = first.span.start, first.span.end
        if isinstance(last, Token):
            b0, b1 = off + last.start_pos, off + last.end_pos
        else:
            b0, b1 = last.span.start, last.span.end
        return Span(self.source, a0 if a0 < b0 else b0, a1 if a1 > b1 else b1)

    def _text(self, tok: Token) -> str:
        return self.source.text[self.offset + tok.start_pos:self.offset + tok.end_pos]

    def _name(self, tok: Token) -> ast.Name:
        return ast.Name(self._text(tok), span=self._tspan(tok))

    def _number(self, tok: Token) -> ast.Number:
        value = float(tok)
        span = self._tspan(tok)
        if not (math.isfinite(value) and abs(value) <= MAX_MAGNITUDE):  # limits.in_range, for one number
            self.diags.error(codes.MALFORMED_NUMBER, f"number `{tok}` is out of range", span,
                             notes=(f"numbers are finite and at most {MAX_MAGNITUDE:g} in magnitude",))
            value = 0.0
        return ast.Number(value, str(tok), span=span)

    def _string(self, tok: Token) -> ast.StringLit:
        raw = self._text(tok)[1:-1]
        value = re.sub(r"\\(.)", r"\1", raw)
        return ast.StringLit(value, span=self._tspan(tok))

    @staticmethod
    def _inner(children):
        return [c for c in children if not (isinstance(c, Token) and c.type in ("LPAR", "RPAR"))]

    # -- program -----------------------------------------------------------------------------------
    def program(self, c):
        return c

    def init_geo(self, c):
        return ast.InitGeo(self._string(c[2]) if len(c) == 4 else None, span=self._span(c[0], c[-1]))

    def fin_geo(self, c):
        return ast.FinGeo(span=self._span(c[0], c[-1]))

    def sauvegarde_base(self, c):
        return ast.SauvegardeBase(self._string(c[2]) if len(c) == 4 else None, span=self._span(c[0], c[-1]))

    def restauration_base(self, c):
        return ast.RestaurationBase(self._string(c[2]) if len(c) == 4 else None, span=self._span(c[0], c[-1]))

    def _motion(self, keyword: str, c) -> tuple[object, dict[str, _Arg], Span]:
        situation = c[2]
        args: list[_Arg] = c[3:-1]
        span = self._span(c[0], c[-1])
        allowed = ALLOWED_CLAUSES[keyword]
        got: dict[str, _Arg] = {}
        first = args[0].value if args else None
        if isinstance(situation, ast.SituationRef) and isinstance(first, ast.Name) \
                and fold_accents(first.text).lower() == "sur":
            rest = [a.value.text for a in args[1:2] if isinstance(a.value, ast.Name)]
            right = rest[0] if rest else "…"
            self.diags.error(codes.RELATION_WITHOUT_SUR,
                             "a relation must be in parentheses", situation.span.to(args[0].span),
                             help=f"write `({situation.name.text} SUR {right})`")
            return situation, got, span
        for a in args:
            if a.kind not in allowed:
                owners = [k for k, v in ALLOWED_CLAUSES.items() if a.kind in v]
                what = {"object": "an object name", "action": f"`{a.value}`"}.get(a.kind, f"`{a.kind}`")
                help_ = (f"{what} belongs to " + " and ".join(owners)) if owners else None
                if a.kind == "object":
                    help_ = "only SAISIR names the object it grasps"
                    if keyword != "SAISIR" and isinstance(situation, ast.SituationRef):
                        help_ += "; to combine relations write them as a list `((a SUR b) (c SUR d))`"
                self.diags.error(codes.CLAUSE_NOT_ALLOWED, f"{keyword} does not take {what}", a.span, help=help_)
            elif a.kind in got:
                self.diags.error(codes.CLAUSE_TWICE,
                                 f"{'the object name' if a.kind == 'object' else a.kind} given twice "
                                 f"in {keyword}", a.span,
                                 labels=[Label(got[a.kind].span, "first given here")])
            else:
                got[a.kind] = a
        return situation, got, span

    @staticmethod
    def _val(got: dict[str, _Arg], kind: str):
        a = got.get(kind)
        return a.value if a is not None else None

    def realiser_s(self, c):
        sit, got, span = self._motion("REALISER-S", c)
        return ast.RealiserS(sit, self._val(got, "VIA"), self._val(got, "GARDE"), span=span)

    def saisir(self, c):
        sit, got, span = self._motion("SAISIR", c)
        return ast.Saisir(sit, self._val(got, "object"), self._val(got, "action"), span=span)

    def lacher(self, c):
        sit, got, span = self._motion("LACHER", c)
        return ast.Lacher(sit, self._val(got, "action"), span=span)

    def realiser_c(self, c):
        sit, got, span = self._motion("REALISER-C", c)
        return ast.RealiserC(sit, self._val(got, "SUIVANT"), self._val(got, "MAINTENIR"),
                             self._val(got, "EFFORT"), self._val(got, "GARDE"), span=span)

    def supprimer_c(self, c):
        sit, got, span = self._motion("SUPPRIMER-C", c)
        return ast.SupprimerC(sit, self._val(got, "SUIVANT"), self._val(got, "MAINTENIR"), span=span)

    def corriger(self, c):
        sit, got, span = self._motion("CORRIGER", c)
        return ast.Corriger(sit, self._val(got, "SUIVANT"), self._val(got, "AMPLITUDE"), span=span)

    def vrf_statement(self, c):
        return ast.VrfStatement(c[2], span=self._span(c[0], c[-1]))

    def assembler(self, c):
        names = tuple(self._name(t) for t in c if isinstance(t, Token) and t.type == "NAME")
        return ast.Assembler(names, span=self._span(c[0], c[-1]))

    def tantque(self, c):
        return ast.TantQue(c[2], tuple(c[4:-1]), span=self._span(c[0], c[-1]))

    def cond(self, c):
        return ast.Cond(tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    def cond_clause(self, c):
        return ast.CondClause(c[1], tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    def else_clause(self, c):
        return ast.CondClause(None, tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    def situation_def(self, c):
        return ast.SituationDef(self._name(c[2]), c[3], span=self._span(c[0], c[-1]))

    def assign(self, c):
        return ast.Assign(self._name(c[1]), c[3], span=self._span(c[0], c[-1]))

    # -- clauses -----------------------------------------------------------------------------------
    def via(self, c):
        node = ast.Via(tuple(c[2:-1]), span=self._span(c[0], c[-1]))
        return _Arg("VIA", node, node.span)

    def via_item(self, c):
        return c[0]

    def config_list(self, c):
        return ast.ConfigList(tuple(self._name(t) for t in c[1:-1]), span=self._span(c[0], c[-1]))

    def garde(self, c):
        node = ast.Garde(c[2], span=self._span(c[0], c[-1]))
        return _Arg("GARDE", node, node.span)

    def suivant(self, c):
        node = ast.Suivant(c[2], span=self._span(c[0], c[-1]))
        return _Arg("SUIVANT", node, node.span)

    def maintenir(self, c):
        node = ast.Maintenir(c[2], span=self._span(c[0], c[-1]))
        return _Arg("MAINTENIR", node, node.span)

    def effort(self, c):
        node = ast.Effort(tuple(c[3:-2]), span=self._span(c[0], c[-1]))
        return _Arg("EFFORT", node, node.span)

    def effort_cond(self, c):
        return c[1]

    def amplitude(self, c):
        node = ast.Amplitude(c[2], span=self._span(c[0], c[-1]))
        return _Arg("AMPLITUDE", node, node.span)

    def object_name(self, c):
        name = self._name(c[0])
        return _Arg("object", name, name.span)

    def action(self, c):
        return _Arg("action", c[0].type, self._tspan(c[0]))

    # -- situations --------------------------------------------------------------------------------
    def situation(self, c):
        return c[0]

    def situation_ref(self, c):
        name = self._name(c[0])
        return ast.SituationRef(name, span=name.span)

    def relation(self, c):
        return ast.Relation(self._name(c[1]), self._name(c[3]), span=self._span(c[0], c[-1]))

    def relation_list(self, c):
        return ast.RelationList(tuple(c[1:-1]), span=self._span(c[0], c[-1]))

    def joint_coords(self, c):
        return ast.JointCoords(tuple(self._number(t) for t in c[1:-1]), span=self._span(c[0], c[-1]))

    def frame_transform(self, c):
        return ast.FrameTransform(self._name(c[1]), c[2], span=self._span(c[0], c[-1]))

    # -- directions --------------------------------------------------------------------------------
    def dir_vector(self, c):
        return ast.DirVector(c[0], span=c[0].span)

    def dir_axis(self, c):
        return ast.DirAxis(c[1], c[2], span=self._span(c[0], c[-1]))

    def _kwargs(self, kwargs, wanted: tuple[str, ...], where: str, span: Span) -> dict:
        out: dict = {}
        for key, value, kspan in kwargs:
            if key not in wanted:
                hint = did_you_mean(key, wanted)
                self.diags.error(codes.BAD_KEYWORD_ARGUMENT, f"{where} takes no keyword argument `{key}`", kspan,
                                 help=hint or "expected " + " and ".join(f"`{w}`" for w in wanted))
            elif key in out:
                self.diags.error(codes.BAD_KEYWORD_ARGUMENT, f"keyword argument `{key}` given twice", kspan)
            else:
                out[key] = value
        for w in wanted:
            if w not in out:
                self.diags.error(codes.BAD_KEYWORD_ARGUMENT, f"{where} needs `{w}`", span,
                                 help=f"write `({where} " + " ".join(f"{x} …" for x in wanted) + ")`")
                out[w] = ast.Number(0.0, "0", span=span)
        return out

    def dir_translation(self, c):
        span = self._span(c[0], c[-1])
        kw = self._kwargs(c[2:-1], (":VECT",), "TRANSLATION", span)
        return ast.DirTranslation(kw[":VECT"], span=span)

    def dir_rotation(self, c):
        span = self._span(c[0], c[-1])
        kw = self._kwargs(c[2:-1], (":AXE",), "ROTATION", span)
        return ast.DirRotation(kw[":AXE"], span=span)

    def kwarg(self, c):
        key = ":" + fold_accents(self._text(c[0])[1:]).upper()
        return (key, c[1], self._tspan(c[0]))

    def make_axe(self, c):
        span = self._span(c[0], c[-1])
        kw = self._kwargs(c[2:-1], (":PT", ":VECT"), "MAKE-AXE", span)
        return ast.MakeAxe(kw[":PT"], kw[":VECT"], span=span)

    # -- transformations ---------------------------------------------------------------------------
    def translat(self, c):
        return ast.Translat(c[2], c[3], span=self._span(c[0], c[-1]))

    def rot(self, c):
        return ast.Rot(c[2], c[3], span=self._span(c[0], c[-1]))

    def trsf(self, c):
        return ast.Trsf(c[2], tuple(c[4:8]), span=self._span(c[0], c[-1]))

    def compose(self, c):
        return ast.Compose(tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    # -- expressions -------------------------------------------------------------------------------
    def compare(self, c):
        return ast.Compare(str(c[1]), c[0], c[2], span=self._span(c[0], c[2]))

    def binop(self, c):
        return ast.BinOp(str(c[1]), c[0], c[2], span=self._span(c[0], c[2]))

    def number(self, c):
        return self._number(c[0])

    def var(self, c):
        name = self._name(c[0])
        return ast.Var(name, span=name.span)

    def sensor(self, c):
        text = str(c[0])
        return ast.Sensor(text[0].upper() + text[1].lower(), span=self._tspan(c[0]))

    def true(self, c):
        return ast.TrueLit(span=self._tspan(c[0]))

    def guard_active(self, c):
        return ast.GuardActive(span=self._span(c[0], c[-1]))

    def paren(self, c):
        # Parentheses leave no node, but a diagnostic about the expression underlines them too.
        return dataclasses.replace(c[1], span=self._span(c[0], c[-1]))

    def vector(self, c):
        return ast.VectorLit(c[1], c[2], c[3], span=self._span(c[0], c[-1]))

    def not_(self, c):
        return ast.Not(c[2], span=self._span(c[0], c[-1]))

    def and_(self, c):
        return ast.And(tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    def or_(self, c):
        return ast.Or(tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    def vrf(self, c):
        return ast.Vrf(c[2], span=self._span(c[0], c[-1]))

    # -- worlds ------------------------------------------------------------------------------------
    def world(self, c):
        return c

    def world_form(self, c):
        return c[0]

    def solid(self, c):
        return ast.WSolid(self._name(c[2]), tuple(c[3:-1]), span=self._span(c[0], c[-1]))

    def robot(self, c):
        has_name = isinstance(c[2], Token) and c[2].type == "NAME"
        name = self._name(c[2]) if has_name else None
        items = tuple(c[3:-1] if has_name else c[2:-1])
        return ast.WRobot(name, items, span=self._span(c[0], c[-1]))

    def incertitude(self, c):
        return ast.WIncertitude(c[2], c[3], span=self._span(c[0], c[-1]))

    def loop_bound(self, c):
        return ast.WLoopBound(c[2], span=self._span(c[0], c[-1]))

    def collision(self, c):
        return ast.WCollision(c[2], span=self._span(c[0], c[-1]))

    def config(self, c):
        return ast.WConfig(self._name(c[2]), tuple(c[4:-2]), span=self._span(c[0], c[-1]))

    def solid_item(self, c):
        return c[0]

    def robot_item(self, c):
        return c[0]

    def pose_item(self, c):
        return ast.WPose(c[2], span=self._span(c[0], c[-1]))

    def fixe(self, c):
        return ast.WFixe(span=self._tspan(c[0]))

    def mobile(self, c):
        return ast.WMobile(span=self._tspan(c[0]))

    def mesh(self, c):
        return ast.WMesh(self._string(c[2]), span=self._span(c[0], c[-1]))

    def _component(self, kind: str, c):
        return ast.WComponent(kind, self._name(c[2]), tuple(c[3:-1]), span=self._span(c[0], c[-1]))

    def box(self, c):
        return self._component("BOITE", c)

    def cylinder(self, c):
        return self._component("CYLINDRE", c)

    def polyhedron(self, c):
        return self._component("POLYEDRE", c)

    def urdf(self, c):
        return ast.WUrdf(self._string(c[2]), span=self._span(c[0], c[-1]))

    def tool_link(self, c):
        return ast.WToolLink(self._string(c[2]), span=self._span(c[0], c[-1]))

    def base(self, c):
        return ast.WBase(c[2], span=self._span(c[0], c[-1]))

    def tool(self, c):
        return ast.WTool(self._name(c[2]), c[3] if len(c) == 5 else None, span=self._span(c[0], c[-1]))

    def initial_config(self, c):
        span = self._span(c[0], c[-1])
        if len(c) == 4:
            return ast.WInitialConfig(self._name(c[2]), span=span)
        return ast.WInitialConfig(tuple(c[3:-2]), span=span)

    def dimensions(self, c):
        return ast.WDimensions(tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    def radius(self, c):
        return ast.WRadius(c[2], span=self._span(c[0], c[-1]))

    def height(self, c):
        return ast.WHeight(c[2], span=self._span(c[0], c[-1]))

    def vertices(self, c):
        return ast.WVertices(tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    def faces(self, c):
        return ast.WFaces(tuple(c[2:-1]), span=self._span(c[0], c[-1]))

    def index_list(self, c):
        return tuple(self._number(t) for t in c[1:-1])

    def pose_translation(self, c):
        return ast.PoseTranslation(c[0], span=c[0].span)

    def pose_quaternion(self, c):
        return ast.PoseQuaternion(c[0], tuple(c[2:6]), span=self._span(c[0], c[-1]))

    def pose_rotation(self, c):
        return ast.PoseRotation(c[0], c[1], span=self._span(c[0], c[1]))

    def pose_transformation(self, c):
        return ast.PoseTransform(c[0], span=c[0].span)

    def face(self, c):
        span = self._span(c[0], c[-1])
        polygon = edges = None
        for kind, value, ispan in c[5:-1]:
            if kind == "POLYGONE":
                if polygon is not None:
                    self.diags.error(codes.CLAUSE_TWICE, "POLYGONE given twice in FACE", ispan)
                polygon = value
            else:
                if edges is not None:
                    self.diags.error(codes.CLAUSE_TWICE, "ARETES given twice in FACE", ispan)
                edges = value
        return ast.WFace(self._name(c[2]), c[3], c[4], polygon, edges, span=span)

    def polygon(self, c):
        return ("POLYGONE", tuple(c[2:-1]), self._span(c[0], c[-1]))

    def face_edges(self, c):
        return ("ARETES", tuple(self._name(t) for t in c[2:-1]), self._span(c[0], c[-1]))

    def edge(self, c):
        return ast.WEdge(self._name(c[2]), c[3], c[4], span=self._span(c[0], c[-1]))

    def vertex(self, c):
        return ast.WVertex(self._name(c[2]), c[3], span=self._span(c[0], c[-1]))

    def plane(self, c):
        return ast.WPlane(self._name(c[2]), c[3], c[4], span=self._span(c[0], c[-1]))

    def line(self, c):
        return ast.WLine(self._name(c[2]), c[3], c[4], span=self._span(c[0], c[-1]))

    def point(self, c):
        return ast.WPoint(self._name(c[2]), c[3], span=self._span(c[0], c[-1]))

    def axis(self, c):
        return ast.WAxis(self._name(c[2]), c[3], c[4], span=self._span(c[0], c[-1]))

    def frame(self, c):
        return ast.WFrame(self._name(c[2]), c[3], span=self._span(c[0], c[-1]))

    def vector_decl(self, c):
        return ast.WVector(self._name(c[2]), c[3], span=self._span(c[0], c[-1]))

    def alias(self, c):
        return ast.WAlias(self._name(c[2]), self._name(c[3]), span=self._span(c[0], c[-1]))

    def declaration(self, c):
        return c[0]
