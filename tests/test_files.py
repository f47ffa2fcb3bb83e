"""Output files (`lmobj.compiler.files`): how every file a command writes is written. A regular or a
missing file is replaced through a temporary file renamed over it; a symlink is followed; a device
node or a FIFO is written in place, never replaced; a folder, or an input of the command, is refused;
new files get the umask's mode, existing ones keep theirs; an error leaves nothing half-written."""

from __future__ import annotations

import os
import stat
import threading
from pathlib import Path

import pytest

from lmobj.compiler import files
from lmobj.compiler.files import OutputRefused, output_problem, write_atomically


@pytest.fixture
def umask():
    """Set the process's umask for one test (restored after)."""
    old = os.umask(0o022)
    os.umask(old)
    yield lambda mask: os.umask(mask)
    os.umask(old)


def _only(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def test_a_new_file_is_written_with_the_umask_mode(tmp_path, umask):
    umask(0o022)
    write_atomically(tmp_path / "a.lm", "text\n")
    assert (tmp_path / "a.lm").read_text(encoding="utf-8") == "text\n"
    assert stat.S_IMODE((tmp_path / "a.lm").stat().st_mode) == 0o644
    umask(0o077)
    write_atomically(tmp_path / "b.lm", "text\n")
    assert stat.S_IMODE((tmp_path / "b.lm").stat().st_mode) == 0o600
    assert _only(tmp_path) == ["a.lm", "b.lm"]  # no temporary left


def test_an_existing_file_keeps_its_mode(tmp_path, umask):
    umask(0o022)
    out = tmp_path / "a.lm"
    out.write_text("old\n", encoding="utf-8")
    out.chmod(0o640)
    write_atomically(out, "new\n")
    assert out.read_text(encoding="utf-8") == "new\n"
    assert stat.S_IMODE(out.stat().st_mode) == 0o640


def test_text_is_utf8_with_unix_newlines(tmp_path):
    write_atomically(tmp_path / "a.lm", "arête\nb\n")
    assert (tmp_path / "a.lm").read_bytes() == "arête\nb\n".encode()


def test_a_symlink_is_followed_and_kept(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (real / "a.lm").write_text("old\n", encoding="utf-8")
    link = tmp_path / "link.lm"
    link.symlink_to(real / "a.lm")
    write_atomically(link, "new\n")
    assert link.is_symlink() and os.readlink(link) == str(real / "a.lm")
    assert (real / "a.lm").read_text(encoding="utf-8") == "new\n"
    assert _only(tmp_path) == ["link.lm", "real"] and _only(real) == ["a.lm"]


def test_a_dangling_symlink_creates_its_target(tmp_path):
    link = tmp_path / "link.lm"
    link.symlink_to("target.lm")
    write_atomically(link, "new\n")
    assert link.is_symlink() and (tmp_path / "target.lm").read_text(encoding="utf-8") == "new\n"


def _device_node(tmp_path: Path, name: str = "null", minor: int = 3) -> Path:
    """A character device like /dev/null (/dev/full: minor 7), made in tmp_path when allowed (root),
    so that a wrong implementation replaces a copy; else the system's, which an unprivileged process
    cannot replace anyway."""
    node = tmp_path / name
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, minor))
        return node
    except (PermissionError, AttributeError):
        return Path("/dev") / name


def test_a_device_node_is_written_in_place_not_replaced(tmp_path):
    node = _device_node(tmp_path)
    before = node.stat()
    write_atomically(node, "text\n")
    after = node.stat()
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino
    assert [p for p in _only(node.parent) if p.endswith(".tmp")] == []


def test_a_symlink_to_a_device_node_writes_the_device(tmp_path):
    node = _device_node(tmp_path)
    link = tmp_path / "out.lm"
    link.symlink_to(node)
    write_atomically(link, "text\n")
    assert link.is_symlink() and stat.S_ISCHR(node.stat().st_mode)


def test_a_fifo_is_written_in_place_not_replaced(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text(encoding="utf-8")), daemon=True)
    reader.start()
    write_atomically(fifo, "through the pipe\n")
    reader.join(timeout=20)
    assert got == ["through the pipe\n"]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert _only(tmp_path) == ["pipe"]


