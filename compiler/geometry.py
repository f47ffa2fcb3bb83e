"""Rigid transforms that name their frames.

A :class:`Pose` named ``A2B`` maps coordinates in frame A to frame B: ``x_B = A2B.R @ x_A + A2B.t``.
Compose with :func:`concat`: ``concat(A2B, B2C) -> A2C``. Lengths are millimetres; quaternions are
``(w, x, y, z)``, unit, with ``w >= 0`` when returned; angles passed in are radians unless a name says
``_deg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .limits import MIN_DIRECTION
from .tolerances import SAME_DIRECTION, SAME_PLANE_COS, SLIDE_MIN, ZERO


@dataclass(frozen=True, eq=False)
class Pose:
    """Rotation ``R`` (3×3, orthonormal, det +1) and translation ``t`` (3,), mm."""

    R: np.ndarray
    t: np.ndarray

    @staticmethod
    def identity() -> Pose:
        return Pose(np.eye(3), np.zeros(3))

    @staticmethod
    def from_translation(t: ArrayLike) -> Pose:
        """No rotation; ``t``: (3,) mm."""
        return Pose(np.eye(3), np.asarray(t, dtype=float).reshape(3))

    @staticmethod
    def from_quaternion(q: ArrayLike, t: ArrayLike = (0.0, 0.0, 0.0)) -> Pose:
        """``q``: (4,) = (w, x, y, z), normalised here; raises ``ValueError`` if it is (nearly) zero.
        ``t``: (3,) mm."""
        return Pose(quaternion_to_matrix(q), np.asarray(t, dtype=float).reshape(3))

    @staticmethod
    def from_axis_angle(axis: ArrayLike, angle: float, t: ArrayLike = (0.0, 0.0, 0.0)) -> Pose:
        """Rotation of ``angle`` radians about unit-normalised ``axis`` (3,) (right-hand rule), then
        translation ``t`` (3,) mm."""
        return Pose(axis_angle_to_matrix(axis, angle), np.asarray(t, dtype=float).reshape(3))

    def matrix(self) -> np.ndarray:
        """The (4, 4) homogeneous matrix (translation in mm)."""
        m = np.eye(4)
        m[:3, :3] = self.R
        m[:3, 3] = self.t
        return m

    def quaternion(self) -> np.ndarray:
        """The rotation as a unit quaternion (4,) = (w, x, y, z), ``w >= 0``."""
        return matrix_to_quaternion(self.R)

    def orthonormalized(self) -> Pose:
        """The same pose with ``R`` the rotation nearest to it (SVD): rounding errors of a long chain of
        compositions would otherwise compound (a rotation solved from a drifted one doubles its drift)."""
        U, _, Vt = np.linalg.svd(self.R)
        R = U @ Vt
        if np.linalg.det(R) < 0:  # pragma: no cover - only for a matrix far from any rotation
            R = U @ np.diag([1.0, 1.0, -1.0]) @ Vt
        return Pose(R, self.t)

    def inverse(self) -> Pose:
        """``B2A`` of ``A2B``."""
        return Pose(self.R.T, -self.R.T @ self.t)

    def apply(self, points: ArrayLike) -> np.ndarray:
        """Transform points, shape (3,) or (n, 3), mm; the same shape back."""
        return np.asarray(points) @ self.R.T + self.t

    def rotate(self, vectors: ArrayLike) -> np.ndarray:
        """Transform directions (no translation), shape (3,) or (n, 3); the same shape back."""
        return np.asarray(vectors) @ self.R.T


def concat(A2B: Pose, B2C: Pose) -> Pose:
    """``A2C = concat(A2B, B2C)``: first A2B, then B2C."""
    return Pose(B2C.R @ A2B.R, B2C.R @ A2B.t + B2C.t)


def pose_to_json(p: Pose | None, decimals: tuple[int, int] | None = None) -> dict[str, list[float]] | None:
    """``{"position": [x, y, z] (mm), "quaternion": [w, x, y, z]}``, the pose of every JSON document the
    project writes (the IR, run reports, model files); ``decimals`` (position, quaternion) rounds them."""
    if p is None:
        return None
    t, q = [float(v) for v in p.t], [float(v) for v in p.quaternion()]
    if decimals is not None:
        t, q = [round(v, decimals[0]) for v in t], [round(v, decimals[1]) for v in q]
    return {"position": t, "quaternion": q}


def pose_from_json(p: object) -> Pose | None:
    """The pose of :func:`pose_to_json`'s object (None for null); ``ValueError`` saying what is wrong when
    it is not three finite numbers and a non-zero quaternion of four."""
    if p is None:
        return None

    def numbers(key: str, n: int) -> list[float]:
        v = p.get(key) if isinstance(p, dict) else None
        if not (isinstance(v, list) and len(v) == n
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)):
            raise ValueError(f"the {key} {v!r} is not a list of {n} finite numbers")
        return [float(x) for x in v]

    t, q = numbers("position", 3), numbers("quaternion", 4)
    if math.hypot(*q) <= MIN_DIRECTION:
        raise ValueError("a zero quaternion")
    return Pose.from_quaternion(q, t)


def normalize(v: ArrayLike, *, eps: float = ZERO) -> np.ndarray:
    """``v / |v|`` (any shape, as floats); raises ``ValueError`` when ``|v| <= eps``."""
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    if n <= eps:
        raise ValueError("zero vector")
    return v / n


def axis_angle_to_matrix(axis: ArrayLike, angle: float) -> np.ndarray:
    """The (3, 3) rotation of ``angle`` radians about ``axis`` (3,), normalised here (Rodrigues)."""
    k = normalize(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def quaternion_to_matrix(q: ArrayLike) -> np.ndarray:
    """The (3, 3) rotation of ``q`` (4,) = (w, x, y, z), normalised here."""
    w, x, y, z = normalize(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quaternion(R: ArrayLike) -> np.ndarray:
    """Unit quaternion (4,) = (w, x, y, z) of the (3, 3) rotation ``R``, with ``w >= 0`` (Shepperd's
    method); for a half turn (w = 0), the first non-zero of x, y, z is positive."""
    m = np.asarray(R, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q = q / np.linalg.norm(q)
    # q and −q are the same rotation: the first component that is not (numerically) zero is positive, so
    # that a half turn (w = ±1e-17) does not flip sign with rounding noise
    for c in q:
        if abs(c) > ZERO:
            return -q if c < 0 else q
    return q  # pragma: no cover - a unit quaternion has a non-zero component


def newell_normal(polygon: ArrayLike) -> np.ndarray:
    """Area-weighted normal (3,) of a polygon (n, 3), mm: its direction follows the counter-clockwise order,
    its length is twice the area."""
    p = np.asarray(polygon, dtype=float)
    q = np.roll(p, -1, axis=0)
    return np.array([
        np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
        np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
        np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])),
    ])


# -- points, lines and planes ----------------------------------------------------------------------
# Lines are (point, unit direction), planes (point, unit normal), all arrays of shape (3,) in mm.

def cross3(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """``a × b`` of two 3-vectors (3,), written out: the same products and differences as ``np.cross`` (so the
    same bits), without its axis handling, which costs ten times the arithmetic on one pair of 3-vectors."""
    a0, a1, a2 = np.asarray(a, dtype=float).tolist()
    b0, b1, b2 = np.asarray(b, dtype=float).tolist()
    return np.array((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0))


def angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle in [0, π] between two vectors, accurate near 0 and π (atan2 of |a×b| and a·b)."""
    return float(np.arctan2(np.linalg.norm(cross3(a, b)), np.dot(a, b)))


