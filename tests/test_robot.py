"""Robot descriptions read from URDF with yourdfpy: the built-in arm and another robot."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lmobj.compiler.robot import RobotError, describe_robot, resolve_urdf


def test_builtin_arm_joints_and_limits():
    path, tool = resolve_urdf("builtin:lmobj-arm6", Path("."))
    desc = describe_robot(path, tool)
    assert desc.tool_link == "tool0" and desc.root_link == "base_link"
    assert [j.name for j in desc.arm_joints] == [f"joint_{i}" for i in range(1, 7)]
    limits = [(round(j.lower, 6), round(j.upper, 6)) for j in desc.arm_joints]
    assert limits == [(-170, 170), (-120, 120), (-150, 150), (-180, 180), (-125, 125), (-350, 350)]
    assert all(j.velocity > 0 and j.effort > 0 for j in desc.arm_joints)


def test_a_second_robot_from_pybullet_data():
    path, tool = resolve_urdf("pybullet_data:kuka_iiwa/model.urdf", Path("."))
    desc = describe_robot(path, tool)
    assert desc.dof == 7 and desc.tool_link == "lbr_iiwa_link_7"
    assert desc.arm_joints[0].name == "lbr_iiwa_joint_1"


def test_cache_is_keyed_by_content(tmp_path, monkeypatch):
    monkeypatch.setenv("LMOBJ_CACHE_DIR", str(tmp_path / "cache"))
    src, tool = resolve_urdf("builtin:lmobj-arm6", Path("."))
    copy = tmp_path / "arm.urdf"
    copy.write_text(src.read_text())
    first = describe_robot(copy, tool)
    (cached,) = (tmp_path / "cache").glob("urdf-*.json")
    assert json.loads(cached.read_text())["arm_joints"][4]["upper"] == pytest.approx(125)
    # A changed file is read again, not served from the cache.
    copy.write_text(src.read_text().replace('name="joint_5"', 'name="wrist_2"'))
    assert describe_robot(copy, tool).arm_joints[4].name == "wrist_2"
    assert first.arm_joints[4].name == "joint_5"


@pytest.mark.parametrize("spec, message", [
    ("builtin:nope", "no built-in robot `nope`"),
    ("absent.urdf", "not found"),
])
def test_bad_references(spec, message):
    with pytest.raises(RobotError, match=message):
        resolve_urdf(spec, Path("."))


def test_bad_tool_link():
    path, _ = resolve_urdf("builtin:lmobj-arm6", Path("."))
    with pytest.raises(RobotError, match="no link `flange`"):
        describe_robot(path, "flange")
