"""The import graph of the installed package reads top-down (docs/architecture.md): commands → pipeline →
passes → model/IR → geometry, with the runtime and the targets depending on the IR, not on the passes that
made it. The graph is read from the sources, as installed: pyproject.toml's ``package-dir`` says which folder
is which ``lmobj.*`` package; every import counts, those inside functions (lazy) and the registries' module
names (``TARGETS``) too."""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

from conftest import ROOT

#: the command layer: argument parsing, exit statuses, what goes to standard output. Nothing below imports it.
COMMANDS = {"lmobj.compiler.cli", "lmobj.compiler.solve_command", "lmobj.runtime.cli", "lmobj.runtime.__main__"}

#: what the runtime may import from the compiler: the IR, the world model, the situations (the solver only through them), the
#: run-time model, the shared kinematics, the LM dialect, and the base modules (geometry, limits, tolerances, convex pieces, spans,
#: diagnostics and their codes, names, files, what the commands share). Never a pass (parse, check, lower and its lowering/ modules, the static
#: checks, the contact parameters): the IR carries what they decided.
RUNTIME_MAY_IMPORT = {f"lmobj.compiler.{m}" for m in (
    "ir", "world", "situations", "model", "arm", "kinematics", "robot", "lm_dialect", "geometry", "source",
    "diagnostics", "codes", "names", "files", "command", "convex", "limits", "tolerances")}
#: ... and these, only from these runtime modules: reading a ``.lmo`` compiles it (the command too, for its
#: inputs); ``python -m lmobj.runtime``
#: is the ``lmobj`` command
RUNTIME_EXCEPTIONS = {"lmobj.runtime.load": {"lmobj.compiler.pipeline"}, "lmobj.runtime.cli": {"lmobj.compiler.pipeline"},
                      "lmobj.runtime.__main__": {"lmobj.compiler.cli", "lmobj.compiler.command"}}

#: what a target may import from the compiler: the IR it writes or reads, what that IR is made of, and the
#: diagnostics it reports (with their codes)
TARGETS_MAY_IMPORT = {f"lmobj.compiler.{m}" for m in (
    "ir", "geometry", "limits", "tolerances", "source", "diagnostics", "codes", "lm_dialect")}


def package_folders(root: Path = ROOT) -> dict[str, Path]:
    """Every package pyproject.toml installs (``packages``), with its folder: package-dir maps the top-level
    ones, a subpackage is the folder of its name below its parent's."""
    config = tomllib.loads((root / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    top = config["package-dir"]
    found = {}
    for package in config["packages"]:
        base = max((p for p in top if package == p or package.startswith(p + ".")), key=len)
        found[package] = root / top[base] / Path(*package[len(base):].split(".")[1:])
    return found


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the installed package, by name, mapped as pyproject.toml's package-dir maps folders."""
    found = {}
    for package, folder in package_folders(root).items():
        for f in sorted(folder.glob("*.py")):
            found[package if f.stem == "__init__" else f"{package}.{f.stem}"] = f
    return found


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """``module -> the package modules it imports``, anywhere in its text (lazy imports too), relative
    imports resolved, ``from P import m`` counted as importing ``P.m`` when that is a module, and a string
    constant that is a module's full name (a registry of lazily imported modules) counted as an import."""
    graph = {}
    for name, path in mods.items():
        package = name if path.stem == "__init__" else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                found.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = package.split(".")
                    base = ".".join(parts[:len(parts) - node.level + 1] + ([node.module] if node.module else []))
                else:
                    base = node.module
                for a in node.names:
                    found.add(f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base)
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in mods:
                found.add(node.value)
        graph[name] = {m for m in found if m in mods and m != name}
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm, iteratively), sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return sorted(found)


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph(modules())


def test_the_graph_is_read_as_installed(graph):
    """The reader sees what a Python import does: the four folders as lmobj.*, lazy imports, relative ones,
    and the targets' registry (the test below would pass on an empty graph)."""
    assert {n.rpartition(".")[0] for n in graph if n.count(".") == 2} == {
        "lmobj.grammar", "lmobj.compiler", "lmobj.runtime", "lmobj.targets"}
    assert "lmobj.runtime.cli" in graph["lmobj.compiler.cli"]  # lazy, inside lmobj_main
    assert "lmobj.compiler.lowering" in graph["lmobj.compiler.pipeline"]  # lazy and relative
    assert "lmobj.compiler.lowering.context" in graph["lmobj.compiler.lowering.contacts"]  # a subpackage
    assert "lmobj.compiler.contact" in graph["lmobj.compiler.lowering.contacts"]  # `from .. import contact`
    assert "lmobj.compiler.ir" in graph["lmobj.targets.lm"]  # `from lmobj.compiler import ir`
    assert "lmobj.targets.lm" in graph["lmobj.targets"]  # the TARGETS registry's module names
    assert "lmobj.grammar" in graph["lmobj.compiler.parse"]


def test_every_package_folder_is_installed():
    """A folder of modules below a package (a subpackage: compiler/lowering/) is listed in pyproject.toml's
    ``packages``, or the wheel would leave it out (and the graph above would not see it)."""
    installed = {f.resolve() for f in package_folders().values()}
    top = {(ROOT / f).resolve() for f in tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))[
        "tool"]["setuptools"]["package-dir"].values()}
    folders = {i.parent.resolve() for t in top for i in t.rglob("__init__.py")}
    assert folders - installed == set()


def test_circles_are_found():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set(), "c": {"a", "b"}}) == []
    assert circles({"a": {"b"}, "b": {"a"}, "c": {"d"}, "d": {"c", "a"}}) == [["a", "b"], ["c", "d"]]


def test_no_import_circle(graph):
    assert circles(graph) == []


def test_the_runtime_depends_on_the_ir_not_on_the_passes(graph):
    wrong = {(m, d) for m, deps in graph.items() if m.startswith("lmobj.runtime")
             for d in deps if d.startswith("lmobj.compiler.")
             and d not in RUNTIME_MAY_IMPORT | RUNTIME_EXCEPTIONS.get(m, set())}
    assert wrong == set()


def test_the_targets_depend_on_the_ir_only(graph):
    wrong = {(m, d) for m, deps in graph.items() if m.startswith("lmobj.targets")
             for d in deps if d.startswith("lmobj.compiler.") and d not in TARGETS_MAY_IMPORT}
    assert wrong == set()


def test_the_commands_are_on_top(graph):
    assert COMMANDS <= set(graph)
    wrong = {(m, d) for m, deps in graph.items() if m not in COMMANDS for d in deps if d in COMMANDS}
    assert wrong == set()
