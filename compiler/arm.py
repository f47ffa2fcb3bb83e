"""The robot's kinematics with Pinocchio, shared by the static checks (:mod:`.static_checks`) and the
simulator (``lmobj.runtime``): forward kinematics, Jacobians, damped least-squares inverse kinematics,
the joint waypoints of a transfer, and the collision geometry of the gripper. Pinocchio is imported
when an :class:`Arm` is built, never by importing this module; pybullet, toppra and rerun never.

``Arm(robot)`` wraps the world's ``Robot`` (URDF, base pose, tool link, tool frame). Joint vectors are
the *arm joints* of the description, in its order, in radians (metres for prismatic joints); poses are
``tool2world`` in millimetres. ``ik(target, q0)`` is damped least squares on the SE(3) error of the
tool frame, started from ``q0`` (so successive small moves stay on one branch), clamped to the URDF's
limits; it raises :class:`Unreachable` when it cannot reach ``target`` within ``tol_mm``/``tol_rad``.

``joint_path(arm, start_q, start, tool_targets, mode)`` gives the joint waypoints of a move: LIBRE
interpolates in joint space between the inverse kinematics of each VIA pose and the target; CARTESIEN
samples the straight line (positions interpolated linearly, orientations by slerp) every
``CART_STEP_MM`` / ``CART_STEP_DEG`` and solves each sample from the previous one.

``gripper_pieces(robot)`` is the collision geometry of the links on the sensor's side of the wrist —
the links the simulator makes collide (``runtime/sim.py``) — as (shape, size, piece2tool) triples.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from functools import lru_cache

import numpy as np

from . import codes
from .geometry import Pose, concat
from .diagnostics import Diagnostic, LanguageError, Severity
from .robot import RobotError
from .tolerances import IK_DAMPING, IK_MM, IK_RAD, SMALL_ROTATION_RAD, ZERO

CART_STEP_MM = 5.0
CART_STEP_DEG = 3.0


class Unreachable(Exception):
    """No joint vector within the limits puts the tool frame at the target; the message says how close.
    ``target`` is the pose asked for, ``distance_mm`` / ``angle_deg`` how far the closest pose found is,
    ``q`` that pose's joint vector."""

    def __init__(self, message: str, target: Pose | None = None, distance_mm: float = math.inf,
                 angle_deg: float = math.inf, q: np.ndarray | None = None):
        super().__init__(message)
        self.target, self.distance_mm, self.angle_deg, self.q = target, distance_mm, angle_deg, q


@lru_cache(maxsize=8)
def _pin_model(urdf: str):
    import pinocchio as pin

    try:
        return pin.buildModelFromUrdf(urdf)
    except (ValueError, RuntimeError) as e:  # what Pinocchio's URDF parser raises on a file it refuses
        raise RobotError(f"cannot build the kinematics of URDF `{urdf}`: {e}") from None


