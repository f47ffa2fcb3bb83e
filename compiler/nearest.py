"""The nearest solution of a situation, as one constrained problem (docs/solver.md, "Several relations").

The mover moves by ``x ↦ R (x − c) + c + v``: a rotation R about its centre c (the mean of the points of
its features in the relations) and a translation v. Among the motions under which every relation holds,
the nearest one has the smallest rotation, and among those the smallest motion of the mover's features
(thesis §3.5.1, rules 2 and 1). With c the features' mean, their motion is |(R − I)(p_i − c)|² summed
plus n |v|², so once R is chosen the rule is the smallest |v|.

**Rows.** Every relation is written as rows that all vanish exactly when it holds, each of the form

    g_j(R, v) = ⟨X_j, R⟩ + a_j · v − v · (R m_j) + k_j          (⟨X, R⟩ = Σ X_ik R_ik)

— linear in R for a given v and linear in v for a given R. Three templates give every relation:

* a moved point on a fixed carrier, ``e · (R (p − c) + c + v − q)`` for fixed unit vectors e (3 for a
  point, the 2 normals of a line, the normal of a plane);
* a moved direction, ``L (e · R d − s)`` (L, the situation's size, turns angles into millimetres);
* a fixed point on a moved carrier, ``(R m) · (q − R (p − c) − c − v)`` (the mover's line seen from its
  2 normals m, or its plane from its normal) — the only rows with the bilinear term.

Derivatives are taken in the local chart ``R ← exp([δ]×) R``, ``v ← v + dv``; first and second
derivatives of every row are closed forms (:meth:`Rows.eval`, :meth:`Rows.hessian`).

**Solving**, in this order, the first that applies giving the answer:

1. *a pure translation* (R = I) whenever one exists: the rows are then linear in v (least squares);
2. *closed forms* from the situation's direction pairs (line on line, plane on plane, frame on frame, and
   the direction between two points each put on a point): two independent pairs fix R (TRIAD, each sense
   of an unoriented pair tried); one pair leaves the one-parameter family R(φ) = Rot(e, φ) R₀ of
   rotations about the fixed direction (thesis table §3.6.2, "rotations about axes of a direction"), on
   which every row is affine in (sin φ, cos φ): the remaining relations select φ in closed form (rows
   linear in v) or by a bracketing scan of the circle (rows with the bilinear term), and the smallest
   rotation among the roots wins;
3. *the local solve* otherwise: Gauss–Newton onto the solutions from the pure translation's least-squares
   start, then a sequential quadratic programme on the solution set: Newton steps on the rotation
   3 − tr R with the exact Hessian of the Lagrangian in the directions that turn the mover, the smallest
   |v| in those that only translate it, each step projected back onto the solutions, within a trust
   region. Only when it finds no solution: the same from a few deterministic starts (each relation's
   own solution, then the 24 rotations of the cube, then 96 fixed rotations spread over the group),
   each rotation once; Gauss–Newton gives a start up when it stalls far from every solution (ten steps
   taking less than 1 % off rows a thousand times the accepted ones) or comes where an earlier start
   stalled, and when nothing solves the best of them is finished for the report. A least-squares
   minimum whose rows are within the accepted ones but not zero is kept while the relations' own
   solutions and the cube's rotations look for an exact solution (a situation consistent only to its
   written decimals has none, and keeps it).

An exact closed-form candidate (two direction pairs, or the closed-form roots of one pair's family)
whose rows stay that far from vanishing is refined by Gauss–Newton only when nothing else solves: every
solution's rotation is such a candidate, so refining it could only reach another candidate's solution.

Everything is written for 6 unknowns: the normal equations are split into their 3 × 3 rotation and
translation blocks, and the small symmetric matrices are factored in closed form, without a general
linear-algebra call per iteration.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

EPS_RANK = 1e-12  # an eigenvalue of JᵀJ below this fraction of its trace is zero (singular values: 1e-6)
GRID = 48  # samples of the circle of rotations when the remaining rows are bilinear
FAR = 1e6  # squared rows this many times the accepted ones are far from every solution
TRAP = 1e-2  # a start this near (rad, and this times L in mm) where an earlier one stalled goes there too
STALL = 10  # Gauss–Newton steps that reduce rows far from every solution by less than 1 % in all: a local minimum


# == 3-vectors and small matrices, written out ======================================================

def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _unit(a):
    n = math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    return (a[0] / n, a[1] / n, a[2] / n)


def _basis(e):
    """Two unit vectors normal to unit ``e`` and to each other: u = e × (the world axis least aligned
    with e), as :func:`.geometry.perpendicular`, and e × u."""
    ax, ay, az = abs(e[0]), abs(e[1]), abs(e[2])
    if ax <= ay and ax <= az:
        u = (0.0, e[2], -e[1])
    elif ay <= az:
        u = (-e[2], 0.0, e[0])
    else:
        u = (e[1], -e[0], 0.0)
    u = _unit(u)
    return u, _cross(e, u)


def _mat(q):
    """The rotation matrix (numpy) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(((1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)),
                     (2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)),
                     (2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y))))


def _quat(R) -> tuple:
    """The unit quaternion of a rotation matrix (Shepperd's method)."""
    m = R.tolist() if hasattr(R, "tolist") else R
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s)
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = 2.0 * math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2])
        q = ((m[2][1] - m[1][2]) / s, 0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s)
    elif m[1][1] > m[2][2]:
        s = 2.0 * math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2])
        q = ((m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1])
        q = ((m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


quaternion = _quat  # for the other modules


def _turn(q, d):
    """exp([d]×) applied before the rotation of q: the quaternion of exp([d]×) R(q)."""
    t = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    if t == 0.0:
        return q
    h = 0.5 * t
    c, s = math.cos(h), math.sin(h) / t
    a, b1, b2, b3 = c, s * d[0], s * d[1], s * d[2]
    w, x, y, z = q
    r = (a * w - b1 * x - b2 * y - b3 * z, a * x + b1 * w + b2 * z - b3 * y,
         a * y - b1 * z + b2 * w + b3 * x, a * z + b1 * y - b2 * x + b3 * w)
    n = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3])
    return (r[0] / n, r[1] / n, r[2] / n, r[3] / n)


def _rot_f(q) -> float:
    """3 − tr R = 4 sin²(θ/2): the rotation measure minimised (increasing with the angle θ)."""
    return 4.0 * (q[1] * q[1] + q[2] * q[2] + q[3] * q[3])


def _same_rotation(p, q) -> bool:
    """The same rotation to rounding (unit quaternions, either sign)."""
    return (max(abs(p[0] - q[0]), abs(p[1] - q[1]), abs(p[2] - q[2]), abs(p[3] - q[3])) <= 1e-14 or
            max(abs(p[0] + q[0]), abs(p[1] + q[1]), abs(p[2] + q[2]), abs(p[3] + q[3])) <= 1e-14)


