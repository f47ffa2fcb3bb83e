"""Where a contact move leaves the mover (thesis §4.2.1, §4.3.2): the static model of REALISER-C.

The model must end where the robot ends. A contact primitive (§4.3.1) translates along its seek
direction (a tool axis, or SUIVANT's direction) until the contact is made, turns the moving feature
about its middle (the rotation frame) to lay it flat, and makes the kept contacts (MAINTENIR) again by
translating along the directions they were made in. With contacts kept, each of these translations
slides on the other contacts' planes (:func:`.geometry.slid_moves`: the seek on the kept planes, each
kept contact's on the others' and the new one's), and the turns are only those the kept contacts allow
(:func:`plane_seen` gives each plane and the rotations it forbids), which the solver's rotation,
holding them, is. So the
mover's motion is a rotation about the rotation frame and a translation in the span of the (slid) seek
direction and the kept contacts' (slid) directions; with SUIVANT's imposed rotation, a rotation about
that axis and the kept contacts' translations.

:func:`reached` is that motion: the rotation of the nearest pose that satisfies the contact, the
kept contacts and the contact situation's other relations (what the solver gives, smallest rotation
first), about the rotation frame, and the translation in the allowed span that makes them hold (a
linear least-squares problem, minimum norm). When no such translation exists the motion the robot
makes cannot satisfy the situation: ``None``, and the caller falls back to the nearest pose, with a
warning. With an approach move (no MAINTENIR, a known pose) the primitive comes back along its seek
direction to where the approach started from, TR1: the nearest pose itself.

:func:`oblique` says when the outcome depends on where the contact is found: when the seek direction
is far enough from the contact's normal (beyond ``OBLIQUE_TAN``) that a fixed side displaced along its
normal by INCERTITUDE moves the mover sideways by more than a tenth of it.

The rest are the primitive's parameters (§4.3.2 step 5), pure functions of the contact relation and
the tool's poses, that :mod:`.lowering.contacts` puts in the IR's Contact node: the principal tool axis
and its sign (:func:`contact_frame`, :func:`principal_seek`), the distance to the contact along the seek
direction (:func:`travel`, for dis-max), SUIVANT's direction snapped onto a tool axis (:func:`snapped`),
the primitive's kind, irot and rotation frame, and the angle of an imposed rotation
(:func:`rotation_angle`).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .geometry import Pose, axis_angle_to_matrix, concat, reject, slid_moves
from .nearest import Rows, quaternion
from .solve import Geo, Motion, Rel, Residual, relation_residual
from .tolerances import REACHED, SAME_DIRECTION, SAME_MM, UNDERFLOW, ZERO

#: the thesis's contact values (§4.3.1 examples, §2.4.2), the IR's and the LM's (lm_dialect) alike
FORCE = 15.0  # N: contact threshold
EPS = 3.0  # N: margin on the threshold
MOMENT = 0.05  # N·m: moments below this are "cancelled" (§2.4.2); 15 N 3 mm off the rotation centre
SNAP_MAX_DEG = 10.0  # a SUIVANT translation this close to a tool axis may be sought along the axis
ANGLE_EPS = ZERO  # rad: a smaller rotation is none
OBLIQUE_TAN = 0.1  # a sideways shift of a tenth of the normal uncertainty: 5.7° off the normal


def _rows(rel: Rel) -> tuple[np.ndarray, np.ndarray]:
    """The relation's position equations, linear in a translation t of the mover (its directions
    already hold): ``J t = r``."""
    a, b = rel.a, rel.b
    kind = rel.type
    # a line or a plane has a direction (the type of the relation says which side is one)
    if kind in ("point-plane", "line-plane", "plane-plane"):
        assert b.direction is not None
        return b.direction[None, :], np.array([float(np.dot(b.direction, b.point - a.point))])
    if kind in ("plane-point", "plane-line"):
        assert a.direction is not None
        return a.direction[None, :], np.array([float(np.dot(a.direction, b.point - a.point))])
    if kind in ("point-point", "frame-frame"):
        return np.eye(3), b.point - a.point
    if kind in ("point-line", "line-line"):
        assert b.direction is not None
        basis = _normal_basis(b.direction)
        return basis, basis @ (b.point - a.point)
    if kind == "line-point":
        assert a.direction is not None
        basis = _normal_basis(a.direction)
        return basis, basis @ (b.point - a.point)
    raise ValueError(f"relation {kind}")  # pragma: no cover - the checker refuses others


def _normal_basis(d: np.ndarray) -> np.ndarray:
    """Two unit vectors orthogonal to ``d`` (rows)."""
    d = d / np.linalg.norm(d)
    u = reject(np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0]), d)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(d, u)])


def reached(rels: list[Rel], R: np.ndarray, centre: np.ndarray, directions,
            within: list[Residual] | None = None) -> Motion | None:
    """The motion ``x ↦ R (x − centre) + centre + t`` with ``t`` in the span of ``directions`` (world,
    after the rotation) that makes every relation hold, the smallest such ``t``; None if none does.
    ``within``: residuals (one per relation) each may keep — relations that hold together only within
    the uncertainty, the solver's compromise between them."""
    rotated = [Rel(r.a.moved(Motion(R, centre, np.zeros(3))), r.b, r.text, r.span) for r in rels]
    rows, rhs = zip(*(_rows(r) for r in rotated))
    J, r = np.vstack(rows), np.concatenate(rhs)
    A = np.stack([np.asarray(d, float) for d in directions], axis=1) if len(directions) else np.zeros((3, 0))
    if A.shape[1]:
        lam, *_ = np.linalg.lstsq(J @ A, r, rcond=None)
        t = A @ lam
    else:
        t = np.zeros(3)
    m = Motion(np.asarray(R, float), np.asarray(centre, float), t)
    scale = REACHED * max(1.0, float(np.linalg.norm(t)))
    for k, rel in enumerate(rels):
        res = relation_residual(rel, m)
        d0, a0 = (within[k].distance, within[k].angle) if within is not None else (0.0, 0.0)
        if res.distance > d0 + scale or res.angle > a0 + REACHED:
            return None
    return m


