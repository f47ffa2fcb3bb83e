"""The files a command reads and writes where the user names them (``-o``, ``--report``, …).

``-`` is standard input or output. Every output is written by :func:`write_atomically`:

- a regular file, or a missing one, is written to a temporary file in the target's folder, then
  renamed over it: a reader never sees half a file, and on an error the target is left as it was and
  no temporary file stays behind. A new file gets the mode the umask allows (0644 under umask 022); an
  existing file keeps its mode (and, where the process may, its owner);
- a symbolic link is followed: the file it points to is written, the link is kept;
- anything else that is not a folder (a device such as ``/dev/null``, a FIFO) is written in place,
  never replaced (writing to a FIFO waits for a reader, as a shell's ``>`` does);
- a folder is refused, and so is a file that is one of the command's inputs (the same file, by
  :func:`os.path.samefile`, whatever the path that names it).

:func:`output_problem` checks the same rules, and that the output's folder exists, before a command does
any work: its answer is a usage error.
"""

from __future__ import annotations

import os
import secrets
import stat
import sys
from pathlib import Path
from typing import Iterable

#: the name that means standard input or standard output
STDIO = "-"

#: an input of a command: (what it is, e.g. "program", its path)
Input = tuple[str, "Path | str | None"]


def is_stdio(path: Path | str | None) -> bool:
    return path is not None and str(path) == STDIO


class OutputRefused(OSError):
    """An output that must not be written (a folder, an input of the command)."""

    def __init__(self, path: Path | str, reason: str):
        super().__init__(reason)
        self.filename = str(path)
        self.strerror = reason

    def __str__(self) -> str:
        return f"{self.filename} {self.strerror}"


def same_file(a: Path | str, b: Path | str | None) -> bool:
    """Whether ``a`` and ``b`` name one existing file (through links, ``..``, hard links)."""
    if b is None or is_stdio(a) or is_stdio(b):
        return False
    try:
        return os.path.samefile(a, b)
    except (OSError, ValueError):
        return False


def _refusal(path: Path | str, inputs: Iterable[Input]) -> str | None:
    """Why ``path`` cannot be written at all (None: it can)."""
    if os.path.isdir(path):
        return "is a folder"
    for what, other in inputs:
        if same_file(path, other):
            return f"is the {what} itself"
    return None


def output_problem(path: Path | str, option: str, inputs: Iterable[Input] = ()) -> str | None:
    """What makes ``path`` unusable as the output of ``option``, checked before any work (None:
    nothing): a folder, a folder that does not exist, one of ``inputs``."""
    if is_stdio(path):
        return None
    path = Path(path)
    reason = _refusal(path, inputs)
    if reason is not None:
        return f"{option} {path} {reason}"
    folder = Path(os.path.realpath(path)).parent if path.is_symlink() else path.parent
    if not folder.is_dir():
        return f"{option} {path}: folder {folder} does not exist"
    return None


def write_atomically(path: Path | str, text: str | bytes, *, inputs: Iterable[Input] = ()) -> None:
    """Write ``text`` (UTF-8, ``\\n`` line ends; or ``bytes`` as they are, e.g. an image) to ``path``
    by the rules of this module. Raises ``OSError`` (:class:`OutputRefused` for a folder or an input)
    for the caller to report."""
    if is_stdio(path):
        if isinstance(text, bytes):
            sys.stdout.flush()
            sys.stdout.buffer.write(text)
            sys.stdout.buffer.flush()
        else:
            sys.stdout.write(text)
            sys.stdout.flush()
        return
    reason = _refusal(path, inputs)
    if reason is not None:
        raise (IsADirectoryError(21, "is a folder", str(path)) if reason == "is a folder"
               else OutputRefused(path, reason))
    target = os.path.realpath(path)
    try:
        st = os.stat(target)
    except FileNotFoundError:
        st = None
    data = text if isinstance(text, bytes) else text.encode("utf-8")
    if st is not None and not stat.S_ISREG(st.st_mode):
        with open(target, "wb") as f:  # a device or a FIFO: in place (a folder was refused above)
            f.write(data)
        return
    _replace(target, data, st)


def _replace(target: str, data: bytes, st: os.stat_result | None) -> None:
    folder, name = os.path.split(target)
    for _ in range(100):
        tmp = os.path.join(folder, f".{name}.{secrets.token_hex(4)}.tmp")
        try:  # mode 0666 less the umask, as any new file
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
            break
        except FileExistsError:
            continue
    else:
        raise FileExistsError(17, "cannot make a temporary file", folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            if st is not None:
                os.fchmod(f.fileno(), stat.S_IMODE(st.st_mode))
                if (st.st_uid, st.st_gid) != (os.geteuid(), os.getegid()):
                    try:
                        os.fchown(f.fileno(), st.st_uid, st.st_gid)
                    except OSError:
                        pass  # not allowed: the file becomes ours, as any rewrite would
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
