"""Scenes: obstacles, the scene record and the scene file format."""

from vofabrik.scene.file import SceneFileError, load_scene, scene_from_dict
from vofabrik.scene.obstacles import Box, Capsule, Mesh, Obstacle, PointCloud, Sphere
from vofabrik.scene.scene import Scene, SphereSet

__all__ = [
    "Box",
    "Capsule",
    "Mesh",
    "Obstacle",
    "PointCloud",
    "Scene",
    "SceneFileError",
    "Sphere",
    "SphereSet",
    "load_scene",
    "scene_from_dict",
]
