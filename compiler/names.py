"""Spelling rules for keywords and identifiers (docs/language.md, "Spelling").

* Keywords are case- and accent-insensitive: the lexer reads the source through :func:`fold_accents`,
  which replaces each accented Latin letter by its base letter *without changing the length of the
  text*, so every offset of the folded text is an offset of the original.
* Identifiers are case-insensitive like Common Lisp symbols, but keep their accents: ``arête-A1`` and
  ``ARÊTE-a1`` are one name, ``arete-A1`` another. :func:`name_key` is the comparison key.
* :func:`suggest` proposes the nearest known spellings for an unknown one, accent and case variants
  first ("did you mean `arête-A1`?").
"""

from __future__ import annotations

import difflib
import unicodedata
from functools import lru_cache
from typing import Iterable


def _build_fold_table() -> dict[int, str]:
    table: dict[int, str] = {}
    for code in range(0x00C0, 0x0250):
        ch = chr(code)
        decomposed = unicodedata.normalize("NFD", ch)
        base = decomposed[0]
        if len(decomposed) > 1 and base.isascii() and base.isalpha() and all(
                unicodedata.combining(c) for c in decomposed[1:]):
            table[code] = base
    return table


_FOLD = _build_fold_table()


def fold_accents(text: str) -> str:
    """Replace accented Latin letters by their base letter; ``len(fold_accents(t)) == len(t)``."""
    return text.translate(_FOLD)


@lru_cache(maxsize=65536)
def name_key(text: str) -> str:
    """Comparison key of an identifier: NFC, case-folded, accents kept."""
    return unicodedata.normalize("NFC", text).casefold()


def loose_key(text: str) -> str:
    """Key ignoring accents too; used only to rank suggestions."""
    return fold_accents(name_key(text))


def suggest(word: str, candidates: Iterable[str], *, limit: int = 3) -> list[str]:
    """Nearest spellings of ``word`` among ``candidates`` (display spellings), best first."""
    by_key: dict[str, str] = {}
    for c in candidates:
        by_key.setdefault(name_key(c), c)
    if not by_key:
        return []
    wk, wl = name_key(word), loose_key(word)
    exact = sorted(c for k, c in by_key.items() if loose_key(k) == wl and k != wk)
    loose = {loose_key(k): c for k, c in sorted(by_key.items())}
    close = difflib.get_close_matches(wl, sorted(loose), n=limit + len(exact), cutoff=0.6)
    out = list(exact)
    for k in close:
        c = loose[k]
        if c not in out and name_key(c) != wk:
            out.append(c)
    return out[:limit]


def did_you_mean(word: str, candidates: Iterable[str]) -> str | None:
    """``"did you mean `x`?"`` / ``"did you mean `x` or `y`?"``, or ``None``."""
    found = suggest(word, candidates)
    if not found:
        return None
    if len(found) == 1:
        return f"did you mean `{found[0]}`?"
    return "did you mean " + ", ".join(f"`{f}`" for f in found[:-1]) + f" or `{found[-1]}`?"