def test_a_folder_is_refused(tmp_path):
    with pytest.raises(IsADirectoryError):
        write_atomically(tmp_path, "text\n")
    assert output_problem(tmp_path, "-o") == f"-o {tmp_path} is a folder"
    assert _only(tmp_path) == []


def test_a_missing_folder_is_a_problem_before_any_work(tmp_path):
    out = tmp_path / "missing" / "dir" / "x.lm"
    assert output_problem(out, "-o") == f"-o {out}: folder {out.parent} does not exist"
    assert output_problem(Path("x.lm"), "-o") is None
    (tmp_path / "file").write_text("", encoding="utf-8")
    assert output_problem(tmp_path / "file" / "x.lm", "--report") == \
        f"--report {tmp_path / 'file' / 'x.lm'}: folder {tmp_path / 'file'} does not exist"
    assert output_problem(Path("-"), "-o") is None  # standard output


def test_an_output_equal_to_an_input_is_refused(tmp_path):
    prog = tmp_path / "p.lmo"
    prog.write_text("(FIN-GEO)\n", encoding="utf-8")
    inputs = [("program", prog)]
    assert output_problem(prog, "-o", inputs) == f"-o {prog} is the program itself"
    link = tmp_path / "link.lmo"
    link.symlink_to(prog)
    os.link(prog, tmp_path / "hard.lmo")
    for same in (link, tmp_path / "hard.lmo", tmp_path / "." / "p.lmo"):
        assert output_problem(same, "-o", inputs) == f"-o {same} is the program itself"
        with pytest.raises(OutputRefused, match="is the program itself"):
            write_atomically(same, "text\n", inputs=inputs)
    assert prog.read_text(encoding="utf-8") == "(FIN-GEO)\n"
    assert output_problem(tmp_path / "other.lm", "-o", inputs + [("world file", tmp_path / "absent.lmw")]) is None


def test_an_error_leaves_the_target_as_it_was(tmp_path, monkeypatch):
    out = tmp_path / "a.lm"
    out.write_text("old\n", encoding="utf-8")

    def fail(*args):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files.os, "replace", fail)
    with pytest.raises(OSError):
        write_atomically(out, "new\n")
    assert out.read_text(encoding="utf-8") == "old\n" and _only(tmp_path) == ["a.lm"]


def test_a_full_device_is_an_os_error(tmp_path):
    full = _device_node(tmp_path, "full", 7)
    if not full.exists():
        pytest.skip("no /dev/full")
    with pytest.raises(OSError) as e:
        write_atomically(full, "text\n" * 10000)
    assert e.value.strerror and stat.S_ISCHR(full.stat().st_mode)


def test_dash_is_standard_output(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_atomically(Path("-"), "to stdout\n")
    assert capsys.readouterr().out == "to stdout\n"
    assert _only(tmp_path) == []  # no file named `-`


def test_a_replacement_is_renamed_into_place_whole_or_removed(tmp_path):
    """An output written over time by its name (a recording): the target is as it was until the
    temporary file beside it is committed (renamed over it, the target's mode kept) or discarded."""
    target = tmp_path / "out.rrd"
    target.write_text("old")
    target.chmod(0o600)
    r = files.Replacement(target)
    assert Path(r.path).parent == tmp_path and Path(r.path).name.startswith(".out.rrd.")
    Path(r.path).write_text("new")
    assert target.read_text() == "old"
    r.commit()
    assert target.read_text() == "new" and stat.S_IMODE(target.stat().st_mode) == 0o600
    assert _only(tmp_path) == ["out.rrd"]
    r = files.Replacement(target)
    Path(r.path).write_text("half")
    r.discard()
    r.commit()  # once done, nothing more
    assert target.read_text() == "new" and _only(tmp_path) == ["out.rrd"]
    assert files.Replacement("/dev/null").path == "/dev/null"  # a device: written in place
    with pytest.raises(IsADirectoryError):
        files.Replacement(tmp_path)
