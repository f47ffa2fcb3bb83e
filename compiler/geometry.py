"""Rigid transforms that name their frames.

A :class:`Pose` named ``A2B`` maps coordinates in frame A to frame B: ``x_B = A2B.R @ x_A + A2B.t``.
Compose with :func:`concat`: ``concat(A2B, B2C) -> A2C``. Lengths are millimetres; quaternions are
``(w, x, y, z)``, unit, with ``w >= 0`` when returned; angles passed in are radians unless a name says
``_deg``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Pose:
    """Rotation ``R`` (3×3, orthonormal, det +1) and translation ``t`` (3,), mm."""

    R: np.ndarray
    t: np.ndarray

    @staticmethod
    def identity() -> Pose:
        return Pose(np.eye(3), np.zeros(3))

    @staticmethod
    def from_translation(t) -> Pose:
        return Pose(np.eye(3), np.asarray(t, dtype=float).reshape(3))

    @staticmethod
    def from_quaternion(q, t=(0.0, 0.0, 0.0)) -> Pose:
        """``q`` = (w, x, y, z), normalised here; raises ``ValueError`` if it is (nearly) zero."""
        return Pose(quaternion_to_matrix(q), np.asarray(t, dtype=float).reshape(3))

    @staticmethod
    def from_axis_angle(axis, angle: float, t=(0.0, 0.0, 0.0)) -> Pose:
        """Rotation of ``angle`` radians about unit-normalised ``axis`` (right-hand rule)."""
        return Pose(axis_angle_to_matrix(axis, angle), np.asarray(t, dtype=float).reshape(3))

    def matrix(self) -> np.ndarray:
        """The 4×4 homogeneous matrix."""
        m = np.eye(4)
        m[:3, :3] = self.R
        m[:3, 3] = self.t
        return m

    def quaternion(self) -> np.ndarray:
        return matrix_to_quaternion(self.R)

    def inverse(self) -> Pose:
        return Pose(self.R.T, -self.R.T @ self.t)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Transform points, shape (3,) or (n, 3)."""
        return np.asarray(points) @ self.R.T + self.t

    def rotate(self, vectors: np.ndarray) -> np.ndarray:
        """Transform directions (no translation), shape (3,) or (n, 3)."""
        return np.asarray(vectors) @ self.R.T


def concat(A2B: Pose, B2C: Pose) -> Pose:
    """``A2C = concat(A2B, B2C)``: first A2B, then B2C."""
    return Pose(B2C.R @ A2B.R, B2C.R @ A2B.t + B2C.t)


def normalize(v, *, eps: float = 1e-12) -> np.ndarray:
    """``v / |v|``; raises ``ValueError`` when ``|v| <= eps``."""
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    if n <= eps:
        raise ValueError("zero vector")
    return v / n


def axis_angle_to_matrix(axis, angle: float) -> np.ndarray:
    k = normalize(axis)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * (K @ K)


def quaternion_to_matrix(q) -> np.ndarray:
    w, x, y, z = normalize(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) with ``w >= 0`` (Shepperd's method)."""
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
    return -q if q[0] < 0 else q


def newell_normal(polygon: np.ndarray) -> np.ndarray:
    """Area-weighted normal of a polygon (n, 3): its direction follows the counter-clockwise order,
    its length is twice the area."""
    p = np.asarray(polygon, dtype=float)
    q = np.roll(p, -1, axis=0)
    return np.array([
        np.sum((p[:, 1] - q[:, 1]) * (p[:, 2] + q[:, 2])),
        np.sum((p[:, 2] - q[:, 2]) * (p[:, 0] + q[:, 0])),
        np.sum((p[:, 0] - q[:, 0]) * (p[:, 1] + q[:, 1])),
    ])
