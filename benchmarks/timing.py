"""Whole-process timing shared by the benchmark scripts: median wall time of commands run side by side."""

from __future__ import annotations

import os
import statistics
import subprocess
import time


def median_wall_times(commands: dict[str, tuple[list[str], dict]], runs: int, warm: str) -> dict[str, float]:
    """Median wall time (s) of each ``name: (argv, extra environment)``, interleaved ``runs`` times,
    after one run of ``warm`` to fill the caches."""
    subprocess.run(commands[warm][0], check=True, env={**os.environ, **commands[warm][1]})
    times: dict[str, list[float]] = {k: [] for k in commands}
    for _ in range(runs):
        for name, (cmd, env) in commands.items():
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, env={**os.environ, **env})
            times[name].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}


def print_times(times: dict[str, float]) -> None:
    print("| command | median wall time (s) |")
    print("|---|---:|")
    for name, t in times.items():
        print(f"| {name} | {t:.3f} |")
