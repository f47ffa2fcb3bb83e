"""`lmobj run` as a user runs it: where its output goes (stdout: the summary; stderr or a file: the
diagnostics), the output files checked before any work, `-` for standard input, and the summary's
content (source instructions, poses with orientation, model-vs-true errors)."""

from __future__ import annotations

import json
import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT

CUBE_WORLD = EXAMPLES / "cube" / "cube.lmw"
SIMPLIFIE = EXAMPLES / "annexe-a" / "simplifie.lmo"


def lmobj(*args: str, cwd: Path = ROOT, input: str | None = None, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lmobj.runtime", *args], capture_output=True, text=True, cwd=cwd,
                          input=input if input is not None else "", timeout=timeout)


def tiny(tmp_path: Path, name: str = "p.lmo") -> Path:
    """A short program (one transfer, then FIN-GEO) on the cube's world: a run takes about a second."""
    path = tmp_path / name
    shutil.copy(CUBE_WORLD, tmp_path / CUBE_WORLD.name)
    path.write_text(f'(INIT-GEO "{CUBE_WORLD.name}")\n(REALISER-S (r-robot SUR r-au-dessus))\n(FIN-GEO)\n',
                    encoding="utf-8")
    return path


# -- the summary (no simulation) ----------------------------------------------------------------------

def test_roll_pitch_yaw_of_known_rotations():
    from lmobj.compiler.geometry import Pose
    from lmobj.runtime.summary import rpy_deg

    def q(axis, deg):
        return Pose.from_axis_angle(axis, math.radians(deg)).quaternion()

    assert rpy_deg([1, 0, 0, 0]) == pytest.approx((0, 0, 0))
    assert rpy_deg(q([0, 0, 1], 30)) == pytest.approx((0, 0, 30))
    assert rpy_deg(q([0, 1, 0], -20)) == pytest.approx((0, -20, 0))
    assert rpy_deg(q([1, 0, 0], 45)) == pytest.approx((45, 0, 0))
    assert abs(rpy_deg([0, 1, 0, 0])[0]) == pytest.approx(180)  # the tool pointing down


