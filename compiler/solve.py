"""The solve pass: a geometric situation -> the rigid motion of its mover (SPEC §4, thesis chapter 3).

``solve(relations, method="auto") -> Solution``. Each relation is a :class:`Rel` whose ``a`` is an
entity of the mover and ``b`` one of the rest of the world, in world coordinates at the start (the
thesis's "relations réorganisées", §3.5). The motion is ``x ↦ R (x − C) + C + t``.

Methods (``--solver``):

* ``isolated`` — the rule for one relation (thesis §3.5 with §4.4's rotation centres, SPEC §4): the
  smallest rotation that satisfies the relation's direction part, about the point of the mover's
  feature nearest the point or line the thesis rotates about (clamped to the feature's extent when it
  is real), then the smallest translation. With several relations it solves them one after another
  without constraints (the thesis's reason for §3.6).
* ``sequential`` — thesis §3.6: relation by relation, the later translations projected in the
  directions the earlier relations allow, the rotations checked against what they allow, with the
  combination tables of §3.6.3. It fails where the thesis's method fails (Figure 3.4).
* ``exact`` — what the thesis asked of LM-GEO (§3.4): the pose that satisfies every relation, when the
  situation fixes it (Newton's method from the start); fails on under-constrained situations.
* ``global`` — any situation that has a solution: among its solutions, the one nearest the start
  (smallest rotation, then smallest motion of the mover's features), by a weighted minimum-norm
  Gauss–Newton iteration from the start and from the other methods' results.
* ``auto`` (default) — ``isolated`` for one relation; otherwise ``exact`` when the situation fixes the
  pose, else the nearer of ``sequential`` and ``global``.

Every solution reports its method, each relation's residual (mm and rad), the degrees of freedom left
(6 − rank of the constraint Jacobian) and warnings. No NaN leaves this module: degenerate inputs
(parallel, antiparallel, coincident) take documented deterministic branches.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .geometry import (Pose, angle_between, axis_angle_to_matrix, clamp_to_segment, common_perpendicular_feet,
                       line_plane_intersection, matrix_to_quaternion, nearest_point_of_disk_to_line,
                       nearest_point_to_line_in_plane, normalize, perpendicular, plane_plane_line, project_on_line,
                       reject, rotation_between)

TOL = 1e-9  # mm and rad: a relation holds (SPEC §9)
PARALLEL = 1e-12  # below this sine, two directions are parallel
METHODS = ("auto", "isolated", "sequential", "exact", "global")
ROTATION_WEIGHT = 1000.0  # mm per rad: "smallest rotation, then smallest motion"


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
        return replace(
            self, point=m.apply(self.point),
            direction=None if self.direction is None else m.R @ self.direction,
            segment=None if self.segment is None else m.apply(self.segment),
            polygon=None if self.polygon is None else m.apply(self.polygon),
            rotation=None if self.rotation is None else m.R @ self.rotation)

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

    @property
    def type(self) -> str:
        return f"{self.a.shape}-{self.b.shape}"

    @property
    def oriented(self) -> bool:
        """AXE on AXE keeps the sense of both axes (SPEC §4)."""
        return self.a.kind == "axis" and self.b.kind == "axis"

    @property
    def faces(self) -> bool:
        """Two real faces touch from outside: their outward normals become opposite (SPEC §4)."""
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
        if s < 1e-15:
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
        return self.distance <= TOL and self.angle <= TOL

    def worst(self, tol: float = TOL) -> bool:
        return self.distance > tol or self.angle > tol


def _angle_unoriented(u, v) -> float:
    return min(angle_between(u, v), angle_between(u, -v))


def relation_residual(rel: Rel, m: Motion | None = None) -> Residual:
    """The residual of ``rel`` once the mover has moved by ``m`` (SPEC §4: distances between point and
    carrier, angles between directions; unoriented except AXE–AXE and real faces)."""
    a = rel.a.moved(m) if m is not None else rel.a
    b = rel.b
    kind = rel.type
    dist = ang = 0.0
    if kind == "point-point":
        dist = float(np.linalg.norm(a.point - b.point))
    elif kind == "point-line":
        dist = float(np.linalg.norm(reject(a.point - b.point, b.direction)))
    elif kind == "point-plane":
        dist = abs(float(np.dot(a.point - b.point, b.direction)))
    elif kind == "line-point":
        dist = float(np.linalg.norm(reject(b.point - a.point, a.direction)))
    elif kind == "line-line":
        ang = angle_between(a.direction, b.direction) if rel.oriented else _angle_unoriented(a.direction, b.direction)
        dist = float(np.linalg.norm(reject(a.point - b.point, b.direction)))
    elif kind == "line-plane":
        ang = abs(np.pi / 2 - angle_between(a.direction, b.direction))
        dist = abs(float(np.dot(a.point - b.point, b.direction)))
    elif kind == "plane-point":
        dist = abs(float(np.dot(b.point - a.point, a.direction)))
    elif kind == "plane-line":
        ang = abs(np.pi / 2 - angle_between(a.direction, b.direction))
        dist = abs(float(np.dot(b.point - a.point, a.direction)))
    elif kind == "plane-plane":
        ang = angle_between(a.direction, -b.direction) if rel.faces else _angle_unoriented(a.direction, b.direction)
        dist = abs(float(np.dot(a.point - b.point, b.direction)))
    elif kind == "frame-frame":
        dist = float(np.linalg.norm(a.point - b.point))
        ang = Motion(b.rotation.T @ a.rotation, np.zeros(3), np.zeros(3)).angle
    else:  # pragma: no cover - the checker refuses other combinations
        raise ValueError(f"relation {kind}")
    return Residual(rel.text, dist, ang)


# == one relation (isolated, SPEC §4) ==============================================================

@dataclass
class Single:
    """The isolated solution of one relation, with what the thesis's sequential method needs."""

    motion: Motion
    rotation_axis: np.ndarray | None  # None: no rotation
    warnings: list[str] = field(default_factory=list)


