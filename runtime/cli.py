"""``lmobj run FILE``: execute a program in PyBullet and report (docs/runtime.md). ``FILE`` is an LM-OBJ
program (``.lmo``, compiled now; ``-``: read from standard input), the IR a compiler wrote (``.json``)
or an LM program (``.lm``): see :mod:`.load`.

Standard output carries only the run's summary (:mod:`.summary`), or the one output named ``-``
(``--report -``). Diagnostics go to standard error, as text or one JSON document
(``--diagnostics-format json``), or to ``--diagnostics-file``. Output files are checked before any work
by the rules of :mod:`lmobj.compiler.files` (a missing folder, a folder, an input of the command, two
outputs on one file: usage errors) and written by them.

Exit status: 0 the program ran to its end; 1 errors in the input; 2 usage errors; 3 the program stopped
(the instruction's ``file:line:col`` and what failed on standard error; the report still written);
4 an internal error. With ``--trials N`` the program runs with seeds S…S+N−1 (``--seed S``, ``--jobs``
processes) and the exit status is 3 when any trial failed; ``--sweep`` runs them at each uncertainty
level and exits 0 once its table and plot are written (failures are what it measures): see
:mod:`.campaign`. Interrupted — Ctrl-C (SIGINT) or SIGTERM —, it exits 130 or 143 with a line on standard
error, after writing what it knows (:func:`_one`, :func:`_interrupted_campaign`; docs/runtime.md).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from lmobj.compiler.command import EXIT_INPUT, EXIT_INTERNAL, EXIT_OK, EXIT_RUNTIME, EXIT_USAGE, iterations


def parse_uncertainty(text: str) -> tuple[float, float]:
    import argparse

    try:
        parts = [float(x) for x in text.split(",")]
    except ValueError:
        parts = []
    if len(parts) != 2 or any(not 0 <= x <= hi for x, hi in zip(parts, (MAX_OFFSET_MM, 180.0))):
        raise argparse.ArgumentTypeError(f"expected POS_MM,ANG_DEG, two non-negative numbers, at most "
                                         f"{MAX_OFFSET_MM:g} mm and 180 degrees (e.g. 1,1)")
    return parts[0], parts[1]


# the ranges of the run's options (docs/runtime.md): beyond them a run means nothing, or never ends, or
# cannot be held in memory
MAX_OFFSET_MM = 10_000.0  # --uncertainty, --grasp-error, --displace: 10 m, the size of any cell
MAX_NOISE_N = 1_000.0  # --noise
ACCELERATION_RANGE = (1e-2, 1e4)  # --acceleration, rad/s²: below, a transfer takes hours
MAX_TRIALS = 100_000  # --trials
MAX_JOBS = 256  # --jobs
MAX_HOLD_S = 86_400.0  # --gui-hold


def _number(text: str, ok, what: str) -> float:
    import argparse

    try:
        v = float(text)
    except ValueError:
        v = float("nan")
    if not (ok(v) and v != float("inf")):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return v


def _noise(text: str) -> float:
    return _number(text, lambda v: 0 <= v <= MAX_NOISE_N, f"a number of newtons from 0 to {MAX_NOISE_N:g}")


def _hold(text: str) -> float:
    return _number(text, lambda v: 0 <= v <= MAX_HOLD_S, f"a number of seconds from 0 to {MAX_HOLD_S:g}")


def _acceleration(text: str) -> float:
    lo, hi = ACCELERATION_RANGE
    return _number(text, lambda v: lo <= v <= hi, f"an acceleration from {lo:g} to {hi:g} rad/s²")


def _whole(text: str, hi: int, what: str) -> int:
    import argparse

    try:
        v = int(text)
    except ValueError:
        v = 0
    if not 1 <= v <= hi:
        raise argparse.ArgumentTypeError(f"expected a whole number of {what}, at least 1 and at most {hi}, "
                                         f"got {text!r}")
    return v


def _trials(text: str) -> int:
    return _whole(text, MAX_TRIALS, "trials")


def _jobs(text: str) -> int:
    return _whole(text, MAX_JOBS, "processes")


def _seed(text: str) -> int:
    import argparse

    try:
        v = int(text)
    except ValueError:
        v = -1
    if not 0 <= v < 2 ** 63:
        raise argparse.ArgumentTypeError(f"expected a whole number from 0, got {text!r}")
    return v


def _levels(text: str):
    from .campaign import parse_levels

    return parse_levels(text)


def _displacement(text: str):
    import argparse

    name, _, rest = text.partition("=")
    try:
        d = tuple(float(x) for x in rest.split(","))
    except ValueError:
        d = ()
    if not name or len(d) != 3 or any(not abs(x) <= MAX_OFFSET_MM for x in d):
        raise argparse.ArgumentTypeError(f"expected SOLID=DX,DY,DZ (mm, each at most {MAX_OFFSET_MM:g} in "
                                         "magnitude), e.g. coin=0,0,-20")
    return name, d


def add_arguments(p) -> None:
    p.add_argument("file", type=Path, help="the program: FILE.lmo (compiled now; `-`: from standard input), "
                                          "FILE.json (lmobjc --target ir) or FILE.lm (an LM program)")
    p.add_argument("--world", type=Path, metavar="W.lmw", help="the world file (as for lmobjc; `-`: standard input)")
    p.add_argument("--report", type=Path, metavar="RUN.json",
                   help="write the run report (JSON), even on failure; with --trials or --sweep, the campaign's "
                        "report (one JSON document); `-`: standard output, instead of the summary")
    p.add_argument("--history", type=Path, metavar="FILE", help="write the measured model-update history")
    p.add_argument("--uncertainty", type=parse_uncertainty, default=None, metavar="POS_MM,ANG_DEG",
                   help="displace the true poses of the non-robot solids from the model in all six degrees of "
                        "freedom: by up to POS_MM in any direction and ANG_DEG about any axis (default 0,0)")
    p.add_argument("--grasp-error", type=parse_uncertainty, default=(0.0, 0.0), metavar="MM,DEG",
                   help="each grasp holds the part off by up to MM in the gripper's plane and DEG about its axis "
                        "(default 0,0)")
    p.add_argument("--seed", type=_seed, default=0, metavar="S",
                   help="seed of the displacement and the sensor noise (default 0); with --trials N, the first "
                        "of the seeds S…S+N−1")
    p.add_argument("--noise", type=_noise, default=0.0, metavar="N",
                   help="standard deviation of the sensor noise: N newtons on the forces, N/10 N·m on the "
                        "moments (default 0)")
    p.add_argument("--displace", type=_displacement, action="append", default=[], metavar="SOLID=DX,DY,DZ",
                   help="move a solid's true pose by (DX, DY, DZ) mm from the model (repeatable): what if the "
                        "fixture is elsewhere")
    p.add_argument("--acceleration", type=_acceleration, default=None, metavar="RAD_S2",
                   help="joint acceleration limit of transfers, rad/s² (m/s² for prismatic joints), scaled by "
                        "the move's speed like the URDF's velocity limits (default 4)")
    p.add_argument("--max-iterations", type=iterations, metavar="N",
                   help="FILE.lmo: a TANTQUE stops the program after N iterations (default: the world's "
                        "TANTQUE-MAX, 100); a compiled FILE.json or FILE.lm has its own")
    p.add_argument("--trials", type=_trials, metavar="N",
                   help="run N trials, seeds S…S+N−1 (--seed S), and print a table of outcomes with the success "
                        "rate and its 95 %% Wilson interval")
    p.add_argument("--jobs", type=_jobs, default=None, metavar="J",
                   help="processes for --trials or --sweep (default 1)")
    p.add_argument("--sweep", type=_levels, metavar="LIST",
                   help="uncertainty levels, mm and degrees together (e.g. 0,0.5,1,2): --trials N at each, then "
                        "the success-rate table (JSON, Markdown) and plot (PNG) in the report folder")
    p.add_argument("--report-dir", type=Path, metavar="DIR",
                   help="where --sweep writes sweep.json, sweep.md and sweep.png (default: --report's folder)")
    p.add_argument("--rerun-failures", type=Path, metavar="DIR",
                   help="with --trials or --sweep: record each failed trial (run again with a recorder) into "
                        "DIR/PROGRAM-seedS.rrd")
    from lmobj.compiler.command import add_allow_path

    add_allow_path(p)
    p.add_argument("--model-dir", type=Path, metavar="DIR",
                   help="where SAUVEGARDE-BASE writes model files (default: the program's folder)")
    p.add_argument("--gui", action="store_true",
                   help="open a PyBullet window looking at the work area (default: headless); it stays open at "
                        "the end until it is closed")
    p.add_argument("--gui-hold", type=_hold, default=None, metavar="SECONDS",
                   help="with --gui: close the window SECONDS after the end (0: at once)")
    p.add_argument("--rerun", type=Path, metavar="OUT.rrd",
                   help="record the run for the Rerun viewer (open it with `rerun OUT.rrd`)")
    p.add_argument("--spawn", action="store_true", help="stream the run to a live Rerun viewer, when one can start")
    p.add_argument("--diagnostics-format", choices=("human", "json"), default="human",
                   help="human (default): `file:line:col: error[CODE]: …`; json: one JSON document. Either goes "
                        "to standard error, or to --diagnostics-file")
    p.add_argument("--diagnostics-file", type=Path, metavar="PATH",
                   help="write the diagnostics to PATH instead of standard error (`-`: standard output)")


class _Usage(Exception):
    pass


def _campaign_mode(args) -> bool:
    return args.trials is not None or args.sweep is not None


def _check_options(args) -> None:
    """Options that do not go together (never silently dropped)."""
    from lmobj.compiler.files import is_stdio

    campaign = _campaign_mode(args)
    if campaign:
        for option, given in (("--history", args.history is not None), ("--rerun", args.rerun is not None),
                              ("--spawn", args.spawn), ("--gui", args.gui)):
            if given:
                raise _Usage(f"{option} is for one run; it cannot be used with --trials or --sweep (record the "
                             "failed trials with --rerun-failures DIR)")
    else:
        for option, given in (("--jobs", args.jobs is not None), ("--rerun-failures", args.rerun_failures is not None)):
            if given:
                raise _Usage(f"{option} is for campaigns: give --trials N (or --sweep LIST with --trials N)")
    if args.sweep is not None:
        if args.trials is None:
            raise _Usage("--sweep needs --trials N: the number of trials at each level")
        if args.uncertainty is not None:
            raise _Usage("--sweep sets the uncertainty of each level: leave out --uncertainty")
        if args.report_dir is None and (args.report is None or is_stdio(args.report)):
            raise _Usage("--sweep writes its table and plot into a folder: give --report-dir DIR, or --report FILE "
                         "(the folder is then FILE's)")
    elif args.report_dir is not None:
        raise _Usage("--report-dir is where --sweep writes its table and plot: give --sweep LIST")
    if args.gui_hold is not None and not args.gui:
        raise _Usage("--gui-hold is for the --gui window: give --gui")
    if args.rerun is not None and is_stdio(args.rerun):
        raise _Usage("--rerun writes a recording to a file: name one (`-` is not one)")
    for option, path in (("--report-dir", args.report_dir), ("--rerun-failures", args.rerun_failures)):
        if path is not None and is_stdio(path):
            raise _Usage(f"{option} is a folder: name one (`-` is not one)")
    if is_stdio(args.file) and args.world is not None and is_stdio(args.world):
        raise _Usage("standard input (`-`) can be read only once: name one file `-` at most")


def _outputs(args) -> list[tuple[str, Path]]:
    return [(option, path) for option, path in (("--report", args.report), ("--history", args.history),
                                                ("--rerun", args.rerun), ("--diagnostics-file", args.diagnostics_file))
            if path is not None]


def _sweep_folder(args) -> Path | None:
    if args.sweep is None:
        return None
    if args.report_dir is not None:
        return args.report_dir
    return args.report.parent if str(args.report.parent) else Path(".")


def _folder_problem(path: Path, option: str) -> str | None:
    """A folder output: it is a folder, or it can be made in an existing one."""
    if path.exists() and not path.is_dir():
        return f"{option} {path} is not a folder"
    if not path.exists() and not (path.parent if str(path.parent) else Path(".")).is_dir():
        return f"{option} {path}: folder {path.parent} does not exist"
    return None


def _check_paths(args, world_path: Path | None = None) -> None:
    """What is wrong with the command's files, before anything runs (raises :class:`_Usage`)."""
    from lmobj.compiler.files import is_stdio, output_problem

    from .load import kind_of

    if args.file.suffix.lower() == ".lmw":
        raise _Usage(f"{args.file} is a world file: run a program (.lmo, .json or .lm) with it (--world)")
    if args.max_iterations is not None and kind_of(args.file) != "lmo":
        raise _Usage("--max-iterations applies to an LM-OBJ program (.lmo): a compiled program carries its own bound")
    if kind_of(args.file) is None:
        raise _Usage(f"{args.file}: lmobj run takes an LM-OBJ program (.lmo, or `-` for standard input), an IR file "
                     "(.json) or an LM program (.lm)")
    inputs = [("program", args.file), ("world file", args.world), ("world file", world_path)]
    outputs = _outputs(args)
    for option, path in outputs:
        problem = output_problem(path, option, inputs)
        if problem is not None:
            raise _Usage(problem)
    stdout = [option for option, path in outputs if is_stdio(path)]
    if len(stdout) > 1:
        raise _Usage(f"{' and '.join(stdout)} both name standard output (`-`): one at most")
    files = [(option, os.path.realpath(path)) for option, path in outputs if not is_stdio(path)]
    folder = _sweep_folder(args)
    if folder is not None:
        if args.report_dir is not None:
            problem = _folder_problem(args.report_dir, "--report-dir")
            if problem is not None:
                raise _Usage(problem)
        from .campaign import sweep_files

        for kind, path in sweep_files(folder).items():
            problem = output_problem(path, "--report-dir" if args.report_dir is not None else "--report", inputs)
            if problem is not None and "does not exist" not in problem:
                raise _Usage(problem)
            files.append((f"the sweep's {kind} file", os.path.realpath(path)))
    if args.rerun_failures is not None:
        problem = _folder_problem(args.rerun_failures, "--rerun-failures")
        if problem is not None:
            raise _Usage(problem)
    for i, (a, pa) in enumerate(files):
        for b, pb in files[i + 1:]:
            if pa == pb:
                raise _Usage(f"{a} and {b} name the same file, {pa}")
    if args.model_dir is not None and not args.model_dir.is_dir():
        raise _Usage(f"--model-dir {args.model_dir}: folder {args.model_dir} does not exist")


