"""What the commands share, below all of them: the exit statuses, the argument parser whose usage errors
exit 2 without a traceback, the argument types two commands take, and the entry point that turns Ctrl-C and
a closed pipe into exit statuses.

``lmobjc``, ``lmobj`` (:mod:`.cli`), ``lmobj run`` (:mod:`lmobj.runtime.cli`) and ``lmobj solve``
(:mod:`.solve_command`) import it; it imports nothing of the package, so no command imports another one
back (docs/architecture.md draws the layers).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Callable

#: 0 success (warnings allowed); 1 errors in the input (diagnostics printed); 2 usage errors; 3 a run-time
#: failure (a primitive failed, a TANTQUE ran too long); 4 an internal error (a bug: please report it)
EXIT_OK, EXIT_INPUT, EXIT_USAGE, EXIT_RUNTIME, EXIT_INTERNAL = 0, 1, 2, 3, 4
#: a command interrupted by Ctrl-C (128 + SIGINT, as a shell reports it)
EXIT_INTERRUPTED = 130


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
    """Run a command's ``main`` and exit with its status: Ctrl-C exits 130, a closed standard output 0."""
    try:
        code = main()
    except KeyboardInterrupt:
        code = EXIT_INTERRUPTED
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
