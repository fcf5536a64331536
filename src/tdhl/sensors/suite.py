"""The :class:`TactileSuite`: every tactile channel of the gripper's pads, driven by the physics.

The suite registers one per-physics-step hook on the :class:`~tdhl.sim.world.World`. Every step
it reads the load on each pad (the pad joint's reaction force, one ``getJointStates`` call per
body) for the 1 kHz channels (thin film, vibration, slip estimate), which run block-wise in a
compiled loop once per pressure period. While no pad touched anything at the last contact
sample, the load cells read zero and the hook lets one ``stepSimulation`` call span the steps up
to the next sample (issue 16: ``chunk_limit``, see :mod:`tdhl.sim.world`), buffering the same
per-step rows; while a pad touches, every physics step is its own call and is read. Every 1 kHz
sample is produced exactly as before (tests/test_sim_world.py and the recorded digests in
tests/test_sensors.py check it bit for bit). At ``kinematics_hz`` (100 Hz by default) it reads
the pads' PyBullet contacts once — touched surface, contact force, slip speed at the contact,
held until the next sample — and at the pressure and temperature rates it computes the 32×32
arrays from the contact geometry and the contact temperature. :meth:`TactileSuite.read` returns
what accumulated since the last read as a :class:`~tdhl.sensors.frame.TactileFrame`. One suite
per world (its hook has a fixed name).

Inputs are physical — contact forces and points, link poses and velocities, the touched
material's catalog properties (friction, roughness, texture period, stiffness, effusivity,
temperature) — because those are what produce the signals in a real skin. The outputs are sensor
readings; the privileged contact state is returned beside them in ``frame.truth``, labelled.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tdhl.arrays import Array
from tdhl.limits import check_snr_db
from tdhl.sensors import _kernels as kn
from tdhl.sensors.calibration import load_calibration
from tdhl.sensors.channels import FastChannels
from tdhl.sensors.film import FilmConfig
from tdhl.sensors.frame import CONTACT_FORCE_N, ContactTruth, TactileFrame
from tdhl.sensors.geometry import GeometryCache
from tdhl.sensors.grid import (
    PAD_FACE_Z_M,
    TAXEL_AREA_M2,
    TAXEL_PITCH_M,
    TAXELS_PER_SIDE,
    taxel_coords_1d,
)
from tdhl.sensors.pressure import (
    TEXTURE_DIR,
    PressureConfig,
    contact_stiffness_pa_per_m,
    texture_depth,
)
from tdhl.sensors.slip import SlipConfig
from tdhl.sensors.texture import TextureConfig
from tdhl.sensors.thermal import ThermalConfig, ThermalSensor
from tdhl.sim.catalog import Material, ObjectSpec
from tdhl.sim.world import World

HOOK_NAME = "tactile_suite"


@dataclass(frozen=True)
class SurfaceProps:
    """The touched surface's properties that shape tactile signals."""

    friction: float
    roughness_um: float
    texture_period_mm: float
    stiffness_n_m: float | None
    effusivity: float
    temperature_c: float

    @staticmethod
    def of(material: Material) -> SurfaceProps:
        return SurfaceProps(
            friction=material.friction,
            roughness_um=material.roughness_um,
            texture_period_mm=material.texture_period_mm,
            stiffness_n_m=material.stiffness,
            effusivity=material.effusivity,
            temperature_c=material.temperature_c,
        )


DEFAULT_SURFACE = SurfaceProps(
    friction=0.5,
    roughness_um=5.0,
    texture_period_mm=1.0,
    stiffness_n_m=None,
    effusivity=470.0,
    temperature_c=22.0,
)
"""Used for bodies the suite was not told about (tables, fixtures): wood-like, rigid."""


@dataclass(frozen=True)
class SuiteConfig:
    """Settings of the whole tactile suite."""

    pressure: PressureConfig = field(default_factory=PressureConfig)
    """Pressure-array model."""
    film: FilmConfig = field(default_factory=FilmConfig)
    """Thin-film force model."""
    texture: TextureConfig = field(default_factory=TextureConfig)
    """Vibration model."""
    thermal: ThermalConfig = field(default_factory=ThermalConfig)
    """Temperature model."""
    slip: SlipConfig = field(default_factory=SlipConfig)
    """Slip estimator."""
    noise_snr_db: float | None = None
    """SNR of every channel's Gaussian noise (dB, 0–60); None: noise off (20 "real", 10 stress)."""
    kinematics_hz: float = 100.0
    """Rate at which contact-point slip velocities are sampled (held in between)."""

    def __post_init__(self) -> None:
        # 0–60 dB: below 0 the noise drowns the signal (see tdhl.limits.SNR_DB).
        check_snr_db("SuiteConfig.noise_snr_db", self.noise_snr_db)