class _Diagnostics:
    """Where the diagnostics go: standard error, or ``--diagnostics-file`` (written once loaded)."""

    def __init__(self, args):
        self.path, self.fmt = args.diagnostics_file, args.diagnostics_format

    def emit(self, diagnostics, inputs) -> bool:
        from lmobj.compiler.diagnostics import render_human, render_json

        text = render_json(diagnostics) if self.fmt == "json" else render_human(diagnostics) if diagnostics else ""
        if self.path is None:
            sys.stderr.write(text)
            return True
        from lmobj.compiler.files import write_atomically

        try:
            write_atomically(self.path, text, inputs=inputs)
        except OSError as e:
            sys.stderr.write(f"lmobj run: error: cannot write {self.path}: {e.strerror or e}\n")
            return False
        return True


def _load(args):
    """The program to run, loaded (compiled, read back or checked), or None and the exit status."""
    from .load import load

    loaded = load(args.file, args.world, max_iterations=args.max_iterations, allow=tuple(args.allow_path))
    inputs = [("program", args.file), ("world file", args.world), ("world file", loaded.world_path)]
    if not _Diagnostics(args).emit(loaded.diagnostics, inputs):
        return None, EXIT_INPUT
    if loaded.error is not None:
        sys.stderr.write(f"lmobj run: error: {loaded.error}\n")
        return None, EXIT_INPUT
    if not loaded.ok:
        return None, (EXIT_INTERNAL if loaded.internal_error else EXIT_INPUT)
    return loaded, EXIT_OK


