"""Cost of recording (issue 6; numbers quoted in docs/performance.md): the same run of an example with
and without ``--rerun``, interleaved, median wall time of ``execute`` (recorder set-up and flush
included, compile excluded), and the recording's size.

    python benchmarks/recording.py [--runs 7] [--example annexe-a/simplifie]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
os.environ.setdefault("RERUN_ANALYTICS", "0")


def main() -> None:
    from lmobj.compiler.pipeline import compile_program
    from lmobj.runtime.executor import Options
    from lmobj.runtime.record import Recorder
    from lmobj.runtime.run import execute

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--example", default="annexe-a/simplifie")
    args = ap.parse_args()
    r = compile_program(ROOT / "examples" / f"{args.example}.lmo", target=None)
    out = Path(tempfile.mkdtemp()) / "run.rrd"

    def once(recording: bool) -> float:
        t0 = time.perf_counter()
        recorder = Recorder(r.ir.name, r.world, path=out) if recording else None
        execute(r.ir, r.world, Options(), model_dir=out.parent, recorder=recorder)
        return time.perf_counter() - t0

    once(True), once(False)  # warm-up: imports, caches
    plain, recorded = [], []
    for _ in range(args.runs):
        plain.append(once(False))
        recorded.append(once(True))
    a, b = statistics.median(plain), statistics.median(recorded)
    print("| example | without --rerun, median (s) | with --rerun, median (s) | slowdown | recording |")
    print("|---|---:|---:|---:|---:|")
    print(f"| {args.example} | {a:.3f} | {b:.3f} | {100 * (b / a - 1):+.0f} % | {out.stat().st_size / 1e6:.2f} MB |")


if __name__ == "__main__":
    main()
