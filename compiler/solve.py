"""The solve pass: a geometric situation -> the rigid motion of its mover (docs/solver.md, thesis chapter 3).

``solve(relations, method="auto") -> Solution``. Each relation is a :class:`Rel` whose ``a`` is an
entity of the mover and ``b`` one of the rest of the world, in world coordinates at the start (the
thesis's "relations réorganisées", §3.5). The motion is ``x ↦ R (x − C) + C + t``.

Methods (``--solver``):

* ``isolated`` — the rule for one relation (thesis §3.5 with §4.4's rotation centres, docs/solver.md): the
  smallest rotation that satisfies the relation's direction part, about the point of the mover's
  feature nearest the point or line the thesis rotates about (clamped to the feature's extent when it
  is real), then the smallest translation. With several relations it solves them one after another
  without constraints (the thesis's reason for §3.6).
* ``sequential`` — thesis §3.6: relation by relation, the later translations projected in the
  directions the earlier relations allow, the rotations checked against what they allow, with the
  combination tables of §3.6.3. It fails where the thesis's method fails (Figure 3.4).
* ``global`` — any situation that has a solution: among its solutions, the nearest one — the smallest
  rotation, then the smallest motion of the mover's features (thesis §3.5.1, rules 2 and 1; a pure
  translation whenever one exists) — as one constrained problem (:mod:`.nearest`).
* ``exact`` — what the thesis asked of LM-GEO (§3.4): the same, when the situation fixes the pose; fails
  on under-constrained situations.
* ``auto`` (default) — ``isolated`` for one relation; otherwise ``global``, reported as ``exact`` when
  the situation fixes the pose (the thesis's §3.7 strategy, with the nearest solution behind it).

Every solution reports its method, each relation's residual (mm and rad), the degrees of freedom left
(6 − rank of the relations' Jacobian) and warnings. A relation holds within ``ACCEPT_MM`` and
``ACCEPT_RAD`` (coordinates as people write them, docs/solver.md "Tolerances"); the solver's own steps
reach ``TOL``. No NaN leaves this module: degenerate inputs (parallel, antiparallel, coincident) take
documented deterministic branches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .geometry import (Pose, clamp_to_segment, common_perpendicular_feet, cross3,
                       line_plane_intersection, matrix_to_quaternion, nearest_point_of_disk_to_line,
                       nearest_point_to_line_in_plane, normalize, perpendicular, plane_plane_line, project_on_line,
                       reject, rotation_between)
from .nearest import Rows, nearest, quaternion
from .tolerances import ACCEPT_MM, ACCEPT_RAD, NO_AXIS, SAME_DIRECTION, SAME_MM
from .tolerances import PARALLEL_SIN as PARALLEL, SOLVER_EXACT as TOL  # the short names the formulas use

METHODS = ("auto", "isolated", "sequential", "exact", "global")


# == entities and relations ========================================================================

@dataclass(frozen=True, eq=False)
class Geo:
    """An entity of a situation, in world coordinates (mm)."""

    name: str
    kind: str  # point | line | axis | plane | frame
    real: bool
    side: str  # mover | fixed
    point: np.ndarray  # a point of the carrier (a frame's origin)
    direction: np.ndarray | None = None  # unit: the direction of a line or axis, the normal of a plane
    segment: np.ndarray | None = None  # (2, 3): an edge's end points
    polygon: np.ndarray | None = None  # (k, 3): a face's polygon
    disk_radius: float | None = None  # a circular face, centred on ``point``
    rotation: np.ndarray | None = None  # a frame's axes (frame2world rotation)

    @property
    def shape(self) -> str:
        return "line" if self.kind == "axis" else self.kind

    def moved(self, m: Motion) -> Geo:
        # the constructor, not dataclasses.replace (which costs as much as moving the point)
        return Geo(self.name, self.kind, self.real, self.side, m.apply(self.point),
                   None if self.direction is None else m.R @ self.direction,
                   None if self.segment is None else m.apply(self.segment),
                   None if self.polygon is None else m.apply(self.polygon),
                   self.disk_radius,
                   None if self.rotation is None else m.R @ self.rotation)

    def to_json(self) -> dict:
        out = {"name": self.name, "kind": self.kind, "real": self.real, "side": self.side,
               "point": _list(self.point)}
        if self.direction is not None:
            out["normal" if self.kind == "plane" else "direction"] = _list(self.direction)
        if self.segment is not None:
            out["segment"] = [_list(p) for p in self.segment]
        if self.polygon is not None:
            out["polygon"] = [_list(p) for p in self.polygon]
        if self.disk_radius is not None:
            out["disk"] = {"centre": _list(self.point), "radius": self.disk_radius}
        if self.rotation is not None:
            out["rotation"] = [_list(r) for r in self.rotation]
            out["quaternion"] = _list(matrix_to_quaternion(self.rotation))
        return out


@dataclass(frozen=True, eq=False)
class Rel:
    """``(a SUR b)`` with ``a`` on the mover and ``b`` fixed; ``text`` is the relation as written."""

    a: Geo
    b: Geo
    text: str = ""
    span: object = None

    @cached_property
    def type(self) -> str:  # cached: the solver asks it of every relation several times a solve
        return f"{self.a.shape}-{self.b.shape}"

    @property
    def oriented(self) -> bool:
        """AXE on AXE keeps the sense of both axes (docs/solver.md)."""
        return self.a.kind == "axis" and self.b.kind == "axis"

    @property
    def faces(self) -> bool:
        """Two real faces touch from outside: their outward normals become opposite (docs/solver.md)."""
        return self.a.kind == "plane" and self.b.kind == "plane" and self.a.real and self.b.real


# == motions =======================================================================================

@dataclass(frozen=True, eq=False)
class Motion:
    """``x ↦ R (x − C) + C + t`` in world coordinates (mm)."""

    R: np.ndarray
    C: np.ndarray
    t: np.ndarray

    @staticmethod
    def identity(centre=None) -> Motion:
        return Motion(np.eye(3), np.zeros(3) if centre is None else np.asarray(centre, float), np.zeros(3))

    def apply(self, x):
        return (np.asarray(x) - self.C) @ self.R.T + self.C + self.t

    @cached_property
    def lists(self) -> tuple[list, list, list]:
        """R, C and t as nested lists of floats, once: the residuals of every relation read them."""
        return self.R.tolist(), self.C.tolist(), self.t.tolist()

    def pose(self) -> Pose:
        """The same motion as a ``Pose`` (x ↦ R x + p)."""
        return Pose(self.R, self.C - self.R @ self.C + self.t)

    def then(self, other: Motion) -> Motion:
        """First ``self``, then ``other``; centred on ``self``'s centre."""
        R = other.R @ self.R
        p = other.apply(self.pose().t)  # where the origin goes
        return Motion.from_pose(Pose(R, p), self.C)

    def inverse(self) -> Motion:
        """``x ↦ Rᵀ (x − C − t) + C``, written with the same centre ``C``."""
        return Motion(self.R.T, self.C, -self.R.T @ self.t)

    @staticmethod
    def from_pose(pose: Pose, centre) -> Motion:
        centre = np.asarray(centre, float)
        return Motion(pose.R, centre, pose.apply(centre) - centre)

    def axis_angle(self) -> tuple[np.ndarray, float]:
        """Unit axis and angle in [0, π] of R (a deterministic axis when the angle is 0)."""
        q = matrix_to_quaternion(self.R)
        s = float(np.linalg.norm(q[1:]))
        angle = 2.0 * float(np.arctan2(s, q[0]))
        if s < NO_AXIS:
            return np.array([0.0, 0.0, 1.0]), 0.0
        return q[1:] / s, angle

    @property
    def angle(self) -> float:
        return self.axis_angle()[1]


