"""The nearest solution's work, counted (never timed): which starts the local solve tries and which
closed-form candidates it refines (compiler/nearest.py). Performance itself is measured by
benchmarks/solver.py (docs/performance.md, "Solver")."""

from __future__ import annotations

import numpy as np
import pytest
from test_solve_properties import _benchmark_situation

from lmobj.compiler import nearest as N
from lmobj.compiler.solve import solve


def _reached_from(monkeypatch) -> list:
    """The rotations the local solve's Gauss–Newton starts from, in order."""
    starts: list = []
    reach = N._Local.reach

    def recording(self, q, v, iterations=60):
        starts.append(tuple(q))
        return reach(self, q, v, iterations)

    monkeypatch.setattr(N._Local, "reach", recording)
    return starts


def _spent_by_start(monkeypatch) -> list:
    """(evaluations, squared rows at its end) of each start the local solve's Gauss–Newton walks, in order."""
    spent: list = []
    reach = N._Local.reach

    def counting(self, q, v, iterations=60):
        before = self.rows.evals
        out = reach(self, q, v, iterations)
        spent.append((self.rows.evals - before, out[2].g2))
        return out

    monkeypatch.setattr(N._Local, "reach", counting)
    return spent


def _same(p, q) -> bool:
    return max(abs(a - b) for a, b in zip(p, q)) <= 1e-14 or max(abs(a + b) for a, b in zip(p, q)) <= 1e-14


# benchmarks/solver.py's situations (seed 0) that need the fallback starts: the relations' own solutions
# are often no rotation at all (point relations), the same start as the pure translation's, and the cube's
# first rotation is the identity too
@pytest.mark.parametrize("index", [36, 155, 646])
def test_the_fallback_never_starts_twice_from_the_same_rotation(monkeypatch, index):
    rels = _benchmark_situation(index)
    starts = _reached_from(monkeypatch)
    sol = solve(rels)
    assert sol.ok
    for i, q in enumerate(starts):
        assert not any(_same(q, p) for p in starts[:i]), (i, q)


# Two direction pairs fix the rotation up to their senses (TRIAD, one candidate a sense): every solution's
# rotation is a candidate, so a candidate whose rows stay far from vanishing is not refined by
# Gauss–Newton (it can only reach another candidate's solution, tried anyway)
@pytest.mark.parametrize("index", [42, 321, 823])
def test_a_far_closed_form_candidate_is_not_refined(monkeypatch, index):
    rels = _benchmark_situation(index)
    rows = N.Rows(rels)
    cands = N._candidates(rows)
    assert cands and len(cands) == 2 and not any(isinstance(R, N._Approx) for R in cands)
    starts = _reached_from(monkeypatch)
    sol = solve(rels)
    assert sol.ok and sol.dof_left == 0
    assert starts == []
    assert max(r.distance for r in sol.residuals) <= 1e-9


# their answers before the starts were pruned: rotation angle (rad) and translation |t| (mm)
ANSWERS = {36: (2.201967715391438, 36.2111700490226), 155: (2.814210730777339, 100.39334963567316),
           646: (1.1075040217794443, 92.62808300386463), 42: (1.536738645820735, 83.50535025595075),
           321: (2.8611089959809184, 83.43049701702172), 823: (1.7020315706541642, 36.834417765423844)}


@pytest.mark.parametrize("index", sorted(ANSWERS))
def test_pruning_the_work_changes_no_answer(index):
    sol = solve(_benchmark_situation(index))
    assert sol.ok
    angle, t = ANSWERS[index]
    assert abs(sol.motion.angle - angle) <= 1e-9 and abs(float(np.linalg.norm(sol.motion.t)) - t) <= 1e-7


def test_a_start_that_stalls_far_from_every_solution_is_given_up(monkeypatch):
    """Situation 646 (three relations, no degree of freedom left): Gauss–Newton from the pure translation
    stalls at squared rows of 3.8e3 mm² and crawled there for all its 60 iterations (155 evaluations); it
    stops once ten steps have taken less than 1 % off (42). Shorter patience gives up trajectories that
    cross a plateau of five steps and then converge (benchmark situations 206 and 285)."""
    rels = _benchmark_situation(646)
    spent = _spent_by_start(monkeypatch)
    sol = solve(rels)
    assert sol.ok
    evals, g2 = spent[0]
    assert g2 > 1e3 and evals <= 50, spent


def test_a_start_that_comes_where_an_earlier_one_stalled_is_given_up(monkeypatch):
    """Situation 576 (four relations): the pure translation and three relations' own solutions all stall at
    squared rows of 2.8e3 mm², each walked there to the end (28, 27, 20 and 19 evaluations); the later
    ones stop on coming within 0.01 rad and 0.01 L of where the first one stalled (17, 8, 8)."""
    rels = _benchmark_situation(576)
    spent = _spent_by_start(monkeypatch)
    assert solve(rels).ok
    stalled = [e for e, g2 in spent if g2 > 1e3]
    assert len(stalled) == 4 and sum(stalled[1:]) <= 40, spent
