"""Rerun recordings read back with Rerun's own query API (a local catalog server on 127.0.0.1)."""

from __future__ import annotations

import contextlib
import os
import sys

import numpy as np
import pytest

from lmobj.compiler.pipeline import compile_program
from lmobj.runtime.executor import Options
from lmobj.runtime.run import execute

from test_runtime import EX

rr = pytest.importorskip("rerun")
pytest.importorskip("datafusion")  # rerun-sdk[catalog]


def record(program, out, **options):
    from lmobj.runtime.record import Recorder

    r = compile_program(program, target=None)
    recorder = Recorder(r.ir.name, r.world, path=out)
    return execute(r.ir, r.world, Options(**options), model_dir=out.parent, recorder=recorder)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("rrd")
    ok = record(EX / "annexe-a" / "simplifie.lmo", d / "ok.rrd", uncertainty=(1.0, 1.0), seed=3)
    failed = record(EX / "annexe-a" / "simplifie.lmo", d / "failed.rrd", displace=(("coin", (0, 0, -20)),))
    peg = record(EX / "goujon" / "goujon.lmo", d / "peg.rrd", uncertainty=(1.0, 1.0), seed=6)  # 3 corrections
    assert ok.status == "ok" and failed.status == "failed" and peg.status == "ok"
    with no_analytics(), rr.server.Server(host="127.0.0.1", datasets={"ok": [str(d / "ok.rrd")], "failed": [str(d / "failed.rrd")],
                                                      "peg": [str(d / "peg.rrd")]}) as server:
        client = server.client()
        yield {name: (report, client.get_dataset(name))
               for name, report in (("ok", ok), ("failed", failed), ("peg", peg))}


@contextlib.contextmanager
def no_analytics():
    """Rerun's analytics off for the catalog server (rerun-sdk 0.46 reads ``CI``, not
    ``RERUN_ANALYTICS``: see ``viewer_env``), only while it runs."""
    from lmobj.runtime.record import viewer_env

    with pytest.MonkeyPatch.context() as m:
        for k in ("CI", "FORCE_RERUN_ANALYTICS"):
            m.delenv(k, raising=False)
        for k, v in viewer_env({}).items():
            m.setenv(k, v)
        yield


def table(dataset, contents, index="sim_time"):
    return dataset.filter_contents(contents).reader(index=index).to_pandas()


def column(df, entity, component):
    name = f"{entity}:{component}"
    return [v for v in df[name] if v is not None and len(v)] if name in df else []


def entities(dataset) -> set[str]:
    return {c.name.split(":")[0] for c in dataset.schema().component_columns()}


def test_documented_entity_paths_exist(runs):
    _, ds = runs["ok"]
    paths = entities(ds)
    expected = {"/world", "/world/solids/bloc", "/world/solids/bloc/corps", "/world/solids/coin/sol",
                "/world/solids/table/plateau", "/world/tool", "/world/ghost/bloc", "/world/ghost/tool",
                "/world/solids/bloc/features/face-F1", "/world/solids/coin/features/face-B1",
                "/world/solids/bloc/features/point-P3", "/world/robot/base", "/world/robot/gripper_base",
                "/log/instructions", "/log/contacts", "/sensor/force/threshold"}
    expected |= {f"/sensor/force/{s}" for s in ("Fx", "Fy", "Fz")} | {f"/sensor/moment/{s}" for s in ("Mx", "My", "Mz")}
    assert expected <= paths, sorted(expected - paths)
    assert any(p.startswith("/world/tool_path/") for p in paths)
    assert any(p.startswith("/world/robot/link_3/visual") for p in paths)


def test_one_log_entry_per_executed_instruction_with_its_line(runs):
    report, ds = runs["ok"]
    texts = [t[0] for t in column(table(ds, ["/log/instructions"], "instruction"), "/log/instructions", "TextLog:text")]
    entries, last = texts[:-1], texts[-1]
    assert len(entries) == len(report.instructions)
    for text, rec in zip(entries, report.instructions):
        assert text.startswith(f"line {rec.line}: ") and text.endswith(f"{rec.node} {rec.outcome}"), text
    assert last.startswith("the program ran to its end")


