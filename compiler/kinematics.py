"""Forward kinematics of the world's robot with Pinocchio (`pin`), imported only when a pose is needed.

``tool_pose(robot, q_deg) -> tool2world`` (mm) is the pose of the tool frame for arm joint coordinates
``q_deg`` (degrees, mm for prismatic joints), as the program writes them: base pose ∘ URDF chain to the
tool link ∘ the tool frame's pose in that link, computed by :class:`.arm.Arm` (one forward kinematics for
the compiler, the static checks and the simulator). Joints of the URDF that are not arm joints (gripper
fingers) stay at zero.
"""

from __future__ import annotations

from functools import lru_cache

from .arm import Arm
from .geometry import Pose


def tool_pose(robot, q_deg) -> Pose:
    """tool2world (mm) for the world's ``Robot`` at arm joint coordinates ``q_deg`` (degrees, mm):
    :meth:`.arm.Arm.fk` of the robot's one :class:`.arm.Arm`, the forward kinematics the static checks and
    the simulator use."""
    arm = _arm(robot)
    return arm.fk(arm.from_program(tuple(q_deg)))


@lru_cache(maxsize=8)
def _arm(robot) -> Arm:
    """The robot's :class:`.arm.Arm` (a ``Robot`` is hashed by identity: one per world read)."""
    return Arm(robot)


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
