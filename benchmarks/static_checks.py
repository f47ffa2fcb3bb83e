"""What the static checks cost (compiler/static_checks.py): every example checked with and without them, in
process and as a whole `lmobjc --check` process.

    python benchmarks/static_checks.py [--repeat 11] [--runs 11]

1. In process, after import and one warm-up: `compile_program(example, target=None)` stopping after the
   lowering (`stop_after="lower"`) and after the static checks (the default), alternated, median of
   --repeat runs each; the difference is the checks; and how many poses they sampled (IK targets,
   sweep samples).
2. Whole process on the simplified Annexe A program: `lmobjc --check --stop-after check` (the front end
   alone, what `--check` was before the checks), `--stop-after lower`, and `--check` (everything),
   alternated --runs times; medians.

Prints Markdown tables for docs/performance.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from timing import median_wall_times, print_times  # benchmarks/timing.py

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
SIMPLIFIED = EXAMPLES / "annexe-a" / "simplifie.lmo"


def in_process(path: Path, repeat: int) -> tuple[float, float, int, int]:
    """Median seconds without and with the static checks, and the IK solves and sweep samples of one run."""
    from lmobj.compiler import arm, static_checks
    from lmobj.compiler.pipeline import compile_program

    counts = {"ik": 0, "samples": 0}
    ik, fk_batch = arm.Arm.ik, arm.Arm.fk_batch

    def counted_ik(self, *a, **k):
        counts["ik"] += 1
        return ik(self, *a, **k)

    def counted_fk(self, qs):
        out = fk_batch(self, qs)
        counts["samples"] += len(out[1])
        return out

    without, with_ = [], []
    for i in range(repeat + 1):  # the first run warms caches and is dropped
        t0 = time.perf_counter()
        r = compile_program(path, target=None, stop_after="lower")
        t1 = time.perf_counter()
        if i == 1:
            arm.Arm.ik, arm.Arm.fk_batch = counted_ik, counted_fk
        r2 = compile_program(path, target=None)
        arm.Arm.ik, arm.Arm.fk_batch = ik, fk_batch
        t2 = time.perf_counter()
        assert r.ok and r2.ok and not r2.diagnostics, [d.message for d in r2.diagnostics]
        if i:
            without.append(t1 - t0)
            with_.append(t2 - t1)
    assert static_checks.SWEEP_STEP_MM > 0
    return statistics.median(without), statistics.median(with_), counts["ik"], counts["samples"]


def whole_process(runs: int) -> dict[str, float]:
    base = [sys.executable, "-m", "lmobj.compiler.cli", "--check", "-q"]
    return median_wall_times({
        "python -c pass": ([sys.executable, "-c", "pass"], {}),
        "lmobjc --check --stop-after check simplifie.lmo": (base + ["--stop-after", "check", str(SIMPLIFIED)], {}),
        "lmobjc --check --stop-after lower simplifie.lmo": (base + ["--stop-after", "lower", str(SIMPLIFIED)], {}),
        "lmobjc --check simplifie.lmo": (base + [str(SIMPLIFIED)], {}),
    }, runs, warm="lmobjc --check simplifie.lmo")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=11)
    ap.add_argument("--runs", type=int, default=11)
    args = ap.parse_args()
    print("| example | compile without the checks (ms) | with them (ms) | the checks (ms) | IK solves | sweep samples |")
    print("|---|---:|---:|---:|---:|---:|")
    for path in sorted(EXAMPLES.glob("*/*.lmo")):
        without, with_, ik, samples = in_process(path, args.repeat)
        print(f"| {path.parent.name}/{path.name} | {without * 1000:.1f} | {with_ * 1000:.1f} | "
              f"{(with_ - without) * 1000:.1f} | {ik} | {samples} |")
    print()
    print_times(whole_process(args.runs))


if __name__ == "__main__":
    main()
