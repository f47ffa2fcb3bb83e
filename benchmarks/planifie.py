"""planifie against simplifie: the planned Annexe A program's three SUIVANT (rotation …) contacts against the
simplified program, compiled through lowering (no static checks), with the imposed angle in closed form
(compiler/contact.py) and with the former scan (181 samples and a golden-section search), in one run.

    python benchmarks/planifie.py [--repeat 9]

Medians of --repeat alternated in-process compiles after a warm-up (ms).
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from lmobj.compiler import contact as L
from lmobj.compiler.pipeline import compile_program

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "annexe-a"


def former(rel, tool0, start, axis_tool, point_tool):
    """The former imposed angle: one-degree samples over ±90°, then a golden-section search."""
    axis_w, point_w = start.R @ axis_tool, start.apply(point_tool)
    a0 = rel.a.moved(L.Motion.from_pose(L.concat(tool0.inverse(), start), np.zeros(3)))
    moved = replace(rel, a=a0)

    def err(theta):
        r = L.relation_residual(moved, L.Motion(L.axis_angle_to_matrix(axis_w, theta), point_w, np.zeros(3)))
        return r.distance + r.angle * 100.0
    step = math.radians(1.0)
    grid = np.linspace(-math.pi / 2, math.pi / 2, 181)
    best = float(min(grid, key=lambda t: (err(float(t)), abs(float(t)))))
    lo, hi = best - step, best + step
    g = (math.sqrt(5.0) - 1.0) / 2.0
    for _ in range(60):
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        if err(a) <= err(b):
            hi = b
        else:
            lo = a
    return (lo + hi) / 2.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args()
    closed = L.rotation_angle
    kw = dict(target="lm", stop_after="lower")
    for f in ("planifie", "simplifie"):
        compile_program(EXAMPLE / f"{f}.lmo", **kw)
    times = {k: [] for k in ("planifie", "planifie, former scan", "simplifie")}
    for _ in range(args.repeat):
        for k in times:
            L.rotation_angle = former if "former" in k else closed
            t0 = time.perf_counter()
            compile_program(EXAMPLE / f"{k.split(',')[0]}.lmo", **kw)
            times[k].append(time.perf_counter() - t0)
    L.rotation_angle = closed
    m = {k: statistics.median(v) * 1e3 for k, v in times.items()}
    print("| program | compile through lowering (ms) | / simplifie |")
    print("|---|---:|---:|")
    for k, v in m.items():
        print(f"| {k} | {v:.1f} | {v / m['simplifie']:.2f} |")


if __name__ == "__main__":
    main()