def _list(v) -> list:
    return [float(x) for x in np.asarray(v).ravel()]


# == residuals =====================================================================================

@dataclass(frozen=True)
class Residual:
    """How far a relation is from holding: a distance (mm) and an angle (rad)."""

    relation: str
    distance: float
    angle: float

    @property
    def ok(self) -> bool:
        return self.distance <= ACCEPT_MM and self.angle <= ACCEPT_RAD

    @property
    def exact(self) -> bool:
        return self.distance <= TOL and self.angle <= TOL


def _angle(u, v) -> float:
    """The angle in [0, π] between two unit 3-vectors, accurate near 0 and π (atan2 of |u × v| and u·v)."""
    cx, cy, cz = u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), u[0] * v[0] + u[1] * v[1] + u[2] * v[2])


def _norm(x, y, z) -> float:
    return math.sqrt(x * x + y * y + z * z)


def _reject_norm(w, d) -> float:
    """|w − (w·d) d| for unit d."""
    s = w[0] * d[0] + w[1] * d[1] + w[2] * d[2]
    return _norm(w[0] - s * d[0], w[1] - s * d[1], w[2] - s * d[2])


def relation_residual(rel: Rel, m: Motion | None = None) -> Residual:
    """The residual of ``rel`` once the mover has moved by ``m`` (docs/solver.md: distances between point and
    carrier, angles between directions; unoriented except AXE–AXE and real faces)."""
    a, b = rel.a, rel.b
    p = a.point.tolist()
    d = None if a.direction is None else a.direction.tolist()
    if m is not None:  # move the mover's point and direction: R (x − C) + C + t, R d
        (R0, R1, R2), C, t = m.lists
        x0, x1, x2 = p[0] - C[0], p[1] - C[1], p[2] - C[2]
        p = [R0[0] * x0 + R0[1] * x1 + R0[2] * x2 + C[0] + t[0], R1[0] * x0 + R1[1] * x1 + R1[2] * x2 + C[1] + t[1],
             R2[0] * x0 + R2[1] * x1 + R2[2] * x2 + C[2] + t[2]]
        if d is not None:
            d = [R0[0] * d[0] + R0[1] * d[1] + R0[2] * d[2], R1[0] * d[0] + R1[1] * d[1] + R1[2] * d[2],
                 R2[0] * d[0] + R2[1] * d[1] + R2[2] * d[2]]
    q = b.point.tolist()
    e = None if b.direction is None else b.direction.tolist()
    w = (p[0] - q[0], p[1] - q[1], p[2] - q[2])  # from the fixed point to the mover's
    kind = rel.type
    dist = ang = 0.0
    # a line, an axis or a plane has a direction (d on the mover's side, e on the fixed side), a frame
    # its rotation
    if kind == "point-point":
        dist = _norm(*w)
    elif kind == "point-line":
        dist = _reject_norm(w, e)
    elif kind == "point-plane":
        assert e is not None
        dist = abs(w[0] * e[0] + w[1] * e[1] + w[2] * e[2])
    elif kind == "line-point":
        dist = _reject_norm(w, d)
    elif kind == "line-line":
        ang = _angle(d, e)
        if not rel.oriented:
            ang = min(ang, math.pi - ang)
        dist = _reject_norm(w, e)
    elif kind == "line-plane":
        assert e is not None
        ang = abs(math.pi / 2 - _angle(d, e))
        dist = abs(w[0] * e[0] + w[1] * e[1] + w[2] * e[2])
    elif kind == "plane-point":
        assert d is not None
        dist = abs(w[0] * d[0] + w[1] * d[1] + w[2] * d[2])
    elif kind == "plane-line":
        assert d is not None
        ang = abs(math.pi / 2 - _angle(d, e))
        dist = abs(w[0] * d[0] + w[1] * d[1] + w[2] * d[2])
    elif kind == "plane-plane":
        assert e is not None
        ang = _angle(d, e)
        ang = math.pi - ang if rel.faces else min(ang, math.pi - ang)
        dist = abs(w[0] * e[0] + w[1] * e[1] + w[2] * e[2])
    elif kind == "frame-frame":
        assert a.rotation is not None and b.rotation is not None
        dist = _norm(*w)
        Ra = a.rotation if m is None else m.R @ a.rotation
        ang = Motion(b.rotation.T @ Ra, np.zeros(3), np.zeros(3)).angle
    else:  # pragma: no cover - the checker refuses other combinations
        raise ValueError(f"relation {kind}")
    return Residual(rel.text, dist, ang)


