"""Solver benchmark: time per solve by number of relations, against scipy.optimize.least_squares on the
same residuals, and the success rate of the methods on random consistent situations.

    python benchmarks/solver.py [--situations 200] [--success 10000] [--seed 0]

Situations are random and consistent by construction (the generator of tests/test_solve_properties.py:
a random ground-truth motion, relations of 1–4 random types made to hold after it).

1. Median µs per `solve(rels)` (method auto) for 1, 2, 3 and 4 relations (--situations each), and in the
   same loop `scipy.optimize.least_squares` on the same residual function (`_System`, with its analytic
   Jacobian; method "trf", since "lm" needs as many residuals as unknowns; xtol = ftol = gtol = 1e-12),
   from the same start (no motion); it counts as solved when every residual is within the tolerance our
   solver demands of a solution (1e-10 × max(1, L/10)).
   Ours does more than find *a* solution: it also moves to the solution nearest the start (the
   minimal motion, docs/solver.md), and for several relations tries the exact, sequential and global methods.
2. Success rate on --success situations (1–4 relations, types drawn uniformly): the thesis's sequential
   method alone, the thesis's §3.7 strategy (the exact solve when the situation fixes the pose, the
   sequential method otherwise), and ours (auto). Success: the method returns a motion under which every
   relation holds within 1e-9.

Prints Markdown tables for docs/performance.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from test_solve_properties import KINDS, consistent  # noqa: E402  (the tests' generator)

from lmobj.compiler import solve as S  # noqa: E402


def holds(rels, sol) -> bool:
    return sol.ok and all(r.distance <= 1e-9 and r.angle <= 1e-9 for r in sol.residuals)


def scipy_solve(rels) -> tuple[float, bool]:
    from scipy.optimize import least_squares

    centre = S.mover_centre(rels)
    L = S._scale(rels)
    f = S._System(rels, centre, L)
    tol = 1e-10 * max(1.0, L / 10)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = least_squares(lambda x: f(x), np.zeros(6), jac=lambda x: f(x, jacobian=True)[1], method="trf",
                          xtol=1e-12, ftol=1e-12, gtol=1e-12)
    dt = time.perf_counter() - t0
    return dt, bool(np.max(np.abs(f(r.x))) <= tol)


def timing(n: int, count: int, rng) -> dict:
    ours, theirs, ok_ours, ok_theirs = [], [], 0, 0
    for _ in range(count):
        rels, _, _ = consistent(rng, list(rng.choice(KINDS, size=n)))
        t0 = time.perf_counter()
        sol = S.solve(rels)
        ours.append(time.perf_counter() - t0)
        ok_ours += holds(rels, sol)
        dt, ok = scipy_solve(rels)
        theirs.append(dt)
        ok_theirs += ok
    return {"ours": statistics.median(ours), "scipy": statistics.median(theirs),
            "ok_ours": ok_ours / count, "ok_scipy": ok_theirs / count}


def success(count: int, rng) -> dict:
    wins = {"sequential": 0, "thesis §3.7 (exact, else sequential)": 0, "ours (auto)": 0}
    for _ in range(count):
        rels, _, _ = consistent(rng, list(rng.choice(KINDS, size=int(rng.integers(1, 5)))))
        seq = S.sequential(rels) if len(rels) > 1 else S.isolated(rels)
        wins["sequential"] += holds(rels, seq)
        ex = S.exact(rels) if len(rels) > 1 else seq
        wins["thesis §3.7 (exact, else sequential)"] += holds(rels, ex if ex.ok else seq)
        wins["ours (auto)"] += holds(rels, S.solve(rels))
    return {k: v / count for k, v in wins.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--situations", type=int, default=200, help="per relation count, for the timings")
    ap.add_argument("--success", type=int, default=10_000, help="situations for the success rates")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    for _ in range(20):  # warm-up
        S.solve(consistent(rng, ["plane-plane", "point-plane"])[0])
    print("| relations | ours, median (µs) | scipy least_squares, median (µs) | scipy / ours | ours solved | "
          "scipy solved |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in (1, 2, 3, 4):
        r = timing(n, args.situations, rng)
        print(f"| {n} | {r['ours'] * 1e6:,.0f} | {r['scipy'] * 1e6:,.0f} | {r['scipy'] / r['ours']:.2f} | "
              f"{r['ok_ours']:.1%} | {r['ok_scipy']:.1%} |")
    print()
    print(f"| method | solved ({args.success:,} situations of 1–4 relations) |")
    print("|---|---:|")
    for name, rate in success(args.success, rng).items():
        print(f"| {name} | {rate:.2%} |")


if __name__ == "__main__":
    main()