def perpendicular(v: ArrayLike) -> np.ndarray:
    """A unit vector (3,) orthogonal to ``v`` (3,), chosen deterministically: ``v × e_k`` for the world axis
    ``e_k`` least aligned with ``v`` (the first such axis on ties)."""
    v = normalize(v)
    k = int(np.argmin(np.abs(v)))
    return normalize(cross3(v, np.eye(3)[k]))


def rotation_between(a: np.ndarray, b: np.ndarray, *, eps: float = ZERO) -> tuple[np.ndarray, np.ndarray, float]:
    """The smallest rotation turning unit ``a`` (3,) onto unit ``b`` (3,): (R (3, 3), unit axis (3,),
    angle in rad).

    The axis is ``a × b``; for ``a = b`` it is ``perpendicular(a)`` with angle 0, and for ``a = -b``
    (a half turn, no smallest axis) ``perpendicular(a)`` with angle π.
    """
    axis = cross3(a, b)
    n = float(np.linalg.norm(axis))
    if n <= eps:
        axis = perpendicular(a)
        if float(np.dot(a, b)) > 0:
            return np.eye(3), axis, 0.0
        return axis_angle_to_matrix(axis, np.pi), axis, float(np.pi)
    axis = axis / n
    angle = float(np.arctan2(n, np.dot(a, b)))
    return axis_angle_to_matrix(axis, angle), axis, angle


