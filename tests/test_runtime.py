"""End-to-end runs in PyBullet (docs/runtime.md): the examples reach their goals, without and with pose
uncertainty; failures stop at the right line with the report written; the sensor is real."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import sampled
from lmobj.compiler.geometry import Pose, concat
from lmobj.compiler.pipeline import compile_program
from lmobj.runtime.executor import Options
from lmobj.runtime.run import execute

ROOT = Path(__file__).resolve().parent.parent
EX = ROOT / "examples"
HERE = Path(__file__).resolve().parent / "runtime"


def run(path: Path, tmp_path: Path, **options):
    r = compile_program(path, target=None, allow=(EX,))  # tests/runtime/ programs use the examples' worlds
    assert r.ok, r.diagnostics
    return execute(r.ir, r.world, Options(**options), model_dir=tmp_path)


def pose(d: dict) -> Pose:
    return Pose.from_quaternion(d["quaternion"], d["position"])


def error(a: Pose, b: Pose) -> tuple[float, float]:
    cos = max(-1.0, min(1.0, (float(np.trace(a.R.T @ b.R)) - 1.0) / 2.0))
    return float(np.linalg.norm(a.t - b.t)), math.degrees(math.acos(cos))


def corner_error(report) -> tuple[float, float]:
    """The true cube against the true corner's target: centre (20, 20, 20) in `coin`, axes parallel."""
    coin = pose(report.true_final["coin"])
    return error(pose(report.true_final["bloc"]), concat(Pose.from_translation([20, 20, 20]), coin))


@pytest.mark.parametrize("program,uncertainty,seed", sampled(
    [(p, u, s) for p in ("simplifie", "planifie") for u, s in (((0.0, 0.0), 0), ((1.0, 1.0), 0), ((1.0, 1.0), 1))],
    lambda v: v in (("simplifie", (1.0, 1.0), 0), ("planifie", (1.0, 1.0), 1))))
def test_annexe_a_ends_in_the_corner(program, uncertainty, seed, tmp_path):
    report = run(EX / "annexe-a" / f"{program}.lmo", tmp_path, uncertainty=uncertainty, seed=seed)
    assert report.status == "ok", report.failure
    if uncertainty != (0.0, 0.0):  # the fixture really was somewhere else
        dist, ang = error(pose(report.true_start["coin"]), Pose.from_quaternion([0.98480775, 0, 0, 0.17364818],
                                                                               [450, -150, 10]))
        assert dist > 0.001 and ang > 0.05, (dist, ang)
    dist, ang = corner_error(report)
    assert dist < 0.5 and ang < 0.5, (dist, ang)


@pytest.mark.parametrize("seed,corrected", sampled([(6, True), (2, False), (3, True)], lambda v: v[0] != 3))
def test_goujon_inserts_the_peg_under_uncertainty(seed, corrected, tmp_path):
    """Seeds 6 and 3 put the peg on the chamfer (it is corrected); seed 2 close enough to go in at once."""
    report = run(EX / "goujon" / "goujon.lmo", tmp_path, uncertainty=(1.0, 1.0), seed=seed)
    assert report.status == "ok", report.failure
    corrections = [r for r in report.instructions if r.instr == "CORRIGER" and r.outcome == "ok"]
    assert bool(corrections) == corrected, "the run shows CORRIGER iterations when the peg met the chamfer"
    plate, peg = pose(report.true_final["plaque"]), pose(report.true_final["goujon"])
    tip, bottom = peg.apply([0, 0, -30]), plate.apply([0, 0, -25])
    axis_offset = np.max(np.abs(plate.inverse().apply(peg.t)[:2]))  # along the hole's sides
    assert abs(tip[2] - bottom[2]) < 0.5, tip - bottom  # at the bottom of the hole
    assert axis_offset < 0.6  # inside it (0.5 mm clearance)


def test_cube_is_placed(tmp_path):
    report = run(EX / "cube" / "cube.lmo", tmp_path)
    assert report.status == "ok", report.failure
    dist, ang = error(pose(report.true_final["cube"]), Pose.identity().from_translation([450, 200, 25]))
    assert dist < 1.0 and ang < 0.5


@pytest.mark.parametrize("example", sampled(["bas-niveau/bas-niveau", "figure-3-2/figure-3-2", "figure-3-4/figure-3-4"],
                                             lambda e: not e.startswith("bas-niveau")))