def oblique(seek_world: np.ndarray, normal_world: np.ndarray) -> bool:
    """Does the contact's outcome depend on where the fixed side really is (module docstring)?"""
    c = abs(float(np.dot(seek_world, normal_world))) / float(np.linalg.norm(seek_world) * np.linalg.norm(normal_world))
    if c <= ZERO:
        return True
    return math.sqrt(max(0.0, 1.0 - c * c)) / c > OBLIQUE_TAN


# -- the primitive's parameters (§4.3.2 step 5), computed from the relation and the tool's poses ---------

def contact_frame(rel: Rel, tool: Pose, base: Pose | None = None) -> tuple[int, float, np.ndarray,
                                                                          tuple[np.ndarray, np.ndarray]]:
    """(principal axis k, sign s, away direction (world), the contact plane (point, normal)) of a
    contact relation seen from the tool pose ``tool``: the mover leaves the contact along ``away``,
    whose principal component in the tool frame is s·e_k (§4.3.2). ``base`` is the tool pose the
    relation's mover side was computed at (default: ``tool``); a mover's normal moves with it."""
    base = tool if base is None else base
    kind = rel.type
    if kind in ("point-plane", "line-plane", "plane-plane"):
        assert rel.b.direction is not None  # a plane
        plane = (rel.b.point, rel.b.direction)
        away = rel.b.direction
        d = tool.R.T @ away
    else:  # plane-point, plane-line: the plane is the mover's, fixed in the tool frame
        assert rel.a.direction is not None
        plane = (rel.a.point, rel.a.direction)
        d = base.R.T @ -rel.a.direction
        away = tool.R @ d
    k = int(np.argmax(np.abs(d)))
    return k, (1.0 if d[k] > 0 else -1.0), away, plane


def plane_seen(rel: Rel, tool: Pose) -> tuple[np.ndarray, tuple]:
    """The contact's plane seen from ``tool`` (tool frame): its unit normal, the way the mover leaves it
    (for a face on a face the mover's face, which is the plane once the contact is made, whatever the
    turns), and the rotations the contact forbids once made (unit vectors): a face on a face turns only
    about its normal (two), an edge on a face, or a face on an edge, about the normal and the edge (one), a
    vertex anywhere (none)."""
    _, _, away, _ = contact_frame(rel, tool)
    n = tool.R.T @ away
    if rel.type == "plane-plane":  # the mover's face, fixed in the tool frame: the plane once made
        assert rel.a.direction is not None  # a plane's
        n = -(tool.R.T @ rel.a.direction)
        n = n / np.linalg.norm(n)
        return n, tuple(_normal_basis(n))
    n = n / np.linalg.norm(n)
    if rel.type in ("line-plane", "plane-line"):
        line = rel.a.direction if rel.type == "line-plane" else rel.b.direction
        assert line is not None  # a line's
        c = np.cross(n, tool.R.T @ line)
        if float(np.linalg.norm(c)) > SAME_DIRECTION:
            return n, (c / np.linalg.norm(c),)
    return n, ()


