"""What is compiled is what runs: the LM a program compiles to and its IR, each run from its file on the
same seed and uncertainty, end the same way — the same outcome, failing at the same source line, and the
true poses of every solid and of the tool within 0.2 mm and 0.2° (docs/lm.md; a solid released
where it cannot rest is compared by the commands that moved it, ``FALLING``).

A representative set runs in the default suite; ``-m slow`` runs every example on several seeds, the
programs of ``tests/conformance/`` (a turned and tilted corner, a box that is not a cube, a turned plate
under the chamfer loop, EFFORT, SUPPRIMER-C, loops and conditions with corrections) and random programs.
``benchmarks/conformance.py`` measures the agreement on all examples × 20 seeds."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import EXAMPLES, ROOT, sampled
from lmobj.compiler.pipeline import compile_program
from lmobj.runtime.executor import Options
from lmobj.runtime.load import load
from lmobj.runtime.run import execute_loaded

HERE = ROOT / "tests" / "conformance"
POS_MM, ANG_DEG = 0.2, 0.2


def pose_error(a: dict, b: dict) -> tuple[float, float]:
    """(mm, degrees) between two report poses."""
    dist = float(np.linalg.norm(np.subtract(a["position"], b["position"])))
    qa, qb = np.array(a["quaternion"], float), np.array(b["quaternion"], float)
    c = min(1.0, abs(float(np.dot(qa / np.linalg.norm(qa), qb / np.linalg.norm(qb)))))
    return dist, math.degrees(2.0 * math.atan2(math.sqrt(max(0.0, 1.0 - c * c)), c))


def run_both(program: Path, tmp_path: Path, *, world: Path | None = None, **options):
    """Compile ``program`` to LM and to IR JSON files, run each from its file; the two reports."""
    reports = {}
    for target, suffix in (("ir", ".json"), ("lm", ".lm")):
        r = compile_program(program, target=target, world=world, emit_src=True, out_dir=tmp_path)
        assert r.ok, [(d.code, d.message) for d in r.diagnostics]
        path = tmp_path / (program.stem + suffix)
        path.write_text(r.output, encoding="utf-8")
        loaded = load(path)
        assert loaded.ok, ([(d.code, d.message) for d in loaded.diagnostics], loaded.error)
        model_dir = tmp_path / target
        model_dir.mkdir(exist_ok=True)
        reports[target] = execute_loaded(loaded, Options(**options), model_dir=model_dir)
    return reports["ir"], reports["lm"]


#: solids released where they cannot rest (docs/runtime.md, "Known limits": figure-3-4's bar falls off the
#: inclined edge, about 100 mm and 90° from the model): where a fall ends depends on the smallest
#: differences (the two files' numbers agree to 1e-10; with the friction anchors' stick and slip the IR and
#: LM runs end 0.04–0.21 mm and 0.30–0.34° apart). Their commands are compared instead: the tool's trace
#: (time and wrist wrench at every control step) is the same, and the solid within FALLEN_MM / FALLEN_DEG.
FALLING = {"figure-3-4": {"A"}}
FALLEN_MM, FALLEN_DEG = 2.0, 2.0


def assert_conform(ir, lm) -> None:
    assert (ir.status, ir.input, lm.input) == (lm.status, "ir", "lm"), (ir.failure, lm.failure)
    if ir.status != "ok":  # the same source line: the IR node's, the LM's ECHEC (or its --emit-src mark)
        assert ir.failure["line"] == lm.failure.get("source_line"), (ir.failure, lm.failure)
    assert set(ir.true_final) == set(lm.true_final)
    falling = FALLING.get(ir.program, set())
    if falling:  # the same (time, wrench) at every control step; the lines are each file's own
        assert [(r[0],) + tuple(r[2:]) for r in ir.trace] == [(r[0],) + tuple(r[2:]) for r in lm.trace]
    for name, pose in ir.true_final.items():
        dist, ang = pose_error(pose, lm.true_final[name])
        if name in falling:
            assert dist <= FALLEN_MM and ang <= FALLEN_DEG, (name, dist, ang)
        else:
            assert dist <= POS_MM and ang <= ANG_DEG, (name, dist, ang)


REPRESENTATIVE = sampled([  # the last in the default suite (goujon: the test below); all and more under -m slow
    (EXAMPLES / "goujon" / "goujon.lmo", 6),  # the chamfer loop: TANTQUE, COND, CORRIGER, guards
    (EXAMPLES / "annexe-a" / "planifie.lmo", 1),  # SUIVANT translations and rotations, MAINTENIR
    (HERE / "simplifie-incline.lmo", 0),  # a corner turned 35° and tilted 6°
    (HERE / "effort-supprimer.lmo", 1),  # EFFORT, SUPPRIMER-C, corrections in a loop and a COND, models
], lambda v: v[0].stem == "effort-supprimer")


@pytest.mark.parametrize("program,seed", REPRESENTATIVE, ids=lambda p: getattr(p, "stem", str(p)))
def test_lm_and_ir_end_the_same(program, seed, tmp_path):
    ir, lm = run_both(program, tmp_path, uncertainty=(1.0, 1.0), seed=seed)
    assert ir.status == "ok", ir.failure
    assert_conform(ir, lm)


def test_goujon_lm_loop_converges_under_uncertainty_as_the_ir_does(tmp_path):
    """The peg lands on the chamfer (seed 3): the LM corrects the plate's frame and the targets on it,
    so its loop converges, with the IR's corrections."""
    ir, lm = run_both(EXAMPLES / "goujon" / "goujon.lmo", tmp_path, uncertainty=(1.0, 1.0), seed=3)
    assert ir.status == lm.status == "ok", (ir.failure, lm.failure)
    corrections = [r for r in ir.instructions if r.instr == "CORRIGER" and r.outcome == "ok"]
    assert corrections
    lm_moves = [r for r in lm.instructions if r.instr == "DEPLACER" and r.source_line == corrections[0].line]
    assert lm_moves, "the LM's correction moves carry the CORRIGER's source line"
    assert_conform(ir, lm)