def angle(q) -> float:
    s = math.sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return 2.0 * math.atan2(s, abs(q[0]))



def _largest_column(m00: float, m01: float, m02: float, m11: float, m12: float, m22: float) -> tuple:
    """The column of a symmetric 3×3 matrix with the largest diagonal entry (for a rank-1 matrix, or
    the adjugate of a rank-2 one, it lies along the matrix's single direction)."""
    if m00 >= m11 and m00 >= m22:
        return (m00, m01, m02)
    if m11 >= m22:
        return (m01, m11, m12)
    return (m02, m12, m22)

def _psd3(a, tau):
    """Rank, pseudo-inverse and orthonormal null vectors of a symmetric positive semi-definite 3 × 3
    matrix (nested sequences); eigenvalues below ``tau`` count as zero. Closed forms: the adjugate for
    rank 3, Cayley–Hamilton on the range (A⁺ = (tr A · (I − n nᵀ) − A) / c₂, n from the adjugate) for
    rank 2, u uᵀ / tr A for rank 1."""
    a00, a01, a02 = a[0][0], a[0][1], a[0][2]
    a11, a12, a22 = a[1][1], a[1][2], a[2][2]
    tr = a00 + a11 + a22
    if tr <= tau:
        return 0, ((0.0, 0.0, 0.0),) * 3, [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    c00 = a11 * a22 - a12 * a12
    c11 = a00 * a22 - a02 * a02
    c22 = a00 * a11 - a01 * a01
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c12 = a01 * a02 - a00 * a12
    c2 = c00 + c11 + c22
    det = a00 * c00 + a01 * c01 + a02 * c02
    if c2 > tau * tr and det > tau * c2:  # the middle eigenvalue is about c₂ / tr, the smallest det / c₂
        return 3, ((c00 / det, c01 / det, c02 / det), (c01 / det, c11 / det, c12 / det),
                   (c02 / det, c12 / det, c22 / det)), []
    if c2 > tau * tr:  # the middle one is about c₂ / tr
        # the adjugate of a rank-2 matrix is λ₁λ₂ n nᵀ: its largest column is along the null vector
        n = _unit(_largest_column(c00, c01, c02, c11, c12, c22))
        n0, n1, n2 = n
        # written out (a generator per entry cost more than the arithmetic); ``a`` may be symmetric only
        # to rounding, so each entry reads its own a[i][j]
        a10, a20, a21 = a[1][0], a[2][0], a[2][1]
        P = (((tr * (1.0 - n0 * n0) - a00) / c2, (tr * (0.0 - n0 * n1) - a01) / c2, (tr * (0.0 - n0 * n2) - a02) / c2),
             ((tr * (0.0 - n1 * n0) - a10) / c2, (tr * (1.0 - n1 * n1) - a11) / c2, (tr * (0.0 - n1 * n2) - a12) / c2),
             ((tr * (0.0 - n2 * n0) - a20) / c2, (tr * (0.0 - n2 * n1) - a21) / c2, (tr * (1.0 - n2 * n2) - a22) / c2))
        return 2, P, [n]
    u = _unit(_largest_column(a00, a01, a02, a11, a12, a22))
    u0, u1, u2 = u
    lam = a00 * u0 * u0 + a11 * u1 * u1 + a22 * u2 * u2 + 2.0 * (a01 * u0 * u1 + a02 * u0 * u2 + a12 * u1 * u2)
    P = ((u0 * u0 / lam, u0 * u1 / lam, u0 * u2 / lam), (u1 * u0 / lam, u1 * u1 / lam, u1 * u2 / lam),
         (u2 * u0 / lam, u2 * u1 / lam, u2 * u2 / lam))
    return 1, P, list(_basis(u))


def _mv(P, x):
    return (P[0][0] * x[0] + P[0][1] * x[1] + P[0][2] * x[2], P[1][0] * x[0] + P[1][1] * x[1] + P[1][2] * x[2],
            P[2][0] * x[0] + P[2][1] * x[1] + P[2][2] * x[2])


def _mm(A, B):
    return tuple(tuple(A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j] for j in range(3)) for i in range(3))


def _sym_solve(H, h, floor):
    """Newton's step −(H + σ I)⁻¹ h for a symmetric k × k H (k ≤ 3), σ ≥ 0 making it positive definite
    (σ = 0 when it is; otherwise the smallest eigenvalue is lifted to ``floor``)."""
    k = len(h)
    if k == 1:
        d = H[0][0]
        d = d if d > floor else max(abs(d), floor)
        return [-h[0] / d]
    if k == 2:
        a, b, c = H[0][0], H[0][1], H[1][1]
        lo = 0.5 * (a + c) - math.sqrt(0.25 * (a - c) ** 2 + b * b)
        s = 0.0 if lo > floor else floor - lo + abs(lo)
        a, c = a + s, c + s
        det = a * c - b * b
        return [-(c * h[0] - b * h[1]) / det, -(a * h[1] - b * h[0]) / det]
    a00, a01, a02, a11, a12, a22 = H[0][0], H[0][1], H[0][2], H[1][1], H[1][2], H[2][2]
    # the smallest eigenvalue, in closed form (the trigonometric solution of the characteristic cubic)
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    qm = (a00 + a11 + a22) / 3.0
    p2 = (a00 - qm) ** 2 + (a11 - qm) ** 2 + (a22 - qm) ** 2 + 2.0 * p1
    p = math.sqrt(p2 / 6.0)
    if p == 0.0:
        lo = qm
    else:
        b00, b11, b22 = (a00 - qm) / p, (a11 - qm) / p, (a22 - qm) / p
        b01, b02, b12 = a01 / p, a02 / p, a12 / p
        r = 0.5 * (b00 * (b11 * b22 - b12 * b12) - b01 * (b01 * b22 - b12 * b02) + b02 * (b01 * b12 - b11 * b02))
        phi = math.acos(max(-1.0, min(1.0, r))) / 3.0
        lo = qm + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    s = 0.0 if lo > floor else floor - lo + abs(lo)
    a00, a11, a22 = a00 + s, a11 + s, a22 + s
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    return [-(c00 * h[0] + c01 * h[1] + c02 * h[2]) / det, -(c01 * h[0] + c11 * h[1] + c12 * h[2]) / det,
            -(c02 * h[0] + c12 * h[1] + c22 * h[2]) / det]


# == the rows of a situation ========================================================================

def _rflat(q) -> list:
    """The 9 entries (row by row) of the rotation matrix of a unit quaternion."""
    w, x, y, z = q
    return [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w),
            2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w),
            2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)]


