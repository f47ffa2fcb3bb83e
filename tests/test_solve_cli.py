"""`lmobj solve`: its JSON (docs/solver.md's keys), its choices of mover, its errors."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import EXAMPLES
from lmobj.compiler.solve_command import solve_situation

ANNEXE = EXAMPLES / "annexe-a" / "annexe-a.lmw"
KEYS = {"mover", "transform_world", "rotation_center", "rotation_axis", "rotation_angle", "translation",
        "residuals", "dof_left", "method", "warnings", "entities"}


def lmobj(*args):
    code = "import sys; from lmobj.compiler.cli import lmobj_main; from lmobj.compiler.command import entry; sys.argv[0] = 'lmobj'; entry(lmobj_main)"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=120)


def test_json_has_the_keys_and_recomputes():
    r = lmobj("solve", "--world", str(ANNEXE), "--json", "((face-F1 SUR face-B1) (face-F2 SUR face-B2))")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert KEYS <= set(out)
    assert out["mover"] == ["bloc"] and out["dof_left"] == 1
    T = np.array(out["transform_world"])
    assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
    # transform_world is the motion x -> R (x - C) + C + t
    axis, angle = np.array(out["rotation_axis"]), out["rotation_angle"]
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    C, t = np.array(out["rotation_center"]), np.array(out["translation"])
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-9)
    np.testing.assert_allclose(T[:3, 3], C - R @ C + t, atol=1e-9)
    # the entities are enough to check the relations: apply T to the mover's and compare
    ents = {e["name"]: e for e in out["entities"]}
    f1, b1 = ents["bloc.face-F1"], ents["coin.face-B1"]
    assert (f1["kind"], f1["real"], f1["side"]) == ("plane", True, "mover") and b1["side"] == "fixed"
    assert len(f1["polygon"]) == 4 and "normal" in f1
    moved_normal = T[:3, :3] @ f1["normal"]
    np.testing.assert_allclose(moved_normal, -np.array(b1["normal"]), atol=1e-9)
    assert all(r["distance_mm"] <= 1e-9 and r["angle_rad"] <= 1e-9 for r in out["residuals"])


def test_human_output():
    r = lmobj("solve", "--world", str(ANNEXE), "(point-P1 SUR face-B1)")
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[:3] == ["mover: bloc", "method: isolated", "rotation: none"]
    assert "degrees of freedom left: 5" in r.stdout


def test_default_mover_is_the_tool_when_its_features_are_named():
    out = solve_situation(ANNEXE, "(r-robot SUR r0)")
    assert out.ok and out.result["mover"] == ["pince"]
    assert out.result["dof_left"] == 0 and out.result["entities"][0]["kind"] == "frame"


def test_explicit_mover_and_solver():
    out = solve_situation(ANNEXE, "((face-F1 SUR face-B1) (face-F2 SUR face-B2) (face-F3 SUR face-B3))",
                          mover="bloc", method="exact")
    assert out.ok and out.result["method"] == "exact" and out.result["dof_left"] == 0
    # the cube's centre ends at (20 20 20) in the corner's frame
    T = np.array(out.result["transform_world"])
    from lmobj.compiler.diagnostics import Diagnostics
    from lmobj.compiler.pipeline import load_world
    world = load_world(ANNEXE, Diagnostics())
    centre = T[:3, :3] @ world.solid("bloc").pose.t + T[:3, 3]
    np.testing.assert_allclose(world.solid("coin").pose.inverse().apply(centre), [20, 20, 20], atol=1e-9)


@pytest.mark.parametrize("situation, code", [
    ("(face-F9 SUR face-B1)", "E101"),
    ("(face-B1 SUR face-B2)", "E303"),  # two fixed faces: no mover to infer
    ("((face-F1 SUR face-B1)", "E003"),
    ("(0 30 100 0 50 0)", "E207"),
])
def test_errors_are_diagnostics(situation, code):
    out = solve_situation(ANNEXE, situation)
    assert not out.ok and not out.internal_error
    assert code in [d.code for d in out.diagnostics]


def test_fixed_mover_is_refused():
    out = solve_situation(ANNEXE, "(face-B1 SUR face-F1)", mover="coin")
    assert [d.code for d in out.diagnostics] == ["E304"]


def test_degenerate_inputs_give_warnings_not_nan(tmp_path):
    world = tmp_path / "w.lmw"
    world.write_text("""
      (SOLIDE m (POSE (0 0 100)) (BOITE b (DIMENSIONS 10 10 10))
        (AXE ax (0 0 0) (0 0 1)) (DROITE dz (0 0 0) (0 0 1)) (FACE up (0 0 5) (0 0 1)))
      (SOLIDE s FIXE (AXE bx (50 0 0) (0 0 -1)) (PLAN p (0 0 0) (0 0 1)) (FACE sol (0 0 0) (0 0 1)))
    """, encoding="utf-8")
    for sit in ("(ax SUR bx)", "(dz SUR p)", "(up SUR sol)"):
        out = solve_situation(world, sit)
        assert out.ok, [d.message for d in out.diagnostics]
        assert out.result["warnings"], sit
        flat = json.dumps(out.result)
        assert "NaN" not in flat and "Infinity" not in flat


def test_usage_errors():
    assert lmobj("solve", "(a SUR b)").returncode == 2  # --world is required
    assert lmobj("solve", "--world", str(ANNEXE), "--solver", "magic", "(a SUR b)").returncode == 2
