"""Reference gap maps (ray cast, TinyRenderer depth) against analytic geometry on a tilted pad.

The numbers asserted here are the measured behaviour of PyBullet 3.2.7 at the pad's millimetre
scale (see the module docstring of :mod:`tdhl.sensors.reference`); run with ``-s`` to print the
agreement figures and the per-call timings.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet
import pytest
from numpy.typing import NDArray

from tdhl.sensors.grid import PAD_FACE_Z_M, TAXEL_PITCH_M, taxel_centres, taxel_coords_1d
from tdhl.sensors.reference import (
    pose_matrix,
    raycast_gap_map,
    render_gap_map,
    tiny_renderer_ortho_matrix,
)
from tdhl.sim.ur5e import PAD_SIZE_M, PAD_THICKNESS_M
from tdhl.sim.world import World

Array = NDArray[np.float64]

PAD_POS = (0.10, 0.20, 0.50)
PAD_EULER = (0.4, -0.3, 0.7)  # a generic tilt: no pad axis along a world axis
SPHERE_R = 0.010
UM = 1e-6


@dataclass
class Scene:
    world: World
    c: Any
    pose: Array  # pad frame -> world
    pad: int

    def place(
        self,
        collision: int,
        centre_pad: tuple[float, float, float],
        quat_pad: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
        visual: int = -1,
    ) -> int:
        """A static body whose frame sits at ``centre_pad`` / ``quat_pad`` in the pad frame."""
        pose = self.pose @ pose_matrix(centre_pad, quat_pad)
        q = _quat_from_matrix(pose[:3, :3])
        return int(
            self.c.createMultiBody(
                baseMass=0,
                baseCollisionShapeIndex=collision,
                baseVisualShapeIndex=visual,
                basePosition=pose[:3, 3].tolist(),
                baseOrientation=q,
            )
        )


def _quat_from_matrix(rot: Array) -> list[float]:
    """``[x, y, z, w]`` of a rotation matrix (Shepperd's method, w-major branch suffices here)."""
    w = np.sqrt(max(0.0, 1.0 + np.trace(rot))) / 2
    if w < 1e-6:  # pragma: no cover - the test poses are far from 180° turns
        raise ValueError("rotation too close to 180 degrees for this helper")
    x = (rot[2, 1] - rot[1, 2]) / (4 * w)
    y = (rot[0, 2] - rot[2, 0]) / (4 * w)
    z = (rot[1, 0] - rot[0, 1]) / (4 * w)
    return [float(x), float(y), float(z), float(w)]


@pytest.fixture
def scene() -> Iterator[Scene]:
    w = World()
    c = w.client
    quat = c.getQuaternionFromEuler(PAD_EULER)
    pad_col = c.createCollisionShape(
        pybullet.GEOM_BOX, halfExtents=[PAD_SIZE_M / 2, PAD_SIZE_M / 2, PAD_THICKNESS_M / 2]
    )
    pad = c.createMultiBody(
        baseMass=0, baseCollisionShapeIndex=pad_col, basePosition=PAD_POS, baseOrientation=quat
    )
    yield Scene(w, c, pose_matrix(PAD_POS, quat), int(pad))
    w.close()


def _sphere_gap(centre_pad: Array, radius: float) -> Array:
    """Analytic gap of a sphere's lower surface above each taxel (``+inf`` outside its disc)."""
    tc = taxel_centres()
    d2 = (tc[:, 0] - centre_pad[0]) ** 2 + (tc[:, 1] - centre_pad[1]) ** 2
    inside = d2 < radius**2
    lower = centre_pad[2] - np.sqrt(np.where(inside, radius**2 - d2, 0.0)) - PAD_FACE_Z_M
    return np.where(inside, lower, np.inf).reshape(32, 32)


def _radius_from_axis(centre_pad: Array) -> Array:
    tc = taxel_centres()
    r: Array = np.hypot(tc[:, 0] - centre_pad[0], tc[:, 1] - centre_pad[1])
    return r.reshape(32, 32)


def _uv_sphere_mesh(radius: float, n_lat: int, n_lon: int) -> tuple[list[list[float]], list[int]]:
    """Vertices and outward-wound triangle indices of a UV sphere (poles included)."""
    verts: list[list[float]] = [[0.0, 0.0, radius]]
    for i in range(1, n_lat):
        th = np.pi * i / n_lat
        for j in range(n_lon):
            ph = 2 * np.pi * j / n_lon
            verts.append(
                [
                    radius * np.sin(th) * np.cos(ph),
                    radius * np.sin(th) * np.sin(ph),
                    radius * np.cos(th),
                ]
            )
    verts.append([0.0, 0.0, -radius])
    south = len(verts) - 1

    def ring(i: int, j: int) -> int:
        return 1 + (i - 1) * n_lon + (j % n_lon)

    idx: list[int] = []
    for j in range(n_lon):
        idx += [0, ring(1, j), ring(1, j + 1)]
        idx += [south, ring(n_lat - 1, j + 1), ring(n_lat - 1, j)]
    for i in range(1, n_lat - 1):
        for j in range(n_lon):
            a, b = ring(i, j), ring(i, j + 1)
            cc, d = ring(i + 1, j), ring(i + 1, j + 1)
            idx += [a, cc, d, a, d, b]
    return verts, idx


def _report(label: str, err: Array) -> None:
    e = np.abs(err)
    print(
        f"\n[{label}] n={e.size} max={e.max() / UM:.2f} um "
        f"median={np.median(e) / UM:.2f} um p90={np.percentile(e, 90) / UM:.2f} um"
    )


# -- PyBullet behaviour the module relies on ---------------------------------------------------


def test_pybullet_ray_inside_and_near_shapes(world: World) -> None:
    """What a ray does when it starts inside, or within ~1 mm of, a shape (pinned here)."""
    c = world.client
    cube = [[x, y, z] for x in (-0.01, 0.01) for y in (-0.01, 0.01) for z in (-0.01, 0.01)]
    tris = [0, 1, 3, 0, 3, 2, 4, 6, 7, 4, 7, 5, 0, 4, 5, 0, 5, 1]
    tris += [2, 3, 7, 2, 7, 6, 0, 2, 6, 0, 6, 4, 1, 5, 7, 1, 7, 3]
    shapes = {
        "sphere": c.createCollisionShape(pybullet.GEOM_SPHERE, radius=0.01),
        "box": c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.01] * 3),
        "capsule": c.createCollisionShape(pybullet.GEOM_CAPSULE, radius=0.01, height=0.01),
        "cylinder": c.createCollisionShape(pybullet.GEOM_CYLINDER, radius=0.01, height=0.02),
        "convex_mesh": c.createCollisionShape(pybullet.GEOM_MESH, vertices=cube),
        "trimesh": c.createCollisionShape(
            pybullet.GEOM_MESH,
            vertices=cube,
            indices=tris,
            flags=pybullet.GEOM_FORCE_CONCAVE_TRIMESH,
        ),
    }
    bodies = {}
    for k, (name, shape) in enumerate(shapes.items()):
        bodies[name] = c.createMultiBody(0, shape, -1, [k * 1.0, 0.0, 0.0])

    def ray(name: str, start: tuple[float, float, float], end: tuple[float, float, float]) -> Any:
        x = list(shapes).index(name) * 1.0
        frm = [[x + start[0], start[1], start[2]]]
        to = [[x + end[0], end[1], end[2]]]
        return c.rayTestBatch(frm, to, numThreads=1)[0]

    # starting inside, heading up through the top face (z = +10 mm, + 5 mm for the capsule)
    for name in ("box", "capsule", "cylinder", "convex_mesh"):
        assert ray(name, (0.003, 0.002, -0.005), (0.003, 0.002, 0.05))[0] == -1, name
    hit = ray("sphere", (0.003, 0.002, -0.005), (0.003, 0.002, 0.05))  # passes near the centre
    assert hit[0] == bodies["sphere"] and hit[2] == 0.0  # reported at the start point
    assert ray("sphere", (0.0, 0.0, 0.005), (0.0, 0.0, 0.05))[0] == -1  # heading away: nothing
    hit = ray("trimesh", (0.0, 0.0, 0.005), (0.0, 0.0, -0.05))  # two-sided: the exit face
    assert hit[0] == bodies["trimesh"] and hit[3][2] == pytest.approx(-0.01, abs=1e-6)
    # starting outside but within ~1 mm of the surface: a hit at the start point
    for name in ("box", "sphere"):
        assert ray(name, (0.0, 0.0, -0.011), (0.0, 0.0, 0.0))[2] == 0.0, name
        hit = ray(name, (0.0, 0.0, -0.012), (0.0, 0.0, 0.0))
        assert hit[2] > 0 and hit[3][2] == pytest.approx(-0.01, abs=1 * UM), name


