"""Campaigns: ``lmobj run --trials N`` (seeds S…S+N−1) and ``--sweep LIST`` (the same seeds at each
uncertainty level), their reports, the success-rate table and plot (docs/runtime.md).

A campaign is a list of :class:`Job` (an uncertainty level and a seed). With ``jobs`` 1 they run in this
process; otherwise in a process pool whose workers are set up once by :func:`init_worker` — PyBullet
imported, the loaded program received (not compiled again), one PyBullet client kept for every trial
— and each trial is :func:`run_job`. A run resets its client's simulation, so a trial's result depends
on its seed and level only: the report is the same whatever ``jobs`` and the order trials finish in
(except wall times). Workers are forked where that is the platform's way (Linux), spawned elsewhere.

With a recording folder (``--rerun-failures DIR``), a failed trial is run again with a recorder: a
campaign's trials mostly succeed, and recording every trial to keep the failures costs more
(docs/performance.md). The re-run is the same run (same seed, same level); the report says if its
outcome ever differed.

Reports: ``lmobj-campaign/1`` (one level) and ``lmobj-sweep/1`` (several), each trial an entry of
:func:`trial_entry`; the summary has the success rate and its Wilson 95 % interval (:func:`wilson`).
The sweep table (JSON, Markdown) and its plot (PNG, matplotlib, imported only here and only then) go
into the report folder. Progress is shown on standard error (:class:`Progress`: tqdm on a terminal,
a line per tenth otherwise), from the start.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

FORMAT = "lmobj-campaign/1"
SWEEP_FORMAT = "lmobj-sweep/1"
TABLE_FORMAT = "lmobj-sweep-table/1"
Z95 = 1.959963984540054  # the standard normal's 97.5 % quantile


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a success rate ``k``/``n`` (95 % by default)."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    d = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / d
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, centre - half), min(1.0, centre + half)


@dataclass(frozen=True)
class Settings:
    """What every trial of a campaign shares (picklable: it goes to the workers)."""

    noise: float = 0.0
    displace: tuple = ()
    acceleration: float | None = None
    grasp_error: tuple = (0.0, 0.0)  # --grasp-error (mm, degrees)
    model_dir: Path | None = None
    record_dir: Path | None = None  # --rerun-failures


@dataclass(frozen=True)
class Job:
    index: int  # the trial's place in the campaign
    level: tuple  # (mm, degrees)
    seed: int
    record: bool = False


# -- one trial -------------------------------------------------------------------------------------

_worker: dict = {}


def init_worker(loaded, settings: Settings, in_pool: bool = True) -> None:
    """Set a process up for trials: PyBullet imported and one client opened, the program kept. In a
    pool's worker Ctrl-C is left to the parent, which stops the campaign."""
    if in_pool:
        import signal

        signal.signal(signal.SIGINT, signal.SIG_IGN)
    from .run import connect, import_pybullet
    from .summary import targets_of

    p = import_pybullet()
    old = _worker.get("client")
    if old is not None and p.isConnected(physicsClientId=old):
        p.disconnect(physicsClientId=old)
    _worker.update(loaded=loaded, settings=settings, client=connect(False), targets=targets_of(loaded))


def close_worker() -> None:
    client = _worker.pop("client", None)
    if client is not None:
        from .run import import_pybullet

        p = import_pybullet()
        if p.isConnected(physicsClientId=client):
            p.disconnect(physicsClientId=client)
    _worker.clear()


def recording_path(record_dir: Path, name: str, job: Job, sweep: bool) -> Path:
    level = f"-u{job.level[0]:g}" if sweep else ""
    return Path(record_dir) / f"{name}{level}-seed{job.seed}.rrd"


