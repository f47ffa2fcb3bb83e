"""Command line: ``lmobjc`` (the compiler) and ``lmobj`` (check, and the other tools).

Exit status: 0 success (warnings allowed), 1 errors in the input (diagnostics printed), 2 usage errors,
3 run-time failure; 4 is an internal compiler error (a bug: please report it).

Standard output carries only what was asked for: the compiled program (LM, IR, …), ``lmobj solve``'s
answer, the ``ok:`` lines of a check. Diagnostics, human or JSON (``--diagnostics-format json``: one
JSON document), go to standard error, or to ``--diagnostics-file PATH``. ``-`` names standard input
(the program, or ``--world``) and standard output (``-o -``). Output files are checked before any work
(a missing folder, a folder, an input of the command: usage errors) and written by the rules of
:mod:`.files`.
"""

from __future__ import annotations

import argparse
import os
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Sequence

from .command import EXIT_INPUT, EXIT_INTERNAL, EXIT_OK, EXIT_USAGE, Parser, add_allow_path, entry, iterations
from .diagnostics import Diagnostic, render_human, render_json
from .files import OutputRefused, is_stdio, output_problem, write_atomically
from .pipeline import PASSES, Result, check_program, check_world, compile_program, display_name
from .solve import METHODS

DIAGNOSTICS_HELP = ("human (default): `file:line:col: error[CODE]: …` with the source line; json: one JSON "
                    "document. Either goes to standard error, or to --diagnostics-file")
DIAGNOSTICS_FILE_HELP = "write the diagnostics to PATH instead of standard error (`-`: standard output)"


def _version() -> str:
    try:
        return version("lmobj")
    except PackageNotFoundError:  # running from a source tree without installing
        return "0+unknown"


class _Usage(Exception):
    """A usage error found before any work: the message, exit 2."""


def _add_diagnostics_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--diagnostics-format", choices=("human", "json"), default="human", help=DIAGNOSTICS_HELP)
    p.add_argument("--diagnostics-file", type=Path, metavar="PATH", help=DIAGNOSTICS_FILE_HELP)


def _inputs(files: Sequence[Path], world: Path | None) -> list[tuple[str, Path | None]]:
    """The command's inputs, as outputs must not overwrite them; standard input at most once."""
    stdin = [f for f in (*files, world) if is_stdio(f)]
    if len(stdin) > 1:
        raise _Usage("standard input (`-`) can be read only once: name one file `-` at most")
    return [("program" if f.suffix.lower() != ".lmw" else "world file", f) for f in files] + [("world file", world)]


def _check_output(path: Path | None, option: str, inputs) -> None:
    if path is not None:
        problem = output_problem(path, option, inputs)
        if problem is not None:
            raise _Usage(problem)


class _Diagnostics:
    """Where the diagnostics go: standard error, or ``--diagnostics-file`` (written once, at the end)."""

    def __init__(self, path: Path | None, prog: str):
        self.path, self.prog = path, prog
        self.parts: list[str] = []

    def write(self, text: str) -> None:
        if self.path is None:
            sys.stderr.write(text)
        else:
            self.parts.append(text)

    def close(self, inputs=()) -> bool:
        """Write the file, if any: False (with a message) when it cannot be written."""
        if self.path is None:
            return True
        try:
            write_atomically(self.path, "".join(self.parts), inputs=inputs)
        except OSError as e:
            sys.stderr.write(f"{self.prog}: error: cannot write {self.path}: {e.strerror}\n")
            return False
        return True


def _report(results: list[tuple[Path, Result]], fmt: str, quiet: bool, out: _Diagnostics) -> int:
    diagnostics: list[Diagnostic] = [d for _, r in results for d in r.diagnostics]
    if fmt == "json":
        out.write(render_json(diagnostics))
    else:
        if diagnostics:
            out.write(render_human(diagnostics))
        errors = sum(d.is_error for d in diagnostics)
        warnings = len(diagnostics) - errors
        if not quiet:
            for path, r in results:
                if r.ok:
                    what = f"{len(r.program.instructions)} instructions" if r.program else "world"
                    world = (f", world {display_name(r.world_path)}"
                             if r.program is not None and r.world_path else "")
                    print(f"ok: {display_name(path)} ({what}{world})")
        if errors or warnings:
            out.write(f"{errors} error{'s' * (errors != 1)}, {warnings} warning{'s' * (warnings != 1)}\n")
    if any(r.internal_error for _, r in results):
        return EXIT_INTERNAL
    return EXIT_OK if all(r.ok for _, r in results) else EXIT_INPUT


