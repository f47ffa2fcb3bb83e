"""Random valid programs on the Annexe A world, compiled to every target: no internal error, the IR
verifies, and the output is deterministic. Seeded; each program mixes contacts, corrections, frame and
joint moves, saves and restores, inside TANTQUE and COND."""

from __future__ import annotations

import json
import random

import numpy as np
import pytest

from conftest import EXAMPLES
from lmobj.compiler.pipeline import compile_program

WORLD = EXAMPLES / "annexe-a" / "annexe-a.lmw"
POOL = [
    "(REALISER-S (r-robot SUR r3) (VIA (c0 c1)))",
    "(REALISER-S (r-robot SUR r1))",
    "(REALISER-C (point-P1 SUR face-B1) (SUIVANT (translation :vect vecteur-V1)))",
    "(REALISER-C (face-F1 SUR face-B1))",
    "(REALISER-C (face-F1 SUR face-B1) (EFFORT ((Fz > 15))))",
    "(REALISER-C (arête-A1 SUR face-B1) (SUIVANT (rotation :axe (make-axe :pt point-P1 :vect vecteur-V2))) "
    "(MAINTENIR (point-P1 SUR face-B1)))",
    "(REALISER-C (face-F2 SUR face-B2) (MAINTENIR (face-F1 SUR face-B1)))",
    "(REALISER-C (point-P3 SUR face-B3) (MAINTENIR ((face-F1 SUR face-B1) (face-F2 SUR face-B2))))",
    "(SUPPRIMER-C (face-F1 SUR face-B1))",
    "(SUPPRIMER-C (face-F1 SUR face-B1) (SUIVANT (0 0 -1)) (MAINTENIR (face-F2 SUR face-B2)))",
    "(REALISER-S (r-robot (TRANSLAT (0 0 -1) 20)))",
    "(REALISER-S (r-robot (ROT (0 0 1) 15)))",
    "(REALISER-S (0 30 100 0 50 0))",
    "(REALISER-S c2)",
    "(CORRIGER (face-F1 SUR face-B1) (SUIVANT (Fx Fy 0)) (AMPLITUDE I / 2))",
    "(CORRIGER (face-F1 SUR face-B1) (SUIVANT (0 0 1)) (AMPLITUDE 2))",
    "(CORRIGER (face-F1 SUR face-B1) (SUIVANT (rotation :axe (make-axe :pt point-P1 :vect arête-A1))) (AMPLITUDE 2))",
    "(REALISER-S (face-F1 SUR face-B1))",
    "(REALISER-S ((face-F1 SUR face-B1) (face-F2 SUR face-B2) (face-F3 SUR face-B3)))",
    "(REALISER-S (r-robot SUR r1) (GARDE (face-F1 SUR face-B1)))",
    "(I = I / 2)",
    "(B = (VRF-SITUATION (face-F1 SUR face-B1)))",
    '(SAUVEGARDE-BASE "m.lmm")',
    '(RESTAURATION-BASE "m.lmm")',
]


#: the static checks' codes (compiler/static_checks.py)
STATIC = ("E951", "E952", "E953", "E955", "W951", "W952")


def wrap(rng: random.Random, body: str) -> str:
    k = rng.random()
    if k < 0.15:
        return f"(TANTQUE (NON (VRF-SITUATION (face-F1 SUR face-B1))) FAIRE {body})"
    if k < 0.3:
        return f"(COND ((Fz > 3) {body}) (SINON (I = 1)))"
    if k < 0.4:
        return f"(COND ((VRF-SITUATION (face-F2 SUR face-B2)) {body}))"
    return body


def program(seed: int, *, control: bool = True) -> str:
    """A random program: SAISIR, up to seven pool instructions (in TANTQUE and COND if ``control``),
    maybe LACHER."""
    rng = random.Random(seed)
    pool = POOL if control else [p for p in POOL if "RESTAURATION" not in p]
    lines = ["(I = 1.0)", "(SAISIR (r-robot SUR r-prise0))"]
    for _ in range(rng.randint(1, 7)):
        body = " ".join(rng.choice(pool) for _ in range(rng.randint(1, 2)))
        lines.append(wrap(rng, body) if control else body)
    if rng.random() < 0.5:
        lines.append("(LACHER (r-robot SUR r3))")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("seed", range(40))
def test_random_programs_compile_without_internal_errors(seed, tmp_path):
    path = tmp_path / "p.lmo"
    path.write_text(program(seed), encoding="utf-8")
    for target in ("ir", "lm", "ir-text", "history"):
        first = compile_program(path, world=WORLD, target=target)
        codes = [d.code for d in first.diagnostics]
        assert "E999" not in codes, (target, [d.message for d in first.diagnostics], path.read_text())
        # only the lowering's own refusals, and the static checks (random sequences do send the cube through
        # the corner's walls and onto faces it is nowhere near), may stop a program the checker accepted
        assert all(c in ("E901", "E903", "E905", "E907", "E908", "W004", "W006", "W007", "W008") + STATIC for c in codes
                   if c.startswith(("E9", "W"))), codes
        if first.ok:
            assert compile_program(path, world=WORLD, target=target).output == first.output


def _matrix(pose: dict) -> np.ndarray:
    w, x, y, z = pose["quaternion"]
    M = np.eye(4)
    M[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                 [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                 [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]
    M[:3, 3] = pose["position"]
    return M


def replay(ir: dict) -> dict | None:
    """Follow a straight-line IR program by its motions' transform_world alone, checking each
    model_after on the way; the poses at the end (None when a motion is known only at run time)."""
    state = {name: _matrix(s) for name, s in ir["solids"].items()}
    for n in ir["instructions"]:
        if n["node"] in ("While", "Cond", "RuntimeSolve", "Restore"):
            return None
        if "transform_world" not in n:
            continue
        if n["transform_world"] is None:
            return None
        T = np.array(n["transform_world"])
        for name in n["mover"] + n.get("corrects", []):  # a correction moves its fixed side's model too
            state[name] = T @ state[name]
        for name, pose in (n["model_after"] or {}).items():
            assert np.allclose(state[name], _matrix(pose), atol=1e-6), (n["line"], n["node"], name)
    return state


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*/*.lmo")) + list(range(40)),
                         ids=lambda p: p.stem if hasattr(p, "stem") else f"random-{p}")
def test_motions_compose_to_the_model(path, tmp_path):
    """transform_world is each motion's own world displacement: chained from the start poses they give
    every model_after and the final model (what a consumer replaying the IR relies on)."""
    if isinstance(path, int):
        path_ = tmp_path / "p.lmo"
        path_.write_text(program(path, control=False), encoding="utf-8")
        result = compile_program(path_, world=WORLD, target="ir")
    else:
        result = compile_program(path, target="ir")
    if not result.ok:
        pytest.skip("rejected by the checker")
    ir = json.loads(result.output)
    state = replay(ir)
    if state is None:
        return
    for name, pose in ir["final_model"].items():
        assert np.allclose(state[name], _matrix(pose), atol=1e-6), name
