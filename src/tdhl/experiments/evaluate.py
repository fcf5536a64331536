"""Evaluation: run an agent on a task for N seeded trials, in parallel worker processes, and
summarise the metrics of docs/design.md §4.5 with 95 % confidence intervals.

Trial ``i`` of a run with seed ``S`` resets its env with ``seed = S * 1_000_003 + i``, so a trial's
episode does not depend on how trials are spread over workers. Each worker builds one env (one
PyBullet server, one core: thread caps are set before numpy/torch spin up pools) and runs its
share of trials; results come back as plain dicts.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from tdhl.experiments.progress import Progress, drain, init_worker, local_sink, report
from tdhl.limits import TIMEOUT_S, WIND_M_S, check_snr_db, check_speed_range
from tdhl.tasks.registry import task_entry
from tdhl.util import Interrupted, cap_threads, interrupt_signum, spawning_workers

SEED_STRIDE = 1_000_003


@dataclass(frozen=True)
class EvalConfig:
    """What to evaluate."""

    algo: str
    """A name of :data:`~tdhl.agents.algos.ALGOS` (``fixed:NAME`` for ``fixed:<option>``)."""
    task: str
    """A name of :data:`~tdhl.tasks.registry.TASKS`."""
    trials: int = 100
    """Number of episodes."""
    seed: int = 0
    """Base seed of the trials."""
    objects: str | None = None
    """User catalog file (``--objects``)."""
    object_set: str | None = None
    """Catalog tag of the objects (``--object-set``)."""
    disturbance: str = "default"
    """``none`` | ``default`` | ``stress``."""
    lighting: str = "auto"
    """``auto`` (the level's) | ``normal`` | ``dim`` | ``dark``."""
    noise_snr_db: float | str | None = "auto"
    """Sensor SNR (dB), None for no noise, ``auto`` per level."""
    checkpoint: str | None = None
    """Policy file of a learned agent (default: the shipped one)."""
    timeout_s: float | None = None
    """Episode time limit (simulated s; None: the task's own budget)."""
    wind_m_s: tuple[float, float] | None = None
    """Mean wind speed range (m/s) replacing the level's (generalisation over wind levels)."""
    surface: str = "auto"
    """GraspPlace support: ``auto`` (the level's mix), ``flat`` or ``slope`` (5–15°, every
    episode)."""
    adaptive: bool = True
    """False: the options run without the eq.-7 slip loop and a TDHL-RL agent without its slip
    re-planning rule (the adaptive mechanism switched off at test time)."""
    material_randomization: bool = False
    """Each episode's materials drawn around the catalog's (``--material-randomization``; the
    env setting of the same name)."""
    modalities: tuple[str, ...] | None = None
    """Tactile modalities of the env's observation (None: the algo's own, all for the option
    env); the calibration table's ``scripted[pressure]`` rows."""

    def __post_init__(self) -> None:
        if isinstance(self.trials, bool) or not isinstance(self.trials, int) or self.trials < 1:
            raise ValueError(f"EvalConfig.trials must be an integer >= 1, got {self.trials!r}")
        task_entry(self.task)  # an unknown task fails here, naming the known ones
        # The physical ranges of tdhl.limits, checked here so a bad value fails before any
        # worker starts (TaskSettings checks them again, with the level's context, in each).
        check_snr_db("EvalConfig.noise_snr_db", self.noise_snr_db, auto=True)
        if self.wind_m_s is not None:
            check_speed_range("EvalConfig.wind_m_s", self.wind_m_s, WIND_M_S)
        if self.timeout_s is not None:
            TIMEOUT_S.check("EvalConfig.timeout_s", self.timeout_s)


def run_trials(config: EvalConfig, indices: Sequence[int]) -> list[dict[str, Any]]:
    """Run the given trial indices in this process; one record per episode."""
    cap_threads(1)  # before numpy/torch spin up pools
    import gymnasium as gym

    import tdhl  # noqa: F401  (registers the env ids in this process)
    from tdhl.agents.registry import env_for, make_agent

    task = task_entry(config.task)
    flat, extra = env_for(config.algo, config.task, config.checkpoint)
    extra["slip_loop"] = extra.get("slip_loop", True) and config.adaptive
    if config.modalities is not None:
        extra["modalities"] = tuple(config.modalities)
    if config.material_randomization:  # passed only when on, as the env's default is off
        extra["material_randomization"] = True
    env = gym.make(
        task.env_id(flat),
        **extra,
        object_set=config.object_set,
        objects=config.objects,
        disturbance=config.disturbance,
        lighting=config.lighting,
        noise_snr_db=config.noise_snr_db,
        timeout_s=config.timeout_s,
        wind_m_s=config.wind_m_s,
        surface=config.surface,
    )
    records = []
    try:
        agent = make_agent(config.algo, env, seed=config.seed, checkpoint=config.checkpoint)
        if not config.adaptive and hasattr(agent, "without_replanning"):
            agent = agent.without_replanning()
        for i in indices:
            wall0 = time.perf_counter()
            episode_seed = config.seed * SEED_STRIDE + int(i)
            obs, _ = env.reset(seed=episode_seed)
            if hasattr(agent, "reset_episode"):  # an agent's own randomness, per trial
                agent.reset_episode(episode_seed)
            ticks = 0
            options: list[str] = []
            total = 0.0
            info: dict[str, Any] = {}
            terminated = truncated = False
            state: Any = None
            while not (terminated or truncated):
                action, state = agent.predict(obs, state=state, deterministic=True)
                obs, reward, terminated, truncated, info = env.step(action)
                ticks += int(info["low_level_steps"])
                if "option" in info:
                    options.append(str(info["option"]))
                total += float(reward)
            rec = {k: v for k, v in info.items() if _plain(v)}
            rec.update(
                trial=int(i),
                low_level_steps=ticks,
                options=options,
                episode_reward=total,
                truncated=bool(truncated and not terminated),
                wall_s=time.perf_counter() - wall0,
            )
            if truncated and not terminated and "reason" not in info:
                # Cut by a step cap before the task ended (the task's own time limit comes back
                # truncated too, with its metrics and reason "timeout": those stay).
                rec.update(success=False, reason="step limit")
            records.append(rec)
            report(1)  # one trial done (the progress bar of the parent, if any)
    finally:
        env.close()
    return records


def _plain(value: Any) -> bool:
    return isinstance(value, (bool, int, float, str)) or value is None


def _run_chunk(args: tuple[EvalConfig, list[int]]) -> list[dict[str, Any]]:
    return run_trials(*args)


def wilson_ci95(successes: int, n: int) -> tuple[float, float]:
    """Wilson score interval of a proportion (95 %)."""
    if n == 0:
        return (0.0, 1.0)
    z = 1.959963984540054
    p = successes / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return (max(0.0, centre - half), min(1.0, centre + half))


def mean_ci95(values: Sequence[float]) -> tuple[float, float]:
    """(mean, half-width of the normal-approximation 95 % interval)."""
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return (float("nan"), float("nan"))
    half = 1.96 * float(arr.std(ddof=1)) / math.sqrt(arr.size) if arr.size > 1 else 0.0
    return (float(arr.mean()), half)


def failure_kind(reason: Any) -> str:
    """The kind of an episode's failure reason, its details dropped: the first of its
    ``;``-separated reasons, up to a ``:`` or to its first number (``"crushed: 87.3 N >= 7.2
    N"`` → ``crushed``, ``"insertion depth -5.6 mm"`` → ``insertion depth``)."""
    first = str(reason).split(";")[0].split(":")[0]
    words = []
    for word in first.split():
        if word.lstrip("+-<>=").replace(".", "", 1)[:1].isdigit():
            break
        words.append(word)
    return " ".join(words) or first.strip() or "?"


def summarise(config: EvalConfig, records: list[dict[str, Any]], wall_s: float) -> dict[str, Any]:
    """The docs/design.md §4.5 summary: success rate with its Wilson CI, means with 95 % CIs."""
    n = len(records)
    wins = sum(1 for r in records if r.get("success"))
    out: dict[str, Any] = {**asdict(config)}
    out["success_rate"] = wins / n if n else 0.0
    out["success_ci95"] = list(wilson_ci95(wins, n))
    for key, field in (
        ("mean_time_s", "time_s"),
        ("mean_energy_j", "energy_j"),
        ("force_std_n", "grip_force_std_n"),
        ("quality", "quality"),
        ("peak_force_n", "peak_force_n"),
        ("slip_events", "slip_events"),
        ("error_m", "error_m"),
        ("low_level_steps", "low_level_steps"),
        ("adjust_time_ms", "adjust_time_ms"),
    ):
        mean, half = mean_ci95([float(r[field]) for r in records if r.get(field) is not None])
        out[key] = mean
        out[f"{key}_ci95"] = half
    succ_times = [float(r["time_s"]) for r in records if r.get("success") and "time_s" in r]
    out["mean_time_success_s"] = mean_ci95(succ_times)[0] if succ_times else None
    # Grouped by kind ("crushed", "timeout", ...): the details (forces) go with the records.
    failures = Counter(failure_kind(r.get("reason", "?")) for r in records if not r.get("success"))
    out["failure_reasons"] = dict(failures.most_common())
    sloped = [r for r in records if float(r.get("surface_angle_deg") or 0.0) > 0.0]
    if any("surface_angle_deg" in r for r in records):  # GraspPlace: the sloped episodes apart
        out["sloped_trials"] = len(sloped)
        out["sloped_success_rate"] = (
            sum(1 for r in sloped if r.get("success")) / len(sloped) if sloped else None
        )
    out["trials"] = n
    out["wall_s"] = wall_s
    return out


def evaluate(
    config: EvalConfig,
    workers: int | None = None,
    return_records: bool = False,
    progress: bool = False,
) -> dict[str, Any]:
    """Run ``config.trials`` episodes over ``workers`` processes (default: all cores);
    ``progress``: a bar with an ETA on stderr (plain lines when stderr is not a terminal).
    SIGINT/SIGTERM stop the workers at once and raise :class:`~tdhl.util.Interrupted`."""
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    from dataclasses import replace

    from tdhl.agents.registry import resolve_checkpoint

    # The policy file, checked once here (a bad one is one clear error before any worker
    # starts) and named in the result: `checkpoint` is the shipped one when none was given.
    resolved = resolve_checkpoint(config.algo, config.task, config.checkpoint)
    config = replace(config, checkpoint=resolved)
    n_workers = max(1, min(workers or os.cpu_count() or 1, config.trials))
    indices = list(range(config.trials))
    wall0 = time.perf_counter()
    bar = Progress(config.trials, f"eval {config.algo} on {config.task}", "trials", progress)
    try:
        if n_workers == 1:
            with local_sink(bar):
                records = run_trials(config, indices)
        else:
            chunks = [(config, indices[k::n_workers]) for k in range(n_workers)]
            ctx = mp.get_context("spawn")
            channel = ctx.Queue()
            with spawning_workers():
                pool = ctx.Pool(n_workers, initializer=init_worker, initargs=(channel,))
            try:
                pending = pool.map_async(_run_chunk, chunks)
                while not pending.ready():
                    drain(channel, bar, timeout_s=0.5)
                parts = pending.get()
                pool.close()
            except BaseException:
                pool.terminate()
                raise
            finally:
                pool.join()
            drain(channel, bar)
            records = sorted((r for part in parts for r in part), key=lambda r: int(r["trial"]))
    except KeyboardInterrupt as exc:
        raise Interrupted(
            f"stopped after {bar.done:.0f} of {config.trials} trials; nothing was written",
            interrupt_signum(exc),
        ) from None
    finally:
        bar.close()
    out = summarise(config, records, time.perf_counter() - wall0)
    out["workers"] = n_workers
    if return_records:
        out["records"] = records
    return out
