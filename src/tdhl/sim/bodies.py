"""Build PyBullet bodies from catalog specs (every shape, compounds with per-part friction, meshes).

Collision and visual shapes are created once per world and cached by geometry, so spawning and
removing objects every episode does not leak shapes (PyBullet's ``removeBody`` keeps them,
bullet3 #1807). Each part is centred on its centroid (the catalog's convention), so every part's
inertial frame is its own origin.

A compound object is one multibody: the first part is the base, the others are links on fixed
joints, so each part keeps its own material (friction, restitution) — PyBullet stores friction per
link, not per shape.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet
from scipy.spatial import ConvexHull

from tdhl.arrays import Array
from tdhl.sim.catalog import ObjectSpec, PartSpec, read_obj_vertices
from tdhl.sim.world import World

CONE_SEGMENTS = 48
_CLASS_RGBA: dict[str, tuple[float, float, float, float]] = {
    "metal": (0.70, 0.72, 0.75, 1.0),
    "plastic": (0.20, 0.55, 0.90, 1.0),
    "rubber": (0.15, 0.15, 0.15, 1.0),
    "glass": (0.75, 0.90, 0.95, 0.6),
    "ceramic": (0.95, 0.93, 0.88, 1.0),
    "leather": (0.55, 0.33, 0.18, 1.0),
    "wood": (0.65, 0.48, 0.28, 1.0),
}
TORSION_RADIUS_M = 0.005
"""Contact-patch radius for torsional (spinning) friction: spinning μ = μ · r (m)."""
ROLLING_RESISTANCE_M = 1e-4
"""Rolling-resistance lever arm (m): torque = c · N. Hard balls on wood have c/r ≈ 0.001–0.005;
without it PyBullet's contact jitter sets lying capsules rolling forever."""


def cone_vertices(radius_m: float, height_m: float, segments: int = CONE_SEGMENTS) -> Array:
    """Vertices of a cone with its centroid at the origin (base at −h/4, apex at +3h/4)."""
    ang = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    base = np.stack(
        [radius_m * np.cos(ang), radius_m * np.sin(ang), np.full(segments, -height_m / 4)], axis=1
    )
    return np.vstack([base, [[0.0, 0.0, 0.75 * height_m]]])


def prism_vertices(side_m: float, length_m: float) -> Array:
    """Vertices of the catalog's triangular prism (triangle in x-z, extruded along y)."""
    h = math.sqrt(3) / 2 * side_m
    tri = [(-side_m / 2, -h / 3), (side_m / 2, -h / 3), (0.0, 2 * h / 3)]
    return np.array([(x, y, z) for y in (-length_m / 2, length_m / 2) for x, z in tri])


def _hull_triangles(vertices: Array) -> list[int]:
    """Outward-wound triangle indices of the convex hull of ``vertices`` (for visual meshes)."""
    hull = ConvexHull(vertices)
    centre = vertices.mean(axis=0)
    out: list[int] = []
    for simplex in hull.simplices:
        a, b, c = vertices[simplex]
        if np.dot(np.cross(b - a, c - a), a - centre) < 0:
            simplex = simplex[[0, 2, 1]]
        out.extend(int(i) for i in simplex)
    return out


def part_vertices(part: PartSpec) -> Array | None:
    """Hull vertices (part frame, centroid-centred) for cone/prism/mesh parts; None otherwise."""
    if part.shape == "cone":
        return cone_vertices(part.size[0], part.size[1])
    if part.shape == "prism":
        return prism_vertices(part.size[0], part.size[1])
    if part.shape == "mesh":
        assert part.mesh is not None
        verts = np.asarray(read_obj_vertices(part.mesh), dtype=float) * np.asarray(part.size)
        hull = ConvexHull(verts)
        centred: Array = verts - _hull_centroid(verts, hull)
        return centred
    return None


def _hull_centroid(verts: Array, hull: Any) -> Array:
    """Volume centroid of a convex hull (sum over tetrahedra from an interior point)."""
    inner = verts[hull.vertices].mean(axis=0)
    total_v = 0.0
    acc = np.zeros(3)
    for simplex in hull.simplices:
        a, b, c = verts[simplex]
        vol = abs(np.dot(a - inner, np.cross(b - inner, c - inner))) / 6.0
        total_v += vol
        acc += vol * (a + b + c + inner) / 4.0
    return acc / total_v


