"""Bad URDFs give a clear :class:`vofabrik.UrdfError` naming the problem."""

from __future__ import annotations

import pytest

import vofabrik

GOOD = vofabrik.robots.snake_urdf(3)


def test_good_one_loads():
    assert vofabrik.Robot.from_urdf_string(GOOD).n_joints == 3


def test_malformed_xml(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(GOOD[: len(GOOD) // 2])
    with pytest.raises(vofabrik.UrdfError, match="malformed XML") as info:
        vofabrik.Robot.from_urdf(path)
    assert str(path) in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(vofabrik.UrdfError, match="cannot read"):
        vofabrik.Robot.from_urdf(tmp_path / "nope.urdf")


def test_not_a_robot():
    with pytest.raises(vofabrik.UrdfError, match="expected <robot>"):
        vofabrik.Robot.from_urdf_string("<sdf/>")


def test_missing_tip_link_lists_links():
    with pytest.raises(vofabrik.UnknownNameError, match="'link_2'") as info:
        vofabrik.Robot.from_urdf_string(GOOD, tip_link="gripper")
    assert info.value.name == "gripper"
    with pytest.raises(KeyError):
        vofabrik.Robot.from_urdf_string(GOOD, base_link="table")


def test_tip_not_below_base():
    with pytest.raises(vofabrik.UrdfError, match="not below"):
        vofabrik.Robot.from_urdf_string(GOOD, base_link="link_2", tip_link="link_1")


def test_loop():
    loop = GOOD.replace(
        "</robot>",
        """  <joint name="closing" type="fixed">
    <parent link="tip"/><child link="link_1"/>
  </joint>
</robot>""",
    )
    with pytest.raises(vofabrik.UrdfError, match="loop") as info:
        vofabrik.Robot.from_urdf_string(loop)
    assert info.value.element == "closing"


def test_prismatic_joint_named():
    bad = GOOD.replace('name="joint_2" type="revolute"', 'name="joint_2" type="prismatic"')
    with pytest.raises(vofabrik.UnsupportedJointError, match="joint_2.*prismatic") as info:
        vofabrik.Robot.from_urdf_string(bad)
    assert info.value.element == "joint_2"
    assert isinstance(info.value, ValueError)


def test_revolute_without_limits():
    import re

    bad = re.sub(r'<limit lower="[^"]*" upper="[^"]*"', "<limit", GOOD, count=1)
    with pytest.raises(vofabrik.UrdfError, match="joint_1.*limit"):
        vofabrik.Robot.from_urdf_string(bad)


def test_several_leaves_need_a_tip():
    branch = GOOD.replace(
        "</robot>",
        """  <link name="camera"/>
  <joint name="cam" type="fixed"><parent link="link_1"/><child link="camera"/></joint>
</robot>""",
    )
    with pytest.raises(vofabrik.UrdfError, match="tip_link"):
        vofabrik.Robot.from_urdf_string(branch)
    assert vofabrik.Robot.from_urdf_string(branch, tip_link="tip").n_joints == 3


def test_zero_axis():
    bad = GOOD.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', 1)
    with pytest.raises(vofabrik.UrdfError, match="zero axis"):
        vofabrik.Robot.from_urdf_string(bad)


def test_unknown_parent_link():
    bad = GOOD.replace('<parent link="link_1"/>', '<parent link="ghost"/>')
    with pytest.raises(vofabrik.UrdfError, match="ghost"):
        vofabrik.Robot.from_urdf_string(bad)


def test_negative_radius():
    bad = GOOD.replace('radius="0.04"', 'radius="-0.04"', 1)
    with pytest.raises(vofabrik.UrdfError, match="link_1"):
        vofabrik.Robot.from_urdf_string(bad)


def test_nan_origin():
    bad = GOOD.replace('<origin xyz="0.15 0 0" rpy="0 0 0"/>', '<origin xyz="nan 0 0"/>', 1)
    with pytest.raises(vofabrik.UrdfError, match="not finite"):
        vofabrik.Robot.from_urdf_string(bad)
