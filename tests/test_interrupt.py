"""`lmobj run` interrupted (issue 14, "faults in runs"): SIGINT (Ctrl-C) exits 130, SIGTERM 143, with a
one-line message and no traceback; `--report` is then a valid JSON document whose `status` is
`interrupted`, or absent, never half a file; `--rerun` a recording `rerun rrd verify` accepts, or absent;
a campaign's workers do not outlive it (docs/runtime.md, "Interrupted runs").

The runs are real processes sent real signals. Each waits for a marker that the run is running — the
recording's temporary file beside `--rerun`'s target, a campaign's first progress line — then for a
delay, so that the signal lands at several moments of the run; whatever the moment, the outputs are
valid or absent. One test interrupts a run in this process at a chosen instruction, for what the report
then says exactly."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import sampled
from lmobj.runtime.record import viewer_env

ROOT = Path(__file__).resolve().parents[1]
GOUJON = ROOT / "examples" / "goujon" / "goujon.lmo"
RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")
WAIT_S = 120.0  # the longest wait for a marker (a loaded machine), never a condition of the test


def _env() -> dict:
    return viewer_env({**os.environ, "PYTHONUNBUFFERED": "1"})  # Rerun's analytics off (CI=1)


def _start(tmp_path: Path, *args: str) -> subprocess.Popen:
    """``lmobj run`` in its own process group (a campaign's workers are in it too)."""
    return subprocess.Popen([sys.executable, "-m", "lmobj.runtime", "run", *args], cwd=tmp_path, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def _wait_for(proc: subprocess.Popen, ready, what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not ready():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"lmobj run ended (exit {proc.returncode}) before {what}:\n{out}\n{err}")
        if time.monotonic() > deadline:
            proc.kill()
            proc.communicate()
            pytest.fail(f"no {what} after {WAIT_S:g} s")
        time.sleep(0.05)


def _finish(proc: subprocess.Popen) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=WAIT_S)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("lmobj run did not stop after the signal")


def _group_alive(pgid: int) -> list[int]:
    """The processes of group ``pgid`` still running (zombies left for a parent to reap do not count)."""
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()  # state, ppid, pgrp, …
        if int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(int(entry.name))
    return alive


def _assert_no_orphans(pgid: int) -> None:
    if not Path("/proc/self/stat").exists():
        return
    deadline = time.monotonic() + 10.0
    while _group_alive(pgid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert _group_alive(pgid) == []


def _assert_clean_stop(proc, err: str, sig: int) -> None:
    assert proc.returncode == 128 + sig, err
    assert "Traceback" not in err, err
    last = err.strip().splitlines()[-1]
    assert last.startswith("lmobj run: interrupted") and signal.Signals(sig).name in last, err


def _report(path: Path, required: bool) -> dict | None:
    """The report: valid JSON or absent; no temporary file left beside it."""
    assert not list(path.parent.glob(f".{path.name}.*")), "a temporary file was left behind"
    if not path.exists():
        assert not required, f"{path} was not written"
        return None
    return json.loads(path.read_text())


def _assert_recording(path: Path) -> None:
    """Absent, or a recording `rerun rrd verify` accepts."""
    if not path.exists():
        return
    if RERUN is None:
        pytest.skip("no rerun command to verify the recording")
    r = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True, text=True, env=_env(), timeout=120)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("sig, delay", sampled([(signal.SIGINT, 0.0), (signal.SIGTERM, 1.0), (signal.SIGINT, 3.0)],
                                                lambda v: v[1] < 3.0),
                         ids=["SIGINT-at-once", "SIGTERM-1s", "SIGINT-3s"])
def test_signal_during_a_run(tmp_path, sig, delay):
    report, rrd = tmp_path / "r.json", tmp_path / "r.rrd"
    proc = _start(tmp_path, str(GOUJON), "--report", report.name, "--rerun", rrd.name)
    _wait_for(proc, lambda: any(tmp_path.glob(".r.rrd.*")), "recording")  # the run has started
    time.sleep(delay)
    proc.send_signal(sig)
    out, err = _finish(proc)
    if proc.returncode == 0:  # a fast machine: the run ended before the signal
        assert _report(report, True)["status"] == "ok"
    else:
        _assert_clean_stop(proc, err, sig)
        r = _report(report, True)  # the run had started: what is known is written
        assert r["format"] == "lmobj-run/1" and r["status"] == "interrupted" and r["failure"] is None
        assert r["interrupted"]["signal"] == signal.Signals(sig).name
        assert out == ""  # no summary of a run that did not end
    assert not list(tmp_path.glob(".r.rrd.*")), "the recording's temporary file was left behind"
    _assert_recording(rrd)
    _assert_no_orphans(proc.pid)


def test_interrupted_report_says_where(tmp_path, monkeypatch, capsys):
    """A run interrupted in its third instruction (in this process, at a chosen moment: its first sensor
    reading): exit 143, the report has the instructions done and the one running marked interrupted,
    the poses at that moment, where it stopped; the recording is valid."""
    from lmobj.compiler.cli import lmobj_main
    from lmobj.compiler.command import Interrupted
    from lmobj.runtime.controller import Controller

    begin, sense = Controller.begin, Controller.sense
    begun = []

    def counting_begin(self, *a, **kw):
        begun.append(1)
        return begin(self, *a, **kw)

    def interrupting_sense(self):
        if len(begun) >= 3:
            raise Interrupted(signal.SIGTERM)
        return sense(self)

    monkeypatch.setattr(Controller, "begin", counting_begin)
    monkeypatch.setattr(Controller, "sense", interrupting_sense)
    monkeypatch.setenv("CI", "1")
    report, rrd = tmp_path / "r.json", tmp_path / "r.rrd"
    code = lmobj_main(["run", str(GOUJON), "--report", str(report), "--rerun", str(rrd)])
    out, err = capsys.readouterr()
    assert code == 143 and out == ""
    assert err.startswith("lmobj run: interrupted (SIGTERM) at ") and err.count("\n") == 1, err
    r = json.loads(report.read_text())
    assert r["status"] == "interrupted" and r["failure"] is None
    *done, last = r["instructions"]
    assert len(done) >= 2 and all(i["outcome"] == "ok" for i in done) and last["outcome"] == "interrupted"
    where = r["interrupted"]
    assert where["signal"] == "SIGTERM" and where["line"] == last["line"] and where["instr"] == last["instr"]
    assert where["file"].endswith("goujon.lmo") and where["column"] >= 1
    assert f"goujon.lmo:{where['line']}:{where['column']} ({where['instr']}), after {len(done)} instructions\n" in err
    assert set(r["true_final"]) >= {"goujon", "plaque"} and r["model_final"]
    assert not list(tmp_path.glob(".*"))
    _assert_recording(rrd)


def test_sigterm_stops_a_campaign_and_its_workers(tmp_path):
    report = tmp_path / "c.json"
    proc = _start(tmp_path, str(GOUJON), "--trials", "4", "--jobs", "2", "--report", report.name)
    seen = []

    def started() -> bool:
        seen.append(proc.stderr.readline())
        return seen[-1].startswith("trials: 0/4")

    _wait_for(proc, started, "progress line")
    time.sleep(1.0)  # the workers are running their first trials
    proc.send_signal(signal.SIGTERM)  # to the parent only: it stops its workers
    out, err = _finish(proc)
    _assert_clean_stop(proc, err, signal.SIGTERM)
    _assert_no_orphans(proc.pid)
    r = _report(report, False)
    if r is not None:
        assert r["format"] == "lmobj-campaign/1" and r["status"] == "interrupted"
        assert r["summary"]["trials"] == len(r["trials"]) < 4


@pytest.mark.slow  # a SIGTERM to a campaign runs in the default suite
def test_ctrl_c_keeps_a_campaigns_finished_trials(tmp_path):
    """Ctrl-C on a terminal signals the whole process group: the workers ignore it, the parent stops them
    and writes the trials finished so far."""
    report = tmp_path / "c.json"
    proc = _start(tmp_path, str(GOUJON), "--trials", "4", "--jobs", "2", "--report", report.name)

    def one_done() -> bool:
        return proc.stderr.readline().startswith("trials: 1/4")

    _wait_for(proc, one_done, "finished trial")
    os.killpg(proc.pid, signal.SIGINT)
    out, err = _finish(proc)
    _assert_clean_stop(proc, err, signal.SIGINT)
    _assert_no_orphans(proc.pid)
    r = _report(report, True)
    assert r["status"] == "interrupted" and 1 <= len(r["trials"]) < 4
    assert r["summary"]["trials"] == len(r["trials"]) and all(t["outcome"] == "ok" for t in r["trials"])
    assert f"after {len(r['trials'])} of 4 trials" in err
