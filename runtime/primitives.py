"""The contact primitives of thesis §4.3.1 on the simulated wrist sensor.

All vectors are in the tool frame (where the sensor reads); every step is a servo step of the executor
(command, ``SETTLE`` physics steps, read). A contact is *made* when the watched reading passes the
signed threshold plus the margin: ``S = seuil + eps`` for a positive threshold, ``seuil − eps`` for a
negative one, and the reading has the threshold's sign with ``|F| ≥ |S|`` (§4.3.1 CORF; the sign test
is ours: a reading of the other sign is not the contact sought).

- point-plane (``fcorf``): translate along ``direction`` by ``STEP_MM`` until the contact is made; fail
  beyond ``dis_max``.
- line-plane (``drteplIJ``, ``ctctdrpl``): a point-plane contact, then turn about the axis J through the
  rotation point by the sign of the moment about it (the way the contact's moment turns the part), re-make
  the point contact after each turn, halve the turn when the moment changes sign, until the moment is
  below ``moment_limit`` or the turn below ``MIN_TURN_DEG`` (§4.3.1: "rotation de 1 degré … rétablir
  contact").
- plane-plane (``contactK``, ``ctctplpl``): the same about the two axes other than the translation's,
  one after the other, the contact broken and re-made between them (§4.3.1 "problème d'implantation").
- an imposed rotation (SUIVANT rotation, ``fcorr``): turn positively about the given axis until the
  contact is made, at most ``dis_max`` radians.
- maintained contacts (compliant moves, §4.3.1): each is broken by ``BREAK_MM`` against its direction,
  the new contact is made, then each is made again along its direction.
"""

from __future__ import annotations

import math

import numpy as np

from lmobj.compiler.geometry import Pose, axis_angle_to_matrix

STEP_MM = 0.1  # §4.3.1 CORF: depl := 0.1
TURN_DEG = 1.0  # §4.3.1: "rotation autour de axe de 1 degré"
MIN_TURN_DEG = 0.03
MAX_TURN_DEG = 12.0  # a line-plane or plane-plane correction beyond this is a failure
BREAK_MM = 0.4
ROUNDS = 3  # passes over the two axes of a plane-plane contact
BACK_OFF = 2.5  # re-making a contact first backs off while the reading exceeds this many thresholds


def passed(value: float, threshold: float, eps: float = 0.0) -> bool:
    s = threshold + eps if threshold > 0 else threshold - eps
    return value * threshold > 0 and abs(value) >= abs(s)


def _translate(ex, d_tool: np.ndarray, dist: float) -> None:
    tool = ex.tool_cmd
    ex.servo(Pose(tool.R, tool.t + tool.R @ (np.asarray(d_tool, float) * dist)))


def seek(ex, direction, sensor: int, threshold: float, eps: float, dis_max: float, what: str) -> float:
    """fcorf: translate along ``direction`` until the contact is made; the distance travelled."""
    travelled = 0.0
    w = ex.wrench
    while not passed(w[sensor], threshold, eps):
        if travelled >= dis_max - 1e-9:
            raise ex.failure(f"no contact within dis-max {dis_max:.1f} mm along {_axis_text(direction)} of the tool "
                             f"frame ({what}: {'FxFyFzMxMyMz'[2 * sensor:2 * sensor + 2]} read {w[sensor]:.1f}, "
                             f"threshold {threshold:g} ± {eps:g})")
        _translate(ex, direction, STEP_MM)
        travelled += STEP_MM
        w = ex.wrench
    return travelled


def remake(ex, direction, sensor: int, threshold: float, eps: float, dis_max: float, what: str) -> None:
    """Re-make a contact: back off while pressing too hard, then seek it again."""
    backed = 0.0
    while abs(ex.wrench[sensor]) > BACK_OFF * abs(threshold) and backed < dis_max:
        _translate(ex, direction, -STEP_MM)
        backed += STEP_MM
    seek(ex, direction, sensor, threshold, eps, dis_max + backed, what)


def _axis_text(d) -> str:
    d = np.asarray(d, float)
    i = int(np.argmax(np.abs(d)))
    if abs(abs(d[i]) - 1.0) < 1e-9:
        return ("+" if d[i] > 0 else "−") + "xyz"[i]
    return "(" + " ".join(f"{v:.3f}" for v in d) + ")"


def _turn(ex, axis_tool: np.ndarray, point_tool: np.ndarray, degrees: float) -> None:
    tool = ex.tool_cmd
    R = axis_angle_to_matrix(tool.R @ axis_tool, math.radians(degrees))
    c = tool.apply(point_tool)
    ex.servo(Pose(R @ tool.R, R @ (tool.t - c) + c))