def seek_direction(seek, kept, normal) -> np.ndarray:
    """The direction a primitive seeks its contact (whose plane is ``normal``, tool frame) along:
    ``seek`` slid on the planes of the contacts ``kept`` (ir.Maintained), :func:`.geometry.slid_moves`."""
    return slid_moves(seek, normal, [m.direction for m in kept], [m.normal for m in kept])[0]


def remake_directions(kept, normal) -> list[np.ndarray]:
    """The directions the contacts ``kept`` are broken and made again along (tool frame), slid on the
    planes of the others and of the contact made (``normal``), :func:`.geometry.slid_moves`."""
    return slid_moves(np.zeros(3), normal, [m.direction for m in kept], [m.normal for m in kept])[1]


def principal_seek(rel: Rel, tool: Pose) -> np.ndarray:
    """The tool axis the contact ``rel`` is sought along, seen from ``tool``: against the away direction."""
    k, s, _, _ = contact_frame(rel, tool)
    return -s * np.eye(3)[k]


def mover_at(rel: Rel, tool0: Pose, start: Pose) -> Geo:
    """The mover's feature of ``rel`` (computed with the tool at ``tool0``) with the tool at ``start``."""
    return rel.a.moved(Motion.from_pose(concat(tool0.inverse(), start), np.zeros(3)))


def travel(rel: Rel, tool0: Pose, start: Pose, seek: np.ndarray) -> float:
    """How far the mover goes along ``seek`` (tool frame) from ``start`` to make the contact ``rel``
    (computed with the tool at ``tool0``): the distance to the plane along that direction."""
    a_start = mover_at(rel, tool0, start)
    seek_world = start.R @ seek
    if rel.type in ("plane-point", "plane-line"):
        p_m, q_f, normal = rel.b.point, a_start.point, a_start.direction
    else:
        p_m, q_f, normal = a_start.point, rel.b.point, rel.b.direction
    assert normal is not None  # the plane's
    dn = float(np.dot(normal, seek_world))
    return abs(float(np.dot(normal, q_f - p_m)) / dn) if abs(dn) > SAME_DIRECTION else 0.0


def snapped(v: np.ndarray, travel: float, inc_mm: float, inc_deg: float) -> np.ndarray:
    """A SUIVANT direction near a tool axis is sought along that axis, by the thesis's own contact
    functions (§4.3.1 take an axis), when that stays within the world's INCERTITUDE (``inc_mm``,
    ``inc_deg``): the angle is within its angle, or (up to ``SNAP_MAX_DEG``) the contact is met within
    its distance of where the direction leads, ``travel`` mm away."""
    k = int(np.argmax(np.abs(v)))
    angle = math.acos(min(1.0, abs(float(v[k]))))
    if angle < ANGLE_EPS:
        return v
    near = angle <= math.radians(inc_deg) + ZERO or \
        (angle <= math.radians(SNAP_MAX_DEG) and travel * math.sin(angle) <= inc_mm + SAME_MM)
    return np.sign(v[k]) * np.eye(3)[k] if near else v


#: the primitive's kind (§4.3.2 step 2) for each relation type: the mover's plane on a point or a line
#: is sought as the point (line) on the plane
PRIMITIVE_KIND = {"point-plane": "point-plane", "line-plane": "line-plane", "plane-plane": "plane-plane",
                  "plane-point": "point-plane", "plane-line": "line-plane"}


def irot(rel: Rel, a_start: Geo, start: Pose, k_axis: int) -> int | None:
    """The turn of a line-plane primitive (§4.3.1's irot): which rotation lays the line flat, from the
    line's principal tool axis and the seek axis ``k_axis``; None for the other kinds."""
    if PRIMITIVE_KIND[rel.type] != "line-plane":
        return None
    line = a_start.direction if rel.type == "line-plane" else rel.b.direction
    j = int(np.argmax(np.abs(start.R.T @ line)))
    return {0: 1 if j == 2 else 2, 1: 3 if j == 2 else 4, 2: 5 if j == 1 else 6}[k_axis]