def test_textbook_orthographic_matrix_fails_in_tiny_renderer(world: World) -> None:
    """TinyRenderer reads near/far from P[10], P[14] as if perspective: use the hybrid matrix."""
    c = world.client
    plate = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.05, 0.05, 0.001])
    body = c.createMultiBody(0, plate, -1, [0.0, 0.0, 0.0])
    view = c.computeViewMatrix([0, 0, 0.05], [0, 0, 0], [0, 1, 0])
    n, f = 0.001, 0.06
    textbook = np.array(
        [
            [100.0, 0, 0, 0],
            [0, 100.0, 0, 0],
            [0, 0, -2 / (f - n), -(f + n) / (f - n)],
            [0, 0, 0, 1],
        ]
    )
    hybrid = tiny_renderer_ortho_matrix(-0.01, 0.01, -0.01, 0.01, n, f)
    for top_z in (0.001, 0.021, 0.041):  # eye distances 49, 29, 9 mm
        c.resetBasePositionAndOrientation(body, [0, 0, top_z - 0.001], [0, 0, 0, 1])
        _, _, _, depth, seg = c.getCameraImage(
            8, 8, view, textbook.T.ravel().tolist(), renderer=pybullet.ER_TINY_RENDERER
        )
        assert np.all(np.asarray(seg) == -1)  # the plate is outside the thin slab it draws
        _, _, _, depth, seg = c.getCameraImage(
            8, 8, view, hybrid, renderer=pybullet.ER_TINY_RENDERER
        )
        d = f * n / (f - (f - n) * np.asarray(depth, dtype=np.float64))
        assert np.all(np.asarray(seg) == body)
        assert np.allclose(d, 0.05 - top_z, atol=0.2 * UM)