def _options(args, seed: int, uncertainty):
    from .executor import Options

    options = Options(uncertainty=uncertainty, seed=seed, noise=args.noise, gui=args.gui,
                      displace=tuple(args.displace), grasp_error=args.grasp_error)
    if args.acceleration is not None:
        options.acceleration = args.acceleration
    return options


def _model_dir(args) -> Path:
    return args.model_dir if args.model_dir is not None else (args.file.parent if str(args.file) != "-" else Path("."))


def _write(path: Path, text: str, inputs) -> None:
    from lmobj.compiler.files import write_atomically

    write_atomically(path, text, inputs=inputs)


def _one(args, loaded):
    """Run the program once and write its outputs. Interrupted (SIGINT, SIGTERM: a KeyboardInterrupt),
    the outputs are written all the same with what is known — the report's status ``interrupted`` —,
    the recording closed (whole or absent), and the interruption raised again, its ``where`` said."""
    from .executor import Report, format_history
    from .run import execute_loaded

    options = _options(args, args.seed, args.uncertainty or (0.0, 0.0))
    recorder = camera = None
    features = None
    interruption = None
    try:
        if args.rerun is not None or args.spawn or args.gui:
            from .view import program_features

            features = program_features(loaded)
        if args.rerun is not None or args.spawn:  # rerun is imported only when a recording is asked for
            from .record import Recorder

            recorder = Recorder(loaded.name, loaded.world, path=args.rerun, spawn=args.spawn, features=features)
        if args.gui:
            from .view import camera_for

            camera = camera_for(loaded.world, features)
        report = execute_loaded(loaded, options, model_dir=_model_dir(args), recorder=recorder, camera=camera,
                                gui_hold=args.gui_hold)
    except KeyboardInterrupt as e:
        from .controller import signal_name

        interruption = e
        report = getattr(e, "report", None)
        if report is None:  # stopped before the run began, or as it ended: nothing of it is known
            report = Report(loaded.name, status="interrupted", interrupted={"signal": signal_name(e)})
        report.input = loaded.kind
    finally:
        recording_error = None
        if recorder is not None:  # a recording that could not be written: the report and the history
            try:                  # are written all the same, then the error is reported
                recorder.close()
            except OSError:
                pass
            recording_error = recorder.error
    inputs = [("program", args.file), ("world file", args.world), ("world file", loaded.world_path)]
    try:
        if args.report is not None:
            _write(args.report, json.dumps(report.to_json(with_trace=True), indent=1) + "\n", inputs)
        if args.history is not None:
            _write(args.history, format_history(report.history), inputs)
    except OSError as e:
        if interruption is None and recording_error is None:
            raise
        sys.stderr.write(f"lmobj run: error: {e}\n")
    if recording_error is not None:
        if interruption is None:
            raise recording_error
        sys.stderr.write(f"lmobj run: error: {recording_error}\n")
    if interruption is not None:
        interruption.where = _where_interrupted(report)
        raise interruption
    return report