def _translate(a: Geo, b: Geo, kind: str) -> np.ndarray:
    """The smallest translation that makes a relation whose directions already agree hold."""
    if kind == "point-point":
        return b.point - a.point
    if kind in ("point-line", "line-line"):
        return reject(b.point - a.point, b.direction)
    if kind in ("point-plane", "line-plane", "plane-plane"):
        return float(np.dot(b.point - a.point, b.direction)) * b.direction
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
    """SPEC §4, one relation. The symmetric relations (line–point, plane–point, plane–line) are solved
    as if the fixed entity moved, and that motion is inverted (thesis §3.5)."""
    kind = rel.type
    if kind in ("line-point", "plane-point", "plane-line"):
        mirrored = solve_one(Rel(replace(rel.b, side="mover"), replace(rel.a, side="fixed"), rel.text, rel.span))
        return Single(mirrored.motion.inverse(), mirrored.rotation_axis, mirrored.warnings)
    a, b = rel.a, rel.b

    def translation_only(warnings=()) -> Single:  # no turn needed: the smallest translation (step 3)
        return Single(Motion(np.eye(3), a.point, _translate(a, b, kind)), None, list(warnings))

    if kind in ("point-point", "point-line", "point-plane"):
        return translation_only()
    if kind == "frame-frame":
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
    t = _translate(a.moved(turned), b, kind)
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


def _finish(rels: list[Rel], m: Motion, method: str, warnings: list[str], failure: str | None = None) -> Solution:
    residuals = [relation_residual(r, m) for r in rels]
    if failure is None and not all(r.ok for r in residuals):
        bad = [r for r in residuals if not r.ok]
        failure = "; ".join(f"{r.relation} is off by {r.distance:.3g} mm, {r.angle:.3g} rad" for r in bad)
    return Solution(m, method, residuals, dof_left(rels, m), warnings, failure)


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
    ex = exact(rels)
    if ex.ok:
        return ex
    seq = sequential(rels)
    glo = global_(rels, seeds=[seq.motion] if seq.ok else [])
    candidates = [s for s in (seq, glo) if s.ok]
    if not candidates:
        return glo
    return min(candidates, key=lambda s: _cost(rels, s.motion))


