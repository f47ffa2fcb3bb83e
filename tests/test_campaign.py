"""Campaigns: `lmobj run --trials N` and `--sweep LIST` — one JSON report a script can read, the same
report whatever `--jobs`, recordings of the failed trials, progress from the start, the sweep's table
and plot."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES, ROOT
from test_run_cli import SIMPLIFIE, lmobj, tiny


def without_wall_times(obj):
    """A report without what depends on the machine: wall times and the number of processes."""
    if isinstance(obj, dict):
        return {k: without_wall_times(v) for k, v in obj.items() if k not in ("wall_time_s", "jobs")}
    if isinstance(obj, list):
        return [without_wall_times(v) for v in obj]
    return obj


def test_wilson_interval():
    from lmobj.runtime.campaign import wilson

    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    assert wilson(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert wilson(48, 50) == pytest.approx((0.8654, 0.9890), abs=1e-4)
    assert wilson(0, 0) == (0.0, 1.0)


def test_sweep_levels_are_parsed():
    import argparse

    from lmobj.runtime.campaign import parse_levels

    assert parse_levels("0,0.5,1,2") == [(0, 0), (0.5, 0.5), (1, 1), (2, 2)]
    for bad in ("", "a,1", "-1", "1,1", "nan"):
        with pytest.raises(argparse.ArgumentTypeError):
            parse_levels(bad)


def test_trials_write_one_campaign_report_and_keep_the_seed(tmp_path):
    out = tmp_path / "r.json"
    r = lmobj("run", str(tiny(tmp_path)), "--trials", "3", "--seed", "5", "--uncertainty", "1,1", "--report", str(out))
    assert r.returncode == 0, r.stderr
    report = json.loads(out.read_text())
    assert report["format"] == "lmobj-campaign/1" and report["program"] == "p" and report["input"] == "lmo"
    assert report["options"]["uncertainty"] == [1.0, 1.0] and report["options"]["seeds"] == [5, 7]
    assert [t["seed"] for t in report["trials"]] == [5, 6, 7]
    for t in report["trials"]:
        assert t["outcome"] == "ok" and t["failure"] is None and t["instructions"] == 2
        assert t["sim_time_s"] > 0 and t["wall_time_s"] > 0
        cube = t["errors"]["cube"]
        assert len(cube["vs_target"]) == 2 and len(cube["vs_model"]) == 2
        # where the uncertainty put it, settled: its own 1 mm, the table's 1 mm, and the table's tilt of up
        # to 1° about its frame, 354 mm away (6.2 mm)
        assert 0 < cube["vs_target"][0] <= 8.5
    s = report["summary"]
    assert (s["trials"], s["ok"], s["failed"], s["success_rate"]) == (3, 3, 0, 1.0)
    assert s["wilson_95"] == pytest.approx([0.4385, 1.0], abs=1e-4)
    assert s["pose_errors"]["cube"]["vs_target"]["mm"]["max"] <= 8.5
    assert "| 5 | ok |" in r.stdout and "| 7 | ok |" in r.stdout
    assert "success: 3/3 (100.0 %), 95 % Wilson interval 43.9 %–100.0 %" in r.stdout
    assert r.stderr.startswith("trials: 0/3 (elapsed 0:00, ETA ?)\n")  # progress from the start
    assert "trials: 3/3" in r.stderr


@pytest.mark.slow
def test_the_report_is_the_same_whatever_the_jobs(tmp_path):
    prog = tiny(tmp_path)
    reports = []
    for jobs in ("1", "2"):
        out = tmp_path / f"r{jobs}.json"
        r = lmobj("run", str(prog), "--trials", "2", "--uncertainty", "1,1", "--jobs", jobs, "--report", str(out))
        assert r.returncode == 0, r.stderr
        reports.append(json.loads(out.read_text()))
    assert reports[1]["jobs"] == 2
    assert without_wall_times(reports[0]) == without_wall_times(reports[1])


@pytest.mark.parametrize("extra", [["--history", "h.txt"], ["--rerun", "x.rrd"], ["--spawn"], ["--gui"]])
def test_one_run_options_with_trials_are_usage_errors(extra, tmp_path):
    r = lmobj("run", str(tmp_path / "absent.lmo"), "--trials", "2", *extra, cwd=tmp_path)
    assert r.returncode == 2 and f"{extra[0]} is for one run" in r.stderr and "--rerun-failures" in r.stderr


@pytest.mark.parametrize("args,message", [
    (["--jobs", "2"], "--jobs is for campaigns"),
    (["--rerun-failures", "d"], "--rerun-failures is for campaigns"),
    (["--sweep", "0,1"], "--sweep needs --trials N"),
    (["--sweep", "0,1", "--trials", "2", "--uncertainty", "1,1", "--report-dir", "."], "leave out --uncertainty"),
    (["--sweep", "0,1", "--trials", "2"], "give --report-dir DIR"),
    (["--report-dir", "."], "give --sweep LIST"),
    (["--trials", "0"], "at least 1"),
    (["--seed", "-1"], "from 0"),
    (["--gui-hold", "3"], "give --gui"),
    (["--sweep", "0,1", "--trials", "1", "--report-dir", "missing/d"], "folder missing does not exist"),
])
def test_campaign_usage_errors(args, message, tmp_path):
    r = lmobj("run", str(tmp_path / "absent.lmo"), *args, cwd=tmp_path)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.slow
def test_failed_trials_are_recorded_and_located(tmp_path):
    rec = tmp_path / "failures"
    out = tmp_path / "r.json"
    r = lmobj("run", str(SIMPLIFIE), "--displace", "coin=0,0,-20", "--trials", "2", "--jobs", "2",
              "--rerun-failures", str(rec), "--report", str(out))
    assert r.returncode == 3, r.stderr
    report = json.loads(out.read_text())
    assert report["summary"]["failed"] == 2 and report["summary"]["success_rate"] == 0.0
    assert report["summary"]["failures"][0] == {"line": 11, "instr": "REALISER-C", "count": 2, "seeds": [0, 1],
                                                 "message": report["trials"][0]["failure"]["message"]}
    for t in report["trials"]:
        f = t["failure"]
        assert f["line"] == 11 and f["column"] == 1 and f["instr"] == "REALISER-C"
        assert f["message"].startswith("no contact within dis-max 6.0 mm")
        assert t["recording"] == str(rec / f"simplifie-seed{t['seed']}.rrd") and "recording_note" not in t
        assert Path(t["recording"]).stat().st_size > 10_000
    assert sorted(p.name for p in rec.iterdir()) == ["simplifie-seed0.rrd", "simplifie-seed1.rrd"]
    assert "| 0 | failed | 11 | no contact within dis-max" in r.stdout
    assert f"recorded 2 failed trials in {rec}" in r.stdout


def test_progress_bar_on_a_terminal_has_elapsed_time_and_eta_from_the_start(tmp_path):
    """stderr a terminal: tqdm's bar, drawn before the first trial ends, with elapsed time and ETA."""
    import fcntl
    import pty
    import select
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, 100, 0, 0))  # 100 columns, 30 lines
    p = subprocess.Popen([sys.executable, "-m", "lmobj.runtime", "run", str(tiny(tmp_path)), "--trials", "2"],
                         stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=slave, cwd=ROOT)
    os.close(slave)
    seen = b""
    while True:
        ready, _, _ = select.select([master], [], [], 600)
        if not ready:
            break
        try:
            chunk = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        seen += chunk
    os.close(master)
    out = p.stdout.read().decode()
    assert p.wait(timeout=60) == 0, seen
    text = seen.decode(errors="replace")
    assert "0/2 trials" in text.split("1/2 trials")[0], text  # the bar is there before the first trial ends
    assert "elapsed" in text and "ETA" in text and "2/2 trials" in text, text
    assert "success: 2/2" in out


