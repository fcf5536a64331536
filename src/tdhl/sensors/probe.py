"""Probe bench (docs/design.md §4.3): press an object on a pad with a known force, optionally slide.

Scene: gravity off; one pad (the gripper pad's geometry and friction) on a prismatic carriage
along world x, face up; the object rests on the face in a chosen orientation, held by a slider
constraint that lets it move only along world z (no rotation), and is pushed down with a constant
external force. After ``slide_start_s`` the carriage moves at ``slide_speed`` so the pad slides
under the object. Everything the suite records is returned, with the simulator's ground truth
beside it (labelled ``gt_``).
"""

from __future__ import annotations

import dataclasses
import io
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import pybullet

from tdhl.arrays import Array
from tdhl.limits import Range, check_snr_db
from tdhl.sensors.frame import TactileFrame
from tdhl.sensors.grid import PAD_FACE_Z_M
from tdhl.sensors.suite import PadRef, SuiteConfig, TactileSuite
from tdhl.sim.bodies import BodyBuilder, object_extents, quat_matrix, rest_orientation
from tdhl.sim.catalog import Catalog, ObjectSpec, load_catalog
from tdhl.sim.robot import PAD_FRICTION
from tdhl.sim.ur5e import GRIP_FORCE_MAX_N, PAD_SIZE_M, PAD_THICKNESS_M
from tdhl.sim.world import World, WorldConfig

CONTROL_HZ = 100

# The bench's inputs, each within a physical range (a refusal names it, the value and the range):
FORCE_N = Range(0.5, GRIP_FORCE_MAX_N, "N")
"""Press force: up to the gripper's 235 N maximum (a pad never feels more from a grasp), down to
0.5 N, where the array still reads a flat face's total within 1 % (spread over all 1,024 taxels
it is a few ADC counts each; at 0.1 N the reading is 22 % low, lost in the quantisation). Below
the gripper's 3 N minimum grip is still physical: the light first touch of a grasp."""
SLIDE_SPEED_M_S = Range(0.0, 0.5, "m/s")
"""Slide speed of the pad under the object: 0 (no slide) to half the UR5e's 1 m/s tool-speed
limit; the slips the tasks see stay below 0.1 m/s."""
DURATION_S = Range(2.0 / CONTROL_HZ, 60.0, "s")
"""Recording length: at least two 10 ms control ticks (the first frame is read before the press
reaches the pad, so one tick records 0 N), at most a minute (6,000 pressure frames, 60,000 film
samples)."""
CONTACT_XY_M = Range(-PAD_SIZE_M / 2, PAD_SIZE_M / 2, "m")
"""Offset of the object over the pad face, each axis: within the 20 mm pad, else it misses it."""
CARRIAGE_MASS_KG = 1.0
"""Mass of the pad's carriage: a light pad against a constrained object makes the solver stall
the slide on high-friction materials (the motor loses to the contact), a heavy carriage does not."""


@dataclass(frozen=True)
class ProbeResult:
    """A probe recording; arrays follow the ``tdhl probe --out`` npz contract."""

    pressure: Array
    """``(T, 32, 32)`` N per taxel, 100 Hz."""
    t_pressure: Array
    film: Array
    """``(T_f,)`` N, 1 kHz."""
    vibration: Array
    """``(T_f,)`` N, 1 kHz."""
    t_film: Array
    temperature: Array
    """``(T,)`` °C, 100 Hz."""
    t_temperature: Array
    slip: Array
    """``(T_f,)`` δ (N) at 1 kHz."""
    gt_normal_force: Array
    """``(T,)`` PyBullet normal force on the pad (N) at the pressure timestamps."""
    gt_slip_speed: Array
    """``(T_f,)`` true slip speed (m/s) at 1 kHz."""
    gt_normal_force_film: Array
    """``(T_f,)`` PyBullet contact normal force (N) at 1 kHz (sampled at the suite's kinematics
    rate and held)."""
    frames: tuple[TactileFrame, ...] = ()
    """The suite's frames, one per 10 ms tick (not written to the npz)."""

    def save_npz(self, path: str | Path) -> Path:
        """Write all arrays to ``path`` (.npz) atomically."""
        from tdhl.util import atomic_write_bytes

        buf = io.BytesIO()
        arrays = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "frames"}
        np.savez(buf, **arrays)
        return atomic_write_bytes(path, buf.getvalue())


