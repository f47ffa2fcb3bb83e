"""Where to look at a run from: the *work area* of a program — the parts it moves and the features it
names, not the whole arm — and a viewpoint on it, shared by the PyBullet window (``--gui``) and the
Rerun recording's default 3D view (:mod:`.record`). Plain geometry, testable without a display; the
PyBullet calls are made on the module and client passed in.

- :func:`work_area` — the box (mm, world frame) around the movable solids' components at their model
  poses, the solids that own a named feature, and the named features themselves (a huge support such
  as a table is in it only where a feature on it is named);
- :func:`viewpoint` — an eye and a target (mm): the target the box's centre, the eye on the far side of
  the box from the robot's base, turned 35° aside and 35° up, far enough for the box to fit a 60° view;
- :func:`bullet_camera` — PyBullet's ``resetDebugVisualizerCamera`` arguments for it (metres, yaw and
  pitch in degrees);
- :func:`setup_gui`, :func:`hold_window` — the window: debug panes off, the camera on the work area;
  kept open at the end until it is closed or ``--gui-hold`` seconds have passed.
"""

from __future__ import annotations

import math
import re
import sys
import time

import numpy as np

from lmobj.compiler.tolerances import SAME_MM

MARGIN_MM = 30.0
FOV_DEG = 60.0  # the vertical field of view both viewers open with, about
MIN_DISTANCE_MM = 250.0
ASIDE_DEG, ELEVATION_DEG = 35.0, 35.0


def _component_corners(c) -> np.ndarray:
    """The corners of a component's bounding box, in its solid's frame."""
    if c.shape == "POLYEDRE" and c.vertices is not None:
        pts = np.asarray(c.vertices, float)
    else:
        if c.shape == "BOITE":
            half = np.asarray(c.size, float) / 2.0
        else:  # CYLINDRE: radius, height along z
            r, h = c.size
            half = np.array([r, r, h / 2.0])
        pts = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    return c.pose.apply(pts)


def _feature_points(f) -> np.ndarray:
    for attr in ("polygon", "segment"):
        v = getattr(f, attr, None)
        if v is not None:
            return np.asarray(v, float)
    return np.asarray([f.point], float)


def features_named_in(text: str) -> set[str]:
    """The feature names of the ``(A SUR B)`` relations quoted in a program's text (an LM program's
    ECHEC messages and comments carry them)."""
    names: set[str] = set()
    for m in re.finditer(r"\(\s*([^\s()']+)\s+SUR\s+([^\s()']+?)\s*\)", text, re.I):
        names.update(m.groups())
    return names


def work_area(world, features=()) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) corners, mm, of the program's work area (module docstring), with a margin."""
    from lmobj.compiler.world import Feature

    tool = world.robot.tool
    points, owners = [], set()
    for name in sorted(features):
        found = [e for e in world.lookup(tuple(name.split("."))) if isinstance(e, Feature)]
        if not found:
            continue
        f = found[0]
        solid = f.solid
        if solid is tool or (solid is not None and solid.pose is None):
            continue  # on the tool: it goes where the parts are
        local = _feature_points(f)
        points.append(solid.pose.apply(local) if solid is not None and solid.pose is not None else local)
        if solid is not None:
            owners.add(solid.name)
    for s in world.solids:
        if s is tool or s.pose is None or not s.components:
            continue
        if s.is_fixed and s.name not in owners:
            continue
        for c in s.components:
            points.append(s.pose.apply(_component_corners(c)))
    if not points:  # nothing but the robot: around its tool's start
        centre = world.robot.base2world.t + np.array([400.0, 0.0, 200.0])
        return centre - 150.0, centre + 150.0
    pts = np.vstack(points)
    return pts.min(axis=0) - MARGIN_MM, pts.max(axis=0) + MARGIN_MM


def viewpoint(world, features=()) -> tuple[np.ndarray, np.ndarray]:
    """(eye, target), mm: see the module docstring."""
    lo, hi = work_area(world, features)
    target = (lo + hi) / 2.0
    radius = float(np.linalg.norm(hi - lo)) / 2.0
    distance = max(MIN_DISTANCE_MM, 1.15 * radius / math.tan(math.radians(FOV_DEG / 2.0)))
    away = target - world.robot.base2world.t
    away[2] = 0.0
    if np.linalg.norm(away) < SAME_MM:
        away = np.array([1.0, 0.0, 0.0])
    away /= np.linalg.norm(away)
    a = math.radians(ASIDE_DEG)
    side = np.array([away[0] * math.cos(a) - away[1] * math.sin(a), away[0] * math.sin(a) + away[1] * math.cos(a), 0.0])
    e = math.radians(ELEVATION_DEG)
    eye = target + distance * (side * math.cos(e) + np.array([0.0, 0.0, math.sin(e)]))
    return eye, target


def bullet_camera(eye, target) -> dict:
    """``resetDebugVisualizerCamera``'s arguments looking from ``eye`` at ``target`` (mm): PyBullet puts
    its camera at target + d·(sin yaw·cos pitch, −cos yaw·cos pitch, −sin pitch), in metres."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    v = eye - target
    d = float(np.linalg.norm(v))
    u = v / d
    pitch = -math.degrees(math.asin(max(-1.0, min(1.0, float(u[2])))))
    yaw = math.degrees(math.atan2(float(u[0]), -float(u[1])))
    return {"cameraDistance": d / 1000.0, "cameraYaw": yaw, "cameraPitch": pitch,
            "cameraTargetPosition": [float(x) / 1000.0 for x in target]}


def program_features(loaded) -> set[str]:
    """The features a loaded program names: the IR's relations, or those quoted in an LM program."""
    if getattr(loaded, "ir", None) is not None:
        from lmobj.compiler.ir import feature_names

        return feature_names(loaded.ir)
    lm = getattr(loaded, "lm", None)
    if lm is not None and getattr(lm, "span", None) is not None:
        return features_named_in(lm.span.file.text)
    return set()


def camera_for(world, features=()) -> dict:
    return bullet_camera(*viewpoint(world, features))


def setup_gui(p, client: int, camera: dict) -> None:
    """The PyBullet window: its side panes off, the camera on the work area."""
    p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=client)
    p.resetDebugVisualizerCamera(physicsClientId=client, **camera)


def hold_window(p, client: int, seconds: float | None, *, clock=time.monotonic, sleep=time.sleep,
                say=None) -> str:
    """Keep the window open after the run: until the user closes it, ``seconds`` have passed (None:
    no limit) or Ctrl-C. What ended it: ``closed``, ``timeout`` or ``interrupted``."""
    if say is None:
        def say(text):
            sys.stderr.write(text)
            sys.stderr.flush()
    if seconds is not None and seconds <= 0:
        return "timeout"
    until = "close it" if seconds is None else f"close it, or it closes in {seconds:g} s"
    say(f"lmobj run: the PyBullet window stays open ({until}; Ctrl-C ends it)\n")
    start = clock()
    try:
        while True:
            if not p.isConnected(physicsClientId=client):
                return "closed"
            if seconds is not None and clock() - start >= seconds:
                return "timeout"
            sleep(0.1)
    except KeyboardInterrupt:
        return "interrupted"