def _check_file(path: Path, world: Path | None, stop_after: str, allow: tuple[Path, ...] = ()) -> Result:
    if path.suffix.lower() == ".lmw":
        return check_world(path, allow=allow)
    if stop_after in ("lower", "static"):  # the static checks need the IR: the lowering runs first
        return compile_program(path, target=None, world=world, stop_after=stop_after, allow=allow)
    return check_program(path, world=world, stop_after=stop_after, allow=allow)


def lmobjc_main(argv: Sequence[str] | None = None) -> int:
    from lmobj.targets import TARGETS

    parser = Parser(prog="lmobjc", description="Compile LM-OBJ programs (.lmo) against their world (.lmw). "
                     "Standard output carries only the compiled program; diagnostics go to standard error.")
    parser.add_argument("file", type=Path, help="the program, FILE.lmo (`-`: standard input; then INIT-GEO's "
                        "path is relative to the current folder)")
    parser.add_argument("-o", "--output", type=Path, metavar="OUT",
                        help="where to write the result (default, or `-`: standard output); written only when the "
                             "compilation succeeds, atomically; its folder must exist, and it must not be an input")
    parser.add_argument("--target", choices=sorted(TARGETS), default="lm",
                        help="lm (the LM program, default), ir (the IR as JSON), ir-text, history")
    parser.add_argument("--world", type=Path, metavar="W.lmw",
                        help="the world file (default: INIT-GEO's file, FILE.lmw, or the only .lmw beside FILE; "
                             "`-`: standard input)")
    parser.add_argument("--check", action="store_true", help="check only, no output: every pass of a compilation "
                        "(parse, world, check, lower, the static checks of reach, collisions and contacts) unless "
                        "--stop-after says otherwise")
    parser.add_argument("--emit-src", action="store_true", help="LM: a comment with each instruction's source line")
    parser.add_argument("--max-iterations", type=iterations, metavar="N",
                        help="a TANTQUE stops the program after N iterations (default: the world's TANTQUE-MAX, 100)")
    parser.add_argument("--stop-after", choices=PASSES, default="static",
                        help="last pass to run (with --check; default: static, all of them; check: the front end "
                             "alone, without lowering)")
    add_allow_path(parser)
    _add_diagnostics_options(parser)
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    parser.add_argument("--version", action="version", version=f"lmobjc {_version()}")
    args = parser.parse_args(argv)
    diags = _Diagnostics(args.diagnostics_file, "lmobjc")
    try:
        if not args.check and args.file.suffix.lower() == ".lmw":
            parser.error("a world file is checked (--check), not compiled")
        inputs = _inputs([args.file], args.world)
        output = None if args.check or is_stdio(args.output) else args.output
        _check_output(output, "-o", inputs)
        _check_output(args.diagnostics_file, "--diagnostics-file", inputs)
        if (output is not None and args.diagnostics_file is not None and not is_stdio(args.diagnostics_file)
                and os.path.realpath(output) == os.path.realpath(args.diagnostics_file)):
            raise _Usage(f"-o and --diagnostics-file name the same file, {output}")
    except _Usage as e:
        sys.stderr.write(f"lmobjc: error: {e}\n")
        return EXIT_USAGE
    if args.check:
        code = _report([(args.file, _check_file(args.file, args.world, args.stop_after, tuple(args.allow_path)))],
                       args.diagnostics_format, args.quiet, diags)
        return code if diags.close(inputs) else EXIT_INPUT
    # the files the output names (the world) are relative to where it goes (standard output: here)
    out_dir = output.parent if output is not None else Path.cwd()
    result = compile_program(args.file, target=args.target, world=args.world, emit_src=args.emit_src,
                             max_iterations=args.max_iterations,
                             out_dir=out_dir, allow=tuple(args.allow_path))
    inputs.append(("world file", result.world_path))
    try:
        _check_output(output, "-o", inputs)  # the world INIT-GEO names is known now
        _check_output(args.diagnostics_file, "--diagnostics-file", inputs)
    except _Usage as e:
        sys.stderr.write(f"lmobjc: error: {e}\n")
        return EXIT_USAGE
    code = _report([(args.file, result)], args.diagnostics_format, True, diags)
    if not diags.close(inputs):
        return EXIT_INPUT
    if code != EXIT_OK or result.output is None:
        return code if code != EXIT_OK else EXIT_INPUT
    if output is None:
        sys.stdout.write(result.output)
        return EXIT_OK
    try:
        write_atomically(output, result.output, inputs=inputs)
    except OutputRefused as e:
        sys.stderr.write(f"lmobjc: error: -o {e}\n")
        return EXIT_USAGE
    except OSError as e:
        sys.stderr.write(f"lmobjc: error: cannot write {output}: {e.strerror}\n")
        return EXIT_INPUT
    if not args.quiet and args.diagnostics_format == "human":
        sys.stderr.write(f"wrote {output} ({args.target})\n")
    return EXIT_OK


