"""The files a command reads and writes where the user names them (``-o``, ``--report``, …), and the
files a program or a world names (INIT-GEO, URDF, MAILLAGE).

A file a program or a world names is read only when it resolves (through links and ``..``) inside an
allowed folder — the program's, the world's, or one given with ``--allow-path DIR`` — and is a regular
file of at most :data:`~.limits.MAX_INPUT_BYTES` (:func:`named_file_problem`). Files the user names on
the command line are the user's choice; they are read up to the same size (:func:`read_bounded`).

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

An output that is written over time, by its name (a recording), is a :class:`Replacement`: the same
temporary file, renamed over the target once it is complete (or removed).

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

from .limits import MAX_INPUT_BYTES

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


def _temporary(target: str) -> tuple[int, str]:
    """A new temporary file beside ``target``, ``.NAME.XXXXXXXX.tmp``: its descriptor and path."""
    folder, name = os.path.split(target)
    for _ in range(100):
        tmp = os.path.join(folder, f".{name}.{secrets.token_hex(4)}.tmp")
        try:  # mode 0666 less the umask, as any new file
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(17, "cannot make a temporary file", folder)


def _replace(target: str, data: bytes, st: os.stat_result | None) -> None:
    fd, tmp = _temporary(target)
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


class Replacement:
    """An output that something else writes over time, by its name (a Rerun recording's file sink),
    by the rules of :func:`write_atomically`: :attr:`path` is the file to write — a temporary file beside
    the target, or, for a device or a FIFO, the target itself —; :meth:`commit` renames it over the
    target (which keeps its mode), :meth:`discard` removes it: until one is done the target is as it was.
    Raises ``OSError`` as :func:`write_atomically` does."""

    def __init__(self, path: Path | str, *, inputs: Iterable[Input] = ()):
        reason = _refusal(path, inputs)
        if reason is not None:
            raise (IsADirectoryError(21, "is a folder", str(path)) if reason == "is a folder"
                   else OutputRefused(path, reason))
        target = os.path.realpath(path)
        try:
            self._st: os.stat_result | None = os.stat(target)
        except FileNotFoundError:
            self._st = None
        if self._st is not None and not stat.S_ISREG(self._st.st_mode):
            self.path, self._target = target, None  # in place
            return
        fd, self.path = _temporary(target)
        os.close(fd)
        self._target = target

    def commit(self) -> None:
        target, self._target = self._target, None
        if target is None:
            return
        try:
            if self._st is not None:
                os.chmod(self.path, stat.S_IMODE(self._st.st_mode))
            os.replace(self.path, target)
        except BaseException:
            self._remove()
            raise

    def discard(self) -> None:
        target, self._target = self._target, None
        if target is not None:
            self._remove()

    def _remove(self) -> None:
        try:
            os.unlink(self.path)
        except OSError:
            pass


# -- files a program or a world names -----------------------------------------------------------------

def within(path: Path | str, root: Path | str) -> bool:
    """Whether ``path`` (resolved) is ``root`` (resolved) or inside it."""
    real, top = os.path.realpath(path), os.path.realpath(root)
    return real == top or real.startswith(top.rstrip(os.sep) + os.sep)


def named_file_problem(path: Path | str, roots: Iterable[Path | str]) -> str | None:
    """Why a file a program or a world names cannot be read (None: it can): a NUL byte in its name, a
    place outside every folder of ``roots``, missing, not a regular file, or too large. The answer
    names the file, never its content."""
    text = str(path)
    if "\0" in text:
        return "its name holds a NUL byte"
    roots = [r for r in roots if r is not None]
    if not any(within(text, r) for r in roots):
        where = ", ".join(f"`{r}`" for r in dict.fromkeys(str(r) for r in roots))
        return f"it is outside the folders a program may read ({where}); allow its folder with --allow-path DIR"
    try:
        st = os.stat(text)
    except FileNotFoundError:
        return "not found"
    except OSError as e:
        return f"it cannot be read: {e.strerror}"
    if not stat.S_ISREG(st.st_mode):
        return "it is not a regular file"
    if st.st_size > MAX_INPUT_BYTES:
        return f"it is larger than {MAX_INPUT_BYTES // (1024 * 1024)} MiB"
    return None


def read_bounded(path: Path | str) -> bytes:
    """The bytes of a file, at most MAX_INPUT_BYTES (``OSError`` beyond: a device such as /dev/zero
    ends, a FIFO is read until its writer closes it)."""
    with open(path, "rb") as f:
        data = f.read(MAX_INPUT_BYTES + 1)
    if len(data) > MAX_INPUT_BYTES:
        raise OSError(27, f"larger than {MAX_INPUT_BYTES // (1024 * 1024)} MiB", str(path))
    return data
