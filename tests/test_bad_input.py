"""Bad input ends in a located diagnostic, never in an internal error (E999): the reproducers of the
fuzzing campaign, one test each — numbers out of range, zero directions, degenerate features, and the
constructs that reached a pass's unchecked assumptions."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from conftest import EXAMPLES
from lmobj.compiler.pipeline import Result, check_world, compile_program

AA = '(INIT-GEO "annexe-a.lmw")\n'
F34 = '(INIT-GEO "figure-3-4.lmw")\n'


def compile_text(tmp_path: Path, text: str, example: str = "annexe-a") -> Result:
    """Compile ``text`` as a program beside a copy of an example's world, as `lmobjc --check` does."""
    for w in (EXAMPLES / example).glob("*.lmw"):
        shutil.copy(w, tmp_path / w.name)
    path = tmp_path / "p.lmo"
    path.write_text(text, encoding="utf-8")
    return compile_program(path, target="lm")


def world_text(tmp_path: Path, text: str) -> Result:
    path = tmp_path / "w.lmw"
    path.write_text(text, encoding="utf-8")
    return check_world(path)


def codes(result: Result) -> list[str]:
    assert not result.internal_error, [(d.code, d.message) for d in result.diagnostics]
    for d in result.diagnostics:
        assert d.span is not None, (d.code, d.message)
    return [d.code for d in result.diagnostics]


def located(result: Result, code: str) -> tuple[int, int]:
    """(line, column) of the first ``code`` diagnostic."""
    d = next(d for d in result.diagnostics if d.code == code)
    return d.span.file.line_col(d.span.start)


# -- zero directions in programs ------------------------------------------------------------------

@pytest.mark.parametrize("text, where", [
    ("(REALISER-S (r-robot (TRANSLAT (0 0 0) 20)))", "(0 0 0)"),
    ("(REALISER-S (r-robot (TRANSLAT ((1 - 1) 0 0) 20)))", "((1 - 1) 0 0)"),
    ("(REALISER-S (r-robot (ROT (0 0 0) 20)))", "(0 0 0)"),
    ("(SAISIR (r-robot SUR r-prise0)) (CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 0)) (AMPLITUDE 2))",
     "(0 0 0)"),
    ("(SAISIR (r-robot SUR r-prise0)) (REALISER-S (r-robot SUR r1)) "
     "(REALISER-C (face-F1 SUR face-B1) (SUIVANT (0 0 0)))", "(0 0 0)"),
    ("(SAISIR (r-robot SUR r-prise0)) (CORRIGER (face-F1 SUR face-B1) "
     "(SUIVANT (ROTATION :AXE (MAKE-AXE :VECT (0 0 0) :PT (0 0 0)))) (AMPLITUDE 2))", "(0 0 0)"),
])
def test_a_zero_direction_is_E507_at_the_vector(tmp_path, text, where):
    result = compile_text(tmp_path, AA + text)
    assert "E507" in codes(result)
    line, col = located(result, "E507")
    assert (line, col) == (2, text.index(where) + 1)


def test_a_zero_quaternion_in_a_program_is_E507(tmp_path):
    assert "E507" in codes(compile_text(tmp_path, AA + "(REALISER-S (r-robot (TRSF (0 0 0) (0 0 0 0))))"))


# -- numbers out of range -------------------------------------------------------------------------

@pytest.mark.parametrize("text, where", [
    ("(REALISER-S (r-robot (TRANSLAT (0 0 1) (1 / 1e-320))))", "(1 / 1e-320)"),
    ("(REALISER-S (r-robot (TRSF ((1e8 * 1e8) 0 0) (1 0 0 0))))", "((1e8 * 1e8) 0 0)"),
    ("(REALISER-S (r-robot (ROT (0 0 1) (1e9 * 1e9))))", "(1e9 * 1e9)"),
    ("(SAISIR (r-robot SUR r-prise0)) (CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 1)) "
     "(AMPLITUDE (1e9 * 1e9)))", "(1e9 * 1e9)"),
])
def test_a_constant_out_of_range_is_E508_at_the_expression(tmp_path, text, where):
    result = compile_text(tmp_path, AA + text)
    assert "E508" in codes(result)
    assert located(result, "E508") == (2, text.index(where) + 1)
    assert result.output is None