# == one relation (isolated, docs/solver.md) ===========================================================

@dataclass
class Single:
    """The isolated solution of one relation, with what the thesis's sequential method needs."""

    motion: Motion
    rotation_axis: np.ndarray | None  # None: no rotation
    warnings: list[str] = field(default_factory=list)


def _translate(p: np.ndarray, b: Geo, kind: str) -> np.ndarray:
    """The smallest translation that makes a relation whose directions already agree hold (``p``: the
    mover's point, all of the mover it needs)."""
    if kind == "point-point":
        return b.point - p
    assert b.direction is not None  # a line or a plane
    if kind in ("point-line", "line-line"):
        return reject(b.point - p, b.direction)
    if kind in ("point-plane", "line-plane", "plane-plane"):
        return float(np.dot(b.point - p, b.direction)) * b.direction
    raise AssertionError(kind)  # pragma: no cover


def _line_centre(a: Geo, x: np.ndarray) -> np.ndarray:
    """The point of the mover's line nearest ``x`` (a point of that line): ``x`` for a virtual line,
    clamped to the segment for an edge (§4.4)."""
    return clamp_to_segment(x, a.segment[0], a.segment[1]) if a.real and a.segment is not None else x


def _nearest_feet(p1, v1, p2, v2) -> np.ndarray:
    """The foot on line 1 of the common perpendicular of two lines; for lines parallel to within
    rounding (a turn too small for the feet to be computed), ``p1``: any point of line 1 will do."""
    feet = common_perpendicular_feet(p1, v1, p2, v2)
    return p1 if feet is None else feet[0]