def test_the_two_artifacts_command_the_same_setpoints(tmp_path):
    """Seed 1 runs goujon's loop through 37 corrections; the LM computes the plate's corrected frame
    (by the touch, then by each correction) and the targets on it by its own products, one ulp away from
    the IR executor's. Unrounded, that ulp grew to 0.30 mm / 0.32° at the end; at the controller's
    setpoint resolution both run alike."""
    ir, lm = run_both(EXAMPLES / "goujon" / "goujon.lmo", tmp_path, uncertainty=(1.0, 1.0), seed=1)
    assert ir.status == lm.status == "ok", (ir.failure, lm.failure)
    assert sum(r.instr == "CORRIGER" for r in ir.instructions) >= 5
    for name, pose in ir.true_final.items():
        dist, ang = pose_error(pose, lm.true_final[name])
        assert dist <= 1e-5 and ang <= 1e-4, (name, dist, ang)


def test_a_failure_stops_both_at_the_same_line(tmp_path):
    """The corner 20 mm lower than the model: the first contact (line 11) finds nothing in both."""
    ir, lm = run_both(EXAMPLES / "annexe-a" / "simplifie.lmo", tmp_path, displace=(("coin", (0.0, 0.0, -20.0)),))
    assert ir.status == "failed" and ir.failure["line"] == 11
    assert "no contact within dis-max" in lm.failure["message"] and lm.failure["instr"] == "ECHEC"
    assert_conform(ir, lm)


ALL = [(p, s) for p in sorted(EXAMPLES.glob("*/*.lmo")) for s in (0, 1, 2)] + \
      [(p, s) for p in sorted(HERE.glob("*.lmo")) for s in (0, 1, 2)]


@pytest.mark.slow
@pytest.mark.parametrize("program,seed", ALL, ids=lambda p: getattr(p, "stem", str(p)))
def test_every_program_conforms(program, seed, tmp_path):
    ir, lm = run_both(program, tmp_path, uncertainty=(1.0, 1.0), seed=seed)
    assert_conform(ir, lm)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12))
def test_random_programs_conform_or_are_refused(seed, tmp_path):
    """Whatever the IR runs, the LM runs the same way — or the compiler refused it: E901/E903 (the LM
    cannot say it), E907/E908 (a contact kept that the new one breaks, or that is not made) or a static
    check (E951–E955: it would fail on the robot)."""
    from test_lower_fuzz import STATIC, WORLD, program

    path = tmp_path / "p.lmo"
    shutil.copy(WORLD, tmp_path / WORLD.name)  # INIT-GEO's world is read beside the program
    path.write_text(f'(INIT-GEO "{WORLD.name}")\n' + program(seed), encoding="utf-8")
    r = compile_program(path, target="lm")
    if not r.ok:
        assert {d.code for d in r.diagnostics if d.is_error} <= {"E901", "E903", "E907", "E908", *STATIC}, \
            r.diagnostics
        pytest.skip("the compiler refuses this one")
    ir, lm = run_both(path, tmp_path, uncertainty=(1.0, 1.0), seed=seed)
    assert_conform(ir, lm)


@pytest.mark.slow
def test_most_random_programs_are_run_not_refused(tmp_path):
    """The test above compares what it runs: at least half of its twelve programs compile (7 measured)."""
    from test_lower_fuzz import WORLD, program

    shutil.copy(WORLD, tmp_path / WORLD.name)
    compiled = 0
    for seed in range(12):
        path = tmp_path / f"p{seed}.lmo"
        path.write_text(f'(INIT-GEO "{WORLD.name}")\n' + program(seed), encoding="utf-8")
        compiled += compile_program(path, target="lm").ok
    assert compiled >= 6, compiled
