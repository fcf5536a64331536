"""``tdhl scripted``: the scripted grasp-and-place policy (:mod:`tdhl.agents.scripted`) on the
flat GraspPlace env, for every object of a catalog set × seeds, in parallel worker processes.

Every episode is a ``tdhl/GraspPlaceFlat-v0`` episode reset to one object
(``options={"object": name}``) and judged by the task itself (its episode info: success, reason,
placement error, peak pad force, metrics). The support is always the flat table (``surface=
"flat"``): the script grasps top-down and the observation carries no support tilt. The task's
hidden conditions (thin-walled variants, oily metals) apply as in every GraspPlace episode.

Episode ``(object i of the set, seed s)`` resets with ``s * SEED_STRIDE + i``, so objects get
different poses and hidden conditions for one grid seed, and an episode does not depend on how
the grid is spread over workers.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from tdhl.experiments.evaluate import SEED_STRIDE, wilson_ci95
from tdhl.util import Interrupted, cap_threads, interrupt_signum, worker_init

ENV_ID = "tdhl/GraspPlaceFlat-v0"

_ENV: Any = None
_POLICY: Any = None


def make_env(objects: str | None, object_set: str, disturbance: str) -> Any:
    """The flat GraspPlace env the grid runs on (flat table, sensor noise per level)."""
    import gymnasium as gym

    import tdhl  # noqa: F401  (registers the env ids in this process)

    return gym.make(
        ENV_ID, objects=objects, object_set=object_set, disturbance=disturbance, surface="flat"
    )


def run_episode(env: Any, policy: Any, name: str, episode_seed: int) -> dict[str, Any]:
    """One episode of ``policy`` on ``env`` with object ``name``; the task's verdict and
    metrics, and where the script got to."""
    wall0 = time.perf_counter()
    obs, _ = env.reset(seed=episode_seed, options={"object": name})
    policy.reset()
    info: dict[str, Any] = {}
    terminated = truncated = False
    while not (terminated or truncated):
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
    success = bool(info.get("success", False))
    reason = str(info.get("reason", "step limit"))  # no reason: cut by the env's step cap
    return {
        "object_name": name,
        "episode_seed": episode_seed,
        "success": success,
        "reason": reason,
        "placement_error_m": float(info.get("placement_error_m", float("nan"))),
        "peak_pad_force_n": float(info.get("peak_force_n", float("nan"))),
        "fragile": bool(info.get("fragile", False)),
        "time_s": float(info.get("time_s", float("nan"))),
        "wall_s": time.perf_counter() - wall0,
        "phase_reached": policy.log.phase,
        "script_aborted": policy.log.aborted,
        "felt_drop_k": policy.log.felt_drop_k,
        "grip_force_n": policy.log.grip_force_n,
        "energy_j": float(info.get("energy_j", float("nan"))),
        "grip_force_std_n": float(info.get("grip_force_std_n", float("nan"))),
        "slip_events": int(info.get("slip_events", 0)),
        "quality": float(info.get("quality", float("nan"))),
    }


def _init_worker(objects: str | None, object_set: str, disturbance: str) -> None:
    global _ENV, _POLICY
    cap_threads(1)
    from tdhl.agents.scripted import ScriptedGraspPlace

    if _ENV is not None:
        _ENV.close()
    _ENV = make_env(objects, object_set, disturbance)
    _POLICY = ScriptedGraspPlace.from_env(_ENV)


def _pool_init(objects: str | None, object_set: str, disturbance: str) -> None:
    worker_init()  # ignore SIGINT, die with the parent: the parent stops the pool
    _init_worker(objects, object_set, disturbance)


def _run_one(job: tuple[str, str, int, int]) -> dict[str, Any]:
    name, material_class, seed, episode_seed = job
    assert _ENV is not None
    record = run_episode(_ENV, _POLICY, name, episode_seed)
    record.update(material_class=material_class, seed=seed)
    return record


def run_scripted_grid(
    objects: str | Path | None = None,
    object_set: str = "train",
    seeds: list[int] | None = None,
    workers: int = 1,
    progress: bool = False,
    disturbance: str = "none",
) -> dict[str, Any]:
    """Scripted episodes for every object of ``object_set`` × ``seeds``; returns a summary."""
    from tdhl.sim.catalog import load_catalog

    wall0 = time.perf_counter()
    catalog = load_catalog(objects)
    specs = catalog.select(object_set)  # raises naming the known tags
    seeds = seeds or [0]
    jobs = [
        (spec.name, spec.material.material_class, seed, seed * SEED_STRIDE + i)
        for seed in seeds
        for i, spec in enumerate(specs)
    ]
    path = str(catalog.path) if objects is not None else None
    episodes: list[dict[str, Any]] = []

    def done(ep: dict[str, Any]) -> None:
        episodes.append(ep)
        if progress:
            mark = "ok" if ep["success"] else ep["reason"]
            print(
                f"[{len(episodes)}/{len(jobs)}] {ep['object_name']} seed {ep['seed']}: {mark}",
                file=sys.stderr,
            )

    if workers <= 1:
        _init_worker(path, object_set, disturbance)
        try:
            for job in jobs:
                done(_run_one(job))
        finally:
            _close_worker()
    else:
        from tdhl.experiments.reproduce import _kill_pool

        pool = ProcessPoolExecutor(
            max_workers=workers, initializer=_pool_init, initargs=(path, object_set, disturbance)
        )
        try:
            for ep in pool.map(_run_one, jobs):
                done(ep)
        except KeyboardInterrupt as exc:
            _kill_pool(pool)
            raise Interrupted(
                f"stopped after {len(episodes)} of {len(jobs)} episodes; nothing was written",
                interrupt_signum(exc),
            ) from None
        pool.shutdown()
    summary = summarise(episodes, object_set)
    summary["disturbance"] = disturbance
    summary["wall_s"] = time.perf_counter() - wall0
    return summary


def _close_worker() -> None:
    global _ENV
    if _ENV is not None:
        _ENV.close()
        _ENV = None


def _mean(episodes: list[dict[str, Any]], key: str) -> float:
    values = [float(ep[key]) for ep in episodes if key in ep]
    return sum(values) / len(values) if values else 0.0


def summarise(episodes: list[dict[str, Any]], object_set: str) -> dict[str, Any]:
    by_class: dict[str, list[bool]] = {}
    for ep in episodes:
        by_class.setdefault(str(ep["material_class"]), []).append(bool(ep["success"]))
    n = len(episodes)
    k = sum(bool(ep["success"]) for ep in episodes)
    return {
        "object_set": object_set,
        "trials": n,
        "success_rate": k / n if n else 0.0,
        "success_ci95": list(wilson_ci95(k, n)),
        "per_class": {
            cls: {
                "trials": len(v),
                "success_rate": sum(v) / len(v),
                "success_ci95": list(wilson_ci95(sum(v), len(v))),
            }
            for cls, v in sorted(by_class.items())
        },
        "mean_time_s": _mean(episodes, "time_s"),
        # The names of docs/design.md §4.5: mean energy (J), grip-force std during transport (N),
        # quality (0–10).
        "mean_energy_j": _mean(episodes, "energy_j"),
        "force_std_n": _mean(episodes, "grip_force_std_n"),
        "quality": _mean(episodes, "quality"),
        "slip_events_per_episode": _mean(episodes, "slip_events"),
        "failures": [
            {
                "object": ep["object_name"],
                "seed": ep["seed"],
                "reason": ep["reason"],
                "script": ep["script_aborted"] or ep["phase_reached"],
                "fragile": ep["fragile"],
            }
            for ep in episodes
            if not ep["success"]
        ],
        "episodes": episodes,
    }


def format_summary(summary: dict[str, Any]) -> str:
    lines = [
        f"scripted grasp-and-place on '{summary['object_set']}' "
        f"(disturbance {summary.get('disturbance', 'none')}): "
        f"{summary['success_rate'] * 100:.1f} % of {summary['trials']} "
        f"(95 % CI {summary['success_ci95'][0] * 100:.1f}–{summary['success_ci95'][1] * 100:.1f})",
        f"mean episode time {summary['mean_time_s']:.1f} s (simulated), "
        f"energy {summary['mean_energy_j']:.1f} J, grip-force std {summary['force_std_n']:.2f} N, "
        f"quality {summary['quality']:.1f}/10",
    ]
    for cls, row in summary["per_class"].items():
        lines.append(f"  {cls:10s} {row['success_rate'] * 100:5.1f} % of {row['trials']}")
    for fail in summary["failures"]:
        thin = ", thin-walled" if fail["fragile"] else ""
        lines.append(
            f"  FAIL {fail['object']} seed {fail['seed']}: {fail['reason']} "
            f"(script: {fail['script']}{thin})"
        )
    if "wall_s" in summary:
        lines.append(f"wall time {summary['wall_s']:.1f} s")
    return "\n".join(lines)