def solve_one(rel: Rel) -> Single:
    """One relation (docs/solver.md). The symmetric relations (line–point, plane–point, plane–line) are solved
    as if the fixed entity moved, and that motion is inverted (thesis §3.5)."""
    kind = rel.type
    if kind in ("line-point", "plane-point", "plane-line"):
        mirrored = solve_one(Rel(replace(rel.b, side="mover"), replace(rel.a, side="fixed"), rel.text, rel.span))
        return Single(mirrored.motion.inverse(), mirrored.rotation_axis, mirrored.warnings)
    a, b = rel.a, rel.b

    def translation_only(warnings=()) -> Single:  # no turn needed: the smallest translation (step 3)
        return Single(Motion(np.eye(3), a.point, _translate(a.point, b, kind)), None, list(warnings))

    if kind in ("point-point", "point-line", "point-plane"):
        return translation_only()
    if kind == "frame-frame":
        assert a.rotation is not None and b.rotation is not None
        m = Motion(b.rotation @ a.rotation.T, a.point, b.point - a.point)
        axis, angle = m.axis_angle()
        return Single(m, axis if angle > 0 else None)
    warnings: list[str] = []

    def onto(v_from, v_to, half_turn: str, centre_of):
        """(R, axis, centre) turning ``v_from`` onto ``v_to``; None when no turn is needed. A half turn
        is about an axis chosen deterministically, centred on the mover's point, with a warning."""
        R, axis, angle = rotation_between(v_from, v_to)
        if angle == 0.0:
            return None
        if angle == np.pi:
            warnings.append(f"{rel.text}: {half_turn}")
            return R, axis, a.point
        return R, axis, centre_of()

    # the mover's and the fixed entity's are lines or planes here: they have a direction
    assert a.direction is not None and b.direction is not None
    if kind == "line-line":
        v1, v2 = a.direction, b.direction
        turn = onto(v1, v2 if rel.oriented or np.dot(v1, v2) >= 0 else -v2,
                    "the axes point in opposite directions; turned half a turn about an axis chosen "
                    "deterministically",
                    lambda: _line_centre(a, _nearest_feet(a.point, v1, b.point, v2)))
        if turn is None:
            return translation_only()
        R, axis, centre = turn
    elif kind == "line-plane":
        v1, n = a.direction, b.direction
        s = float(np.dot(v1, n))
        inplane = v1 - s * n
        if np.linalg.norm(inplane) <= PARALLEL:
            target = perpendicular(n)
            warnings.append(f"{rel.text}: the line is normal to the plane; turned a quarter turn towards a "
                            f"direction chosen deterministically")
        else:
            target = normalize(inplane)
        R, axis, angle = rotation_between(v1, target)
        if angle == 0.0 or abs(s) <= PARALLEL:
            return translation_only(warnings)
        x = line_plane_intersection(a.point, v1, b.point, n)
        assert x is not None  # |v1 · n| > PARALLEL: returned above otherwise
        centre = _line_centre(a, x)
    elif kind == "plane-plane":
        n1, n2 = a.direction, b.direction

        def plane_centre():
            line = plane_plane_line(a.point, n1, b.point, n2)
            if line is None:  # parallel to within rounding: a turn about the mover's own point
                return a.point
            lp, ld = line
            if a.real and a.polygon is not None:
                return nearest_point_to_line_in_plane(a.polygon, lp, ld, n1, a.point)
            if a.real and a.disk_radius is not None:
                return nearest_point_of_disk_to_line(a.point, a.disk_radius, lp, ld, n1)
            return project_on_line(a.point, lp, ld)  # a virtual plane, or a face without extent

        turn = onto(n1, -n2 if rel.faces or np.dot(n1, n2) < 0 else n2,
                    "the faces look the same way; the mover is turned over (half a turn about an axis "
                    "chosen deterministically, thesis Figure 2.4)", plane_centre)
        if turn is None:
            return translation_only()
        R, axis, centre = turn
    else:  # pragma: no cover - the checker refuses other combinations
        raise ValueError(kind)
    turned = Motion(R, centre, np.zeros(3))
    t = _translate(turned.apply(a.point), b, kind)  # only the point: moving the polygon too was wasted
    return Single(Motion(R, centre, t), axis, warnings)


