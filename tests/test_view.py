"""Where the PyBullet window and the recording look from (the work area), and the --gui window's set-up
and hold, tested without a display: the camera is computed from the world and checked with PyBullet's
own view matrix; the window's calls are made on a stand-in module."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import EXAMPLES
from lmobj.compiler.pipeline import compile_program
from lmobj.runtime.record import feature_names
from lmobj.runtime.view import (bullet_camera, camera_for, features_named_in, hold_window, setup_gui, viewpoint,
                                work_area)


def goujon():
    r = compile_program(EXAMPLES / "goujon" / "goujon.lmo", target=None)
    assert r.ok
    return r.world, feature_names(r.ir)


def test_the_work_area_holds_the_parts_and_named_features_not_the_table():
    world, features = goujon()
    lo, hi = work_area(world, features)
    for p in ([350, -150, 30], [450, 100, 30], [450, 100, 5]):  # the peg, the hole's mouth, its bottom
        assert np.all(lo <= p) and np.all(p <= hi), (p, lo, hi)
    assert np.max(hi - lo) < 500  # the table is 800 × 1000 mm: it is not framed
    assert "axe-trou" in features and "fond-trou" in features


def eye_of(camera) -> np.ndarray:
    import pybullet as p

    V = np.array(p.computeViewMatrixFromYawPitchRoll(camera["cameraTargetPosition"], camera["cameraDistance"],
                                                     camera["cameraYaw"], camera["cameraPitch"], 0, 2)).reshape(4, 4).T
    return -V[:3, :3].T @ V[:3, 3], V


def test_pybullet_puts_its_camera_where_we_computed_and_the_work_area_fits():
    import pybullet as p

    world, features = goujon()
    eye, target = viewpoint(world, features)
    camera = bullet_camera(eye, target)
    got, V = eye_of(camera)
    assert np.allclose(got * 1000.0, eye, atol=1e-3)
    P = np.array(p.computeProjectionMatrixFOV(60, 1.0, 0.01, 10.0)).reshape(4, 4).T
    lo, hi = work_area(world, features)
    for corner in [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]:
        clip = P @ V @ np.array([*(np.asarray(corner) / 1000.0), 1.0])
        ndc = clip[:3] / clip[3]
        assert np.all(np.abs(ndc[:2]) < 1.0), (corner, ndc)


def test_the_camera_looks_at_the_parts_from_beyond_them_not_over_the_arm():
    world, features = goujon()
    eye, target = viewpoint(world, features)
    base = world.robot.base2world.t
    assert np.linalg.norm((eye - base)[:2]) > np.linalg.norm((target - base)[:2])
    assert eye[2] > target[2]  # from above
    cam = camera_for(world, features)
    assert -60 < cam["cameraPitch"] < -10 and 0.25 <= cam["cameraDistance"] < 1.5


def test_an_lm_program_names_its_features_in_its_text():
    text = "ECHEC(8, 'contact (face-F1 SUR face-B1)') ; { (REALISER-S (r-robot SUR r1)) }"
    assert features_named_in(text) == {"face-F1", "face-B1", "r-robot", "r1"}


class FakeBullet:
    GUI, DIRECT, COV_ENABLE_GUI = 1, 2, 3

    def __init__(self, connected_for: int = 10 ** 9):
        self.calls, self.left = [], connected_for

    def connect(self, mode):
        self.calls.append(("connect", mode))
        return 7

    def configureDebugVisualizer(self, flag, value, physicsClientId):
        self.calls.append(("configure", flag, value, physicsClientId))

    def resetDebugVisualizerCamera(self, physicsClientId, **camera):
        self.calls.append(("camera", physicsClientId, camera))

    def isConnected(self, physicsClientId):
        self.left -= 1
        return self.left >= 0

    def disconnect(self, physicsClientId):
        self.calls.append(("disconnect", physicsClientId))


def test_setup_gui_turns_the_side_panes_off_and_puts_the_camera_on_the_work_area():
    world, features = goujon()
    fake = FakeBullet()
    camera = camera_for(world, features)
    setup_gui(fake, 7, camera)
    assert ("configure", fake.COV_ENABLE_GUI, 0, 7) in fake.calls
    assert ("camera", 7, camera) in fake.calls


def test_the_window_is_held_until_closed_or_for_the_given_time():
    said = []
    assert hold_window(FakeBullet(connected_for=3), 7, None, sleep=lambda s: None, say=said.append) == "closed"
    assert "stays open" in said[0]
    t = iter(range(100))
    assert hold_window(FakeBullet(), 7, 5.0, clock=lambda: next(t), sleep=lambda s: None, say=said.append) == "timeout"
    assert hold_window(FakeBullet(), 7, 0.0, say=said.append) == "timeout" and len(said) == 2  # 0: at once, silent

    def interrupt(_):
        raise KeyboardInterrupt
    assert hold_window(FakeBullet(), 7, None, sleep=interrupt, say=said.append) == "interrupted"


def test_the_gui_path_connects_sets_the_camera_and_holds(monkeypatch):
    """run.connect and the end of a run with --gui, on the stand-in (no display here)."""
    import lmobj.runtime.run as run
    from lmobj.runtime.executor import Options

    fake = FakeBullet(connected_for=2)
    monkeypatch.setattr(run, "import_pybullet", lambda: fake)
    monkeypatch.setenv("DISPLAY", ":99")
    world, features = goujon()
    camera = camera_for(world, features)
    client = run.connect(True, camera)
    assert fake.calls[:3] == [("connect", fake.GUI), ("configure", fake.COV_ENABLE_GUI, 0, 7), ("camera", 7, camera)]
    run._close(client, Options(gui=True), None)  # held until "closed" (the stand-in disconnects after 2 polls)
    assert ("disconnect", 7) not in fake.calls  # closed by the user: nothing left to disconnect
    fake = FakeBullet()
    monkeypatch.setattr(run, "import_pybullet", lambda: fake)
    run._close(7, Options(gui=True), 0.0)
    assert fake.calls == [("disconnect", 7)]


def test_pybullet_yaw_and_pitch_convention():
    """The formula bullet_camera inverts (its docstring), checked on PyBullet itself."""
    for yaw, pitch in ((0, -30), (90, -45), (200, -20)):
        cam = {"cameraTargetPosition": [0.1, 0.2, 0.3], "cameraDistance": 0.5, "cameraYaw": yaw, "cameraPitch": pitch}
        eye, _ = eye_of(cam)
        y, pt = math.radians(yaw), math.radians(pitch)
        expect = np.array([0.1, 0.2, 0.3]) + 0.5 * np.array([math.sin(y) * math.cos(pt), -math.cos(y) * math.cos(pt),
                                                             -math.sin(pt)])
        assert np.allclose(eye, expect, atol=1e-6)
        back = bullet_camera(eye * 1000, np.array([0.1, 0.2, 0.3]) * 1000)
        assert back["cameraYaw"] % 360 == pytest.approx(yaw % 360, abs=1e-4)  # PyBullet: float32
        assert back["cameraPitch"] == pytest.approx(pitch, abs=1e-4)
