"""Compile benchmark: every example compiled to LM, in process and as a whole `lmobjc` process, and the
simplified Annexe A program step by step beside the thesis's table (§4.5.2).

    python benchmarks/compile.py [--repeat 21] [--runs 15]

1. In process, after import and one warm-up compile: `compile_program(example, target="lm")` (read,
   parse, build the world, check, lower with the solver, write LM), median of --repeat runs, and the
   part of it spent lowering and writing.
2. Steps A–G of the simplified Annexe A program (examples/annexe-a/simplifie.lmo): the lowering time
   of each instruction (solving its situation, following the model, computing contact parameters),
   median of --repeat runs, beside the thesis's CPU times for the LISP interpretation of each step.
3. Whole process: `lmobjc examples/annexe-a/simplifie.lmo -o OUT` against `python -c pass`, run
   alternately --runs times each in this one run; medians.

Prints Markdown tables for docs/performance.md.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from timing import median_wall_times, print_times  # benchmarks/timing.py

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
SIMPLIFIED = EXAMPLES / "annexe-a" / "simplifie.lmo"
#: thesis §4.5.2: CPU time (ms) of the LISP interpretation of each step of the second Annexe A version
THESIS_MS = {"A": 380, "B": 500, "C": 4400, "D": 1800, "E": 1600, "F": 1500, "G": 800}


def in_process(path: Path, repeat: int) -> tuple[float, float]:
    """Median seconds of a whole compile (what `compile_program(path, target="lm")` does), and of its
    lowering and LM-writing part."""
    import io

    from lmobj.compiler import ir, pipeline
    from lmobj.compiler.diagnostics import Diagnostics
    from lmobj.compiler.lowering import lower
    from lmobj.targets import lm

    totals, lowers = [], []
    for _ in range(repeat + 1):  # the first run warms caches and is dropped
        t0 = time.perf_counter()
        checked = pipeline.check_program(path)
        t1 = time.perf_counter()
        diags = Diagnostics()
        program = lower(checked.typed, diags)
        ir.verify(program)
        out = io.StringIO()
        lm.emit(program, out)
        t2 = time.perf_counter()
        assert checked.ok and not diags.has_errors and out.getvalue()
        totals.append(t2 - t0)
        lowers.append(t2 - t1)
    return statistics.median(totals[1:]), statistics.median(lowers[1:])


def steps(repeat: int) -> list[tuple[str, int, str, float]]:
    """(step letter, line, instruction, median ms) for each instruction of the simplified program."""
    from lmobj.compiler import pipeline
    from lmobj.compiler.lowering.context import Lowering

    times: dict[int, list[float]] = {}
    original = Lowering.instruction

    def timed(self, ins):
        t0 = time.perf_counter()
        try:
            return original(self, ins)
        finally:
            times.setdefault(ins.span.start, []).append(time.perf_counter() - t0)

    Lowering.instruction = timed
    try:
        for _ in range(repeat + 1):
            result = pipeline.compile_program(SIMPLIFIED, target="lm")
            assert result.ok
    finally:
        Lowering.instruction = original
    text = SIMPLIFIED.read_text(encoding="utf-8")
    rows = []
    for start, samples in sorted(times.items()):
        line = text.count("\n", 0, start) + 1
        source = text.splitlines()[line - 1]
        letter = source.rsplit(";", 1)[1].strip() if ";" in source else ""
        head = source.split(";")[0].strip()
        rows.append((letter, line, head, statistics.median(samples[1:]) * 1000.0))
    return rows


def whole_process(runs: int) -> dict[str, float]:
    out = Path(tempfile.mkdtemp()) / "simplifie.lm"
    lmobjc = [sys.executable, "-m", "lmobj.compiler.cli", str(SIMPLIFIED), "-o", str(out), "-q"]
    return median_wall_times({"python -c pass": ([sys.executable, "-c", "pass"], {}),
                              "lmobjc simplifie.lmo -o simplifie.lm": (lmobjc, {})},
                             runs, warm="lmobjc simplifie.lmo -o simplifie.lm")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--runs", type=int, default=15)
    args = ap.parse_args()
    print("| example | instructions | compile to LM (ms) | of which lowering + LM (ms) |")
    print("|---|---:|---:|---:|")
    for path in sorted(EXAMPLES.glob("*/*.lmo")):
        n = sum(1 for line in path.read_text(encoding="utf-8").splitlines() if line.startswith("("))
        total, low = in_process(path, args.repeat)
        print(f"| {path.parent.name}/{path.name} | {n} | {total * 1000:.1f} | {low * 1000:.1f} |")
    print()
    print("| step | line | instruction | lowering (ms) | thesis, LISP (ms) |")
    print("|---|---:|---|---:|---:|")
    total = 0.0
    for letter, line, head, ms in steps(args.repeat):
        total += ms
        thesis = THESIS_MS.get(letter, "")
        print(f"| {letter or '–'} | {line} | `{head}` | {ms:.2f} | {thesis} |")
    print(f"| all | | | {total:.2f} | {sum(THESIS_MS.values())} |")
    print()
    print_times(whole_process(args.runs))


if __name__ == "__main__":
    main()