# -- gap maps ----------------------------------------------------------------------------------


def test_background_reads_inf_and_pad_is_invisible(scene: Scene) -> None:
    assert np.all(np.isinf(raycast_gap_map(scene.c, scene.pose, pad_body_id=scene.pad)))
    for pad_id in (None, scene.pad):  # the render culls the pad by itself
        assert np.all(np.isinf(render_gap_map(scene.c, scene.pose, pad_body_id=pad_id)))
    # rays starting inside the tilted pad box report it at the start point on some taxels
    unnamed = raycast_gap_map(scene.c, scene.pose, pad_body_id=None)
    spurious = np.isfinite(unnamed)
    print(f"\nunnamed pad: {spurious.sum()} of 1024 rays report the pad at their start")
    assert spurious.any()
    assert np.allclose(unnamed[spurious], -PAD_FACE_Z_M, atol=1 * UM)


def test_sphere_raycast_matches_analytic_near_axis(scene: Scene) -> None:
    col = scene.c.createCollisionShape(pybullet.GEOM_SPHERE, radius=SPHERE_R)
    for penetration in (0.3e-3, -0.5e-3):  # touching 0.3 mm deep / hovering 0.5 mm above
        centre = np.array([2.1e-3, -1.3e-3, PAD_FACE_Z_M + SPHERE_R - penetration])
        body = scene.place(col, (centre[0], centre[1], centre[2]))
        ana = _sphere_gap(centre, SPHERE_R)
        ray = raycast_gap_map(scene.c, scene.pose, pad_body_id=scene.pad)
        r = _radius_from_axis(centre)

        low = np.unravel_index(np.argmin(r), r.shape)
        assert ray[low] == pytest.approx(ana[low], abs=0.05e-3)
        near = r < 3e-3
        assert np.max(np.abs(ray[near] - ana[near])) < 0.05e-3
        _report(f"ray vs sphere, r<3 mm, pen {penetration * 1e3:+.1f} mm", ray[near] - ana[near])
        # farther out PyBullet's ray hits are approximate (module docstring): bounded, not exact
        both = np.isfinite(ray) & np.isfinite(ana)
        _report(f"ray vs sphere, all, pen {penetration * 1e3:+.1f} mm", ray[both] - ana[both])
        assert np.median(np.abs(ray[both] - ana[both])) < 0.5e-3
        scene.c.removeBody(body)


