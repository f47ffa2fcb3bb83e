"""Reading LM programs (``lmobj run prog.lm``): the syntax trees of the dialect (docs/lm.md) and
``parse_lm(source, diags) -> Program | None``.

The grammar is ``grammar/lm.lark`` (LALR, contextual lexer); it reads an upper-cased copy of the text
of the same length, so keywords and names are case-insensitive and every span points into the text as
written; strings are taken from the original text. Every node has the ``span`` of its text. A comment
``{ ligne N: … }`` (what ``lmobjc --emit-src`` writes before each instruction) gives the statements after
it the LM-OBJ source line ``N`` (``source_line``), until the next such comment.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Union

from lmobj.compiler import codes
from lmobj.compiler.diagnostics import Diagnostics
from lmobj.compiler.source import SourceFile, Span


# -- trees -------------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class LNode:
    span: Span = field(repr=False)

    @property
    def line(self) -> int:
        return self.span.file.line_col(self.span.start)[0]


@dataclass(frozen=True, eq=False)
class Num(LNode):
    value: float
    integer: bool


@dataclass(frozen=True, eq=False)
class Str(LNode):
    value: str


@dataclass(frozen=True, eq=False)
class Name(LNode):
    key: str  # lower case


@dataclass(frozen=True, eq=False)
class Index(LNode):
    name: Name
    index: Expr


@dataclass(frozen=True, eq=False)
class Call(LNode):
    name: Name
    args: tuple


@dataclass(frozen=True, eq=False)
class Neg(LNode):
    operand: Expr


@dataclass(frozen=True, eq=False)
class Not(LNode):
    operand: Expr


@dataclass(frozen=True, eq=False)
class Bin(LNode):
    op: str  # + - * / ET OU = <> < > <= >=
    left: Expr
    right: Expr


#: an expression of LM
Expr = Union[Num, Str, Name, Index, Call, Neg, Not, Bin]


@dataclass(frozen=True, eq=False)
class Type(LNode):
    kind: str  # ENTIER REEL BOOLEEN VECTEUR REPERE TRANSFORMATION OBJET TABLEAU
    solid: str | None = None  # OBJET: the solid's name in the world
    low: int = 0  # TABLEAU bounds and element type
    high: int = 0
    elem: str | None = None


@dataclass(frozen=True, eq=False)
class Decl(LNode):
    names: tuple  # Names
    type: Type


@dataclass(frozen=True, eq=False)
class Stmt(LNode):
    source_line: int | None = field(default=None, kw_only=True)  # the LM-OBJ line ({ ligne N: … })

    @property
    def instr(self) -> str:
        return _INSTR.get(type(self).__name__, type(self).__name__)


@dataclass(frozen=True, eq=False)
class Assign(Stmt):
    target: Name
    index: Expr | None
    value: Expr


@dataclass(frozen=True, eq=False)
class MoveTo(Stmt):
    frame: Name
    goal: Expr
    via: tuple = ()  # Names


@dataclass(frozen=True, eq=False)
class MoveBy(Stmt):
    frame: Name
    transform: Expr


@dataclass(frozen=True, eq=False)
class MoveAxis(Stmt):
    axis: int
    value: Expr


@dataclass(frozen=True, eq=False)
class MoveAxes(Stmt):
    values: tuple


@dataclass(frozen=True, eq=False)
class Bind(Stmt):
    frame: Name
    to: Name
    by: Expr | None


@dataclass(frozen=True, eq=False)
class Unbind(Stmt):
    frame: Name
    from_: Name | None


@dataclass(frozen=True, eq=False)
class Speed(Stmt):
    value: Expr


@dataclass(frozen=True, eq=False)
class Mode(Stmt):
    mode: str  # LIBRE | CARTESIEN


@dataclass(frozen=True, eq=False)
class Gripper(Stmt):
    action: str  # OUVRIR | FERMER


@dataclass(frozen=True, eq=False)
class If(Stmt):
    test: Expr
    then: tuple
    else_: tuple


@dataclass(frozen=True, eq=False)
class While(Stmt):
    test: Expr
    body: tuple


@dataclass(frozen=True, eq=False)
class Fail(Stmt):
    where: Expr  # the LM-OBJ line (an expression)
    message: str


@dataclass(frozen=True, eq=False)
class Save(Stmt):
    path: str | None


@dataclass(frozen=True, eq=False)
class Load(Stmt):
    path: str | None


@dataclass(frozen=True, eq=False)
class History(Stmt):
    pass


@dataclass(frozen=True, eq=False)
class CallStmt(Stmt):
    call: Call


@dataclass(frozen=True, eq=False)
class Program(LNode):
    name: str
    world: str | None
    world_span: Span | None
    decls: tuple
    body: tuple


_INSTR = {"Assign": ":=", "MoveTo": "DEPLACER", "MoveBy": "DEPLACER", "MoveAxis": "DEPLACER-AXE",
          "MoveAxes": "DEPLACER-AXES", "Bind": "LIER", "Unbind": "DELIER", "Speed": "VITESSE", "Mode": "MODE",
          "If": "SI", "While": "TANTQUE", "Fail": "ECHEC", "Save": "SAUVER", "Load": "CHARGER",
          "History": "HISTORIQUE", "CallStmt": "appel"}


def walk(stmts):
    """Every statement, nested ones included, in text order."""
    for s in stmts:
        yield s
        if isinstance(s, If):
            yield from walk(s.then)
            yield from walk(s.else_)
        elif isinstance(s, While):
            yield from walk(s.body)


# -- parsing -----------------------------------------------------------------------------------------

@lru_cache(maxsize=1)
def _parser():
    import lark
    from importlib import resources

    text = resources.files("lmobj.grammar").joinpath("lm.lark").read_text(encoding="utf-8")
    return lark.Lark(text, parser="lalr", lexer="contextual", propagate_positions=True, maybe_placeholders=True,
                     cache=True)


def _upper(text: str) -> str:
    """Upper case, one character for one (a letter whose capital is longer stays as it is)."""
    return "".join(u if len(u := c.upper()) == 1 else c for c in text)


_MARK = re.compile(r"\{\s*ligne\s+(\d+)\s*:", re.I)


class _Build:
    """Lark tree -> the trees above."""

    def __init__(self, source: SourceFile, marks: list[tuple[int, int]]):
        self.source = source
        self.marks = marks  # (offset, source line), sorted

    def span(self, t) -> Span:
        import lark

        if isinstance(t, lark.Token):
            assert t.start_pos is not None and t.end_pos is not None  # the lexer's tokens have positions
            return Span(self.source, t.start_pos, t.end_pos)
        return Span(self.source, t.meta.start_pos, t.meta.end_pos)

    def source_line(self, offset: int) -> int | None:
        line = None
        for at, n in self.marks:
            if at > offset:
                break
            line = n
        return line

    def text(self, tok) -> str:
        return self.source.text[tok.start_pos:tok.end_pos]

    def string(self, tok) -> str:
        return self.text(tok)[1:-1].replace("''", "'")

    def name(self, tok) -> Name:
        return Name(self.span(tok), str(tok).lower())

    # -- program ----------------------------------------------------------------------------------
    def program(self, tree) -> Program:
        import lark

        parts = [c for c in tree.children if c is not None]
        name_tok = parts[1]
        world = world_span = None
        decls: list = []
        body = ()
        for c in parts:
            if isinstance(c, lark.Tree) and c.data == "monde":
                tok = c.children[1]
                world, world_span = self.string(tok), self.span(tok)
            elif isinstance(c, lark.Tree) and c.data == "decls":
                decls = [self.decl(d) for d in c.children if isinstance(d, lark.Tree)]
            elif isinstance(c, lark.Tree) and c.data == "stmts":
                body = self.stmts(c)
        return Program(self.span(tree), str(name_tok).lower(), world, world_span, tuple(decls), body)

    def decl(self, tree) -> Decl:
        import lark

        names = tuple(self.name(t) for t in tree.children if isinstance(t, lark.Token) and t.type == "NAME")
        typ = next(c for c in tree.children if isinstance(c, lark.Tree))
        return Decl(self.span(tree), names, self.type(typ))

    def type(self, tree) -> Type:
        kids = [c for c in tree.children if c is not None]
        if tree.data == "t_simple":
            return Type(self.span(tree), str(kids[0]))
        if tree.data == "t_objet":
            return Type(self.span(tree), "OBJET", solid=self.string(kids[1]))
        ints = [int(str(k)) for k in kids if getattr(k, "type", None) == "INT"]
        elem = kids[-1]
        return Type(self.span(tree), "TABLEAU", low=ints[0], high=ints[1], elem=str(elem.children[0]))

    # -- statements -------------------------------------------------------------------------------
    def stmts(self, tree) -> tuple:
        return tuple(self.stmt(c) for c in tree.children if c is not None and not isinstance(c, str))

    def stmt(self, tree):
        import lark

        kids = [c for c in tree.children if c is not None]
        sp = self.span(tree)
        kw = {"source_line": self.source_line(sp.start)}
        d = tree.data
        exprs = [self.expr(c) for c in kids if isinstance(c, lark.Tree) and c.data not in ("via", "lvalue", "stmts")]
        if d == "assign":
            lv = kids[0]
            target = self.name(lv.children[0])
            index = self.expr(lv.children[1]) if len(lv.children) > 1 and lv.children[1] is not None else None
            return Assign(sp, target, index, self.expr(kids[2]), **kw)
        if d == "move_to":
            via = next((c for c in kids if isinstance(c, lark.Tree) and c.data == "via"), None)
            names = tuple(self.name(t) for t in via.children[1:]) if via is not None else ()
            return MoveTo(sp, self.name(kids[1]), exprs[0], names, **kw)
        if d == "move_by":
            return MoveBy(sp, self.name(kids[1]), exprs[0], **kw)
        if d == "move_axis":
            return MoveAxis(sp, int(str(kids[1])), exprs[0], **kw)
        if d == "move_axes":
            return MoveAxes(sp, tuple(exprs), **kw)
        if d == "bind":
            names = [t for t in kids if isinstance(t, lark.Token) and t.type == "NAME"]
            return Bind(sp, self.name(names[0]), self.name(names[1]), exprs[0] if exprs else None, **kw)
        if d == "unbind":
            names = [t for t in kids if isinstance(t, lark.Token) and t.type == "NAME"]
            return Unbind(sp, self.name(names[0]), self.name(names[1]) if len(names) > 1 else None, **kw)
        if d == "speed":
            return Speed(sp, exprs[0], **kw)
        if d == "mode":
            return Mode(sp, str(kids[1]), **kw)
        if d == "gripper":
            return Gripper(sp, str(kids[0]), **kw)
        if d == "if_":
            blocks = [c for c in kids if isinstance(c, lark.Tree) and c.data == "stmts"]
            return If(sp, exprs[0], self.stmts(blocks[0]), self.stmts(blocks[1]) if len(blocks) > 1 else (), **kw)
        if d == "while_":
            block = next(c for c in kids if isinstance(c, lark.Tree) and c.data == "stmts")
            return While(sp, exprs[0], self.stmts(block), **kw)
        if d == "fail":
            tok = next(t for t in kids if isinstance(t, lark.Token) and t.type == "STRING")
            return Fail(sp, exprs[0], self.string(tok), **kw)
        if d in ("save", "load"):
            tok = next((t for t in kids if isinstance(t, lark.Token) and t.type == "STRING"), None)
            path = self.string(tok) if tok is not None else None
            return (Save if d == "save" else Load)(sp, path, **kw)
        if d == "history":
            return History(sp, **kw)
        if d == "call_stmt":
            return CallStmt(sp, self.expr(kids[0]), **kw)
        raise AssertionError(d)  # pragma: no cover - the grammar has no other statement

    # -- expressions ------------------------------------------------------------------------------
    def expr(self, t):
        import lark

        if isinstance(t, lark.Token):  # a lone token (?rules inline single children)
            return self.token(t)
        kids = [c for c in t.children if c is not None]
        d = t.data
        sp = self.span(t)
        if d == "number":
            return self.token(kids[0])
        if d == "string":
            return Str(sp, self.string(kids[0]))
        if d == "name":
            return self.name(kids[0])
        if d == "index":
            return Index(sp, self.name(kids[0]), self.expr(kids[1]))
        if d == "call":
            return Call(sp, self.name(kids[0]), tuple(self.expr(a) for a in kids[1:]))
        if d == "neg":
            return Neg(sp, self.expr(kids[-1]))
        if d == "not_op":
            return Not(sp, self.expr(kids[-1]))
        if d in ("or_", "and_", "cmp", "sum", "product"):  # left-associative chains: a op b op c …
            out = self.expr(kids[0])
            for op, right in zip(kids[1::2], kids[2::2]):
                r = self.expr(right)
                out = Bin(Span(self.source, out.span.start, r.span.end), str(op), out, r)
            return out
        raise AssertionError(d)  # pragma: no cover

    def token(self, tok):
        sp = self.span(tok)
        if tok.type == "INT":
            return Num(sp, float(int(str(tok))), True)
        if tok.type == "NUMBER":
            return Num(sp, float(str(tok)), False)
        if tok.type == "STRING":
            return Str(sp, self.string(tok))
        return self.name(tok)


def parse_lm(source: SourceFile, diags: Diagnostics) -> Program | None:
    """The program's tree, or None with the syntax error in ``diags`` (code L001; L002 for a comment
    that is never closed)."""
    import lark

    text = source.text
    depth_open = None
    for i, c in enumerate(text):  # comments do not nest: an unclosed { swallows the rest of the file
        if c == "{" and depth_open is None:
            depth_open = i
        elif c == "}":
            depth_open = None
    if depth_open is not None:
        diags.error(codes.LM_UNCLOSED_COMMENT, "this comment is never closed", Span(source, depth_open, depth_open + 1),
                    help="close it with `}`")
        return None
    try:
        tree = _parser().parse(_upper(text))
    except lark.UnexpectedInput as e:
        pos = getattr(e, "pos_in_stream", None)
        if pos is None:
            pos = len(text)
        pos = max(0, min(pos, len(text)))
        end = min(len(text), pos + 1)
        if isinstance(e, lark.UnexpectedCharacters):
            ch = text[pos] if pos < len(text) else ""
            what = "an unterminated string" if ch == "'" else f"`{ch}`" if ch.strip() else "this character"
            diags.error(codes.LM_SYNTAX_ERROR, f"{what} is not valid LM here", Span(source, pos, end),
                        help=_expected(e))
        elif isinstance(e, lark.UnexpectedToken):
            tok = e.token
            if tok.type == "$END":
                diags.error(codes.LM_SYNTAX_ERROR, "the program ends too early", Span(source, len(text), len(text)),
                            help=_expected(e) or "an LM program ends with `FIN .`")
            else:
                start, stop = tok.start_pos, tok.end_pos
                diags.error(codes.LM_SYNTAX_ERROR,
                            f"`{text[start:stop]}` was not expected here", Span(source, start, stop),
                            help=_expected(e))
        else:  # pragma: no cover - lark raises only the two above for LALR
            diags.error(codes.LM_SYNTAX_ERROR, "syntax error", Span(source, pos, end))
        return None
    marks = [(m.start(), int(m.group(1))) for m in _MARK.finditer(text)]
    return _Build(source, marks).program(tree.children[0] if tree.data == "start" else tree)


_TERMINALS = {"SEMICOLON": "`;`", "LPAR": "`(`", "RPAR": "`)`", "COMMA": "`,`", "NAME": "a name", "INT": "a number",
              "NUMBER": "a number", "STRING": "a string", "ASSIGN": "`:=`", "DOT": "`.`", "COLON": "`:`",
              "LSQB": "`[`", "RSQB": "`]`", "CMP": "a comparison", "ADDOP": "`+` or `-`", "MULOP": "`*` or `/`",
              "MINUS": "`-`", "DOTDOT": "`..`", "$END": "the end of the file"}


def _expected(e) -> str:
    names = sorted({_TERMINALS.get(t, f"`{t.replace('_', '-')}`") for t in (getattr(e, "expected", None) or ())
                    if not t.startswith("__")})
    if not names:
        return ""
    if len(names) > 8:
        return "expected one of " + ", ".join(names[:8]) + ", …"
    return "expected " + (names[0] if len(names) == 1 else "one of " + ", ".join(names))
