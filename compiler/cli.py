"""Command line: ``lmobjc`` (the compiler) and ``lmobj`` (check, and the other tools).

Exit status (SPEC §7): 0 success (warnings allowed), 1 errors in the input (diagnostics printed),
2 usage errors, 3 run-time failure; 4 is an internal compiler error (a bug: please report it).
Human diagnostics go to standard error; ``--diagnostics-format json`` writes one JSON document to
standard output instead.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Sequence

from .diagnostics import Diagnostic, render_human, render_json
from .files import write_atomically
from .pipeline import PASSES, Result, check_program, check_world, compile_program
from .solve import METHODS

EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_RUNTIME, EXIT_INTERNAL = 0, 1, 2, 3, 4


def _version() -> str:
    try:
        return version("lmobj")
    except PackageNotFoundError:  # running from a source tree without installing
        return "0+unknown"


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's usage errors: exit 2, no traceback
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _report(results: list[tuple[Path, Result]], fmt: str, quiet: bool) -> int:
    diagnostics: list[Diagnostic] = [d for _, r in results for d in r.diagnostics]
    if fmt == "json":
        sys.stdout.write(render_json(diagnostics))
    else:
        if diagnostics:
            sys.stderr.write(render_human(diagnostics))
        errors = sum(d.is_error for d in diagnostics)
        warnings = len(diagnostics) - errors
        if not quiet:
            for path, r in results:
                if r.ok:
                    what = f"{len(r.program.instructions)} instructions" if r.program else "world"
                    world = f", world {r.world_path}" if r.program is not None and r.world_path else ""
                    print(f"ok: {path} ({what}{world})")
        if errors or warnings:
            sys.stderr.write(f"{errors} error{'s' * (errors != 1)}, {warnings} warning{'s' * (warnings != 1)}\n")
    if any(r.internal_error for _, r in results):
        return EXIT_INTERNAL
    return EXIT_OK if all(r.ok for _, r in results) else EXIT_INPUT


def _check_file(path: Path, world: Path | None, stop_after: str) -> Result:
    if path.suffix.lower() == ".lmw":
        return check_world(path)
    if stop_after == "lower":
        return compile_program(path, target=None, world=world)
    return check_program(path, world=world, stop_after=stop_after)


def lmobjc_main(argv: Sequence[str] | None = None) -> int:
    from lmobj.targets import TARGETS

    parser = _Parser(prog="lmobjc", description="Compile LM-OBJ programs (.lmo) against their world (.lmw).")
    parser.add_argument("file", type=Path, help="the program, FILE.lmo")
    parser.add_argument("-o", "--output", type=Path, metavar="OUT",
                        help="where to write the result (default: standard output); written only when the "
                             "compilation succeeds, atomically")
    parser.add_argument("--target", choices=sorted(TARGETS), default="lm",
                        help="lm (the LM program, default), ir (the IR as JSON), ir-text, history")
    parser.add_argument("--world", type=Path, metavar="W.lmw",
                        help="the world file (default: INIT-GEO's file, FILE.lmw, or the only .lmw beside FILE)")
    parser.add_argument("--check", action="store_true", help="parse and type-check only (no output)")
    parser.add_argument("--emit-src", action="store_true", help="LM: a comment with each instruction's source line")
    parser.add_argument("--stop-after", choices=PASSES, default="check", help="last pass to run (with --check)")
    parser.add_argument("--diagnostics-format", choices=("human", "json"), default="human")
    parser.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    parser.add_argument("--version", action="version", version=f"lmobjc {_version()}")
    args = parser.parse_args(argv)
    if args.check:
        return _report([(args.file, _check_file(args.file, args.world, args.stop_after))],
                       args.diagnostics_format, args.quiet)
    if args.file.suffix.lower() == ".lmw":
        parser.error("a world file is checked (--check), not compiled")
    result = compile_program(args.file, target=args.target, world=args.world, emit_src=args.emit_src)
    code = _report([(args.file, result)], args.diagnostics_format, quiet=True)
    if code != EXIT_OK or result.output is None:
        return code if code != EXIT_OK else EXIT_INPUT
    if args.output is None:
        sys.stdout.write(result.output)
        return EXIT_OK
    try:
        write_atomically(args.output, result.output)
    except OSError as e:
        sys.stderr.write(f"lmobjc: error: cannot write {args.output}: {e.strerror}\n")
        return EXIT_INPUT
    if not args.quiet and args.diagnostics_format == "human":
        sys.stderr.write(f"wrote {args.output} ({args.target})\n")
    return EXIT_OK


def lmobj_main(argv: Sequence[str] | None = None) -> int:
    parser = _Parser(prog="lmobj", description="LM-OBJ tools: check programs and worlds, solve situations, run programs in simulation.")
    parser.add_argument("--version", action="version", version=f"lmobj {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    p_check = sub.add_parser("check", help="parse and type-check programs (.lmo) and worlds (.lmw)",
                             description="Parse and type-check programs (.lmo) and worlds (.lmw).")
    p_check.add_argument("files", type=Path, nargs="+", metavar="FILE")
    p_check.add_argument("--world", type=Path, metavar="W.lmw", help="the world file of the programs")
    p_check.add_argument("--diagnostics-format", choices=("human", "json"), default="human")
    p_check.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    p_solve = sub.add_parser("solve", help="solve a situation against a world: the motion of its mover",
                             description="Solve a geometric situation against a world (SPEC §4): print the mover's "
                                         "motion, each relation's residual, the degrees of freedom left.")
    p_solve.add_argument("situation", help="e.g. '((face-F1 SUR face-B1) (face-F2 SUR face-B2))'")
    p_solve.add_argument("--world", type=Path, metavar="W.lmw", required=True)
    p_solve.add_argument("--mover", metavar="SOLID", help="the solid that moves (default: the robot's tool if "
                         "the situation names its features, else the only movable solid it names)")
    p_solve.add_argument("--solver", choices=METHODS, default="auto")
    p_solve.add_argument("--json", action="store_true", help="print JSON")
    p_solve.add_argument("--diagnostics-format", choices=("human", "json"), default="human")
    p_run = sub.add_parser("run", help="compile a program and execute it in simulation (PyBullet)",
                           description="Compile a program and execute it in PyBullet with a simulated wrist "
                                       "force/torque sensor (SPEC §6.3). Exit 3 when a primitive fails.")
    from lmobj.runtime.cli import add_arguments

    add_arguments(p_run)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    if args.command == "run":
        from lmobj.runtime.cli import run_main

        return run_main(args)
    if args.command == "solve":
        return _solve(args)
    results = [(f, _check_file(f, args.world, "check")) for f in args.files]
    return _report(results, args.diagnostics_format, args.quiet)


def _solve(args) -> int:
    import json

    from .solve_command import solve_situation

    outcome = solve_situation(args.world, args.situation, mover=args.mover, method=args.solver)
    if outcome.diagnostics:
        if args.diagnostics_format == "json" and not args.json:
            sys.stdout.write(render_json(outcome.diagnostics))
        else:
            sys.stderr.write(render_human(outcome.diagnostics))
    if outcome.internal_error:
        return EXIT_INTERNAL
    if outcome.result is not None:
        if args.json:
            sys.stdout.write(json.dumps(outcome.result, indent=2, ensure_ascii=False) + "\n")
        else:
            sys.stdout.write(outcome.text)
    return EXIT_OK if outcome.ok else EXIT_INPUT


def _entry(main) -> None:
    try:
        code = main()
    except KeyboardInterrupt:
        code = 130
    except BrokenPipeError:
        code = 0
    sys.exit(code)


if __name__ == "__main__":  # `python -m lmobj.compiler.cli` is lmobjc
    _entry(lmobjc_main)