@dataclass(frozen=True)
class SpawnedObject:
    """An object instance in the world."""

    name: str
    body_id: int
    spec: ObjectSpec
    #: Bounding box of the object in its body frame with the yaw removed (lower, upper corners,
    #: m): what the vision stand-in measures as the object's size.
    box_lo_m: Array
    box_hi_m: Array
    #: The resting orientation before any yaw (xyzw).
    rest_quat: tuple[float, float, float, float]


class BodyBuilder:
    """Creates object bodies in one world, caching collision/visual shapes."""

    def __init__(self, world: World) -> None:
        self.world = world
        self._collision: dict[tuple[Any, ...], int] = {}
        self._visual: dict[tuple[Any, ...], int] = {}

    def _key(self, part: PartSpec) -> tuple[Any, ...]:
        return (part.shape, tuple(part.size), str(part.mesh) if part.mesh else None)

    def collision_shape(self, part: PartSpec) -> int:
        key = self._key(part)
        if key not in self._collision:
            self._collision[key] = self._create(part, visual=False)
        return self._collision[key]

    def visual_shape(self, part: PartSpec) -> int:
        key = (*self._key(part), part.material.material_class)
        if key not in self._visual:
            self._visual[key] = self._create(part, visual=True)
        return self._visual[key]

    def adopt_caches(self, other: BodyBuilder) -> None:
        """Use ``other``'s shape caches (its world's physics server replaced this one's: the
        shapes cached here are gone with the old server)."""
        self._collision = dict(other._collision)
        self._visual = dict(other._visual)

    def _create(self, part: PartSpec, *, visual: bool) -> int:
        c = self.world.client
        s = part.size
        rgba = _CLASS_RGBA.get(part.material.material_class, (0.5, 0.5, 0.5, 1.0))
        kw: dict[str, Any] = {"rgbaColor": rgba} if visual else {}
        create = c.createVisualShape if visual else c.createCollisionShape
        if part.shape == "box":
            sid = create(pybullet.GEOM_BOX, halfExtents=[s[0] / 2, s[1] / 2, s[2] / 2], **kw)
        elif part.shape == "sphere":
            sid = create(pybullet.GEOM_SPHERE, radius=s[0], **kw)
        elif part.shape == "cylinder":
            if visual:
                sid = create(pybullet.GEOM_CYLINDER, radius=s[0], length=s[1], **kw)
            else:
                sid = create(pybullet.GEOM_CYLINDER, radius=s[0], height=s[1])
        elif part.shape == "capsule":
            if visual:
                sid = create(pybullet.GEOM_CAPSULE, radius=s[0], length=s[1], **kw)
            else:
                sid = create(pybullet.GEOM_CAPSULE, radius=s[0], height=s[1])
        else:
            verts = part_vertices(part)
            assert verts is not None
            if visual:
                sid = create(
                    pybullet.GEOM_MESH,
                    vertices=verts.tolist(),
                    indices=_hull_triangles(verts),
                    **kw,
                )
            else:
                sid = create(pybullet.GEOM_MESH, vertices=verts.tolist())
        if sid < 0:
            raise RuntimeError(f"PyBullet could not create a {part.shape} shape of size {s}")
        return int(sid)

    def spawn(
        self,
        spec: ObjectSpec,
        position: Array | tuple[float, float, float],
        orientation: Array | tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
        name: str | None = None,
    ) -> SpawnedObject:
        """Create ``spec`` at ``position`` (m, world) / ``orientation`` (xyzw quaternion)."""
        c = self.world.client
        base, *links = spec.parts
        base_off = np.asarray(base.offset, dtype=float)
        kwargs: dict[str, Any] = {}
        if links:
            kwargs = {
                "linkMasses": [p.mass_kg() for p in links],
                "linkCollisionShapeIndices": [self.collision_shape(p) for p in links],
                "linkVisualShapeIndices": [self.visual_shape(p) for p in links],
                # Link frames relative to the base's frame (its centroid), see module doc.
                "linkPositions": [
                    (np.asarray(p.offset, dtype=float) - base_off).tolist() for p in links
                ],
                "linkOrientations": [[0.0, 0.0, 0.0, 1.0]] * len(links),
                "linkInertialFramePositions": [[0.0, 0.0, 0.0]] * len(links),
                "linkInertialFrameOrientations": [[0.0, 0.0, 0.0, 1.0]] * len(links),
                "linkParentIndices": [0] * len(links),
                "linkJointTypes": [pybullet.JOINT_FIXED] * len(links),
                "linkJointAxis": [[0.0, 0.0, 1.0]] * len(links),
            }
        # The body frame is the base part's centroid; place it so the object frame is at position.
        rot = quat_matrix(tuple(orientation))
        base_pos = np.asarray(position, dtype=float) + rot @ base_off
        body = c.createMultiBody(
            baseMass=base.mass_kg(),
            baseCollisionShapeIndex=self.collision_shape(base),
            baseVisualShapeIndex=self.visual_shape(base),
            basePosition=base_pos.tolist(),
            baseOrientation=list(orientation),
            **kwargs,
        )
        if body < 0:
            raise RuntimeError(f"PyBullet could not create object {spec.name!r}")
        for link, part in enumerate(spec.parts, start=-1):
            mu = part.material.friction
            c.changeDynamics(
                body,
                link,
                lateralFriction=mu,
                spinningFriction=mu * TORSION_RADIUS_M,
                rollingFriction=ROLLING_RESISTANCE_M,
                restitution=part.material.restitution,
            )
        name = name or spec.name
        self.world.add_body(name, body)
        quat = (
            float(orientation[0]),
            float(orientation[1]),
            float(orientation[2]),
            float(orientation[3]),
        )
        lo, hi = object_extents(spec, quat)
        shift = rot @ base_off
        return SpawnedObject(
            name=name,
            body_id=body,
            spec=spec,
            box_lo_m=lo - shift,
            box_hi_m=hi - shift,
            rest_quat=quat,
        )

    def spawn_resting(
        self,
        spec: ObjectSpec,
        xy: tuple[float, float],
        yaw_rad: float,
        surface_z_m: float,
        name: str | None = None,
        gap_m: float = 0.0005,
    ) -> SpawnedObject:
        """Spawn ``spec`` in its rest orientation, yawed, with its lowest point on a surface."""
        q_rest = rest_orientation(spec)
        lo, hi = object_extents(spec, q_rest)
        pos = (xy[0], xy[1], surface_z_m - float(lo[2]) + gap_m)
        quat = _quat_mul(_yaw_quat(yaw_rad), q_rest)
        return _spawned(self.spawn(spec, pos, quat, name=name), spec, q_rest, lo, hi)

    def spawn_on_plane(
        self,
        spec: ObjectSpec,
        point_xyz: Array,
        plane_quat: tuple[float, float, float, float],
        yaw_rad: float,
        name: str | None = None,
        gap_m: float = 0.0005,
    ) -> SpawnedObject:
        """Spawn ``spec`` in its rest orientation, yawed about the plane's normal, with its
        lowest point on the plane through ``point_xyz`` whose orientation is ``plane_quat``
        (a slope's top face); ``box_lo_m``/``box_hi_m`` stay those of the untilted rest pose."""
        q_rest = rest_orientation(spec)
        lo, hi = object_extents(spec, q_rest)
        normal = quat_matrix(plane_quat)[:, 2]
        pos = np.asarray(point_xyz, dtype=float) + normal * (gap_m - float(lo[2]))
        quat = _quat_mul(plane_quat, _quat_mul(_yaw_quat(yaw_rad), q_rest))
        obj = self.spawn(spec, (float(pos[0]), float(pos[1]), float(pos[2])), quat, name=name)
        return _spawned(obj, spec, q_rest, lo, hi)