def _cost(rels: list[Rel], m: Motion) -> tuple[float, float]:
    """Rotation (rounded, so that equal rotations compare by motion), then the mover's features' motion."""
    motion = float(sum(np.sum((m.apply(r.a.point) - r.a.point) ** 2) for r in rels))
    return (round(m.angle, 9), motion)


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
    return float(np.linalg.norm(np.cross(u, v))) <= 1e-9


def _same_point(p, q) -> bool:
    return float(np.linalg.norm(p - q)) <= 1e-9


def _on_axis(p, ap, av) -> bool:
    return float(np.linalg.norm(reject(p - ap, av))) <= 1e-9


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
    if i.kind == "line" and j.kind == "line":
        return i if _parallel(i.v, j.v) else _T("none")
    if i.kind == "line" and j.kind == "plane":
        return i if abs(float(np.dot(i.v, j.v))) <= 1e-9 else _T("none")
    if i.kind == "plane" and j.kind == "line":
        return j if abs(float(np.dot(i.v, j.v))) <= 1e-9 else _T("none")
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
    t_free = _translate(a, b, kind)
    if allowed.kind == "free":
        return t_free
    if kind == "point-point":
        A = np.eye(3)
    elif kind in ("point-line", "line-line"):
        A = np.eye(3) - np.outer(b.direction, b.direction)
    else:
        A = b.direction[None, :]
    rhs = A @ t_free
    if allowed.kind == "none":
        basis = np.zeros((3, 0))
    elif allowed.kind == "line":
        basis = allowed.v[:, None]
    else:
        u = perpendicular(allowed.v)
        basis = np.stack([u, np.cross(allowed.v, u)], axis=1)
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
        if relation_residual(current).ok:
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


# == numerical solvers: exact and global ===========================================================

def _scale(rels: list[Rel]) -> float:
    """A length to weigh directions against positions (mm)."""
    pts = np.array([r.a.point for r in rels] + [r.b.point for r in rels])
    return max(10.0, float(np.ptp(pts, axis=0).max()))


def _skew(v) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _left_jacobian(w: np.ndarray) -> np.ndarray:
    """J_l of SO(3): exp(ω + dω) ≈ exp(J_l dω) exp(ω)."""
    theta = float(np.linalg.norm(w))
    K = _skew(w)
    if theta < 1e-6:
        return np.eye(3) + 0.5 * K + K @ K / 6.0
    return (np.eye(3) + ((1.0 - np.cos(theta)) / theta ** 2) * K
            + ((theta - np.sin(theta)) / theta ** 3) * (K @ K))


