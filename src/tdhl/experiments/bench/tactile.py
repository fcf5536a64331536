"""Tactile-suite experiments on the real gripper: a held object, induced slip, material naming.

These are the measurements behind the tactile claims of BENCHMARKS.md, shared by the tests and
``tdhl bench``. Ground truth (slip speed, material class) is used only to *score* the sensors.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet
from numpy.typing import NDArray

from tdhl.sensors.frame import TactileFrame
from tdhl.sensors.suite import SuiteConfig, TactileSuite
from tdhl.sim.bodies import BodyBuilder, SpawnedObject
from tdhl.sim.catalog import Catalog, ObjectSpec, load_catalog
from tdhl.sim.robot import Robot
from tdhl.sim.scenes import build_table
from tdhl.sim.world import World

Array = NDArray[np.float64]

SLIP_SPEED_THRESHOLD_M_S = 0.002
"""Ground truth counts a pad as slipping above this relative speed."""


@dataclass
class HeldObject:
    """A world with the robot holding an object in the air at its home pose."""

    world: World
    robot: Robot
    obj: SpawnedObject

    def close(self) -> None:
        self.world.close()


def hold_object(spec: ObjectSpec, grip_force_n: float = 40.0) -> HeldObject:
    """Spawn ``spec`` between the open pads (gravity off), close, then switch gravity on."""
    world = World()
    build_table(world)
    robot = Robot(world)
    tcp = robot.tcp_pose_world()
    obj = BodyBuilder(world).spawn(spec, tcp[:3, 3], (0.0, 0.0, 0.0, 1.0))
    c = world.client
    c.setGravity(0.0, 0.0, 0.0)
    robot.grip(grip_force_n)
    world.step(900)
    c.setGravity(0.0, 0.0, -world.config.gravity_m_s2)
    world.step(200)
    return HeldObject(world, robot, obj)


@dataclass(frozen=True)
class SlipTrial:
    """1 kHz traces of one induced-slip trial."""

    t_s: Array
    delta_n: Array
    """δ of the suite (N)."""
    slip_speed_m_s: Array
    """Ground truth: the larger pad's slip speed."""
    threshold_n: float

    def scores(self, gt_threshold_m_s: float = SLIP_SPEED_THRESHOLD_M_S) -> dict[str, float]:
        """F1 of δ > τ against true slip, and the worst onset-to-detection latency (s)."""
        pred = self.delta_n > self.threshold_n
        gt = self.slip_speed_m_s > gt_threshold_m_s
        return {"f1": f1_score(pred, gt), "latency_s": detection_latency_s(self.t_s, pred, gt)}


def f1_score(pred: NDArray[np.bool_], gt: NDArray[np.bool_]) -> float:
    tp = int(np.sum(pred & gt))
    fp = int(np.sum(pred & ~gt))
    fn = int(np.sum(~pred & gt))
    return 1.0 if tp + fp + fn == 0 else 2 * tp / (2 * tp + fp + fn)


def detection_latency_s(t_s: Array, pred: NDArray[np.bool_], gt: NDArray[np.bool_]) -> float:
    """Largest delay from a true slip onset to the first detection at or after it (s)."""
    worst = 0.0
    onsets = np.flatnonzero(gt & ~np.concatenate(([False], gt[:-1])))
    for i in onsets:
        hits = np.flatnonzero(pred[i:])
        worst = max(worst, math.inf if hits.size == 0 else float(t_s[i + hits[0]] - t_s[i]))
    return worst


def _add_pulls(
    held: HeldObject,
    spec: ObjectSpec,
    pulls: Sequence[tuple[float, float]],
    slide_accel_m_s2: float,
) -> float:
    """Register the downward pulls on the held object; returns the episode's start time (s).

    Each pull exceeds what friction can hold at the starting grip (2 μ F_grip − weight) by what
    accelerates the object at ``slide_accel_m_s2``.
    """
    world, robot, obj = held.world, held.robot, held.obj
    c = world.client
    weight_n = spec.mass_kg() * world.config.gravity_m_s2
    capacity_n = 2 * spec.material.friction * robot.measured_grip_force_n()
    pull_n = max(0.0, capacity_n - weight_n) + spec.mass_kg() * slide_accel_m_s2
    t0 = world.time_s

    def pull(w: World) -> None:
        t = w.time_s - t0
        if any(start <= t < start + length for start, length in pulls):
            pos = c.getBasePositionAndOrientation(obj.body_id)[0]
            c.applyExternalForce(obj.body_id, -1, [0.0, 0.0, -pull_n], pos, pybullet.WORLD_FRAME)

    world.add_hook("induced_pull", pull)
    return t0