def _where_interrupted(report) -> str:
    """`` at FILE:LINE:COL (INSTR), after N instructions`` (or `` before the first instruction``): what an
    interrupted run's report says."""
    i = report.interrupted or {}
    done = sum(r.outcome != "interrupted" for r in report.instructions)
    if i.get("line") is None and not report.instructions:
        return " before the first instruction"
    where = ""
    if i.get("line") is not None:
        where = f" at {i.get('file') or ''}:{i['line']}:{i['column']}" + (f" ({i['instr']})" if i.get("instr") else "")
    return f"{where}, after {done} instruction{'s' * (done != 1)}"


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


def _summary_on_stdout(args) -> bool:
    from lmobj.compiler.files import is_stdio

    return not any(is_stdio(path) for _, path in _outputs(args))


def run_main(args) -> int:
    """``lmobj run``: its exit status. SIGINT (Ctrl-C) and SIGTERM stop it (:func:`interruptible`): what
    is known is written (:func:`_one`, :func:`_campaign`), a line says so, and the status is 130 or 143."""
    from lmobj.compiler.command import exit_status, interruptible, signal_of

    with interruptible():
        try:
            return _run_main(args)
        except KeyboardInterrupt as e:
            import signal

            sys.stderr.write(f"lmobj run: interrupted ({signal.Signals(signal_of(e)).name})"
                             f"{getattr(e, 'where', '')}\n")
            return exit_status(e)


