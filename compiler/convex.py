"""Convex pieces and how deep two of them overlap, with numpy only (the static checks' collision test).

A :class:`Convex` is a polytope in its own frame: its vertices, the distinct directions of its face
normals and of its edges. BOITE is a box; CYLINDRE a prism of ``CYLINDER_SIDES`` sides whose mean of
inner and outer radius is the cylinder's (its faces are within ``r·(1 − cos(π/n))/(1 + cos(π/n))`` of
the cylinder: 0.09 mm for the built-in gripper's 35 mm sensor); POLYEDRE its vertices and faces (a
non-convex one, already warned about by W003, is taken as its hull, tested on its own faces' normals,
which may overestimate the depth); SPHERE (a URDF's) an octahedron-capped box of 26 directions.

:func:`depths` is the separating-axis test (SAT) over the face normals of both pieces and the cross
products of their edges, for many poses of the first piece at once: for each pose, the smallest overlap
of the two pieces' projections over those axes. For convex polytopes that is exactly the penetration
depth (the shortest translation that separates them) when positive; when negative or zero the pieces do
not overlap. Bounding spheres discard the poses where the pieces are far apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .tolerances import SAME_DIRECTION, ZERO

CYLINDER_SIDES = 32


@dataclass(frozen=True, eq=False)
class Convex:
    vertices: np.ndarray  # (n, 3), the piece's frame, mm
    normals: np.ndarray  # (k, 3) unit, distinct up to sign
    edges: np.ndarray  # (e, 3) unit, distinct up to sign
    centre: np.ndarray  # (3,) of the bounding sphere
    radius: float


def _distinct(vectors) -> np.ndarray:
    """Unit vectors, one per direction (v and −v are one)."""
    out: list[np.ndarray] = []
    for v in np.asarray(vectors, float).reshape(-1, 3):
        n = float(np.linalg.norm(v))
        if n < ZERO:
            continue
        u = v / n
        k = int(np.argmax(np.abs(u)))
        if u[k] < 0:
            u = -u
        if not any(float(np.dot(u, w)) > 1.0 - SAME_DIRECTION for w in out):
            out.append(u)
    return np.array(out).reshape(-1, 3)


def _piece(vertices: np.ndarray, normals, edges) -> Convex:
    v = np.asarray(vertices, float)
    centre = (v.min(axis=0) + v.max(axis=0)) / 2.0
    return Convex(v, _distinct(normals), _distinct(edges), centre, float(np.linalg.norm(v - centre, axis=1).max()))


@lru_cache(maxsize=256)
def box(dx: float, dy: float, dz: float) -> Convex:
    h = np.array([dx, dy, dz], float) / 2.0
    v = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * h
    return _piece(v, np.eye(3), np.eye(3))


@lru_cache(maxsize=256)
def cylinder(radius: float, height: float, sides: int = CYLINDER_SIDES) -> Convex:
    """The cylinder (axis z, centred) as a prism whose faces are as far outside the cylinder at their
    middles as their edges are inside it."""
    c = math.cos(math.pi / sides)
    rv = 2.0 * radius / (1.0 + c)  # vertex radius: (rv + rv·c) / 2 = radius
    a = np.arange(sides) * 2.0 * math.pi / sides
    ring = np.stack([rv * np.cos(a), rv * np.sin(a), np.zeros(sides)], axis=1)
    v = np.concatenate([ring + [0, 0, -height / 2.0], ring + [0, 0, height / 2.0]])
    mid = a + math.pi / sides
    normals = np.concatenate([np.stack([np.cos(mid), np.sin(mid), np.zeros(sides)], axis=1), [[0, 0, 1]]])
    edges = np.concatenate([np.roll(ring, -1, axis=0) - ring, [[0, 0, 1]]])
    return _piece(v, normals, edges)


def polyhedron(vertices, faces) -> Convex:
    from .geometry import newell_normal

    v = np.asarray(vertices, float)
    normals, edges = [], []
    for f in faces:
        pts = v[list(f)]
        normals.append(newell_normal(pts))
        edges += [v[b] - v[a] for a, b in zip(f, tuple(f[1:]) + tuple(f[:1]))]
    return _piece(v, normals, edges)


def component_piece(c) -> Convex | None:
    """The convex piece of a world component (its own frame), None for an unknown shape."""
    if c.shape == "BOITE":
        return box(*c.size)
    if c.shape == "CYLINDRE":
        return cylinder(*c.size)
    if c.shape == "POLYEDRE":
        return polyhedron(c.vertices, c.faces)
    return None


def shape_piece(shape: str, size) -> Convex | None:
    if shape == "BOITE":
        return box(*size)
    if shape == "CYLINDRE":
        return cylinder(*size)
    return None


@dataclass(frozen=True, eq=False)
class Placed:
    """A convex piece placed in the world (an obstacle): its vertices, normals and edges there, its
    bounding sphere and its extent along each of its normals."""

    vertices: np.ndarray
    normals: np.ndarray
    edges: np.ndarray
    centre: np.ndarray
    radius: float
    low: np.ndarray  # (k,) min of the vertices along each normal
    high: np.ndarray


def place(piece: Convex, R: np.ndarray, t: np.ndarray) -> Placed:
    v = piece.vertices @ R.T + t
    n = piece.normals @ R.T
    proj = v @ n.T
    return Placed(v, n, piece.edges @ R.T, R @ piece.centre + t, piece.radius, proj.min(axis=0), proj.max(axis=0))


def depths(a: Convex, R: np.ndarray, t: np.ndarray, b: Placed, margin: float = 0.0) -> np.ndarray:
    """How deep ``a``, placed at each of the poses ``R`` (S, 3, 3), ``t`` (S, 3), overlaps ``b``: (S,)
    mm, positive for a penetration of that depth; zero or negative where they do not overlap (``-inf``
    where ``a``'s bounding sphere is more than ``margin`` away from ``b``'s, or from the slab of one of
    ``b``'s normals)."""
    S = len(t)
    out = np.full(S, -np.inf)
    centres = R @ a.centre + t
    reach = a.radius + margin
    near = np.linalg.norm(centres - b.centre, axis=1) < reach + b.radius
    proj = centres @ b.normals.T  # (S, kB)
    near &= np.all((proj > b.low - reach) & (proj < b.high + reach), axis=1)
    if not near.any():
        return out
    Rn, tn = R[near], t[near]
    m = len(tn)
    va = a.vertices @ Rn.transpose(0, 2, 1) + tn[:, None, :]  # (m, nA, 3)
    na = a.normals @ Rn.transpose(0, 2, 1)
    ea = a.edges @ Rn.transpose(0, 2, 1)
    cross = np.cross(ea[:, :, None, :], b.edges[None, None, :, :]).reshape(m, -1, 3)
    norm = np.linalg.norm(cross, axis=2)
    valid = norm > SAME_DIRECTION
    cross = cross / np.where(valid, norm, 1.0)[:, :, None]
    axes = np.concatenate([na, np.broadcast_to(b.normals, (m,) + b.normals.shape), cross], axis=1)  # (m, K, 3)
    ok = np.concatenate([np.ones((m, na.shape[1] + len(b.normals)), bool), valid], axis=1)
    pa = axes @ va.transpose(0, 2, 1)  # (m, K, nA)
    pb = axes @ b.vertices.T  # (m, K, nB)
    overlap = np.minimum(pa.max(axis=2) - pb.min(axis=2), pb.max(axis=2) - pa.min(axis=2))
    out[near] = np.where(ok, overlap, np.inf).min(axis=1)
    return out