def induced_slip_trial(
    spec: ObjectSpec,
    *,
    grip_force_n: float = 40.0,
    pulls: Sequence[tuple[float, float]] = ((0.3, 0.06), (0.7, 0.08)),
    slide_accel_m_s2: float = 2.0,
    duration_s: float = 1.1,
    noise_snr_db: float | None = None,
    seed: int = 0,
) -> SlipTrial:
    """Hold ``spec``, then pull it down for each (start s, length s) in ``pulls`` (see
    :func:`_add_pulls`): it slides down through the grip while pulled and sticks again after."""
    held = hold_object(spec, grip_force_n)
    try:
        world, robot, obj = held.world, held.robot, held.obj
        suite = TactileSuite.for_robot(world, robot, SuiteConfig(noise_snr_db=noise_snr_db), seed)
        suite.attach(obj.body_id, spec)
        t0 = _add_pulls(held, spec, pulls, slide_accel_m_s2)
        frames: list[TactileFrame] = []
        suite.read()
        for _ in range(round(duration_s * 100)):
            world.step(10)
            frames.append(suite.read())
        suite.close()
    finally:
        held.close()
    return SlipTrial(
        t_s=np.concatenate([f.t_film_s for f in frames]) - t0,
        delta_n=np.concatenate([f.slip_trace for f in frames]),
        slip_speed_m_s=np.concatenate([f.truth.slip_speed_trace_m_s.max(axis=0) for f in frames]),
        threshold_n=suite.config.slip.threshold_n,
    )


@dataclass(frozen=True)
class SlipLoopTrial:
    """How far a held object slid under induced pulls, with or without the eq. 7 loop."""

    slide_m: float
    """Downward displacement of the object relative to the pads over the trial (m)."""
    peak_grip_force_n: float
    """Largest commanded grip force (N)."""
    slip_detected_s: float
    """Time with δ > τ (s)."""


def slip_loop_trial(
    spec: ObjectSpec,
    *,
    loop: bool,
    grip_force_n: float = 40.0,
    pulls: Sequence[tuple[float, float]] = ((0.3, 0.1), (0.7, 0.1)),
    slide_accel_m_s2: float = 2.0,
    duration_s: float = 1.1,
    noise_snr_db: float | None = 20.0,
    seed: int = 0,
) -> SlipLoopTrial:
    """The induced-slip scene of :func:`induced_slip_trial`, optionally with the slip loop
    (:class:`~tdhl.control.grip.SlipLoop`) driving the grip force from the suite's δ each tick."""
    from tdhl.control.grip import SlipLoop

    held = hold_object(spec, grip_force_n)
    try:
        world, robot, obj = held.world, held.robot, held.obj
        c = world.client
        suite = TactileSuite.for_robot(world, robot, SuiteConfig(noise_snr_db=noise_snr_db), seed)
        suite.attach(obj.body_id, spec)
        _add_pulls(held, spec, pulls, slide_accel_m_s2)

        def rel_z() -> float:
            tcp_z = float(robot.tcp_pose_world()[2, 3])
            return float(c.getBasePositionAndOrientation(obj.body_id)[0][2]) - tcp_z

        slip_loop = SlipLoop(robot)
        slip_loop.reset(grip_force_n)
        suite.read()
        z0 = rel_z()
        peak = grip_force_n
        detected = 0.0
        for _ in range(round(duration_s * 100)):
            world.step(10)
            frame = suite.read()
            if frame.slip > suite.config.slip.threshold_n:
                detected += 0.01
            if loop:
                peak = max(peak, slip_loop.update(frame.slip))
        slide = z0 - rel_z()
        suite.close()
    finally:
        held.close()
    return SlipLoopTrial(slide_m=slide, peak_grip_force_n=peak, slip_detected_s=detected)


# -- material naming from one probe touch -----------------------------------------------------
MATERIAL_CLASSES_3 = ("metal", "plastic", "rubber")


@dataclass(frozen=True)
class Touch:
    """Feature vectors of one probe touch (press, then a short slide)."""

    object_name: str
    material_class: str
    fused: Array
    pressure_only: Array


