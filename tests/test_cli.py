"""The command line, run as a user runs it: exit codes, output streams, formats, no tracebacks."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT

ANNEXE = EXAMPLES / "annexe-a" / "simplifie.lmo"


def run(*args: str, cwd: Path = ROOT, tool: str = "lmobjc") -> subprocess.CompletedProcess:
    entry = "lmobjc_main" if tool == "lmobjc" else "lmobj_main"
    code = f"import sys; from lmobj.compiler.cli import {entry}, _entry; sys.argv[0] = '{tool}'; _entry({entry})"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


def test_check_ok():
    r = run("--check", str(ANNEXE))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"ok: {ANNEXE} (9 instructions, world ")
    assert r.stderr == ""


def test_check_quiet():
    r = run("--check", "-q", str(ANNEXE))
    assert (r.returncode, r.stdout, r.stderr) == (0, "", "")


def test_errors_exit_1_with_located_diagnostics(tmp_path):
    bad = tmp_path / "bad.lmo"
    bad.write_text('(INIT-GEO "w.lmw")\n(REALISER-S (a b))\n(SAISIR (c SRU d))\n', encoding="utf-8")
    (tmp_path / "w.lmw").write_text("(SOLIDE s)\n", encoding="utf-8")
    r = run("--check", str(bad))
    assert r.returncode == 1
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert lines[0] == f"{bad}:2:16: error[E007]: missing `SUR` between `a` and `b`"
    assert f"{bad}:3:12: error[E007]: expected `SUR`, found `SRU`" in lines
    assert lines[-1] == "2 errors, 0 warnings"
    assert "Traceback" not in r.stderr


def test_human_rendering_shows_source_and_caret(tmp_path):
    bad = tmp_path / "bad.lmo"
    bad.write_text("(REALISER-S (r-robot SUR r1) (MAINTENIR (a SUR b)))\n", encoding="utf-8")
    r = run("--check", str(bad))
    assert r.stderr.splitlines()[:5] == [
        f"{bad}:1:30: error[E008]: REALISER-S does not take `MAINTENIR`",
        "  |",
        "1 | (REALISER-S (r-robot SUR r1) (MAINTENIR (a SUR b)))",
        "  |                              ^^^^^^^^^^^^^^^^^^^^^",
        "  = help: `MAINTENIR` belongs to REALISER-C and SUPPRIMER-C",
    ]


def test_json_diagnostics(tmp_path):
    bad = tmp_path / "bad.lmo"
    bad.write_text("(REALISR-S (a SUR b))\n", encoding="utf-8")
    r = run("--check", "--diagnostics-format", "json", str(bad))
    assert r.returncode == 1
    doc = json.loads(r.stdout)
    (d,) = doc["diagnostics"]
    assert d["code"] == "E006" and d["severity"] == "error"
    assert (d["file"], d["line"], d["column"], d["end_line"], d["end_column"]) == (str(bad), 1, 2, 1, 11)
    assert d["message"] == "unknown instruction `REALISR-S`"
    assert d["help"] == "did you mean `REALISER-S` or `REALISER-C`?"


def test_json_success_is_an_empty_list():
    r = run("--check", "--diagnostics-format", "json", str(ANNEXE))
    assert r.returncode == 0
    assert json.loads(r.stdout) == {"diagnostics": []}


def test_explicit_world(tmp_path):
    prog = tmp_path / "p.lmo"
    prog.write_text("(SAISIR (r-robot SUR r-prise0))\n", encoding="utf-8")
    assert run("--check", str(prog)).returncode == 1  # no world: `r-prise0` is unknown
    r = run("--check", "--world", str(EXAMPLES / "annexe-a" / "annexe-a.lmw"), str(prog))
    assert r.returncode == 0, r.stderr


def test_missing_files_are_input_errors(tmp_path):
    r = run("--check", str(tmp_path / "absent.lmo"))
    assert r.returncode == 1
    assert r.stderr.startswith(f"error[E606]: program `{tmp_path / 'absent.lmo'}` not found")
    r = run("--check", "--world", str(tmp_path / "absent.lmw"), str(ANNEXE))
    assert r.returncode == 1 and "error[E605]: world file" in r.stderr


def test_binary_garbage_is_an_input_error(tmp_path):
    junk = tmp_path / "junk.lmo"
    junk.write_bytes(bytes(range(256)))
    r = run("--check", str(junk))
    assert r.returncode == 1
    assert "E606" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("args", [[], ["--bogus"], ["--check"], ["--diagnostics-format", "xml", "--check", "x.lmo"]])
def test_usage_errors_exit_2(args):
    r = run(*args)
    assert r.returncode == 2
    assert "usage:" in r.stderr and "Traceback" not in r.stderr


def test_compiles_to_lm_on_standard_output_by_default():
    r = run(str(ANNEXE))
    assert r.returncode == 0, r.stderr
    assert "PROGRAMME prog_simplifie ;" in r.stdout and r.stdout.rstrip().endswith("FIN .")
    assert r.stderr == ""


def test_output_file_and_targets(tmp_path):
    out = tmp_path / "simplifie.lm"
    r = run(str(ANNEXE), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stderr == f"wrote {out} (lm)\n"
    assert out.read_text(encoding="utf-8") == run(str(ANNEXE)).stdout
    r = run(str(ANNEXE), "--target", "ir", "-o", str(tmp_path / "s.json"), "-q")
    assert (r.returncode, r.stderr) == (0, "")
    assert json.loads((tmp_path / "s.json").read_text(encoding="utf-8"))["format"] == "lmobj-ir/1"
    for target in ("ir-text", "history"):
        r = run(str(ANNEXE), "--target", target)
        assert r.returncode == 0 and r.stdout, (target, r.stderr)


def test_failed_compilation_leaves_the_output_untouched(tmp_path):
    prog = tmp_path / "p.lmo"
    (tmp_path / "p.lmw").write_text("(SOLIDE bloc (BOITE corps (DIMENSIONS 40 40 40)))\n", encoding="utf-8")
    prog.write_text("(I = 2.0)\n(REALISER-S (r-robot (TRANSLAT (0 0 1) I)))\n", encoding="utf-8")
    out = tmp_path / "p.lm"
    out.write_text("previous\n", encoding="utf-8")
    r = run(str(prog), "-o", str(out))
    assert r.returncode == 1 and "error[E904]" in r.stderr and "Traceback" not in r.stderr
    assert out.read_text(encoding="utf-8") == "previous\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.lm", "p.lmo", "p.lmw"]  # no temporary left


def test_unwritable_output_is_an_error_not_a_traceback(tmp_path):
    r = run(str(ANNEXE), "-o", str(tmp_path / "missing" / "x.lm"))
    assert r.returncode == 1 and "cannot write" in r.stderr and "Traceback" not in r.stderr


def test_a_world_is_checked_not_compiled():
    r = run(str(EXAMPLES / "annexe-a" / "annexe-a.lmw"))
    assert r.returncode == 2 and "--check" in r.stderr


def test_check_stop_after_lower_reports_lowering_errors(tmp_path):
    prog = tmp_path / "p.lmo"
    (tmp_path / "p.lmw").write_text("(SOLIDE bloc (BOITE corps (DIMENSIONS 40 40 40)))\n", encoding="utf-8")
    prog.write_text("(I = 2.0)\n(REALISER-S (r-robot (TRANSLAT (0 0 1) I)))\n", encoding="utf-8")
    assert run("--check", str(prog)).returncode == 0
    r = run("--check", "--stop-after", "lower", str(prog))
    assert r.returncode == 1 and "E904" in r.stderr


def test_version_and_help():
    r = run("--version")
    assert r.returncode == 0 and r.stdout.startswith("lmobjc ")
    r = run("--help")
    assert r.returncode == 0 and "--check" in r.stdout and "--world" in r.stdout
    r = run("--version", tool="lmobj")
    assert r.returncode == 0 and r.stdout.startswith("lmobj ")


def test_lmobj_check_many_files_programs_and_worlds():
    files = sorted(str(p) for p in EXAMPLES.glob("*/*.lm[ow]"))
    r = run("check", *files, tool="lmobj")
    assert r.returncode == 0, r.stderr
    assert len(r.stdout.splitlines()) == len(files)


def test_lmobj_check_reports_every_file(tmp_path):
    good = EXAMPLES / "cube" / "cube.lmo"
    bad = tmp_path / "bad.lmw"
    bad.write_text("(SOLIDE a (FACE f (0 0 0) (0 0 0)))\n", encoding="utf-8")
    r = run("check", str(good), str(bad), tool="lmobj")
    assert r.returncode == 1
    assert r.stdout.startswith(f"ok: {good}")
    assert f"{bad}:1:27: error[E601]: the normal is the zero vector" in r.stderr


def test_lmobj_without_command_prints_help():
    r = run(tool="lmobj")
    assert r.returncode == 2 and "check" in r.stderr


def test_check_does_not_import_the_simulation_stack():
    code = ("import sys; from lmobj.compiler.cli import lmobjc_main; "
            f"code = lmobjc_main(['--check', '-q', {str(ANNEXE)!r}]); "
            "heavy = [m for m in ('pybullet', 'rerun', 'toppra') if m in sys.modules]; "
            "print(code, heavy)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "0 []", r.stdout + r.stderr


@pytest.mark.parametrize("args", [["--check", "-q"], ["--target", "lm", "-q", "-o", "{out}"]])
def test_importtime_of_the_check_and_lm_paths(args, tmp_path):
    """Checking and compiling to LM import neither the simulator nor the recorder (SPEC §1)."""
    argv = [a.format(out=tmp_path / "out.lm") for a in args] + [str(ANNEXE)]
    r = subprocess.run([sys.executable, "-X", "importtime", "-c",
                        f"from lmobj.compiler.cli import lmobjc_main; raise SystemExit(lmobjc_main({argv!r}))"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    imported = {line.split("|")[-1].strip().split(".")[0] for line in r.stderr.splitlines() if "|" in line}
    assert not imported & {"pybullet", "rerun", "toppra"}, sorted(imported & {"pybullet", "rerun", "toppra"})


# -- no world: one error, not one per unknown name -----------------------------------------------------

def test_no_world_found_is_one_error_not_a_cascade(tmp_path):
    prog = tmp_path / "p.lmo"
    prog.write_text("".join(line for line in (EXAMPLES / "annexe-a" / "planifie.lmo").read_text(encoding="utf-8")
                            .splitlines(keepends=True) if "INIT-GEO" not in line), encoding="utf-8")
    r = run("--check", str(prog))
    assert r.returncode == 1
    errors = [line for line in r.stderr.splitlines() if "error[" in line]
    assert len(errors) == 1, r.stderr
    assert errors[0].startswith(f"{prog}:") and "error[E605]: no world file found" in errors[0]
    assert f"`{tmp_path / 'p.lmw'}`" in r.stderr and "--world" in r.stderr and "INIT-GEO" in r.stderr
    assert r.stderr.endswith("1 error, 0 warnings\n")
    (tmp_path / "a.lmw").write_text("(SOLIDE a)\n", encoding="utf-8")
    (tmp_path / "b.lmw").write_text("(SOLIDE b)\n", encoding="utf-8")
    r = run("--check", str(prog))
    assert len([line for line in r.stderr.splitlines() if "error[" in line]) == 1
    assert "a.lmw" in r.stderr and "b.lmw" in r.stderr  # which worlds it could not choose between


def test_no_world_is_fine_when_the_program_names_only_the_robot(tmp_path):
    prog = tmp_path / "p.lmo"
    prog.write_text("(REALISER-S (r-robot (TRANSLAT (0 0 1) 10)))\n", encoding="utf-8")
    r = run("--check", str(prog))
    assert r.returncode == 0, r.stderr