# == solutions =====================================================================================

@dataclass
class Solution:
    motion: Motion
    method: str
    residuals: list[Residual]
    dof_left: int
    warnings: list[str] = field(default_factory=list)
    failure: str | None = None  # why the method found no solution (its motion is then its best try)

    @property
    def ok(self) -> bool:
        return self.failure is None and all(r.ok for r in self.residuals)


def _finish(rels: list[Rel], m: Motion, method: str, warnings: list[str], failure: str | None = None,
            dof: int | None = None) -> Solution:
    residuals = [relation_residual(r, m) for r in rels]
    if failure is None and not all(r.ok for r in residuals):
        bad = [r for r in residuals if not r.ok]
        failure = "; ".join(f"{r.relation} is off by {r.distance:.3g} mm, {r.angle:.3g} rad" for r in bad)
    return Solution(m, method, residuals, dof_left(rels, m) if dof is None else dof, warnings, failure)


def mover_centre(rels: list[Rel]) -> np.ndarray:
    return np.mean([r.a.point for r in rels], axis=0)


def solve(rels: list[Rel], method: str = "auto") -> Solution:
    """Solve a situation by ``method`` (see the module docstring)."""
    if not rels:
        raise ValueError("no relation")
    if method == "isolated" or (method == "auto" and len(rels) == 1):
        return isolated(rels)
    if method == "sequential":
        return sequential(rels)
    if method == "exact":
        return exact(rels)
    if method == "global":
        return global_(rels)
    if method != "auto":
        raise ValueError(f"unknown method {method}")
    sol = _nearest(rels, "global")
    if sol.ok and sol.dof_left == 0:
        sol.method = "exact"  # the situation fixes the pose: what the thesis asks of LM-GEO (§3.7)
    return sol