def _layout():
    """The 7 × 40 numbers of a row (its scaled Jacobian and itself, as coefficients of the features
    f = (R, v, 1, v ⊗ R)) as linear functions of the row's 16 numbers (X, a, k, m): T₀ + T₁ / L."""
    T0 = np.zeros((16, 7, 40))
    T1 = np.zeros((16, 7, 40))
    X = lambda i, j: 3 * i + j  # noqa: E731 - X's entry (i, j)
    for c in range(9):
        T0[c, 6, c] = 1.0  # ⟨X, R⟩
    for i in range(3):
        T0[9 + i, 6, 9 + i] = 1.0  # a · v
        T0[9 + i, 3 + i, 12] = 1.0  # J_v = a ...
        for m in range(3):
            T0[13 + m, 6, 13 + 12 * i + m] = -1.0  # − v_i R_im m_m
            T0[13 + m, 3 + i, 3 * i + m] = -1.0  # ... − R m
    T0[12, 6, 12] = 1.0  # k
    # J_δ: ⟨[e_k]×ᵀ X, R⟩, whose rows are (0, X₃, −X₂), (−X₃, 0, X₁), (X₂, −X₁, 0)
    for k, parts in enumerate((((1, 2, 1.0), (2, 1, -1.0)), ((0, 2, -1.0), (2, 0, 1.0)), ((0, 1, 1.0), (1, 0, -1.0)))):
        for row, src, sign in parts:
            for j in range(3):
                T1[X(src, j), k, 3 * row + j] = sign
    # ... and of −v·(R m): v × (R m), on the features v_p R_il
    for k, parts in enumerate((((1, 2, 1.0), (2, 1, -1.0)), ((2, 0, 1.0), (0, 2, -1.0)), ((0, 1, 1.0), (1, 0, -1.0)))):
        for p, i, sign in parts:
            for m in range(3):
                T1[13 + m, k, 13 + 9 * p + 3 * i + m] = sign
    T0, T1 = T0.reshape(16, 280), T1.reshape(16, 280)
    src, dst = np.nonzero((T0 != 0) | (T1 != 0))
    return src, dst, T0[src, dst], T1[src, dst]


_SRC, _DST, _COEF, _COEF_L = _layout()  # C[:, DST] = D[:, SRC] (COEF + COEF_L / L)
# ... as one gather: C = D[:, FROM] (T0 + T1 / L), D's rows ending in a 17th number, 0 (the entries no
# number feeds take it, times a zero coefficient: +0, as before). The 13 columns of the rows without the
# bilinear term apart (KEEP: those columns of the 7 × 40 layout).
_FROM = np.full(280, 16)
_FROM[_DST] = _SRC
_T0, _T1 = np.zeros(280), np.zeros(280)
_T0[_DST], _T1[_DST] = _COEF, _COEF_L
_KEEP = (np.arange(7)[:, None] * 40 + np.arange(13)).ravel()
_FROM13, _T0_13, _T1_13 = _FROM[_KEEP], _T0[_KEEP], _T1[_KEEP]