def test_force_series_has_one_sample_per_control_step_and_the_report_peak(runs):
    report, ds = runs["ok"]
    df = table(ds, ["/sensor/force/**"])
    fx, fy, fz = (np.array([v[0] for v in column(df, f"/sensor/force/{s}", "Scalars:scalars")]) for s in ("Fx", "Fy", "Fz"))
    assert len(fz) == len(report.trace)
    assert np.allclose(fz, [row[4] for row in report.trace], atol=1e-6)
    peak = float(np.max(np.sqrt(fx ** 2 + fy ** 2 + fz ** 2)))
    assert peak == pytest.approx(max(r.peak_force for r in report.instructions), abs=1e-6)
    thresholds = column(df, "/sensor/force/threshold", "Scalars:scalars")
    assert thresholds and {v[0] for v in thresholds} <= {-15.0, 15.0}


def test_the_cubes_last_logged_pose_is_the_reports_true_final_pose(runs):
    report, ds = runs["ok"]
    df = table(ds, ["/world/solids/bloc"])
    translations = column(df, "/world/solids/bloc", "Transform3D:translation")
    quaternions = column(df, "/world/solids/bloc", "Transform3D:quaternion")
    final = report.true_final["bloc"]
    t = np.array([float(v) for v in np.concatenate([np.ravel(x) for x in translations[-1]])])
    assert np.allclose(t, final["position"], atol=1e-5)
    q = np.array([float(v) for v in np.concatenate([np.ravel(x) for x in quaternions[-1]])])  # x y z w
    assert np.allclose(np.abs([q[3], *q[:3]]), np.abs(final["quaternion"]), atol=1e-6)


def test_a_failed_run_is_readable_and_ends_with_the_failure(runs):
    report, ds = runs["failed"]
    df = table(ds, ["/log/instructions"], "instruction")
    texts = [t[0] for t in column(df, "/log/instructions", "TextLog:text")]
    levels = [t[0] for t in column(df, "/log/instructions", "TextLog:level")]
    assert texts[-1].startswith("failed at line 11: REALISER-C: no contact within dis-max 6.0 mm")
    assert levels[-1] == "ERROR" and levels[-2] == "ERROR"  # the failing node's entry, then the outcome
    assert len(texts) == len(report.instructions) + 1


