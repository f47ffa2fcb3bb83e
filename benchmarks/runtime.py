"""Simulation benchmarks (issue 5; numbers quoted in docs/performance.md).

1. Real-time factor of each example, headless: simulated seconds per wall-clock second of the run
   (median of ``--repeat`` runs, after a warm-up run; compile time excluded).
2. Success over ``--seeds`` seeds at pose errors 0.5/1/2 mm with 0.5/1/2°, for the simplified Annexe A
   and goujon, each against its position-only variant (benchmarks/variants/: REALISER-S to the nominal
   goal, no sensor). Success: Annexe A — the true cube within 0.5 mm / 0.5° of the true corner's target;
   goujon — the true peg's tip within 0.5 mm of the true hole's bottom, its axis within 0.6 mm of the
   hole's along each of the hole's sides (0.5 mm clearance each way: the peg is inserted). A run that fails (exit 3) is a failure.
   ``--incertitude world`` (the default) compiles each program once, against its world as shipped
   (INCERTITUDE 1 mm, 1°, whatever the level it then meets); ``--incertitude level`` compiles it for each
   level against a copy of its world that declares that level as its INCERTITUDE (the uncertainty of
   position the programmer declares for the cell, thesis §2.4.3.1; it sets the searches' dis-max and the
   tolerances of VRF-SITUATION and of the guards).

    python benchmarks/runtime.py [--seeds 50] [--repeat 3] [--jobs 2] [--incertitude world|level] [--only NAME]
"""

from __future__ import annotations

import argparse
import math
import re
import statistics
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ["annexe-a/simplifie", "annexe-a/planifie", "goujon/goujon", "cube/cube", "bas-niveau/bas-niveau",
            "figure-3-2/figure-3-2", "figure-3-4/figure-3-4"]
PROGRAMS = {
    "annexe-a (compliant, simplified)": ("examples/annexe-a/simplifie.lmo", "corner"),
    "annexe-a (position only)": ("benchmarks/variants/annexe-a-position.lmo", "corner"),
    "goujon (compliant loop)": ("examples/goujon/goujon.lmo", "peg"),
    "goujon (position only)": ("benchmarks/variants/goujon-position.lmo", "peg"),
}
LEVELS = [(0.5, 0.5), (1.0, 1.0), (2.0, 2.0)]
_compiled = {}


def _world_of(path: Path) -> Path:
    m = re.search(r'\(INIT-GEO\s+"([^"]+)"\)', path.read_text(encoding="utf-8"))
    return (path.parent / m.group(1)).resolve()


def _compile(path: str, declared: tuple[float, float] | None = None):
    """The program compiled against its world, or against a copy of it whose INCERTITUDE is ``declared``."""
    from lmobj.compiler.pipeline import compile_program

    key = (path, declared)
    if key not in _compiled:
        world = None
        if declared is not None:
            shipped = _world_of(ROOT / path)
            text, n = re.subn(r"^\(INCERTITUDE [^)]*\)", f"(INCERTITUDE {declared[0]:g} {declared[1]:g})",
                              shipped.read_text(encoding="utf-8"), flags=re.M)
            assert n == 1, shipped
            world = Path(tempfile.mkdtemp(prefix="lmobj-bench-")) / shipped.name
            world.write_text(text, encoding="utf-8")
        r = compile_program(ROOT / path, target=None, world=world, allow=(ROOT / "examples",))  # variants/: the examples' worlds
        assert r.ok, r.diagnostics
        _compiled[key] = r
    return _compiled[key]


def _pose(d):
    from lmobj.compiler.geometry import Pose

    return Pose.from_quaternion(d["quaternion"], d["position"])


def success(report, kind: str) -> bool:
    from lmobj.compiler.geometry import Pose, concat

    if report.status != "ok":
        return False
    f = report.true_final
    if kind == "none":
        return True
    if kind == "corner":
        target = concat(Pose.from_translation([20, 20, 20]), _pose(f["coin"]))
        cube = _pose(f["bloc"])
        cos = max(-1.0, min(1.0, (float(np.trace(cube.R.T @ target.R)) - 1.0) / 2.0))
        return float(np.linalg.norm(cube.t - target.t)) < 0.5 and math.degrees(math.acos(cos)) < 0.5
    plate, peg = _pose(f["plaque"]), _pose(f["goujon"])
    tip, bottom = peg.apply([0, 0, -30]), plate.apply([0, 0, -25])
    return abs(tip[2] - bottom[2]) < 0.5 and bool(np.all(np.abs(plate.inverse().apply(peg.t)[:2]) < 0.6))


def _run(job):
    from lmobj.runtime.executor import Options
    from lmobj.runtime.run import execute

    path, kind, level, seed, declared = job
    r = _compile(path, declared)
    report = execute(r.ir, r.world, Options(uncertainty=level, seed=seed), model_dir=Path("/tmp"))
    return job, success(report, kind), report.sim_time_s, report.wall_time_s


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--skip-rtf", action="store_true")
    ap.add_argument("--incertitude", choices=("world", "level"), default="world",
                    help="compile against the shipped world, or against its copy declaring each level")
    ap.add_argument("--only", action="append", help="run only the programs whose name contains this")
    args = ap.parse_args()
    if not args.skip_rtf:
        print("| example | simulated (s) | wall, median (s) | real-time factor |")
        print("|---|---:|---:|---:|")
        for ex in EXAMPLES:
            path = f"examples/{ex}.lmo"
            _run((path, "none", (0.0, 0.0), 0, None))  # warm-up: imports, caches
            runs = [_run((path, "none", (0.0, 0.0), 0, None)) for _ in range(args.repeat)]
            sim = runs[0][2]
            wall = statistics.median(r[3] for r in runs)
            print(f"| {ex} | {sim:.2f} | {wall:.2f} | {sim / wall:.1f}× |", flush=True)
        print()
        sys.stdout.flush()
    programs = {name: v for name, v in PROGRAMS.items() if not args.only or any(o in name for o in args.only)}
    jobs = [(path, kind, level, seed, level if args.incertitude == "level" else None)
            for name, (path, kind) in programs.items() for level in LEVELS for seed in range(args.seeds)]
    results = {}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        for job, ok, _, _ in pool.map(_run, jobs, chunksize=4):
            results.setdefault((job[0], job[2]), []).append(ok)
    print(f"| program | {' | '.join(f'{p:g} mm / {a:g}°' for p, a in LEVELS)} |")
    print("|---|" + "---:|" * len(LEVELS))
    for name, (path, _) in programs.items():
        cells = []
        for level in LEVELS:
            oks = results[(path, level)]
            cells.append(f"{100.0 * sum(oks) / len(oks):.0f} % ({sum(oks)}/{len(oks)})")
        print(f"| {name} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