class _System:
    """The constraints of a situation as a function of the chart parameters x = (ω, v) of the mover's
    motion (:func:`_chart`): zero exactly when every relation holds. Direction parts are weighted by
    a length ``L`` (mm) to be commensurate with positions; Jacobians are analytic."""

    def __init__(self, rels: list[Rel], centre: np.ndarray, L: float):
        self.rels, self.centre, self.L = rels, centre, L

    def __call__(self, x: np.ndarray, jacobian: bool = False):
        w = x[:3]
        angle = float(np.linalg.norm(w))
        R = np.eye(3) if angle == 0.0 else axis_angle_to_matrix(w / angle, angle)
        Jl = _left_jacobian(w) if jacobian else None
        c, v, L = self.centre, x[3:], self.L
        rows, jac = [], []

        def point(p):
            q = R @ (p - c)
            return q + c + v, (np.hstack([-_skew(q) @ Jl, np.eye(3)]) if jacobian else None)

        def direction(d):
            e = R @ d
            return e, (np.hstack([-_skew(e) @ Jl, np.zeros((3, 3))]) if jacobian else None)

        def add(r, J):
            rows.append(np.atleast_1d(r))
            if jacobian:
                jac.append(np.atleast_2d(J))
        for rel in self.rels:
            a, b, kind = rel.a, rel.b, rel.type
            p, Jp = point(a.point)
            if kind == "frame-frame":
                add(p - b.point, Jp)
                for k in range(3):
                    col, Jc = direction(a.rotation[:, k])
                    add(L * (col - b.rotation[:, k]), L * Jc if jacobian else None)
                continue
            d, Jd = direction(a.direction) if a.direction is not None else (None, None)
            if kind == "point-point":
                add(p - b.point, Jp)
            elif kind == "point-line":
                P = np.eye(3) - np.outer(b.direction, b.direction)
                add(P @ (p - b.point), P @ Jp if jacobian else None)
            elif kind == "point-plane":
                add(b.direction @ (p - b.point), b.direction @ Jp if jacobian else None)
            elif kind == "line-point":
                u = b.point - p
                add(u - (u @ d) * d, (-(np.eye(3) - np.outer(d, d)) @ Jp - (np.outer(d, u) + (u @ d) * np.eye(3)) @ Jd)
                    if jacobian else None)
            elif kind == "line-line":
                if rel.oriented:
                    add(L * (d - b.direction), L * Jd if jacobian else None)
                else:
                    add(L * np.cross(d, b.direction), -L * _skew(b.direction) @ Jd if jacobian else None)
                P = np.eye(3) - np.outer(b.direction, b.direction)
                add(P @ (p - b.point), P @ Jp if jacobian else None)
            elif kind == "line-plane":
                add(L * (b.direction @ d), L * b.direction @ Jd if jacobian else None)
                add(b.direction @ (p - b.point), b.direction @ Jp if jacobian else None)
            elif kind == "plane-point":
                u = b.point - p
                add(d @ u, (u @ Jd - d @ Jp) if jacobian else None)
            elif kind == "plane-line":
                u = b.point - p
                add(L * (d @ b.direction), L * b.direction @ Jd if jacobian else None)
                add(d @ u, (u @ Jd - d @ Jp) if jacobian else None)
            else:  # plane-plane: real faces: opposite normals; otherwise parallel either way
                if rel.faces:
                    add(L * (d + b.direction), L * Jd if jacobian else None)
                else:
                    add(L * np.cross(d, b.direction), -L * _skew(b.direction) @ Jd if jacobian else None)
                add(b.direction @ (p - b.point), b.direction @ Jp if jacobian else None)
        g = np.concatenate(rows)
        return (g, np.vstack(jac)) if jacobian else g


def _chart(x: np.ndarray, centre: np.ndarray) -> Motion:
    """Motion of parameters x = (ω [rad], v [mm]): rotate by the axis-angle vector ω about ``centre``,
    then translate by v."""
    w = x[:3]
    angle = float(np.linalg.norm(w))
    R = np.eye(3) if angle == 0.0 else axis_angle_to_matrix(w / angle, angle)
    return Motion(R, centre, x[3:].copy())


def _params(m: Motion, centre: np.ndarray) -> np.ndarray:
    """Inverse of ``_chart`` (ω with |ω| ≤ π)."""
    axis, angle = m.axis_angle()
    return np.concatenate([axis * angle, m.apply(centre) - centre])


def dof_left(rels: list[Rel], m: Motion) -> int:
    """6 − rank of the constraint Jacobian at ``m`` (rotations scaled to mm)."""
    centre = mover_centre(rels)
    L = _scale(rels)
    _, J = _System(rels, centre, L)(_params(m, centre), jacobian=True)
    J = J * np.array([1.0 / L] * 3 + [1.0] * 3)  # per mm of motion either way
    sv = np.linalg.svd(J, compute_uv=False)
    return 6 - int(np.sum(sv > 1e-6 * max(1.0, float(sv.max()))))