def rotation_frame(rel: Rel, a_start: Geo, start: Pose) -> np.ndarray:
    """Where the turns cancel the moment (tool frame, §4.3.1): the middle of the moving feature (a real
    face's centroid, an edge's midpoint), where the contact's pressure centres once it is made; a
    virtual feature has no middle: the tool frame's projection onto it. The origin for a point."""
    origin = start.t
    if rel.type in ("plane-plane", "plane-point", "plane-line"):
        pp = a_start.point
        nn = a_start.direction
        assert nn is not None  # a plane's normal
        if a_start.polygon is not None:
            return start.inverse().apply(np.mean(a_start.polygon, axis=0))
        return start.inverse().apply(origin - float(np.dot(origin - pp, nn)) * nn)
    if rel.type == "line-plane":
        if a_start.segment is not None:
            return start.inverse().apply(np.mean(a_start.segment, axis=0))
        assert a_start.direction is not None  # a line's
        along = float(np.dot(origin - a_start.point, a_start.direction))
        return start.inverse().apply(a_start.point + along * a_start.direction)
    return np.zeros(3)


def rotation_angle(rel: Rel, tool0: Pose, start: Pose, axis_tool, point_tool) -> float:
    """The signed angle (radians, within ±90°) about an imposed axis (SUIVANT's rotation, tool frame),
    from ``start``, that makes the contact; the smallest one when several do.

    In closed form: turned by θ about a fixed axis, every row of the relation (compiler/nearest.py)
    is affine in (sin θ, cos θ), g(θ) = A₀ + sin θ A₁ + cos θ A₂ (three evaluations give A₀, A₁, A₂),
    so |g|² is a trigonometric polynomial of degree 2 whose stationary points are the roots of a
    quartic in e^{iθ}; they, 0 and ±90° are the candidates, the relation's residual picks one."""
    axis_w, point_w = start.R @ axis_tool, start.apply(point_tool)
    moved = replace(rel, a=mover_at(rel, tool0, start))
    rows = Rows([moved])
    arm = np.array(rows.c) - point_w

    def g(theta: float) -> np.ndarray:  # the rows turned by θ about the axis (v: the centre's motion)
        R = axis_angle_to_matrix(axis_w, theta)
        return rows.eval(quaternion(R), tuple(R @ arm - arm))[0][:, 6]

    def err(theta: float) -> float:
        r = relation_residual(moved, Motion(axis_angle_to_matrix(axis_w, theta), point_w, np.zeros(3)))
        return r.distance + r.angle * 100.0

    g0, g1, g2 = g(0.0), g(math.pi / 2), g(math.pi)
    A0, A2 = (g0 + g2) / 2.0, (g0 - g2) / 2.0
    A1 = g1 - A0
    # |g|² = k + p1 sin θ + p2 cos θ + p3 cos 2θ + p4 sin 2θ
    p1, p2 = 2.0 * float(A0 @ A1), 2.0 * float(A0 @ A2)
    p3, p4 = (float(A2 @ A2) - float(A1 @ A1)) / 2.0, float(A1 @ A2)
    candidates = [0.0, -math.pi / 2, math.pi / 2]
    coefficients = [p4 + 1j * p3, (p1 + 1j * p2) / 2.0, 0.0, (p1 - 1j * p2) / 2.0, p4 - 1j * p3]
    if max(abs(p1), abs(p2), abs(p3), abs(p4)) > UNDERFLOW:
        for z in np.roots(coefficients):
            theta = math.atan2(z.imag, z.real)
            for _ in range(3):  # Newton on the derivative, to the last digits
                s1, c1, s2, c2 = math.sin(theta), math.cos(theta), math.sin(2 * theta), math.cos(2 * theta)
                d1 = p1 * c1 - p2 * s1 - 2.0 * p3 * s2 + 2.0 * p4 * c2
                d2 = -p1 * s1 - p2 * c1 - 4.0 * p3 * c2 - 4.0 * p4 * s2
                if d2 == 0.0:
                    break
                theta -= d1 / d2
            theta = math.remainder(theta, 2.0 * math.pi)
            if abs(theta) <= math.pi / 2:
                candidates.append(theta)
    scored = [(err(t), abs(t), t) for t in candidates]
    best = min(e for e, _, _ in scored)
    return min((a, t) for e, a, t in scored if e <= best + SAME_MM)[1]