def test_render_matches_analytic_sphere_and_ray(scene: Scene) -> None:
    c = scene.c
    col = c.createCollisionShape(pybullet.GEOM_SPHERE, radius=SPHERE_R)
    verts, idx = _uv_sphere_mesh(SPHERE_R, 64, 128)
    fine = c.createVisualShape(pybullet.GEOM_MESH, vertices=verts, indices=idx)
    centre = np.array([2.1e-3, -1.3e-3, PAD_FACE_Z_M + SPHERE_R - 0.3e-3])
    ana = _sphere_gap(centre, SPHERE_R)
    r = _radius_from_axis(centre)
    inner = r < SPHERE_R - 2 * TAXEL_PITCH_M  # away from the silhouette

    body = scene.place(col, (centre[0], centre[1], centre[2]), visual=fine)
    ren = render_gap_map(c, scene.pose, pad_body_id=scene.pad)
    ray = raycast_gap_map(c, scene.pose, pad_body_id=scene.pad)
    # a 64 x 128 UV sphere deviates from the true one by <= r (1 - cos(pi / 64)) = 12 um
    assert np.all(np.isfinite(ren[inner]))
    assert np.max(np.abs(ren[inner] - ana[inner])) < 15 * UM
    assert np.all(np.isinf(ren[np.isinf(ana)]))
    _report("render (fine mesh visual) vs sphere", ren[inner] - ana[inner])
    near = r < 3e-3
    assert np.max(np.abs(ren[near] - ray[near])) < 0.05e-3
    _report("render (fine mesh) vs ray, r<3 mm", ren[near] - ray[near])
    both = np.isfinite(ren) & np.isfinite(ray)
    _report("render (fine mesh) vs ray, all", ren[both] - ray[both])
    c.removeBody(body)

    # PyBullet's own sphere visual is a coarse hull: a few tenths of a mm off
    body = scene.place(col, (centre[0], centre[1], centre[2]))
    coarse = render_gap_map(c, scene.pose, pad_body_id=scene.pad)
    low = np.unravel_index(np.argmin(r), r.shape)
    _report("render (primitive sphere visual) vs sphere", coarse[inner] - ana[inner])
    _report("render (primitive sphere visual) vs ray at the lowest taxel", coarse[low] - ray[low])
    coarse_err = np.abs(coarse[inner] - ana[inner])
    assert 0.2e-3 < np.median(coarse_err) and np.max(coarse_err) < 1.5e-3  # measured 0.59 / 1.23
    assert abs(coarse[low] - ray[low]) < 0.5e-3
    c.removeBody(body)


def _box_gap(centre_pad: Array, quat_pad: tuple[float, float, float, float], half: Array) -> Array:
    """Analytic gap of a box's lower envelope along +z of the pad (slab method; ``+inf``: miss)."""
    rot = pose_matrix((0, 0, 0), quat_pad)[:3, :3]
    tc = taxel_centres()
    o = (tc - centre_pad) @ rot  # taxel centres in the box frame
    d = rot[2, :]  # pad +z in the box frame
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - o) / d
        t2 = (half - o) / d
    enter = np.max(np.minimum(t1, t2), axis=1)
    leave = np.min(np.maximum(t1, t2), axis=1)
    return np.where(enter < leave, enter, np.inf).reshape(32, 32)