def _min_norm(rels: list[Rel], x: np.ndarray, centre: np.ndarray, L: float,
              iterations: int = 200) -> tuple[np.ndarray, bool]:
    """From ``x``, the solution of the constraints (locally) nearest to the start x = 0 in the norm
    |W ω|² + |v|² (W = ROTATION_WEIGHT): alternately project onto the solutions (Gauss–Newton with the
    pseudo-inverse) and step towards the start within their tangent space, a bounded step at a time,
    until the step vanishes (then x − 0 is normal to the solutions: a constrained minimum)."""
    w = np.array([ROTATION_WEIGHT] * 3 + [1.0] * 3)
    f = _System(rels, centre, L)
    limit = np.array([0.2 * ROTATION_WEIGHT] * 3 + [0.2 * L] * 3)  # per step, in z = w x

    def clamp(y):
        n = float(np.linalg.norm(y[:3]))
        if n > np.pi:  # stay in the chart: ω is an axis-angle vector of at most a half turn
            y = y.copy()
            y[:3] *= (np.pi - 1e-9) / n
        return y

    def project(y):
        for _ in range(50):
            g, J = f(y, jacobian=True)
            if float(np.max(np.abs(g))) <= 1e-12:
                break
            step = np.linalg.lstsq(J / w, -g, rcond=1e-8)[0] / w
            y = clamp(y + step)
        return y
    def solved(y) -> bool:
        return float(np.max(np.abs(f(y)))) <= 1e-10 * max(1.0, L / 10)
    x = project(clamp(np.asarray(x, float)))
    if not solved(x):
        return x, False
    radius = 1.0  # trust region, in units of ``limit``
    for _ in range(iterations):
        g, J = f(x, jacobian=True)
        Jz = J / w
        z = w * x
        # the nearest point to the start on the constraints' linearisation: z' = Jz⁺ (Jz z − g); at its
        # fixed point g = 0 and z lies in Jz's row space, normal to the solutions (a constrained minimum)
        dz = np.linalg.lstsq(Jz, Jz @ z - g, rcond=1e-8)[0] - z
        scale = float(np.max(np.abs(dz) / limit)) if dz.size else 0.0
        if scale > radius:
            dz = dz * (radius / scale)
        predicted = float(z @ z - (z + dz) @ (z + dz))
        if predicted <= 1e-20 * (1.0 + float(z @ z)):
            break
        y = project(clamp((z + dz) / w))
        zy = w * y
        actual = float(z @ z - zy @ zy)
        if not solved(y) or actual <= 0.25 * predicted:  # the curvature of the solutions: a smaller region
            radius /= 4.0
            if actual > 0 and solved(y):
                x = y
            if radius < 1e-9:
                break
            continue
        if actual > 0.75 * predicted and scale >= radius:
            radius = min(radius * 2.0, 8.0)
        moved = float(np.linalg.norm(zy - z))
        x = y
        if moved <= 1e-10 * (1.0 + float(np.linalg.norm(z))):
            break
    g = f(x)
    return x, bool(np.all(np.isfinite(x)) and np.max(np.abs(g)) <= 1e-10 * max(1.0, L / 10))


def exact(rels: list[Rel]) -> Solution:
    centre = mover_centre(rels)
    L = _scale(rels)
    x, converged = _min_norm(rels, np.zeros(6), centre, L)
    m = _chart(x, centre)
    sol = _finish(rels, m, "exact", [])
    if not converged and sol.failure is None:
        sol.failure = "Newton's method did not converge"
    if sol.failure is None and sol.dof_left > 0:
        sol.failure = (f"the situation leaves {sol.dof_left} degree{'s' * (sol.dof_left > 1)} of freedom: the "
                       "exact method needs one that fixes the pose")
    return sol