def isolated(rels: list[Rel]) -> Solution:
    total = Motion.identity(rels[0].a.point)
    warnings: list[str] = []
    for i, rel in enumerate(rels):
        single = solve_one(replace(rel, a=rel.a.moved(total)))
        warnings += single.warnings
        total = single.motion if i == 0 else total.then(single.motion)
    return _finish(rels, total, "isolated", warnings)


# == the thesis's sequential method (§3.6) =========================================================

@dataclass(frozen=True)
class _T:
    """Allowed translations: 'free', 'line' (along v), 'plane' (normal to v) or 'none'."""

    kind: str
    v: np.ndarray | None = None


@dataclass(frozen=True)
class _Rot:
    """Allowed rotations: 'free', 'point' (about p), 'dir' (axes parallel to v), 'axis' (the line p, v),
    'none'."""

    kind: str
    p: np.ndarray | None = None
    v: np.ndarray | None = None


def _parallel(u, v) -> bool:
    return float(np.linalg.norm(cross3(u, v))) <= SAME_DIRECTION


def _same_point(p, q) -> bool:
    return float(np.linalg.norm(p - q)) <= SAME_MM


def _on_axis(p, ap, av) -> bool:
    return float(np.linalg.norm(reject(p - ap, av))) <= SAME_MM


def _constraints(rel: Rel) -> tuple[_T, list[_Rot]]:
    """Table §3.6.2: what a relation, once it holds, still allows (``rel.a`` already moved)."""
    a, b = rel.a, rel.b
    kind = rel.type
    table = {
        "point-point": (_T("none"), [_Rot("point", p=b.point)]),
        "point-line": (_T("line", b.direction), [_Rot("point", p=a.point)]),
        "point-plane": (_T("plane", b.direction), [_Rot("point", p=a.point)]),
        "line-point": (_T("line", a.direction), [_Rot("point", p=b.point)]),
        "line-line": (_T("line", b.direction), [_Rot("axis", p=b.point, v=b.direction)]),
        "line-plane": (_T("plane", b.direction), [_Rot("dir", v=b.direction), _Rot("axis", p=a.point, v=a.direction)]),
        "plane-point": (_T("plane", a.direction), [_Rot("point", p=b.point)]),
        "plane-line": (_T("plane", a.direction), [_Rot("dir", v=a.direction), _Rot("axis", p=b.point, v=b.direction)]),
        "plane-plane": (_T("plane", b.direction), [_Rot("dir", v=b.direction)]),
        "frame-frame": (_T("none"), [_Rot("none")]),
    }
    return table[kind]


def _combine_t(i: _T, j: _T) -> _T:
    """Table §3.6.3 for translations (its CN/CV entry keeps the line, as intersecting them does)."""
    if i.kind == "free":
        return j
    if i.kind == "none" or j.kind == "none":
        return _T("none")
    assert i.v is not None and j.v is not None  # a line or a plane
    if i.kind == "line" and j.kind == "line":
        return i if _parallel(i.v, j.v) else _T("none")
    if i.kind == "line" and j.kind == "plane":
        return i if abs(float(np.dot(i.v, j.v))) <= SAME_DIRECTION else _T("none")
    if i.kind == "plane" and j.kind == "line":
        return j if abs(float(np.dot(i.v, j.v))) <= SAME_DIRECTION else _T("none")
    return i if _parallel(i.v, j.v) else _T("none")  # plane, plane: the thesis allows no line