def lmobj_main(argv: Sequence[str] | None = None) -> int:
    parser = Parser(prog="lmobj", description="LM-OBJ tools: check programs and worlds, solve situations, run programs in simulation.")
    parser.add_argument("--version", action="version", version=f"lmobj {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    p_check = sub.add_parser("check", help="check programs (.lmo) and worlds (.lmw), as lmobjc --check does",
                             description="Check programs (.lmo) and worlds (.lmw): every pass of a compilation "
                                         "and the static checks, as lmobjc --check does; no output.")
    p_check.add_argument("files", type=Path, nargs="+", metavar="FILE", help="programs and worlds (`-`: a program "
                         "on standard input)")
    p_check.add_argument("--world", type=Path, metavar="W.lmw", help="the world file of the programs (`-`: "
                         "standard input)")
    add_allow_path(p_check)
    _add_diagnostics_options(p_check)
    p_check.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p_solve = sub.add_parser("solve", help="solve a situation against a world: the motion of its mover",
                             description="Solve a geometric situation against a world: print the mover's motion, "
                                         "each relation's residual, the degrees of freedom left. Standard output "
                                         "carries only the answer; diagnostics go to standard error.")
    p_solve.add_argument("situation", help="e.g. '((face-F1 SUR face-B1) (face-F2 SUR face-B2))'")
    p_solve.add_argument("--world", type=Path, metavar="W.lmw", required=True, help="the world file (`-`: "
                         "standard input)")
    p_solve.add_argument("--mover", metavar="SOLID", help="the solid that moves (default: the robot's tool if "
                         "the situation names its features, else the only movable solid it names)")
    p_solve.add_argument("--solver", choices=METHODS, default="auto")
    p_solve.add_argument("--json", action="store_true", help="print the answer as JSON")
    _add_diagnostics_options(p_solve)
    p_run = sub.add_parser("run", help="compile a program and execute it in simulation (PyBullet)",
                           description="Compile a program and execute it in PyBullet with a simulated wrist "
                                       "force/torque sensor. Exit 3 when a primitive fails.")
    from lmobj.runtime.cli import add_arguments

    add_arguments(p_run)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    if args.command == "run":
        from lmobj.runtime.cli import run_main

        return run_main(args)
    try:
        inputs = _inputs(args.files if args.command == "check" else [], args.world)
        _check_output(args.diagnostics_file, "--diagnostics-file", inputs)
    except _Usage as e:
        sys.stderr.write(f"lmobj {args.command}: error: {e}\n")
        return EXIT_USAGE
    diags = _Diagnostics(args.diagnostics_file, f"lmobj {args.command}")
    if args.command == "solve":
        code = _solve(args, diags)
    else:
        results = [(f, _check_file(f, args.world, "static", tuple(args.allow_path))) for f in args.files]
        code = _report(results, args.diagnostics_format, args.quiet, diags)
    return code if diags.close(inputs) else EXIT_INPUT


def _solve(args, diags: _Diagnostics) -> int:
    import json

    from .solve_command import solve_situation

    outcome = solve_situation(args.world, args.situation, mover=args.mover, method=args.solver)
    if args.diagnostics_format == "json":
        diags.write(render_json(outcome.diagnostics))
    elif outcome.diagnostics:
        diags.write(render_human(outcome.diagnostics))
    if outcome.internal_error:
        return EXIT_INTERNAL
    if outcome.result is not None:
        if args.json:
            sys.stdout.write(json.dumps(outcome.result, indent=2, ensure_ascii=False) + "\n")
        else:
            sys.stdout.write(outcome.text)
    return EXIT_OK if outcome.ok else EXIT_INPUT


if __name__ == "__main__":  # `python -m lmobj.compiler.cli` is lmobjc
    entry(lmobjc_main)
