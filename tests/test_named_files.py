"""The files a program or a world names are read only inside the allowed folders, only when regular
and not too large, and a diagnostic never shows their content (E607, E605, W005)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from conftest import EXAMPLES
from lmobj.compiler.cli import lmobjc_main
from lmobj.compiler.diagnostics import render_human
from lmobj.compiler.pipeline import check_program, compile_program

SECRET = "lmobj-secret-content-0f3a"


@pytest.fixture
def project(tmp_path):
    """prog/ holds a program beside a copy of annexe-a's world; outside/ a file it must not read."""
    prog = tmp_path / "prog"
    prog.mkdir()
    shutil.copy(EXAMPLES / "annexe-a" / "annexe-a.lmw", prog / "annexe-a.lmw")
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "w.lmw").write_text(f"({SECRET})\n", encoding="utf-8")
    return prog, outside


def _check(prog: Path, text: str, **kw):
    path = prog / "p.lmo"
    path.write_text(text, encoding="utf-8")
    return compile_program(path, target=None, **kw)


def _codes(result) -> list[str]:
    assert not result.internal_error
    return [d.code for d in result.diagnostics]


@pytest.mark.parametrize("name", ["../outside/w.lmw", "{outside}/w.lmw", "/proc/self/environ", "/etc/passwd"])
def test_init_geo_outside_the_program_folder_is_E607_without_the_content(project, name):
    prog, outside = project
    result = _check(prog, f'(INIT-GEO "{name.format(outside=outside)}")\n')
    assert _codes(result) == ["E607"]
    text = render_human(result.diagnostics)
    assert SECRET not in text and "PATH=" not in text and "root:" not in text


def test_a_symlink_out_of_the_folder_is_outside(project):
    prog, outside = project
    os.symlink(outside / "w.lmw", prog / "lien.lmw")
    assert _codes(_check(prog, '(INIT-GEO "lien.lmw")\n')) == ["E607"]


def test_allow_path_lets_a_folder_in(project):
    prog, outside = project
    shutil.copy(prog / "annexe-a.lmw", outside / "w.lmw")
    assert _codes(_check(prog, '(INIT-GEO "../outside/w.lmw")\n', allow=(outside,))) == []


@pytest.mark.parametrize("make", ["fifo", "folder", "nul"])
def test_not_a_regular_file_is_E605_and_nothing_blocks(project, make):
    prog, _ = project
    if make == "fifo":
        os.mkfifo(prog / "w.lmw")  # reading it would block for ever
    elif make == "folder":
        (prog / "w.lmw").mkdir()
    name = "w\0.lmw" if make == "nul" else "w.lmw"
    assert _codes(_check(prog, f'(INIT-GEO "{name}")\n')) == ["E605"]


def test_a_too_large_world_named_on_the_command_line_is_E605(project, tmp_path):
    prog, _ = project
    (prog / "p.lmo").write_text("(REALISER-S (r-robot (TRANSLAT (0 0 1) 1)))\n", encoding="utf-8")
    result = check_program(prog / "p.lmo", world=Path("/dev/zero"))  # read until MemoryError before
    assert _codes(result) == ["E605"]


@pytest.mark.parametrize("name", ["../victim/keep.txt", "/tmp/x.lmm", "a/../../x.lmm", "x\0.lmm"])
@pytest.mark.parametrize("instruction", ["SAUVEGARDE-BASE", "RESTAURATION-BASE"])
def test_a_model_file_outside_the_model_folder_is_E607(project, name, instruction):
    prog, _ = project
    result = _check(prog, f'(INIT-GEO "annexe-a.lmw")\n({instruction} "{name}")\n')
    assert "E607" in _codes(result)


def test_a_model_file_in_a_subfolder_is_allowed(project):
    prog, _ = project
    result = _check(prog, '(INIT-GEO "annexe-a.lmw")\n(SAUVEGARDE-BASE "modeles/depart.lmm")\n'
                          '(RESTAURATION-BASE "modeles/depart.lmm")\n')
    assert "E607" not in _codes(result)


def test_a_urdf_outside_the_world_folder_is_E403_naming_it(project):
    prog, outside = project
    (outside / "r.urdf").write_text(f"<robot name='{SECRET}'/>", encoding="utf-8")
    (prog / "annexe-a.lmw").write_text('(ROBOT p (URDF "../outside/r.urdf") (OUTIL r-robot))\n', encoding="utf-8")
    result = _check(prog, '(INIT-GEO "annexe-a.lmw")\n(REALISER-S (r-robot (TRANSLAT (0 0 1) 1)))\n')
    assert _codes(result) == ["E403"]
    assert "outside the folders" in result.diagnostics[0].message
    assert SECRET not in render_human(result.diagnostics)


def test_a_mesh_outside_is_E607_and_a_missing_one_is_not_used(project):
    prog, outside = project
    (outside / "m.stl").write_text("solid x\n", encoding="utf-8")
    world = prog / "annexe-a.lmw"
    text = world.read_text(encoding="utf-8")
    world.write_text(text.replace("(SOLIDE bloc\n", '(SOLIDE bloc (MAILLAGE "../outside/m.stl")\n'), encoding="utf-8")
    assert _codes(_check(prog, '(INIT-GEO "annexe-a.lmw")\n')) == ["E607"]
    world.write_text(text.replace("(SOLIDE bloc\n", '(SOLIDE bloc (MAILLAGE "absent.stl")\n'), encoding="utf-8")
    result = _check(prog, '(INIT-GEO "annexe-a.lmw")\n')
    assert _codes(result) == ["W005"]
    assert next(s for s in result.world.solids if s.name == "bloc").mesh is None  # the run does not load it


def test_cli_allow_path(project, capsys):
    prog, outside = project
    shutil.copy(prog / "annexe-a.lmw", outside / "w.lmw")
    (prog / "p.lmo").write_text('(INIT-GEO "../outside/w.lmw")\n', encoding="utf-8")
    assert lmobjc_main([str(prog / "p.lmo"), "--check", "-q"]) == 1
    assert lmobjc_main([str(prog / "p.lmo"), "--check", "-q", "--allow-path", str(outside)]) == 0
    with pytest.raises(SystemExit) as e:
        lmobjc_main([str(prog / "p.lmo"), "--check", "--allow-path", str(outside / "none")])
    assert e.value.code == 2