class Arm:
    def __init__(self, robot):
        import pinocchio as pin

        self.pin = pin
        desc = robot.description
        try:
            self.model = _pin_model(desc.urdf)
        except RobotError as e:
            raise LanguageError(Diagnostic(Severity.ERROR, codes.UNUSABLE_ROBOT, str(e),
                                           robot.urdf_span or robot.span)) from None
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

    def fk_batch(self, qs) -> tuple[np.ndarray, np.ndarray]:
        """tool2world (mm) at each joint vector of ``qs`` (S, dof), as rotations (S, 3, 3) and
        translations (S, 3): :meth:`fk` for many configurations at once. A chain of one-axis revolute and
        prismatic joints (what Pinocchio makes of an URDF's revolute and prismatic joints) is composed
        with numpy from Pinocchio's joint placements and axes; any other, one configuration at a time."""
        qs = np.asarray(qs, float).reshape(-1, self.dof)
        chain = self._chain()
        if chain is None:
            R, t = self._fk_loop(qs)
        else:
            S = len(qs)
            R = np.broadcast_to(np.eye(3), (S, 3, 3)).copy()
            t = np.zeros((S, 3))

            def times(R, M):  # R[s] @ M for a constant 3×3 M (one matrix product, not S small ones)
                return (R.reshape(-1, 3) @ M).reshape(S, 3, 3)

            for P, axis, revolute, column in chain:
                t = t + R.reshape(-1, 3).dot(P.t).reshape(S, 3)
                R = times(R, P.R)
                if column is None:  # not an arm joint: at its neutral value, zero
                    continue
                q = qs[:, column]
                if revolute:  # Rodrigues: R · (I + sin q K + (1 − cos q) K²)
                    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
                    R = R + np.sin(q)[:, None, None] * times(R, K) + (1 - np.cos(q))[:, None, None] * times(R, K @ K)
                else:
                    t = t + R.reshape(-1, 3).dot(axis).reshape(S, 3) * q[:, None]
            P = self._tool_placement
            t, R = t + R.reshape(-1, 3).dot(P.t).reshape(S, 3), times(R, P.R)
            t = t * 1000.0
        tcp, base = self.tcp2link, self.base2world
        S = len(t)
        R_tool = (R.reshape(-1, 3) @ tcp.R).reshape(S, 3, 3)  # tcp2base = link2base ∘ tcp2link
        t_tool = R.reshape(-1, 3).dot(tcp.t).reshape(S, 3) + t
        return np.einsum("ij,sjk->sik", base.R, R_tool, optimize=True), t_tool @ base.R.T + base.t

    def _fk_loop(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        pin = self.pin
        full = pin.neutral(self.model)
        R, t = np.empty((len(qs), 3, 3)), np.empty((len(qs), 3))
        for i, q in enumerate(qs):
            full[self.idx_q] = q
            pin.forwardKinematics(self.model, self.data, full)
            m = pin.updateFramePlacement(self.model, self.data, self.frame)
            R[i], t[i] = m.rotation, m.translation
        return R, t * 1000.0

    def _chain(self):
        """(placement in the parent joint (m), unit axis, revolute, column of ``q`` or None) from the root
        to the tool link's joint, or None when a joint of it is not a one-axis revolute or prismatic one."""
        if hasattr(self, "_chain_cache"):
            return self._chain_cache
        pin, model = self.pin, self.model
        frame = model.frames[self.frame]
        columns = {self.idx_q[i]: i for i in range(self.dof)}
        chain, j = [], frame.parentJoint
        try:
            while j > 0:
                joint = model.joints[j]
                data = joint.createData()
                joint.calc(data, pin.neutral(model))
                S = np.asarray(data.S, float).reshape(6, -1)
                if joint.nq != 1 or joint.nv != 1:
                    raise ValueError(joint.shortname())
                v, w = S[:3, 0], S[3:, 0]
                revolute = float(np.linalg.norm(w)) > 0.5
                if revolute == (float(np.linalg.norm(v)) > ZERO):  # a helical joint, or no axis
                    raise ValueError(joint.shortname())
                axis = w if revolute else v
                placement = model.jointPlacements[j]
                chain.append((Pose(np.array(placement.rotation), np.array(placement.translation)),
                              axis / np.linalg.norm(axis), revolute, columns.get(joint.idx_q)))
                j = model.parents[j]
        except (ValueError, AttributeError, TypeError):
            chain = None
        self._chain_cache = None if chain is None else chain[::-1]
        self._tool_placement = Pose(np.array(frame.placement.rotation), np.array(frame.placement.translation))
        return self._chain_cache

    def ik(self, target: Pose, q0: np.ndarray, *, tol_mm: float = IK_MM, tol_rad: float = IK_RAD,
           iterations: int = 200) -> np.ndarray:
        """A joint vector putting the tool frame at ``target`` (tool2world, mm), near ``q0``."""
        pin = self.pin
        # the tool link's target in the base frame, metres
        link2world = concat(self.tcp2link.inverse(), target)
        link2base = concat(link2world, self.base2world.inverse())
        goal = pin.SE3(link2base.R, link2base.t / 1000.0)
        q = np.clip(np.asarray(q0, float), self.lower, self.upper)
        damping = IK_DAMPING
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
        distance, angle = float(np.linalg.norm(err[:3]) * 1000.0), math.degrees(float(np.linalg.norm(err[3:])))
        raise Unreachable(f"the tool frame cannot reach ({', '.join(f'{v:.1f}' for v in target.t)}) mm: "
                          f"{distance:.2f} mm and {angle:.2f}° away at best within the joint limits",
                          target, distance, angle, q)

    def link_to_tool(self, link: str) -> Pose | None:
        """link2tool (mm) of a URDF link, at the neutral configuration (None: no such link)."""
        pin = self.pin
        if not self.model.existFrame(link):
            return None
        self.pin.framesForwardKinematics(self.model, self.data, pin.neutral(self.model))
        m, tool = self.data.oMf[self.model.getFrameId(link)], self.data.oMf[self.frame]
        link2base = Pose(np.array(m.rotation), np.array(m.translation) * 1000.0)
        toollink2base = Pose(np.array(tool.rotation), np.array(tool.translation) * 1000.0)
        return concat(concat(link2base, toollink2base.inverse()), self.tcp2link.inverse())


# -- paths -----------------------------------------------------------------------------------------

def slerp_poses(a: Pose, b: Pose, n: int) -> Iterator[Pose]:
    """``n`` poses from ``a`` (excluded) to ``b`` (included) on the straight line, one at a time: a path to
    a target a kilometre away stops at the first pose out of reach, without making the billions after it."""
    qa, qb = a.quaternion(), b.quaternion()
    if float(np.dot(qa, qb)) < 0:
        qb = -qb
    dot = min(1.0, float(np.dot(qa, qb)))
    theta = math.acos(dot)
    for i in range(1, n + 1):
        s = i / n
        if theta < SMALL_ROTATION_RAD:
            q = qa
        else:
            q = (math.sin((1 - s) * theta) * qa + math.sin(s * theta) * qb) / math.sin(theta)
        yield Pose.from_quaternion(q, (1 - s) * a.t + s * b.t)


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


# -- the gripper's collision geometry --------------------------------------------------------------

def _origin(el) -> Pose:
    """An URDF ``<origin xyz rpy>`` (metres, radians) as a pose in mm."""
    if el is None:
        return Pose.identity()
    xyz = [float(v) for v in (el.get("xyz") or "0 0 0").split()]
    r, p, y = [float(v) for v in (el.get("rpy") or "0 0 0").split()]
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    R = np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                  [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                  [-sp, cp * sr, cp * cr]])
    return Pose(R, np.array(xyz) * 1000.0)


