"""Checking LM programs before they run: ``check_lm(program, diags, world=None) -> Symbols``.

After this pass every name is declared once (or predefined: ``ROBOT``, ``STATION``, ``FX`` … ``MZ``,
``VX`` ``VY`` ``VZ``, ``VRAI``, ``FAUX``, ``IDENTITE``), every expression has a type that fits where it is
used (docs/lm.md: the types and :data:`lmobj.compiler.lm_dialect.FUNCTIONS`), every function is known
and has its number of arguments, assignments go to variables (not to ``ROBOT``, the sensor readings or a
constant), frames moved by ``DEPLACER`` are frames, and, when the world is given, every ``OBJET`` names
one of its solids. Diagnostics: ``L101`` undeclared name, ``L102`` name declared twice, ``L103`` not
assignable, ``L201`` type mismatch, ``L202`` unknown function, ``L203`` wrong number of arguments,
``L302`` an OBJET that is not a solid of the world.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lmobj.compiler import codes
from lmobj.compiler import lm_dialect as D
from lmobj.compiler.diagnostics import Diagnostics
from lmobj.compiler.names import suggest

from . import lm_syntax as S


def _did_you_mean(word: str, candidates) -> str | None:
    found = suggest(word, candidates)
    return None if not found else "did you mean " + " or ".join(f"`{c}`" for c in found) + "?"



@dataclass(frozen=True)
class Var:
    name: str
    type: str  # ENTIER REEL BOOLEEN VECTEUR REPERE TRANSFORMATION TABLEAU
    solid: str | None = None  # an OBJET: the solid's name in the world
    low: int = 0
    high: int = 0
    elem: str | None = None  # a TABLEAU's elements
    predefined: bool = False

    @property
    def shown(self) -> str:
        if self.type == "TABLEAU":
            return f"TABLEAU DE {self.elem}"
        return "OBJET" if self.solid is not None else self.type


@dataclass
class Symbols:
    vars: dict = field(default_factory=dict)  # key -> Var
    objects: dict = field(default_factory=dict)  # variable key -> solid name


_NUMERIC = (D.NUM, D.REAL)


def _fits(actual: str | None, expected: str) -> bool:
    """Can a value of type ``actual`` stand where ``expected`` (maybe ``A|B``) is asked for?"""
    if actual is None:  # already reported
        return True
    for e in expected.split("|"):
        if actual == e or (e == D.REAL and actual == D.NUM):
            return True
    return False


class _Checker:
    def __init__(self, diags: Diagnostics, world=None):
        self.diags, self.world = diags, world
        self.sym = Symbols()
        for key, t in D.PREDEFINED.items():
            self.sym.vars[key] = Var(key.upper(), t, predefined=True)

    def error(self, code: str, message: str, span, **kw) -> None:
        self.diags.error(code, message, span, **kw)

    # -- declarations -----------------------------------------------------------------------------
    def declare(self, decl: S.Decl) -> None:
        t = decl.type
        for n in decl.names:
            if n.key in self.sym.vars:
                what = "a predefined name" if self.sym.vars[n.key].predefined else "declared already"
                self.error(codes.LM_DECLARED_TWICE, f"`{n.span.text}` is {what}", n.span, help="give it another name")
                continue
            if t.kind == "OBJET":
                assert t.solid is not None  # the grammar: OBJET 'name'
                self.sym.vars[n.key] = Var(n.span.text, D.FRAME, solid=t.solid)
                self.sym.objects[n.key] = t.solid
                if self.world is not None and self._solid(t.solid) is None:
                    names = [s.name for s in self.world.solids if not s.is_tool]
                    self.error(codes.LM_UNKNOWN_SOLID, f"the world has no solid `{t.solid}`", t.span,
                               help=_did_you_mean(t.solid, names) or f"solids: {', '.join(names)}")
            elif t.kind == "TABLEAU":
                if t.high < t.low:
                    self.error(codes.LM_TYPE_MISMATCH, f"empty array bounds [{t.low}..{t.high}]", t.span)
                self.sym.vars[n.key] = Var(n.span.text, "TABLEAU", low=t.low, high=t.high, elem=t.elem)
            else:
                self.sym.vars[n.key] = Var(n.span.text, t.kind)
        solids: dict[str, str] = {}  # solid -> the first OBJET variable of it
        for key, solid in self.sym.objects.items():
            if solid in solids:
                self.error(codes.LM_DECLARED_TWICE,
                           f"solid `{solid}` is the OBJET of both `{solids[solid]}` and `{key}`", decl.span)
            solids.setdefault(solid, key)

    def _solid(self, name: str):
        for s in self.world.solids:
            if s.name == name and not s.is_tool:
                return s
        return None

    # -- statements -------------------------------------------------------------------------------
    def block(self, stmts) -> None:
        for s in stmts:
            self.stmt(s)

    def stmt(self, s) -> None:
        if isinstance(s, S.Assign):
            var = self.var(s.target)
            value = self.expr(s.value)
            if var is None:
                return
            if var.predefined or var.type == "TABLEAU" and s.index is None:
                self.error(codes.LM_NOT_ASSIGNABLE, f"`{s.target.span.text}` cannot be assigned", s.target.span,
                           help="ROBOT moves with DEPLACER; the sensor readings and constants are read-only"
                           if var.predefined else "assign its elements: name[i] := …")
                return
            expected = var.type
            if s.index is not None:
                if var.type != "TABLEAU":
                    self.error(codes.LM_TYPE_MISMATCH, f"`{s.target.span.text}` is not an array", s.target.span)
                    return
                self.want(s.index, D.NUM)
                assert var.elem is not None  # an array's (the grammar: TABLEAU … DE elem)
                expected = var.elem
            if not _fits(value, expected):
                self.error(codes.LM_TYPE_MISMATCH,
                           f"a {value} value cannot be assigned to a {expected} variable", s.value.span)
        elif isinstance(s, S.MoveTo):
            self.frame(s.frame, movable=True)
            self.want(s.goal, D.FRAME)
            for v in s.via:
                var = self.var(v)
                if var is not None and var.type != D.FRAME:
                    self.error(codes.LM_TYPE_MISMATCH, f"VIA takes frames: `{v.span.text}` is {var.shown}", v.span)
        elif isinstance(s, S.MoveBy):
            self.frame(s.frame, movable=True)
            self.want(s.transform, D.TRSF)
        elif isinstance(s, S.MoveAxis):
            if s.axis < 1:
                self.error(codes.LM_TYPE_MISMATCH, "axes are numbered from 1", s.span)
            self.want(s.value, D.REAL)
        elif isinstance(s, S.MoveAxes):
            for v in s.values:
                self.want(v, D.REAL)
        elif isinstance(s, S.Bind):
            self.frame(s.frame)
            self.frame(s.to)
            if s.by is not None:
                self.want(s.by, D.TRSF)
                if s.frame.key in self.sym.objects:
                    self.error(codes.LM_TYPE_MISMATCH,
                               "an OBJET is bound where it is: LIER … PAR applies to frames", s.by.span,
                               help=f"write LIER {s.frame.span.text} A {s.to.span.text}")
            if s.frame.key in ("robot", "station"):
                self.error(codes.LM_NOT_ASSIGNABLE,
                           f"`{s.frame.span.text}` cannot be bound to another frame", s.frame.span)
        elif isinstance(s, S.Unbind):
            self.frame(s.frame)
            if s.from_ is not None:
                self.frame(s.from_)
        elif isinstance(s, S.Speed):
            self.want(s.value, D.REAL)
        elif isinstance(s, S.If):
            self.want(s.test, D.BOOL)
            self.block(s.then)
            self.block(s.else_)
        elif isinstance(s, S.While):
            self.want(s.test, D.BOOL)
            self.block(s.body)
        elif isinstance(s, S.Fail):
            self.want(s.where, D.NUM)
        elif isinstance(s, S.CallStmt):
            self.expr(s.call)
        # Mode, Gripper, Save, Load, History: nothing to check

    def frame(self, n: S.Name, *, movable: bool = False) -> None:
        var = self.var(n)
        if var is None:
            return
        if var.type != D.FRAME:
            self.error(codes.LM_TYPE_MISMATCH, f"`{n.span.text}` is {var.shown}, not a frame", n.span)
        elif movable and n.key == "station":
            self.error(codes.LM_NOT_ASSIGNABLE, "STATION does not move", n.span)

    def var(self, n: S.Name) -> Var | None:
        var = self.sym.vars.get(n.key)
        if var is None:
            known = [v.name for v in self.sym.vars.values()]
            self.error(codes.LM_UNDECLARED, f"`{n.span.text}` is not declared", n.span,
                       help=_did_you_mean(n.span.text, known) or "declare it in the VAR section")
        return var

    # -- expressions ------------------------------------------------------------------------------
    def want(self, e, expected: str) -> None:
        t = self.expr(e)
        if not _fits(t, expected):
            self.error(codes.LM_TYPE_MISMATCH, f"expected {expected.replace('|', ' or ')}, found {t}", e.span)

    def expr(self, e) -> str | None:
        if isinstance(e, S.Num):
            return D.NUM if e.integer else D.REAL
        if isinstance(e, S.Str):
            return D.STR
        if isinstance(e, S.Name):
            var = self.var(e)
            if var is None:
                return None
            if var.type == "TABLEAU":
                return f"TABLEAU DE {var.elem}"
            return var.type
        if isinstance(e, S.Index):
            var = self.var(e.name)
            self.want(e.index, D.NUM)
            if var is None:
                return None
            if var.type != "TABLEAU":
                self.error(codes.LM_TYPE_MISMATCH, f"`{e.name.span.text}` is not an array", e.name.span)
                return None
            return var.elem
        if isinstance(e, S.Neg):
            t = self.expr(e.operand)
            if t not in (None, D.NUM, D.REAL, D.VEC):
                self.error(codes.LM_TYPE_MISMATCH, f"a {t} has no opposite", e.span)
                return None
            return t
        if isinstance(e, S.Not):
            self.want(e.operand, D.BOOL)
            return D.BOOL
        if isinstance(e, S.Bin):
            return self.binary(e)
        if isinstance(e, S.Call):
            return self.call(e)
        raise AssertionError(type(e))  # pragma: no cover

    def binary(self, e: S.Bin) -> str | None:
        a, b = self.expr(e.left), self.expr(e.right)
        if a is None or b is None:
            return None
        op = e.op
        if op in ("ET", "OU"):
            for side, t in ((e.left, a), (e.right, b)):
                if t != D.BOOL:
                    self.error(codes.LM_TYPE_MISMATCH, f"{op} takes BOOLEEN values, found {t}", side.span)
            return D.BOOL
        if op in ("<", ">", "<=", ">="):
            if a not in _NUMERIC or b not in _NUMERIC:
                self.error(codes.LM_TYPE_MISMATCH, f"`{op}` compares numbers, found {a} and {b}", e.span)
            return D.BOOL
        if op in ("=", "<>"):
            if not (a in _NUMERIC and b in _NUMERIC or a == b == D.BOOL):
                self.error(codes.LM_TYPE_MISMATCH,
                           f"`{op}` compares two numbers or two BOOLEEN values, found {a} and {b}", e.span)
            return D.BOOL
        result = _ARITH.get((op, a, b))
        if result is None:
            self.error(codes.LM_TYPE_MISMATCH, f"no `{op}` between {a} and {b}", e.span,
                       help="frames compose with transformations: frame * transformation" if op == "*" else None)
        return result

    def call(self, e: S.Call) -> str | None:
        sig = D.FUNCTIONS.get(e.name.key)
        if sig is None:
            self.error(codes.LM_UNKNOWN_FUNCTION, f"unknown function `{e.name.span.text}`", e.name.span,
                       help=_did_you_mean(e.name.key, sorted(D.FUNCTIONS)) or "docs/lm.md lists the functions")
            for a in e.args:
                self.expr(a)
            return None
        params, result = sig
        if len(e.args) != len(params):
            self.error(codes.LM_ARGUMENT_COUNT,
                       f"`{e.name.span.text}` takes {len(params)} argument{'s' * (len(params) != 1)}, "
                               f"given {len(e.args)}", e.span)
            for a in e.args:
                self.expr(a)
            return result
        for a, p in zip(e.args, params):
            self.want(a, p)
        return result


_ARITH: dict = {}
for _a in _NUMERIC:
    for _b in _NUMERIC:
        for _op in "+-*":
            _ARITH[_op, _a, _b] = D.NUM if _a == _b == D.NUM else D.REAL
        _ARITH["/", _a, _b] = D.REAL
for _n in _NUMERIC:
    _ARITH["*", _n, D.VEC] = _ARITH["*", D.VEC, _n] = _ARITH["/", D.VEC, _n] = D.VEC
_ARITH["+", D.VEC, D.VEC] = _ARITH["-", D.VEC, D.VEC] = D.VEC
_ARITH["*", D.FRAME, D.TRSF] = D.FRAME  # a frame moved in itself
_ARITH["*", D.TRSF, D.TRSF] = D.TRSF
_ARITH["*", D.TRSF, D.FRAME] = D.TRSF  # a frame seen from another: INVERSE(f1) * f2


def check_lm(program: S.Program, diags: Diagnostics, world=None) -> Symbols:
    c = _Checker(diags, world)
    for d in program.decls:
        c.declare(d)
    c.block(program.body)
    return c.sym