def moment_about(w: np.ndarray, axis: np.ndarray, point: np.ndarray) -> float:
    """The moment of the reading about the axis through ``point`` (tool frame), N·m."""
    m = w[3:] - np.cross(np.asarray(point, float) * 0.001, w[:3])
    return float(np.dot(m, axis))


def cancel_moment(ex, n, axis: np.ndarray, point: np.ndarray, what: str) -> float:
    """Turn about ``axis`` through ``point`` until the moment about it vanishes; the total turn (deg)."""
    step, total, last = TURN_DEG, 0.0, None
    limit = n.moment_limit
    while True:
        m = moment_about(ex.wrench, axis, point)
        if abs(m) <= limit:
            return total
        sign = 1.0 if m > 0 else -1.0
        if last is not None and sign != last:
            step /= 2.0
        if step < MIN_TURN_DEG:
            return total
        last = sign
        _turn(ex, axis, point, sign * step)
        total += sign * step
        if abs(total) > MAX_TURN_DEG:
            raise ex.failure(f"the moment about {_axis_text(axis)} ({m:.3f} N·m) did not vanish within "
                             f"{MAX_TURN_DEG:g}° ({what})")
        remake(ex, n.direction, n.sensor, n.threshold, n.eps, n.dis_max + 2.0, what)


def contact(ex, n) -> None:
    what = n.instr
    for m in n.maintained:  # §4.3.1 compliant moves: break what is kept, lightly
        _translate(ex, m.direction, -BREAK_MM)
    if n.rotation is not None:
        _imposed_rotation(ex, n)
    else:
        travelled = seek(ex, n.direction, n.sensor, n.threshold, n.eps, n.dis_max, what)
        ex.record.detail["travelled_mm"] = round(travelled, 3)
        point = np.asarray(n.rotation_frame, float)
        axes = []
        if n.kind == "line-plane":
            axes = [_IROT[n.irot][1]]
        elif n.kind == "plane-plane":
            k = n.axis if n.axis is not None else int(np.argmax(np.abs(n.direction)))
            axes = [i for i in range(3) if i != k]
        turns = [0.0] * len(axes)
        for _ in range(ROUNDS):  # turning about one axis changes the moment about the other: repeat
            turned = False
            for i, a in enumerate(axes):
                if i > 0 or _:  # §4.3.1: break the contact and make it again between the two axes
                    _translate(ex, n.direction, -BREAK_MM)
                    remake(ex, n.direction, n.sensor, n.threshold, n.eps, n.dis_max + 2.0, what)
                t = cancel_moment(ex, n, np.eye(3)[a], point, what)
                turns[i] += t
                turned = turned or abs(t) > 0
            if not turned or len(axes) < 2:
                break
        if turns:
            ex.record.detail["turns_deg"] = [round(t, 4) for t in turns]
    for m in n.maintained:  # make the kept contacts again
        remake(ex, m.direction, m.sensor, m.threshold, n.eps, 2.0 * BREAK_MM + 2.0, f"{what}, keeping {m.text}")
    ex.record.detail["reading"] = [round(float(v), 3) for v in ex.wrench]


# irot (§4.3.1 ctctdrpl): (translation axis, rotation axis)
_IROT = {1: (0, 1), 2: (0, 2), 3: (1, 0), 4: (1, 2), 5: (2, 0), 6: (2, 1)}


def _imposed_rotation(ex, n) -> None:
    axis = np.asarray(n.rotation, float)
    point = np.asarray(n.rotation_point, float)
    total = 0.0
    limit = math.degrees(n.dis_max)
    while not passed(ex.wrench[n.sensor], n.threshold, n.eps):
        if total >= limit - 1e-9:
            raise ex.failure(f"no contact within {limit:.2f}° of rotation about {_axis_text(axis)} of the tool frame")
        step = min(0.1, limit - total) if limit - total > 1e-9 else 0.1
        _turn(ex, axis, point, step)
        total += step
    ex.record.detail["turned_deg"] = round(total, 4)


def effort(ex, n) -> None:
    """EFFORT (§2.3.3 "impose une certaine pression"): push along ``direction`` until every ``(X > a)``
    holds, X's magnitude above ``a`` — pressing down along the tool's +z reads a negative Fz, and
    ``(Fz > 40)`` asks for 40 N of pressure."""
    travelled = 0.0
    while True:
        values = [(s, float(ex.value(v))) for s, v in n.conditions]
        if all(abs(ex.wrench[s]) > abs(v) for s, v in values):
            ex.record.detail["pushed_mm"] = round(travelled, 3)
            return
        if travelled >= n.dis_max - 1e-9:
            raise ex.failure(f"the force conditions were not met within {n.dis_max:.1f} mm along "
                             f"{_axis_text(n.direction)} of the tool frame")
        _translate(ex, n.direction, STEP_MM)
        travelled += STEP_MM
