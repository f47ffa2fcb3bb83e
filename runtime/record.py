"""Rerun recording of a simulated run (``lmobj run --rerun out.rrd``, ``--spawn``; docs/rerun.md).

:class:`Recorder` is the controller's hook (``Controller(..., recorder=…)``, :mod:`.controller`), the same
for an IR run and an LM run: ``start`` sends the default blueprint (:func:`blueprint`: the 3D view on
the work area, the time panel open on ``sim_time``) and logs the static scene, ``step`` is called
after every control step, ``begin``/``end`` around every executed instruction (an IR node, or an LM
statement that acts on the cell), ``target`` for targets known only at run time, ``finish`` once at
the end (also after a failure or an interruption), ``close`` to end a recording that did not get
there (idempotent). Per-step data (poses, F/T, thresholds, the tool's position) is only
appended to arrays in ``step`` and sent as columns (``send_columns``) at the end of each node, so that
recording costs little: a ``log`` call per sample would double the run's time.
Units: millimetres, newtons, N·m, seconds; timelines ``sim_time`` (simulated seconds) and
``instruction`` (the index of the executed instruction, from 1), and no ``log_time``. Feature labels are
logged but not drawn. A viewer started by ``--spawn`` gets :func:`viewer_env` (analytics off).
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import subprocess


SENSORS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
CONTACT_KINDS = ("Contact", "Effort", "contact", "effort")  # IR nodes, LM contact functions
GHOST = [120, 200, 255, 90]
SOLID = {True: [150, 150, 160, 255], False: [230, 140, 40, 255]}


def _import_rerun():
    import rerun as rr
    import rerun.blueprint as rrb

    return rr, rrb


def _soft(method):
    """A recorder call during the run: once the SDK fails (its file writer stopped: a full disk, an I/O
    error) the recording is given up — its temporary file removed, :attr:`Recorder.error` set, the
    command line reporting it after the run — and the run goes on; nothing more is recorded."""
    import functools

    @functools.wraps(method)
    def call(self, *args, **kw):
        if self.error is not None or self.closed:
            return None
        try:
            return method(self, *args, **kw)
        except RuntimeError as e:
            self._give_up(e)
            return None
    return call


def _stop(viewer) -> None:
    """Stop a viewer started in a session of its own: its launcher and the viewer binary."""
    import signal

    try:
        os.killpg(viewer.pid, signal.SIGTERM)
    except (ProcessLookupError, PermissionError):
        pass
    try:
        viewer.wait(timeout=5)
    except Exception:  # noqa: BLE001 - it is going away in any case
        pass


def viewer_env(environ=None) -> dict:
    """The environment of a spawned viewer, with Rerun's analytics off. rerun-sdk 0.46's viewer reads
    no ``RERUN_ANALYTICS``; its analytics pipeline is not started when ``CI`` is set (``Analytics
    disabled on CI`` in its debug log), unless ``FORCE_RERUN_ANALYTICS`` forces it: so ``CI=1``, and
    ``FORCE_RERUN_ANALYTICS`` removed. (``rerun analytics disable`` would change the user's settings
    for good; this changes only the viewer we start.)"""
    env = dict(os.environ if environ is None else environ)
    env.pop("FORCE_RERUN_ANALYTICS", None)
    env["CI"] = "1"
    return env


def blueprint(rrb, view=None):
    """The default layout: the 3D scene looking at the work area (``view``: (eye, target) in mm, see
    :func:`lmobj.runtime.view.viewpoint`), the force and moment plots, the instruction log; the time
    panel open on ``sim_time``, the blueprint and selection panels folded."""
    eye = None
    if view is not None:
        e, t = view
        eye = rrb.EyeControls3D(position=[float(v) for v in e], look_target=[float(v) for v in t],
                                eye_up=[0.0, 0.0, 1.0])
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="world", name="cell", eye_controls=eye),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="sensor/force", name="forces (N, tool frame)"),
                rrb.TimeSeriesView(origin="sensor/moment", name="moments (N·m, tool frame)"),
                rrb.TextLogView(origin="log", name="instructions"),
            ),
            column_shares=[3, 2],
        ),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="expanded", timeline="sim_time"),
    )


def _part(name: str) -> str:
    """A solid's, component's, feature's or link's name as one entity-path part (escaped as Rerun wants)."""
    import rerun as rr

    return rr.escape_entity_path_part(name)


def _quat_xyzw(pose):
    w, x, y, z = pose.quaternion()
    return [float(x), float(y), float(z), float(w)]


class Recorder:
    def __init__(self, name: str, world, *, path: Path | None = None, spawn: bool = False,
                 application_id: str = "lmobj", features=None, recording_id: str | None = None):
        rr, rrb = _import_rerun()
        self.rr, self.rrb, self.world = rr, rrb, world
        self.features = set(features or ())  # drawn, and framed by the 3D view
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id or name)
        self.rec.set_log_time_enabled(False)  # the timelines are sim_time and instruction only
        self.closed = False
        self.error: OSError | None = None  # why the recording could not be written (close)
        self.output = None
        self.path = path
        if path is not None:  # a temporary file, renamed over ``path`` by close()
            from lmobj.compiler.files import Replacement

            self.output = Replacement(path)
        self.viewer: subprocess.Popen[bytes] | None = None  # a live viewer this recording spawned
        try:
            sinks = [rr.FileSink(self.output.path)] if self.output is not None else []
            if spawn:
                url = self._spawn_viewer()
                if url is not None:
                    sinks.append(rr.GrpcSink(url))
            if sinks:
                try:
                    self.rec.set_sinks(*sinks)
                except RuntimeError as e:  # the file cannot be written (/dev/full): before the run
                    raise OSError(f"cannot write the recording {path}: {e}") from None
        except BaseException:
            if self.output is not None:
                self.output.discard()
            raise
        self._buf: dict = {}
        self.index = 0
        self.threshold: tuple | None = None  # (sensor, value) watched now

    def _spawn_viewer(self, timeout_s: float = 8.0, attempts: int = 3) -> str | None:
        """Start a Rerun viewer bound to the loopback interface on a free port; its gRPC URL, or None
        (with a warning) when it cannot start (no display, no viewer binary). The port is free when
        chosen but another process may take it before the viewer binds it: a viewer that exits because
        its address is in use is started again on another port (``attempts`` in all)."""
        import sys

        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            sys.stderr.write("lmobj run: warning: no display for a live viewer (DISPLAY is not set); the run "
                             "goes on — record it with --rerun FILE and open it with `rerun FILE`\n")
            return None
        for _ in range(attempts):
            url, why = self._start_viewer(timeout_s)
            if url is not None or why != "address in use":
                return url
        sys.stderr.write(f"lmobj run: warning: the Rerun viewer found no free port in {attempts} tries; "
                         "the run goes on without it\n")
        return None

    def _start_viewer(self, timeout_s: float) -> tuple[str | None, str]:
        """One try of :meth:`_spawn_viewer`: (the URL, "") or (None, why). The viewer is ours only when
        its log says that it listens on the port given: rerun-sdk 0.46's viewer, finding the port taken,
        logs "already listening … Assuming it's a Rerun Viewer" and streams to whatever holds it —
        which must not get the recording. Its log goes to an unlinked temporary file (a pipe would
        block a viewer that logs much, or break when this process ends while the viewer stays open),
        read without moving the viewer's write offset. The viewer runs in a session of its own: it
        stays open after the run, and stopping it stops the viewer binary, not only its launcher."""
        import socket
        import subprocess
        import sys
        import tempfile
        import time

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        mine = f"listening for grpc connections on 127.0.0.1:{port}"
        with tempfile.TemporaryFile() as log:
            try:
                viewer = subprocess.Popen([sys.executable, "-m", "rerun", "--bind", "127.0.0.1", "--port", str(port)],
                                          env=viewer_env(), stdout=subprocess.DEVNULL, stderr=log,
                                          start_new_session=True)
            except OSError as e:
                sys.stderr.write(f"lmobj run: warning: no live viewer ({e}); the run goes on\n")
                return None, "no viewer"

            def text() -> str:
                return os.pread(log.fileno(), 1 << 20, 0).decode(errors="replace")

            deadline = time.monotonic() + timeout_s
            while time.monotonic() < deadline:
                said, exited = text().lower(), viewer.poll() is not None
                if "already listening" in said:
                    _stop(viewer)
                    return None, "address in use"
                if mine in said and not exited:
                    time.sleep(0.5)  # a viewer that cannot open its window exits just after binding
                    if viewer.poll() is None:
                        self.viewer = viewer
                        return f"rerun+http://127.0.0.1:{port}/proxy", ""
                    continue
                if exited:
                    last = [re.sub(r"\x1b\[[0-9;]*m", "", ln).strip() for ln in text().splitlines() if ln.strip()]
                    sys.stderr.write("lmobj run: warning: the Rerun viewer did not start"
                                     f"{': ' + last[-1][-300:] if last else ''}; the run goes on\n")
                    return None, "exited"
                time.sleep(0.05)
            _stop(viewer)
        sys.stderr.write(f"lmobj run: warning: the Rerun viewer did not listen on port {port} in time; "
                         "the run goes on without it\n")
        return None, "timeout"

    # -- static scene ----------------------------------------------------------------------------
    @_soft
    def start(self, ex, features=()) -> None:
        """The layout and the static scene; ``features``: the names of the features to draw on their
        solids (with those given to the recorder), which the 3D view frames with the moving parts."""
        from .view import viewpoint

        rr, rec = self.rr, self.rec
        features = set(features) | self.features
        rec.send_blueprint(blueprint(self.rrb, viewpoint(self.world, features)), make_active=True, make_default=True)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        movable = set()
        for name in ex.sim.bodies:
            solid = ex.world.solid(name)
            self._geometry(f"world/solids/{_part(name)}", solid, SOLID[solid.is_fixed])
            if solid.is_fixed:
                self._pose(f"world/solids/{_part(name)}", ex.sim.solid_pose(name), static=True)
            else:
                movable.add(name)
                self._geometry(f"world/ghost/{_part(name)}", solid, GHOST)
        self.movable = sorted(movable)
        rec.log("world/ghost/tool", rr.Arrows3D(origins=[[0, 0, 0]] * 3, vectors=np.eye(3) * 40.0,
                                                colors=[[255, 0, 0], [0, 255, 0], [0, 0, 255]]), static=True)
        self._features(ex, features)
        self._robot_geometry(ex)
        self._set_time(ex)

    def _geometry(self, path: str, solid, color) -> None:
        rr, rec = self.rr, self.rec
        for c in solid.components:
            cpath = f"{path}/{_part(c.name)}"
            self._pose(cpath, c.pose, static=True)
            if c.shape == "BOITE":
                rec.log(cpath, rr.Boxes3D(half_sizes=[[s / 2 for s in c.size]], colors=[color]), static=True)
            elif c.shape == "CYLINDRE":
                r, h = c.size
                rec.log(cpath, rr.Cylinders3D(lengths=[h], radii=[r], colors=[color]), static=True)
            else:
                tris = [(f[0], f[i], f[i + 1]) for f in c.faces for i in range(1, len(f) - 1)]
                rec.log(cpath, rr.Mesh3D(vertex_positions=np.asarray(c.vertices, float), triangle_indices=tris,
                                         albedo_factor=color), static=True)

    def _features(self, ex, features) -> None:
        """The named features the program uses, on their solids (faces outlined, edges, points)."""
        from lmobj.compiler.world import Feature

        rr, rec = self.rr, self.rec
        for name in sorted(features):
            found = [e for e in ex.world.lookup(tuple(name.split("."))) if isinstance(e, Feature)]
            if not found:
                continue
            f = found[0]
            owner = f.solid.name if f.solid is not None else None
            if owner == ex.world.robot.tool.name:
                base = "world/tool/features"
            elif owner is not None and owner in ex.sim.bodies:
                base = f"world/solids/{_part(owner)}/features"
            else:
                base = "world/features"
            path = f"{base}/{_part(f.name)}"
            if f.polygon is not None:
                rec.log(path, rr.LineStrips3D([np.vstack([f.polygon, f.polygon[:1]])], labels=[f.name],
                                              show_labels=False), static=True)
            elif f.segment is not None:
                rec.log(path, rr.LineStrips3D([f.segment], labels=[f.name], show_labels=False), static=True)
            elif f.vector is not None:  # a plane, line or axis without extent: 60 mm of it
                if f.kind.value in ("PLAN", "FACE"):
                    u = np.cross(f.vector, [1, 0, 0] if abs(f.vector[0]) < 0.9 else [0, 1, 0])
                    u /= np.linalg.norm(u)
                    v = np.cross(f.vector, u)
                    sq = [f.point + 30 * (a * u + b * v) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1))]
                    rec.log(path, rr.LineStrips3D([sq], labels=[f.name], show_labels=False), static=True)
                else:
                    rec.log(path, rr.LineStrips3D([[f.point - 30 * f.vector, f.point + 30 * f.vector]],
                                                  labels=[f.name], show_labels=False), static=True)
            else:
                rec.log(path, rr.Points3D([f.point], radii=[1.5], labels=[f.name], show_labels=False), static=True)

    def _robot_geometry(self, ex) -> None:
        """Each robot link's visual shapes (PyBullet's, from the URDF), in the link's frame."""
        rr, rec = self.rr, self.rec
        p, cid, uid = ex.sim.p, ex.sim.client, ex.sim.robot.uid
        self.links = [-1] + list(range(p.getNumJoints(uid, physicsClientId=cid)))
        self.link_names = {-1: "base"}
        for j in self.links[1:]:
            self.link_names[j] = p.getJointInfo(uid, j, physicsClientId=cid)[12].decode()
        info = p.getDynamicsInfo(uid, -1, physicsClientId=cid)
        self.base_inertial = (info[3], info[4])  # the base's centre of mass in its link frame
        for k, shape in enumerate(p.getVisualShapeData(uid, physicsClientId=cid)):
            link, geom, dims, mesh, pos, orn, rgba = shape[1], shape[2], shape[3], shape[4], shape[5], shape[6], shape[7]
            path = f"world/robot/{_part(self.link_names[link])}/visual{k}"
            color = [int(255 * c) for c in rgba]
            rec.log(path, rr.Transform3D(translation=[v * 1000 for v in pos], quaternion=list(orn)), static=True)
            if geom == p.GEOM_BOX:
                rec.log(path, rr.Boxes3D(half_sizes=[[d * 500 for d in dims]], colors=[color]), static=True)
            elif geom in (p.GEOM_CYLINDER, p.GEOM_CAPSULE):
                rec.log(path, rr.Cylinders3D(lengths=[dims[0] * 1000], radii=[dims[1] * 1000], colors=[color]),
                        static=True)
            elif geom == p.GEOM_SPHERE:
                rec.log(path, rr.Ellipsoids3D(radii=[[dims[0] * 1000] * 3], colors=[color]), static=True)
            elif geom == p.GEOM_MESH and mesh and Path(mesh.decode()).is_file():
                rec.log(path, rr.Transform3D(translation=[v * 1000 for v in pos], quaternion=list(orn),
                                             scale=[d * 1000 for d in dims]), static=True)
                rec.log(path, rr.Asset3D(path=mesh.decode()), static=True)

    # -- per step ----------------------------------------------------------------------------------
    def _set_time(self, ex) -> None:
        self.rec.set_time("sim_time", duration=ex.sim.time)
        self.rec.set_time("instruction", sequence=self.index)

    def _pose(self, path: str, pose, *, static: bool = False) -> None:
        self.rec.log(path, self.rr.Transform3D(translation=pose.t, quaternion=_quat_xyzw(pose)), static=static)

    def _append(self, key: str, value) -> None:
        self._buf.setdefault(key, []).append(value)

    @_soft
    def step(self, ex) -> None:
        t = ex.sim.time
        self._append("t", t)
        self._append("i", self.index)
        self._append("wrench", ex.wrench.copy())
        self._append("threshold", self.threshold[1] if self.threshold is not None else np.nan)
        tool = ex.measured_tool()
        self._append("tool", (tool.t.copy(), _quat_xyzw(tool)))
        for name in self.movable:
            pose = ex.sim.solid_pose(name)
            self._append(f"solid/{name}", (pose.t.copy(), _quat_xyzw(pose)))
        p, cid, uid = ex.sim.p, ex.sim.client, ex.sim.robot.uid
        com = p.getBasePositionAndOrientation(uid, physicsClientId=cid)  # link frames (URDF), where the
        inv = p.invertTransform(*self.base_inertial)                     # visual shapes are placed
        frames = [p.multiplyTransforms(com[0], com[1], inv[0], inv[1])]
        frames += [(st[4], st[5]) for st in p.getLinkStates(uid, self.links[1:], computeForwardKinematics=True,
                                                             physicsClientId=cid)]
        for link, (pos, orn) in zip(self.links, frames):
            self._append(f"link/{link}", (np.asarray(pos) * 1000.0, list(orn)))

    def _flush_steps(self) -> None:
        buf, self._buf = self._buf, {}
        if not buf.get("t"):
            return
        rr, rec = self.rr, self.rec
        idx = [rr.TimeColumn("sim_time", duration=buf["t"]), rr.TimeColumn("instruction", sequence=buf["i"])]
        w = np.asarray(buf["wrench"])
        for k, name in enumerate(SENSORS):
            group = "force" if k < 3 else "moment"
            rec.send_columns(f"sensor/{group}/{name}", indexes=idx, columns=rr.Scalars.columns(scalars=w[:, k]))
        thr = np.asarray(buf["threshold"], float)
        if np.isfinite(thr).any():
            keep = np.isfinite(thr)
            sub = [rr.TimeColumn("sim_time", duration=np.asarray(buf["t"])[keep]),
                   rr.TimeColumn("instruction", sequence=np.asarray(buf["i"])[keep])]
            rec.send_columns("sensor/force/threshold", indexes=sub, columns=rr.Scalars.columns(scalars=thr[keep]))
        for key, path in [("tool", "world/tool")] + [(f"solid/{n}", f"world/solids/{_part(n)}") for n in self.movable] + \
                [(f"link/{k}", f"world/robot/{_part(self.link_names[k])}") for k in self.links]:
            rows = buf.get(key)
            if rows:
                rec.send_columns(path, indexes=idx, columns=rr.Transform3D.columns(
                    translation=np.asarray([r[0] for r in rows]), quaternion=np.asarray([r[1] for r in rows])))
        path_pts = np.asarray([r[0] for r in buf["tool"]])
        if len(path_pts) > 1:
            rec.set_time("sim_time", duration=buf["t"][-1])
            rec.set_time("instruction", sequence=self.index)
            rec.log(f"world/tool_path/{self.index:04d}", rr.LineStrips3D([path_pts], colors=[[255, 220, 0]]))

    # -- instructions ------------------------------------------------------------------------------
    @_soft
    def begin(self, ex, record, text: str, threshold, ghosts: dict) -> None:
        """An instruction starts: ``threshold`` (sensor, value) is plotted with the forces while it runs,
        ``ghosts`` (name -> pose: the tool and the solids) are where the compiler's model says it ends."""
        self._flush_steps()
        self.index += 1
        self._set_time(ex)
        self.threshold = threshold
        self._ghosts(ex, ghosts)

    def _ghosts(self, ex, ghosts: dict) -> None:
        for name, pose in ghosts.items():
            if pose is None:
                continue
            if name == ex.tool_name:
                self._pose("world/ghost/tool", pose)
            elif name in self.movable:
                self._pose(f"world/ghost/{_part(name)}", pose)

    @_soft
    def target(self, ex, ghosts: dict) -> None:
        """A target computed at run time (a RuntimeSolve, an LM target): the ghost of the tool there, and
        of what it carries."""
        self._ghosts(ex, ghosts)

    @_soft
    def end(self, ex, record, text: str, failure: str | None = None) -> None:
        self._flush_steps()
        rr, rec = self.rr, self.rec
        self._set_time(ex)
        where = f"line {record.line}" if record.source_line is None else \
            f"line {record.line} (source line {record.source_line})"
        msg = f"{where}: {text} — {record.node} {record.outcome}"
        if failure:
            msg += f": {failure}"
        level = rr.TextLogLevel.ERROR if record.outcome == "failed" else rr.TextLogLevel.INFO
        rec.log("log/instructions", rr.TextLog(msg, level=level))
        if record.node in CONTACT_KINDS or record.outcome == "guard":
            reading = ", ".join(f"{SENSORS[k]} {ex.wrench[k]:.1f}" for k in range(3))
            what = {"failed": "no contact", "guard": "guarded contact made"}.get(record.outcome, "contact made")
            detail = {k: v for k, v in record.detail.items() if k != "reading"}
            rec.log("log/contacts", rr.TextLog(f"{where}: {what} ({reading} N) {detail or ''}".rstrip(),
                                               level=rr.TextLogLevel.WARN if record.outcome == "failed"
                                               else rr.TextLogLevel.INFO))

    def _failure(self, e: RuntimeError) -> OSError:
        where = f" {self.path}" if self.path is not None else ""
        return OSError(f"cannot write the recording{where}: Rerun's file writer stopped ({e}; its own message "
                       "above says why: a full disk?); no recording was written")

    def _give_up(self, e: RuntimeError) -> None:
        self.error = self._failure(e)
        try:
            self.close(keep=False)
        except (OSError, RuntimeError):
            pass

    def close(self, keep: bool = True) -> None:
        """The recording's end, once: the stream flushed and closed, then its file renamed onto the
        path given (so that a recording is whole or absent, an interrupted run's too), or removed
        (``keep`` False, or if that fails)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.rec.flush()
            self.rec.disconnect()
        except RuntimeError as e:  # the SDK's file writer stopped: a full disk, an I/O error
            keep = False
            self.error = self._failure(e)
            raise self.error from None
        except BaseException:
            keep = False
            raise
        finally:
            if self.output is not None and keep:
                self.output.commit()
            elif self.output is not None:
                self.output.discard()

    @_soft
    def finish(self, ex, report) -> None:
        """Final poses (after the last settle, or at an interruption) and the outcome; closes the
        recording."""
        if self.closed:
            return
        self._flush_steps()
        rr, rec = self.rr, self.rec
        self.index += 1  # the outcome is an entry of its own on the instruction timeline
        self._set_time(ex)
        for name in self.movable:
            self._pose(f"world/solids/{_part(name)}", ex.sim.solid_pose(name))
        self._pose("world/tool", ex.measured_tool())
        if report.status == "ok":
            rec.log("log/instructions", rr.TextLog(f"the program ran to its end ({report.sim_time_s:.2f} s)",
                                                   level=rr.TextLogLevel.INFO))
        elif report.status == "interrupted":
            i = report.interrupted
            where = f" at line {i['line']}: {i['instr']}" if i.get("line") is not None else ""
            rec.log("log/instructions", rr.TextLog(f"interrupted ({i['signal']}){where}", level=rr.TextLogLevel.WARN))
        else:
            f = report.failure
            rec.log("log/instructions", rr.TextLog(f"failed at line {f['line']}: {f['instr']}: {f['message']}",
                                                   level=rr.TextLogLevel.ERROR))
        try:
            self.close()
        except OSError:  # the run's outcome stands; the command line reports ``self.error`` after it
            pass