def run_job(job: Job, sweep: bool = False) -> dict:
    """One trial in this process's client: its report entry (:func:`trial_entry`)."""
    from .executor import OptionError, Options
    from .run import execute_loaded

    loaded, settings = _worker["loaded"], _worker["settings"]
    options = Options(uncertainty=tuple(job.level), seed=job.seed, noise=settings.noise,
                      displace=tuple(settings.displace), grasp_error=tuple(settings.grasp_error))
    if settings.acceleration is not None:
        options.acceleration = settings.acceleration
    recorder = path = None
    started = time.perf_counter()
    try:
        if job.record:
            from .record import Recorder
            from .view import program_features

            path = recording_path(settings.record_dir, loaded.name, job, sweep)
            recorder = Recorder(loaded.name, loaded.world, path=path, features=program_features(loaded),
                                recording_id=path.stem)
        try:
            report = execute_loaded(loaded, options, model_dir=settings.model_dir, recorder=recorder,
                                    client=_worker["client"])
        except BaseException:  # an error, an interruption: no recording of a trial that did not end
            if recorder is not None:
                recorder.close(keep=False)
            raise
    except OptionError as e:
        return {"index": job.index, "usage_error": str(e)}
    except Exception as e:  # noqa: BLE001 - a bug in one trial: reported, the campaign goes on
        return {"index": job.index, "seed": job.seed, "uncertainty": list(job.level), "outcome": "error",
                "failure": {"message": f"internal error: {type(e).__name__}: {e}"}, "errors": {},
                "sim_time_s": None, "wall_time_s": round(time.perf_counter() - started, 3)}
    entry = trial_entry(report, job, _worker["targets"])
    if recorder is not None and recorder.error is not None:  # the trial stands; its recording does not
        entry["recording_error"] = str(recorder.error)
    elif path is not None:
        entry["recording"] = str(path)
    return entry


def trial_entry(report, job: Job, targets) -> dict:
    """A trial in a campaign report: seed, level, outcome, failure, pose errors, durations."""
    from .summary import solid_errors, source_steps

    failure = None
    if report.failure is not None:
        f = report.failure
        failure = {k: f.get(k) for k in ("message", "file", "line", "column", "instr")}
        if f.get("source_line") is not None:
            failure["source_line"] = f["source_line"]
    instructions, entries = source_steps(report)
    return {"index": job.index, "seed": job.seed, "uncertainty": list(job.level),
            "outcome": "ok" if report.status == "ok" else "failed", "failure": failure,
            "instructions": instructions, "entries": entries,
            "errors": solid_errors(report, targets),
            "sim_time_s": round(report.sim_time_s, 6), "wall_time_s": round(report.wall_time_s, 3)}


# -- progress --------------------------------------------------------------------------------------

def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