def probe_touch(
    spec: ObjectSpec, rng: np.random.Generator, noise_snr_db: float | None = 20.0
) -> Touch:
    """One touch with a random force (4–8 N), speed (1.5–3 cm/s) and contact point (±3 mm)."""
    from tdhl.features.modalities import FeatureConfig, TactileFeatureExtractor
    from tdhl.sensors.probe import probe

    force = float(rng.uniform(4.0, 8.0))
    speed = float(rng.uniform(0.015, 0.03))
    xy = (float(rng.uniform(-0.003, 0.003)), float(rng.uniform(-0.003, 0.003)))
    rec = probe(
        spec,
        force,
        slide_speed=speed,
        duration=0.6,
        noise_snr_db=noise_snr_db,
        seed=int(rng.integers(2**31)),
        contact_xy_m=xy,
        slide_start_s=0.3,
    )
    extractor = TactileFeatureExtractor(FeatureConfig(), n_pads=1)
    feats = None
    for frame in rec.frames:
        feats = extractor.update(frame)
    assert feats is not None
    return Touch(
        object_name=spec.name,
        material_class=spec.material.material_class,
        fused=feats.as_vector().astype(np.float64),
        pressure_only=feats.pressure.astype(np.float64),
    )


def fit_softmax(x: Array, y: NDArray[np.int64], n_classes: int, l2: float = 1e-2) -> Array:
    """Multinomial logistic regression (weights incl. bias row) by L-BFGS on standardised x."""
    from scipy.optimize import minimize

    xb = np.hstack([x, np.ones((x.shape[0], 1))])
    onehot = np.eye(n_classes)[y]

    def loss(w_flat: Array) -> tuple[float, Array]:
        w = w_flat.reshape(xb.shape[1], n_classes)
        z = xb @ w
        z -= z.max(axis=1, keepdims=True)
        p = np.exp(z)
        p /= p.sum(axis=1, keepdims=True)
        nll = -float(np.sum(onehot * np.log(p + 1e-12))) / len(y)
        grad = xb.T @ (p - onehot) / len(y)
        reg = l2 * w[:-1]
        grad[:-1] += reg
        return nll + 0.5 * l2 * float(np.sum(w[:-1] ** 2)), grad.ravel()

    res = minimize(loss, np.zeros(xb.shape[1] * n_classes), jac=True, method="L-BFGS-B")
    return np.asarray(res.x, dtype=np.float64).reshape(xb.shape[1], n_classes)


def leave_one_object_out_accuracy(touches: Sequence[Touch], which: str) -> float:
    """Accuracy of naming each object's class from a model trained on the other objects."""
    classes = sorted({t.material_class for t in touches})
    y = np.array([classes.index(t.material_class) for t in touches], dtype=np.int64)
    x = np.stack([getattr(t, which) for t in touches])
    names = np.array([t.object_name for t in touches])
    correct = 0
    for name in sorted(set(names)):
        test = names == name
        train = ~test
        mu = x[train].mean(axis=0)
        sd = x[train].std(axis=0) + 1e-9
        w = fit_softmax((x[train] - mu) / sd, y[train], len(classes))
        xt = np.hstack([(x[test] - mu) / sd, np.ones((int(test.sum()), 1))])
        correct += int(np.sum(np.argmax(xt @ w, axis=1) == y[test]))
    return correct / len(touches)


def material_id_experiment(
    objects: str | Catalog | None = None,
    touches_per_object: int = 4,
    noise_snr_db: float | None = 20.0,
    seed: int = 0,
) -> dict[str, float]:
    """Leave-one-object-out material-class accuracy, fused vs pressure-only features."""
    catalog = objects if isinstance(objects, Catalog) else load_catalog(objects)
    rng = np.random.default_rng(seed)
    specs = [
        s
        for s in (catalog.get(n) for n in catalog.names())
        if len(s.parts) == 1
        and s.material.material_class in MATERIAL_CLASSES_3
        and ("train" in s.tags or "unseen" in s.tags)
    ]
    touches = [probe_touch(s, rng, noise_snr_db) for s in specs for _ in range(touches_per_object)]
    return {
        "objects": float(len(specs)),
        "touches": float(len(touches)),
        "fused_accuracy": leave_one_object_out_accuracy(touches, "fused"),
        "pressure_only_accuracy": leave_one_object_out_accuracy(touches, "pressure_only"),
    }