def _run_main(args) -> int:
    try:
        _check_options(args)
        _check_paths(args)
    except _Usage as e:
        sys.stderr.write(f"lmobj run: error: {e}\n")
        return EXIT_USAGE
    loaded, code = _load(args)
    if loaded is None:
        return code
    try:
        _check_paths(args, loaded.world_path)  # the world the program names is known now
        _check_world_options(args, loaded)
    except _Usage as e:
        sys.stderr.write(f"lmobj run: error: {e}\n")
        return EXIT_USAGE
    if _campaign_mode(args):
        return _campaign(args, loaded)
    try:
        report = _one(args, loaded)
    except Exception as e:  # noqa: BLE001 - options, files, or a bug: a message, never a traceback
        return _error(e)
    if _summary_on_stdout(args):
        from .summary import format_summary, targets_of
        from lmobj.compiler.pipeline import display_name

        sys.stdout.write(format_summary(display_name(args.file), report, targets_of(loaded)))
        sys.stdout.flush()
    if report.status != "ok":
        sys.stderr.write(_describe_failure(report) + "\n")
        return EXIT_RUNTIME
    return EXIT_OK


def _check_world_options(args, loaded) -> None:
    """``--displace`` names solids of the world: checked once, before any trial."""
    tool = loaded.world.robot.tool
    names = {s.name for s in loaded.world.solids if s is not tool}
    for name, _ in args.displace:
        if name not in names:
            raise _Usage(f"no solid `{name}` to displace (solids: {', '.join(sorted(names))})")