def _combine_r1(i: _Rot, j: _Rot) -> _Rot:
    """Table §3.6.3 for rotations, one family with another."""
    if i.kind == "free":
        return j
    if j.kind == "free":
        return i
    if "none" in (i.kind, j.kind):
        return _Rot("none")
    if i.kind == "point":
        if j.kind == "point":
            return i if _same_point(i.p, j.p) else _Rot("none")
        if j.kind == "dir":
            return _Rot("axis", p=i.p, v=j.v)
        return _Rot("axis", p=i.p, v=j.v) if _on_axis(i.p, j.p, j.v) else _Rot("none")
    if i.kind == "dir":
        if j.kind == "point":
            return _Rot("axis", p=j.p, v=i.v)
        if j.kind == "dir":
            return i if _parallel(i.v, j.v) else _Rot("none")
        return j if _parallel(i.v, j.v) else _Rot("none")
    # i is an axis
    if j.kind == "point":
        return i if _on_axis(j.p, i.p, i.v) else _Rot("none")
    if j.kind == "dir":
        return i if _parallel(i.v, j.v) else _Rot("none")
    return i if _parallel(i.v, j.v) and _on_axis(j.p, i.p, i.v) else _Rot("none")


def _combine_r(i: list[_Rot], j: list[_Rot]) -> list[_Rot]:
    out = [_combine_r1(x, y) for x in i for y in j]
    kept = [r for r in out if r.kind != "none"]
    return kept or [_Rot("none")]


def _rotation_allowed(families: list[_Rot], centre: np.ndarray, axis: np.ndarray) -> bool:
    for f in families:
        if f.kind == "free":
            return True
        if f.kind == "point" and _on_axis(f.p, centre, axis):
            return True
        if f.kind == "dir" and _parallel(f.v, axis):
            return True
        if f.kind == "axis" and _parallel(f.v, axis) and _on_axis(f.p, centre, axis):
            return True
    return False


def _translation_in(allowed: _T, a: Geo, b: Geo, kind: str) -> np.ndarray | None:
    """The smallest translation within ``allowed`` that makes the relation hold (§3.6.1: projections
    in the allowed direction), or None when there is none."""
    t_free = _translate(a.point, b, kind)
    if allowed.kind == "free":
        return t_free
    if kind == "point-point":
        A = np.eye(3)
    elif kind in ("point-line", "line-line"):
        assert b.direction is not None
        A = np.eye(3) - np.outer(b.direction, b.direction)
    else:
        assert b.direction is not None  # a plane
        A = b.direction[None, :]
    rhs = A @ t_free
    if allowed.kind == "none":
        basis = np.zeros((3, 0))
    elif allowed.kind == "line":
        assert allowed.v is not None
        basis = allowed.v[:, None]
    else:
        assert allowed.v is not None  # a plane
        u = perpendicular(allowed.v)
        basis = np.stack([u, cross3(allowed.v, u)], axis=1)
    if basis.shape[1] == 0:
        return np.zeros(3) if np.linalg.norm(rhs) <= TOL else None
    M = A @ basis
    y, *_ = np.linalg.lstsq(M, rhs, rcond=None)
    if np.linalg.norm(M @ y - rhs) > TOL:
        return None
    return basis @ y


def sequential(rels: list[Rel]) -> Solution:
    first = solve_one(rels[0])
    total = first.motion
    warnings = list(first.warnings)
    trans, rots = _constraints(replace(rels[0], a=rels[0].a.moved(total)))
    for rel in rels[1:]:
        current = replace(rel, a=rel.a.moved(total))
        if relation_residual(current).exact:
            step = Motion.identity(current.a.point)
        else:
            single = solve_one(current)
            warnings += single.warnings
            m = single.motion
            turned = Motion(m.R, m.C, np.zeros(3))
            if single.rotation_axis is not None and not _rotation_allowed(rots, m.C, single.rotation_axis):
                return _finish(rels, total, "sequential", warnings,
                               f"{rel.text} needs a rotation that the relations before it do not allow (§3.6.1 "
                               "step 4)")
            moved = current.a.moved(turned)
            kind = current.type
            if kind in _MIRROR:  # as if the fixed entity moved onto the turned mover, then the other way
                t = _translation_in(trans, current.b, moved, _MIRROR[kind])
                t = None if t is None else -t
            elif kind == "frame-frame":
                t = _translation_in(trans, moved, current.b, "point-point")
            else:
                t = _translation_in(trans, moved, current.b, kind)
            if t is None:
                return _finish(rels, total, "sequential", warnings,
                               f"no translation that the relations before {rel.text} allow makes it hold (the "
                               "sequential method moves points by translations only, thesis §3.6.4)")
            step = Motion(m.R, m.C, t)
        total = total.then(step)
        t_j, r_j = _constraints(replace(rel, a=rel.a.moved(total)))
        trans, rots = _combine_t(trans, t_j), _combine_r(rots, r_j)
    return _finish(rels, Motion.from_pose(total.pose(), mover_centre(rels)), "sequential", warnings)