def reject(v: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The part of ``v`` (3,) orthogonal to unit ``d`` (3,)."""
    return v - np.dot(v, d) * d


def slide(direction: ArrayLike, normals: list[np.ndarray], own: ArrayLike | None = None) -> np.ndarray:
    """``direction`` (unit) made parallel to the planes of ``normals``, unit: a motion that keeps the
    distance to each of them. ``own``: the normal of the plane the motion seeks; a plane parallel to it is
    not slid on (the same face), and ``direction`` itself is kept when sliding would leave it less than
    half its approach to that plane (or nothing of it)."""
    d = np.asarray(direction, float)
    seeks = None if own is None else np.asarray(own, float)
    if seeks is not None:
        normals = [v for v in normals if abs(float(np.dot(v, seeks))) < SAME_PLANE_COS]
    N = np.array([np.asarray(v, float) for v in normals]).reshape(-1, 3)
    if not len(N):
        return d
    along = N.T @ (np.linalg.pinv(N @ N.T, rcond=SAME_DIRECTION) @ (N @ d))
    s = d - along
    norm = float(np.linalg.norm(s))
    if norm < SLIDE_MIN or float(np.linalg.norm(along)) < ZERO:
        return d
    s = s / norm
    if seeks is not None and abs(float(np.dot(s, seeks))) < 0.5 * abs(float(np.dot(d, seeks))):
        return d
    return s


def slid_moves(seek: ArrayLike, normal: ArrayLike | None, kept_directions: list[np.ndarray],
               kept_normals: list[np.ndarray | None]) -> tuple[np.ndarray, list[np.ndarray]]:
    """The translations of a contact move that keeps contacts (thesis §4.3.1's compliant moves), all unit,
    tool frame: the seek along ``seek`` for the contact whose plane is ``normal``, slid on the kept
    contacts' planes, so that it does not press into them; each kept contact broken and made again along
    its direction slid on the planes of the others and of the new contact. A plane that is None (an IR
    that has none) is not slid on; with ``normal`` None nothing slides (the thesis's translations along
    the axes). The compiler's model and the run's primitive both move so (compiler/contact.py,
    runtime/primitives.py)."""
    if normal is None:
        return np.asarray(seek, float), [np.asarray(d, float) for d in kept_directions]
    own = np.asarray(normal, float)
    planes = [n for n in kept_normals if n is not None]
    sought = slide(seek, planes, own)
    again = []
    for i, (d, mine) in enumerate(zip(kept_directions, kept_normals)):
        if mine is None:
            again.append(np.asarray(d, float))
            continue
        others = [n for j, n in enumerate(kept_normals) if j != i and n is not None] + [own]
        again.append(slide(d, others, mine))
    return sought, again


def point_line_distance(p: np.ndarray, line_point: np.ndarray, line_dir: np.ndarray) -> float:
    """The distance (mm) of point ``p`` to the line (``line_point``, unit ``line_dir``), all (3,)."""
    return float(np.linalg.norm(reject(p - line_point, line_dir)))


def project_on_line(p: np.ndarray, line_point: np.ndarray, line_dir: np.ndarray) -> np.ndarray:
    """The foot (3,) of point ``p`` on the line (``line_point``, unit ``line_dir``), all (3,)."""
    return line_point + np.dot(p - line_point, line_dir) * line_dir


def common_perpendicular_feet(p1: np.ndarray, v1: np.ndarray, p2: np.ndarray, v2: np.ndarray, *,
                              eps: float = ZERO) -> tuple[np.ndarray, np.ndarray] | None:
    """Feet (K1 on line 1, K2 on line 2), each (3,), of the common perpendicular of two non-parallel lines
    (point, unit direction); ``None`` for parallel lines. For intersecting lines K1 = K2 is the
    intersection."""
    b = float(np.dot(v1, v2))
    denom = 1.0 - b * b
    if denom <= eps:
        return None
    w = p1 - p2
    d, e = float(np.dot(v1, w)), float(np.dot(v2, w))
    s = (b * e - d) / denom
    u = (e - b * d) / denom
    return p1 + s * v1, p2 + u * v2


def line_plane_intersection(p: np.ndarray, v: np.ndarray, q: np.ndarray, n: np.ndarray, *,
                            eps: float = ZERO) -> np.ndarray | None:
    """Where line (p, v) meets plane (q, n), all (3,): the point (3,); ``None`` when they are parallel."""
    s = float(np.dot(v, n))
    if abs(s) <= eps:
        return None
    return p + (float(np.dot(q - p, n)) / s) * v


def plane_plane_line(p1: np.ndarray, n1: np.ndarray, p2: np.ndarray, n2: np.ndarray, *,
                     eps: float = ZERO) -> tuple[np.ndarray, np.ndarray] | None:
    """The intersection line (point (3,), unit direction (3,)) of two planes (point, unit normal);
    ``None`` when parallel. The point is the one nearest to ``p1``."""
    d = cross3(n1, n2)
    nd = float(np.linalg.norm(d))
    if nd <= eps:
        return None
    d = d / nd
    # Nearest point to p1 on both planes: p1 + a n1 + b n2 with the two plane equations.
    c = float(np.dot(n1, n2))
    h1, h2 = 0.0, float(np.dot(n2, p2 - p1))
    det = 1.0 - c * c
    if det <= 0.0:  # parallel to within rounding although their cross product is not quite zero
        return None
    a = (h1 - c * h2) / det
    b = (h2 - c * h1) / det
    return p1 + a * n1 + b * n2, d


def clamp_to_segment(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The point (3,) of segment [a, b] nearest to ``x``, all (3,)."""
    ab = b - a
    s = float(np.dot(x - a, ab)) / float(np.dot(ab, ab))
    return a + min(1.0, max(0.0, s)) * ab


def nearest_point_to_line_in_plane(polygon: ArrayLike, line_point: np.ndarray, line_dir: np.ndarray,
                                   plane_normal: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """The point of a planar polygon (k, 3) nearest to a line lying in the polygon's plane. When the
    line crosses the polygon every crossing point is nearest; ``fallback`` projected on the line is
    returned then (any point of the line gives the same rotation about it)."""
    m = cross3(plane_normal, line_dir)  # in the plane, normal to the line
    sd = (np.asarray(polygon) - line_point) @ m
    if sd.min() <= 0.0 <= sd.max():
        return project_on_line(fallback, line_point, line_dir)
    return np.asarray(polygon)[int(np.argmin(np.abs(sd)))]


def nearest_point_of_disk_to_line(centre: np.ndarray, radius: float, line_point: np.ndarray, line_dir: np.ndarray,
                                  plane_normal: np.ndarray) -> np.ndarray:
    """The point (3,) of a disk (``centre`` (3,), ``radius`` mm) nearest to a line in the disk's plane (the
    foot of the centre if the line crosses the disk)."""
    m = cross3(plane_normal, line_dir)
    sd = float(np.dot(centre - line_point, m))
    if abs(sd) <= radius:
        return project_on_line(centre, line_point, line_dir)
    return centre - np.sign(sd) * radius * m