def test_box_edge_against_face(scene: Scene) -> None:
    """A box tipped by 30° about pad y, its lowest edge on the face at x = x0: two planar ramps."""
    c = scene.c
    half = np.array([0.004, 0.006, 0.004])
    tilt = np.deg2rad(30.0)
    x0, y0 = -1.7e-3, 0.8e-3
    quat = (0.0, float(np.sin(tilt / 2)), 0.0, float(np.cos(tilt / 2)))
    rot = pose_matrix((0, 0, 0), quat)[:3, :3]
    edge_local = np.array([half[0], 0.0, -half[2]])  # the lowest edge after the tilt
    centre = np.array([x0, y0, PAD_FACE_Z_M]) - rot @ edge_local
    shape = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half.tolist())
    body = scene.place(shape, (centre[0], centre[1], centre[2]), quat)

    ana = _box_gap(centre, quat, half)
    ana[ana > 0.01] = np.inf  # beyond reach
    xs = taxel_coords_1d()
    # the ramps: slope tan(30°) toward -x, 1/tan(30°) toward +x, zero on the edge
    row = np.argmin(np.abs(xs - y0))
    fin = np.isfinite(ana[row])
    dx = xs[fin] - x0
    expect = np.where(dx < 0, -dx * np.tan(tilt), dx / np.tan(tilt))
    assert np.allclose(ana[row, fin], expect, atol=1e-9)

    ren = render_gap_map(c, scene.pose, pad_body_id=scene.pad)
    ray = raycast_gap_map(c, scene.pose, pad_body_id=scene.pad)
    # away from the footprint border (one pitch), planar faces: the render is exact
    core = np.isfinite(ana) & ~_dilate(~np.isfinite(ana))
    assert core.sum() > 100
    assert np.max(np.abs(ren[core] - ana[core])) < 1 * UM
    _report("render vs tilted box", ren[core] - ana[core])
    assert np.all(np.isinf(ren[~_dilate(np.isfinite(ana))]))
    err = ray[core] - ana[core]
    _report("ray vs tilted box", err)
    _report("render vs ray, tilted box", ren[core] - ray[core])
    # PyBullet's rays on a tilted box: exact on parts of the faces, up to ~2 mm off near the edges
    assert np.median(np.abs(err)) < 0.2e-3  # measured 0.11 mm
    assert np.max(np.abs(err)) < 2.5e-3  # measured 1.86 mm
    c.removeBody(body)


