"""The contact primitives of thesis §4.3.1 on the simulated wrist sensor.

Both programs call them with a :class:`ContactSpec`: the IR executor from a ``Contact`` node, the LM
interpreter from the arguments of ``fcorf``, ``drteplIJ``, ``contactK``, ``ctcptpl``, ``ctctdrpl``,
``ctctplpl`` and the added ``fcorfv``, ``drteplv``, ``contactv``, ``fcorr`` (docs/lm.md). All vectors are in
the tool frame (where the sensor reads); every step is a servo step of the controller (command,
``SETTLE`` physics steps, read). A contact is *made* when the watched reading passes the signed threshold
plus the margin: ``S = seuil + eps`` for a positive threshold, ``seuil − eps`` for a negative one, and
the reading has the threshold's sign with ``|F| ≥ |S|`` (§4.3.1 CORF; the sign test is ours: a reading
of the other sign is not the contact sought).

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
  the new contact is made, then each is made again along its direction. Given the contacts' planes (the
  IR's ``normal`` and ``locked``, LM's ``plans``), the seek slides on the kept planes, each kept contact
  is broken and made again sliding on the others' and the new contact's (geometry.slid_moves, which the
  model follows too), and the turns leave out the rotations the kept contacts forbid (:func:`turn_axes`).
- every turn is followed by breaking the contact (``BREAK_MM``) and making it again: a simulated face
  pressed while it turns keeps the contact points it had (docs/runtime.md).

A primitive that cannot make its contact raises :class:`~.controller.ContactFailure` (through
``ctl.contact_failure``): the IR stops there, the LM functions return 0 (``iret``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from lmobj.compiler.geometry import Pose, axis_angle_to_matrix, slid_moves
from lmobj.compiler.tolerances import SAME_ANGLE, SAME_DIRECTION, SAME_MM

from .controller import passed

STEP_MM = 0.1  # §4.3.1 CORF: depl := 0.1
TURN_DEG = 1.0  # §4.3.1: "rotation autour de axe de 1 degré"
MIN_TURN_DEG = 0.03
MAX_TURN_DEG = 12.0  # a line-plane or plane-plane correction beyond this is a failure
BREAK_MM = 0.4
FREE_AXIS = 0.3  # a turn axis is kept when this much of it is free of the kept contacts' rotations
ROUNDS = 3  # passes over the two axes of a plane-plane contact
BACK_OFF = 2.5  # re-making a contact first backs off while the reading exceeds this many thresholds
ROTATION_STEP_DEG = 0.1  # an imposed rotation's steps

# irot (§4.3.1 ctctdrpl): (translation axis, rotation axis)
IROT = {1: (0, 1), 2: (0, 2), 3: (1, 0), 4: (1, 2), 5: (2, 0), 6: (2, 1)}


@dataclass(frozen=True, eq=False)
class Kept:
    """A contact kept during a compliant move (§4.3.1's tabcapt, tabseuil, tabvap)."""

    sensor: int
    threshold: float
    direction: np.ndarray  # the direction the contact was made in (tool frame)
    text: str = ""
    normal: np.ndarray | None = None  # its plane (tool frame, away): the other motions slide on it


@dataclass(frozen=True, eq=False)
class ContactSpec:
    """What a contact function does: seek along ``direction`` watching ``sensor`` (signed ``threshold``,
    margin ``eps``) for at most ``dis_max`` mm; then turn about each of ``turn_axes`` (tool axes 0 x,
    1 y, 2 z) through ``rotation_frame`` until the moment about it is below ``moment_limit``. With
    ``rotation`` (axis, point) the contact is sought by turning about that axis instead, at most
    ``dis_max`` radians. ``kept``: the contacts to keep."""

    direction: np.ndarray
    sensor: int
    threshold: float
    eps: float
    dis_max: float
    turn_axes: tuple = ()
    rotation_frame: np.ndarray = field(default_factory=lambda: np.zeros(3))
    moment_limit: float = 0.05
    rotation: tuple | None = None
    kept: tuple = ()
    what: str = ""
    normal: np.ndarray | None = None  # the contact's plane (tool frame, away): the kept ones slide on it
    locked: tuple = ()  # the rotations the kept contacts forbid (tool frame, unit): the turns leave them out


def _translate(ctl, d_tool: np.ndarray, dist: float) -> None:
    tool = ctl.tool_cmd
    ctl.servo(Pose(tool.R, tool.t + tool.R @ (np.asarray(d_tool, float) * dist)))


def seek(ctl, direction, sensor: int, threshold: float, eps: float, dis_max: float, what: str) -> float:
    """fcorf: translate along ``direction`` until the contact is made; the distance travelled."""
    travelled = 0.0
    w = ctl.wrench
    while not passed(w[sensor], threshold, eps):
        if travelled >= dis_max - SAME_MM:
            raise ctl.contact_failure(f"no contact within dis-max {dis_max:.1f} mm along {_axis_text(direction)} of the tool "
                              f"frame ({what}: {'FxFyFzMxMyMz'[2 * sensor:2 * sensor + 2]} read {w[sensor]:.1f}, "
                              f"threshold {threshold:g} ± {eps:g})")
        _translate(ctl, direction, STEP_MM)
        travelled += STEP_MM
        w = ctl.wrench
    return travelled


def remake(ctl, direction, sensor: int, threshold: float, eps: float, dis_max: float, what: str) -> None:
    """Re-make a contact: back off while pressing too hard, then seek it again."""
    backed = 0.0
    while abs(ctl.wrench[sensor]) > BACK_OFF * abs(threshold) and backed < dis_max:
        _translate(ctl, direction, -STEP_MM)
        backed += STEP_MM
    seek(ctl, direction, sensor, threshold, eps, dis_max + backed, what)


def _axis_text(d) -> str:
    d = np.asarray(d, float)
    i = int(np.argmax(np.abs(d)))
    if abs(abs(d[i]) - 1.0) < SAME_DIRECTION:
        return ("+" if d[i] > 0 else "−") + "xyz"[i]
    return "(" + " ".join(f"{v:.3f}" for v in d) + ")"


def _turn(ctl, axis_tool: np.ndarray, point_tool: np.ndarray, degrees: float) -> None:
    tool = ctl.tool_cmd
    R = axis_angle_to_matrix(tool.R @ axis_tool, math.radians(degrees))
    c = tool.apply(point_tool)
    ctl.servo(Pose(R @ tool.R, R @ (tool.t - c) + c))


def moment_about(w: np.ndarray, axis: np.ndarray, point: np.ndarray) -> float:
    """The moment of the reading about the axis through ``point`` (tool frame), N·m."""
    m = w[3:] - np.cross(np.asarray(point, float) / 1000.0, w[:3])
    return float(np.dot(m, axis))


def cancel_moment(ctl, spec: ContactSpec, axis: np.ndarray, point: np.ndarray) -> float:
    """Turn about ``axis`` through ``point`` until the moment about it vanishes; the total turn (deg)."""
    step, total, last = TURN_DEG, 0.0, None
    while True:
        m = moment_about(ctl.wrench, axis, point)
        if abs(m) <= spec.moment_limit:
            return total
        sign = 1.0 if m > 0 else -1.0
        if last is not None and sign != last:
            step /= 2.0
        if step < MIN_TURN_DEG:
            return total
        last = sign
        _turn(ctl, axis, point, sign * step)
        total += sign * step
        if abs(total) > MAX_TURN_DEG:
            raise ctl.contact_failure(f"the moment about {_axis_text(axis)} ({m:.3f} N·m) did not vanish within "
                              f"{MAX_TURN_DEG:g}° ({spec.what})")
        # a fresh contact after each turn (broken lightly, then made again): the simulated face pressed
        # while it turned keeps reading the moment of the edge it first met (docs/runtime.md)
        _translate(ctl, spec.direction, -BREAK_MM)
        remake(ctl, spec.direction, spec.sensor, spec.threshold, spec.eps, spec.dis_max + 2.0, spec.what)


def turn_axes(axes, locked) -> list[np.ndarray]:
    """The axes (tool frame, unit) a primitive turns about: the tool ``axes`` less the ``locked``
    rotations (the kept contacts': a face kept on a face turns only about its normal), each what is left
    of an axis once the locked and the earlier axes are taken out, if enough of it is left."""
    locked = np.array([np.asarray(v, float) for v in locked]).reshape(-1, 3)
    out: list[np.ndarray] = []
    if len(locked):  # an orthonormal basis of the forbidden rotations
        _, sv, vt = np.linalg.svd(locked)
        out_of = list(vt[:int(np.sum(sv > SAME_DIRECTION))])
    else:
        out_of = []
    for a in axes:
        v = np.eye(3)[a]
        for u in out_of + out:
            v = v - u * float(u @ v)
        if float(np.linalg.norm(v)) > FREE_AXIS:
            out.append(v / np.linalg.norm(v))
    return out


def contact(ctl, spec: ContactSpec) -> dict:
    """Run one contact function; what it measured (travel, turns, the last reading)."""
    what = spec.what
    detail: dict = {}
    # the kept contacts' planes: the seek slides on them, each kept contact is broken and made again
    # sliding on the others' (lmobj.compiler.contact), and the turns keep them
    sought, again = slid_moves(spec.direction, spec.normal, [m.direction for m in spec.kept],
                               [m.normal for m in spec.kept])
    spec = replace(spec, direction=sought)
    for d in again:  # §4.3.1 compliant moves: break what is kept, lightly
        _translate(ctl, d, -BREAK_MM)
    if spec.rotation is not None:
        detail["turned_deg"] = _imposed_rotation(ctl, spec)
    else:
        travelled = seek(ctl, spec.direction, spec.sensor, spec.threshold, spec.eps, spec.dis_max, what)
        detail["travelled_mm"] = round(travelled, 3)
        point = np.asarray(spec.rotation_frame, float)
        axes = turn_axes(spec.turn_axes, spec.locked)
        turns = [0.0] * len(axes)
        for r in range(ROUNDS):  # turning about one axis changes the moment about the other: repeat
            turned = False
            for i, a in enumerate(axes):
                if i > 0 or r:  # §4.3.1: break the contact and make it again between the two axes, and
                    # between rounds (a fresh contact: a face pressed while it turned reads a moment it no
                    # longer has)
                    _translate(ctl, spec.direction, -BREAK_MM)
                    remake(ctl, spec.direction, spec.sensor, spec.threshold, spec.eps, spec.dis_max + 2.0, what)
                t = cancel_moment(ctl, spec, a, point)
                turns[i] += t
                turned = turned or abs(t) > 0
            if not turned or (len(axes) < 2 and not spec.kept):
                break
        if turns:
            detail["turns_deg"] = [round(t, 4) for t in turns]
    for m, d in zip(spec.kept, again):  # make the kept contacts again
        remake(ctl, d, m.sensor, m.threshold, spec.eps, 2.0 * BREAK_MM + 2.0,
               f"{what}, keeping {m.text}" if m.text else what)
    detail["reading"] = [round(float(v), 3) for v in ctl.wrench]
    return detail


def _imposed_rotation(ctl, spec: ContactSpec) -> float:
    assert spec.rotation is not None  # the caller's condition
    axis, point = (np.asarray(v, float) for v in spec.rotation)
    total = 0.0
    limit = math.degrees(spec.dis_max)
    while not passed(ctl.wrench[spec.sensor], spec.threshold, spec.eps):
        if total >= limit - SAME_ANGLE:
            raise ctl.contact_failure(f"no contact within {limit:.2f}° of rotation about {_axis_text(axis)} of the tool frame")
        step = min(ROTATION_STEP_DEG, limit - total) if limit - total > SAME_ANGLE else ROTATION_STEP_DEG
        _turn(ctl, axis, point, step)
        total += step
    return round(total, 4)


def break_contact(ctl, direction, distance: float, kept, eps: float, what: str) -> None:
    """SUPPRIMER-C (``sprctct``): move away along ``direction`` by ``distance`` at fine speed; the contacts
    to keep are then made again (§4.3.1)."""
    from .controller import FINE_MOVE_MM

    tool = ctl.tool_cmd
    d = tool.R @ np.asarray(direction, float) * distance
    ctl.fine_path(Pose(tool.R, tool.t + d), step_mm=FINE_MOVE_MM)
    for m in kept:
        remake(ctl, m.direction, m.sensor, m.threshold, eps, distance + 2.0,
               f"{what}, keeping {m.text}" if m.text else what)


def effort(ctl, direction, conditions, dis_max: float) -> dict:
    """EFFORT (§2.3.3 "impose une certaine pression"): push along ``direction`` until every
    ``(sensor, value)`` holds, the reading's magnitude above ``value`` — pressing down along the tool's +z
    reads a negative Fz, and ``(Fz > 40)`` asks for 40 N of pressure. The values are evaluated before the
    push (LM's ``tabseuil``)."""
    travelled = 0.0
    while True:
        if all(abs(ctl.wrench[s]) > abs(v) for s, v in conditions):
            return {"pushed_mm": round(travelled, 3)}
        if travelled >= dis_max - SAME_MM:
            raise ctl.contact_failure(f"the force conditions were not met within {dis_max:.1f} mm along "
                              f"{_axis_text(direction)} of the tool frame")
        _translate(ctl, direction, STEP_MM)
        travelled += STEP_MM