def _resolve(obj: str | ObjectSpec, objects: str | Path | Catalog | None) -> ObjectSpec:
    if isinstance(obj, ObjectSpec):
        return obj
    catalog = objects if isinstance(objects, Catalog) else load_catalog(objects)
    return catalog.get(obj)


def build_probe_pad(world: World) -> PadRef:
    """A pad (gripper pad geometry) on a prismatic x carriage; face up at z = PAD_FACE_Z_M."""
    c = world.client
    half = [PAD_SIZE_M / 2, PAD_SIZE_M / 2, PAD_THICKNESS_M / 2]
    col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half)
    vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=[0.9, 0.5, 0.1, 1])
    body = c.createMultiBody(
        baseMass=0.0,
        basePosition=[0.0, 0.0, 0.0],
        linkMasses=[CARRIAGE_MASS_KG],
        linkCollisionShapeIndices=[col],
        linkVisualShapeIndices=[vis],
        linkPositions=[[0.0, 0.0, 0.0]],
        linkOrientations=[[0.0, 0.0, 0.0, 1.0]],
        linkInertialFramePositions=[[0.0, 0.0, 0.0]],
        linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]],
        linkParentIndices=[0],
        linkJointTypes=[pybullet.JOINT_PRISMATIC],
        linkJointAxis=[[1.0, 0.0, 0.0]],
    )
    world.add_body("probe_pad", body)
    c.changeDynamics(
        body, 0, lateralFriction=PAD_FRICTION, spinningFriction=1.0, rollingFriction=0.0
    )
    c.changeDynamics(body, 0, jointDamping=0.0, linearDamping=0.0, angularDamping=0.0)
    c.setJointMotorControl2(body, 0, pybullet.VELOCITY_CONTROL, targetVelocity=0.0, force=1e4)
    return PadRef(body, 0)


