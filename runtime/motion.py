"""Transfer trajectories: joint paths timed with toppra under the URDF's velocity limits.

``joint_path(arm, start_q, tool_targets, mode)`` gives the joint waypoints of a move: LIBRE interpolates
in joint space between the inverse kinematics of each VIA pose and the target; CARTESIEN samples the
straight line (positions interpolated linearly, orientations by slerp) every ``CART_STEP_MM`` /
``CART_STEP_DEG`` and solves each sample from the previous one. ``time_path(waypoints, v_max, a_max)``
is the time-optimal parametrisation (toppra, seeded interpolation through the waypoints) sampled every
``dt``: positions and velocities per sample.
"""

from __future__ import annotations

import math

import numpy as np

from lmobj.compiler.geometry import Pose

CART_STEP_MM = 5.0
CART_STEP_DEG = 3.0
ACCELERATION = 4.0  # rad/s² (m/s² for prismatic joints): the default joint acceleration limit


def slerp_poses(a: Pose, b: Pose, n: int) -> list[Pose]:
    """``n`` poses from ``a`` (excluded) to ``b`` (included) on the straight line."""
    qa, qb = a.quaternion(), b.quaternion()
    if float(np.dot(qa, qb)) < 0:
        qb = -qb
    dot = min(1.0, float(np.dot(qa, qb)))
    theta = math.acos(dot)
    out = []
    for i in range(1, n + 1):
        s = i / n
        if theta < 1e-9:
            q = qa
        else:
            q = (math.sin((1 - s) * theta) * qa + math.sin(s * theta) * qb) / math.sin(theta)
        out.append(Pose.from_quaternion(q, (1 - s) * a.t + s * b.t))
    return out


def pose_steps(a: Pose, b: Pose, step_mm: float, step_deg: float) -> int:
    dist = float(np.linalg.norm(b.t - a.t))
    cos = max(-1.0, min(1.0, (float(np.trace(a.R.T @ b.R)) - 1.0) / 2.0))
    ang = math.degrees(math.acos(cos))
    return max(1, int(math.ceil(max(dist / step_mm, ang / step_deg))))


def joint_path(arm, q0: np.ndarray, start: Pose, targets: list[Pose], mode: str) -> list[np.ndarray]:
    """Joint waypoints from ``q0`` (tool at ``start``) through ``targets`` (the last is the goal)."""
    waypoints = [np.asarray(q0, float)]
    q, here = waypoints[0], start
    for target in targets:
        if mode == "CARTESIEN":
            for pose in slerp_poses(here, target, pose_steps(here, target, CART_STEP_MM, CART_STEP_DEG)):
                q = arm.ik(pose, q)
                waypoints.append(q)
        else:
            q = arm.ik(target, q)
            waypoints.append(q)
        here = target
    return waypoints


def time_path(waypoints: list[np.ndarray], v_max: np.ndarray, a_max: np.ndarray, dt: float):
    """(positions, velocities): arrays (n, dof) sampled every ``dt`` along the waypoints, time-optimal
    under ``|qd| <= v_max`` and ``|qdd| <= a_max``."""
    pts = [waypoints[0]]
    for w in waypoints[1:]:
        if float(np.max(np.abs(w - pts[-1]))) > 1e-7:
            pts.append(w)
    if len(pts) == 1:
        return np.array(pts), np.zeros((1, len(pts[0])))
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    pts = np.array(pts)
    # path parameter: cumulative joint distance, so the spline does not overshoot between close points
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    s /= s[-1]
    path = ta.SplineInterpolator(s, pts, bc_type="clamped")
    pc_vel = constraint.JointVelocityConstraint(np.stack([-v_max, v_max], axis=1))
    pc_acc = constraint.JointAccelerationConstraint(np.stack([-a_max, a_max], axis=1))
    instance = algo.TOPPRA([pc_vel, pc_acc], path, gridpoints=np.linspace(0, 1, min(200, 20 * len(pts)) + 1),
                           parametrizer="ParametrizeConstAccel")
    traj = instance.compute_trajectory(0, 0)
    if traj is None:  # toppra found no parametrisation: fall back to a slow constant-speed traversal
        duration = float(np.max(np.sum(np.abs(np.diff(pts, axis=0)), axis=0) / (0.25 * v_max)))
        ts = np.arange(0.0, duration + dt, dt)
        q = np.array([path(min(1.0, t / duration)) for t in ts])
        return q, np.gradient(q, dt, axis=0)
    ts = np.arange(0.0, traj.duration + dt, dt)
    ts[-1] = min(ts[-1], traj.duration)
    return np.asarray(traj(ts)), np.asarray(traj(ts, 1))