class Rows:
    """The relations as rows (see the module docstring), compiled once per solve.

    Every row, and every entry of its Jacobian, is linear in the 40 numbers
    f = (R₁₁ … R₃₃, v, 1, v ⊗ R): one product ``C f`` gives them all (``C``: 7 numbers per row, the
    scaled Jacobian [J_δ / L, J_v] and the row itself)."""

    def __init__(self, rels, directions_only: bool = False):
        n = len(rels)
        pts = [r.a.point.tolist() for r in rels]
        cx = cy = cz = 0.0
        for p in pts:
            cx += p[0]
            cy += p[1]
            cz += p[2]
        cx, cy, cz = cx / n, cy / n, cz / n
        self.c = (cx, cy, cz)
        xs, ys, zs = zip(*pts, *[r.b.point.tolist() for r in rels])  # every point's coordinates, by axis
        lo, hi = (min(xs), min(ys), min(zs)), (max(xs), max(ys), max(zs))
        L = max(10.0, hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2])  # the situation's size (mm)
        self.L = L
        size = max(L, -lo[0], -lo[1], -lo[2], hi[0], hi[1], hi[2])
        self.tol = 1e-13 * size  # a row this small is zero (double precision on coordinates of this size)
        lin, bil = [], []  # rows as (X₁₁ … X₃₃, a, k, m, 0): bilinear ones (m ≠ 0) apart
        # (mover's direction, fixed direction, the signs it may take onto the fixed one)
        pairs: list[tuple[Sequence[float], Sequence[float], tuple[float, ...]]] = []
        points = []

        def moved_point(e, p, q):
            if directions_only:
                return
            d0, d1, d2 = p[0] - cx, p[1] - cy, p[2] - cz
            e0, e1, e2 = e
            lin.append((e0 * d0, e0 * d1, e0 * d2, e1 * d0, e1 * d1, e1 * d2, e2 * d0, e2 * d1, e2 * d2, e0, e1, e2,
                        e0 * (cx - q[0]) + e1 * (cy - q[1]) + e2 * (cz - q[2]), 0.0, 0.0, 0.0, 0.0))

        def moved_direction(e, m, s):
            e0, e1, e2 = L * e[0], L * e[1], L * e[2]
            m0, m1, m2 = m
            lin.append((e0 * m0, e0 * m1, e0 * m2, e1 * m0, e1 * m1, e1 * m2, e2 * m0, e2 * m1, e2 * m2, 0.0, 0.0, 0.0,
                        -L * s, 0.0, 0.0, 0.0, 0.0))

        def moved_carrier(m, p, q):
            if directions_only:
                return
            w0, w1, w2 = q[0] - cx, q[1] - cy, q[2] - cz
            m0, m1, m2 = m
            bil.append((w0 * m0, w0 * m1, w0 * m2, w1 * m0, w1 * m1, w1 * m2, w2 * m0, w2 * m1, w2 * m2, 0.0, 0.0, 0.0,
                        -(m0 * (p[0] - cx) + m1 * (p[1] - cy) + m2 * (p[2] - cz)), m0, m1, m2, 0.0))

        E = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
        for r in rels:
            a, b, kind = r.a, r.b, r.type
            p, q = a.point.tolist(), b.point.tolist()
            if kind == "frame-frame":
                assert a.rotation is not None and b.rotation is not None  # frames
                Ra, Rb = a.rotation.tolist(), b.rotation.tolist()
                for u in E:
                    moved_point(u, p, q)
                for j in range(3):
                    col = (Ra[0][j], Ra[1][j], Ra[2][j])
                    for i in range(3):
                        moved_direction(E[i], col, Rb[i][j])
                    pairs.append((col, (Rb[0][j], Rb[1][j], Rb[2][j]), (1.0,)))
                continue
            d = None if a.direction is None else tuple(a.direction.tolist())
            e = None if b.direction is None else tuple(b.direction.tolist())
            if kind == "point-point":
                for u in E:
                    moved_point(u, p, q)
                points.append((p, q))
            elif kind == "point-line":
                for u in _basis(e):
                    moved_point(u, p, q)
            elif kind == "point-plane":
                moved_point(e, p, q)
            elif kind == "line-point":
                for u in _basis(d):
                    moved_carrier(u, p, q)
            elif kind == "line-line":
                assert d is not None and e is not None
                if r.oriented:
                    for i in range(3):
                        moved_direction(E[i], d, e[i])
                    pairs.append((d, e, (1.0,)))
                else:
                    for u in _basis(e):
                        moved_direction(u, d, 0.0)
                    pairs.append((d, e, (1.0, -1.0) if _dot(d, e) >= 0.0 else (-1.0, 1.0)))
                for u in _basis(e):
                    moved_point(u, p, q)
            elif kind == "line-plane":
                moved_direction(e, d, 0.0)
                moved_point(e, p, q)
            elif kind == "plane-point":
                moved_carrier(d, p, q)
            elif kind == "plane-line":
                moved_direction(e, d, 0.0)
                moved_carrier(d, p, q)
            elif kind == "plane-plane":
                assert d is not None and e is not None
                if r.faces:
                    for i in range(3):
                        moved_direction(E[i], d, -e[i])
                    pairs.append((d, e, (-1.0,)))
                else:
                    for u in _basis(e):
                        moved_direction(u, d, 0.0)
                    pairs.append((d, e, (1.0, -1.0) if _dot(d, e) >= 0.0 else (-1.0, 1.0)))
                moved_point(e, p, q)
            else:  # pragma: no cover - the checker refuses other combinations
                raise ValueError(kind)
        # two points each put on a point: the direction between them is a pair too
        if len(points) >= 2:
            best = None
            for i in range(len(points)):
                for j in range(i + 1, len(points)):
                    (p1, q1), (p2, q2) = points[i], points[j]
                    dp = (p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2])
                    dq = (q2[0] - q1[0], q2[1] - q1[1], q2[2] - q1[2])
                    nn = _dot(dp, dp)
                    if nn > (1e-6 * L) ** 2 and _dot(dq, dq) > (1e-6 * L) ** 2 and (best is None or nn > best[0]):
                        best = (nn, _unit(dp), _unit(dq))
            if best is not None:
                pairs.append((best[1], best[2], (1.0,)))
        self.pairs = pairs
        self.m1, self.nb = m1, nb = len(lin), len(bil)
        self.m = m = m1 + nb
        D = np.array(lin + bil, dtype=float).reshape(m, 17)
        self.X = D[:, :9]
        self.k = D[:, 12]
        self.av = D[:m1, 9:12]
        self.Mb = D[m1:, 13:16]
        if nb:
            self.C = (D.take(_FROM, axis=1) * (_T0 + _T1 * (1.0 / L))).reshape(7 * m, 40)
        else:  # no bilinear row: the 13 features (R, v, 1) alone
            self.C = (D.take(_FROM13, axis=1) * (_T0_13 + _T1_13 * (1.0 / L))).reshape(7 * m, 13)
        self.evals = 0
        self._pv = None  # translation_pinv's, once asked for

    def translation_pinv(self):
        """(AᵀA)⁺ (numpy) of the linear rows' translation coefficients A, once a solve: each family of
        rotations (one per sense of a direction pair) cancels the translation with it."""
        if self._pv is None:
            A = self.av
            Kvv = (A.T @ A).tolist()
            self._pv = np.array(_psd3(Kvv, EPS_RANK * max(1.0, Kvv[0][0] + Kvv[1][1] + Kvv[2][2]))[1])
        return self._pv

    # -- the rows and their derivatives ------------------------------------------------------------
    def eval(self, q, v):
        """[J_δ / L, J_v, g] (m × 7) at (q, v), and its Gram matrix (7 × 7, nested lists)."""
        self.evals += 1
        f = _rflat(q)
        vx, vy, vz = v
        if self.nb:  # v ⊗ R written out: three list comprehensions cost more than the 27 products
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = f
            f += (vx, vy, vz, 1.0,
                  vx * r0, vx * r1, vx * r2, vx * r3, vx * r4, vx * r5, vx * r6, vx * r7, vx * r8,
                  vy * r0, vy * r1, vy * r2, vy * r3, vy * r4, vy * r5, vy * r6, vy * r7, vy * r8,
                  vz * r0, vz * r1, vz * r2, vz * r3, vz * r4, vz * r5, vz * r6, vz * r7, vz * r8)
        else:
            f += (vx, vy, vz, 1.0)
        Jg = (self.C @ np.array(f)).reshape(self.m, 7)
        return Jg, (Jg.T @ Jg).tolist()

    def at(self, q, v):
        """The rows at (q, v) and their blocks."""
        Jg, K = self.eval(q, v)
        B = self.blocks(K)
        B.J = Jg
        return B

    def fit(self, q):
        """The least-squares translation for the rotation q (the one nearest 0) and the squared rows there
        (the rows are linear in v: g + J_v dv, exactly; the normal equations' residual would be too
        inaccurate to decide)."""
        Jg, K = self.eval(q, (0.0, 0.0, 0.0))
        v = self.blocks(K).least_squares_v((0.0, 0.0, 0.0))[0]
        g = Jg[:, 6] + Jg[:, 3:6] @ np.array(v)
        return v, float(g @ g)

    def hessian(self, q, v, lam) -> list:
        """The Hessian (6 × 6, scaled like the Jacobian) of the Lagrangian (3 − tr R) − λ·g at (q, v)."""
        L = self.L
        W = (lam @ self.X).tolist()  # Σ λ_j X_j
        Rl = _rflat(q)
        # the rows' part of the δδ block is M − tr(M) I, M = sym(W Rᵀ)
        WR = [[W[3 * i] * Rl[3 * j] + W[3 * i + 1] * Rl[3 * j + 1] + W[3 * i + 2] * Rl[3 * j + 2] for j in range(3)]
              for i in range(3)]
        trM = WR[0][0] + WR[1][1] + WR[2][2]
        w = q[0]
        xs = q[1:]
        H = [[0.0] * 6 for _ in range(6)]
        for i in range(3):
            for j in range(3):
                # 3 − tr(exp([δ]×) R) has the Hessian 2 (w² I − x xᵀ) (x: the quaternion's vector part)
                H[i][j] = 2.0 * ((w * w if i == j else 0.0) - xs[i] * xs[j]) - 0.5 * (WR[i][j] + WR[j][i]) + \
                    (trM if i == j else 0.0)
        if self.nb:
            n = (lam[self.m1:] @ self.Mb).tolist()
            u = (Rl[0] * n[0] + Rl[1] * n[1] + Rl[2] * n[2], Rl[3] * n[0] + Rl[4] * n[1] + Rl[5] * n[2],
                 Rl[6] * n[0] + Rl[7] * n[1] + Rl[8] * n[2])  # R Σ λ_j m_j
            vu = _dot(v, u)
            for i in range(3):
                for j in range(3):
                    H[i][j] += 0.5 * (v[i] * u[j] + u[i] * v[j]) - (vu if i == j else 0.0)
            # the δv block of −(v + dv)·(exp([δ]×) R m) is −[u]×: the Lagrangian's is +[u]×
            ux = ((0.0, -u[2], u[1]), (u[2], 0.0, -u[0]), (-u[1], u[0], 0.0))
            for i in range(3):
                for j in range(3):
                    H[i][3 + j] = H[3 + j][i] = ux[i][j] / L
        L2 = L * L
        for i in range(3):
            for j in range(3):
                H[i][j] /= L2
        return H

    # -- the normal equations, by 3 × 3 blocks -----------------------------------------------------
    def blocks(self, K):
        """The least-squares structure of [J | g]ᵀ[J | g]: ranks and pseudo-inverses of the translation
        block and of the rotation block's Schur complement, their null vectors, the Gauss–Newton step."""
        K0, K1, K2, K3, K4, K5 = K[0], K[1], K[2], K[3], K[4], K[5]
        tau = EPS_RANK * max(1.0, K0[0] + K1[1] + K2[2] + K3[3] + K4[4] + K5[5])
        rv, Pv, Nv = _psd3((K3[3:6], K4[3:6], K5[3:6]), tau)
        (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = Pv
        # Kdv Kvv⁺ (rows a, b, c) and the Schur complement S = Kdd − Kdv Kvv⁺ Kvd
        a0 = K0[3] * p00 + K0[4] * p10 + K0[5] * p20
        a1 = K0[3] * p01 + K0[4] * p11 + K0[5] * p21
        a2 = K0[3] * p02 + K0[4] * p12 + K0[5] * p22
        b0 = K1[3] * p00 + K1[4] * p10 + K1[5] * p20
        b1 = K1[3] * p01 + K1[4] * p11 + K1[5] * p21
        b2 = K1[3] * p02 + K1[4] * p12 + K1[5] * p22
        c0 = K2[3] * p00 + K2[4] * p10 + K2[5] * p20
        c1 = K2[3] * p01 + K2[4] * p11 + K2[5] * p21
        c2 = K2[3] * p02 + K2[4] * p12 + K2[5] * p22
        s00 = K0[0] - (a0 * K3[0] + a1 * K4[0] + a2 * K5[0])
        s01 = K0[1] - (a0 * K3[1] + a1 * K4[1] + a2 * K5[1])
        s02 = K0[2] - (a0 * K3[2] + a1 * K4[2] + a2 * K5[2])
        s11 = K1[1] - (b0 * K3[1] + b1 * K4[1] + b2 * K5[1])
        s12 = K1[2] - (b0 * K3[2] + b1 * K4[2] + b2 * K5[2])
        s22 = K2[2] - (c0 * K3[2] + c1 * K4[2] + c2 * K5[2])
        g3, g4, g5 = K3[6], K4[6], K5[6]
        sd0 = K0[6] - (a0 * g3 + a1 * g4 + a2 * g5)
        sd1 = K1[6] - (b0 * g3 + b1 * g4 + b2 * g5)
        sd2 = K2[6] - (c0 * g3 + c1 * g4 + c2 * g5)
        rs, Ps, Ns = _psd3(((s00, s01, s02), (s01, s11, s12), (s02, s12, s22)), tau)
        (q00, q01, q02), (q10, q11, q12), (q20, q21, q22) = Ps
        y0 = -(q00 * sd0 + q01 * sd1 + q02 * sd2)
        y1 = -(q10 * sd0 + q11 * sd1 + q12 * sd2)
        y2 = -(q20 * sd0 + q21 * sd1 + q22 * sd2)
        t0 = g3 + K3[0] * y0 + K3[1] * y1 + K3[2] * y2
        t1 = g4 + K4[0] * y0 + K4[1] * y1 + K4[2] * y2
        t2 = g5 + K5[0] * y0 + K5[1] * y1 + K5[2] * y2
        yv = (-(p00 * t0 + p01 * t1 + p02 * t2), -(p10 * t0 + p11 * t1 + p12 * t2), -(p20 * t0 + p21 * t1 + p22 * t2))
        return _Blocks(rv, Pv, Nv, rs, Ps, Ns, (y0, y1, y2), yv, K)


class _Blocks:
    __slots__ = ("rv", "Pv", "Nv", "rs", "Ps", "Ns", "yd", "yv", "K", "J")

    def __init__(self, rv, Pv, Nv, rs, Ps, Ns, yd, yv, K):
        self.rv, self.Pv, self.Nv, self.rs, self.Ps, self.Ns = rv, Pv, Nv, rs, Ps, Ns
        self.yd, self.yv, self.K = yd, yv, K

    @property
    def g2(self) -> float:
        return self.K[6][6]

    @property
    def dof(self) -> int:
        return 6 - self.rv - self.rs

    def least_squares_v(self, v):
        """v moved to the least-squares solution for this rotation, the one nearest 0 (the rows are
        linear in v); and the squared rows there, from the normal equations (approximate)."""
        K = self.K
        gv = (K[3][6], K[4][6], K[5][6])
        dv = _mv(self.Pv, gv)
        w = (v[0] - dv[0], v[1] - dv[1], v[2] - dv[2])
        for n in self.Nv:
            s = _dot(n, w)
            w = (w[0] - s * n[0], w[1] - s * n[1], w[2] - s * n[2])
        return w, max(0.0, K[6][6] - _dot(gv, dv))


# == the local solve ================================================================================

class _Local:
    """Gauss–Newton onto the solutions, then the sequential quadratic programme on them."""

    def __init__(self, rows: Rows, far2: float = math.inf):
        self.rows = rows
        self.L = rows.L
        self.far2 = far2  # squared rows this large are far from every solution
        self.traps: list[tuple] = []  # where earlier starts stalled (q, v), and rows still larger there (g2)

    def feasible(self, g2) -> bool:
        return g2 <= (self.rows.tol * 10.0) ** 2

    def reach(self, q, v, iterations=60):
        """Gauss–Newton (least-squares steps, the rotation at most 1 rad a step, halved until the rows
        decrease) from (q, v). Returns (q, v, blocks) where the rows stop decreasing."""
        rows, L = self.rows, self.L
        B = rows.at(q, v)
        history = []  # the squared rows after each step
        for _ in range(iterations):
            g2 = B.g2
            if g2 <= rows.tol ** 2:
                break
            history.append(g2)
            if g2 > self.far2 and len(history) > STALL and g2 >= 0.99 * history[-1 - STALL]:
                break  # stalled far from every solution: less than 1 % down in STALL steps
            yd, yv = B.yd, B.yv
            nd = math.sqrt(_dot(yd, yd)) / L
            alpha = 1.0 if nd <= 1.0 else 1.0 / nd
            for _ in range(8):
                qt = _turn(q, (alpha * yd[0] / L, alpha * yd[1] / L, alpha * yd[2] / L))
                vt = (v[0] + alpha * yv[0], v[1] + alpha * yv[1], v[2] + alpha * yv[2])
                Bt = rows.at(qt, vt)
                if Bt.g2 < g2:
                    break
                alpha *= 0.5
            else:
                return q, v, B
            step = alpha * math.sqrt(_dot(yd, yd) + _dot(yv, yv))
            q, v, B = qt, vt, Bt
            if self.traps and self._trapped(q, v, Bt.g2):
                break
            if step <= 1e-15 * L or Bt.g2 > 0.999999 * g2 and step <= 1e-9 * L:
                break
        return q, v, B

    def _trapped(self, q, v, g2) -> bool:
        """(q, v), with squared rows g2, is within TRAP (rad, and TRAP L mm) of where an earlier start
        stalled, and its rows are still larger than that trap's bound."""
        c2 = 1.0 - TRAP * TRAP / 8.0  # cos(TRAP / 2)
        r2 = (TRAP * self.L) ** 2
        for p, u, bound in self.traps:
            if g2 <= bound:
                continue
            d = abs(p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3])
            w = (v[0] - u[0], v[1] - u[1], v[2] - u[2])
            if d >= c2 and _dot(w, w) <= r2:
                return True
        return False

    def descend(self, q, v, B, iterations=40):
        """From a solution, the nearest one: Newton steps on 3 − tr R along the solutions in the directions
        that turn the mover (the exact Hessian of the Lagrangian), the smallest |v| in those that only
        translate it, each step projected back onto the solutions (Gauss–Newton) within a trust region.
        Returns (q, v, blocks, converged); not converged when the rotation decreases only as the
        translation grows without bound (the solutions reached are cut off from the nearest one)."""
        rows, L = self.rows, self.L
        radius = 0.5  # rad
        target = max(rows.tol ** 2, B.g2 * (1.0 + 1e-6))
        bound = (20.0 * L + 2.0 * math.sqrt(_dot(v, v))) ** 2
        for _ in range(iterations):
            y, pred = self._step(q, v, B)
            yd = y[:3]
            nd = math.sqrt(_dot(yd, yd)) / L
            if nd > radius:
                s = radius / nd
                y = [s * c for c in y]
                pred *= s
                yd = y[:3]
            if pred <= 1e-24 + 1e-15 * _rot_f(q):
                # the rotation is smallest: finish with the translation (the rows are linear in v)
                w = B.least_squares_v(v)[0]
                if max(abs(w[0] - v[0]), abs(w[1] - v[1]), abs(w[2] - v[2])) > 1e-13 * L:
                    Bw = rows.at(q, w)
                    if Bw.g2 <= target:
                        v, B = w, Bw
                return q, v, B, True
            qt = _turn(q, (yd[0] / L, yd[1] / L, yd[2] / L))
            vt = (v[0] + y[3], v[1] + y[4], v[2] + y[5])
            Bt = rows.at(qt, vt)
            for _ in range(4):  # back onto the solutions
                if Bt.g2 <= target:
                    break
                qt = _turn(qt, (Bt.yd[0] / L, Bt.yd[1] / L, Bt.yd[2] / L))
                vt = (vt[0] + Bt.yv[0], vt[1] + Bt.yv[1], vt[2] + Bt.yv[2])
                Bt = rows.at(qt, vt)
            if Bt.g2 <= target and _rot_f(qt) <= _rot_f(q) - 1e-4 * pred:
                q, v, B = qt, vt, Bt
                if _dot(v, v) > bound:
                    return q, v, B, False
                if nd >= 0.99 * radius:
                    radius = min(2.0 * radius, 2.0)
            else:
                radius *= 0.25
                if radius < 1e-12:
                    return q, v, B, True
        return q, v, B, True

    def _step(self, q, v, B):
        """The SQP step (scaled: [L δ, dv]) at (q, v) and the decrease of 3 − tr R it predicts."""
        rows, L = self.rows, self.L
        K = B.K
        yd, yv = list(B.yd), list(B.yv)
        pred = 0.0
        if B.rs < 3:
            # multipliers: Jᵀλ = ∇(3 − tr R) in least squares: ξ = (JᵀJ)⁺ ∇, λ = J ξ
            w, x1, x2, x3 = q
            fd = (4.0 * w * x1 / L, 4.0 * w * x2 / L, 4.0 * w * x3 / L)
            xd = _mv(B.Ps, fd)
            xv = _mv(B.Pv, tuple(K[3 + i][0] * xd[0] + K[3 + i][1] * xd[1] + K[3 + i][2] * xd[2] for i in range(3)))
            lam = B.J[:, :6] @ np.array((xd[0], xd[1], xd[2], -xv[0], -xv[1], -xv[2]))
            H = rows.hessian(q, v, lam)
            # the directions along the solutions that turn the mover: (n, −Kvv⁺ Kvd n), n ∈ null(S)
            T = []
            for n in B.Ns:
                t = _mv(B.Pv, tuple(K[3 + i][0] * n[0] + K[3 + i][1] * n[1] + K[3 + i][2] * n[2] for i in range(3)))
                T.append((n[0], n[1], n[2], -t[0], -t[1], -t[2]))
            y0 = yd + yv
            g0 = (fd[0], fd[1], fd[2], 0.0, 0.0, 0.0)
            Hy = [g0[i] + sum(H[i][j] * y0[j] for j in range(6)) for i in range(6)]
            HT = [[sum(H[i][j] * t[j] for j in range(6)) for i in range(6)] for t in T]
            h = [sum(t[i] * Hy[i] for i in range(6)) for t in T]
            k = len(T)
            Haa = [[sum(T[a][i] * HT[b][i] for i in range(6)) for b in range(k)] for a in range(k)]
            z = _sym_solve(Haa, h, 2e-8 / (L * L))
            pred = -sum(h[a] * z[a] for a in range(k)) - 0.5 * sum(
                z[a] * Haa[a][b] * z[b] for a in range(k) for b in range(k))
            for a, t in enumerate(T):
                for i in range(3):
                    yd[i] += z[a] * t[i]
                    yv[i] += z[a] * t[3 + i]
        # the translation: the smallest |v + dv| along the directions that only translate the mover
        for n in B.Nv:
            s = n[0] * (v[0] + yv[0]) + n[1] * (v[1] + yv[1]) + n[2] * (v[2] + yv[2])
            yv = [yv[0] - s * n[0], yv[1] - s * n[1], yv[2] - s * n[2]]
        return yd + yv, max(pred, 0.0)


