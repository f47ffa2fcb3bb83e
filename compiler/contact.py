"""Where a contact move leaves the mover (thesis §4.2.1, §4.3.2): the static model of REALISER-C.

The model must end where the robot ends. A contact primitive (§4.3.1) translates along its seek
direction (a tool axis, or SUIVANT's direction) until the contact is made, turns the moving feature
about its middle (the rotation frame) to lay it flat, and makes the kept contacts (MAINTENIR) again by
translating along the directions they were made in. So the mover's motion is a rotation about the
rotation frame and a translation in the span of the seek direction and the kept contacts' directions;
with SUIVANT's imposed rotation, a rotation about that axis and the kept contacts' translations.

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
"""

from __future__ import annotations

import math

import numpy as np

from .geometry import reject
from .solve import Motion, Rel, relation_residual

OBLIQUE_TAN = 0.1  # a sideways shift of a tenth of the normal uncertainty: 5.7° off the normal
REACHED_TOL = 1e-7  # mm / rad: the motion must satisfy every relation to this


def _rows(rel: Rel) -> tuple[np.ndarray, np.ndarray]:
    """The relation's position equations, linear in a translation t of the mover (its directions
    already hold): ``J t = r``."""
    a, b = rel.a, rel.b
    kind = rel.type
    if kind in ("point-plane", "line-plane", "plane-plane"):
        return b.direction[None, :], np.array([float(np.dot(b.direction, b.point - a.point))])
    if kind in ("plane-point", "plane-line"):
        return a.direction[None, :], np.array([float(np.dot(a.direction, b.point - a.point))])
    if kind in ("point-point", "frame-frame"):
        return np.eye(3), b.point - a.point
    if kind in ("point-line", "line-line"):
        basis = _normal_basis(b.direction)
        return basis, basis @ (b.point - a.point)
    if kind == "line-point":
        basis = _normal_basis(a.direction)
        return basis, basis @ (b.point - a.point)
    raise ValueError(f"relation {kind}")  # pragma: no cover - the checker refuses others


def _normal_basis(d: np.ndarray) -> np.ndarray:
    """Two unit vectors orthogonal to ``d`` (rows)."""
    d = d / np.linalg.norm(d)
    u = reject(np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0]), d)
    u /= np.linalg.norm(u)
    return np.stack([u, np.cross(d, u)])


def reached(rels: list[Rel], R: np.ndarray, centre: np.ndarray, directions) -> Motion | None:
    """The motion ``x ↦ R (x − centre) + centre + t`` with ``t`` in the span of ``directions`` (world,
    after the rotation) that makes every relation hold, the smallest such ``t``; None if none does."""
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
    if all(res.distance <= REACHED_TOL * max(1.0, float(np.linalg.norm(t))) and res.angle <= REACHED_TOL
           for res in (relation_residual(rel, m) for rel in rels)):
        return m
    return None


def oblique(seek_world: np.ndarray, normal_world: np.ndarray) -> bool:
    """Does the contact's outcome depend on where the fixed side really is (module docstring)?"""
    c = abs(float(np.dot(seek_world, normal_world))) / float(np.linalg.norm(seek_world) * np.linalg.norm(normal_world))
    if c <= 1e-12:
        return True
    return math.sqrt(max(0.0, 1.0 - c * c)) / c > OBLIQUE_TAN
