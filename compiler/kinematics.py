"""Forward kinematics of the world's robot with Pinocchio (`pin`), imported only when a pose is needed.

``tool_pose(robot, q_deg) -> tool2world`` (mm) is the pose of the tool frame for arm joint coordinates
``q_deg`` (degrees, mm for prismatic joints): base pose ∘ URDF chain to the tool link ∘ the tool frame's
pose in that link. Joints of the URDF that are not arm joints (gripper fingers) stay at zero.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from .geometry import Pose, concat
from .robot import RobotDescription


@lru_cache(maxsize=8)
def _model(urdf: str):
    """The URDF's Pinocchio model (built once, by :mod:`.arm`, which the runtime's arm shares) and data."""
    from .arm import _pin_model

    model = _pin_model(urdf)
    return model, model.createData()


def link_pose(desc: RobotDescription, q_deg) -> Pose:
    """link2base (mm) of the description's tool link."""
    import pinocchio as pin

    model, data = _model(desc.urdf)
    q = pin.neutral(model)
    for joint, value in zip(desc.arm_joints, q_deg):
        jid = model.getJointId(joint.name)
        idx = model.joints[jid].idx_q
        q[idx] = value / 1000.0 if joint.type == "prismatic" else math.radians(value)
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[model.getFrameId(desc.tool_link)]
    return Pose(np.array(placement.rotation), np.array(placement.translation) * 1000.0)


def tool_pose(robot, q_deg) -> Pose:
    """tool2world for the world's ``Robot`` at arm joint coordinates ``q_deg``."""
    return concat(concat(robot.tcp2link, link_pose(robot.description, tuple(q_deg))), robot.base2world)


def initial_configuration(world) -> tuple[float, ...]:
    """The robot's start configuration: CONFIG-INITIALE, a configuration name, or all zeros."""
    from . import ast
    from .world import Config

    init = world.robot.initial_config
    if isinstance(init, tuple):
        return init
    if isinstance(init, ast.Name):
        found = [e for e in world.lookup(init.parts) if isinstance(e, Config)]
        if found:
            return found[0].values
    return (0.0,) * world.robot.description.dof