def _wahba_seed(rels: list[Rel], centre: np.ndarray) -> np.ndarray | None:
    """Chart parameters of the rotation that best aligns the situation's direction pairs and point pairs
    (Wahba's problem, by SVD), with the translation that then matches the paired points' centroids."""
    pairs, points = [], []
    for rel in rels:
        a, b = rel.a, rel.b
        if rel.type == "point-point":
            points.append((a.point, b.point))
        elif rel.type == "line-line":
            pairs.append((a.direction, b.direction if rel.oriented or a.direction @ b.direction >= 0
                          else -b.direction))
        elif rel.type == "plane-plane":
            pairs.append((a.direction, -b.direction if rel.faces or a.direction @ b.direction < 0 else b.direction))
        elif rel.type == "frame-frame":
            pairs += [(a.rotation[:, k], b.rotation[:, k]) for k in range(3)]
            points.append((a.point, b.point))
    if len(points) >= 2:
        ca = np.mean([p for p, _ in points], axis=0)
        cb = np.mean([q for _, q in points], axis=0)
        scale = max(1.0, max(float(np.linalg.norm(p - ca)) for p, _ in points))
        pairs += [((p - ca) / scale, (q - cb) / scale) for p, q in points]
    if len(pairs) < 2:
        return None
    B = sum(np.outer(w, u) for u, w in pairs)
    U, _, Vt = np.linalg.svd(B)
    R = U @ np.diag([1.0, 1.0, float(np.linalg.det(U @ Vt))]) @ Vt
    m = Motion(R, centre, np.zeros(3))
    if points:
        m = Motion(R, centre, np.mean([q - m.apply(p) for p, q in points], axis=0))
    return _params(m, centre)


def _cube_rotations() -> list[np.ndarray]:
    """The 24 rotations that map the cube onto itself: last-resort starting points."""
    out = []
    for perm in ((0, 1, 2), (1, 2, 0), (2, 0, 1), (1, 0, 2), (0, 2, 1), (2, 1, 0)):
        for signs in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1), (-1, 1, 1), (1, -1, 1), (1, 1, -1),
                      (-1, -1, -1)):
            R = np.zeros((3, 3))
            for i, (j, sgn) in enumerate(zip(perm, signs)):
                R[i, j] = sgn
            if np.linalg.det(R) > 0:
                out.append(R)
    return out


def global_(rels: list[Rel], seeds: list[Motion] = ()) -> Solution:
    centre = mover_centre(rels)
    L = _scale(rels)
    starts = [np.zeros(6)] + [_params(solve_one(r).motion, centre) for r in rels] + \
        [_params(s, centre) for s in seeds]
    wahba = _wahba_seed(rels, centre)
    if wahba is not None:
        starts.append(wahba)
    best = _best_from(rels, starts, centre, L)
    if best is None:  # last resort: start from every rotation of the cube group
        best = _best_from(rels, [_params(Motion(R, centre, np.zeros(3)), centre) for R in _cube_rotations()],
                          centre, L)
    if best is not None:
        return _finish(rels, best, "global", [])
    m = _chart(_least_squares(rels, np.zeros(6), centre, L), centre)
    return _finish(rels, m, "global", [], "no motion satisfies every relation")


def _best_from(rels, starts, centre, L) -> Motion | None:
    best = None
    f = _System(rels, centre, L)
    w = np.array([ROTATION_WEIGHT] * 3 + [1.0] * 3)
    reached: list[np.ndarray] = []
    for x0 in starts:
        x1 = _least_squares(rels, x0, centre, L)  # reach the solutions...
        if float(np.max(np.abs(f(x1)))) > 1e-8 * max(1.0, L / 10):
            continue  # a local minimum of the violation, not a solution
        if any(float(np.linalg.norm(w * (x1 - r))) <= 1e-6 * (1.0 + L) for r in reached):
            continue  # the same solution as from an earlier start: the same nearest one
        reached.append(x1)
        x, converged = _min_norm(rels, x1, centre, L)  # ...then the one nearest the start
        if not converged:
            continue
        m = _chart(x, centre)
        if not all(relation_residual(r, m).ok for r in rels):
            continue
        cost = _cost(rels, m)
        if best is None or cost < best[0]:
            best = (cost, m)
    return None if best is None else best[1]


