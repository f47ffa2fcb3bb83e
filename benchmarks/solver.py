"""Solver benchmark: ours against scipy's least_squares and SLSQP and a plain numpy Levenberg–Marquardt, side by
side in one run, on random consistent situations.

    python benchmarks/solver.py [--situations 10000] [--seed 0]

Situations are random and consistent by construction (the generator of tests/test_solve_properties.py: a
random ground-truth motion, 1–4 relations of random types made to hold after it). Each one is solved, in
the same loop and from the same start (no motion), by

* **ours**: ``solve(rels)`` (method ``auto``: the thesis's rule for one relation, the nearest solution for
  several), everything included (residuals, degrees of freedom, the ``Solution``);
* **least_squares**: ``scipy.optimize.least_squares`` (trf; ``lm`` needs as many rows as unknowns) on the
  same rows (``compiler/nearest.py``) with their analytic Jacobian, tolerances 1e-12
  (``tests/reference_solvers.py``, as the two below);
* **SLSQP**: ``scipy.optimize.minimize(method="SLSQP")``, the nearest solution in two stages: the smallest
  rotation |ω|² subject to the rows, then the smallest translation subject to the rows and to that
  rotation; analytic Jacobians, at most 100 iterations a stage;
* **numpy LM**: a plain Levenberg–Marquardt on the same rows (numpy, ``np.linalg.solve``), what an
  afternoon gives.

The motion is parametrised, for the scipy methods and the LM, by an axis-angle vector ω about the mover's
centre and a translation v. A method *solves* a situation when every relation then holds within 1e-9 mm
and rad. Ours is *no farther* than SLSQP's when SLSQP's rotation is not smaller (by more than 1e-7 rad)
and, rotations being equal, when SLSQP's second stage, from its own first stage, finds no smaller
translation among the rotations no larger than ours (``tests/reference_solvers.py``); that check is not
timed, and not made for one relation (there ours is the thesis's rule, rotating about the §4.4 centres,
not the nearest solution). Times are the process's CPU time per solve (µs, ``time.process_time``: the
machine is shared, and wall time would count the moments other processes hold the core — a single
relation's p99 was 9 ms of wall time against 1 ms of CPU time under a load of 4 on 2 cores); rows group situations by relation count and by the degrees of freedom ours leaves. Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from test_solve_properties import KINDS, consistent  # noqa: E402  (the tests' generator)

import reference_solvers as R  # noqa: E402  (SLSQP and least_squares on our rows)
from reference_solvers import HOLDS, Problem, holds, motion_of  # noqa: E402

from lmobj.compiler import solve as S  # noqa: E402



CLOCK = time.process_time  # CPU time of this process (see the module docstring)


def timed(f, *args):
    t0 = CLOCK()
    out = f(*args)
    return CLOCK() - t0, out


def least_squares(rels) -> tuple[float, bool]:
    return timed(R.least_squares, rels)


def slsqp(rels):
    dt, (ok, th, vs, x) = timed(R.slsqp, rels)
    return dt, ok


def numpy_lm(rels) -> tuple[float, bool]:
    """A plain Levenberg–Marquardt: (JᵀJ + λ diag(JᵀJ)) dx = −Jᵀg, λ ×4 on failure, ÷3 on success."""
    P = Problem(rels)
    t0 = CLOCK()
    x = np.zeros(6)
    g = P.rows_at(x)
    lam = 1e-3
    for _ in range(200):
        if float(np.max(np.abs(g))) <= 1e-12 * P.L:
            break
        g, J = P.both(x)
        A = J.T @ J
        step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), -J.T @ g)
        xn = x + step
        gn = P.rows_at(xn)
        if gn @ gn < g @ g:
            x, g, lam = xn, gn, max(lam / 3.0, 1e-12)
            if float(np.linalg.norm(step)) < 1e-13:
                break
        else:
            lam *= 4.0
            if lam > 1e12:
                break
    dt = CLOCK() - t0
    return dt, holds(rels, motion_of(rels, x))


# -- the run ---------------------------------------------------------------------------------------

def run(count: int, seed: int) -> list[dict]:
    rng = np.random.default_rng(seed)
    for _ in range(20):  # warm-up
        S.solve(consistent(rng, ["plane-plane", "point-plane"])[0])
    out = []
    for i in range(count):
        n = int(rng.integers(1, 5))
        kinds = [str(k) for k in rng.choice(KINDS, size=n)]
        rels, _, _ = consistent(rng, kinds)
        t0 = CLOCK()
        sol = S.solve(rels)
        dt = CLOCK() - t0
        ours_ok = sol.ok and all(r.distance <= HOLDS and r.angle <= HOLDS for r in sol.residuals)
        ls = least_squares(rels)
        sq = slsqp(rels)
        lm = numpy_lm(rels)
        out.append({"n": n, "dof": sol.dof_left, "ours": (dt, ours_ok), "least_squares": ls, "SLSQP": sq,
                    "numpy LM": lm, "nearer": (None if n == 1 else R.no_farther_than_slsqp(rels, sol) if ours_ok else False)})
        if (i + 1) % 1000 == 0:
            print(f"... {i + 1}", file=sys.stderr)
            if (i + 1) % 2000 == 0 and i + 1 < count:
                report(out, i + 1, seed, file=sys.stderr)
    return out


METHODS = ("ours", "least_squares", "SLSQP", "numpy LM")


def _p99(xs):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(math.ceil(0.99 * len(xs))) - 1)]


def table(rows: list[dict], key: str, title: str, file=None) -> None:
    groups = defaultdict(list)
    for r in rows:
        groups[r[key]].append(r)
    print(f"| {title} | situations | " + " | ".join(f"{m}: solved, median (µs), p99 (µs)" for m in METHODS) +
          " | least_squares / ours | SLSQP / ours | SLSQP / ours where SLSQP solves | ours no farther than SLSQP |",
          file=file)
    print("|---:|---:|" + "---|" * len(METHODS) + "---:|---:|---:|---:|", file=file)
    for g in sorted(groups):
        rs = groups[g]
        cells = []
        med = {}
        for m in METHODS:
            ts = [r[m][0] * 1e6 for r in rs]
            med[m] = statistics.median(ts)
            cells.append(f"{sum(r[m][1] for r in rs) / len(rs):.2%}, {med[m]:,.0f}, {_p99(ts):,.0f}")
        near = [r["nearer"] for r in rs if r["nearer"] is not None]
        # SLSQP fails fast where it cannot take the rows (more equations than unknowns): its median over a
        # row mixes those failures in; compared again on the situations it solves, both timed on those
        solved = [r for r in rs if r["SLSQP"][1]]
        where = (f"{statistics.median(r['SLSQP'][0] for r in solved) / statistics.median(r['ours'][0] for r in solved):.1f}"
                 f" ({len(solved)})" if solved else "—")
        print(f"| {g} | {len(rs)} | " + " | ".join(cells) +
              f" | {med['least_squares'] / med['ours']:.1f} | {med['SLSQP'] / med['ours']:.1f} | {where} | "
              f"{f'{sum(near)}/{len(near)}' if near else '—'} |", file=file)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--situations", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    report(run(args.situations, args.seed), args.situations, args.seed)


def report(rows: list[dict], count: int, seed: int, file=None) -> None:
    print(f"{count:,} situations, seed {seed}\n", file=file)
    table(rows, "n", "relations", file=file)
    print(file=file)
    table(rows, "dof", "dof left", file=file)
    print(file=file)
    every = [r["ours"][0] * 1e6 for r in rows]
    near = [r["nearer"] for r in rows if r["nearer"] is not None]
    print(f"ours: solved {sum(r['ours'][1] for r in rows) / len(rows):.2%}, median {statistics.median(every):,.0f} µs, "
          f"p99 {_p99(every):,.0f} µs (p99 / median {_p99(every) / statistics.median(every):.1f}); "
          f"no farther than SLSQP in {sum(near)} of {len(near)} situations of 2-4 relations SLSQP solves", file=file)


if __name__ == "__main__":
    main()