class Progress:
    """Trials done, elapsed time and ETA on standard error, shown from the start: a tqdm bar on a
    terminal (refreshed twice a second, so that the first trial is not a silence), else a line at
    the start, at each tenth of the trials and at the end."""

    def __init__(self, total: int, desc: str = "", stream=None):
        self.stream = stream if stream is not None else sys.stderr
        self.total, self.done, self.failed = total, 0, 0
        self.start = time.monotonic()
        try:
            self.tty = self.stream.isatty()
        except (AttributeError, ValueError):
            self.tty = False
        self.bar = None
        self._stop = threading.Event()
        self._thread = None
        if self.tty:
            from tqdm import tqdm

            tqdm.monitor_interval = 0  # no monitor thread (the campaign's pool may fork)
            try:
                width = os.get_terminal_size(self.stream.fileno()).columns
            except (AttributeError, OSError, ValueError):
                width = 0
            # a terminal without a size: 80 × 24
            sized: dict[str, bool | int] = {"dynamic_ncols": True} if width > 0 else {"ncols": 80, "nrows": 24}
            self.bar = tqdm(total=total, desc=desc, unit="trial", file=self.stream, smoothing=0.0, mininterval=0.2,
                            leave=True, **sized,
                            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} trials "
                                       "[{elapsed} elapsed, ETA {remaining}{postfix}]")
            self.bar.refresh()
            self._thread = threading.Thread(target=self._tick, name="lmobj-progress", daemon=True)
            self._thread.start()
        else:
            self._line()

    def _tick(self) -> None:
        bar = self.bar
        assert bar is not None  # the thread runs with a bar
        while not self._stop.wait(0.5):
            bar.refresh()

    def _line(self) -> None:
        elapsed = time.monotonic() - self.start
        eta = "?" if not self.done else _clock(elapsed / self.done * (self.total - self.done))
        failed = f", {self.failed} failed" if self.failed else ""
        self.stream.write(f"trials: {self.done}/{self.total}{failed} (elapsed {_clock(elapsed)}, ETA {eta})\n")
        self.stream.flush()

    def advance(self, failed: bool = False) -> None:
        self.done += 1
        self.failed += bool(failed)
        if self.bar is not None:
            if failed:
                self.bar.set_postfix_str(f"{self.failed} failed", refresh=False)
            self.bar.update(1)
        elif self.done == self.total or self.done % max(1, self.total // 10) == 0:
            self._line()

    def add(self, n: int) -> None:
        """``n`` more steps (failed trials re-run with a recorder)."""
        self.total += n
        if self.bar is not None:
            self.bar.total = self.total
            self.bar.refresh()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        if self.bar is not None:
            self.bar.close()


# -- running ---------------------------------------------------------------------------------------

class UsageProblem(Exception):
    """A trial found an option the world cannot take (``--displace nowhere=…``)."""


def _merge_recording(entries: dict, rerun: dict) -> None:
    original = entries[rerun["index"]]
    for key in ("recording", "recording_error"):
        if key in rerun:
            original[key] = rerun[key]
    same = (rerun.get("outcome"), (rerun.get("failure") or {}).get("line")) == \
        (original.get("outcome"), (original.get("failure") or {}).get("line"))
    if not same:
        original["recording_note"] = (f"the recorded re-run ended otherwise: {rerun.get('outcome')}"
                                      f" ({(rerun.get('failure') or {}).get('message')})")


def run_jobs(loaded, settings: Settings, jobs: list[Job], n_jobs: int, progress: Progress | None = None,
             sweep: bool = False, entries: dict | None = None) -> list[dict]:
    """Every job's entry, in the jobs' order. Failed trials are re-run with a recorder when
    ``settings.record_dir`` is set. Raises :class:`UsageProblem`. ``entries`` (index -> entry) gets
    each trial's entry as it ends: what the caller has when the campaign is interrupted (a
    KeyboardInterrupt: SIGINT, SIGTERM), which stops the workers before it goes on."""
    record = settings.record_dir is not None
    entries = {} if entries is None else entries

    def done(entry: dict, rerun: bool) -> bool:
        """Take an entry in; True when the trial is to be re-run with a recorder."""
        if "usage_error" in entry:
            raise UsageProblem(entry["usage_error"])
        if rerun:
            _merge_recording(entries, entry)
            if progress is not None:
                progress.advance()
            return False
        entries[entry["index"]] = entry
        failed = entry["outcome"] != "ok"
        if progress is not None:
            progress.advance(failed)
        if failed and record:
            if progress is not None:
                progress.add(1)
            return True
        return False

    def again(job: Job) -> Job:
        return Job(job.index, job.level, job.seed, record=True)

    if n_jobs <= 1 or len(jobs) <= 1:
        init_worker(loaded, settings, in_pool=False)
        try:
            for job in jobs:
                if done(run_job(job, sweep), False):
                    done(run_job(again(job), sweep), True)
        finally:
            close_worker()
        return [entries[j.index] for j in jobs]

    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    method = "fork" if sys.platform.startswith("linux") else "spawn"
    pool = ProcessPoolExecutor(max_workers=min(n_jobs, len(jobs)), mp_context=multiprocessing.get_context(method),
                               initializer=init_worker, initargs=(loaded, settings, True))
    by_future = {}
    try:
        for job in jobs:  # the workers start (fork) at the first submission, before any thread of ours
            by_future[pool.submit(run_job, job, sweep)] = (job, False)
        pending = set(by_future)
        while pending:
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for fut in finished:
                job, rerun = by_future.pop(fut)
                if done(fut.result(), rerun):
                    nxt = pool.submit(run_job, again(job), sweep)
                    by_future[nxt] = (job, True)
                    pending.add(nxt)
    except BaseException:
        _stop_pool(pool, settings.record_dir)
        raise
    pool.shutdown(wait=True)
    return [entries[j.index] for j in jobs]


def _stop_pool(pool, record_dir: Path | None) -> None:
    """Stop a pool at once (Ctrl-C, SIGTERM, an error): no trial is started, the running ones are
    killed with their workers (SIGTERM, then SIGKILL for any still there after 5 s), and the
    recordings they were making are removed (a recording is renamed into place only once whole)."""
    workers = list((getattr(pool, "_processes", None) or {}).values())  # the pool has no public way
    pool.shutdown(wait=False, cancel_futures=True)
    for w in workers:
        w.terminate()
    deadline = time.monotonic() + 5.0
    for w in workers:
        w.join(max(0.0, deadline - time.monotonic()))
        if w.is_alive():
            w.kill()
            w.join()
    if record_dir is not None:
        for tmp in Path(record_dir).glob(".*.rrd.*.tmp"):
            try:
                tmp.unlink()
            except OSError:
                pass


# -- reports ---------------------------------------------------------------------------------------

def _stats(values: list[float]) -> dict | None:
    values = [v for v in values if v is not None]
    if not values:
        return None
    return {"median": round(statistics.median(values), 6), "max": round(max(values), 6)}


def summary(entries: list[dict]) -> dict:
    n = len(entries)
    ok = sum(e["outcome"] == "ok" for e in entries)
    errors = sum(e["outcome"] == "error" for e in entries)
    lo, hi = wilson(ok, n)
    failures: dict = {}
    for e in entries:
        if e["outcome"] == "ok":
            continue
        f = e.get("failure") or {}
        key = (f.get("line"), f.get("instr"))
        item = failures.setdefault(key, {"line": f.get("line"), "instr": f.get("instr"), "count": 0, "seeds": [],
                                         "message": f.get("message")})
        item["count"] += 1
        item["seeds"].append(e["seed"])
    pose_errors: dict = {}
    names = sorted({name for e in entries for name in e.get("errors", {})})
    for name in names:
        out = {}
        for versus in ("vs_target", "vs_model"):
            got = [e["errors"][name][versus] for e in entries if e.get("errors", {}).get(name, {}).get(versus)]
            if got:
                out[versus] = {"mm": _stats([g[0] for g in got]), "deg": _stats([g[1] for g in got])}
        if out:
            pose_errors[name] = out
    sims = [e["sim_time_s"] for e in entries if e.get("sim_time_s") is not None]
    walls = [e["wall_time_s"] for e in entries if e.get("wall_time_s") is not None]
    return {"trials": n, "ok": ok, "failed": n - ok - errors, "errors": errors,
            "success_rate": round(ok / n, 6) if n else None, "wilson_95": [round(lo, 6), round(hi, 6)],
            "failures": sorted(failures.values(), key=lambda x: (-x["count"], x["line"] or 0)),
            "pose_errors": pose_errors,
            "sim_time_s": _total(sims, 6), "wall_time_s": _total(walls, 3)}


def _total(values: list[float], digits: int) -> dict | None:
    if not values:
        return None
    return {"median": round(statistics.median(values), digits), "total": round(sum(values), digits)}


@dataclass
class Campaign:
    """What was run and how (the report's header)."""

    program: str
    file: str
    input: str
    seed: int
    trials: int
    settings: Settings
    jobs: int
    levels: list = field(default_factory=list)  # [(mm, deg)]


def _options(c: Campaign) -> dict:
    s = c.settings
    return {"seed": c.seed, "trials": c.trials, "seeds": [c.seed, c.seed + c.trials - 1], "noise": s.noise,
            "displace": {name: list(d) for name, d in s.displace}, "acceleration": s.acceleration,
            "grasp_error": list(s.grasp_error)}


def _strip(entry: dict) -> dict:
    return {k: v for k, v in entry.items() if k != "index"}


def campaign_report(c: Campaign, entries: list[dict], wall_time_s: float) -> dict:
    level = c.levels[0]
    return {"format": FORMAT, "program": c.program, "file": c.file, "input": c.input,
            "options": {"uncertainty": list(level), **_options(c)}, "jobs": c.jobs,
            "wall_time_s": round(wall_time_s, 3), "summary": summary(entries),
            "trials": [_strip(e) for e in entries]}


def by_level(c: Campaign, entries: list[dict]) -> list[list[dict]]:
    """The entries of each level (by their index: an interrupted sweep has only some)."""
    return [[e for e in entries if i * c.trials <= e["index"] < (i + 1) * c.trials] for i in range(len(c.levels))]


def sweep_table(c: Campaign, entries: list[dict]) -> list[dict]:
    rows = []
    for level, group in zip(c.levels, by_level(c, entries)):
        s = summary(group)
        rows.append({"uncertainty": list(level), "trials": s["trials"], "ok": s["ok"], "failed": s["failed"],
                     "errors": s["errors"], "success_rate": s["success_rate"], "wilson_95": s["wilson_95"]})
    return rows


def sweep_report(c: Campaign, entries: list[dict], wall_time_s: float) -> dict:
    levels = [{"uncertainty": list(level), "summary": summary(group), "trials": [_strip(e) for e in group]}
              for level, group in zip(c.levels, by_level(c, entries))]
    return {"format": SWEEP_FORMAT, "program": c.program, "file": c.file, "input": c.input,
            "options": _options(c), "jobs": c.jobs, "wall_time_s": round(wall_time_s, 3),
            "table": sweep_table(c, entries), "levels": levels}


def table_json(c: Campaign, rows: list[dict]) -> dict:
    return {"format": TABLE_FORMAT, "program": c.program, "file": c.file, "options": _options(c),
            "success": "the run reached the program's end (no failed instruction)", "levels": rows}


def _pct(x: float) -> str:
    return f"{100.0 * x:.1f} %"


def trials_markdown(c: Campaign, entries: list[dict]) -> str:
    level = c.levels[0]
    s = summary(entries)
    lines = [f"{c.file}: {c.trials} trials, seeds {c.seed}…{c.seed + c.trials - 1}, uncertainty {level[0]:g} mm, "
             f"{level[1]:g}°", "| seed | outcome | line | failure | simulated (s) |", "|---:|---|---:|---|---:|"]
    for e in entries:
        f = e.get("failure") or {}
        sim = f"{e['sim_time_s']:.2f}" if e.get("sim_time_s") is not None else ""
        lines.append(f"| {e['seed']} | {e['outcome']} | {f.get('line') or ''} | {f.get('message') or ''} | {sim} |")
    lo, hi = s["wilson_95"]
    lines.append(f"success: {s['ok']}/{s['trials']} ({_pct(s['success_rate'])}), 95 % Wilson interval "
                 f"{_pct(lo)}–{_pct(hi)}")
    return "\n".join(lines) + "\n"


def sweep_markdown(c: Campaign, rows: list[dict]) -> str:
    lines = [f"# {c.program}: success rate against pose uncertainty", "",
             f"`{c.file}`, {c.trials} trials per level (seeds {c.seed}…{c.seed + c.trials - 1}); a trial succeeds "
             "when the program runs to its end. Uncertainty: every non-robot solid up to the level in mm in any "
             "direction and in degrees about any axis.", "",
             "| uncertainty (mm, °) | ok / trials | success | 95 % Wilson interval |", "|---:|---:|---:|---|"]
    for r in rows:
        lo, hi = r["wilson_95"]
        lines.append(f"| {r['uncertainty'][0]:g} | {r['ok']}/{r['trials']} | {_pct(r['success_rate'])} | "
                     f"{_pct(lo)}–{_pct(hi)} |")
    return "\n".join(lines) + "\n"


def sweep_plot(c: Campaign, rows: list[dict]) -> bytes:
    """The robustness curve as a PNG: success rate (%) with its Wilson 95 % interval against the level."""
    import io

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    x = [r["uncertainty"][0] for r in rows]
    y = [100.0 * r["success_rate"] for r in rows]
    lo = [100.0 * r["success_rate"] - 100.0 * r["wilson_95"][0] for r in rows]
    hi = [100.0 * r["wilson_95"][1] - 100.0 * r["success_rate"] for r in rows]
    fig = Figure(figsize=(7.5, 4.8), dpi=120, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.fill_between(x, [a - b for a, b in zip(y, lo)], [a + b for a, b in zip(y, hi)], color="tab:blue",
                    alpha=0.15, linewidth=0, label="95 % Wilson interval")
    ax.errorbar(x, y, yerr=[lo, hi], fmt="o-", color="tab:blue", ecolor="tab:blue", elinewidth=1.2, capsize=5,
                markersize=6, linewidth=2, label="runs to the end")
    for xi, yi, r in zip(x, y, rows):
        ax.annotate(f"{r['ok']}/{r['trials']}", (xi, yi), textcoords="offset points", xytext=(7, 6), ha="left",
                    fontsize=9, color="0.2")
    ax.set_ylim(-3, 110)
    ax.set_yticks(range(0, 101, 20))
    span = (max(x) - min(x)) or 1.0
    ax.set_xlim(min(x) - 0.06 * span, max(x) + 0.06 * span)
    ax.set_xticks(x)
    ax.set_xticklabels([f"{v:g}" for v in x])
    ax.set_xlabel("pose uncertainty of every part: mm in any direction and ° about any axis")
    ax.set_ylabel("success rate (%)")
    ax.set_title(f"{c.program}: success against pose uncertainty ({c.trials} trials per level, "
                 f"seeds {c.seed}–{c.seed + c.trials - 1})", fontsize=11)
    ax.grid(True, alpha=0.35)
    ax.legend(loc="lower left", fontsize=9)
    out = io.BytesIO()
    fig.savefig(out, format="png")
    return out.getvalue()


def sweep_files(folder: Path) -> dict[str, Path]:
    """Where a sweep writes its table and plot."""
    return {"json": folder / "sweep.json", "md": folder / "sweep.md", "png": folder / "sweep.png"}


def parse_levels(text: str) -> list[tuple[float, float]]:
    """``0,0.5,1,2`` → [(0, 0), (0.5, 0.5), …]: each level in mm and degrees together."""
    import argparse

    try:
        values = [float(x) for x in text.split(",") if x.strip() != ""]
    except ValueError:
        values = []
    if not values or any(v < 0 or v != v or v == float("inf") for v in values):
        raise argparse.ArgumentTypeError("expected uncertainty levels, non-negative numbers separated by commas "
                                         "(e.g. 0,0.5,1,2)")
    if len(set(values)) != len(values):
        raise argparse.ArgumentTypeError("a level is given twice")
    return [(v, v) for v in values]