_MIRROR = {"line-point": "point-line", "plane-point": "point-plane", "plane-line": "line-plane"}


# == the nearest solution: exact and global (compiler/nearest.py) ===================================

def _scale(rels: list[Rel]) -> float:
    """A length to weigh directions against positions (mm)."""
    # the extent along each axis, in plain floats (numpy's ptp on a few points costs more than the solve's rows)
    xs, ys, zs = zip(*[r.a.point.tolist() for r in rels], *[r.b.point.tolist() for r in rels])
    return max(10.0, max(xs) - min(xs), max(ys) - min(ys), max(zs) - min(zs))


def _found_motion(found) -> Motion:
    return Motion(found.R, found.c, found.v)


def dof_left(rels: list[Rel], m: Motion) -> int:
    """6 − rank of the relations' Jacobian at ``m`` (rotations scaled to mm by the situation's size)."""
    rows = Rows(rels)
    c = np.asarray(rows.c)
    return rows.at(quaternion(m.R), tuple((m.apply(c) - c).tolist())).dof


def _accept2(rels: list[Rel]) -> float:
    """The squared rows still accepted as a solution (``ACCEPT_MM``, ``ACCEPT_RAD``)."""
    return min(ACCEPT_MM, ACCEPT_RAD * _scale(rels)) ** 2


def _nearest(rels: list[Rel], method: str) -> Solution:
    found = nearest(rels, seeds=lambda: [solve_one(r).motion.R for r in rels], accept2=_accept2(rels))
    m = _found_motion(found)
    sol = _finish(rels, m, method, [], None if found.feasible else "no motion satisfies every relation",
                  dof=found.dof)
    return sol


def exact(rels: list[Rel]) -> Solution:
    sol = _nearest(rels, "exact")
    if sol.failure is None and sol.dof_left > 0:
        sol.failure = (f"the situation leaves {sol.dof_left} degree{'s' * (sol.dof_left > 1)} of freedom: the "
                       "exact method needs one that fixes the pose")
    return sol


def global_(rels: list[Rel]) -> Solution:
    return _nearest(rels, "global")


# == the JSON of a solution =======================================================================

def solution_json(sol: Solution, rels: list[Rel], mover: list[str]) -> dict:
    """The JSON form of a solution (`lmobj solve --json`, docs/solver.md); keys are stable."""
    m = sol.motion
    axis, angle = m.axis_angle()
    return {
        "mover": mover,
        "method": sol.method,
        "ok": sol.ok,
        "failure": sol.failure,
        "transform_world": [_list(row) for row in m.pose().matrix()],
        "rotation_center": _list(m.C),
        "rotation_axis": _list(axis),
        "rotation_angle": angle,
        "translation": _list(m.t),
        "residuals": [{"relation": r.relation, "distance_mm": r.distance, "angle_rad": r.angle}
                      for r in sol.residuals],
        "dof_left": sol.dof_left,
        "warnings": list(sol.warnings),
        "relations": [{"relation": r.text, "type": r.type, "mover": r.a.name, "fixed": r.b.name} for r in rels],
        "entities": [e.to_json() for r in rels for e in (r.a, r.b)],
    }