# == closed forms ===================================================================================

_I3 = np.eye(3)  # only read (np.eye costs a few µs a call)


def _align(d, e):
    """The smallest rotation (numpy) turning unit d onto unit e; a half turn about e × (the world axis
    least aligned with d) when they are opposite."""
    c = _dot(d, e)
    ax = _cross(d, e)
    s = math.sqrt(_dot(ax, ax))
    if s <= 1e-12:
        if c > 0.0:
            return np.eye(3)
        u = _basis(d)[0]
        return 2.0 * np.outer(u, u) - np.eye(3)
    k = (ax[0] / s, ax[1] / s, ax[2] / s)
    K = np.array(((0.0, -k[2], k[1]), (k[2], 0.0, -k[0]), (-k[1], k[0], 0.0)))
    return _I3 + s * K + (1.0 - c) * (K @ K)


def _triad(d1, d2, e1, e2):
    """R with R d1 = e1 and R (d1 × d2) ∥ e1 × e2 (exact when the two pairs agree)."""
    a = _unit(_cross(d1, d2))
    b = _unit(_cross(e1, e2))
    Fd = np.array((d1, a, _cross(d1, a))).T
    Fe = np.array((e1, b, _cross(e1, b))).T
    return Fe @ Fd.T


def _candidates(rows: Rows):
    """The rotations the closed forms propose (numpy matrices); None when the situation has no direction
    pair."""
    pairs = rows.pairs
    if not pairs:
        return None
    best = None
    for i in range(len(pairs)):
        for j in range(i + 1, len(pairs)):
            c = _cross(pairs[i][0], pairs[j][0])
            n = _dot(c, c)
            if best is None or n > best[0]:
                best = (n, i, j)
    if best is not None and best[0] > 1e-12:
        _, i, j = best
        (d1, e1, s1), (d2, e2, s2) = pairs[i], pairs[j]
        out = []
        for a in s1:
            for b in s2:
                f1 = (a * e1[0], a * e1[1], a * e1[2])
                f2 = (b * e2[0], b * e2[1], b * e2[2])
                if abs(_dot(d1, d2) - _dot(f1, f2)) <= 1e-3:
                    out.append(_triad(d1, d2, f1, f2))
        return out
    d, e, signs = pairs[0]
    out = []
    for s in signs:
        out += _family(rows, d, (s * e[0], s * e[1], s * e[2]))
    return out


