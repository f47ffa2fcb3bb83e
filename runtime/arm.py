"""The robot's kinematics for the runtime, with Pinocchio: forward kinematics, Jacobians and inverse
kinematics of the tool frame.

``Arm(robot)`` wraps the world's ``Robot`` (URDF, base pose, tool link, tool frame). Joint vectors are
the *arm joints* of the description, in its order, in radians (metres for prismatic joints); poses are
``tool2world`` in millimetres. ``ik(target, q0)`` is damped least squares on the SE(3) error of the
tool frame, started from ``q0`` (so successive small moves stay on one branch), clamped to the URDF's
limits; it raises :class:`Unreachable` when it cannot reach ``target`` within ``tol_mm``/``tol_rad``.
"""

from __future__ import annotations

import math

import numpy as np

from lmobj.compiler.geometry import Pose, concat


class Unreachable(Exception):
    """No joint vector within the limits puts the tool frame at the target; the message says how close."""


class Arm:
    def __init__(self, robot):
        import pinocchio as pin

        self.pin = pin
        desc = robot.description
        self.model = pin.buildModelFromUrdf(desc.urdf)
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(desc.tool_link)
        self.idx_q = [self.model.joints[self.model.getJointId(j.name)].idx_q for j in desc.arm_joints]
        self.idx_v = [self.model.joints[self.model.getJointId(j.name)].idx_v for j in desc.arm_joints]
        self.lower = np.array([math.radians(j.lower) if j.type != "prismatic" else j.lower / 1000 for j in desc.arm_joints])
        self.upper = np.array([math.radians(j.upper) if j.type != "prismatic" else j.upper / 1000 for j in desc.arm_joints])
        self.velocity = np.array([j.velocity for j in desc.arm_joints])
        self.base2world = robot.base2world
        self.tcp2link = robot.tcp2link
        self.types = [j.type for j in desc.arm_joints]
        self.dof = len(self.idx_q)

    def from_program(self, values) -> np.ndarray:
        """A program's joint coordinates (degrees, mm) as a joint vector."""
        return np.array([v / 1000.0 if t == "prismatic" else math.radians(v) for v, t in zip(values, self.types)])

    def _full(self, q: np.ndarray) -> np.ndarray:
        full = self.pin.neutral(self.model)
        full[self.idx_q] = q
        return full

    def _link2base(self, q: np.ndarray):
        self.pin.framesForwardKinematics(self.model, self.data, self._full(q))
        return self.data.oMf[self.frame]

    def fk(self, q: np.ndarray) -> Pose:
        """tool2world (mm) at joint vector ``q``."""
        m = self._link2base(q)
        link2base = Pose(np.array(m.rotation), np.array(m.translation) * 1000.0)
        return concat(concat(self.tcp2link, link2base), self.base2world)

    def ik(self, target: Pose, q0: np.ndarray, *, tol_mm: float = 1e-3, tol_rad: float = 1e-5,
           iterations: int = 200) -> np.ndarray:
        """A joint vector putting the tool frame at ``target`` (tool2world, mm), near ``q0``."""
        pin = self.pin
        # the tool link's target in the base frame, metres
        link2world = concat(self.tcp2link.inverse(), target)
        link2base = concat(link2world, self.base2world.inverse())
        goal = pin.SE3(link2base.R, link2base.t / 1000.0)
        q = np.clip(np.asarray(q0, float), self.lower, self.upper)
        damping = 1e-6
        for _ in range(iterations):
            current = self._link2base(q)
            err = pin.log6(current.actInv(goal)).vector  # in the link frame
            if np.linalg.norm(err[:3]) * 1000.0 < tol_mm and np.linalg.norm(err[3:]) < tol_rad:
                return q
            J = pin.computeFrameJacobian(self.model, self.data, self._full(q), self.frame, pin.LOCAL)[:, self.idx_v]
            dq = J.T @ np.linalg.solve(J @ J.T + damping * np.eye(6), err)
            step = float(np.max(np.abs(dq)))
            if step > 0.3:
                dq *= 0.3 / step
            q = np.clip(q + dq, self.lower, self.upper)
        current = self._link2base(q)
        err = pin.log6(current.actInv(goal)).vector
        raise Unreachable(f"the tool frame cannot reach ({', '.join(f'{v:.1f}' for v in target.t)}) mm: "
                          f"{np.linalg.norm(err[:3]) * 1000.0:.2f} mm and {math.degrees(np.linalg.norm(err[3:])):.2f}° "
                          "away at best within the joint limits")
