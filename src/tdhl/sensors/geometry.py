"""Signed distance of a body link's collision geometry, read back from PyBullet.

The pressure model needs, for every taxel, how far the touching surface is from the pad face. We
read each touched link's collision shapes once (``getCollisionShapeData``; ``getMeshData`` for
convex meshes) and evaluate analytic signed distances (negative inside) in numpy: boxes, spheres,
cylinders, capsules, planes, and convex meshes (cones, prisms and catalog meshes are convex hulls
in PyBullet, so their hull's face planes *are* the collision geometry). A shape we cannot
evaluate (a concave triangle mesh, a heightfield) makes :meth:`LinkGeometry.sdf` return ``None``
and the pressure model falls back to splatting the contact points.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet
from scipy.spatial import ConvexHull, QhullError

from tdhl.arrays import Array
from tdhl.sim.bodies import quat_matrix


@dataclass(frozen=True)
class _Shape:
    kind: int
    params: Array
    rot: Array  # shape frame → link inertial frame
    pos: Array
    planes: Array | None = None  # (F, 4) outward unit normals and offsets, convex meshes


def _sdf_box(p: Array, half: Array) -> Array:
    qx = np.abs(p[0]) - half[0]
    qy = np.abs(p[1]) - half[1]
    qz = np.abs(p[2]) - half[2]
    ox, oy, oz = np.maximum(qx, 0.0), np.maximum(qy, 0.0), np.maximum(qz, 0.0)
    outside = np.sqrt(ox * ox + oy * oy + oz * oz)
    inside = np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)
    return outside + inside  # type: ignore[no-any-return]


def _sdf_cylinder(p: Array, radius: float, half_h: float) -> Array:
    dr = np.sqrt(p[0] * p[0] + p[1] * p[1]) - radius
    dz = np.abs(p[2]) - half_h
    odr, odz = np.maximum(dr, 0.0), np.maximum(dz, 0.0)
    outside = np.sqrt(odr * odr + odz * odz)
    inside = np.minimum(np.maximum(dr, dz), 0.0)
    return outside + inside  # type: ignore[no-any-return]


def _sdf_capsule(p: Array, radius: float, half_len: float) -> Array:
    dz = p[2] - np.clip(p[2], -half_len, half_len)
    return np.sqrt(p[0] * p[0] + p[1] * p[1] + dz * dz) - radius  # type: ignore[no-any-return]


class LinkGeometry:
    """Collision geometry of one link (``link`` −1 = base) in its inertial (COM) frame."""

    def __init__(self, client: Any, body: int, link: int) -> None:
        self.body = body
        self.link = link
        self.shapes: list[_Shape] = []
        self.supported = True
        for entry in client.getCollisionShapeData(body, link):
            kind = int(entry[2])
            dims = np.asarray(entry[3], dtype=float)
            pos = np.asarray(entry[5], dtype=float)
            rot = quat_matrix(tuple(entry[6]))
            planes = None
            if kind == pybullet.GEOM_MESH:
                planes = self._mesh_planes(client, body, link, dims)
                if planes is None:
                    self.supported = False
                    continue
            elif kind not in (
                pybullet.GEOM_BOX,
                pybullet.GEOM_SPHERE,
                pybullet.GEOM_CYLINDER,
                pybullet.GEOM_CAPSULE,
                pybullet.GEOM_PLANE,
            ):
                self.supported = False
                continue
            self.shapes.append(_Shape(kind, dims, rot, pos, planes))
        if not self.shapes:
            self.supported = False
        self.packed = self._pack()

    def _pack(self) -> tuple[Any, ...]:
        """The shapes as flat arrays for the compiled pressure kernel."""
        n = len(self.shapes)
        kinds = np.array([s.kind for s in self.shapes], dtype=np.int64)
        params = np.zeros((n, 3))
        rots = np.zeros((n, 3, 3))
        poss = np.zeros((n, 3))
        lo = np.zeros(n, dtype=np.int64)
        hi = np.zeros(n, dtype=np.int64)
        planes = [np.zeros((0, 4))]
        count = 0
        for i, s in enumerate(self.shapes):
            params[i, : min(3, s.params.size)] = s.params[:3]
            rots[i] = s.rot
            poss[i] = s.pos
            if s.planes is not None:
                planes.append(s.planes)
                lo[i], hi[i] = count, count + len(s.planes)
                count += len(s.planes)
        return kinds, params, rots, poss, np.ascontiguousarray(np.vstack(planes)), lo, hi

    @staticmethod
    def _mesh_planes(client: Any, body: int, link: int, scale: Array) -> Array | None:
        try:
            n_verts, verts = client.getMeshData(body, link)
        except pybullet.error:
            return None
        if n_verts < 4:
            return None
        # getMeshData already applies the mesh scale for convex hull shapes created from vertices.
        pts = np.asarray(verts, dtype=float)
        try:
            hull = ConvexHull(pts)
        except QhullError:
            return None
        eq = np.asarray(hull.equations, dtype=float)  # n·x + d <= 0 inside, n unit
        return eq

    def sdf(self, points_link: Array) -> Array | None:
        """Signed distance (m) of ``(N, 3)`` points given in the link's inertial frame."""
        return self.sdf_affine(np.eye(3), np.zeros(3), points_link.T)

    def sdf_affine(self, rot: Array, offset: Array, basis: Array) -> Array | None:
        """Signed distance (m) of the points ``rot @ basis + offset`` (link inertial frame).

        ``basis`` is ``(D, N)`` and ``rot`` ``(3, D)``: with D = 2 and ``basis`` a grid's x/y this
        maps a planar taxel grid into the link frame with one small matrix product per shape.
        """
        if not self.supported:
            return None
        best: Array | None = None
        for s in self.shapes:
            # Into the shape frame: p_s = Rsᵀ (rot·b + offset − pos_s).
            p = (s.rot.T @ rot) @ basis + (s.rot.T @ (offset - s.pos))[:, None]
            if s.kind == pybullet.GEOM_BOX:
                d = _sdf_box(p, s.params / 2)
            elif s.kind == pybullet.GEOM_SPHERE:
                d = np.sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) - s.params[0]
            elif s.kind == pybullet.GEOM_CYLINDER:
                d = _sdf_cylinder(p, float(s.params[1]), float(s.params[0]) / 2)
            elif s.kind == pybullet.GEOM_CAPSULE:
                d = _sdf_capsule(p, float(s.params[1]), float(s.params[0]) / 2)
            elif s.kind == pybullet.GEOM_PLANE:
                d = p[2].copy()
            else:
                assert s.planes is not None
                # Exact inside a convex polytope; a (tight near faces) lower bound outside.
                d = np.max(s.planes[:, :3] @ p + s.planes[:, 3:4], axis=0)
            best = d if best is None else np.minimum(best, d)
        return best


class GeometryCache:
    """:class:`LinkGeometry` per (body, link), read from PyBullet once."""

    def __init__(self, client: Any) -> None:
        self._client = client
        self._cache: dict[tuple[int, int], LinkGeometry] = {}

    def get(self, body: int, link: int) -> LinkGeometry:
        key = (body, link)
        geo = self._cache.get(key)
        if geo is None:
            geo = LinkGeometry(self._client, body, link)
            self._cache[key] = geo
        return geo

    def forget(self, body: int) -> None:
        """Drop a removed body's entries (PyBullet may reuse its id)."""
        for key in [k for k in self._cache if k[0] == body]:
            del self._cache[key]