@dataclass(frozen=True)
class ChannelSpec:
    """What a channel outputs (robosuite-style observable declaration)."""

    name: str
    """Field of :class:`~tdhl.sensors.frame.TactileFrame`."""
    shape: tuple[int, ...]
    """Shape per read (K = physics steps per pressure period)."""
    rate_hz: float
    """Sample rate."""
    unit: str
    corruption: tuple[str, ...]
    """The corruption chain, in order."""


@dataclass(frozen=True)
class PadRef:
    """A pad: the body and link carrying it (pad frame: z out of the face, see grid.py)."""

    body: int
    link: int


class TactileSuite:
    """Tactile sensing on a set of pads of one world."""

    _touched: list[tuple[int, int] | None]

    def __init__(
        self,
        world: World,
        pads: list[PadRef],
        config: SuiteConfig | None = None,
        seed: int | np.random.Generator = 0,
    ) -> None:
        if not pads:
            raise ValueError("TactileSuite needs at least one pad")
        self.world = world
        self.pads = list(pads)
        self.config = cfg = config or SuiteConfig()
        root = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        # Separate streams: signal synthesis (texture, dead taxels) vs. corruption noise, so a
        # noisy and a noiseless run of the same seed differ by the noise alone.
        self.rng, self.noise_rng = root.spawn(2)
        n = len(pads)
        dt = world.dt_s
        self.pressure_every = world.check_rate(cfg.pressure.rate_hz, "pressure array")
        self.thermal_every = world.check_rate(cfg.thermal.rate_hz, "temperature")
        self.kinematics_every = world.check_rate(cfg.kinematics_hz, "contact kinematics")
        if self.pressure_every % self.kinematics_every:
            raise ValueError(
                f"SuiteConfig.kinematics_hz ({cfg.kinematics_hz} Hz) must be a multiple of the "
                f"pressure rate ({cfg.pressure.rate_hz} Hz): pressure frames reuse its contacts"
            )
        self.channels = FastChannels(cfg.film, cfg.texture, cfg.slip, n, dt, cfg.noise_snr_db)
        self.thermal = ThermalSensor(cfg.thermal, n, cfg.noise_snr_db)
        cal = load_calibration()
        idx = np.arange(n) % cal["k_true"].shape[0]
        self._k_true = cal["k_true"][idx]
        self._k_cal = cal["k_cal"][idx]
        self._alive = (
            self.rng.random((n, TAXELS_PER_SIDE, TAXELS_PER_SIDE))
            >= cfg.pressure.dead_taxel_fraction
        ).astype(np.float64)
        self._adc_table = kn.inverse_table(cfg.pressure.adc_bits)
        self._dt = dt
        # One block's buffer holds, per physics step, P loads, P slip speeds, P contact forces
        # and the time.
        self._step_width = 3 * n + 1
        self._block_size = self.pressure_every * self._step_width
        snr_db = cfg.noise_snr_db
        self._noise_ratio = 0.0 if snr_db is None else 10.0 ** (-snr_db / 10.0)
        self._pressure_w = min(1.0, self.pressure_every * dt / cfg.pressure.noise_tau_s)
        self._pressure_normals = (
            np.empty((n, TAXELS_PER_SIDE, TAXELS_PER_SIDE)) if snr_db is not None else None
        )
        self._constants: dict[tuple[int, int], tuple[float, float, float]] = {}
        self._no_normals = np.zeros((0, 0, 0))
        self._gx = taxel_coords_1d()
        self._gy = taxel_coords_1d()
        self._geometry = GeometryCache(world.client)
        joints: dict[int, list[int]] = {}
        for p in self.pads:
            joints.setdefault(p.body, []).append(p.link)
            world.client.enableJointForceTorqueSensor(p.body, p.link, True)
        # Pads of one body in order; the suite's pad order must match (checked here).
        self._pad_joints = list(joints.items())
        self._joint_readers = [
            functools.partial(world.client.getJointStates, body, links)
            for body, links in self._pad_joints
        ]
        flat = [PadRef(b, link) for b, links in self._pad_joints for link in links]
        if flat != self.pads:
            raise ValueError("TactileSuite: list the pads of one body together, in link order")
        self._surfaces: dict[int, list[SurfaceProps]] = {}
        self.reset()
        world.add_hook(HOOK_NAME, self._on_physics_step, chunk_limit=self._chunk_limit)

    # -- setup ---------------------------------------------------------------------------------
    def channel_specs(self) -> tuple[ChannelSpec, ...]:
        """Shape, rate, unit and corruption chain of every channel of a frame."""
        cfg = self.config
        n = len(self.pads)
        k = self.pressure_every
        physics_hz = 1.0 / self.world.dt_s
        side = TAXELS_PER_SIDE
        noise = () if cfg.noise_snr_db is None else (f"gaussian {cfg.noise_snr_db:g} dB SNR",)
        return (
            ChannelSpec(
                "pressure",
                (n, side, side),
                cfg.pressure.rate_hz,
                "N per taxel",
                ("crosstalk", "dead taxels", *noise, "eq. 8 voltage", "ADC", "calibration"),
            ),
            ChannelSpec(
                "film",
                (n, k),
                physics_hz,
                "N",
                ("first-order lag", "hysteresis", "temperature drift", *noise, "correction"),
            ),
            ChannelSpec("vibration", (n, k), physics_hz, "N", (*noise, "quantisation")),
            ChannelSpec("temperature", (n,), cfg.thermal.rate_hz, "°C", (*noise, "quantisation")),
            ChannelSpec("slip", (), physics_hz, "N (δ)", ("estimated from vibration and film",)),
        )

    @classmethod
    def for_robot(
        cls,
        world: World,
        robot: Any,
        config: SuiteConfig | None = None,
        seed: int | np.random.Generator = 0,
    ) -> TactileSuite:
        """The gripper's two pads (0 left, 1 right) of a :class:`~tdhl.sim.robot.Robot`."""
        return cls(world, [PadRef(robot.id, link) for link in robot.pad_links], config, seed)

    def attach(self, body_id: int, spec: ObjectSpec) -> None:
        """Tell the suite which catalog object a body is (its parts' materials, by link)."""
        self._surfaces[body_id] = [SurfaceProps.of(p.material) for p in spec.parts]
        self._geometry.forget(body_id)
        self._constants = {}
        self._touched = [None] * len(self.pads)

    def detach(self, body_id: int) -> None:
        self._surfaces.pop(body_id, None)
        self._geometry.forget(body_id)
        self._constants = {}
        self._touched = [None] * len(self.pads)

    def surface(self, body: int, link: int) -> SurfaceProps:
        parts = self._surfaces.get(body)
        if parts is None:
            return DEFAULT_SURFACE
        return parts[min(max(link + 1, 0), len(parts) - 1)]

    def reset(self) -> None:
        """Clear all channel states and buffers (call after a world reset/restore)."""
        n = len(self.pads)
        self.channels.reset()
        self.thermal.reset()
        self._pressure_power = np.zeros((n, 2))
        # The current block's per-step values in one flat list (cheaper than numpy per
        # element): per step P loads, P slip speeds, P contact forces, then the time.
        self._blk: list[float] = []
        self._props: list[SurfaceProps] = [DEFAULT_SURFACE] * n
        self._material_columns: tuple[Array, Array, Array] | None = None
        self._thermal_props: tuple[list[float], list[float]] | None = None
        self._sampled_pads: list[Any] = []
        self._sampled_links: dict[tuple[int, int], tuple[Any, ...]] = {}
        self._touched = [None] * n
        self._pads_loaded = True  # read the load cells until a contact sample says otherwise
        self._sampled = (-1, -1)  # (physics step, world version) of the last contact sample
        self._loaded_before_sample = True
        self._zero_forces = [0.0] * n
        self._no_pad_states: list[Any] = [None] * n
        self._slip_hold = [0.0] * n
        self._truth_force = [0.0] * n
        # Processed blocks since the last read, (5P+2, K) each (see FastChannels.process_steps).
        self._out_blocks: list[Array] = []
        self._pressure = np.zeros((n, TAXELS_PER_SIDE, TAXELS_PER_SIDE))
        self._voltage = np.zeros_like(self._pressure)
        # The latest pressure and voltage arrays go to the next frame as they are (the next
        # pressure sample writes fresh ones); a read without a new sample in between copies.
        self._pressure_shared = False
        self._clean_pressure = np.zeros_like(self._pressure)
        self._clean_in = np.zeros_like(self._pressure)  # the pad fields, the chain's input
        self._field_on = [False] * n  # pads whose row of _clean_in is non-zero
        self._t_pressure = -1.0
        self._t_temperature = -1.0
        self._truth = ContactTruth(np.zeros((n, 0)), np.zeros((n, 0)))

    def close(self) -> None:
        self.world.remove_hook(HOOK_NAME)

    # -- per physics step ----------------------------------------------------------------------
    def _read_contacts(self) -> list[list[tuple[Any, ...]]]:
        """Contact points (PyBullet tuples, normal force > 0) of each pad."""
        get = self.world.client.getContactPoints
        return [
            [cp for cp in get(bodyA=pad.body, linkIndexA=pad.link) if cp[9] > 0.0]
            for pad in self.pads
        ]

    def _chunk_limit(self, world: World) -> int:
        """How many physics steps from now one ``stepSimulation`` call may span for the suite
        (the world asks before each call; see :mod:`tdhl.sim.world`): 1 while a pad touches
        something (the load cells are read every step), else up to the next contact sample
        (taken here when it is due: a touch it finds is read from the next step on, as when
        every step was its own call)."""
        step = world.step_count
        kin = self.kinematics_every
        phase = step % kin
        if phase == 0 and self._sampled != (step, world.version):
            self._sample(world)
        if self._pads_loaded:
            return 1
        return kin - phase

    def _sample(self, world: World) -> None:
        """The contact sample of the coming physics step (and the pressure frame when due)."""
        step = world.step_count
        self._sampled = (step, world.version)
        # This step's load-cell reading goes by the sample before (as when the reading came
        # first and the sample second in one hook): kept for _on_physics_step.
        self._loaded_before_sample = self._pads_loaded
        contacts = self._read_contacts()
        self._sample_contacts(contacts)
        if step % self.pressure_every == 0:
            self._update_pressure(contacts)
            self._t_pressure = step * self._dt

    def _on_physics_step(self, world: World) -> None:
        step = world.step_count
        loaded = self._pads_loaded
        if step % self.kinematics_every == 0:
            if self._sampled != (step, world.version):
                self._sample(world)
            loaded = self._loaded_before_sample
        # The film's load every step: the pad joint's reaction force along the pad normal (what a
        # load cell behind the skin measures: all contact normal forces plus the pad's inertia).
        blk = self._blk
        k = world.chunk_steps
        if k == 1:
            if loaded:
                self._read_loads(blk)
            else:
                # No pad touched anything at the last contact sample: the load cell reads zero
                # (its only other input, the 10 g pad's inertia, is below a millinewton), so the
                # per-step joint read is skipped. It resumes from the sample that sees a contact,
                # so a touch reaches the film at most one contact period (10 ms) late.
                blk += self._zero_forces
            blk += self._slip_hold
            blk += self._truth_force
            blk.append(step * self._dt)
            if step % self.thermal_every == 0:
                self._update_thermal(step * self._dt)
            if len(blk) == self._block_size:
                self._process_block()
            return
        # One call spans k steps (only while no pad is loaded, and never past the next contact
        # sample): each step's row is what the single-step branch above would have buffered.
        dt = self._dt
        row = self._slip_hold + self._truth_force
        for s in range(step, step + k):
            if s == step and loaded:  # loaded until this very sample: its reading comes first
                self._read_loads(blk)
            else:
                blk += self._zero_forces
            blk += row
            blk.append(s * dt)
            if s % self.thermal_every == 0:
                self._update_thermal(s * dt)
            if len(blk) == self._block_size:
                self._process_block()

    def _read_loads(self, blk: list[float]) -> None:
        """Append each pad's load-cell reading (N, compressive part) of the current state."""
        for get_states in self._joint_readers:
            for st in get_states():
                fz = st[2][2]
                blk.append(fz if fz > 0.0 else 0.0)

    def _update_thermal(self, t: float) -> None:
        columns = self._thermal_props
        if columns is None:  # rebuilt only when a pad touches something new
            props = self._props
            columns = ([p.temperature_c for p in props], [p.effusivity for p in props])
            self._thermal_props = columns
        self.thermal.step(
            [f > CONTACT_FORCE_N for f in self._truth_force],
            columns[0],
            columns[1],
            self.noise_rng,
        )
        self._t_temperature = t

    def _process_block(self) -> None:
        """Run the 1 kHz channel models over the buffered physics steps."""
        blk = self._blk
        if not blk:
            return
        # One conversion for the whole block: (K steps, 3P+1) rows of load, slip, truth, time.
        steps = np.array(blk).reshape(-1, self._step_width)
        if self._material_columns is None:  # rebuilt only when a pad touches something new
            props = self._props
            self._material_columns = (
                np.array([p.friction for p in props]),
                np.array([p.roughness_um for p in props]),
                np.array([p.texture_period_mm for p in props]),
            )
        friction, roughness, period = self._material_columns
        self._out_blocks.append(
            self.channels.process_steps(
                steps,
                friction,
                roughness,
                period,
                self.thermal.true_c,
                self.thermal.last_c,
                self.rng,
                self.noise_rng,
            )
        )
        blk.clear()

    def _sample_contacts(self, contacts: list[list[tuple[Any, ...]]]) -> None:
        """Update the touched surfaces, contact forces and slip speeds (held until next sample)."""
        if not any(contacts):  # nothing touches: every held value is zero
            self._sampled_pads = self._no_pad_states
            self._sampled_links = {}
            self._pads_loaded = False
            self._slip_hold[:] = self._zero_forces
            self._truth_force[:] = self._zero_forces
            return
        c = self.world.client
        velocities: dict[tuple[int, int], tuple[Any, ...]] = {}
        pad_states: list[Any] = []
        for body, links in self._pad_joints:
            if any(contacts[i] for i in range(len(pad_states), len(pad_states) + len(links))):
                pad_states += c.getLinkStates(body, links, computeLinkVelocity=1)
            else:
                pad_states += [None] * len(links)
        self._sampled_pads = pad_states
        self._sampled_links = velocities
        self._pads_loaded = any(contacts)
        for i, cps in enumerate(contacts):
            if not cps:
                self._slip_hold[i] = 0.0
                self._truth_force[i] = 0.0
                continue
            total = 0.0
            top = cps[0]
            for cp in cps:
                total += cp[9]
                if cp[9] > top[9]:
                    top = cp
            self._truth_force[i] = total
            body, link = top[2], top[4]
            key = (body, link)
            if key != self._touched[i]:
                self._touched[i] = key
                self._props[i] = self.surface(body, link)
                self._material_columns = None
                self._thermal_props = None
            self._slip_hold[i] = self._slip_speed(pad_states[i], cps, body, link, velocities)

    def _slip_speed(
        self,
        ps: Any,
        cps: list[tuple[Any, ...]],
        body: int,
        link: int,
        cache: dict[tuple[int, int], tuple[Any, ...]],
    ) -> float:
        """Tangential speed (m/s) of the touched surface relative to a pad at the contact.

        ``ps`` is the pad's ``getLinkState(..., computeLinkVelocity=1)``. Plain float
        arithmetic: this runs at ``kinematics_hz`` for every touching pad.
        """
        # The contact point: force-weighted mean of the touched link's points (on the object).
        w = px = py = pz = 0.0
        for cp in cps:
            if cp[2] == body and cp[4] == link:
                f = cp[9]
                q = cp[6]
                w += f
                px += f * q[0]
                py += f * q[1]
                pz += f * q[2]
        px, py, pz = px / w, py / w, pz / w
        key = (body, link)
        st = cache.get(key)
        if st is None:
            c = self.world.client
            if link < 0:
                pos, orn = c.getBasePositionAndOrientation(body)
                lin, ang = c.getBaseVelocity(body)
                st = (pos, lin, ang, orn)
            else:
                ls = c.getLinkState(body, link, computeLinkVelocity=1)
                st = (ls[0], ls[6], ls[7], ls[1])
            cache[key] = st
        (ox, oy, oz), (ovx, ovy, ovz), (owx, owy, owz), _ = st
        (ax, ay, az), (avx, avy, avz), (awx, awy, awz) = ps[0], ps[6], ps[7]
        # v_point = v + ω × r for the object and for the pad; their difference is the slip.
        rx, ry, rz = px - ox, py - oy, pz - oz
        sx, sy, sz = px - ax, py - ay, pz - az
        dx = (ovx + owy * rz - owz * ry) - (avx + awy * sz - awz * sy)
        dy = (ovy + owz * rx - owx * rz) - (avy + awz * sx - awx * sz)
        dz = (ovz + owx * ry - owy * rx) - (avz + awx * sy - awy * sx)
        qx, qy, qz, qw = ps[1]
        nx = 2 * (qx * qz + qy * qw)
        ny = 2 * (qy * qz - qx * qw)
        nz = 1 - 2 * (qx * qx + qy * qy)
        dn = dx * nx + dy * ny + dz * nz
        tx, ty, tz = dx - dn * nx, dy - dn * ny, dz - dn * nz
        return math.sqrt(tx * tx + ty * ty + tz * tz)

    # -- pressure arrays -----------------------------------------------------------------------
    def _update_pressure(self, contacts: list[list[tuple[Any, ...]]]) -> None:
        cfg = self.config.pressure
        clean = self._clean_in
        field_on = self._field_on
        for i, cps in enumerate(contacts):
            if cps:
                # Poses the contact sample read at this very step are reused.
                clean[i] = 0.0
                self._add_pad_field(i, cps, self._sampled_pads[i], self._sampled_links, clean[i])
                field_on[i] = True
            elif field_on[i]:
                clean[i] = 0.0
                field_on[i] = False
        normals = self._pressure_normals
        if normals is not None:
            # numpy's ziggurat is ~3x faster than numba's normals; a Generator handed to numba
            # costs ~20 µs a call, so the normals come in as an array.
            self.noise_rng.standard_normal(out=normals)
        if self._pressure_shared:  # the last frame holds the current arrays: write new ones
            self._pressure = np.empty_like(self._pressure)
            self._voltage = np.empty_like(self._voltage)
            self._pressure_shared = False
        kn.pressure_chain(
            clean,
            cfg.crosstalk,
            self._alive,
            normals is not None,
            self._noise_ratio,
            cfg.noise_floor_n,
            self._pressure_w,
            self._pressure_power,
            self._no_normals if normals is None else normals,
            self._k_true,
            self._k_cal,
            cfg.saturation_force_n,
            cfg.v_sat,
            cfg.adc_bits,
            self._adc_table,
            self._clean_pressure,
            self._pressure,
            self._voltage,
        )

    def pad_field(
        self,
        i: int,
        cps: list[tuple[Any, ...]],
        pad_state: Any = None,
        link_poses: dict[tuple[int, int], tuple[Any, ...]] | None = None,
    ) -> Array:
        """Clean taxel forces (N, 32×32) of pad ``i`` from its contacts (before corruption).

        ``pad_state`` (a ``getLinkState`` tuple) and ``link_poses`` ((body, link) → (pos, …,
        orn)) may pass poses already read at this physics step; otherwise they are fetched.
        """
        out = np.zeros((TAXELS_PER_SIDE, TAXELS_PER_SIDE))
        self._add_pad_field(i, cps, pad_state, link_poses, out)
        return out

    def _add_pad_field(
        self,
        i: int,
        cps: list[tuple[Any, ...]],
        pad_state: Any,
        link_poses: dict[tuple[int, int], tuple[Any, ...]] | None,
        out: Array,
    ) -> None:
        """:meth:`pad_field`, added into ``out`` (a ``32×32`` C-contiguous array)."""
        c = self.world.client
        pad = self.pads[i]
        ps = pad_state if pad_state is not None else c.getLinkState(pad.body, pad.link)
        known_poses = link_poses or {}
        groups: dict[tuple[int, int], float] = {}
        for cp in cps:
            key = (cp[2], cp[4])
            groups[key] = groups.get(key, 0.0) + cp[9]
        for (body, link), force_n in groups.items():
            geo = self._geometry.get(body, link)
            if not geo.supported:
                r_pad = np.reshape(c.getMatrixFromQuaternion(ps[1]), (3, 3))
                group = [cp for cp in cps if (cp[2], cp[4]) == (body, link)]
                out += self._splat(group, r_pad, ps[0])
                continue
            known = known_poses.get((body, link))
            if known is not None:
                pos, orn = known[0], known[3]
            elif link < 0:
                pos, orn = c.getBasePositionAndOrientation(body)
            else:
                st = c.getLinkState(body, link)
                pos, orn = st[0], st[1]
            k_area, depth, wavenumber = self._surface_constants(body, link)
            kinds, params, rots, poss, planes, lo, hi = geo.packed
            # PyBullet's position/quaternion tuples go to the kernel as they are.
            kn.pad_field(
                ps[0],
                ps[1],
                PAD_FACE_Z_M,
                pos,
                orn,
                kinds,
                params,
                rots,
                poss,
                planes,
                lo,
                hi,
                self._gx,
                self._gy,
                force_n,
                k_area,
                depth,
                wavenumber,
                TEXTURE_DIR,
                out,
            )

    def _surface_constants(self, body: int, link: int) -> tuple[float, float, float]:
        """(k·A per taxel, texture depth, texture wavenumber) of a touched link, cached."""
        key = (body, link)
        got = self._constants.get(key)
        if got is None:
            cfg = self.config.pressure
            surf = self.surface(body, link)
            depth = texture_depth(surf.texture_period_mm, surf.roughness_um, cfg)
            on = depth > 1e-3
            got = (
                contact_stiffness_pa_per_m(cfg, surf.stiffness_n_m) * TAXEL_AREA_M2,
                depth if on else 0.0,
                2 * math.pi / (surf.texture_period_mm * 1e-3) if on else 0.0,
            )
            self._constants[key] = got
        return got

    def _splat(self, group: list[tuple[Any, ...]], r_pad: Array, p_pad: Any) -> Array:
        """Fallback for geometry we cannot evaluate: each contact's force onto its nearest taxel."""
        out = np.zeros((TAXELS_PER_SIDE, TAXELS_PER_SIDE))
        coords = taxel_coords_1d()
        for cp in group:
            local = (np.asarray(cp[5], dtype=float) - np.asarray(p_pad)) @ r_pad
            j = int(np.clip(np.searchsorted(coords, local[0] - TAXEL_PITCH_M / 2), 0, 31))
            ii = int(np.clip(np.searchsorted(coords, local[1] - TAXEL_PITCH_M / 2), 0, 31))
            out[ii, j] += float(cp[9])
        return out

    # -- output --------------------------------------------------------------------------------
    def read(self, world: World | None = None) -> TactileFrame:
        """Everything sensed since the previous read (1 kHz buffers); latest 100 Hz samples."""
        if world is not None and world is not self.world:
            raise ValueError("TactileSuite.read: this suite belongs to another world")
        self._process_block()
        n = len(self.pads)
        blocks = self._out_blocks
        if blocks:
            # The usual case is one block per control tick; its rows are the frame's arrays.
            out = blocks[0] if len(blocks) == 1 else np.concatenate(blocks, axis=1)
            film, vib = out[:n], out[2 * n : 3 * n]
            slip_trace, t_film = out[5 * n], out[5 * n + 1]
            self._truth = ContactTruth(out[3 * n : 4 * n], out[4 * n : 5 * n])
            self._out_blocks = []
        else:
            film = vib = np.zeros((n, 0))
            slip_trace = t_film = np.zeros(0)
        if self._pressure_shared:  # no new pressure sample since the last read
            pressure, voltage = self._pressure.copy(), self._voltage.copy()
        else:
            pressure, voltage = self._pressure, self._voltage
            self._pressure_shared = True
        return TactileFrame(
            t_s=self.world.time_s,
            pressure=pressure,
            voltage=voltage,
            t_pressure_s=self._t_pressure,
            film=film,
            vibration=vib,
            t_film_s=t_film,
            temperature=self.thermal.last_c.copy(),
            t_temperature_s=self._t_temperature,
            slip=self.channels.delta_n,
            slip_trace=slip_trace,
            truth=self._truth,
        )