@pytest.mark.parametrize("text", [
    "(REALISER-S (r-robot (TRANSLAT (0 0 1) (1e308 * 10))))",
    "(REALISER-S (r-robot (TRSF ((1e308 * 10) 0 0) (1 0 0 0))))",
])
def test_the_issues_overflows_stop_at_the_literal(tmp_path, text):
    """They gave `nan`/`inf` in the LM and NaN in the IR: 1e308 is out of range as written."""
    result = compile_text(tmp_path, AA + text)
    assert "E012" in codes(result)
    assert result.output is None


@pytest.mark.parametrize("literal", ["1e300", "-2e9", "1e400"])
def test_a_literal_out_of_range_is_E012(tmp_path, literal):
    text = f"(SAISIR (r-robot SUR r-prise0)) (CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 {literal})) (AMPLITUDE 2))"
    result = compile_text(tmp_path, AA + text)
    assert "E012" in codes(result)
    assert located(result, "E012") == (2, text.index(literal) + 1)


@pytest.mark.parametrize("form", [
    "(REPERE r (0 0 0) (1e300 0 0 0))",
    "(REPERE r (0 0 0) ((1e308 * 10) 0 0 0))",
    "(REPERE r ((1e5 * 1e5) 0 0) (1 0 0 0))",
    "(SOLIDE s (BOITE b (DIMENSIONS 1e300 1 1)))",
    "(SOLIDE s (CYLINDRE c (RAYON 1e-300) (HAUTEUR 1)))",
    "(SOLIDE s (BOITE b (DIMENSIONS 1 (1 / 1e-320) 1)))",
    "(INCERTITUDE 0 0)",
    "(INCERTITUDE 1 0)",
    "(INCERTITUDE 1 200)",
])
def test_world_numbers_out_of_range_are_E601_or_E012(tmp_path, form):
    found = codes(world_text(tmp_path, form))
    assert {"E601", "E012"} & set(found), found


# -- constructs that reached unchecked assumptions ------------------------------------------------

def test_corriger_about_a_named_axis(tmp_path):
    """CORRIGER (SUIVANT (ROTATION :AXE arête-A1)): the edge gives the axis's point and direction."""
    result = compile_text(tmp_path, AA + "(SAISIR (r-robot SUR r-prise0)) (CORRIGER (face-F1 SUR face-B1) "
                                          "(SUIVANT (ROTATION :AXE arête-A1)) (AMPLITUDE 2))")
    assert "E999" not in codes(result)
    assert result.ir is not None


def test_via_a_frame_and_transformation(tmp_path):
    result = compile_text(tmp_path, AA + "(REALISER-S (r-robot SUR r1) (VIA (r-robot (TRANSLAT (0 0 1) 10))))")
    assert "E999" not in codes(result)
    assert result.ir is not None and result.ir.body[0].via  # the pose it passes by


@pytest.mark.parametrize("target", ["(r-robot SUR r3)", "(face-F1 SUR face-B1)"])
def test_via_a_relation_after_a_guarded_move(tmp_path, target):
    """After GARDE the tool's pose is known only at run time: the VIA point is solved from the last known
    pose, as the target is."""
    result = compile_text(tmp_path, AA + "(SAISIR (r-robot SUR r-prise0)) "
                          "(REALISER-S (r-robot SUR r1) (GARDE (face-F1 SUR face-B1))) "
                          f"(REALISER-S {target} (VIA (r-robot SUR r1)))")
    assert "E999" not in codes(result)


def test_parallel_lines_in_figure_3_4(tmp_path):
    result = compile_text(tmp_path, F34 + "(SAISIR (r-robot SUR r-prise)) "
                          "(REALISER-S (A.corps.axe-x SUR cale.prisme.arete-0-2))", "figure-3-4")
    assert "E999" not in codes(result)