# -- timing (tdhl bench) -----------------------------------------------------------------------
def pad_frame_timings(quick: bool = False) -> dict[str, float]:
    """One 32×32 pad frame three ways, on the probe bench with a sphere pressed at 10 N (µs).

    ``pad_frame_us``: the suite's analytic path (contacts → signed distances → Winkler field).
    ``raytest_pad_frame_us``: the gap map by ``rayTestBatch`` (1,024 rays per hit rank), then
    the same Winkler distribution. ``tinyrenderer_pad_frame_us``: the gap map from a 32×32
    TinyRenderer depth image (as render-based tactile simulators do), then Winkler.
    """
    from tdhl.experiments.bench.timing import median_us
    from tdhl.sensors.grid import TAXELS_PER_SIDE
    from tdhl.sensors.pressure import contact_stiffness_pa_per_m, winkler_field
    from tdhl.sensors.probe import ProbeBench
    from tdhl.sensors.reference import pose_matrix, raycast_gap_map, render_gap_map

    n = 50 if quick else 300
    spec = load_catalog().get("brass_sphere_20")
    bench = ProbeBench(spec, 10.0)
    try:
        suite, pad, c = bench.suite, bench.pad, bench.world.client
        for _ in range(10):
            bench.tick()
        contacts = suite._read_contacts()[0]
        force = sum(float(cp[9]) for cp in contacts)
        k = contact_stiffness_pa_per_m(suite.config.pressure, spec.material.stiffness)
        st = c.getLinkState(pad.body, pad.link)
        pose = pose_matrix(st[4], st[5])
        shape = (TAXELS_PER_SIDE, TAXELS_PER_SIDE)

        def analytic() -> object:
            return suite.pad_field(0, contacts)

        def rays() -> object:
            gap = raycast_gap_map(c, pose, pad_body_id=pad.body, pad_link_index=pad.link)
            return winkler_field(np.asarray(gap).reshape(shape), force, k)

        def render() -> object:
            gap = render_gap_map(c, pose, pad_body_id=pad.body, pad_link_index=pad.link)
            return winkler_field(np.asarray(gap).reshape(shape), force, k)

        out = {
            "pad_frame_us": median_us(analytic, n, warmup=True),
            "raytest_pad_frame_us": median_us(rays, max(10, n // 10), warmup=True),
            "tinyrenderer_pad_frame_us": median_us(render, max(10, n // 5), warmup=True),
        }
    finally:
        bench.close()
    out["tinyrenderer_over_pad_frame"] = out["tinyrenderer_pad_frame_us"] / out["pad_frame_us"]
    return out


def tactile_tick_timings(
    quick: bool = False, object_name: str = "steel_cube_40", noise_snr_db: float | None = 20.0
) -> dict[str, float]:
    """A full suite tick (10 physics-step samples + one 100 Hz frame + read) vs the physics of
    those 10 steps, with the gripper holding an object at 40 N (µs).

    The default is the heaviest case for the sensors: a 40 mm cube covers both pads completely
    (all 2,048 taxels loaded) and noise is on.
    """
    import statistics
    import time

    from tdhl.sensors.suite import HOOK_NAME

    ticks = 100 if quick else 400
    spec = load_catalog().get(object_name)
    held = hold_object(spec)
    try:
        world = held.world
        suite = TactileSuite.for_robot(world, held.robot, SuiteConfig(noise_snr_db=noise_snr_db))
        suite.attach(held.obj.body_id, spec)
        world.remove_hook(HOOK_NAME)
        hook = suite._on_physics_step
        step = world.client.stepSimulation
        for _ in range(20):  # warm up: the first calls load the compiled kernels (~0.1 s)
            hook(world)
            step()
            world._step_count += 1
            world._version += 1
        suite.read()
        tactile, physics = [], []
        for _ in range(ticks):
            sense = sim = 0.0
            for _ in range(10):
                t0 = time.perf_counter()
                hook(world)
                t1 = time.perf_counter()
                step()
                t2 = time.perf_counter()
                world._step_count += 1  # the hook reads the clock like World.step would
                world._version += 1
                sense += t1 - t0
                sim += t2 - t1
            t0 = time.perf_counter()
            suite.read()
            sense += time.perf_counter() - t0
            tactile.append(sense * 1e6)
            physics.append(sim * 1e6)
    finally:
        held.close()
    # The ratio of totals over interleaved ticks: robust to the machine's speed drifting.
    return {
        "tactile_tick_us": statistics.median(tactile),
        "physics_tick_us": statistics.median(physics),
        "tactile_tick_over_physics": sum(tactile) / sum(physics),
        "tactile_tick_max_us": max(tactile),
    }


# -- the report behind BENCHMARKS.md (tdhl bench --tactile) ----------------------------------
def tactile_report(seed: int = 0) -> dict[str, object]:
    """Every measured claim of the tactile suite, from fresh runs (about a minute on 2 cores)."""
    from tdhl.features.signal import dominant_frequency_hz
    from tdhl.sensors.noise import measured_snr_db
    from tdhl.sensors.probe import probe

    catalog = load_catalog()
    out: dict[str, object] = {}
    # Σ taxel forces vs PyBullet's normal force, one object per (shape, material class).
    picks: dict[tuple[str, str], str] = {}
    for name in catalog.names():
        spec = catalog.get(name)
        shape = spec.parts[0].shape if len(spec.parts) == 1 else "compound"
        picks.setdefault((shape, spec.material.material_class), name)
    worst = 0.0
    for name in picks.values():
        for force in (1.0, 5.0, 20.0, 50.0):
            rec = probe(name, force, duration=0.1)
            truth = float(rec.gt_normal_force[-1])
            worst = max(worst, abs(float(rec.pressure[-1].sum()) - truth) / truth)
    out["pressure_sum_max_rel_error"] = worst
    out["pressure_sum_cases"] = 4 * len(picks)
    # Dominant vibration frequency vs v / period.
    freq_err = 0.0
    for name in ("steel_cube_40", "pla_cube_50", "neoprene_box_40x40x30", "alu_cylinder_25x60"):
        period_m = catalog.get(name).material.texture_period_mm * 1e-3
        for speed in (0.02, 0.035, 0.05):
            rec = probe(name, 10.0, slide_speed=speed, duration=0.7, slide_start_s=0.2)
            f = float(dominant_frequency_hz(rec.vibration[300:], 1000.0))
            freq_err = max(freq_err, abs(f - speed / period_m) / (speed / period_m))
    out["vibration_frequency_max_rel_error"] = freq_err
    # Temperature after 0.5 s at 20 dB, per material class (single-material objects).
    temps: dict[str, list[float]] = {}
    for name in catalog.names():
        spec = catalog.get(name)
        if len(spec.parts) == 1:
            rec = probe(name, 5.0, duration=0.5, noise_snr_db=20.0, seed=1)
            temps.setdefault(spec.material.material_class, []).append(
                float(rec.temperature[-10:].mean())
            )
    out["temperature_c_range_by_class"] = {
        k: [round(min(v), 2), round(max(v), 2)] for k, v in sorted(temps.items())
    }
    # Measured SNR of each channel for configured 20 and 10 dB.
    snr: dict[str, float] = {}
    for target in (20.0, 10.0):
        a = probe("steel_cube_40", 10.0, slide_speed=0.02, duration=1.3, seed=3)
        b = probe("steel_cube_40", 10.0, slide_speed=0.02, duration=1.3, seed=3,
                  noise_snr_db=target)  # fmt: skip
        w, wt = slice(800, 1300), slice(80, 130)
        still = probe("steel_cube_40", 10.0, duration=1.0, seed=3)
        still_n = probe("steel_cube_40", 10.0, duration=1.0, seed=3, noise_snr_db=target)
        snr[f"film_{target:g}db"] = measured_snr_db(a.film[w], b.film[w])
        snr[f"vibration_{target:g}db"] = measured_snr_db(a.vibration[w], b.vibration[w])
        snr[f"temperature_{target:g}db"] = measured_snr_db(
            a.temperature[wt] - 33.0, b.temperature[wt] - 33.0
        )
        snr[f"pressure_{target:g}db"] = measured_snr_db(still.pressure[50:], still_n.pressure[50:])
    out["measured_snr_db"] = {k: round(v, 2) for k, v in snr.items()}
    # Slip detection: probe slides and grasps with induced slip, noise off / 20 dB / 10 dB.
    slip: dict[str, dict[str, float]] = {}
    for noise in (None, 20.0, 10.0):
        tag = "off" if noise is None else f"{noise:g}db"
        f1s, lats = [], []
        for name in ("steel_cube_40", "neoprene_box_40x40x30", "glass_ball"):
            for speed in (0.01, 0.03):
                rec = probe(name, 10.0, slide_speed=speed, duration=0.8, slide_start_s=0.3,
                            noise_snr_db=noise)  # fmt: skip
                gt = rec.gt_slip_speed > SLIP_SPEED_THRESHOLD_M_S
                pred = rec.slip > 0.2
                f1s.append(f1_score(pred, gt))
                lats.append(detection_latency_s(rec.t_film, pred, gt))
        grasp = [
            induced_slip_trial(catalog.get(n), noise_snr_db=noise).scores()
            for n in ("steel_cube_40", "pla_cube_50", "neoprene_box_40x40x30")
        ]
        slip[tag] = {
            "probe_f1_min": min(f1s),
            "probe_latency_s_max": max(lats),
            "grasp_f1_min": min(g["f1"] for g in grasp),
            "grasp_latency_s_max": max(g["latency_s"] for g in grasp),
        }
    out["slip_detection"] = slip
    out["material_id"] = material_id_experiment(seed=seed)
    return out


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(tactile_report(), sort_keys=True))


def control_loop_timings(quick: bool = False) -> dict[str, float]:
    """What one 100 Hz control tick costs, piece by piece, with everything on (µs per tick).

    The arm moves between two points in free space (no contact) under the LAEL; per tick: the
    LAEL tick, 10 physics steps with the tactile suite's hook (20 dB noise), the suite read and
    the feature update. ``loop_physics_ratio`` is physics time over the whole loop: the kind of
    ratio ``flat_env_physics_ratio`` measures in the flat env, here without an env around it.
    """
    import time

    from tdhl.control.kinematics import top_down_pose
    from tdhl.control.lael import CartesianController
    from tdhl.features.modalities import TactileFeatureExtractor
    from tdhl.sensors.suite import HOOK_NAME

    ticks = 150 if quick else 400
    world = World()
    try:
        build_table(world)
        robot = Robot(world)
        ctrl = CartesianController(robot)
        suite = TactileSuite.for_robot(world, robot, SuiteConfig(noise_snr_db=20.0))
        extractor = TactileFeatureExtractor()
        clock = time.perf_counter
        timed = {"physics": 0.0, "sensing": 0.0}

        def timer(fn: Any, key: str) -> Any:
            def call(*args: Any) -> Any:
                t0 = clock()
                out = fn(*args)
                timed[key] += clock() - t0
                return out

            return call

        # The suite's hook and chunk limit, and stepSimulation, timed where World.step calls them
        # (so the loop sub-steps as it does in the envs: one call per tick in free space).
        world.remove_hook(HOOK_NAME)
        world.add_hook(
            HOOK_NAME,
            timer(suite._on_physics_step, "sensing"),
            chunk_limit=timer(suite._chunk_limit, "sensing"),
        )
        world.client.stepSimulation = timer(world.client.stepSimulation, "physics")
        sums = {"physics": 0.0, "sensing": 0.0, "lael": 0.0, "features": 0.0}

        warmup = 30
        for t in range(ticks + warmup):
            if t % 100 == 0:
                x = 0.45 + 0.1 * ((t // 100) % 2)
                ctrl.move_to(top_down_pose([x, 0.05, 0.25], 0.0), 0.2)
            timed["physics"] = timed["sensing"] = 0.0
            t0 = clock()
            ctrl.tick()
            t1 = clock()
            world.step(ctrl.substeps)  # physics, the suite's hook, the feed-forward's
            t2 = clock()
            phys, sens = timed["physics"], timed["sensing"]
            lael = (t1 - t0) + (t2 - t1 - phys - sens)  # the feed-forward hook counts as LAEL
            a = time.perf_counter()
            frame = suite.read()
            b = time.perf_counter()
            extractor.update(frame)
            e = time.perf_counter()
            if t >= warmup:
                sums["physics"] += phys
                sums["sensing"] += sens + (b - a)
                sums["lael"] += lael
                sums["features"] += e - b
    finally:
        world.close()
    total = sum(sums.values())
    out = {f"loop_{k}_us": v / ticks * 1e6 for k, v in sums.items()}
    out["loop_physics_ratio"] = sums["physics"] / total
    out["loop_ticks_per_s"] = ticks / total
    return out