def _family(rows: Rows, d, e):
    """Rotations R(φ) = Rot(e, φ) R₀ (R₀ d = e) under which the rows can all vanish."""
    R0 = _align(d, e)
    K = np.array(((0.0, -e[2], e[1]), (e[2], 0.0, -e[0]), (-e[1], e[0], 0.0)))
    M1 = K @ R0  # R(φ) = M0 + sin φ M1 + cos φ M2
    M2 = -(K @ M1)
    M0 = R0 - M2
    P = rows.X @ np.array((M0.reshape(9), M1.reshape(9), M2.reshape(9))).T  # (m, 3)
    P[:, 0] += rows.k
    tr1, tr2 = float(M1[0, 0] + M1[1, 1] + M1[2, 2]), float(M2[0, 0] + M2[1, 1] + M2[2, 2])
    m1 = rows.m1
    tol = (rows.tol * 10.0) ** 2

    def at(phi):
        return M0 + math.sin(phi) * M1 + math.cos(phi) * M2

    phi_smallest = math.atan2(tr1, tr2)  # the smallest rotation of the family: tr R(φ) largest
    if rows.nb == 0:
        A = rows.av
        C = P - A @ (rows.translation_pinv() @ (A.T @ P))  # the part of the rows no translation can cancel
        G = (C.T @ C).tolist()
        g11, g12, g22 = G[1][1], G[1][2], G[2][2]
        det = g11 * g22 - g12 * g12
        if det > 1e-12 * (g11 + g22) ** 2 and g11 + g22 > tol:
            # C₁, C₂ independent: (sin φ, cos φ) is the least-squares solution of C₁ s + C₂ c = −C₀
            s = -(g22 * G[1][0] - g12 * G[2][0]) / det
            c = -(g11 * G[2][0] - g12 * G[1][0]) / det
            return [at(math.atan2(s, c))] if abs(math.hypot(s, c) - 1.0) <= 1e-3 else []
        if g11 + g22 > tol:
            # C₁ ∥ C₂: one condition α sin φ + β cos φ + γ = 0 along their direction
            col = 1 if g11 >= g22 else 2
            nrm = math.sqrt(G[col][col])
            al, be, ga = G[col][1] / nrm, G[col][2] / nrm, G[col][0] / nrm
            x = -ga / math.hypot(al, be)
            if abs(x) > 1.0 + 1e-6:
                return []
            phi0, da = math.atan2(al, be), math.acos(max(-1.0, min(1.0, x)))
            return [at(phi0 + da), at(phi0 - da)]
        return [at(phi_smallest)] if G[0][0] <= tol + 1e-24 * (G[0][0] + 1.0) else []
    # rows with the bilinear term: the translation's coefficients depend on φ too. When the family's
    # smallest rotation is a solution it is the answer; else scan the circle for the roots
    smallest = at(phi_smallest)
    if rows.fit(_quat(smallest))[1] <= tol:
        return [smallest]
    phis, S = _CIRCLE  # S: the rows (1, sin φ, cos φ) of the samples
    b = S @ P.T  # (G, m)
    A = np.empty((GRID, rows.m, 3))
    A[:, :m1] = rows.av[None]
    U = (rows.Mb @ np.hstack((M0.T, M1.T, M2.T))).reshape(rows.nb, 3, 3)  # U[j, k] = M_k m_j
    A[:, m1:] = -(S @ U.transpose(1, 0, 2).reshape(3, rows.nb * 3)).reshape(GRID, rows.nb, 3)
    At = A.transpose(0, 2, 1)  # batched products (einsum is slower on arrays this small)
    N = At @ A
    r = At @ b[:, :, None]
    N += (1e-12 * (N[:, 0, 0] + N[:, 1, 1] + N[:, 2, 2]) + 1e-300)[:, None, None] * _I3
    x = np.linalg.solve(N, -r)
    res = (A @ x)[:, :, 0] + b
    res = (res * res).sum(axis=1).tolist()
    top = max(res)
    out = []
    for k in range(GRID):
        if res[k] <= res[k - 1] and res[k] <= res[(k + 1) % GRID] and res[k] < 0.25 * top:
            out.append(_Approx(at(phis[k])))
    return out