def test_solve_parallel_lines_in_figure_3_4():
    from lmobj.compiler.solve_command import solve_situation

    outcome = solve_situation(EXAMPLES / "figure-3-4" / "figure-3-4.lmw",
                              "(A.corps.axe-x SUR cale.prisme.arete-0-2)", mover="A", method="auto")
    assert not outcome.internal_error, [d.message for d in outcome.diagnostics]
    assert outcome.ok


def test_realiser_c_already_in_contact(tmp_path):
    """A second REALISER-C of a contact that holds: the search still has somewhere to go (dis-max > 0)."""
    result = compile_text(tmp_path, AA + "(SAISIR (r-robot SUR r-prise0)) (REALISER-S (r-robot SUR r1)) "
                          "(REALISER-C (face-F1 SUR face-B1)) (REALISER-C (face-F1 SUR face-B1))")
    assert "E999" not in codes(result)


def test_nearly_parallel_planes_in_figure_3_2(tmp_path):
    """Solid A turned by 1e-7 degrees: its faces are parallel to B's to within rounding."""
    src = EXAMPLES / "figure-3-2"
    shutil.copy(src / "figure-3-2.lmo", tmp_path / "figure-3-2.lmo")
    world = (src / "figure-3-2.lmw").read_text(encoding="utf-8")
    start = world.index("(SOLIDE A")
    pose = world.index("(POSE", start)
    end = world.index("\n", pose)
    world = world[:pose] + "(POSE (330 -200 0) (ROT (0 1 0) 1e-7))" + world[end:]
    (tmp_path / "figure-3-2.lmw").write_text(world, encoding="utf-8")
    result = compile_program(tmp_path / "figure-3-2.lmo", target=None)
    assert "E999" not in codes(result)


# -- robot descriptions ---------------------------------------------------------------------------

def _urdf_world(tmp_path: Path, urdf: str) -> Path:
    from lmobj.compiler.robot import resolve_urdf

    builtin = resolve_urdf("builtin:lmobj-arm6", tmp_path)[0].read_text(encoding="utf-8")
    text = builtin[:3000] if urdf == "truncated" else builtin.replace('lower="', 'lower="nan" x="')
    (tmp_path / "r.urdf").write_text(text, encoding="utf-8")
    (tmp_path / "p.lmw").write_text('(ROBOT p (URDF "r.urdf") (OUTIL r-robot))\n', encoding="utf-8")
    (tmp_path / "p.lmo").write_text("(REALISER-S (r-robot (TRANSLAT (0 0 1) 1)))\n", encoding="utf-8")
    return tmp_path / "p.lmo"


@pytest.mark.parametrize("urdf", ["truncated", "nan-limits"])
def test_an_unusable_urdf_is_E403_in_the_world_pass(tmp_path, urdf):
    """Both passed --check's front end and then ended the compilation in an internal error."""
    from lmobj.compiler.pipeline import check_program

    path = _urdf_world(tmp_path, urdf)
    front = check_program(path, stop_after="world")
    assert codes(front) == ["E403"]
    assert located(front, "E403") == (1, 10)
    assert codes(compile_program(path, target="lm")) == ["E403"]


# -- lmobj run's options --------------------------------------------------------------------------

@pytest.mark.parametrize("option", [
    ["--seed=-1"], ["--seed", str(2 ** 63)], ["--noise", "1e300"], ["--noise", "nan"], ["--acceleration", "1e-6"],
    ["--acceleration", "inf"], ["--trials", "1000000000000"], ["--trials", "0"], ["--jobs", "100000"],
    ["--displace", "coin=nan,0,0"], ["--displace", "coin=1e300,0,0"], ["--uncertainty", "1e300,1"],
    ["--grasp-error", "1,400"], ["--gui-hold", "1e300"],
])
def test_run_options_out_of_range_are_usage_errors(option, capsys):
    """Each ended in an internal error, a MemoryError, a NaN in the report or a run that never ends."""
    from lmobj.compiler.cli import lmobj_main

    with pytest.raises(SystemExit) as e:
        lmobj_main(["run", str(EXAMPLES / "cube" / "cube.lmo"), *option])
    assert e.value.code == 2
    assert "Traceback" not in capsys.readouterr().err


