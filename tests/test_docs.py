"""docs/diagnostics.md documents every code, and its examples do what it says."""

from __future__ import annotations

import re

import pytest

from conftest import ROOT
from lmobj.compiler.diagnostics import CODES
from lmobj.compiler.pipeline import check_program, check_world, compile_program

DOC = (ROOT / "docs" / "diagnostics.md").read_text(encoding="utf-8")
SECTION = re.compile(r"^### ([EWL]\d{3}) — (.+)$", re.M)
BLOCK = re.compile(r"```(lmo|lmw|lm)\n(.*?)```", re.S)


def sections() -> dict[str, str]:
    heads = list(SECTION.finditer(DOC))
    return {m.group(1): DOC[m.end():heads[i + 1].start() if i + 1 < len(heads) else len(DOC)]
            for i, m in enumerate(heads)}


def test_every_code_is_documented_once_with_its_description():
    heads = SECTION.findall(DOC)
    assert sorted(c for c, _ in heads) == sorted(CODES)
    for code, title in heads:
        assert title == CODES[code], code


def _examples(body: str):
    """The first code block after "Bad:" and the first after "Fixed:", as (kind, text)."""
    def block_after(label: str):
        if label not in body:
            return None
        m = BLOCK.search(body, body.index(label))
        return m.groups() if m else None
    return block_after("Bad:"), block_after("Fixed:")


def run(kind: str, text: str, tmp_path, *, compile_: bool = False):
    world = tmp_path / "monde.lmw"
    world.write_text(BLOCK.search(DOC[:DOC.index("---")]).group(2), encoding="utf-8")
    path = tmp_path / ("exemple." + kind)
    path.write_text(text, encoding="utf-8")
    if kind == "lmw":
        return check_world(path)
    if kind == "lm":  # an LM program: read and checked as `lmobj run` does
        from lmobj.runtime.load import load

        return load(path)
    world = None if "INIT-GEO" in text else world
    if compile_:
        return compile_program(path, world=world, target="lm")
    return check_program(path, world=world)


@pytest.mark.parametrize("code", sorted(CODES))
def test_bad_and_fixed_examples(code, tmp_path):
    body = sections()[code]
    bad, fixed = _examples(body)
    if bad is None:
        assert "(No example:" in body, f"{code} has no bad example and does not say why"
        return
    lowering = code in LOWERING
    result = run(*bad, tmp_path, compile_=lowering)
    assert code in [d.code for d in result.diagnostics], (code, [(d.code, d.message) for d in result.diagnostics])
    assert fixed is not None, f"{code} has no fixed example"
    result = run(*fixed, tmp_path, compile_=lowering)
    assert result.diagnostics == [], (code, [(d.code, d.message) for d in result.diagnostics])


#: codes of the lower pass, the static checks and the targets: their examples are compiled, not only checked
LOWERING = {"E507", "E508", "E509", "E901", "E903", "E904", "E905", "E907", "E908", "W006", "W007", "E951", "E952",
            "E953", "E955", "W951", "W952"}
LISP = re.compile(r"```lisp\n(.*?)```", re.S)


@pytest.mark.parametrize("doc", ["language.md", "world.md"])
def test_reference_examples_parse(doc):
    from lmobj.compiler.diagnostics import Diagnostics, render_human
    from lmobj.compiler.parse import parse_program, parse_world
    from lmobj.compiler.source import SourceFile

    blocks = LISP.findall((ROOT / "docs" / doc).read_text(encoding="utf-8"))
    assert blocks
    for text in blocks:
        if "…" in text:
            continue
        diags = Diagnostics()
        parse = parse_world if doc == "world.md" else parse_program
        parse(SourceFile.from_text(doc, text), diags)
        assert not diags.has_errors, render_human(diags.sorted()) + text


def test_lm_doc_lists_every_form_the_target_emits():
    """Every LM function and statement word that targets/lm.py can write is described in docs/lm.md."""
    doc = (ROOT / "docs" / "lm.md").read_text(encoding="utf-8")
    source = (ROOT / "targets" / "lm.py").read_text(encoding="utf-8")
    functions = set(re.findall(r"iret := ([a-zA-Z]+)", source))
    words = set(re.findall(r'self\.say\(f?"([A-Z][A-Z-]+)', source))
    words |= set(re.findall(r"\b(TRANSLAT|ROT|IDENTITE|VRFREL|DIRECTION|NORME|CHARGER|ECHEC|REPERE|QUAT|VECT)\(",
                            source))
    assert functions >= {"fcorf", "fcorfv", "ctcptpl", "ctctdrpl", "ctctplpl", "fcorr", "effort", "sprctct"}
    missing = sorted(f for f in functions | words if f not in doc)
    assert not missing, f"docs/lm.md does not describe {missing}"
    for generated in ("drteplIJ", "contactK"):
        assert generated in doc


def test_the_project_stands_alone():
    """Docs, help texts and comments cite the project's own docs or the thesis's sections, never a text the
    repository does not hold (the specification the project was written from, a shared folder)."""
    import subprocess

    outside = re.compile("SP" + r"EC\b|\bsha" + "red/|se" + "ed/0")  # spelled apart: this file is checked too
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    found = []
    for name in files:
        path = ROOT / name
        if path.suffix not in (".py", ".md", ".toml", ".lark", ".lmo", ".lmw", "") or not path.is_file():
            continue
        for i, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if outside.search(line):
                found.append(f"{name}:{i}: {line.strip()}")
    assert found == []
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert all(part in readme for part in ("Patricia Dubois", "LM-OBJ : un langage de programmation des robots "
                                           "de niveau objet", "Conservatoire National des Arts et Métiers", "1989"))
