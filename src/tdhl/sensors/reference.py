"""Reference pad gap maps by ray casting and by rendering, for benchmarking and cross-checks.

The tactile model computes, for each of the 32×32 taxels of a pad, the gap ``g_ij`` (m) between the
pad face and the touching object's surface along the pad normal (negative: penetration)
analytically. The two functions here compute the same ``(32, 32)`` map the way other tactile
simulators do, from PyBullet's own queries. They are **slow references** for the benchmark and for
cross-checking the analytic path, not the production path: they call the physics server once or a
few times per pad and build/parse buffers for every taxel.

* :func:`raycast_gap_map` — one ray per taxel (``rayTestBatch``), against **collision** shapes.
* :func:`render_gap_map` — one orthographic depth image (TinyRenderer ``getCameraImage``), against
  **visual** shapes (tessellated: spheres, cylinders and capsules are polyhedra there).

Conventions (as in :mod:`tdhl.sensors.grid`): ``pad_pose_world`` is the 4×4 homogeneous transform
pad frame → world; the pad frame has z out of the pad face, the face at ``z = PAD_FACE_Z_M`` and the
pad box centred on the frame origin; map row ``i`` runs along pad +y and column ``j`` along pad +x,
entry ``[i, j]`` belongs to the taxel centre ``taxel_coords_1d()[j], taxel_coords_1d()[i]``. A gap
is the distance from the taxel centre on the face to the first object surface met going along +z,
``+inf`` where no counted surface lies in the measured window
``[-max_penetration_m, +reach_m]``.

Direction of measurement. Both methods look **from behind the face outward** (along +z): the
surface that faces the pad is the first one a ray from the pad side meets. A ray cast from in front
of the face back toward it would first meet the object's far side (its top, for a sphere resting on
the pad) — or start inside the object — and report the wrong surface. The pad itself is removed
without changing the scene: ray hits on the pad's body are skipped (all hits of each ray are
collected, so the pad never hides what lies beyond it), and for the camera the pad's front face
is a back face (TinyRenderer culls those) while its back face lies behind the depth window.

Accuracy of PyBullet's rays (3.2.7, measured; see ``tests/test_sensors_reference.py``). Bullet casts
rays against convex shapes (box, sphere, capsule, cylinder, convex mesh) with
``btSubsimplexConvexCast``, which stops once within an absolute tolerance sized for metre-scale
scenes (bullet3 issues #34, #1947, #4464; drake #1712). At the pad's millimetre scale:

* a ray whose start lies within about 1–1.5 mm of a surface (or inside a sphere, heading toward its
  centre) reports a hit at fraction 0, the start point itself: such taxels read
  ``-max_penetration_m``. The default start, 2 mm behind the face, so measures penetrations down
  to about 0.5 mm;
* a ray starting **inside** a box, capsule, cylinder or convex mesh usually does not report it
  (axis-aligned, never), so penetrations deeper than ``max_penetration_m`` mostly read ``+inf``;
  but on a tilted box some rays from inside report it at fraction 0 (9 % of the rays starting at
  the centre of the tilted test pad) — which is why the pad must be named; a concave triangle
  mesh is two-sided and reports its exit surface;
* the hit point is close where the ray meets the surface near the point closest to its start (a
  sphere's lowest point) and off elsewhere: on a 10 mm sphere the error is <= 25 µm within 3 mm
  of the axis and 0.1–1.6 mm at 5–9 mm; on box faces typically ~0.1 mm, up to ~2 mm on a box
  tipped 30°; rays passing close to a silhouette report hits on a "halo" up to ~1.3 mm outside
  the true footprint. Convex-mesh hulls also read their collision margin (~1 mm).

TinyRenderer draws the visual shapes as triangle meshes: planar faces come out exact (depth
decoding is exact to float precision, < 0.1 µm here), but PyBullet tessellates a sphere primitive
into a coarse hull (0.6 mm median, 1.2 mm worst deviation from a 10 mm sphere over the pad); pass a
finely tessellated ``GEOM_MESH`` visual where a curved surface must be rendered accurately (a
64×128 UV sphere renders within 11 µm of the true one).
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

import numpy as np
import pybullet
from numpy.typing import ArrayLike, NDArray

from tdhl.arrays import Array
from tdhl.sensors.grid import PAD_FACE_Z_M, TAXELS_PER_SIDE, taxel_centres
from tdhl.sim.ur5e import PAD_SIZE_M, PAD_THICKNESS_M

DEFAULT_REACH_M = 0.01
"""Largest positive gap measured (m); farther surfaces read ``+inf``."""
DEFAULT_MAX_PENETRATION_M = PAD_FACE_Z_M
"""Deepest penetration measured (m): rays start, and the depth window begins, this far behind the
face — by default at the pad-frame origin, the centre of the pad box (inside the pad)."""

_MAX_HITS_PER_RAY = 8
"""Hits collected per ray (one ``rayTestBatch`` call per hit rank); a 12 mm ray rarely has 3."""

_CAMERA_BACKOFF_M = 1.0
"""The render camera sits this far behind the depth window (along −z of the pad): with a far eye,
TinyRenderer's back-face test (which uses the eye position, as for a perspective camera) is
within ~1° of the orthographic one, and depth precision is sub-nanometre."""

_SEG_OBJECT_MASK = (1 << 24) - 1


def pose_matrix(position: ArrayLike, quaternion_xyzw: ArrayLike) -> Array:
    """4×4 homogeneous transform from a position (m) and a PyBullet ``[x, y, z, w]`` quaternion."""
    x, y, z, w = (float(v) for v in np.asarray(quaternion_xyzw, dtype=np.float64))
    n = x * x + y * y + z * z + w * w
    if n == 0.0:
        raise ValueError("zero quaternion")
    s = 2.0 / n
    rot = np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )
    out = np.eye(4)
    out[:3, :3] = rot
    out[:3, 3] = np.asarray(position, dtype=np.float64).reshape(3)
    return out


def _pad_pose(pad_pose_world: ArrayLike) -> tuple[Array, Array]:
    """Rotation (3×3, columns = pad axes in world) and origin (world, m) of a pad pose."""
    t = np.asarray(pad_pose_world, dtype=np.float64)
    if t.shape != (4, 4):
        raise ValueError(f"pad_pose_world must be a 4x4 matrix, got shape {t.shape}")
    rot = t[:3, :3]
    if not np.allclose(rot.T @ rot, np.eye(3), atol=1e-6) or np.linalg.det(rot) <= 0:
        raise ValueError("pad_pose_world's rotation block is not a proper rotation")
    return rot, t[:3, 3]


def _check_window(reach_m: float, max_penetration_m: float) -> None:
    if not reach_m > 0:
        raise ValueError(f"reach_m must be positive, got {reach_m}")
    if not max_penetration_m > 0:
        raise ValueError(f"max_penetration_m must be positive, got {max_penetration_m}")


def _hit_counts(
    uid: NDArray[np.int64],
    link: NDArray[np.int64],
    pad_body_id: int | None,
    pad_link_index: int | None,
    body_ids: Collection[int] | None,
) -> NDArray[np.bool_]:
    """Which (body, link) hits count: not on the pad and, if given, in ``body_ids``."""
    ok = uid >= 0
    if pad_body_id is not None:
        on_pad = uid == pad_body_id
        if pad_link_index is not None:
            on_pad &= link == pad_link_index
        ok &= ~on_pad
    if body_ids is not None:
        ok &= np.isin(uid, np.fromiter(body_ids, dtype=np.int64))
    return ok


def _ray_batch(
    client: Any, start: Array, end: Array, hit_number: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], Array]:
    """One ``rayTestBatch`` call for the ``hit_number``-th hit of each ray.

    Returns hit ``(body id, link index, world position)`` per ray (id −1: no such hit).
    """
    res = client.rayTestBatch(
        rayFromPositions=start, rayToPositions=end, numThreads=1, reportHitNumber=hit_number
    )
    uid = np.fromiter((r[0] for r in res), dtype=np.int64, count=len(res))
    link = np.fromiter((r[1] for r in res), dtype=np.int64, count=len(res))
    pos = np.array([r[3] for r in res], dtype=np.float64).reshape(len(res), 3)
    return uid, link, pos


def raycast_gap_map(
    client: Any,
    pad_pose_world: ArrayLike,
    *,
    pad_body_id: int | None,
    pad_link_index: int | None = None,
    body_ids: Collection[int] | None = None,
    reach_m: float = DEFAULT_REACH_M,
    max_penetration_m: float = DEFAULT_MAX_PENETRATION_M,
) -> Array:
    """``(32, 32)`` gap map (m) from one ray per taxel against the collision shapes.

    Each ray runs along the pad normal from ``max_penetration_m`` behind the taxel centre to
    ``reach_m`` in front of it; the gap is the signed distance from the taxel centre to the
    nearest counted hit along +z of the pad (negative: the surface is behind the face, a
    penetration), ``+inf`` where the ray meets no counted body.

    * ``pad_body_id`` (required; ``None`` only for scenes without a pad body) and
      ``pad_link_index``: the pad's own body (every link of it when ``pad_link_index`` is
      ``None``); hits on it are ignored. The rays start inside the pad box, and PyBullet reports
      a box from inside at random-looking taxels (module docstring), so leaving the pad unnamed
      puts spurious ``-max_penetration_m`` readings on the map.
    * ``body_ids``: if given, only hits on these bodies count.

    All hits of each ray are collected — one ``rayTestBatch`` call of 1,024 rays per hit rank
    (``reportHitNumber`` = 0, 1, …, usually 2–3 calls) — so ignored bodies are looked through
    without re-casting from inside them. See the module docstring for what PyBullet's rays get
    wrong at this scale: a taxel reading ``-max_penetration_m`` means "hit at the ray start"
    (a penetration of about ``max_penetration_m - 1.5 mm`` or more), and off-axis hits on curved
    surfaces are approximate.
    """
    _check_window(reach_m, max_penetration_m)
    rot, origin = _pad_pose(pad_pose_world)
    normal = rot[:, 2]
    centres = taxel_centres() @ rot.T + origin  # (1024, 3) world
    start = centres - max_penetration_m * normal
    end = centres + reach_m * normal

    gap = np.full(centres.shape[0], np.inf)
    active = np.arange(centres.shape[0])
    for rank in range(_MAX_HITS_PER_RAY):
        uid, link, pos = _ray_batch(client, start[active], end[active], rank)
        hit = uid >= 0
        if not hit.any():
            break
        counted = _hit_counts(uid, link, pad_body_id, pad_link_index, body_ids)
        idx = active[counted]
        gap[idx] = np.minimum(gap[idx], (pos[counted] - centres[idx]) @ normal)
        active = active[hit]
    return gap.reshape(TAXELS_PER_SIDE, TAXELS_PER_SIDE)


def tiny_renderer_ortho_matrix(
    left: float, right: float, bottom: float, top: float, near: float, far: float
) -> list[float]:
    """Orthographic projection (column-major 16-list) that TinyRenderer renders correctly.

    x and y are the textbook orthographic rows (eye-space box ``[left, right] × [bottom, top]``,
    m); ``w`` is 1. The z row is the *perspective* one, ``z_clip = -(f+n)/(f-n) z_eye - 2fn/(f-n)``:
    TinyRenderer infers near/far from ``P[10], P[14]`` as if the matrix were a perspective one
    (``n = P14/(P10-1)``, ``f = P14/(P10+1)``) and discards fragments with ``z_clip`` outside
    ``[-n, f]``, so the textbook orthographic z row (``-2/(f-n)``, ``-(f+n)/(f-n)``) shows only a
    thin wrong slab. With this z row the visible depths are exactly ``[near, far]`` and the
    returned depth buffer decodes with the usual formula ``d = f n / (f - (f - n) z_buf)``
    (:func:`decode_depth`), now exact and linear in the scene.
    """
    if not (right > left and top > bottom and far > near > 0):
        raise ValueError("need right > left, top > bottom and far > near > 0")
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 / (right - left)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 2] = -(far + near) / (far - near)
    m[2, 3] = -2.0 * far * near / (far - near)
    m[3, 3] = 1.0
    return [float(v) for v in m.T.ravel()]


def decode_depth(depth_buffer: Array, near: float, far: float) -> Array:
    """Eye distance (m) from a PyBullet depth buffer (``[0, 1]``, OpenGL convention)."""
    z = np.asarray(depth_buffer, dtype=np.float64)
    out: Array = far * near / (far - (far - near) * z)
    return out


def render_gap_map(
    client: Any,
    pad_pose_world: ArrayLike,
    *,
    reach_m: float = DEFAULT_REACH_M,
    size_px: int = TAXELS_PER_SIDE,
    max_penetration_m: float = DEFAULT_MAX_PENETRATION_M,
    pad_body_id: int | None = None,
    pad_link_index: int | None = None,
    body_ids: Collection[int] | None = None,
) -> Array:
    """``(32, 32)`` gap map (m) from one orthographic TinyRenderer depth image of the visual shapes.

    The camera looks along +z of the pad from behind it, through an orthographic window exactly
    the 20 mm × 20 mm pad, and sees depths from ``max_penetration_m`` behind the face to
    ``reach_m`` in front of it (:func:`tiny_renderer_ortho_matrix`). Samples: TinyRenderer evaluates
    coverage and depth at integer pixel coordinates (pixel corners of the NDC → pixel map), so the
    window is shifted by half a sample to put the samples on the taxel centres; with
    ``size_px = 32`` there is one sample per taxel, with ``size_px = 32·k`` a k×k grid per taxel
    cell, reduced by its minimum (the nearest surface in the cell). Image rows come out top to
    bottom; the camera axes are chosen so that row ``i`` ↔ pad +y and column ``j`` ↔ pad +x
    without flips.

    ``+inf`` where the background shows (nothing in the window), on pixels of the pad
    (``pad_body_id`` / ``pad_link_index``, every link when the index is ``None``, read from the
    segmentation mask) and, if ``body_ids`` is given, on pixels of other bodies — a render cannot
    look through a body, so an excluded body in front hides what is behind it. The pad itself
    does not occlude: its front face is a back face for this camera (culled) and its back face
    lies behind the window as long as ``max_penetration_m < PAD_THICKNESS_M`` (checked).
    """
    _check_window(reach_m, max_penetration_m)
    if max_penetration_m >= PAD_THICKNESS_M:
        raise ValueError(
            f"max_penetration_m must be below the pad thickness {PAD_THICKNESS_M} m, or the pad's "
            f"back face would enter the depth window and hide everything, got {max_penetration_m}"
        )
    if size_px < TAXELS_PER_SIDE or size_px % TAXELS_PER_SIDE:
        raise ValueError(f"size_px must be a positive multiple of {TAXELS_PER_SIDE}, got {size_px}")
    rot, origin = _pad_pose(pad_pose_world)

    near = _CAMERA_BACKOFF_M
    far = near + max_penetration_m + reach_m
    eye = origin + rot[:, 2] * (PAD_FACE_Z_M - max_penetration_m - near)
    # camera axes in world: x_cam = pad x, y_cam = -pad y, z_cam = -pad z (looks along pad +z)
    cam = np.column_stack([rot[:, 0], -rot[:, 1], -rot[:, 2]])
    view = np.eye(4)
    view[:3, :3] = cam.T
    view[:3, 3] = -cam.T @ eye
    step = PAD_SIZE_M / size_px
    lo = -PAD_SIZE_M / 2 + step / 2  # sample q sits at lo + q*step = sub-cell centre
    proj = tiny_renderer_ortho_matrix(lo, lo + PAD_SIZE_M, lo, lo + PAD_SIZE_M, near, far)

    _, _, _, depth, seg = client.getCameraImage(
        width=size_px,
        height=size_px,
        viewMatrix=[float(v) for v in view.T.ravel()],
        projectionMatrix=proj,
        renderer=pybullet.ER_TINY_RENDERER,
        flags=pybullet.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX,
        shadow=0,
    )
    depth_img = np.asarray(depth, dtype=np.float64).reshape(size_px, size_px)
    seg_img = np.asarray(seg, dtype=np.int64).reshape(size_px, size_px)
    # y_cam = -pad y and the buffer comes out flipped top-to-bottom: row r ↔ pad y ascending
    gap = decode_depth(depth_img, near, far) - (near + max_penetration_m)

    uid = np.where(seg_img >= 0, seg_img & _SEG_OBJECT_MASK, -1)
    link = np.where(seg_img >= 0, (seg_img >> 24) - 1, -1)
    counted = _hit_counts(uid, link, pad_body_id, pad_link_index, body_ids)
    gap = np.where(counted, gap, np.inf)
    k = size_px // TAXELS_PER_SIDE
    if k > 1:
        gap = gap.reshape(TAXELS_PER_SIDE, k, TAXELS_PER_SIDE, k).min(axis=(1, 3))
    return gap
