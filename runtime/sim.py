"""The simulated cell: the world's solids and the robot in PyBullet, and the wrist force/torque sensor.

``SimWorld(world, client, true_poses)`` builds, in the PyBullet physics server ``client`` (metres,
kilograms, seconds inside; millimetres and newtons outside), one body per solid of ``world`` — a
compound of its components (BOITE → box, CYLINDRE → cylinder, POLYEDRE → convex hull), static when the
solid is FIXE, else dynamic with the density of aluminium — at the solid's *true* pose, and the robot
from its URDF. Conventions the rest of :mod:`lmobj.runtime` relies on:

- The robot's base is free and pinned by a ``JOINT_FIXED`` constraint (pybullet 3.2.7 gives no contact
  response to a fixed-base multibody against a static body). The arm joints are position-controlled
  with the URDF's effort limits.
- Only the links on the sensor's side of the wrist collide (the gripper body); the fingers are drawn, not
  collided: the grasp is the rigid attachment of thesis §4.1.1 (a ``JOINT_FIXED`` constraint from the
  tool link to the object at their relative pose when the gripper closes).
- The wrist sensor reads the wrench of the contact forces PyBullet computes on the *mover* (the sensor's
  links, the held object and what is assembled to it) from everything else, in the tool frame, about
  the tool frame's origin: N and N·m, the force the environment exerts on the tool (so pressing down
  along the tool's +z reads a negative Fz, §4.3.1's signed thresholds). Never from the model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lmobj.compiler.geometry import Pose, concat
from lmobj.compiler.tolerances import REST_M_S, REST_RAD_S, ZERO

MM = 1 / 1000  # metres per millimetre
DENSITY = 2700.0  # kg/m³ (aluminium) for movable solids
FRICTION = 0.3
CONTACT_STIFFNESS = 5.0e4  # N/m per body
CONTACT_DAMPING = 1.0e3  # N·s/m
TIME_STEP = 1.0 / 500.0  # s
SOLVER_ITERATIONS = 120
CONSTRAINT_ERP = 0.8  # joints and welds: with 120 iterations a grasp slips 0.011 mm and turns 0.05° under 50 N
WELD_FORCE = 5.0e4  # N: the most a grasp or ASSEMBLER weld transmits


def to_bullet(pose: Pose) -> tuple[list[float], list[float]]:
    """(position m, quaternion x y z w) of a pose in mm."""
    w, x, y, z = pose.quaternion()
    return [float(v) * MM for v in pose.t], [float(x), float(y), float(z), float(w)]


def from_bullet(pos, orn) -> Pose:
    x, y, z, w = orn
    return Pose.from_quaternion((w, x, y, z), np.asarray(pos, float) / MM)


@dataclass
class Body:
    """A solid's PyBullet body. ``com2solid``: PyBullet reports the pose of the centre of mass."""

    name: str
    uid: int  # the body whose pose is the solid's
    com2solid: Pose  # its base's centre of mass in the solid's frame
    uids: tuple = ()  # every body of the solid (a FIXE solid has one per component)


@dataclass
class RobotBody:
    uid: int
    arm: list[int]  # PyBullet joint indices of the arm joints, in the description's order
    fingers: list[int]
    tool_link: int
    sensor_links: list[int]  # the links on the sensor's side of the wrist (they collide)
    efforts: list[float]


def _hull_volume(verts: np.ndarray, faces) -> tuple[float, np.ndarray]:
    """Volume and centroid of a closed polyhedron (faces counter-clockwise seen from outside)."""
    ref = verts.mean(axis=0)
    vol, acc = 0.0, np.zeros(3)
    for f in faces:
        for i in range(1, len(f) - 1):
            a, b, c = verts[f[0]] - ref, verts[f[i]] - ref, verts[f[i + 1]] - ref
            v = float(np.dot(a, np.cross(b, c))) / 6.0
            vol += v
            acc += v * (a + b + c) / 4.0
    if abs(vol) < ZERO:
        return 0.0, ref
    return abs(vol), ref + acc / vol


