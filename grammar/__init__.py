"""The LM-OBJ grammar (``lmobj.lark``) and the Lark parser built from it.

``build_parser(transformer)`` returns an LALR parser with a contextual lexer for all four start symbols:
``program`` and ``world`` (whole files), ``instruction`` and ``world_form`` (one top-level form, used to
keep going after a syntax error), ``situation`` (for `lmobj solve`); with a transformer it builds its result while parsing (Lark's inline
transformer), without one it builds Lark trees. The parser reads *accent-folded* text (see
:func:`lmobj.compiler.names.fold_accents`), which makes every keyword accent-insensitive.

:mod:`.syntax_errors` holds the table of typical malformed snippets that give syntax errors their
specific messages.
"""

from __future__ import annotations

from importlib import resources

import lark

START_SYMBOLS = ("program", "instruction", "world", "world_form", "situation")


def grammar_text() -> str:
    return resources.files(__name__).joinpath("lmobj.lark").read_text(encoding="utf-8")


def build_parser(transformer: lark.Transformer | None = None) -> lark.Lark:
    """A new parser. Lark caches the built tables on disk between processes (``cache=True``); every
    parser of this grammar has the same LALR states."""
    return lark.Lark(
        grammar_text(),
        parser="lalr",
        lexer="contextual",
        keep_all_tokens=True,
        start=list(START_SYMBOLS),
        transformer=transformer,
        cache=True,
    )


#: terminal name -> how a diagnostic names it
def describe_terminal(name: str) -> str:
    special = {
        "LPAR": "`(`", "RPAR": "`)`", "NAME": "a name", "NUMBER": "a number", "STRING": "a string",
        "KWARG": "a keyword argument such as `:VECT`", "EQ": "`=`", "CMP": "a comparison",
        "PLUS": "`+`", "MINUS": "`-`", "STAR": "`*`", "SLASH": "`/`", "$END": "end of file",
        "SENSOR": "a sensor reading (Fx Fy Fz Mx My Mz)", "T": "`T`",
    }
    if name in special:
        return special[name]
    return f"`{keyword_spelling(name)}`"


def keyword_spelling(terminal: str) -> str:
    """``REALISER_S`` -> ``REALISER-S``: the canonical spelling of a keyword terminal."""
    return terminal.replace("_", "-")


#: keyword terminals that begin an instruction
INSTRUCTION_KEYWORDS = (
    "INIT_GEO", "FIN_GEO", "SAUVEGARDE_BASE", "RESTAURATION_BASE", "REALISER_S", "SAISIR", "LACHER",
    "REALISER_C", "SUPPRIMER_C", "CORRIGER", "VRF_SITUATION", "ASSEMBLER", "TANTQUE", "COND", "SITUATION",
)


def is_keyword_terminal(name: str) -> bool:
    return name not in {"LPAR", "RPAR", "NAME", "NUMBER", "STRING", "KWARG", "EQ", "CMP", "PLUS",
                        "MINUS", "STAR", "SLASH", "$END", "SENSOR", "COMMENT", "WS"} and name.isupper()