def test_cli_failed_run_still_writes_a_readable_recording(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "failed.rrd"
    p = subprocess.run([sys.executable, "-m", "lmobj.runtime", "run", str(EX / "annexe-a" / "simplifie.lmo"),
                        "--displace", "coin=0,0,-20", "--rerun", str(out)], capture_output=True, text=True)
    assert p.returncode == 3, p.stderr
    with no_analytics(), rr.server.Server(host="127.0.0.1", datasets={"cli": [str(out)]}) as server:
        ds = server.client().get_dataset("cli")
        texts = [t[0] for t in column(table(ds, ["/log/instructions"], "instruction"), "/log/instructions",
                                      "TextLog:text")]
    assert texts[-1].startswith("failed at line 11")


def test_no_rerun_import_without_a_recording():
    import subprocess
    import sys

    code = ("import sys; from lmobj.runtime.cli import run_main; import argparse; "
            "from lmobj.compiler.cli import lmobj_main; rc = lmobj_main(['run', sys.argv[1]]); "
            "assert rc == 0; assert 'rerun' not in sys.modules, 'rerun imported'")
    p = subprocess.run([sys.executable, "-c", code, str(EX / "cube" / "cube.lmo")], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr


def test_spawn_without_a_display_warns_and_runs_on(tmp_path):
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY", "WAYLAND_SOCKET")}
    p = subprocess.run([sys.executable, "-m", "lmobj.runtime", "run", str(EX / "cube" / "cube.lmo"), "--spawn"],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "warning:" in p.stderr and "the run goes on" in p.stderr and "Traceback" not in p.stderr


def test_every_frame_move_has_its_target_as_a_ghost(runs):
    """Also the goujon retries, whose targets are solved again on the corrected model at run time."""
    report, ds = runs["peg"]
    df = table(ds, ["/world/ghost/tool"], "instruction")
    ghosts = {int(i) for i, t in zip(df["instruction"], df["/world/ghost/tool:Transform3D:translation"])
              if t is not None and len(t)}
    moves = {k for k, r in enumerate(report.instructions, start=1) if r.node in ("MoveFrame", "RuntimeSolve")}
    assert any(r.instr == "CORRIGER" for r in report.instructions)
    assert moves <= ghosts, sorted(moves - ghosts)


def test_feature_labels_are_kept_but_not_drawn_and_no_log_time(runs):
    """Labels that do not pile up: a feature's name is its label (shown on hover) but not drawn; the
    timelines are sim_time and instruction only (the recording opens on sim_time, not log_time)."""
    _, ds = runs["ok"]
    df = table(ds, ["/world/solids/bloc/features/**"], index=None)  # static data
    shown = column(df, "/world/solids/bloc/features/face-F1", "LineStrips3D:show_labels")
    labels = column(df, "/world/solids/bloc/features/face-F1", "LineStrips3D:labels")
    assert shown and [bool(v[0]) for v in shown] == [False] and labels[0][0] == "face-F1"
    indexes = {c.name for c in ds.schema().index_columns()}
    assert {"sim_time", "instruction"} <= indexes and "log_time" not in indexes, indexes


def test_default_blueprint_frames_the_work_area_with_the_time_panel_open_on_sim_time():
    import rerun.blueprint as rrb

    from lmobj.runtime.record import blueprint
    from lmobj.runtime.view import viewpoint, work_area

    r = compile_program(EX / "goujon" / "goujon.lmo", target=None)
    from lmobj.compiler.ir import feature_names

    features = feature_names(r.ir)
    bp = blueprint(rrb, viewpoint(r.world, features))
    assert (bp.time_panel.state, bp.time_panel.timeline) == ("expanded", "sim_time")
    assert bp.blueprint_panel.state == "collapsed" and bp.selection_panel.state == "collapsed"
    view = bp.root_container.contents[0]
    eye = view.properties["EyeControls3D"]
    position = np.array(eye.position.as_arrow_array().to_pylist()[0])
    target = np.array(eye.look_target.as_arrow_array().to_pylist()[0])
    lo, hi = work_area(r.world, features)
    assert np.all(lo <= target) and np.all(target <= hi)
    assert 250 <= np.linalg.norm(position - target) <= 1200  # mm: the parts fill the view, not the arm


def test_the_spawned_viewer_is_told_to_send_nothing(tmp_path):
    """The environment a spawned viewer gets, and the viewer binary reading it: with it, rerun-sdk's
    viewer logs that its analytics pipeline is off and writes no analytics configuration."""
    import subprocess
    import sys

    from lmobj.runtime.record import viewer_env

    env = viewer_env({"FORCE_RERUN_ANALYTICS": "1", "PATH": os.environ.get("PATH", ""), "KEEP": "1"})
    assert env["CI"] == "1" and "FORCE_RERUN_ANALYTICS" not in env and env["KEEP"] == "1"
    home = tmp_path / "home"
    home.mkdir()
    env.update(HOME=str(home), XDG_CONFIG_HOME=str(home / "config"), XDG_DATA_HOME=str(home / "data"),
               RUST_LOG="re_analytics=debug")
    p = subprocess.run([sys.executable, "-m", "rerun", "analytics", "config"], env=env, capture_output=True,
                       text=True, timeout=120)
    assert "Analytics disabled on CI" in p.stdout + p.stderr, p.stdout + p.stderr
    assert not list(home.rglob("analytics.json"))


FAKE_VIEWER = r'''
import socket, sys, time
port, role = int(sys.argv[sys.argv.index("--port") + 1]), sys.argv[1]
if role == "taken":  # what rerun-sdk 0.46's viewer says when the port is held by another process
    sys.stderr.write("INFO rerun::commands::entrypoint: A process is already listening at this address. "
                     "Assuming it's a Rerun Viewer.\n")
    sys.stderr.flush()
    time.sleep(60)
s = socket.socket()
s.bind(("127.0.0.1", port))
s.listen()
sys.stderr.write(f"INFO re_grpc_server: Listening for gRPC connections on 127.0.0.1:{port}.\n")
sys.stderr.flush()
if role == "no-window":
    time.sleep(0.1)
    sys.stderr.write("Error: winit EventLoopError: neither WAYLAND_DISPLAY nor DISPLAY is set.\n")
    sys.exit(1)
time.sleep(60)
'''


@pytest.mark.parametrize("roles, expected", [
    (["taken", "ours"], "ours on the second port"), (["taken", "taken", "taken"], "none"),
    (["no-window"], "none"),
])
def test_the_viewer_is_ours_or_none(tmp_path, monkeypatch, capsys, roles, expected):
    """The port chosen for --spawn may be taken before the viewer binds it; rerun-sdk's viewer then
    streams to whatever holds it. Such a viewer is stopped and another started on another port; the
    URL is given only when the viewer says that it listens on its port."""
    import subprocess

    from lmobj.runtime.record import Recorder

    fake = tmp_path / "fake_viewer.py"
    fake.write_text(FAKE_VIEWER, encoding="utf-8")
    started, real = [], subprocess.Popen

    def popen(cmd, **kw):
        assert cmd[1:3] == ["-m", "rerun"] and kw.get("start_new_session")
        p = real([sys.executable, str(fake), roles[len(started)], *cmd[3:]], **kw)
        started.append((p, int(cmd[cmd.index("--port") + 1])))
        return p

    monkeypatch.setattr(subprocess, "Popen", popen)
    monkeypatch.setenv("DISPLAY", ":99")
    recorder = object.__new__(Recorder)
    recorder.viewer = None
    url = recorder._spawn_viewer(timeout_s=5.0)
    try:
        assert len(started) == len(roles)
        for p, _ in started[:-1]:
            assert p.poll() is not None, "a viewer that is not ours is stopped"
        if expected == "none":
            assert url is None and recorder.viewer is None
            assert "warning" in capsys.readouterr().err
            assert started[-1][0].poll() is not None
        else:
            assert url == f"rerun+http://127.0.0.1:{started[-1][1]}/proxy"
            assert recorder.viewer is started[-1][0] and recorder.viewer.poll() is None
    finally:
        for p, _ in started:
            if p.poll() is None:
                p.kill()
                p.wait()


@pytest.mark.parametrize("failing", ["flush", "send_columns"])
def test_a_recording_that_cannot_be_written_leaves_the_run_and_its_report(tmp_path, monkeypatch, capsys, failing):
    """A full disk stopped the SDK's file writer: the flush at the end (or a send during the run) raised
    a RuntimeError, an internal error (exit 4) with no report. Now the run goes on, the report is
    written, no recording nor temporary file is left, and the error says so (exit 1)."""
    import json

    from lmobj.compiler.cli import lmobj_main

    def fail(self, *args, **kw):
        raise RuntimeError("File-writer thread shut down prematurely")
    monkeypatch.setattr(rr.RecordingStream, failing, fail)
    out, report = tmp_path / "x.rrd", tmp_path / "r.json"
    assert lmobj_main(["run", str(EX / "cube" / "cube.lmo"), "--rerun", str(out), "--report", str(report)]) == 1
    err = capsys.readouterr().err
    assert f"cannot write the recording {out}" in err and "Traceback" not in err and "internal error" not in err
    assert json.loads(report.read_text(encoding="utf-8"))["status"] == "ok"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full here")
def test_a_recording_onto_a_full_device_is_refused_before_the_run(capsys):
    from lmobj.compiler.cli import lmobj_main

    assert lmobj_main(["run", str(EX / "cube" / "cube.lmo"), "--rerun", "/dev/full"]) == 1
    err = capsys.readouterr().err
    assert "cannot write the recording /dev/full" in err and "No space left on device" in err
    assert "internal error" not in err
