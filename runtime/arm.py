"""The robot's kinematics for the runtime, with Pinocchio: forward kinematics, Jacobians and inverse
kinematics of the tool frame.

The code lives in :mod:`lmobj.compiler.arm`, which the compiler's static checks share (they solve the
same inverse kinematics before the program runs, without importing the simulator); this module keeps
its names: ``Arm(robot)`` (``fk``, ``ik``, ``from_program``) and :class:`Unreachable`.
"""

from __future__ import annotations

from lmobj.compiler.arm import Arm, Unreachable  # noqa: F401

__all__ = ["Arm", "Unreachable"]