def _circle():
    phis = np.arange(GRID) * (2.0 * math.pi / GRID)
    return phis.tolist(), np.stack((np.ones(GRID), np.sin(phis), np.cos(phis)), axis=1)


_CIRCLE = _circle()


class _Approx:
    """A rotation near a root of the family's rows (a sample of the circle): Gauss–Newton finishes it."""

    __slots__ = ("R",)

    def __init__(self, R):
        self.R = R


# == the driver =====================================================================================

@lru_cache(maxsize=1)
def _cube_rotations() -> tuple:
    """The 24 rotations that map the cube onto itself (quaternions): the last starting points but one."""
    out = []
    for perm in ((0, 1, 2), (1, 2, 0), (2, 0, 1), (1, 0, 2), (0, 2, 1), (2, 1, 0)):
        for signs in ((1, 1, 1), (1, -1, -1), (-1, 1, -1), (-1, -1, 1), (-1, 1, 1), (1, -1, 1), (1, 1, -1),
                      (-1, -1, -1)):
            R = np.zeros((3, 3))
            for i, (j, sgn) in enumerate(zip(perm, signs)):
                R[i, j] = sgn
            if np.linalg.det(R) > 0:
                out.append(_quat(R))
    return tuple(out)


@lru_cache(maxsize=1)
def _spread_rotations(n: int = 96) -> tuple:
    """``n`` rotations spread over the whole group, always the same (a fixed-seed sample, so the solver
    stays deterministic): the starts of last resort, where the cube's rotations all lead to local
    minima (a consistent four-relation situation found by the property tests needs a 125° turn)."""
    rng = np.random.default_rng(20261215)
    out = []
    for _ in range(n):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        out.append(tuple(float(x) for x in (q if q[0] >= 0 else -q)))
    return tuple(out)


