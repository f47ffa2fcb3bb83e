"""Running a program in a fresh PyBullet client (DIRECT, or GUI): ``execute`` for the IR (compiled now
or read from a file), ``execute_lm`` for an LM program, ``execute_loaded`` for either (:mod:`.load`)."""

from __future__ import annotations

from pathlib import Path

from .executor import Executor, Options, Report


def connect(gui: bool = False) -> int:
    """A new PyBullet physics client: DIRECT (headless), or GUI (a window; needs a display)."""
    import os
    import sys

    import pybullet as p

    from .executor import OptionError

    if gui and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise OptionError("--gui needs a display (DISPLAY is not set); run headless without it")
    client = p.connect(p.GUI if gui else p.DIRECT)
    if client < 0:
        raise OptionError("PyBullet could not open a window for --gui")
    return client


def execute(program, world, options: Options, *, model_dir: Path | None = None, recorder=None) -> Report:
    """Run a lowered program in a new PyBullet client; the client is closed afterwards."""
    import pybullet as p

    client = connect(options.gui)
    try:
        ex = Executor(program, world, client, options, model_dir=model_dir, recorder=recorder)
        return ex.run()
    finally:
        p.disconnect(physicsClientId=client)


def execute_lm(program, symbols, world, options: Options, *, model_dir: Path | None = None, recorder=None) -> Report:
    """Run a checked LM program in a new PyBullet client; the client is closed afterwards."""
    import pybullet as p

    from .lm_exec import LMRun

    client = connect(options.gui)
    try:
        return LMRun(program, symbols, world, client, options, model_dir=model_dir, recorder=recorder).run()
    finally:
        p.disconnect(physicsClientId=client)


def execute_loaded(loaded, options: Options, *, model_dir: Path | None = None, recorder=None) -> Report:
    """Run what :func:`lmobj.runtime.load.load` read."""
    if loaded.kind == "lm":
        return execute_lm(loaded.lm, loaded.symbols, loaded.world, options, model_dir=model_dir, recorder=recorder)
    report = execute(loaded.ir, loaded.world, options, model_dir=model_dir, recorder=recorder)
    report.input = loaded.kind
    return report
