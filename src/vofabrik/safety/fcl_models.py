"""The FCL (``coal``) and Pinocchio models of the independent check: the scene's obstacles in
their own shapes, and the arm from its URDF with its collision pairs.
"""

from __future__ import annotations

import numpy as np

from vofabrik.errors import VofabrikError
from vofabrik.scene.obstacles import Box, Capsule, Mesh, Obstacle, PointCloud, Sphere
from vofabrik.scene.scene import Scene


def import_backends():
    try:
        import coal
        import pinocchio as pin
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise VofabrikError(
            f"the independent check needs coal and pinocchio ({exc}); "
            'install them with pip install "vofabrik[check]"'
        ) from None
    return coal, pin


class FclObstacles:
    """Obstacles as FCL shapes, with bounding spheres for a broad phase."""

    def __init__(self, coal, obstacles: tuple[Obstacle, ...], label: str = "obstacles"):
        self.coal = coal
        self.label = label
        self.shapes: list = []  # (geometry, transform at t=0, velocity, owner)
        self.centres: list[np.ndarray] = []
        self.radii: list[float] = []
        for i, ob in enumerate(obstacles):
            for geom, R, p, bound in self._shapes(ob):
                self.shapes.append((geom, R, p, np.asarray(ob.velocity, float), i))
                self.centres.append(p)
                self.radii.append(bound)
        self.c = np.array(self.centres).reshape(-1, 3)
        self.r = np.array(self.radii)
        self.v = np.array([s[3] for s in self.shapes]).reshape(-1, 3)
        #: each static shape's FCL placement, made once (None for a moving shape)
        self.fixed = [
            None if np.any(s[3] != 0.0) else coal.Transform3s(s[1], s[2]) for s in self.shapes
        ]

    def _shapes(self, ob: Obstacle):
        coal = self.coal
        eye = np.eye(3)
        if isinstance(ob, Sphere):
            yield coal.Sphere(float(ob.radius)), eye, np.array(ob.center), float(ob.radius)
        elif isinstance(ob, Box):
            sx, sy, sz = (float(v) for v in ob.size)
            yield (
                coal.Box(sx, sy, sz),
                ob.rotation,
                np.array(ob.center),
                0.5 * float(np.linalg.norm(ob.size)),
            )
        elif isinstance(ob, Capsule):
            d = ob.b - ob.a
            length = float(np.linalg.norm(d))
            yield (
                coal.Capsule(float(ob.radius), length),
                _z_to(d),
                (ob.a + ob.b) / 2.0,
                length / 2.0 + float(ob.radius),
            )
        elif isinstance(ob, PointCloud):
            for p in ob.points:
                yield coal.Sphere(max(float(ob.radius), 1e-9)), eye, np.array(p), float(ob.radius)
        elif isinstance(ob, Mesh):
            m = coal.BVHModelOBBRSS()
            m.beginModel(len(ob.faces), len(ob.vertices))
            for v in ob.vertices:
                m.addVertex(np.asarray(v, dtype=np.float64))
            for f in ob.faces:
                m.addTriangle(*(np.asarray(ob.vertices[k], dtype=np.float64) for k in f))
            m.endModel()
            lo, hi = ob.vertices.min(axis=0), ob.vertices.max(axis=0)
            yield m, eye, np.zeros(3), float(np.linalg.norm(np.maximum(abs(lo), abs(hi))))
        else:  # pragma: no cover
            raise VofabrikError(f"the check does not know obstacle type {type(ob).__name__}")