def test_pose_error_in_mm_and_degrees():
    from lmobj.compiler.geometry import Pose
    from lmobj.runtime.summary import pose_error

    a = {"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}
    b = Pose.from_axis_angle([0, 0, 1], math.radians(2.0), [3, 4, 0])
    assert pose_error(a, b) == pytest.approx((5.0, 2.0))
    assert pose_error(a, {"position": [0, 0, 0], "quaternion": [-1, 0, 0, 0]}) == pytest.approx((0.0, 0.0))


def test_steps_are_distinct_source_instructions():
    from types import SimpleNamespace

    from lmobj.runtime.summary import source_steps

    records = [SimpleNamespace(line=n, column=c) for n, c in [(5, 1), (6, 1), (6, 1), (6, 1), (7, 1), (6, 1)]]
    assert source_steps(SimpleNamespace(instructions=records)) == (3, 6)


# -- the command --------------------------------------------------------------------------------------

def test_summary_counts_source_instructions_and_shows_poses_with_orientation_and_errors(tmp_path):
    out = tmp_path / "r.json"
    r = lmobj("run", str(SIMPLIFIE), "--report", str(out))
    assert r.returncode == 0, r.stderr
    report = json.loads(out.read_text())
    nodes = len(report["instructions"])
    lines = len({e["line"] for e in report["instructions"]})
    head = r.stdout.splitlines()[0]
    assert f": {lines} instructions ({nodes} IR nodes)," in head, head
    assert lines == 9 and nodes > lines  # the eight steps (the lift included) and FIN-GEO; SAISIR is three nodes
    assert "world frame" in r.stdout and "roll" in r.stdout and "vs model" in r.stdout and "vs target" in r.stdout
    row = next(line for line in r.stdout.splitlines() if line.split()[:1] == ["bloc"])
    numbers = [float(x) for x in re.findall(r"-?\d+\.\d+", row)]
    pos = report["true_final"]["bloc"]["position"]
    assert numbers[:3] == pytest.approx(pos, abs=0.006)
    assert len(numbers) == 3 + 3 + 4  # position, roll pitch yaw, vs model (mm, °), vs target (mm, °)
    assert numbers[-2] < 0.5 and numbers[-1] < 0.5  # the cube is in the corner, as compiled


def test_no_pybullet_banner_and_help_of_noise(tmp_path):
    r = lmobj("run", str(tiny(tmp_path)))
    assert r.returncode == 0, r.stderr
    assert "pybullet build time" not in r.stdout + r.stderr
    assert r.stdout.startswith(f"ok: {tmp_path / 'p.lmo'} ran to its end: 2 instructions (2 IR nodes), ")
    assert r.stderr == ""
    h = lmobj("run", "--help")
    assert "N/10 N·m" in " ".join(h.stdout.split())


def test_json_diagnostics_go_to_standard_error_or_a_file(tmp_path):
    prog = tiny(tmp_path)
    r = lmobj("run", str(prog), "--diagnostics-format", "json")
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("ok: ") and json.loads(r.stderr) == {"diagnostics": []}
    bad = tmp_path / "bad.lmo"
    bad.write_text("(REALISR-S (a SUR b))\n", encoding="utf-8")
    r = lmobj("run", str(bad), "--diagnostics-format", "json")
    assert (r.returncode, r.stdout) == (1, "")
    assert [d["code"] for d in json.loads(r.stderr)["diagnostics"]] == ["E006"]
    diag = tmp_path / "d.json"
    r = lmobj("run", str(bad), "--diagnostics-format", "json", "--diagnostics-file", str(diag))
    assert (r.returncode, r.stdout, r.stderr) == (1, "", "")
    assert [d["code"] for d in json.loads(diag.read_text())["diagnostics"]] == ["E006"]
    human = tmp_path / "d.txt"
    r = lmobj("run", str(bad), "--diagnostics-file", str(human))
    assert (r.returncode, r.stdout, r.stderr) == (1, "", "")
    assert human.read_text().startswith(f"{bad}:1:2: error[E006]")


@pytest.mark.parametrize("option", ["--report", "--history", "--rerun", "--diagnostics-file"])
def test_output_problems_are_usage_errors_before_any_work(option, tmp_path):
    absent = tmp_path / "absent.lmo"  # never read: the usage error comes first
    r = lmobj("run", str(absent), option, str(tmp_path / "no" / "out"))
    assert r.returncode == 2 and r.stderr == \
        f"lmobj run: error: {option} {tmp_path / 'no' / 'out'}: folder {tmp_path / 'no'} does not exist\n"
    r = lmobj("run", str(absent), option, str(tmp_path))
    assert r.returncode == 2 and r.stderr == f"lmobj run: error: {option} {tmp_path} is a folder\n"
    prog = tiny(tmp_path)
    r = lmobj("run", str(prog), option, str(prog))
    assert r.returncode == 2 and r.stderr == f"lmobj run: error: {option} {prog} is the program itself\n"


def test_an_output_onto_the_world_the_program_names_is_refused_before_the_run(tmp_path):
    world = tmp_path / "w.lmw"
    world.write_text(CUBE_WORLD.read_text(encoding="utf-8"), encoding="utf-8")
    before = world.read_text()
    prog = tmp_path / "p.lmo"
    prog.write_text('(INIT-GEO "w.lmw")\n(REALISER-S (r-robot SUR r-au-dessus))\n', encoding="utf-8")
    r = lmobj("run", str(prog), "--report", str(world))
    assert r.returncode == 2 and "is the world file itself" in r.stderr and r.stdout == ""
    assert world.read_text() == before


def test_two_outputs_on_one_file_and_stdin_twice_are_usage_errors(tmp_path):
    prog = tiny(tmp_path)
    out = tmp_path / "same.json"
    r = lmobj("run", str(prog), "--report", str(out), "--history", str(out))
    assert r.returncode == 2 and "--report and --history name the same file" in r.stderr
    r = lmobj("run", "-", "--world", "-")
    assert r.returncode == 2 and "standard input" in r.stderr
    r = lmobj("run", str(prog), "--rerun", "-")
    assert r.returncode == 2 and "--rerun" in r.stderr


def test_program_from_standard_input_and_report_on_standard_output(tmp_path):
    text = tiny(tmp_path).read_text(encoding="utf-8")
    r = lmobj("run", "-", input=text, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.startswith("ok: <stdin> ran to its end: 2 instructions")
    r = lmobj("run", "-", "--report", "-", input=text, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["status"] == "ok"  # standard output carries the report only


def test_a_failed_run_prints_its_summary_and_the_failure(tmp_path):
    r = lmobj("run", str(SIMPLIFIE), "--displace", "coin=0,0,-20")
    assert r.returncode == 3
    assert r.stdout.startswith(f"failed: {SIMPLIFIE} stopped at line 11")
    assert "simplifie.lmo:11:1: error: REALISER-C failed" in r.stderr
    assert "coin" in r.stdout and "Traceback" not in r.stderr


def test_an_lm_program_counts_the_statements_that_acted(tmp_path):
    prog = tiny(tmp_path)
    lm = tmp_path / "p.lm"
    c = subprocess.run([sys.executable, "-m", "lmobj.compiler.cli", str(prog), "-o", str(lm)], capture_output=True,
                       text=True)
    assert c.returncode == 0, c.stderr
    r = lmobj("run", str(lm))
    assert r.returncode == 0, r.stderr
    assert re.match(rf"ok: {re.escape(str(lm))} ran to its end: \d+ LM statements acted on the cell, ", r.stdout)
    assert "vs target" not in r.stdout  # an LM program has no compiled final model


def test_orientation_column_matches_the_report(tmp_path):
    from lmobj.compiler.geometry import Pose
    from lmobj.runtime.summary import rpy_deg

    out = tmp_path / "r.json"
    r = lmobj("run", str(tiny(tmp_path)), "--report", str(out))
    assert r.returncode == 0, r.stderr
    report = json.loads(out.read_text())
    row = next(line for line in r.stdout.splitlines() if line.split()[:1] == ["pince"])
    numbers = [float(x) for x in re.findall(r"-?\d+\.\d+", row)]
    q = report["true_final"]["pince"]["quaternion"]
    expected = rpy_deg(q)
    got = numbers[3:6]
    R1 = Pose.from_quaternion(q).R
    # the same rotation (roll ±180 are one angle)
    assert np.allclose([math.cos(math.radians(a)) for a in got], [math.cos(math.radians(a)) for a in expected],
                       atol=1e-3), (got, expected, R1)
