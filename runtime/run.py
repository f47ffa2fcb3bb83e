"""Running a program in a PyBullet client (DIRECT, or GUI): ``execute`` for the IR (compiled now or
read from a file), ``execute_lm`` for an LM program, ``execute_loaded`` for either (:mod:`.load`).

Each opens a new client and closes it afterwards, unless it is given one (``client=``: a campaign's
worker keeps one for all its trials; every run resets the simulation first, so a reused client gives
the same run as a new one). PyBullet is imported by :func:`import_pybullet`, which keeps its C
extension's ``pybullet build time: …`` banner off standard error. With ``gui``, the window's camera
is put on the work area (``camera``, :mod:`.view`), its side panes off, and the window is kept open
at the end for ``gui_hold`` seconds (None: until it is closed)."""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path

from .executor import Executor, Options, Report


def import_pybullet():
    """``pybullet``, its import's ``pybullet build time: …`` banner kept off the terminal: the C
    extension prints it on standard error (file descriptor 2) when it loads, once per process."""
    if "pybullet" in sys.modules:
        return sys.modules["pybullet"]
    with quiet_fd(2):
        import pybullet
    return pybullet


@contextlib.contextmanager
def quiet_fd(fd: int):
    """File descriptor ``fd`` on /dev/null while the block runs. What Python (``sys.stdout`` or
    ``sys.stderr``) and C buffered before goes out first, to the real stream: nothing of the program's
    own output is lost; what C printed in the block is flushed to /dev/null before ``fd`` is back."""
    flush = _c_flush()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):
            pass
    flush()
    try:
        saved = os.dup(fd)
    except OSError:  # no such stream at all: nothing to protect
        yield
        return
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, fd)
            try:
                yield
            finally:
                flush()
        finally:
            os.dup2(saved, fd)
            os.close(devnull)
    finally:
        os.close(saved)


def _c_flush():
    """``fflush(NULL)`` of the C library, or a no-op where it cannot be had."""
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        fflush = libc.fflush
        fflush.argtypes = [ctypes.c_void_p]
        return lambda: fflush(None)
    except (OSError, AttributeError, TypeError):
        return lambda: None


def connect(gui: bool = False, camera: dict | None = None) -> int:
    """A new PyBullet physics client: DIRECT (headless), or GUI (a window; needs a display), its
    camera on ``camera`` (:func:`lmobj.runtime.view.camera_for`) and its side panes off."""
    p = import_pybullet()

    from .executor import OptionError

    if gui and sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise OptionError("--gui needs a display (DISPLAY is not set); run headless without it")
    client = p.connect(p.GUI if gui else p.DIRECT)
    if client < 0:
        raise OptionError("PyBullet could not open a window for --gui")
    if gui and camera is not None:
        from .view import setup_gui

        setup_gui(p, client, camera)
    return client


def _close(client: int, options: Options, gui_hold: float | None) -> None:
    p = import_pybullet()
    if options.gui:
        from .view import hold_window

        hold_window(p, client, gui_hold)
    if p.isConnected(physicsClientId=client):
        p.disconnect(physicsClientId=client)


def execute(program, world, options: Options, *, model_dir: Path | None = None, recorder=None,
            client: int | None = None, camera: dict | None = None, gui_hold: float | None = None) -> Report:
    """Run a lowered program in a new PyBullet client (closed afterwards), or in ``client``."""
    own = client is None
    pb = connect(options.gui, camera) if client is None else client
    try:
        ex = Executor(program, world, pb, options, model_dir=model_dir, recorder=recorder)
        return ex.run()
    finally:
        if own:
            _close(pb, options, gui_hold)


def execute_lm(program, symbols, world, options: Options, *, model_dir: Path | None = None, recorder=None,
               client: int | None = None, camera: dict | None = None, gui_hold: float | None = None) -> Report:
    """Run a checked LM program in a new PyBullet client (closed afterwards), or in ``client``."""
    from .lm_exec import LMRun

    own = client is None
    pb = connect(options.gui, camera) if client is None else client
    try:
        return LMRun(program, symbols, world, pb, options, model_dir=model_dir, recorder=recorder).run()
    finally:
        if own:
            _close(pb, options, gui_hold)


def execute_loaded(loaded, options: Options, *, model_dir: Path | None = None, recorder=None,
                   client: int | None = None, camera: dict | None = None, gui_hold: float | None = None) -> Report:
    """Run what :func:`lmobj.runtime.load.load` read."""
    kw = dict(model_dir=model_dir, recorder=recorder, client=client, camera=camera, gui_hold=gui_hold)
    if loaded.kind == "lm":
        return execute_lm(loaded.lm, loaded.symbols, loaded.world, options, **kw)
    report = execute(loaded.ir, loaded.world, options, **kw)
    report.input = loaded.kind
    return report
