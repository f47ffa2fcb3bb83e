"""Transfer trajectories: joint paths timed with toppra under the URDF's velocity limits.

``joint_path(arm, start_q, tool_targets, mode)`` gives the joint waypoints of a move: LIBRE interpolates
in joint space between the inverse kinematics of each VIA pose and the target; CARTESIEN samples the
straight line (positions interpolated linearly, orientations by slerp) every ``CART_STEP_MM`` /
``CART_STEP_DEG`` and solves each sample from the previous one. ``time_path(waypoints, v_max, a_max)``
is the time-optimal parametrisation (toppra, seeded interpolation through the waypoints) sampled every
``dt``: positions and velocities per sample. The paths are :mod:`lmobj.compiler.arm`'s (shared with
the compiler's static checks, which sweep the same paths before the program runs); their names stay
importable from here.
"""

from __future__ import annotations

import numpy as np

from lmobj.compiler.arm import CART_STEP_DEG, CART_STEP_MM, joint_path, pose_steps, slerp_poses
from lmobj.compiler.tolerances import SAME_WAYPOINT

__all__ = ["ACCELERATION", "CART_STEP_DEG", "CART_STEP_MM", "joint_path", "pose_steps", "slerp_poses", "time_path"]

ACCELERATION = 4.0  # rad/s² (m/s² for prismatic joints): the default joint acceleration limit


def time_path(waypoints: list[np.ndarray], v_max: np.ndarray, a_max: np.ndarray, dt: float):
    """(positions, velocities): arrays (n, dof) sampled every ``dt`` along the waypoints, time-optimal
    under ``|qd| <= v_max`` and ``|qdd| <= a_max``."""
    kept = [waypoints[0]]
    for w in waypoints[1:]:
        if float(np.max(np.abs(w - kept[-1]))) > SAME_WAYPOINT:
            kept.append(w)
    if len(kept) == 1:
        return np.array(kept), np.zeros((1, len(kept[0])))
    import toppra as ta
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    pts = np.array(kept)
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
