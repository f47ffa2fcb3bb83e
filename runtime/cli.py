"""``lmobj run FILE``: execute a program in PyBullet and report (docs/runtime.md). ``FILE`` is an LM-OBJ
program (``.lmo``, compiled now), the IR a compiler wrote (``.json``) or an LM program (``.lm``): see
:mod:`.load`.

Exit status: 0 the program ran to its end; 1 errors in the input; 2 usage errors; 3 the program stopped
(the instruction's ``file:line:col`` and what failed on standard error; the report still written).
With ``--trials N`` the program runs with seeds 0…N−1 (``--jobs`` processes) and a table of outcomes
is printed; the exit status is 3 when any trial failed.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_RUNTIME, EXIT_INTERNAL = 0, 1, 2, 3, 4


def parse_uncertainty(text: str) -> tuple[float, float]:
    import argparse

    try:
        parts = [float(x) for x in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 2 or any(x < 0 or x != x or x == float("inf") for x in parts):
        raise argparse.ArgumentTypeError("expected POS_MM,ANG_DEG, two non-negative numbers (e.g. 1,1)")
    return parts[0], parts[1]


def _number(text: str, ok, what: str) -> float:
    import argparse

    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not (ok(v) and v != float("inf")):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return v


def _non_negative(text: str) -> float:
    return _number(text, lambda v: v >= 0, "a non-negative number")


def _positive(text: str) -> float:
    return _number(text, lambda v: v > 0, "a positive number")


def _displacement(text: str):
    import argparse

    name, _, rest = text.partition("=")
    try:
        d = tuple(float(x) for x in rest.split(","))
    except ValueError:
        d = ()
    if not name or len(d) != 3:
        raise argparse.ArgumentTypeError("expected SOLID=DX,DY,DZ (mm), e.g. coin=0,0,-20")
    return name, d


def _iterations(text: str) -> int:
    from lmobj.compiler.cli import _iterations as parse

    return parse(text)


def add_arguments(p) -> None:
    p.add_argument("file", type=Path, help="the program: FILE.lmo (compiled now), FILE.json (lmobjc --target ir) "
                                          "or FILE.lm (an LM program)")
    p.add_argument("--world", type=Path, metavar="W.lmw", help="the world file (as for lmobjc)")
    p.add_argument("--gui", action="store_true", help="open a PyBullet window (default: headless)")
    p.add_argument("--report", type=Path, metavar="RUN.json", help="write the run report (JSON), even on failure")
    p.add_argument("--history", type=Path, metavar="FILE", help="write the measured model-update history")
    p.add_argument("--uncertainty", type=parse_uncertainty, default=(0.0, 0.0), metavar="POS_MM,ANG_DEG",
                   help="displace the true poses of the non-robot solids from the model in all six degrees of "
                        "freedom: by up to POS_MM in any direction and ANG_DEG about any axis (default 0,0)")
    p.add_argument("--grasp-error", type=parse_uncertainty, default=(0.0, 0.0), metavar="MM,DEG",
                   help="each grasp holds the part off by up to MM in the gripper's plane and DEG about its axis "
                        "(default 0,0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the displacement and the sensor noise")
    p.add_argument("--noise", type=_non_negative, default=0.0, metavar="N",
                   help="standard deviation of the sensor noise: N on the forces, N/10 N·m on the moments "
                        "(default 0)")
    p.add_argument("--displace", type=_displacement, action="append", default=[], metavar="SOLID=DX,DY,DZ",
                   help="move a solid's true pose by (DX, DY, DZ) mm from the model (repeatable): what if the "
                        "fixture is elsewhere")
    p.add_argument("--acceleration", type=_positive, default=None, metavar="RAD_S2",
                   help="joint acceleration limit of transfers, rad/s² (m/s² for prismatic joints), scaled by "
                        "the move's speed like the URDF's velocity limits (default 4)")
    p.add_argument("--max-iterations", type=_iterations, metavar="N",
                   help="FILE.lmo: a TANTQUE stops the program after N iterations (default: the world's "
                        "TANTQUE-MAX, 100); a compiled FILE.json or FILE.lm has its own")
    p.add_argument("--trials", type=int, metavar="N", help="run seeds 0…N−1 and print a success table")
    p.add_argument("--jobs", type=int, default=1, metavar="J", help="processes for --trials (default 1)")
    p.add_argument("--model-dir", type=Path, metavar="DIR",
                   help="where SAUVEGARDE-BASE writes model files (default: the program's folder)")
    p.add_argument("--rerun", type=Path, metavar="OUT.rrd",
                   help="record the run for the Rerun viewer (open it with `rerun OUT.rrd`)")
    p.add_argument("--spawn", action="store_true", help="stream the run to a live Rerun viewer, when one can start")
    p.add_argument("--diagnostics-format", choices=("human", "json"), default="human")


def _load(args):
    """The program to run, loaded (compiled, read back or checked), or None and the exit status."""
    from lmobj.compiler.diagnostics import render_human, render_json

    from .load import load

    loaded = load(args.file, args.world, max_iterations=args.max_iterations)
    if loaded.diagnostics:
        if args.diagnostics_format == "json":
            sys.stdout.write(render_json(loaded.diagnostics))
        else:
            sys.stderr.write(render_human(loaded.diagnostics))
    if loaded.error is not None:
        sys.stderr.write(f"lmobj run: error: {loaded.error}\n")
        return None, EXIT_INPUT
    if not loaded.ok:
        return None, (EXIT_INTERNAL if loaded.internal_error else EXIT_INPUT)
    return loaded, EXIT_OK


def _one(args, loaded, seed: int):
    from .executor import Options, format_history
    from .run import execute_loaded

    options = Options(uncertainty=args.uncertainty, seed=seed, noise=args.noise, gui=args.gui,
                      displace=tuple(args.displace), grasp_error=args.grasp_error)
    if args.acceleration is not None:
        options.acceleration = args.acceleration
    model_dir = args.model_dir if args.model_dir is not None else args.file.parent
    recorder = None
    if args.rerun is not None or args.spawn:  # rerun is imported only when a recording is asked for
        from .record import Recorder

        recorder = Recorder(loaded.name, loaded.world, path=args.rerun, spawn=args.spawn)
    report = execute_loaded(loaded, options, model_dir=model_dir, recorder=recorder)
    if args.report is not None:
        from lmobj.compiler.files import write_atomically

        write_atomically(args.report, json.dumps(report.to_json(with_trace=True), indent=1) + "\n")
    if args.history is not None:
        from lmobj.compiler.files import write_atomically

        write_atomically(args.history, format_history(report.history))
    return report


def _describe_failure(report) -> str:
    f = report.failure
    where = f"{f['file']}:{f['line']}:{f['column']}" if f.get("line") else str(f.get("file") or "")
    source = f" (source line {f['source_line']})" if f.get("source_line") is not None else ""
    if f.get("instr") == "ECHEC":  # an LM program stopped itself: its message says what failed
        return f"{where}: error: {f['message']}{source}"
    return f"{where}: error: {f['instr']} failed{source}: {f['message']}"


def _error(e: Exception) -> int:
    from .executor import OptionError

    if isinstance(e, OptionError):
        sys.stderr.write(f"lmobj run: error: {e}\n")
        return EXIT_USAGE
    if isinstance(e, OSError):
        sys.stderr.write(f"lmobj run: error: {e}\n")
        return EXIT_INPUT
    import traceback

    sys.stderr.write("lmobj run: internal error (a bug in lmobj; please report it with the program and this "
                     f"message): {type(e).__name__}: {e}\n")
    sys.stderr.write("".join(traceback.format_exception(e)[-3:]))
    return EXIT_INTERNAL


def _check_paths(args) -> str | None:
    """What is wrong with the command's files, before anything runs (None: nothing)."""
    from .load import kind_of

    if args.file.suffix.lower() == ".lmw":
        return f"{args.file} is a world file: run a program (.lmo, .json or .lm) with it (--world)"
    if args.max_iterations is not None and kind_of(args.file) != "lmo":
        return "--max-iterations applies to an LM-OBJ program (.lmo): a compiled program carries its own bound"
    if kind_of(args.file) is None:
        return f"{args.file}: lmobj run takes an LM-OBJ program (.lmo), an IR file (.json) or an LM program (.lm)"
    for option, path in (("--report", args.report), ("--history", args.history), ("--rerun", args.rerun),
                         ("--model-dir", args.model_dir)):
        if path is None:
            continue
        folder = path if option == "--model-dir" else (path.parent if str(path.parent) else Path("."))
        if not folder.is_dir():
            return f"{option} {path}: folder {folder} does not exist"
        if option != "--model-dir" and path.is_dir():
            return f"{option} {path} is a folder"
    return None