class SimWorld:
    """The world's solids and the robot in one PyBullet client (see the module docstring)."""

    def __init__(self, world, client: int, true_poses: dict[str, Pose]):
        import pybullet as p

        self.p, self.client, self.world = p, client, world
        self.time = 0.0
        p.resetSimulation(physicsClientId=client)
        p.setGravity(0, 0, -9.81, physicsClientId=client)
        p.setTimeStep(TIME_STEP, physicsClientId=client)
        # the grasp is the rigid link of thesis §4.1.1: stiff constraints (erp) and enough solver iterations
        # that a weld does not yield under the loads of a contact (tests/test_runtime.py measures it)
        p.setPhysicsEngineParameter(numSolverIterations=SOLVER_ITERATIONS, erp=CONSTRAINT_ERP, physicsClientId=client)
        self.bodies: dict[str, Body] = {}
        tool = world.robot.tool
        for solid in world.solids:
            if solid is tool or not solid.components:
                continue
            self.bodies[solid.name] = self._add_solid(solid, true_poses[solid.name])
        self.robot = self._add_robot(world.robot)
        # object -> (constraint: None for a solid without a body, solid or None: the tool)
        self.welds: dict[str, tuple[int | None, str | None]] = {}
        self.held: str | None = None

    # -- building ----------------------------------------------------------------------------------
    def _shape(self, c, in_solid: bool) -> tuple[int, float, np.ndarray]:
        """(collision shape, volume mm³, centroid mm). ``in_solid``: the shape sits at the component's pose
        in its solid's frame, and so does the centroid; else both are in the component's own frame (a
        link placed at that pose). A hull is built from vertices already placed, never with a collision
        frame: a framed shape becomes a compound, whose collision margin cannot be changed."""
        p, cid = self.p, self.client
        place = c.pose if in_solid else Pose.identity()
        if c.shape == "POLYEDRE":  # convex (the world checker requires it): its hull is the shape
            verts = np.asarray(c.vertices, float)
            uid = p.createCollisionShape(p.GEOM_MESH, vertices=(place.apply(verts) * MM).tolist(),
                                         physicsClientId=cid)
            vol, cen = _hull_volume(verts, c.faces)
            return uid, vol, place.apply(cen)
        frame = dict(zip(("collisionFramePosition", "collisionFrameOrientation"), to_bullet(place)))
        if c.shape == "BOITE":
            dx, dy, dz = c.size
            uid = p.createCollisionShape(p.GEOM_BOX, halfExtents=[dx / 2 * MM, dy / 2 * MM, dz / 2 * MM],
                                         physicsClientId=cid, **frame)
            return uid, dx * dy * dz, place.t.copy()
        r, h = c.size  # CYLINDRE
        uid = p.createCollisionShape(p.GEOM_CYLINDER, radius=r * MM, height=h * MM, physicsClientId=cid, **frame)
        return uid, math.pi * r * r * h, place.t.copy()

    def _dynamics(self, uid: int, link: int, shape: str) -> None:
        # PyBullet gives a hull an outward collision margin (about 1 mm here), which would close goujon's
        # 0.5 mm clearance; it can be removed from a body's base shape only, not from a link's
        margin = {"collisionMargin": 0.0} if shape == "POLYEDRE" else {}
        # friction anchors: a contact's friction holds the point where it was made (static friction);
        # without them a part resting on the table creeps at a steady 0.03 mm/s and turns 0.09°/s about
        # the vertical (a grasp after a few seconds took it 0.13 mm and 0.37° from where it was put)
        self.p.changeDynamics(uid, link, lateralFriction=FRICTION, contactStiffness=CONTACT_STIFFNESS,
                              contactDamping=CONTACT_DAMPING, linearDamping=0.0, angularDamping=0.0,
                              frictionAnchor=1, physicsClientId=self.client, **margin)

    def _add_solid(self, solid, solid2world: Pose) -> Body:
        """A FIXE solid: one static body per component, each at the solid's pose. A movable solid: one
        multibody, a component the base (a hull if it has one) and the others fixed links (a second hull,
        as a link, keeps PyBullet's margin)."""
        p, cid = self.p, self.client
        pos, orn = to_bullet(solid2world)
        if solid.is_fixed:
            uids = []
            for c in solid.components:
                shape, _, _ = self._shape(c, True)
                uid = p.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, basePosition=pos,
                                        baseOrientation=orn, physicsClientId=cid)
                self._dynamics(uid, -1, c.shape)
                uids.append(uid)
            return Body(solid.name, uids[0], Pose.identity(), tuple(uids))
        # a hull, if there is one, is the base: only a base's collision margin can be removed
        components = sorted(solid.components, key=lambda c: c.shape != "POLYEDRE")
        parts = [(c, *self._shape(c, i == 0)) for i, c in enumerate(components)]
        masses = [DENSITY * v / 1e9 for _, _, v, _ in parts]  # each component's mass at its centroid
        c0, shape0, _, com0 = parts[0]
        links = parts[1:]
        uid = p.createMultiBody(
            baseMass=masses[0], baseCollisionShapeIndex=shape0,
            baseInertialFramePosition=[float(v) * MM for v in com0],
            basePosition=pos, baseOrientation=orn,
            linkMasses=masses[1:],
            linkCollisionShapeIndices=[s for _, s, _, _ in links],
            linkVisualShapeIndices=[-1] * len(links),
            linkPositions=[to_bullet(c.pose)[0] for c, _, _, _ in links],
            linkOrientations=[to_bullet(c.pose)[1] for c, _, _, _ in links],
            linkInertialFramePositions=[[float(v) * MM for v in cen] for _, _, _, cen in links],
            linkInertialFrameOrientations=[[0, 0, 0, 1]] * len(links),
            linkParentIndices=[0] * len(links), linkJointTypes=[p.JOINT_FIXED] * len(links),
            linkJointAxis=[[0, 0, 1]] * len(links), physicsClientId=cid)
        for link, (c, _, _, _) in enumerate(parts, start=-1):
            self._dynamics(uid, link, c.shape)
        return Body(solid.name, uid, Pose.from_translation(com0), (uid,))

    def _add_robot(self, robot) -> RobotBody:
        """The URDF on a free base pinned by a fixed constraint; arm joints position-controlled."""
        from lmobj.compiler.robot import resolve_urdf

        p, cid = self.p, self.client
        desc = robot.description
        path, _ = resolve_urdf(robot.urdf_spec, robot.base_dir, robot.roots)
        pos, orn = to_bullet(robot.base2world)
        uid = p.loadURDF(str(path), pos, orn, useFixedBase=False, flags=p.URDF_USE_INERTIA_FROM_FILE,
                         physicsClientId=cid)
        # §: pinned base (see the module docstring); the constraint holds the base's link frame
        com = p.getDynamicsInfo(uid, -1, physicsClientId=cid)[3]
        pin_id = p.createConstraint(uid, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [-c for c in com], pos,
                                    childFrameOrientation=orn, physicsClientId=cid)
        p.changeConstraint(pin_id, maxForce=1e6, physicsClientId=cid)
        names = {}
        children = {}
        parent_of = {}
        for j in range(p.getNumJoints(uid, physicsClientId=cid)):
            info = p.getJointInfo(uid, j, physicsClientId=cid)
            names[info[1].decode()] = j
            children[info[12].decode()] = j  # link name -> its index (= the joint's index)
            parent_of[j] = info[16]
        arm = [names[jt.name] for jt in desc.arm_joints]
        tool_link = children.get(desc.tool_link, -1)
        sensor_joint = next((names[n] for n in names if "ft" in n.lower() or "sensor" in n.lower()), arm[-1])

        def descends(link: int, ancestor: int) -> bool:
            while link >= 0:
                if link == ancestor:
                    return True
                link = parent_of[link]
            return False

        movable = [j for j in names.values()
                   if p.getJointInfo(uid, j, physicsClientId=cid)[2] != p.JOINT_FIXED and j not in arm]
        sensor_links = [j for j in names.values() if descends(j, sensor_joint) and j not in movable]
        for link in range(-1, p.getNumJoints(uid, physicsClientId=cid)):
            if link in sensor_links:
                p.changeDynamics(uid, link, lateralFriction=FRICTION, contactStiffness=CONTACT_STIFFNESS,
                                 contactDamping=CONTACT_DAMPING, frictionAnchor=1, physicsClientId=cid)
            else:  # the arm and the fingers do not collide (module docstring)
                p.setCollisionFilterGroupMask(uid, link, 0, 0, physicsClientId=cid)
        efforts = [jt.effort if math.isfinite(jt.effort) else 300.0 for jt in desc.arm_joints]
        for j in list(names.values()):  # no default velocity motors fighting ours
            p.setJointMotorControl2(uid, j, p.VELOCITY_CONTROL, force=0, physicsClientId=cid)
        return RobotBody(uid, arm, movable, tool_link, sensor_links, efforts)

    # -- robot state ---------------------------------------------------------------------------------
    def joint_values(self) -> np.ndarray:
        """Measured arm joint positions (rad, m)."""
        states = self.p.getJointStates(self.robot.uid, self.robot.arm, physicsClientId=self.client)
        return np.array([s[0] for s in states])

    def reset_joints(self, q: np.ndarray) -> None:
        for j, v in zip(self.robot.arm, q):
            self.p.resetJointState(self.robot.uid, j, float(v), 0.0, physicsClientId=self.client)
        self.command(q)

    def command(self, q: np.ndarray, qd: np.ndarray | None = None) -> None:
        """Position targets for the arm joints (held until the next command)."""
        p = self.p
        n = len(self.robot.arm)
        p.setJointMotorControlArray(self.robot.uid, self.robot.arm, p.POSITION_CONTROL,
                                    targetPositions=[float(v) for v in q],
                                    targetVelocities=[float(v) for v in (qd if qd is not None else np.zeros(n))],
                                    forces=self.robot.efforts, positionGains=[0.2] * n, velocityGains=[1.0] * n,
                                    physicsClientId=self.client)

    def fingers(self, closed: bool) -> None:
        p = self.p
        for j in self.robot.fingers:
            info = p.getJointInfo(self.robot.uid, j, physicsClientId=self.client)
            target = info[8] if closed else info[9]  # lower limit: closed; upper: open
            p.setJointMotorControl2(self.robot.uid, j, p.POSITION_CONTROL, targetPosition=target,
                                    force=info[10] if info[10] > 0 else 20.0, physicsClientId=self.client)

    def link_pose(self) -> Pose:
        """link2world of the tool link, measured."""
        st = self.p.getLinkState(self.robot.uid, self.robot.tool_link, computeForwardKinematics=True,
                                 physicsClientId=self.client)
        return from_bullet(st[4], st[5])

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.p.stepSimulation(physicsClientId=self.client)
        self.time += n * TIME_STEP

    def settle(self, names, *, first: int = 50, at_most: int = 500, chunk: int = 25) -> None:
        """``first`` steps, then more (``chunk`` at a time, ``at_most`` in all) until the solids ``names``
        are at rest: below 0.1 mm/s and 1e-3 rad/s (with friction anchors a part resting on a support
        does not creep). A part put down onto its support from above falls, then rises out of the
        contact's penetration for about a third of a second."""
        self.step(first)
        done = first
        while done < at_most and not all(self._at_rest(name) for name in names):
            self.step(chunk)
            done += chunk

    def _at_rest(self, name: str) -> bool:
        linear, angular = self.p.getBaseVelocity(self.bodies[name].uid, physicsClientId=self.client)
        return math.hypot(*linear) < REST_M_S and math.hypot(*angular) < REST_RAD_S

    # -- solids --------------------------------------------------------------------------------------
    def solid_pose(self, name: str) -> Pose:
        """solid2world, true (from the simulation)."""
        b = self.bodies[name]
        pos, orn = self.p.getBasePositionAndOrientation(b.uid, physicsClientId=self.client)
        return concat(b.com2solid.inverse(), from_bullet(pos, orn))

    def _com_pose(self, uid: int, link: int) -> Pose:
        if link == -1:
            return from_bullet(*self.p.getBasePositionAndOrientation(uid, physicsClientId=self.client))
        st = self.p.getLinkState(uid, link, computeForwardKinematics=True, physicsClientId=self.client)
        return from_bullet(st[0], st[1])

    def attach(self, obj: str, to: str | None, *, shift: Pose | None = None, tool2world: Pose | None = None) -> None:
        """Weld ``obj`` at its current relative pose to the tool link (``to`` None) or to solid ``to``.
        ``shift`` (a grasp error, in the tool frame ``tool2world``) first moves the part in the gripper."""
        p, cid = self.p, self.client
        cons = None
        if obj in self.bodies and (to is None or to in self.bodies):  # a solid without components has no body
            child = self.bodies[obj]
            if shift is not None and tool2world is not None:
                part = self.solid_pose(obj)  # tool · shift · (part in the tool)
                moved = concat(concat(concat(part, tool2world.inverse()), shift), tool2world)
                pos, orn = to_bullet(concat(child.com2solid, moved))
                p.resetBasePositionAndOrientation(child.uid, pos, orn, physicsClientId=cid)
            if to is None:
                parent_uid, parent_link = self.robot.uid, self.robot.tool_link
            else:
                parent_uid, parent_link = self.bodies[to].uid, -1
            rel = concat(self._com_pose(child.uid, -1), self._com_pose(parent_uid, parent_link).inverse())
            pos, orn = to_bullet(rel)  # the child's centre of mass in the parent's centre-of-mass frame
            cons = p.createConstraint(parent_uid, parent_link, child.uid, -1, p.JOINT_FIXED, [0, 0, 0], pos,
                                      [0, 0, 0], parentFrameOrientation=orn, physicsClientId=cid)
            p.changeConstraint(cons, maxForce=WELD_FORCE, physicsClientId=cid)
        self.welds[obj] = (cons, to)
        if to is None:
            self.held = obj
        if self.held is not None and self.held in self.carried():
            for name in self.carried():
                self._robot_collisions(name, False)

    def detach(self, obj: str) -> None:
        """Undo the weld of ``obj`` (a release when it is the held object)."""
        group = self.carried()
        cons, _ = self.welds.pop(obj, (None, None))
        if cons is not None:
            self.p.removeConstraint(cons, physicsClientId=self.client)
        if self.held == obj:
            self.held = None
        for name in group - self.carried():
            self._robot_collisions(name, True)

    def _robot_collisions(self, obj: str, enable: bool) -> None:
        if obj not in self.bodies:
            return
        for link in self.robot.sensor_links:
            self.p.setCollisionFilterPair(self.robot.uid, self.bodies[obj].uid, link, -1, int(enable),
                                          physicsClientId=self.client)

    def carried(self) -> set[str]:
        """The held object and what is welded to it, transitively."""
        if self.held is None:
            return set()
        out, frontier = {self.held}, [self.held]
        while frontier:
            cur = frontier.pop()
            for obj, (_, to) in self.welds.items():
                for x, y in ((to, obj), (obj, to)):
                    if x == cur and y is not None and y not in out:
                        out.add(y)
                        frontier.append(y)
        return out

    # -- the wrist sensor ----------------------------------------------------------------------------
    def wrench(self, tool2world: Pose) -> np.ndarray:
        """(Fx Fy Fz Mx My Mz): N and N·m, tool frame, the environment's action on the mover.

        Contacts are read unfiltered, in the order PyBullet stores them: there the normal force acts on
        body A along the normal on B and the two friction forces act on A along their directions. (A
        query filtered with ``bodyA`` swaps the bodies and flips the normal but not the friction
        directions, which would give friction the wrong sign.)"""
        p, cid = self.p, self.client
        robot = self.robot.uid
        carried = {self.bodies[n].uid for n in self.carried() if n in self.bodies}
        sensor_links = set(self.robot.sensor_links)

        def on_mover(uid: int, link: int) -> bool:
            return uid in carried or (uid == robot and link in sensor_links)

        points, forces = [], []
        for c in p.getContactPoints(physicsClientId=cid):
            a, b = on_mover(c[1], c[3]), on_mover(c[2], c[4])
            if a == b or (c[1] == robot and c[2] in carried) or (c[2] == robot and c[1] in carried):
                continue  # inside the mover, or between two things that are not the mover
            f = np.array([c[9] * c[7][i] + c[10] * c[11][i] + c[12] * c[13][i] for i in range(3)])
            forces.append(f if a else -f)
            points.append(c[5] if a else c[6])
        force, moment = np.zeros(3), np.zeros(3)
        if forces:
            f = np.asarray(forces)
            force = f.sum(axis=0)
            moment = np.cross(np.asarray(points) - tool2world.t * MM, f).sum(axis=0)
        R = tool2world.R.T
        return np.concatenate([R @ force, R @ moment])
