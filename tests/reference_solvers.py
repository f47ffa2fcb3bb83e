"""Reference solvers written with scipy (the `test` extra), for the property tests and benchmarks/solver.py:
SLSQP's nearest solution and scipy's least_squares, on the same rows as ours (``compiler/nearest.py``).

The motion is parametrised by an axis-angle vector ω about the mover's centre and a translation v: x = (ω, v).
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from lmobj.compiler import solve as S
from lmobj.compiler.geometry import axis_angle_to_matrix
from lmobj.compiler.nearest import Rows, _quat

HOLDS = 1e-9  # a relation holds within this (mm and rad)


def expo(w) -> np.ndarray:
    t = float(np.linalg.norm(w))
    return np.eye(3) if t == 0.0 else axis_angle_to_matrix(w / t, t)


def _left_jacobian(w) -> np.ndarray:
    """J_l of SO(3): exp(ω + dω) ≈ exp(J_l dω) exp(ω)."""
    t = float(np.linalg.norm(w))
    K = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    if t < 1e-6:
        return np.eye(3) + 0.5 * K + K @ K / 6.0
    return np.eye(3) + (1.0 - math.cos(t)) / t ** 2 * K + (t - math.sin(t)) / t ** 3 * (K @ K)


class Problem:
    """The situation's rows g(x) and their Jacobian in x = (ω, v)."""

    def __init__(self, rels):
        self.rows = Rows(rels)
        self.L = self.rows.L

    def rows_at(self, x) -> np.ndarray:
        Jg, _ = self.rows.eval(_quat(expo(x[:3])), tuple(x[3:]))
        return Jg[:, 6].copy()

    def jacobian(self, x) -> np.ndarray:
        return self.both(x)[1]

    def both(self, x):
        Jg, _ = self.rows.eval(_quat(expo(x[:3])), tuple(x[3:]))
        J = Jg[:, :6].copy()
        J[:, :3] = (J[:, :3] * self.L) @ _left_jacobian(x[:3])
        return Jg[:, 6].copy(), J


def holds(rels, motion) -> bool:
    return all(r.distance <= HOLDS and r.angle <= HOLDS for r in (S.relation_residual(x, motion) for x in rels))


def motion_of(rels, x) -> S.Motion:
    return S.Motion(expo(x[:3]), S.mover_centre(rels), np.asarray(x[3:], float))


def slsqp(rels, bound: float | None = None, x0=None):
    """SLSQP's nearest solution from no motion, in two stages: the smallest rotation |ω|² subject to the rows,
    then the smallest |v| subject to the rows and to a rotation no larger. With ``bound``: only the second
    stage, among rotations of at most ``bound`` rad, from ``x0``. Returns (solved, angle, |v|, x)."""
    from scipy.optimize import minimize

    P = Problem(rels)
    eq = {"type": "eq", "fun": P.rows_at, "jac": P.jacobian}
    opts = {"ftol": 1e-12, "maxiter": 100}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if bound is None:
            r1 = minimize(lambda x: x[:3] @ x[:3], np.zeros(6), jac=lambda x: np.r_[2.0 * x[:3], 0.0, 0.0, 0.0],
                          constraints=[eq], method="SLSQP", options=opts)
            x1, th2 = r1.x, float(r1.x[:3] @ r1.x[:3])
        else:
            x1, th2 = np.asarray(x0, float), bound * bound
        ineq = {"type": "ineq", "fun": lambda x: th2 - x[:3] @ x[:3],
                "jac": lambda x: np.r_[-2.0 * x[:3], 0.0, 0.0, 0.0]}
        r2 = minimize(lambda x: x[3:] @ x[3:], x1, jac=lambda x: np.r_[0.0, 0.0, 0.0, 2.0 * x[3:]],
                      constraints=[eq, ineq], method="SLSQP", options=opts)
    x = r2.x
    return holds(rels, motion_of(rels, x)), float(np.linalg.norm(x[:3])), float(np.linalg.norm(x[3:])), x


def least_squares(rels) -> bool:
    """scipy's least_squares (trf; ``lm`` needs as many rows as unknowns) from no motion, tolerances 1e-12:
    whether every relation then holds."""
    from scipy.optimize import least_squares as lsq

    P = Problem(rels)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = lsq(P.rows_at, np.zeros(6), jac=P.jacobian, method="trf", xtol=1e-12, ftol=1e-12, gtol=1e-12)
    return holds(rels, motion_of(rels, r.x))


def no_farther_than_slsqp(rels, sol) -> bool | None:
    """Is our solution ``sol`` no farther than SLSQP's from the same start: its rotation no larger (by more
    than 1e-9 rad) and, the rotations equal within 1e-9 rad, no translation of the mover's centre smaller by
    more than 1e-5 of it among the rotations no larger than ours (SLSQP's second stage, bounded by our
    rotation)? None when SLSQP finds no solution.

    The translation's tolerance is loose because at the smallest rotation the feasible translations can
    shrink like the square root of the rotation's excess: SLSQP's constraints hold to ~1e-13 rad, and
    3e-13 rad more rotation buys 0.003 mm less translation of 588 mm (measured)."""
    solved, th, _, x = slsqp(rels)
    if not solved:
        return None
    a = sol.motion.angle
    if a > th + 1e-9:
        return False
    if a < th - 1e-9:
        return True
    c = S.mover_centre(rels)
    v = float(np.linalg.norm(sol.motion.apply(c) - c))
    solved2, _, v2, _ = slsqp(rels, bound=a, x0=x)
    return not (solved2 and v2 < v - 1e-5 * (1.0 + v))
