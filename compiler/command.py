"""What the commands share, below all of them: the exit statuses, the argument parser whose usage errors
exit 2 without a traceback, the argument types two commands take, the signal handlers that turn SIGINT
(Ctrl-C) and SIGTERM into :class:`Interrupted` (:func:`interruptible`), and the entry point that turns
them and a closed pipe into exit statuses.

``lmobjc``, ``lmobj`` (:mod:`.cli`), ``lmobj run`` (:mod:`lmobj.runtime.cli`) and ``lmobj solve``
(:mod:`.solve_command`) import it; it imports nothing of the package, so no command imports another one
back (docs/architecture.md draws the layers).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from pathlib import Path
from typing import Callable

#: 0 success (warnings allowed); 1 errors in the input (diagnostics printed); 2 usage errors; 3 a run-time
#: failure (a primitive failed, a TANTQUE ran too long); 4 an internal error (a bug: please report it)
EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_RUNTIME, EXIT_INTERNAL = 0, 1, 2, 3, 4
#: a command interrupted by Ctrl-C (128 + SIGINT, as a shell reports it), or by SIGTERM (128 + 15)
EXIT_INTERRUPTED, EXIT_TERMINATED = 130, 143


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived (``signum``): raised in the main thread by :func:`interruptible`'s
    handler, it unwinds the command as Ctrl-C does. ``report``: what a run knew when it stopped, when
    it says (:mod:`lmobj.runtime.cli`)."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)
        self.report = None


def signal_of(e: KeyboardInterrupt) -> int:
    """The signal an interruption came from: a plain KeyboardInterrupt is SIGINT's."""
    return getattr(e, "signum", int(signal.SIGINT))


def exit_status(e: KeyboardInterrupt) -> int:
    """128 + the signal, as a shell reports a command the signal stopped: 130, 143."""
    return 128 + signal_of(e)


_active: list[int] = []  # the handlers are installed (by the outermost block): its process id


@contextlib.contextmanager
def interruptible():
    """While the block runs, SIGINT and SIGTERM raise :class:`Interrupted` in the main thread, once: a
    second signal is ignored while the command stops (writes what it has, removes its temporary files),
    which takes little time. A signal ignored when the block starts (a background job's SIGINT, nohup)
    stays ignored. In a process forked meanwhile (a campaign's worker) the handler does what the
    signal's default would: the process ends. Elsewhere than in the main thread, and inside another
    such block, nothing changes."""
    if threading.current_thread() is not threading.main_thread() or _active:
        yield
        return
    owner = os.getpid()
    fired = []

    def handler(signum, frame):
        if os.getpid() != owner:  # a forked child: the default action (it ends)
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        if not fired:
            fired.append(signum)
            raise Interrupted(signum)

    saved = {}
    for signum in (signal.SIGINT, signal.SIGTERM):
        if signal.getsignal(signum) is not signal.SIG_IGN:
            saved[signum] = signal.signal(signum, handler)
    _active.append(owner)
    try:
        yield
    finally:
        _active.clear()
        for signum, old in saved.items():
            signal.signal(signum, old if old is not None else signal.SIG_DFL)


class Parser(argparse.ArgumentParser):
    """argparse's parser whose usage errors exit 2 with the usage line, no traceback."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def iterations(text: str) -> int:
    """``--max-iterations``: a whole number from 1 to a million."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if not 1 <= n <= 1_000_000:
        raise argparse.ArgumentTypeError(f"expected a whole number of iterations from 1 to 1000000, got {text!r}")
    return n


def entry(main: Callable[[], int]) -> None:
    """Run a command's ``main`` and exit with its status: Ctrl-C exits 130, SIGTERM 143, a closed standard
    output 0."""
    try:
        with interruptible():
            code = main()
    except KeyboardInterrupt as e:
        code = exit_status(e)
    except BrokenPipeError:
        code = EXIT_OK
    sys.exit(code)


ALLOW_PATH_HELP = ("a folder the files a program or a world names (INIT-GEO, URDF, MAILLAGE) may also be in, "
                   "besides the program's and the world's (repeatable)")


def folder(text: str) -> Path:
    """--allow-path: an existing folder."""
    if "\0" in text or not os.path.isdir(text):
        raise argparse.ArgumentTypeError(f"{text!r} is not a folder")
    return Path(text)


def add_allow_path(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-path", type=folder, action="append", default=[], metavar="DIR", help=ALLOW_PATH_HELP)