def test_other_examples_run_to_their_end(example, tmp_path):
    report = run(EX / f"{example}.lmo", tmp_path)
    assert report.status == "ok", report.failure
    r = compile_program(EX / f"{example}.lmo", target=None)
    final = dict(r.ir.final_model)
    # without uncertainty the run-time model ends as the compiler's (the robot reached every target). The
    # true poses are not compared: bas-niveau restores its start model, and the figures' placements are
    # solver cases, not stable rests (figure 3.2's block stands on a corner on an inclined edge, past the
    # top face: released, it slides)
    observed = report.model_final
    for name, p in observed.items():
        if name in final and final[name] is not None and name != r.ir.tool:
            dist, ang = error(pose(p), final[name])
            assert dist < 1.5 and ang < 1.0, (name, dist, ang)


def test_sensing_is_real_force_stays_below_threshold_until_contact(tmp_path):
    """The first REALISER-C of the simplified Annexe A (line 11): Fz is about 0 while the cube descends,
    then passes −(15 + 3) N once it touches the floor."""
    report = run(EX / "annexe-a" / "simplifie.lmo", tmp_path)
    fz = [row[2 + 2] for row in report.trace if row[1] == 11]
    k = next(i for i, v in enumerate(fz) if v <= -18.0)
    assert k >= 5, "some steps without contact first"
    assert all(abs(v) < 1.0 for v in fz[: k - 2]), fz[:k]
    assert fz[k] <= -18.0


def test_forced_failure_exits_3_at_the_line_with_the_report(tmp_path):
    out = tmp_path / "run.json"
    p = subprocess.run([sys.executable, "-m", "lmobj.runtime", "run", str(EX / "annexe-a" / "simplifie.lmo"),
                        "--displace", "coin=0,0,-20", "--report", str(out)], capture_output=True, text=True)
    assert p.returncode == 3, p.stderr
    assert "simplifie.lmo:11:1: error: REALISER-C failed: no contact within dis-max 6.0 mm along +z" in p.stderr
    report = json.loads(out.read_text())
    assert report["status"] == "failed" and report["failure"]["line"] == 11
    assert report["instructions"][-1]["outcome"] == "failed" and report["instructions"][-1]["line"] == 11
    assert set(report["true_final"]) >= {"bloc", "coin", "pince"}
    assert report["true_final"]["coin"]["position"][2] == pytest.approx(-10.0, abs=1e-6)


