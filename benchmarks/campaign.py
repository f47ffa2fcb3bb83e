"""Campaign benchmarks (numbers quoted in docs/performance.md).

1. ``lmobj run PROGRAM --trials N --jobs 1`` against ``--jobs 2`` (whole processes, as a user runs them),
   alternated, ``--repeat`` times each: median wall times and their ratio, with the machine's CPU count
   and load average before and after (the machine may be shared), and the CPU time (user + system) the
   command and its workers used. ``--wait-idle S`` first waits up to S seconds for the one-minute load
   average to fall below 0.5.
2. What recording costs a trial, for ``--rerun-failures``: the same trials with and without a Rerun
   recorder, alternated in one process (one PyBullet client, as a campaign worker): re-running the failed
   trials with a recorder costs ``failures × t_recorded``, recording every trial and keeping the failed
   ones ``N × (t_recorded − t_plain)``; the first is cheaper while the failure rate is below
   ``(t_recorded − t_plain) / t_recorded``.

    python benchmarks/campaign.py [--program examples/goujon/goujon.lmo] [--trials 12] [--repeat 3]
                                  [--record-trials 6] [--uncertainty 1,1]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def children_cpu() -> float:
    import resource

    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def jobs_ratio(program: Path, trials: int, repeat: int, uncertainty: str) -> None:
    walls: dict[int, list[float]] = {1: [], 2: []}
    cpus: dict[int, list[float]] = {1: [], 2: []}
    rates = {}
    print(f"nproc {os.cpu_count()}, load average before: {load()}")
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeat):
            for jobs in ((1, 2) if r % 2 == 0 else (2, 1)):
                out = Path(tmp) / f"r{jobs}.json"
                cmd = [sys.executable, "-m", "lmobj.runtime", "run", str(program), "--trials", str(trials),
                       "--jobs", str(jobs), "--uncertainty", uncertainty, "--report", str(out)]
                t0, c0 = time.perf_counter(), children_cpu()
                p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
                wall, cpu = time.perf_counter() - t0, children_cpu() - c0
                if p.returncode not in (0, 3):
                    sys.exit(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr}")
                walls[jobs].append(wall)
                cpus[jobs].append(cpu)
                s = json.loads(out.read_text())["summary"]
                rates[jobs] = f"{s['ok']}/{s['trials']}"
                print(f"  run {r + 1}, --jobs {jobs}: {wall:.2f} s, CPU {cpu:.2f} s (success {rates[jobs]}; load "
                      f"{load()})", flush=True)
    print(f"load average after: {load()}")
    m1, m2 = statistics.median(walls[1]), statistics.median(walls[2])
    print(f"\n| command | median wall (s) | median CPU, user + system (s) | runs |\n|---|---:|---:|---:|")
    for jobs, m in ((1, m1), (2, m2)):
        print(f"| lmobj run {program.relative_to(ROOT)} --trials {trials} --uncertainty {uncertainty} --jobs {jobs} "
              f"| {m:.2f} | {statistics.median(cpus[jobs]):.2f} | {len(walls[jobs])} |")
    print(f"\nspeed-up --jobs 2 / --jobs 1: {m1 / m2:.2f}×")


def recording_cost(program: Path, trials: int, uncertainty: str) -> None:
    from lmobj.runtime import campaign as C
    from lmobj.runtime.load import load as load_program

    loaded = load_program(program)
    assert loaded.ok, loaded.diagnostics
    level = tuple(float(x) for x in uncertainty.split(","))
    with tempfile.TemporaryDirectory() as tmp:
        settings = C.Settings(model_dir=Path(tmp), record_dir=Path(tmp))
        C.init_worker(loaded, settings, in_pool=False)
        C.run_job(C.Job(0, level, 0))  # warm-up (imports)
        C.run_job(C.Job(0, level, 0, record=True))
        plain, recorded = [], []
        for seed in range(trials):
            for record in ((False, True) if seed % 2 == 0 else (True, False)):
                t0 = time.perf_counter()
                C.run_job(C.Job(seed, level, seed, record=record))
                (recorded if record else plain).append(time.perf_counter() - t0)
        C.close_worker()
    tp, tr = statistics.median(plain), statistics.median(recorded)
    print(f"\n| trial of {program.relative_to(ROOT)} | median wall (s) |\n|---|---:|")
    print(f"| without a recorder | {tp:.3f} |\n| with a recorder | {tr:.3f} |")
    print(f"\nrecording costs {100 * (tr - tp) / tp:+.0f} % a trial; re-running the failed trials is cheaper than "
          f"recording all of them while fewer than {100 * (tr - tp) / tr:.0f} % fail "
          f"(N = {trials}, load average {load()})")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--program", type=Path, default=ROOT / "examples" / "goujon" / "goujon.lmo")
    ap.add_argument("--trials", type=int, default=12)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--record-trials", type=int, default=6)
    ap.add_argument("--uncertainty", default="1,1")
    ap.add_argument("--skip-jobs", action="store_true", help="only the recording cost")
    ap.add_argument("--wait-idle", type=float, default=0.0, metavar="S",
                    help="wait up to S seconds for the 1-minute load average to fall below 0.5 first")
    args = ap.parse_args()
    program = args.program.resolve()
    deadline = time.monotonic() + args.wait_idle
    while os.getloadavg()[0] >= 0.5 and time.monotonic() < deadline:
        time.sleep(10)
    if not args.skip_jobs:
        jobs_ratio(program, args.trials, args.repeat, args.uncertainty)
    if args.record_trials:
        recording_cost(program, args.record_trials, args.uncertainty)


if __name__ == "__main__":
    main()