def _least_squares(rels: list[Rel], x: np.ndarray, centre: np.ndarray, L: float) -> np.ndarray:
    """Levenberg–Marquardt on the constraint violation from ``x``: a solution when there is one near, else
    the parameters that bring the relations nearest to holding (to say by how much they conflict)."""
    f = _System(rels, centre, L)
    lam = 1e-3
    g = f(x)
    for _ in range(200):
        if float(np.max(np.abs(g))) <= 1e-12:
            break
        g, J = f(x, jacobian=True)
        A = J.T @ J
        step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), -J.T @ g)
        x_new = x + step
        n = float(np.linalg.norm(x_new[:3]))
        if n > np.pi:
            x_new[:3] *= (np.pi - 1e-9) / n
        g_new = f(x_new)
        if float(np.sum(g_new ** 2)) < float(np.sum(g ** 2)):
            x, g, lam = x_new, g_new, max(lam / 3, 1e-12)
            if float(np.linalg.norm(step)) < 1e-13:
                break
        else:
            lam *= 4
            if lam > 1e12:
                break
    return x


# == situations of a world =========================================================================

_KINDS = {"SOMMET": "point", "POINT": "point", "ARETE": "line", "DROITE": "line", "AXE": "axis",
          "FACE": "plane", "PLAN": "plane", "REPERE": "frame"}


def geo(entity, side: str, owner2world: Pose) -> Geo:
    """A world entity (a Feature or a Frame of :mod:`.world`) in world coordinates."""
    kind = _KINDS[entity.kind.value]
    if kind == "frame":
        frame2world = Pose(owner2world.R @ entity.pose.R, owner2world.apply(entity.pose.t))
        return Geo(entity.qualified, "frame", False, side, frame2world.t, rotation=frame2world.R)
    return Geo(entity.qualified, kind, entity.real, side, owner2world.apply(entity.point),
               None if entity.vector is None else owner2world.rotate(entity.vector),
               None if entity.segment is None else owner2world.apply(entity.segment),
               None if entity.polygon is None else owner2world.apply(entity.polygon),
               entity.disk_radius)


def relations_of(situation, world, mover: frozenset, poses: dict, diags) -> list[Rel] | None:
    """The relations of an AST situation (a relation or a list of them) against ``world``, the mover
    being the solids whose keys are ``mover``; ``poses`` maps a solid key (None: the world) to its pose.
    Reports unknown names and relations without exactly one moving side; None if there were any."""
    from . import ast
    from .world import RELATABLE

    relations = [situation] if isinstance(situation, ast.Relation) else list(situation.relations)
    out = []
    ok = True
    for r in relations:
        ents = [world.resolve(n, RELATABLE, diags, "a face, edge, vertex, plane, line, point, axis or frame")
                for n in (r.left, r.right)]
        if None in ents:
            ok = False
            continue
        keys = [e.solid.path[0] if e.solid is not None else None for e in ents]
        moving = [k in mover for k in keys]
        if moving[0] == moving[1]:
            what = "both move" if moving[0] else "neither moves"
            diags.error("E201" if moving[0] else "E202", f"in `{r.span.text}`, {what} with the mover", r.span,
                        help="one side of a relation belongs to the mover, the other to the rest of the world")
            ok = False
            continue
        if (ents[0].kind.value == "REPERE") != (ents[1].kind.value == "REPERE"):
            diags.error("E204", f"`{r.span.text}` relates a frame to something that is not a frame", r.span)
            ok = False
            continue
        m, f = (0, 1) if moving[0] else (1, 0)
        out.append(Rel(geo(ents[m], "mover", poses[keys[m]]), geo(ents[f], "fixed", poses[keys[f]]),
                       r.span.text, r.span))
    return out if ok else None


def solution_json(sol: Solution, rels: list[Rel], mover: list[str]) -> dict:
    """The JSON form of a solution (`lmobj solve --json`, SPEC §7); keys are stable."""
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