def _spawned(obj: SpawnedObject, spec: ObjectSpec, q_rest: tuple[float, float, float, float],
             lo: Array, hi: Array) -> SpawnedObject:  # fmt: skip
    shift = quat_matrix(q_rest) @ np.asarray(spec.parts[0].offset, dtype=float)
    return SpawnedObject(
        name=obj.name,
        body_id=obj.body_id,
        spec=spec,
        box_lo_m=lo - shift,
        box_hi_m=hi - shift,
        rest_quat=q_rest,
    )


def _yaw_quat(yaw_rad: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw_rad / 2), math.cos(yaw_rad / 2))


def _quat_mul(
    a: tuple[float, float, float, float], b: tuple[float, float, float, float]
) -> tuple[float, float, float, float]:
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def quat_matrix(q: tuple[float, ...]) -> Array:
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rest_orientation(spec: ObjectSpec) -> tuple[float, float, float, float]:
    """Orientation (xyzw) in which an object rests stably on a flat surface.

    Capsules lie on their side (axis along y); meshes rest on their largest hull facet; every
    other shape rests in its catalog frame (cylinders and cones upright, prisms on a face).
    """
    base = spec.parts[0]
    if len(spec.parts) == 1 and base.shape == "capsule":
        return (math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5))
    if len(spec.parts) == 1 and base.shape == "mesh":
        verts = part_vertices(base)
        assert verts is not None
        return _largest_facet_down(verts)
    return (0.0, 0.0, 0.0, 1.0)