def _campaign(args, loaded) -> int:
    import time

    from lmobj.compiler.pipeline import display_name

    from . import campaign as C

    levels = args.sweep if args.sweep is not None else [args.uncertainty or (0.0, 0.0)]
    if args.rerun_failures is not None and not args.rerun_failures.exists():
        try:
            args.rerun_failures.mkdir()
        except OSError as e:
            sys.stderr.write(f"lmobj run: error: cannot make {args.rerun_failures}: {e.strerror}\n")
            return EXIT_INPUT
    settings = C.Settings(noise=args.noise, displace=tuple(args.displace), acceleration=args.acceleration,
                          grasp_error=tuple(args.grasp_error),
                          model_dir=_model_dir(args), record_dir=args.rerun_failures)
    seeds = list(range(args.seed, args.seed + args.trials))
    jobs = [C.Job(i * len(seeds) + k, tuple(level), seed)
            for i, level in enumerate(levels) for k, seed in enumerate(seeds)]
    n_jobs = args.jobs or 1
    c = C.Campaign(program=loaded.name, file=display_name(args.file), input=loaded.kind, seed=args.seed,
                   trials=args.trials, settings=settings, jobs=n_jobs, levels=[tuple(x) for x in levels])
    started = time.perf_counter()
    progress = None
    finished: dict = {}  # index -> entry, as the trials end
    inputs = [("program", args.file), ("world file", args.world), ("world file", loaded.world_path)]
    try:
        progress = C.Progress(len(jobs), desc=loaded.name)
        entries = C.run_jobs(loaded, settings, jobs, n_jobs, progress, sweep=args.sweep is not None,
                             entries=finished)
    except KeyboardInterrupt as e:  # SIGINT, SIGTERM: the workers are stopped; the trials that ended are kept
        if progress is not None:
            progress.close()
            progress = None
        _interrupted_campaign(args, c, [finished[j.index] for j in jobs if j.index in finished], len(jobs),
                              time.perf_counter() - started, inputs, e)
        raise
    except C.UsageProblem as e:
        sys.stderr.write(f"lmobj run: error: {e}\n")
        return EXIT_USAGE
    except Exception as e:  # noqa: BLE001 - a bug: a message, never a traceback
        return _error(e)
    finally:
        if progress is not None:
            progress.close()
    wall = time.perf_counter() - started
    sweep = args.sweep is not None
    try:
        if sweep:
            rows = C.sweep_table(c, entries)
            folder = _sweep_folder(args)
            assert folder is not None  # a sweep's
            if not folder.exists():
                folder.mkdir()
            files = C.sweep_files(folder)
            _write(files["json"], json.dumps(C.table_json(c, rows), indent=1) + "\n", inputs)
            _write(files["md"], C.sweep_markdown(c, rows), inputs)
            from lmobj.compiler.files import write_atomically

            write_atomically(files["png"], C.sweep_plot(c, rows), inputs=inputs)
            report = C.sweep_report(c, entries, wall)
        else:
            report = C.campaign_report(c, entries, wall)
        if args.report is not None:
            _write(args.report, json.dumps(report, indent=1) + "\n", inputs)
    except Exception as e:  # noqa: BLE001 - files, or a bug: a message, never a traceback
        return _error(e)
    if _summary_on_stdout(args):
        if sweep:
            text = C.sweep_markdown(c, rows) + f"\nwrote {files['json']}, {files['md']} and {files['png']}\n"
        else:
            text = C.trials_markdown(c, entries)
        recorded = [e["recording"] for e in entries if e.get("recording")]
        if recorded:
            text += f"recorded {len(recorded)} failed trial{'s' * (len(recorded) != 1)} in {args.rerun_failures}\n"
        sys.stdout.write(text)
        sys.stdout.flush()
    for entry in entries:
        if entry.get("recording_error"):
            sys.stderr.write(f"lmobj run: error: trial {entry['index']}: {entry['recording_error']}\n")
    if any(e["outcome"] == "error" for e in entries):
        sys.stderr.write("lmobj run: internal error in "
                         f"{sum(e['outcome'] == 'error' for e in entries)} trial(s) (a bug in lmobj; please report "
                         "it with the program): see the report's failures\n")
        return EXIT_INTERNAL
    if sweep:
        return EXIT_OK
    return EXIT_OK if all(e["outcome"] == "ok" for e in entries) else EXIT_RUNTIME


def _interrupted_campaign(args, c, entries: list[dict], total: int, wall: float, inputs, e: KeyboardInterrupt) -> None:
    """An interrupted campaign's report (``--report``): the trials that ended, ``status``
    ``interrupted``; the sweep's table and plot are not written. ``e.where`` says how far it went."""
    from . import campaign as C
    from .controller import signal_name

    # any KeyboardInterrupt (a plain one from Ctrl-C too) takes the attribute; the handler reads it with getattr
    e.where = f" after {len(entries)} of {total} trials"  # type: ignore[attr-defined]
    if args.report is None:
        return
    report = (C.sweep_report if args.sweep is not None else C.campaign_report)(c, entries, wall)
    report = {"format": report["format"], "status": "interrupted",
              "interrupted": {"signal": signal_name(e), "trials_done": len(entries), "trials_planned": total},
              **report}
    try:
        _write(args.report, json.dumps(report, indent=1) + "\n", inputs)
    except OSError as err:
        sys.stderr.write(f"lmobj run: error: {err}\n")
