"""Small scenes for the planner tests."""

from __future__ import annotations

import numpy as np

import vofabrik
from vofabrik.scene import Scene, Sphere


def snake8() -> vofabrik.Robot:
    return vofabrik.robots.snake(8, link_length=0.15, link_radius=0.03, limit=np.radians(45))


def sphere_on_path() -> Scene:
    """The Float Arm's tip must pass a sphere standing on its straight path to the goal."""
    arm = vofabrik.robots.float_arm()
    return Scene(
        arm,
        np.zeros(19),
        [[2.4, 0.6, 0.0]],
        (Sphere([2.65, 0.3, 0.0], 0.08),),
        max_steps=200,
        name="sphere-on-path",
    )


def snake_sphere_on_path() -> Scene:
    arm = snake8()
    return Scene(
        arm,
        np.zeros(8),
        [[1.0, 0.5, 0.0]],
        (Sphere([1.12, 0.25, 0.0], 0.05),),
        max_steps=200,
        name="snake-sphere-on-path",
    )


def moving_sphere() -> Scene:
    """A sphere falls across the region the tip moves through."""
    arm = vofabrik.robots.float_arm()
    return Scene(
        arm,
        np.zeros(19),
        [[2.5, 0.5, 0.0]],
        (Sphere([2.7, 0.7, 0.6], 0.08, [0.0, 0.0, -0.1]),),
        max_steps=200,
        name="moving-sphere",
    )