def test_sweep_writes_the_table_and_a_plot(tmp_path):
    from PIL import Image

    d = tmp_path / "sweep"
    out = tmp_path / "campaign.json"
    r = lmobj("run", str(tiny(tmp_path)), "--sweep", "0,1", "--trials", "2", "--jobs", "2", "--report-dir", str(d),
              "--report", str(out))
    assert r.returncode == 0, r.stderr
    table = json.loads((d / "sweep.json").read_text())
    assert table["format"] == "lmobj-sweep-table/1"
    assert [row["uncertainty"] for row in table["levels"]] == [[0.0, 0.0], [1.0, 1.0]]
    assert all(row["trials"] == 2 and row["ok"] == 2 and row["success_rate"] == 1.0 for row in table["levels"])
    md = (d / "sweep.md").read_text()
    assert "| 0 | 2/2 | 100.0 % | 34.2 %–100.0 % |" in md and "| 1 | 2/2 |" in md
    png = d / "sweep.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with Image.open(png) as im:
        assert im.size[0] >= 800 and im.size[1] >= 500
    report = json.loads(out.read_text())
    assert report["format"] == "lmobj-sweep/1" and len(report["levels"]) == 2
    assert [[t["seed"] for t in lv["trials"]] for lv in report["levels"]] == [[0, 1], [0, 1]]
    assert report["levels"][0]["trials"][0]["uncertainty"] == [0.0, 0.0]
    assert md in r.stdout and "wrote " in r.stdout


def test_no_tqdm_without_a_terminal_and_matplotlib_only_for_a_plot(tmp_path):
    """(toppra, which times the transfers, imports matplotlib itself when a run starts: the check is that
    lmobj's campaign code does not before it draws.)"""
    code = ("import sys; import lmobj.runtime.campaign, lmobj.runtime.cli, lmobj.runtime.summary; "
            "assert 'matplotlib' not in sys.modules, 'matplotlib'; "
            "from lmobj.compiler.cli import lmobj_main; rc = lmobj_main(['run', sys.argv[1], '--trials', '1']); "
            "assert rc == 0, rc; assert 'tqdm' not in sys.modules, 'tqdm'")
    p = subprocess.run([sys.executable, "-c", code, str(tiny(tmp_path))], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


@pytest.mark.slow
def test_goujon_campaign_is_the_same_with_one_or_two_processes(tmp_path):
    reports = []
    for jobs in ("1", "2"):
        out = tmp_path / f"r{jobs}.json"
        r = lmobj("run", str(EXAMPLES / "goujon" / "goujon.lmo"), "--trials", "6", "--seed", "10", "--uncertainty",
                  "1,1", "--jobs", jobs, "--report", str(out))
        assert r.returncode == 0, r.stderr  # seeds 10-15 all insert the peg
        reports.append(json.loads(out.read_text()))
    assert without_wall_times(reports[0]) == without_wall_times(reports[1])
