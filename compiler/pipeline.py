"""The driver: runs the passes in order and stops at the first pass boundary with errors.

``check_program(path) -> Result`` parses a program, finds and builds its world, and checks the program
against it. ``check_world(path)`` does the world half alone. ``compile_program(path, target=…)`` goes on:
it lowers the checked program to the IR (``lower``, :mod:`.lowering`, with the static model and the solver), runs the
static checks on the IR (``static``: reach, transfers through FIXE solids, landing points, plausible
searches, :mod:`.static_checks`) and emits a target. Passes: ``parse`` → ``world`` → ``check`` →
``lower`` → ``static``; ``stop_after`` names the last one to run.

The world of a program is, in order: ``--world``; the file named by ``(INIT-GEO "…")``, relative to the
program; ``NAME.lmw`` beside ``NAME.lmo``; the only ``.lmw`` file in the program's folder; otherwise a
world holding only the default robot. When no world file is found and the program names things that
world does not hold, the check reports one ``E605`` (where it looked, how to give the world) instead of
an ``E101`` per unknown name and what follows from them.

A file named ``-`` is read from standard input; its diagnostics name it ``<stdin>``. A program read so
has no name or folder to find a world by: its world is ``--world``, or INIT-GEO's file relative to the
current folder.

A bug in a pass never escapes as a traceback: it becomes an ``E999`` diagnostic asking for a report
(the traceback is printed only when ``LMOBJ_DEBUG=1``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from . import ast, codes
from .check import TypedProgram, check
from .diagnostics import Diagnostic, Diagnostics, LanguageError, Severity, internal_error
from .files import is_stdio, named_file_problem
from .parse import parse_program, parse_world
from .source import SourceFile, Span
from .world import World, build_world

if TYPE_CHECKING:
    from . import ir as ir_

PASSES = ("parse", "world", "check", "lower", "static")


@dataclass
class Result:
    diagnostics: list[Diagnostic] = field(default_factory=list)
    program: ast.Program | None = None
    world: World | None = None
    typed: TypedProgram | None = None
    ir: ir_.Program | None = None  # after the lower pass
    output: str | None = None  # the target's text
    world_path: Path | None = None
    internal_error: bool = False

    @property
    def ok(self) -> bool:
        return not any(d.is_error for d in self.diagnostics)


#: the name of standard input in diagnostics
STDIN_NAME = "<stdin>"


def display_name(path: Path | str | None) -> str:
    """How a file the user named is shown: ``-`` is ``<stdin>``."""
    return STDIN_NAME if is_stdio(path) else str(path)


def read_source(path: Path, diags: Diagnostics, span: Span | None = None, *, what: str = "file",
                code: str = codes.INPUT_UNREADABLE) -> SourceFile | None:
    """The text of ``path`` (``-``: standard input), or None with a diagnostic."""
    try:
        if is_stdio(path):
            return SourceFile.from_text(STDIN_NAME, sys.stdin.buffer.read().decode("utf-8-sig"))
        return SourceFile.read(path)
    except FileNotFoundError:
        diags.error(code, f"{what} `{display_name(path)}` not found", span)
    except IsADirectoryError:
        diags.error(code, f"{what} `{display_name(path)}` is a directory", span)
    except UnicodeDecodeError as e:
        diags.error(code, f"{what} `{display_name(path)}` is not UTF-8 text (byte {e.start})", span)
    except OSError as e:
        diags.error(code, f"cannot read {what} `{display_name(path)}`: {e.strerror}", span)
    return None


def _internal(result: Result, diags: Diagnostics, exc: BaseException, where: str) -> Result:
    diags.items.append(internal_error(exc, where))
    result.internal_error = True
    result.diagnostics = diags.sorted()
    return result


def program_roots(program_path: Path, allow: tuple[Path, ...] = ()) -> tuple[Path, ...]:
    """The folders the files a program names may be in: its own (the current one for standard input)
    and those of ``--allow-path``."""
    return (Path.cwd() if is_stdio(program_path) else program_path.parent, *allow)


def find_world(program: ast.Program, program_path: Path, override: Path | None,
               diags: Diagnostics, allow: tuple[Path, ...] = ()) -> tuple[Path | None, Span | None]:
    """The world file of a program (see the module docstring) and the span that named it. The file
    INIT-GEO names must be one a program may read (:func:`.files.named_file_problem`: E607 outside the
    allowed folders, E605 otherwise); the diagnostic names the file, never its content."""
    if override is not None:
        return override, None
    init = next((i for i in program.instructions if isinstance(i, ast.InitGeo)), None)
    if init is not None and init.path is not None:
        path = program_path.parent / init.path.value
        problem = named_file_problem(path, program_roots(program_path, allow))
        if problem is not None and problem != "not found":
            shown = init.path.value.replace("\0", "\\0")
            diags.error(codes.FILE_OUTSIDE_ALLOWED_FOLDERS if "outside" in problem else codes.WORLD_FILE_UNREADABLE,
                        f"world file `{shown}`: {problem}",
                        init.path.span)
        return path, init.path.span
    if is_stdio(program_path):  # no name to match, and the current folder is nobody's choice
        return None, None
    same = program_path.with_suffix(".lmw")
    if same.is_file():
        return same, None
    worlds = _worlds_beside(program_path)
    if len(worlds) == 1:
        return worlds[0], None
    return None, None


def _worlds_beside(program_path: Path) -> list[Path]:
    return sorted(p for p in program_path.parent.glob("*.lmw") if p.is_file())


def _no_world(program_path: Path, check_diags: list[Diagnostic]) -> Diagnostic | None:
    """With no world file found: one E605 in place of the check's diagnostics, when they hold unknown
    names (None when they do not: the program needs nothing but the default robot)."""
    unknown = [d.span for d in check_diags if d.code == codes.UNKNOWN_NAME and d.span is not None]
    if not unknown:
        return None
    names = list(dict.fromkeys(s.text for s in unknown))
    shown = ", ".join(f"`{n}`" for n in names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
    if is_stdio(program_path):
        looked = "looked for an `(INIT-GEO \"…\")` in the program (read from standard input, it has no " \
                 "name or folder to find a world by)"
    else:
        folder = "the current folder" if str(program_path.parent) == "." else f"`{program_path.parent}`"
        worlds = _worlds_beside(program_path)
        beside = (f"a single `.lmw` file in {folder} (there are {len(worlds)}: "
                  + ", ".join(f"`{w.name}`" for w in worlds) + ")") if worlds else f"a `.lmw` file in {folder}"
        looked = (f"looked for an `(INIT-GEO \"…\")` in the program, `{program_path.with_suffix('.lmw')}` "
                  f"and {beside}")
    return Diagnostic(Severity.ERROR, codes.WORLD_FILE_UNREADABLE,
                      "no world file found, so the names of this program are unknown",
                      unknown[0], notes=(looked, f"unknown without a world: {shown}"),
                      help="give the world file with `--world W.lmw`, or name it in the program with "
                           "`(INIT-GEO \"W.lmw\")` as its first instruction")


def load_world(path: Path | None, diags: Diagnostics, span: Span | None = None,
               roots: tuple[Path, ...] = ()) -> World | None:
    """``roots``: further folders the world's URDF and meshes may be in (the program's, --allow-path)."""
    if path is None:
        return build_world(None, diags, base_dir=Path.cwd(), roots=roots)
    source = read_source(path, diags, span, what="world file", code=codes.WORLD_FILE_UNREADABLE)
    if source is None:
        return None
    wf = parse_world(source, diags)
    if wf is None:
        return None
    return build_world(wf, diags, base_dir=path.parent, roots=roots)


def check_world(path: Path, *, source: SourceFile | None = None, allow: tuple[Path, ...] = ()) -> Result:
    """Parse and build a world file (``source`` instead of reading ``path``, if given)."""
    result = Result(world_path=path)
    diags = Diagnostics()
    try:
        if source is None:
            source = read_source(path, diags, what="world file", code=codes.WORLD_FILE_UNREADABLE)
        if source is not None:
            wf = parse_world(source, diags)
            if wf is not None:
                result.world = build_world(wf, diags, base_dir=path.parent, roots=tuple(allow))
    except Exception as e:  # noqa: BLE001 - turned into an E999 diagnostic
        return _internal(result, diags, e, "building the world")
    result.diagnostics = diags.sorted()
    return result


def check_program(path: Path, *, world: Path | None = None, stop_after: str = "check",
                  source: SourceFile | None = None, allow: tuple[Path, ...] = ()) -> Result:
    """Parse a program, build its world and check it (``source`` instead of reading ``path``, if given)."""
    result = Result()
    diags = Diagnostics()
    stage = "reading the program"
    try:
        if source is None:
            source = read_source(path, diags, what="program")
        if source is None:
            result.diagnostics = diags.sorted()
            return result
        stage = "parsing"
        result.program = parse_program(source, diags)
        if result.program is None or diags.has_errors or stop_after == "parse":
            result.diagnostics = diags.sorted()
            return result
        stage = "building the world"
        world_path, span = find_world(result.program, path, world, diags, tuple(allow))
        result.world_path = world_path
        if diags.has_errors:
            result.diagnostics = diags.sorted()
            return result
        result.world = load_world(world_path, diags, span, program_roots(path, tuple(allow)))
        if result.world is None or diags.has_errors or stop_after == "world":
            result.diagnostics = diags.sorted()
            return result
        stage = "checking"
        before = len(diags.items)
        result.typed = check(result.program, result.world, diags)
        if world_path is None:
            single = _no_world(path, diags.items[before:])
            if single is not None:
                del diags.items[before:]
                diags.items.append(single)
                result.typed = None
    except RecursionError:
        diags.error(codes.NESTED_TOO_DEEPLY, f"the input is nested too deeply ({stage})",
                    Span(source, 0, min(1, len(source.text))) if source is not None else None,
                    help="split deeply nested expressions and loops")
    except Exception as e:  # noqa: BLE001 - turned into an E999 diagnostic
        return _internal(result, diags, e, stage)
    result.diagnostics = diags.sorted()
    return result


def compile_program(path: Path, *, target: str | None = "lm", world: Path | None = None, emit_src: bool = False,
                    source: SourceFile | None = None, out_dir: Path | None = None,
                    max_iterations: int | None = None, stop_after: str = "static",
                    allow: tuple[Path, ...] = ()) -> Result:
    """Check a program, lower it to the IR, run the static checks on it and emit ``target``
    (``Result.output``); with ``target=None``, stop after the checks (``Result.ir``); with
    ``stop_after="lower"``, without the static checks. ``out_dir`` is where the output goes: the files it
    names (the world) are named relative to it (default: relative to the program)."""
    import io

    from lmobj.targets import target as load_target

    from . import ir as ir_module
    from .lowering import lower

    result = check_program(path, world=world, source=source, allow=allow)
    if not result.ok or result.typed is None:
        return result
    assert result.program is not None and result.world is not None  # checked: the typed program's
    diags = Diagnostics()
    diags.extend(result.diagnostics)
    stage = "lowering"
    try:
        result.ir = lower(result.typed, diags, max_iterations=max_iterations)
        if not diags.has_errors:
            ir_module.verify(result.ir)
        if not diags.has_errors and stop_after == "static":
            from .static_checks import check_ir

            stage = "checking the IR (reach, collisions, contacts)"
            check_ir(result.ir, result.world, diags, typed=result.typed)
        if not diags.has_errors and target is not None:
            stage = f"emitting {target}"
            out = io.StringIO()
            diags.extend(load_target(target).emit(result.ir, out, emit_src=emit_src, out_dir=out_dir))
            if not diags.has_errors:
                result.output = out.getvalue()
    except LanguageError as e:  # a user error found first here (the robot's URDF read for its kinematics)
        diags.items.append(e.diagnostic)
    except RecursionError:
        text = result.program.source
        diags.error(codes.NESTED_TOO_DEEPLY, f"the input is nested too deeply ({stage})",
                    Span(text, 0, min(1, len(text.text))) if text is not None else None,
                    help="split deeply nested expressions and loops")
    except Exception as e:  # noqa: BLE001 - turned into an E999 diagnostic
        return _internal(result, diags, e, stage)
    result.diagnostics = diags.sorted()
    return result
