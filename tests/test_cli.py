"""The command line, run as a user runs it: exit codes, output streams, formats, no tracebacks."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT

ANNEXE = EXAMPLES / "annexe-a" / "simplifie.lmo"


def run(*args: str, cwd: Path = ROOT, tool: str = "lmobjc", input: str | None = None,
        umask: int = -1) -> subprocess.CompletedProcess:
    entry = "lmobjc_main" if tool == "lmobjc" else "lmobj_main"
    code = f"import sys; from lmobj.compiler.cli import {entry}; from lmobj.compiler.command import entry; sys.argv[0] = '{tool}'; entry({entry})"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120, input=input if input is not None else "", umask=umask)


def test_check_ok():
    r = run("--check", str(ANNEXE))
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith(f"ok: {ANNEXE} (10 instructions, world ")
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
    assert r.stdout == ""  # standard output carries only what was asked for: nothing, with --check
    doc = json.loads(r.stderr)
    (d,) = doc["diagnostics"]
    assert d["code"] == "E006" and d["severity"] == "error"
    assert (d["file"], d["line"], d["column"], d["end_line"], d["end_column"]) == (str(bad), 1, 2, 1, 11)
    assert d["message"] == "unknown instruction `REALISR-S`"
    assert d["help"] == "did you mean `REALISER-S` or `REALISER-C`?"


def test_json_success_is_an_empty_list():
    r = run("--check", "--diagnostics-format", "json", str(ANNEXE))
    assert (r.returncode, r.stdout) == (0, "")
    assert json.loads(r.stderr) == {"diagnostics": []}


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
    # the same program; the world it names is relative to where the output goes (stdout: the
    # current folder), so that `lmobj run` finds it from there
    written, printed = out.read_text(encoding="utf-8").splitlines(), run(str(ANNEXE)).stdout.splitlines()
    monde = [i for i, line in enumerate(written) if line.startswith("MONDE ")]
    assert monde == [3] and [i for i, line in enumerate(printed) if line.startswith("MONDE ")] == monde
    assert written[:3] + written[4:] == printed[:3] + printed[4:]
    world = ANNEXE.parent / "annexe-a.lmw"
    assert written[3] == f"MONDE '{os.path.relpath(world, tmp_path)}' ;"
    assert printed[3] == f"MONDE '{os.path.relpath(world, ROOT)}' ;"  # run() runs in the repository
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
    full = tmp_path / "full"
    try:  # /dev/full, made here so that nothing outside the test can be touched
        os.mknod(full, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    except PermissionError:
        full = Path("/dev/full")
    r = run(str(ANNEXE), "-o", str(full))
    assert r.returncode == 1, r.stderr
    assert r.stderr == f"lmobjc: error: cannot write {full}: No space left on device\n"
    assert stat.S_ISCHR(full.stat().st_mode)


def test_a_world_is_checked_not_compiled():
    r = run(str(EXAMPLES / "annexe-a" / "annexe-a.lmw"))
    assert r.returncode == 2 and "--check" in r.stderr


def test_check_runs_the_lowering_unless_told_to_stop_after_the_checker(tmp_path):
    prog = tmp_path / "p.lmo"
    (tmp_path / "p.lmw").write_text("(SOLIDE bloc (BOITE corps (DIMENSIONS 40 40 40)))\n", encoding="utf-8")
    prog.write_text("(I = 2.0)\n(REALISER-S (r-robot (TRANSLAT (0 0 1) I)))\n", encoding="utf-8")
    assert run("--check", "--stop-after", "check", str(prog)).returncode == 0  # the front end alone
    for args in (["--check"], ["--check", "--stop-after", "lower"], ["--check", "--stop-after", "static"]):
        r = run(*args, str(prog))
        assert r.returncode == 1 and "E904" in r.stderr, args
    r = run("check", str(prog), tool="lmobj")
    assert r.returncode == 1 and "E904" in r.stderr


def test_check_runs_the_static_checks_after_lowering(tmp_path):
    prog = tmp_path / "p.lmo"
    prog.write_text("(REALISER-S (r-robot (TRANSLAT (1 0 0) 2000)))\n", encoding="utf-8")
    r = run("--check", str(prog))
    assert r.returncode == 1 and f"{prog}:1:1: error[E951]: the robot cannot reach the target" in r.stderr
    assert run("--check", "--stop-after", "lower", str(prog)).returncode == 0  # without the static checks
    r = run("check", str(prog), tool="lmobj")
    assert r.returncode == 1 and "E951" in r.stderr
    r = run(str(prog), "-o", str(tmp_path / "p.lm"))  # compiling runs them too: no output
    assert r.returncode == 1 and "E951" in r.stderr and not (tmp_path / "p.lm").exists()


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
    """Checking and compiling to LM import neither the simulator nor the recorder (docs/architecture.md)."""
    argv = [a.format(out=tmp_path / "out.lm") for a in args] + [str(ANNEXE)]
    r = subprocess.run([sys.executable, "-X", "importtime", "-c",
                        f"from lmobj.compiler.cli import lmobjc_main; raise SystemExit(lmobjc_main({argv!r}))"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    imported = {line.split("|")[-1].strip().split(".")[0] for line in r.stderr.splitlines() if "|" in line}
    assert not imported & {"pybullet", "rerun", "toppra"}, sorted(imported & {"pybullet", "rerun", "toppra"})


# -- standard output carries only the requested output ------------------------------------------------

WORLD = EXAMPLES / "annexe-a" / "annexe-a.lmw"


def test_json_diagnostics_leave_standard_output_to_the_ir(tmp_path):
    r = run(str(ANNEXE), "--target", "ir", "--diagnostics-format", "json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["format"] == "lmobj-ir/1"
    assert json.loads(r.stderr) == {"diagnostics": []}
    r = run(str(ANNEXE), "--diagnostics-format", "json")
    assert r.returncode == 0 and r.stdout == run(str(ANNEXE)).stdout
    assert json.loads(r.stderr) == {"diagnostics": []}


def test_json_diagnostics_of_a_failed_compilation_are_on_standard_error(tmp_path):
    prog = tmp_path / "p.lmo"
    prog.write_text("(REALISR-S (a SUR b))\n", encoding="utf-8")
    r = run(str(prog), "--target", "ir", "--diagnostics-format", "json")
    assert (r.returncode, r.stdout) == (1, "")
    assert [d["code"] for d in json.loads(r.stderr)["diagnostics"]] == ["E006"]


def test_diagnostics_file(tmp_path):
    diag = tmp_path / "d.json"
    r = run(str(ANNEXE), "--target", "ir", "--diagnostics-format", "json", "--diagnostics-file", str(diag))
    assert r.returncode == 0 and r.stderr == ""
    assert json.loads(r.stdout)["format"] == "lmobj-ir/1"
    assert json.loads(diag.read_text(encoding="utf-8")) == {"diagnostics": []}
    bad = tmp_path / "bad.lmo"
    bad.write_text("(REALISR-S (a SUR b))\n", encoding="utf-8")
    r = run("--check", str(bad), "--diagnostics-format", "json", "--diagnostics-file", str(diag))
    assert (r.returncode, r.stdout, r.stderr) == (1, "", "")
    assert [d["code"] for d in json.loads(diag.read_text(encoding="utf-8"))["diagnostics"]] == ["E006"]
    human = tmp_path / "d.txt"  # human diagnostics go there too
    r = run("--check", str(bad), "--diagnostics-file", str(human))
    assert (r.returncode, r.stdout, r.stderr) == (1, "", "")
    text = human.read_text(encoding="utf-8")
    assert text.startswith(f"{bad}:1:2: error[E006]") and text.endswith("1 error, 0 warnings\n")
    r = run("check", str(bad), "--diagnostics-format", "json", "--diagnostics-file", str(diag), tool="lmobj")
    assert (r.returncode, r.stdout, r.stderr) == (1, "", "")
    assert [d["code"] for d in json.loads(diag.read_text(encoding="utf-8"))["diagnostics"]] == ["E006"]
    r = run("--check", str(bad), "--diagnostics-format", "json", "--diagnostics-file", "-", cwd=tmp_path)
    assert (r.returncode, r.stderr) == (1, "")  # `-`: standard output, when asked for
    assert [d["code"] for d in json.loads(r.stdout)["diagnostics"]] == ["E006"]


def test_diagnostics_file_is_checked_before_any_work(tmp_path):
    absent = tmp_path / "absent.lmo"  # never read: the usage error comes first
    r = run(str(absent), "--diagnostics-file", str(tmp_path / "no" / "d.json"))
    assert r.returncode == 2 and r.stderr == \
        f"lmobjc: error: --diagnostics-file {tmp_path / 'no' / 'd.json'}: folder {tmp_path / 'no'} does not exist\n"
    r = run("--check", str(ANNEXE), "--diagnostics-file", str(ANNEXE))
    assert r.returncode == 2 and "is the program itself" in r.stderr


SOLVE_WORLD = """\
(SOLIDE m (POSE (0 0 100)) (BOITE b (DIMENSIONS 10 10 10)) (FACE up (0 0 5) (0 0 2)))
(SOLIDE s FIXE (FACE sol (0 0 0) (0 0 1)))
"""


def test_solve_json_diagnostics_go_to_standard_error(tmp_path):
    world = tmp_path / "w.lmw"
    world.write_text(SOLVE_WORLD, encoding="utf-8")  # a W001 warning: the normal (0 0 2) is normalised
    r = run("solve", "--world", str(world), "--diagnostics-format", "json", "(up SUR sol)", tool="lmobj")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("mover: m\n")  # the human answer only
    assert [d["code"] for d in json.loads(r.stderr)["diagnostics"]] == ["W001"]
    r = run("solve", "--world", str(world), "--diagnostics-format", "json", "--json", "(up SUR sol)", tool="lmobj")
    assert json.loads(r.stdout)["mover"] == ["m"]
    assert [d["code"] for d in json.loads(r.stderr)["diagnostics"]] == ["W001"]
    diag = tmp_path / "d.json"
    r = run("solve", "--world", str(world), "--diagnostics-format", "json", "--diagnostics-file", str(diag),
            "(nope SUR sol)", tool="lmobj")
    assert (r.returncode, r.stdout, r.stderr) == (1, "", "")
    assert "E101" in [d["code"] for d in json.loads(diag.read_text(encoding="utf-8"))["diagnostics"]]


# -- `-` is standard input and standard output --------------------------------------------------------

def test_program_from_standard_input():
    text = ANNEXE.read_text(encoding="utf-8")
    r = run("-", "--world", str(WORLD), input=text)
    assert r.returncode == 0, r.stderr
    assert r.stdout.rstrip().endswith("FIN .")
    def body(lm):
        return [line for line in lm.splitlines() if "PROGRAMME" not in line and "written by" not in line]
    assert body(r.stdout) == body(run(str(ANNEXE)).stdout)
    r = run("--check", "-", input=text, cwd=ANNEXE.parent)  # (INIT-GEO "annexe-a.lmw") from the current folder
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("ok: <stdin> (10 instructions, world annexe-a.lmw)")


def test_init_geo_of_standard_input_is_relative_to_the_current_folder(tmp_path):
    text = ANNEXE.read_text(encoding="utf-8").replace('"annexe-a.lmw"', '"examples/annexe-a/annexe-a.lmw"')
    r = run("--check", "-", input=text, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    r = run("--check", "-", input=text, cwd=tmp_path)
    assert r.returncode == 1 and r.stderr.startswith("<stdin>:6:11: error[E605]: world file "
                                                     "`examples/annexe-a/annexe-a.lmw` not found")


def test_diagnostics_of_standard_input_name_it_stdin():
    r = run("--check", "-", input="(REALISR-S (a SUR b))\n")
    assert r.returncode == 1
    assert r.stderr.startswith("<stdin>:1:2: error[E006]: unknown instruction `REALISR-S`")
    r = run("--check", "-", "--diagnostics-format", "json", input="(REALISR-S (a SUR b))\n")
    assert json.loads(r.stderr)["diagnostics"][0]["file"] == "<stdin>"


def test_output_dash_is_standard_output(tmp_path):
    r = run(str(ANNEXE), "-o", "-", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == ""
    assert r.stdout == run(str(ANNEXE), cwd=tmp_path).stdout  # (the world relative to the current folder)
    assert list(tmp_path.iterdir()) == []  # no file named `-`


def test_lmobj_check_reads_standard_input():
    r = run("check", "-", str(WORLD), input=ANNEXE.read_text(encoding="utf-8"), cwd=ANNEXE.parent, tool="lmobj")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0].startswith("ok: <stdin> (10 instructions")
    r = run("check", "-", "-", tool="lmobj")
    assert r.returncode == 2 and "standard input" in r.stderr


def test_world_from_standard_input(tmp_path):
    prog = tmp_path / "p.lmo"
    prog.write_text("(SAISIR (r-robot SUR r-prise0))\n", encoding="utf-8")
    r = run("--check", str(prog), "--world", "-", input=WORLD.read_text(encoding="utf-8"))
    assert r.returncode == 0, r.stderr
    r = run("--check", "-", "--world", "-", input="")
    assert r.returncode == 2 and "standard input" in r.stderr


# -- outputs: checked before any work, written by the rules of compiler/files.py -----------------------

def test_missing_output_folder_is_a_usage_error_before_any_work(tmp_path):
    out = tmp_path / "missing" / "dir" / "x.lm"
    r = run(str(ANNEXE), "-o", str(out))
    assert (r.returncode, r.stdout) == (2, "")
    assert r.stderr == f"lmobjc: error: -o {out}: folder {out.parent} does not exist\n"
    r = run(str(tmp_path / "absent.lmo"), "-o", str(out))  # before reading the program
    assert r.returncode == 2 and "E606" not in r.stderr
    r = run(str(ANNEXE), "-o", str(tmp_path))
    assert r.returncode == 2 and r.stderr == f"lmobjc: error: -o {tmp_path} is a folder\n"


def test_output_equal_to_an_input_is_refused(tmp_path):
    prog = tmp_path / "p.lmo"
    world = tmp_path / "w.lmw"
    world.write_text(WORLD.read_text(encoding="utf-8"), encoding="utf-8")
    prog.write_text(ANNEXE.read_text(encoding="utf-8").replace('"annexe-a.lmw"', '"w.lmw"'), encoding="utf-8")
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    (tmp_path / "link.lmo").symlink_to(prog)
    for out, what in ((prog, "program"), (tmp_path / "link.lmo", "program"), (world, "world file")):
        r = run(str(prog), "-o", str(out))
        assert r.returncode == 2, (out, r.stderr)
        assert r.stderr == f"lmobjc: error: -o {out} is the {what} itself\n"
    r = run(str(prog), "--world", str(world), "-o", str(world))
    assert r.returncode == 2 and "is the world file itself" in r.stderr
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.name != "link.lmo"} == before


def test_output_onto_a_symlink_a_device_and_with_the_umask(tmp_path):
    (tmp_path / "real").mkdir()
    link = tmp_path / "out.lm"
    link.symlink_to(tmp_path / "real" / "x.lm")
    r = run(str(ANNEXE), "-o", str(link), "-q", umask=0o022)
    assert r.returncode == 0, r.stderr
    assert link.is_symlink() and (tmp_path / "real" / "x.lm").read_text(encoding="utf-8").startswith("{")
    assert stat.S_IMODE((tmp_path / "real" / "x.lm").stat().st_mode) == 0o644
    null = tmp_path / "null"
    try:  # /dev/null, made here so that a wrong implementation replaces a copy only
        os.mknod(null, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except PermissionError:
        null = Path("/dev/null")
    r = run(str(ANNEXE), "-o", str(null), "-q")
    assert r.returncode == 0, r.stderr
    assert stat.S_ISCHR(null.stat().st_mode)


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
    # (the default robot starts upright and stretched, where no translation can be solved: bend it first)
    prog.write_text("(REALISER-S (0 30 100 0 50 0))\n(REALISER-S (r-robot (TRANSLAT (0 0 1) 10)))\n",
                    encoding="utf-8")
    r = run("--check", str(prog))
    assert r.returncode == 0, r.stderr


def test_standard_input_does_not_pick_a_world_from_the_current_folder(tmp_path):
    (tmp_path / "other.lmw").write_text("(SOLIDE autre (BOITE b (DIMENSIONS 1 1 1)))\n", encoding="utf-8")
    text = "".join(line for line in ANNEXE.read_text(encoding="utf-8").splitlines(keepends=True)
                   if "INIT-GEO" not in line)
    r = run("--check", "-", input=text, cwd=tmp_path)
    assert r.returncode == 1
    assert [line for line in r.stderr.splitlines() if "error[" in line] == \
        ["<stdin>:6:26: error[E605]: no world file found, so the names of this program are unknown"]
    assert "standard input" in r.stderr and "other.lmw" not in r.stderr