class Found:
    """What :func:`nearest` found: the rotation (quaternion and matrix), the translation of the centre c,
    the degrees of freedom left, whether every row vanishes within the accepted tolerance (``feasible``)
    and how it was found."""

    __slots__ = ("q", "R", "v", "c", "dof", "feasible", "how", "g2", "evals")

    def __init__(self, q, v, c, B, feasible, how, evals):
        self.q, self.R, self.v, self.c = q, _mat(q), np.array(v, dtype=float), np.array(c, dtype=float)
        self.dof, self.feasible, self.how, self.g2, self.evals = B.dof, feasible, how, B.g2, evals


def nearest(rels, seeds=(), accept2: float | None = None) -> Found:
    """The nearest solution (module docstring). ``seeds`` (rotation matrices, or a function giving them) are
    where the local solve starts again when it fails from the pure translation; ``accept2`` the squared
    rows still accepted as a solution. Without a solution: the best least-squares motion found."""
    rows = Rows(rels)
    limit = max(accept2 or 0.0, (rows.tol * 10.0) ** 2)  # the squared rows accepted
    far2 = FAR * limit
    local = _Local(rows, far2)
    c = rows.c
    q0 = (1.0, 0.0, 0.0, 0.0)
    # 1. a pure translation
    start_v, g2 = rows.fit(q0)
    if local.feasible(g2):
        return Found(q0, start_v, c, rows.at(q0, start_v), True, "translation", rows.evals)
    tried = []  # least-squares results, for the report when nothing solves
    far: list[tuple] = []  # exact closed-form candidates left unrefined
    # 2. closed forms from direction pairs
    cands = _candidates(rows)
    if cands:
        found: list[tuple[float, float, tuple, Sequence[float]]] = []  # (angle, |v|², q, v)
        exact = [_quat(R) for R in cands if not isinstance(R, _Approx)]
        approx = sorted((_quat(R.R) for R in cands if isinstance(R, _Approx)), key=angle)
        for k, q in enumerate(exact + approx):
            if k >= len(exact) and found and angle(q) > min(f[0] for f in found) + 2.0 * math.pi / GRID:
                break  # a root near a sample turns by at most the samples' spacing more than it
            v, g2 = rows.fit(q)
            if not local.feasible(g2):
                if k < len(exact) and g2 > far2:
                    # every solution's rotation is an exact candidate (two pairs fix R up to their senses;
                    # one pair and the closed-form roots of the rest): refining one whose rows stay far
                    # from vanishing can only reach another candidate's solution (refined last, when
                    # nothing else solves)
                    far.append((q, v))
                    continue
                q, v, B = local.reach(q, v)
                if B.g2 > limit:
                    tried.append((B.g2, q, v, B))
                    continue
                v = B.least_squares_v(v)[0]
            found.append((round(angle(q), 12), _dot(v, v), q, v))
        if found:
            found.sort(key=lambda t: (t[0], t[1]))
            _, _, q, v = found[0]
            B = rows.at(q, v)
            return Found(q, v, c, B, B.g2 <= limit, "closed form", rows.evals)
    # 3. the local solve from the pure translation, else from each relation's own solution, else from the
    # rotations of the cube, else from rotations spread over the group
    def starts():
        yield q0, start_v, False
        for R in (seeds() if callable(seeds) else seeds):
            yield _quat(R), None, False
        for q in _cube_rotations():
            yield q, None, False
        for q in _spread_rotations():
            yield q, None, True
    unbounded = []  # solutions from which the rotation decreases only as the translation grows
    seen: list[tuple] = []  # the rotations started from: a start again from one of them goes where it went
    inexact = None  # the first solution within the accepted rows but not exact, while others look further
    exact2 = (rows.tol * 10.0) ** 2
    for k, (q, vs, spread) in enumerate(starts()):
        if spread and inexact is not None:
            break  # the relations' own solutions and the cube's rotations found no exact solution
        if any(_same_rotation(q, p) for p in seen):
            continue
        seen.append(q)
        q, v, B = local.reach(q, rows.fit(q)[0] if vs is None else vs)
        if B.g2 > limit:
            tried.append((B.g2, q, v, B))
            if B.g2 > local.far2:
                local.traps.append((q, v, local.far2))
            continue
        if B.g2 > exact2 and inexact is not None:
            continue  # another inexact one: the first is kept
        q1, v1, B1, converged = local.descend(q, v, B)
        how = "local" if k == 0 else "local, another start"
        if converged and B1.g2 > exact2 and inexact is None:
            # a least-squares minimum within the accepted rows: an exact solution may lie elsewhere (a
            # situation consistent only to its written decimals has none, and keeps this one)
            inexact = Found(q1, v1, c, B1, True, how, rows.evals)
            local.traps.append((q, v, exact2))
            continue
        if converged:
            return Found(q1, v1, c, B1, True, how, rows.evals)
        unbounded.append((q, v, B))
    if inexact is not None:
        inexact.evals = rows.evals
        return inexact
    if unbounded:  # no start leads to a nearest solution: the first solution reached
        q, v, B = unbounded[0]
        return Found(q, v, c, B, True, "local, unbounded", rows.evals)
    local.traps = []  # what is left is finished to the end
    for q, v in far:
        q, v, B = local.reach(q, v)
        if B.g2 <= limit:
            v = B.least_squares_v(v)[0]
            return Found(q, v, c, rows.at(q, v), True, "closed form", rows.evals)
        tried.append((B.g2, q, v, B))
    g2, q, v, B = min(tried, key=lambda t: t[0])
    local.far2 = math.inf  # the nearest motion, to the end: the report names the conflicting relations
    q, v, B = local.reach(q, v)
    if B.g2 <= limit:  # pragma: no cover - a stalled start that was a solution after all
        return Found(q, v, c, B, True, "local, another start", rows.evals)
    return Found(q, v, c, B, False, "least squares", rows.evals)
