"""Conformance of the compiled artifacts (numbers quoted in docs/performance.md): every example, and the
programs of tests/conformance/, compiled to LM and to IR JSON, each run from its file on the same seeds
at ``--uncertainty`` (default 1 mm, 1°); per program, how often the two runs end the same way (the same
outcome, failing at the same source line) and the largest difference of a true final pose (any solid
or the tool) between them, in mm and degrees. A run pair agrees when the outcome and line are the same
and every pose is within 0.2 mm and 0.2°.

    python benchmarks/conformance.py [--seeds 20] [--jobs 2] [--uncertainty 1,1] [--extra]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ["annexe-a/simplifie", "annexe-a/planifie", "goujon/goujon", "cube/cube", "bas-niveau/bas-niveau",
            "figure-3-2/figure-3-2", "figure-3-4/figure-3-4"]
EXTRA = sorted(p.stem for p in (ROOT / "tests" / "conformance").glob("*.lmo"))
_files: dict = {}


def _pose_error(a: dict, b: dict) -> tuple[float, float]:
    dist = float(np.linalg.norm(np.subtract(a["position"], b["position"])))
    qa, qb = np.array(a["quaternion"], float), np.array(b["quaternion"], float)
    c = min(1.0, abs(float(np.dot(qa / np.linalg.norm(qa), qb / np.linalg.norm(qb)))))
    return dist, math.degrees(2.0 * math.atan2(math.sqrt(max(0.0, 1.0 - c * c)), c))


def _artifacts(program: Path):
    """(the loaded IR file, the loaded LM file) of a program, compiled once per process."""
    from lmobj.compiler.pipeline import compile_program
    from lmobj.runtime.load import load

    if program not in _files:
        out = Path(tempfile.mkdtemp(prefix="lmobj-conformance-"))
        loaded = []
        for target, suffix in (("ir", ".json"), ("lm", ".lm")):
            r = compile_program(program, target=target, emit_src=True, out_dir=out)
            assert r.ok, r.diagnostics
            path = out / (program.stem + suffix)
            path.write_text(r.output, encoding="utf-8")
            loaded.append(load(path))
            assert loaded[-1].ok, loaded[-1].diagnostics
        _files[program] = tuple(loaded) + (out,)
    return _files[program]


def pair(job):
    """One seed: (program, seed, IR outcome, LM outcome, same line, max mm, max deg, IR wall s, LM wall s)."""
    from lmobj.runtime.executor import Options
    from lmobj.runtime.run import execute_loaded

    program, seed, uncertainty = job
    ir_file, lm_file, out = _artifacts(program)
    reports, walls = [], []
    for loaded, sub in ((ir_file, "ir"), (lm_file, "lm")):
        model_dir = out / f"{sub}-{seed}"
        model_dir.mkdir(exist_ok=True)
        t0 = time.perf_counter()
        reports.append(execute_loaded(loaded, Options(uncertainty=uncertainty, seed=seed), model_dir=model_dir))
        walls.append(time.perf_counter() - t0)
    ir, lm = reports
    same_line = ir.status == lm.status and (ir.status == "ok" or ir.failure["line"] == lm.failure.get("source_line"))
    errors = [_pose_error(p, lm.true_final[n]) for n, p in ir.true_final.items() if n in lm.true_final]
    mm = max((e[0] for e in errors), default=0.0)
    deg = max((e[1] for e in errors), default=0.0)
    return program.stem, seed, ir.status, lm.status, same_line, mm, deg, walls[0], walls[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--uncertainty", default="1,1")
    ap.add_argument("--extra", action="store_true", help="also the programs of tests/conformance/")
    args = ap.parse_args(argv)
    u = tuple(float(x) for x in args.uncertainty.split(","))
    programs = [ROOT / "examples" / f"{e}.lmo" for e in EXAMPLES]
    if args.extra:
        programs += [ROOT / "tests" / "conformance" / f"{e}.lmo" for e in EXTRA]
    jobs = [(p, s, u) for p in programs for s in range(args.seeds)]
    started = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(pair, jobs))
    print(f"# conformance: {len(programs)} programs × {args.seeds} seeds at {u[0]:g} mm, {u[1]:g}° "
          f"({time.perf_counter() - started:.0f} s wall, {args.jobs} jobs)\n")
    print("| program | runs | IR ok | LM ok | same outcome and line | agree (≤ 0.2 mm, ≤ 0.2°) | max Δ mm | max Δ ° | "
          "median wall IR / LM (s) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    total = agree_all = 0
    for program in programs:
        mine = [r for r in rows if r[0] == program.stem]
        agree = [r for r in mine if r[4] and r[5] <= 0.2 and r[6] <= 0.2]
        total += len(mine)
        agree_all += len(agree)
        print(f"| {program.stem} | {len(mine)} | {sum(r[2] == 'ok' for r in mine)} | {sum(r[3] == 'ok' for r in mine)} | "
              f"{sum(r[4] for r in mine)} | {len(agree)} | {max(r[5] for r in mine):.4f} | {max(r[6] for r in mine):.4f} | "
              f"{np.median([r[7] for r in mine]):.2f} / {np.median([r[8] for r in mine]):.2f} |")
    print(f"\nagreement: {agree_all}/{total} run pairs")
    return 0 if agree_all == total else 1


if __name__ == "__main__":
    sys.exit(main())