def _largest_facet_down(verts: Array) -> tuple[float, float, float, float]:
    hull = ConvexHull(verts)
    best_area, best_normal = -1.0, np.array([0.0, 0.0, -1.0])
    # Merge coplanar simplices by their plane equation.
    areas: dict[tuple[float, ...], float] = {}
    normals: dict[tuple[float, ...], Array] = {}
    for simplex, eq in zip(hull.simplices, hull.equations, strict=True):
        a, b, c = verts[simplex]
        key = tuple(np.round(eq, 4))
        areas[key] = areas.get(key, 0.0) + 0.5 * float(np.linalg.norm(np.cross(b - a, c - a)))
        normals[key] = eq[:3]
    for key, area in areas.items():
        if area > best_area:
            best_area, best_normal = area, normals[key]
    return _quat_between(best_normal / np.linalg.norm(best_normal), np.array([0.0, 0.0, -1.0]))


def _quat_between(a: Array, b: Array) -> tuple[float, float, float, float]:
    """Quaternion (xyzw) rotating unit vector ``a`` onto unit vector ``b``."""
    cross = np.cross(a, b)
    dot = float(np.dot(a, b))
    if dot < -0.999999:
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return (float(axis[0]), float(axis[1]), float(axis[2]), 0.0)
    q = np.array([cross[0], cross[1], cross[2], 1.0 + dot])
    q /= np.linalg.norm(q)
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def _part_points(part: PartSpec) -> tuple[Array, float]:
    """Points whose convex hull, inflated by the returned radius, is the part (part frame)."""
    s = part.size
    if part.shape == "box":
        hx, hy, hz = s[0] / 2, s[1] / 2, s[2] / 2
        pts = np.array([(x, y, z) for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)])
        return pts, 0.0
    if part.shape == "sphere":
        return np.zeros((1, 3)), s[0]
    if part.shape == "capsule":
        return np.array([[0.0, 0.0, -s[1] / 2], [0.0, 0.0, s[1] / 2]]), s[0]
    if part.shape == "cylinder":
        ang = np.linspace(0.0, 2 * math.pi, 64, endpoint=False)
        ring = np.stack([s[0] * np.cos(ang), s[0] * np.sin(ang), np.zeros_like(ang)], axis=1)
        return np.vstack([ring + [0, 0, -s[1] / 2], ring + [0, 0, s[1] / 2]]), 0.0
    verts = part_vertices(part)
    assert verts is not None
    return verts, 0.0


def object_extents(
    spec: ObjectSpec, orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
) -> tuple[Array, Array]:
    """Axis-aligned (lower, upper) corners of ``spec`` in a frame where it has ``orientation``.

    Computed from the geometry, without PyBullet; used to rest objects on surfaces and by the
    vision stand-in to report an object's size.
    """
    rot = quat_matrix(orientation)
    lo = np.full(3, np.inf)
    hi = np.full(3, -np.inf)
    for part in spec.parts:
        pts, radius = _part_points(part)
        world_pts = (pts + np.asarray(part.offset, dtype=float)) @ rot.T
        lo = np.minimum(lo, world_pts.min(axis=0) - radius)
        hi = np.maximum(hi, world_pts.max(axis=0) + radius)
    return lo, hi