def test_a_fixed_solid_around_the_robots_start_is_E954(tmp_path):
    """The run used to end in an internal error: the simulator cannot start inside a solid."""
    world = (EXAMPLES / "annexe-a" / "annexe-a.lmw").read_text(encoding="utf-8")
    wall = "(SOLIDE mur FIXE (POSE (506 0 240)) (BOITE b (DIMENSIONS 120 120 120)))\n"
    (tmp_path / "annexe-a.lmw").write_text(world + wall, encoding="utf-8")
    path = tmp_path / "p.lmo"
    path.write_text(AA + "(REALISER-S (r-robot (TRANSLAT (0 0 1) 1)))\n", encoding="utf-8")
    result = compile_program(path, target="lm")
    assert "E954" in codes(result)
    d = next(d for d in result.diagnostics if d.code == "E954")
    assert d.span.file.name.endswith("annexe-a.lmw") and d.span.text == "mur"
    (tmp_path / "annexe-a.lmw").write_text(world + wall.replace("(506 0 240)", "(506 0 600)"), encoding="utf-8")
    assert "E954" not in codes(compile_program(path, target="lm"))


# -- model files read by RESTAURATION-BASE ----------------------------------------------------------

@pytest.mark.parametrize("content", [
    b'{"format": "lmobj-model/1", "solids": 3', b"[1, 2]", b"\xff\xfe", b'{"format": "lmobj-model/1", "solids": []}',
    b'{"format": "lmobj-model/1", "solids": {"bloc": {"position": [1, 2], "quaternion": [1, 0, 0, 0]}}}',
    b'{"format": "lmobj-model/1", "solids": {"bloc": {"position": [1, 2, 3], "quaternion": [0, 0, 0, 0]}}}',
    b'{"format": "lmobj-model/1", "solids": {"bloc": {"position": [1, 2, 1e999], "quaternion": [1, 0, 0, 0]}}}',
    b'{"format": "lmobj-model/1", "solids": {"bloc": 7}}', None,  # None: a directory of that name
], ids=["truncated", "a-list", "not-utf8", "solids-a-list", "two-numbers", "zero-quaternion", "infinite", "not-a-pose",
        "a-directory"])
@pytest.mark.parametrize("target", ["lmo", "lm"])
def test_a_malformed_model_file_stops_the_run_at_the_restore(tmp_path, content, target):
    """It ended in an internal error (exit 4, no report) in the IR executor: now both the IR and the LM
    stop at the RESTAURATION-BASE (CHARGER) with what is wrong with the file, and the report says so."""
    import json

    from lmobj.compiler.cli import lmobj_main

    shutil.copy(EXAMPLES / "annexe-a" / "annexe-a.lmw", tmp_path)
    program = tmp_path / "p.lmo"
    program.write_text(AA + '(RESTAURATION-BASE "m.lmm")\n(FIN-GEO)\n', encoding="utf-8")
    if content is None:
        (tmp_path / "m.lmm").mkdir()
    else:
        (tmp_path / "m.lmm").write_bytes(content)
    if target == "lm":
        result = compile_program(program, target="lm", emit_src=True)
        program = tmp_path / "p.lm"
        program.write_text(result.output, encoding="utf-8")
    report = tmp_path / "r.json"
    assert lmobj_main(["run", str(program), "--report", str(report)]) == 3
    failure = json.loads(report.read_text(encoding="utf-8"))["failure"]
    assert "m.lmm" in failure["message"]
    assert failure.get("source_line", failure["line"]) == 2


@pytest.mark.parametrize("text, where", [
    ("(I = (1 / 0))", "0"), ("(I = 2.0) (I = (I / (2 - 2)))", "(2 - 2)"),
    ("(REALISER-S (r-robot (TRANSLAT (0 0 1) (Fz / 0))))", "0"),
])
def test_a_division_by_a_constant_zero_is_E509_at_the_divisor(tmp_path, text, where):
    """`(1 / 0)` compiled, and every run stopped there (exit 3): it fails whatever the inputs."""
    result = compile_text(tmp_path, AA + text)
    assert codes(result) == ["E509"]
    assert located(result, "E509") == (2, text.rindex(where) + 1)
    assert result.output is None