def test_cli_run_ok_and_usage_errors(tmp_path):
    p = subprocess.run([sys.executable, "-m", "lmobj.runtime", "run", str(EX / "cube" / "cube.lmo"),
                        "--history", str(tmp_path / "h.txt")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "ran to its end" in p.stdout
    assert (tmp_path / "h.txt").read_text().splitlines()[1] == "(LIER pince cube)"
    bads = [["--uncertainty", "1"], ["--displace", "nowhere=1,2,3"], ["--trials", "0"], ["--acceleration", "-1"],
            ["--report", str(tmp_path / "no" / "r.json")], ["--rerun", str(tmp_path)]]
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        bads.append(["--gui"])  # headless: a clear error, not PyBullet killing the process
    for bad in bads:
        p = subprocess.run([sys.executable, "-m", "lmobj.runtime", "run", str(EX / "cube" / "cube.lmo"), *bad],
                           capture_output=True, text=True)
        assert p.returncode == 2, (bad, p.stderr)
        assert "Traceback" not in p.stderr


def test_second_robot_from_pybullet_data(tmp_path):
    """A KUKA iiwa (7 joints) from pybullet_data instead of the built-in arm."""
    report = run(HERE / "kuka.lmo", tmp_path)
    assert report.status == "ok", report.failure
    dist, ang = error(pose(report.true_final["pince"]), Pose.from_quaternion([0, 1, 0, 0], [550, 100, 250]))
    assert dist < 1.0 and ang < 0.5, (dist, ang)
    dist, _ = error(pose(report.true_final["boite"]), Pose.from_translation([550, 100, 20]))
    assert dist < 1.5


def test_same_seed_same_run(tmp_path):
    a = run(EX / "goujon" / "goujon.lmo", tmp_path, uncertainty=(1.0, 1.0), seed=4).to_json(with_trace=True)
    b = run(EX / "goujon" / "goujon.lmo", tmp_path, uncertainty=(1.0, 1.0), seed=4).to_json(with_trace=True)
    for d in (a, b):
        d.pop("wall_time_s")
    assert a == b


def test_effort_supprimer_c_and_model_files(tmp_path):
    """EFFORT presses until |Fz| passes 60 N; SUPPRIMER-C lifts the cube off (no contact force left);
    SAUVEGARDE-BASE writes a model file that RESTAURATION-BASE reads back into the run-time model."""
    report = run(HERE / "effort.lmo", tmp_path)
    assert report.status == "ok", report.failure
    by_node = {r.node: r for r in report.instructions}
    effort = by_node["Effort"]
    assert effort.peak_force > 60.0 and effort.detail["pushed_mm"] > 0
    rows = [r for r in report.trace if r[1] == by_node["BreakContact"].line]
    assert abs(rows[-1][4]) < 1.0, "the contact is broken at the end of SUPPRIMER-C"
    saved = json.loads((tmp_path / "depart.lmm").read_text())
    assert saved["format"] == "lmobj-model/1"
    assert saved["solids"]["bloc"]["position"] == pytest.approx([350, 200, 20], abs=1e-6)
    # the run-time model is the restored one; the cube itself stays where it was put
    assert report.model_final["bloc"]["position"] == pytest.approx([350, 200, 20], abs=1e-6)
    assert report.true_final["bloc"]["position"][2] == pytest.approx(30.0, abs=0.5)


def test_runtime_solve_on_the_run_time_model(tmp_path):
    """After a COND that may move the cube, (face-F1 SUR face-B1) is solved at run time."""
    r = compile_program(HERE / "runtime-solve.lmo", target=None, allow=(EX,))
    assert any(type(n).__name__ == "RuntimeSolve" for n in r.ir.body)
    report = run(HERE / "runtime-solve.lmo", tmp_path)
    assert report.status == "ok", report.failure
    solve = next(i for i in report.instructions if i.node == "RuntimeSolve")
    assert solve.outcome == "ok"
    coin = pose(report.true_final["coin"])
    cube = coin.inverse().apply(pose(report.true_final["bloc"]).t)
    assert cube[2] == pytest.approx(20.0, abs=0.3)  # its bottom on the corner's floor


def test_sensor_noise_is_seeded(tmp_path):
    a = run(EX / "cube" / "cube.lmo", tmp_path, noise=0.5, seed=1)
    b = run(EX / "cube" / "cube.lmo", tmp_path, noise=0.5, seed=1)
    quiet = run(EX / "cube" / "cube.lmo", tmp_path, seed=1)
    fz = [r[4] for r in a.trace]
    assert fz == [r[4] for r in b.trace]
    assert np.std([r[4] for r in a.trace[:20]]) > 0.1 and all(r[4] == 0 for r in quiet.trace[:20])


@pytest.mark.slow  # the campaign tests of test_campaign.py run in the default suite
def test_trials_print_a_success_table():
    p = subprocess.run([sys.executable, "-m", "lmobj.runtime", "run", str(EX / "cube" / "cube.lmo"), "--trials", "2",
                        "--uncertainty", "1,1"], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "| 0 | ok |" in p.stdout and "| 1 | ok |" in p.stdout and "success: 2/2 (100.0 %)" in p.stdout
    assert "trials: 2/2" in p.stderr


def test_friction_opposes_sliding_in_the_sensor_reading():
    """Press the grasped cube on the table, then slide it along the tool's +x: the friction the sensor
    reads is along −x (a filtered PyBullet query would give it the wrong sign)."""
    from lmobj.runtime.executor import Executor
    from lmobj.runtime.run import connect

    r = compile_program(EX / "cube" / "cube.lmo", target=None)
    ex = Executor(r.ir, r.world, connect(), Options())
    for n in r.ir.body[:4]:  # approach, grasp move, close, bind: the cube is held on the table
        ex.node(n)
    tool = ex.tool_cmd
    for _ in range(40):  # press down (tool +z) until 20 N
        if ex.wrench[2] < -20:
            break
        tool = Pose(tool.R, tool.t + tool.R @ np.array([0, 0, 0.05]))
        ex.servo(tool)
    assert ex.wrench[2] < -20
    readings = []
    for _ in range(20):  # slide 2 mm along the tool's +x
        tool = Pose(tool.R, tool.t + tool.R @ np.array([0.1, 0, 0]))
        readings.append(ex.servo(tool).copy())
    fx = np.array([w[0] for w in readings[5:]])
    fz = np.array([w[2] for w in readings[5:]])
    assert np.all(fx < 0), fx
    assert np.all(np.abs(fx) <= 0.3 * np.abs(fz) * 1.2)  # Coulomb: |Ft| ≤ µ |Fn|, µ = 0.3


@pytest.mark.parametrize("seed", sampled(range(8), lambda s: s in (0, 3)))
def test_random_programs_run_without_internal_errors(seed, tmp_path):
    """The lowering fuzz's random programs (contacts, corrections, loops, saves) under uncertainty: each
    runs to its end or stops with a located RunFailure — never another exception."""
    from test_lower_fuzz import WORLD, program

    path = tmp_path / "p.lmo"
    shutil.copy(WORLD, tmp_path / WORLD.name)  # INIT-GEO's world is read beside the program
    path.write_text(f'(INIT-GEO "{WORLD.name}")\n' + program(seed), encoding="utf-8")
    r = compile_program(path, target=None)
    if not r.ok:
        pytest.skip("the lowering refuses this one (E901/E903)")
    report = execute(r.ir, r.world, Options(uncertainty=(1.0, 1.0), seed=seed), model_dir=tmp_path)
    assert report.status in ("ok", "failed")
    if report.status == "failed":
        assert report.failure["line"] and report.failure["message"]


def test_cylinders_compound_solids_and_solids_without_components(tmp_path):
    """A cylinder and a box-plus-hull solid are picked and placed; a solid without components is only
    in the model (its frame is still a target)."""
    report = run(HERE / "shapes.lmo", tmp_path)
    assert report.status == "ok", report.failure
    assert "repere-seul" not in report.true_final and "repere-seul" in report.model_final
    for name, target in (("rouleau", [550, -150, 25]), ("coin-l", [550, 150, 10])):
        final = pose(report.true_final[name])
        tilt = math.degrees(math.acos(min(1.0, float(final.R[2, 2]))))  # standing upright (a turn about
        dist = float(np.linalg.norm(final.t - target))                   # the vertical does not matter)
        assert dist < 1.0 and tilt < 0.5, (name, dist, tilt)
    dist, _ = error(pose(report.true_final["pince"]), Pose.from_quaternion([0, 1, 0, 0], [500, 0, 150]))
    assert dist < 1.0


def test_supprimer_c_keeps_its_maintained_contacts(tmp_path):
    """Leaving the wall (Fx back to about 0) while the floor contact is made again (Fz past −15 N)."""
    report = run(HERE / "supprimer.lmo", tmp_path)
    assert report.status == "ok", report.failure
    line = next(r.line for r in report.instructions if r.node == "BreakContact")
    last = [row for row in report.trace if row[1] == line][-1]  # the reading at the end of SUPPRIMER-C
    fx, fz = last[2], last[4]
    assert abs(fx) < 3.0 and fz < -15.0, (fx, fz)


def test_the_grasp_holds_rigidly_under_50_newtons():
    """Thesis §4.1.1's rigid link: the cube pressed sideways against the corner's wall with 50 N moves
    at most 0.02 mm and 0.1° in the gripper (the weld used to yield 0.07 mm and 0.3°)."""
    from lmobj.runtime.executor import Executor
    from lmobj.runtime.run import connect

    r = compile_program(EX / "annexe-a" / "simplifie.lmo", target=None)
    ex = Executor(r.ir, r.world, connect(), Options())
    for n in r.ir.body:  # up to the floor contact: the cube held, on the floor, near the wall B2
        ex.node(n)
        if type(n).__name__ == "Contact":
            break

    def held():
        return concat(ex.sim.solid_pose("bloc"), ex.ctl.measured_tool().inverse())
    before = held()
    tool = ex.ctl.tool_cmd
    for _ in range(400):  # towards the wall (the tool's −x) until it pushes back with 50 N
        if ex.ctl.wrench[0] > 50:
            break
        tool = Pose(tool.R, tool.t + tool.R @ np.array([-0.05, 0, 0]))
        ex.ctl.servo(tool)
    assert ex.ctl.wrench[0] > 50
    dist, ang = error(before, held())
    assert dist <= 0.02 and ang <= 0.1, (dist, ang)


def test_a_grasped_part_is_held_where_the_model_holds_it(tmp_path):
    """With no uncertainty, a 30 x 30 x 20 part grasped by its top and lifted 50 mm is in the gripper
    where the model has it, within 0.02 mm and 0.05°: a part resting on the table does not creep (it
    used to turn 0.09°/s about the vertical while waiting, and was grasped 0.13 mm and 0.37° off)."""
    shutil.copy(ROOT / "tests" / "conformance" / "pousse.lmw", tmp_path / "pousse.lmw")
    path = tmp_path / "prise.lmo"
    path.write_text('(INIT-GEO "pousse.lmw")\n(SAISIR (r-robot SUR cale.r-prise))\n'
                    "(REALISER-S (r-robot (TRANSLAT (0 0 -1) 50)))\n", encoding="utf-8")
    r = compile_program(path, target=None)
    assert r.ok, r.diagnostics
    report = execute(r.ir, r.world, Options(), model_dir=tmp_path)
    assert report.status == "ok", report.failure

    def held(poses):
        return concat(pose(poses["cale"]), pose(poses["pince"]).inverse())
    dist, ang = error(held(report.true_final), held(report.model_final))
    assert dist <= 0.02 and ang <= 0.05, (dist, ang)


def test_a_transfer_into_an_obstacle_is_a_failure(tmp_path):
    """A REALISER-S that sends the held cube 10 mm into the wall it touches stops with exit 3 at the
    instruction (before, it ran "ok" with 212 N on the wrist)."""
    program = (EX / "annexe-a" / "simplifie.lmo").read_text(encoding="utf-8")
    shutil.copy(EX / "annexe-a" / "annexe-a.lmw", tmp_path / "annexe-a.lmw")
    lines = program.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("(REALISER-C (face-F2 SUR face-B2)"))
    lines.insert(at + 2, "(REALISER-S (r-robot (TRANSLAT (-1 0 0) 10)))")
    path = tmp_path / "dans-le-mur.lmo"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    checked = compile_program(path, target=None)  # the static checks see the wall in the model
    assert [(d.code, d.span.line) for d in checked.diagnostics] == [("E952", at + 3)]
    r = compile_program(path, target=None, stop_after="lower")  # the simulator must find it by itself
    assert r.ok, r.diagnostics
    report = execute(r.ir, r.world, Options(), model_dir=tmp_path)
    assert report.status == "failed" and report.failure["line"] == at + 3, report.failure
    assert "an unexpected contact" in report.failure["message"] and "during a transfer" in report.failure["message"]


def test_uncertainty_moves_the_solids_in_all_six_degrees_of_freedom(tmp_path):
    from lmobj.runtime.controller import displaced

    rng = np.random.default_rng(0)
    moves = [displaced(Pose.identity(), rng, 1.0, 1.0) for _ in range(200)]
    ts = np.array([m.t for m in moves])
    axes = np.array([Pose(m.R, np.zeros(3)).quaternion()[1:] for m in moves])
    assert np.all(np.linalg.norm(ts, axis=1) <= 1.0 + 1e-12)
    assert all(np.abs(ts[:, k]).max() > 0.8 for k in range(3))  # along z too, not only in a plane
    assert all(np.abs(axes[:, k]).max() > 0.005 for k in range(3))  # tilts, not only turns about z
    angles = [math.degrees(2 * math.asin(min(1.0, float(np.linalg.norm(a))))) for a in axes]
    assert max(angles) <= 1.0 + 1e-9 and max(angles) > 0.9


def test_a_displaced_part_is_never_put_into_its_support():
    """The uncertainty may tilt and lower a movable part; it starts no lower than the model puts it (it
    then settles on its support), while a FIXE solid keeps its full six-degree displacement."""
    from lmobj.compiler.pipeline import check_world
    from lmobj.runtime.controller import _lowest, true_poses

    world = check_world(EX / "cube" / "cube.lmw").world
    cube = next(s for s in world.solids if s.name == "cube")
    table = next(s for s in world.solids if s.name == "table")
    lows, table_lows = [], []
    for seed in range(40):
        poses = true_poses(world, Options(uncertainty=(1.0, 1.0), seed=seed), np.random.default_rng(seed))
        lows.append(_lowest(cube, poses["cube"]) - _lowest(cube, cube.pose))
        table_lows.append(_lowest(table, poses["table"]) - _lowest(table, table.pose))
    assert min(lows) >= -1e-9 and max(lows) > 0.1
    assert min(table_lows) < -1.0  # the table is tilted and lowered: nothing lifts a FIXE solid


def test_the_grasp_error_holds_the_part_off(tmp_path):
    """--grasp-error 1,1: the cube sits up to 1 mm and 1° off in the gripper, in the gripper's plane."""
    from lmobj.runtime.executor import Executor
    from lmobj.runtime.run import connect

    r = compile_program(EX / "cube" / "cube.lmo", target=None)
    offsets = []
    for options in (Options(), Options(grasp_error=(1.0, 1.0), seed=3)):
        ex = Executor(r.ir, r.world, connect(), options)
        for n in r.ir.body[:4]:  # approach, grasp move, close, bind
            ex.node(n)
        ex.ctl.sim.step(20)
        offsets.append(concat(ex.sim.solid_pose("cube"), ex.ctl.measured_tool().inverse()))
    dist, ang = error(offsets[0], offsets[1])
    assert 0.05 < dist <= 1.05 and 0.02 < ang <= 1.05, (dist, ang)
    assert abs(offsets[1].t[2] - offsets[0].t[2]) < 0.05  # not into the support


def test_setpoints_have_the_controllers_resolution():
    """Two chains of products equal in exact arithmetic (the LM's, the IR executor's) differ in the last
    bits; the controller rounds them to the same setpoint: 1 nm, 10 decimals of the unit quaternion."""
    from lmobj.compiler.geometry import axis_angle_to_matrix
    from lmobj.runtime.controller import setpoint

    plate = Pose(axis_angle_to_matrix([0.3, -0.2, 1.0], 0.7), np.array([449.53301512, 100.07020604, 30.0683]))
    offset = Pose(axis_angle_to_matrix([1.0, 0.0, 0.0], math.pi), np.array([0.0, 0.0, 35.0]))
    moved = Pose(axis_angle_to_matrix([0.0, 0.0, 1.0], 1e-3), np.array([0.011, -0.027, 0.0]))
    a = concat(offset, concat(plate, moved))  # plate moved, then the offset in it
    b = concat(concat(offset, plate), moved)
    assert not (np.array_equal(a.t, b.t) and np.array_equal(a.R, b.R))  # the last bits differ
    sa, sb = setpoint(a), setpoint(b)
    assert np.array_equal(sa.t, sb.t) and np.array_equal(sa.R, sb.R)
    assert float(np.abs(sa.t - a.t).max()) <= 5e-7 and float(np.abs(sa.R - a.R).max()) < 1e-9
    assert np.array_equal(setpoint(sa).t, sa.t)


def test_the_start_is_where_the_parts_settled(tmp_path):
    """A part displaced 5 mm above its support falls onto it before the program starts; the report's
    true_start said where it was put (5 mm up), not where the program found it."""
    from lmobj.runtime.load import load
    from lmobj.runtime.run import execute_loaded

    loaded = load(EX / "annexe-a" / "simplifie.lmo")
    report = execute_loaded(loaded, Options(displace=(("bloc", (0.0, 0.0, 5.0)),)), model_dir=tmp_path)
    assert abs(report.true_start["bloc"]["position"][2] - 20.0) < 0.1, report.true_start["bloc"]


@pytest.mark.parametrize("target", ["ir", "lm"])
def test_a_transfer_that_pushes_a_loose_part_fails(tmp_path, target):
    """The held cube shoved a light 30 mm block 136 mm out of its way at a force the collision
    threshold never saw (0.4 N), and the run said ok. A transfer moves nothing but what the robot
    carries: the run stops there, naming what it moved. A part let go just before (LACHER) may fall."""
    from lmobj.runtime.load import load
    from lmobj.runtime.run import execute_loaded

    world = (EX / "annexe-a" / "annexe-a.lmw").read_text(encoding="utf-8")
    (tmp_path / "annexe-a.lmw").write_text(world + "(SOLIDE gene (POSE (350 130 15))\n"
                                           "  (BOITE corps (DIMENSIONS 30 30 30)))\n", encoding="utf-8")
    program = tmp_path / "p.lmo"
    program.write_text('(INIT-GEO "annexe-a.lmw")\n(SAISIR (r-robot SUR r-prise0))\n'
                       "(REALISER-S (r-robot (TRANSLAT (0 0 -1) 10)))\n"
                       "(REALISER-S (r-robot (TRANSLAT (0 1 0) 120)))\n(FIN-GEO)\n", encoding="utf-8")
    path = program
    if target == "lm":
        path = tmp_path / "p.lm"
        path.write_text(compile_program(program, target="lm", emit_src=True).output, encoding="utf-8")
    report = execute_loaded(load(path), Options(), model_dir=tmp_path)
    assert report.status == "failed", report.true_final["gene"]
    assert report.failure.get("source_line", report.failure["line"]) == 4
    assert "the transfer moved `gene`" in report.failure["message"]


def test_a_contact_places_the_model_of_what_it_touched(tmp_path):
    """§4.3.2 step 1: once made, the contact holds in the model too. The corner is 1.5 mm lower and 0.8 mm
    further along x than the model says; the three contacts find it, so the corner's run-time model is
    where the corner really is, up to how far the 15 N contacts press into it (0.20 mm; before, it stayed
    where the world file puts it, 1.7 mm off), and the move away after the release follows it."""
    report = run(EX / "annexe-a" / "simplifie.lmo", tmp_path, displace=(("coin", (0.8, 0.0, -1.5)),))
    assert report.status == "ok", report.failure
    dist, ang = error(pose(report.model_final["coin"]), pose(report.true_final["coin"]))
    assert dist < 0.3 and ang < 0.1, (dist, ang)
    away = pose(report.true_final["pince"]).t - pose(report.true_final["coin"]).t
    nominal = np.array([461.95345, -124.365745, 150.0]) - np.array([450.0, -150.0, 10.0])  # r3 from the corner
    assert np.linalg.norm(away - nominal) < 0.4, away - nominal  # nominal r3: 1.7 mm off


def test_goujon_finds_a_raised_plate_by_touching_it(tmp_path):
    """The plate 1.5 mm higher than the world file says (more than INCERTITUDE): the touch beside the hole
    places the plate's model where the peg found it, so the loop sees the chamfer where it really is, and
    the peg goes to the bottom of the real hole."""
    report = run(EX / "goujon" / "goujon.lmo", tmp_path, displace=(("plaque", (0.0, 0.0, 1.5)),))
    assert report.status == "ok", report.failure
    touch = next(r for r in report.instructions if r.instr == "REALISER-C")
    assert touch.line == 34  # (REALISER-C (bout-goujon SUR dessus-plaque))
    plate, model = pose(report.true_final["plaque"]), pose(report.model_final["plaque"])
    assert abs(plate.t[2] - model.t[2]) < 0.2, (plate.t, model.t)
    peg = pose(report.true_final["goujon"])
    assert abs(peg.apply([0, 0, -30])[2] - plate.apply([0, 0, -25])[2]) < 0.5  # at the bottom


def test_a_contact_places_what_is_assembled_to_what_it_touched(tmp_path):
    """A cap ASSEMBLER-ed to a block on a pedestal 1.5 mm lower than modelled: the touch of the block's top
    places the block and the cap, so the cap's relation to the block is true just after it and the move
    above the cap goes above the real cap (before, the cap's model stayed 1.5 mm off, its VRF was false)."""
    report = run(ROOT / "tests" / "contact" / "assemble.lmo", tmp_path, displace=(("socle", (0.0, 0.0, -1.5)),))
    assert report.status == "ok", report.failure
    assert [r.outcome for r in report.instructions if r.instr == "VRF-SITUATION"] == ["true"]
    for solid in ("bloc", "chapeau"):
        dist, ang = error(pose(report.model_final[solid]), pose(report.true_final[solid]))
        assert dist < 0.2 and ang < 0.1, (solid, dist, ang)
    above = pose(report.true_final["pince"]).t - pose(report.true_final["chapeau"]).t
    assert np.linalg.norm(above - [0.0, 0.0, 40.0]) < 0.3, above


def test_planifie_leaves_the_corner_where_it_is(tmp_path):
    """planifie's third step turns the cube about an imposed axis until its edge meets the floor: the turn
    stops when the edge's far end touches, 0.9° short of the edge lying flat. Such a contact does not place
    the corner: placed, the corner's model turned 1.2° and the move away after the release went 2.3 mm off."""
    report = run(EX / "annexe-a" / "planifie.lmo", tmp_path)
    assert report.status == "ok", report.failure
    dist, ang = error(pose(report.model_final["coin"]), pose(report.true_final["coin"]))
    assert dist < 0.2 and ang < 0.1, (dist, ang)
    away = json.loads(compile_program(EX / "annexe-a" / "planifie.lmo", target="ir").output)["final_model"]["pince"]
    dist, ang = error(pose(report.true_final["pince"]), pose(away))
    assert dist < 0.2 and ang < 0.1, (dist, ang)