def sensor_side_links(urdf: str, arm_joints: tuple[str, ...]) -> list[str]:
    """The links the simulator makes collide: below the wrist sensor's joint (the first joint named
    ``…ft…`` or ``…sensor…``, else the last arm joint), except the links of the other movable joints
    (the fingers)."""
    root = ET.parse(urdf).getroot()
    joints: list[tuple[str, str, str, str]] = []  # (name, type, parent link, child link)
    for j in root.findall("joint"):
        parent, child = j.find("parent"), j.find("child")
        if parent is None or child is None:
            continue
        name, kind, parent_link, child_link = j.get("name"), j.get("type"), parent.get("link"), child.get("link")
        if name is not None and kind is not None and parent_link is not None and child_link is not None:
            joints.append((name, kind, parent_link, child_link))  # (yourdfpy refuses a URDF without them: E403)
    sensor = next((j for j in joints if "ft" in j[0].lower() or "sensor" in j[0].lower()), None)
    if sensor is None:
        sensor = next((j for j in joints if j[0] == arm_joints[-1]), None) if arm_joints else None
    if sensor is None:
        return []
    movable = {j[0] for j in joints if j[1] != "fixed" and j[0] not in arm_joints}
    out, frontier = [], [sensor]
    while frontier:
        j = frontier.pop(0)
        if j[0] not in movable:
            out.append(j[3])
        frontier += [k for k in joints if k[2] == j[3]]
    return out


def gripper_pieces(robot, arm: Arm) -> list[tuple[str, str, tuple, Pose]]:
    """(link, shape, size, piece2tool) of the collision geometry of the sensor-side links: BOITE
    (dx, dy, dz) or CYLINDRE (radius, height), mm. Spheres and meshes are left out."""
    desc = robot.description
    try:
        root = ET.parse(desc.urdf).getroot()
        links = sensor_side_links(desc.urdf, tuple(j.name for j in desc.arm_joints))
    except (ET.ParseError, OSError, AttributeError):
        return []
    by_name = {link.get("name"): link for link in root.findall("link")}
    out = []
    for name in links:
        link, link2tool = by_name.get(name), arm.link_to_tool(name)
        if link is None or link2tool is None:
            continue
        for col in link.findall("collision"):
            geo = col.find("geometry")
            if geo is None:
                continue
            place = concat(_origin(col.find("origin")), link2tool)
            box, cyl = geo.find("box"), geo.find("cylinder")
            try:
                if box is not None:
                    dims = box.get("size")
                    if dims is None:  # (yourdfpy refuses such a URDF: E403)
                        continue
                    size = tuple(float(v) * 1000.0 for v in dims.split())
                    out.append((name, "BOITE", size, place))
                elif cyl is not None:
                    radius, length = cyl.get("radius"), cyl.get("length")
                    if radius is None or length is None:
                        continue
                    out.append((name, "CYLINDRE", (float(radius) * 1000.0, float(length) * 1000.0), place))
            except (TypeError, ValueError):
                continue
    return out