def _z_to(d: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the direction of ``d``."""
    n = float(np.linalg.norm(d))
    if n < 1e-15:
        return np.eye(3)
    u = d / n
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, u)
    s, c = float(np.linalg.norm(v)), float(z @ u)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = v / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _with_mesh_files(urdf: str, files: dict[str, str], links: set[str]) -> str:
    """The URDF text for Pinocchio: each collision mesh's file name replaced by the file it
    resolved to when the robot was loaded (so Pinocchio reads the same files, whatever their
    URI), and the collision shapes of links off the chain (never checked) dropped."""
    if not files:
        return urdf
    from lxml import etree

    root = etree.fromstring(urdf.encode("utf-8"))
    for link in root.iterfind("link"):
        for col in link.findall("collision"):
            if link.get("name") not in links:
                link.remove(col)
                continue
            for mesh in col.iterfind("geometry/mesh"):
                name = mesh.get("filename")
                if name in files:
                    mesh.set("filename", files[name])
    return etree.tostring(root, encoding="unicode")


class FclArm:
    """The robot in Pinocchio, with its URDF collision geometry."""

    def __init__(self, coal, pin, scene: Scene):
        robot = scene.robot
        if not robot.urdf:
            raise VofabrikError("the robot carries no URDF text; build it with Robot.from_urdf")
        self.pin = pin
        self.coal = coal
        text = _with_mesh_files(robot.urdf, dict(robot.mesh_paths), set(robot.link_frames))
        try:
            self.model = pin.buildModelFromXML(text)
            self.geom = pin.buildGeomFromUrdfString(self.model, text, pin.GeometryType.COLLISION)
        except (ValueError, RuntimeError) as exc:  # urdfdom is stricter than our reader
            msg = " ".join(str(exc).split())
            raise VofabrikError(
                f"the independent check cannot read the robot's URDF with Pinocchio: {msg}"
            ) from None
        self.data = self.model.createData()
        self.gdata = pin.GeometryData(self.geom)
        self.idx = []
        for name in robot.joint_names:
            jm = self.model.joints[self.model.getJointId(name)]
            self.idx.append((jm.idx_q, jm.nq))
        base = self.model.frames[self.model.getFrameId(robot.base_link)]
        self.base_inv = None
        self.frame_of: list[int] = []
        self.link_of: list[str] = []
        self.objects: list[int] = []
        for k, go in enumerate(self.geom.geometryObjects):
            link = self.model.frames[go.parentFrame].name
            if link in robot.link_frames:
                self.objects.append(k)
                self.frame_of.append(robot.link_frames[link])
                self.link_of.append(link)
        self.base_frame_id = self.model.getFrameId(robot.base_link)
        del base
        self.joint_ids = [self.model.getJointId(n) for n in robot.joint_names]
        self.tip_frame_id = self.model.getFrameId(robot.tip_link)

    def set(self, q: np.ndarray) -> None:
        pin = self.pin
        qp = pin.neutral(self.model)
        for (iq, nq), angle in zip(self.idx, q):
            if nq == 2:
                qp[iq : iq + 2] = [np.cos(angle), np.sin(angle)]
            else:
                qp[iq] = angle
        pin.forwardKinematics(self.model, self.data, qp)
        pin.updateFramePlacements(self.model, self.data)
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)
        self.base_inv = self.data.oMf[self.base_frame_id].inverse()

    def placements(self) -> list[tuple[np.ndarray, np.ndarray]]:
        out = []
        for k in self.objects:
            M = self.base_inv * self.gdata.oMg[k]
            out.append((np.array(M.rotation), np.array(M.translation)))
        return out

    def joint_points(self) -> np.ndarray:
        pts = [np.array((self.base_inv * self.data.oMi[j]).translation) for j in self.joint_ids]
        pts.append(np.array((self.base_inv * self.data.oMf[self.tip_frame_id]).translation))
        return np.array(pts)

    def tip_rotation(self) -> np.ndarray:
        """The tip frame's rotation in the base frame ``(3, 3)`` (after :meth:`set`)."""
        return np.array((self.base_inv * self.data.oMf[self.tip_frame_id]).rotation)

    def bounds(self) -> np.ndarray:
        """Bounding-sphere radius of each geometry object (about its placement origin)."""
        out = []
        for k in self.objects:
            g = self.geom.geometryObjects[k].geometry
            g.computeLocalAABB()
            lo, hi = np.array(g.aabb_local.min_), np.array(g.aabb_local.max_)
            out.append(float(np.linalg.norm(np.maximum(abs(lo), abs(hi)))))
        return np.array(out)