class ProbeBench:
    """The probe scene, live: a pad, an object pressed onto it with a constant force, a suite.

    :func:`probe` records with it; tests and benchmarks use it to reach the suite and world.
    ``position_m`` (object frame origin, world) overrides ``contact_xy_m`` placement.
    """

    def __init__(
        self,
        spec: ObjectSpec,
        normal_force: float,
        *,
        orientation: tuple[float, float, float, float] | None = None,
        contact_xy_m: tuple[float, float] = (0.0, 0.0),
        position_m: tuple[float, float, float] | None = None,
        config: SuiteConfig | None = None,
        seed: int = 0,
    ) -> None:
        FORCE_N.check("probe normal_force", normal_force)
        for v in contact_xy_m:
            CONTACT_XY_M.check("probe contact_xy_m", v, "(each axis, over the pad face)")
        self.spec = spec
        self.normal_force = normal_force
        self.world = world = World(WorldConfig(gravity_m_s2=0.0))
        c = world.client
        self.pad = build_probe_pad(world)
        quat = orientation if orientation is not None else rest_orientation(spec)
        if position_m is None:
            lo, _ = object_extents(spec, quat)
            position_m = (contact_xy_m[0], contact_xy_m[1], PAD_FACE_Z_M - float(lo[2]))
        self.body = body = BodyBuilder(world).spawn(spec, position_m, quat, "probe_object").body_id
        base_pos, base_orn = c.getBasePositionAndOrientation(body)
        # The slider axis is given in the object's frame: world z seen from the object.
        axis = quat_matrix(tuple(base_orn)).T @ np.array([0.0, 0.0, 1.0])
        slider = c.createConstraint(
            body,
            -1,
            -1,
            -1,
            pybullet.JOINT_PRISMATIC,
            axis.tolist(),
            [0, 0, 0],
            base_pos,
            childFrameOrientation=base_orn,
        )
        c.changeConstraint(slider, maxForce=1e4)
        world.add_hook("probe_push", self._push)
        self.suite = TactileSuite(world, [self.pad], config, seed=seed)
        self.suite.attach(body, spec)

    def _push(self, world: World) -> None:
        c = world.client
        p, _ = c.getBasePositionAndOrientation(self.body)
        c.applyExternalForce(self.body, -1, [0.0, 0.0, -self.normal_force], p, pybullet.WORLD_FRAME)

    def slide(self, speed_m_s: float) -> None:
        """Move the pad's carriage along world x at ``speed_m_s`` from now on."""
        self.world.client.setJointMotorControl2(
            self.pad.body,
            self.pad.link,
            pybullet.VELOCITY_CONTROL,
            targetVelocity=speed_m_s,
            force=1e4,
        )

    def tick(self) -> TactileFrame:
        """Advance one 10 ms control tick and read the suite."""
        self.world.step(self.world.check_rate(CONTROL_HZ, "probe read"))
        return self.suite.read()

    def close(self) -> None:
        self.suite.close()
        self.world.close()

    def __enter__(self) -> ProbeBench:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def probe(
    obj: str | ObjectSpec,
    normal_force: float,
    slide_speed: float = 0.0,
    duration: float = 1.0,
    noise_snr_db: float | None = None,
    seed: int = 0,
    *,
    objects: str | Path | Catalog | None = None,
    orientation: tuple[float, float, float, float] | None = None,
    contact_xy_m: tuple[float, float] = (0.0, 0.0),
    slide_start_s: float = 0.25,
    config: SuiteConfig | None = None,
) -> ProbeResult:
    """Press ``obj`` (catalog name or spec) onto a pad with ``normal_force`` N; see module doc.

    ``orientation`` (xyzw) defaults to the object's resting orientation (its flat side down);
    ``contact_xy_m`` shifts the object over the pad face (pad frame, m).

    Inputs outside their physical ranges raise :class:`ValueError` naming the range:
    ``normal_force`` :data:`FORCE_N` (0.5–235 N), ``slide_speed`` :data:`SLIDE_SPEED_M_S`
    (0–0.5 m/s), ``duration`` :data:`DURATION_S` (0.02–60 s), ``noise_snr_db``
    :data:`~tdhl.limits.SNR_DB` (0–60 dB) or None, ``contact_xy_m`` within the pad (±10 mm).
    """
    # Every input against its range (FORCE_N ... say why) before the catalog or the world.
    FORCE_N.check("probe normal_force", normal_force)
    SLIDE_SPEED_M_S.check("probe slide_speed", slide_speed)
    DURATION_S.check("probe duration", duration)
    check_snr_db("probe noise_snr_db", noise_snr_db)
    for v in contact_xy_m:
        CONTACT_XY_M.check("probe contact_xy_m", v, "(each axis, over the pad face)")
    if slide_speed > 0:
        Range(0.0, max(0.0, duration - 1.0 / CONTROL_HZ), "s").check(
            "probe slide_start_s", slide_start_s, "(the slide must start within the recording)"
        )
    spec = _resolve(obj, objects)
    cfg = dataclasses.replace(config or SuiteConfig(), noise_snr_db=noise_snr_db)
    with ProbeBench(
        spec,
        normal_force,
        orientation=orientation,
        contact_xy_m=contact_xy_m,
        config=cfg,
        seed=seed,
    ) as bench:
        sliding = False
        frames = []
        for _ in range(round(duration * CONTROL_HZ)):
            if slide_speed > 0 and not sliding and bench.world.time_s >= slide_start_s - 1e-9:
                bench.slide(slide_speed)
                sliding = True
            frames.append(bench.tick())
    film = np.concatenate([f.film[0] for f in frames])
    t_film = np.concatenate([f.t_film_s for f in frames])
    gt_force_film = np.concatenate([f.truth.normal_force_trace_n[0] for f in frames])
    t_pressure = np.array([f.t_pressure_s for f in frames])
    idx = np.searchsorted(t_film, t_pressure - 1e-9)
    return ProbeResult(
        pressure=np.stack([f.pressure[0] for f in frames]),
        t_pressure=t_pressure,
        film=film,
        vibration=np.concatenate([f.vibration[0] for f in frames]),
        t_film=t_film,
        temperature=np.array([f.temperature[0] for f in frames]),
        t_temperature=np.array([f.t_temperature_s for f in frames]),
        slip=np.concatenate([f.slip_trace for f in frames]),
        gt_normal_force=gt_force_film[np.clip(idx, 0, len(t_film) - 1)],
        gt_slip_speed=np.concatenate([f.truth.slip_speed_trace_m_s[0] for f in frames]),
        gt_normal_force_film=gt_force_film,
        frames=tuple(frames),
    )