def _dilate(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Mask grown by one taxel (8-neighbourhood)."""
    out = mask.copy()
    p = np.pad(mask, 1)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            out |= p[1 + di : 33 + di, 1 + dj : 33 + dj]
    return out


def test_off_centre_box_lands_in_the_right_rows_and_columns(scene: Scene) -> None:
    """A 3 x 2 mm box at pad (+6, -4) mm, 1 mm above the face: row ↔ +y, column ↔ +x."""
    c = scene.c
    half = (0.0015, 0.001, 0.0025)
    cx, cy, gap = 6.0e-3, -4.0e-3, 1.0e-3
    body = scene.place(
        c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=list(half)),
        (cx, cy, PAD_FACE_Z_M + gap + half[2]),
    )
    xs = taxel_coords_1d()
    cols = np.flatnonzero(np.abs(xs - cx) < half[0])
    rows = np.flatnonzero(np.abs(xs - cy) < half[1])
    assert cols.tolist() == [23, 24, 25, 26, 27] and rows.tolist() == [8, 9, 10]

    ren = render_gap_map(c, scene.pose, pad_body_id=scene.pad)
    fr, fc = np.nonzero(np.isfinite(ren))
    assert sorted(set(fr.tolist())) == rows.tolist()
    assert sorted(set(fc.tolist())) == cols.tolist()
    assert np.allclose(ren[np.isfinite(ren)], gap, atol=1 * UM)

    ray = raycast_gap_map(c, scene.pose, pad_body_id=scene.pad)
    fr, fc = np.nonzero(np.isfinite(ray))
    # PyBullet's ray hits have a halo around the footprint (module docstring); its centre is
    # right, the gap on it is ~0.1 mm off (measured 104 um at the middle taxel)
    assert abs(fr.mean() - rows.mean()) <= 0.5 and abs(fc.mean() - cols.mean()) <= 0.5
    assert ray[9, 25] == pytest.approx(gap, abs=0.15e-3)
    assert np.all(np.isfinite(ray[np.ix_(rows, cols)]))
    _report("ray vs box (true footprint)", ray[np.ix_(rows, cols)] - gap)
    print(f"ray footprint {np.isfinite(ray).sum()} taxels vs true {rows.size * cols.size}")
    c.removeBody(body)


def test_filters_and_looking_through_the_pad(scene: Scene) -> None:
    c = scene.c
    col = c.createCollisionShape(pybullet.GEOM_SPHERE, radius=SPHERE_R)
    centre = (0.0, 0.0, PAD_FACE_Z_M + SPHERE_R - 0.2e-3)
    body = scene.place(col, centre)
    base = raycast_gap_map(c, scene.pose, pad_body_id=scene.pad)
    assert base[16, 16] == pytest.approx(_sphere_gap(np.array(centre), SPHERE_R)[16, 16], abs=2e-5)

    # rays starting behind the pad box meet its back face first: ignored via pad_body_id
    deep = raycast_gap_map(c, scene.pose, pad_body_id=scene.pad, max_penetration_m=0.006)
    assert deep[16, 16] == pytest.approx(base[16, 16], abs=0.05e-3)
    blind = raycast_gap_map(c, scene.pose, pad_body_id=None, max_penetration_m=0.006)
    print("\nunnamed pad, rays from behind it:", np.unique(np.round(blind / UM)))
    # the same with pad_link_index = -1 (base link)
    linked = raycast_gap_map(
        c, scene.pose, pad_body_id=scene.pad, pad_link_index=-1, max_penetration_m=0.006
    )
    assert np.array_equal(linked, deep, equal_nan=True)

    # body_ids restricts what counts
    only_pad = raycast_gap_map(c, scene.pose, pad_body_id=None, body_ids=[scene.pad])
    assert not np.isfinite(only_pad[16, 16]) or only_pad[16, 16] < -PAD_FACE_Z_M + 1 * UM
    assert np.array_equal(
        raycast_gap_map(c, scene.pose, pad_body_id=scene.pad, body_ids=[body]), base
    )
    assert np.all(np.isinf(render_gap_map(c, scene.pose, body_ids=[scene.pad])))
    ren = render_gap_map(c, scene.pose, body_ids=[body])
    assert np.isfinite(ren[16, 16])

    # supersampled render: min over a k x k grid per taxel, never farther than the centre sample
    ren4 = render_gap_map(c, scene.pose, size_px=128)
    both = np.isfinite(ren) & np.isfinite(ren4)
    assert both.sum() > 500 and np.all(ren4[both] <= ren[both] + 1 * UM)

    with pytest.raises(ValueError, match="pad thickness"):
        render_gap_map(c, scene.pose, max_penetration_m=PAD_THICKNESS_M)
    with pytest.raises(ValueError, match="multiple"):
        render_gap_map(c, scene.pose, size_px=48)
    with pytest.raises(ValueError, match="4x4"):
        raycast_gap_map(c, np.eye(3), pad_body_id=scene.pad)
    c.removeBody(body)


def test_timing_per_call(scene: Scene) -> None:
    """Median wall time per call over 50 calls (printed; no bound asserted beyond sanity)."""
    c = scene.c
    scene.place(
        c.createCollisionShape(pybullet.GEOM_SPHERE, radius=SPHERE_R),
        (1e-3, 0.0, PAD_FACE_Z_M + SPHERE_R - 0.2e-3),
    )
    fns: dict[str, Callable[[], Array]] = {
        "raycast_gap_map": lambda: raycast_gap_map(c, scene.pose, pad_body_id=scene.pad),
        "render_gap_map": lambda: render_gap_map(c, scene.pose, pad_body_id=scene.pad),
    }
    for name, fn in fns.items():
        fn()
        times = []
        for _ in range(50):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        print(f"\n{name}: median {med * 1e6:.0f} us per call (50 calls)")
        assert med < 0.1