def run_main(args) -> int:
    problem = _check_paths(args)
    if problem is not None:
        sys.stderr.write(f"lmobj run: error: {problem}\n")
        return EXIT_USAGE
    if args.trials is not None:
        if args.trials < 1 or args.jobs < 1:
            sys.stderr.write("lmobj run: error: --trials and --jobs must be at least 1\n")
            return EXIT_USAGE
        return _trials(args)
    loaded, code = _load(args)
    if loaded is None:
        return code
    try:
        report = _one(args, loaded, args.seed)
    except Exception as e:  # noqa: BLE001 - options, files, or a bug: a message, never a traceback
        return _error(e)
    if report.status != "ok":
        sys.stderr.write(_describe_failure(report) + "\n")
        return EXIT_RUNTIME
    rtf = report.sim_time_s / report.wall_time_s if report.wall_time_s > 0 else float("inf")
    print(f"ok: {args.file} ran to its end: {len(report.instructions)} instructions, "
          f"{report.sim_time_s:.2f} s simulated in {report.wall_time_s:.2f} s ({rtf:.1f}x real time)")
    for name, pose in sorted(report.true_final.items()):
        pos = ", ".join(f"{v:.2f}" for v in pose["position"])
        print(f"  {name}: ({pos}) mm")
    return EXIT_OK


_compiled: dict = {}  # per process: the program loaded once for all its trials


def _trial(payload):
    """(seed, status, failure message, failure line) of one seeded run."""
    args, seed = payload
    key = (args.file, args.world)
    if key not in _compiled:
        from .load import load

        _compiled[key] = load(args.file, args.world, max_iterations=args.max_iterations)
    report = _one(args, _compiled[key], seed)
    failure = report.failure or {}
    return seed, report.status, failure.get("message"), failure.get("line")


def _trials(args) -> int:
    loaded, code = _load(args)
    if loaded is None:
        return code
    args.report = args.history = args.rerun = None  # one file per trial would overwrite itself
    args.spawn = False
    _compiled[(args.file, args.world)] = loaded
    seeds = list(range(args.trials))
    rows = []
    try:
        if args.jobs > 1:
            from concurrent.futures import ProcessPoolExecutor

            with ProcessPoolExecutor(max_workers=args.jobs) as pool:
                for i, row in enumerate(pool.map(_trial, [(args, s) for s in seeds])):
                    rows.append(row)
                    _progress(i + 1, len(seeds))
        else:
            for i, s in enumerate(seeds):
                rows.append(_trial((args, s)))
                _progress(i + 1, len(seeds))
    except Exception as e:  # noqa: BLE001 - options, files, or a bug: a message, never a traceback
        return _error(e)
    if sys.stderr.isatty():
        sys.stderr.write("\n")
    ok = sum(r[1] == "ok" for r in rows)
    print(f"{args.file}: uncertainty {args.uncertainty[0]:g} mm, {args.uncertainty[1]:g}°")
    print("| seed | outcome | line | failure |")
    print("|---:|---|---:|---|")
    for seed, status, msg, line in rows:
        print(f"| {seed} | {status} | {line or ''} | {msg or ''} |")
    print(f"success: {ok}/{len(rows)} ({100.0 * ok / len(rows):.1f} %)")
    return EXIT_OK if ok == len(rows) else EXIT_RUNTIME


def _progress(done: int, total: int) -> None:
    """A progress bar on a terminal; a line per tenth of the trials otherwise."""
    if sys.stderr.isatty():
        filled = 30 * done // total
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} trials")
        sys.stderr.flush()
    elif done == total or done % max(1, total // 10) == 0:
        sys.stderr.write(f"trials: {done}/{total}\n")
