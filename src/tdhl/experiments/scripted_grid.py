"""Run the scripted grasp-and-place over objects × seeds in parallel worker processes."""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from tdhl.experiments.evaluate import wilson_ci95
from tdhl.sim.catalog import load_catalog
from tdhl.util import Interrupted, cap_threads, interrupt_signum, worker_init

_CELL: Any = None
_CATALOG_PATH: str | None = None


def _init_worker(catalog_path: str | None, object_set: str, disturbance: str = "none") -> None:
    global _CELL, _CATALOG_PATH
    cap_threads(1)
    from tdhl.experiments.scripted_demo import GraspPlaceCell

    _CATALOG_PATH = catalog_path
    _CELL = GraspPlaceCell(
        load_catalog(catalog_path), object_set=object_set, disturbance=disturbance
    )


def _pool_init(catalog_path: str | None, object_set: str, disturbance: str) -> None:
    worker_init()  # ignore SIGINT, die with the parent: the parent stops the pool
    _init_worker(catalog_path, object_set, disturbance)


def _run_one(job: tuple[str, int]) -> dict[str, object]:
    name, seed = job
    assert _CELL is not None
    result: dict[str, object] = _CELL.run_episode(_CELL.catalog.get(name), seed).as_dict()
    return result


def run_scripted_grid(
    objects: str | Path | None = None,
    object_set: str = "train",
    seeds: list[int] | None = None,
    workers: int = 1,
    progress: bool = False,
    disturbance: str = "none",
) -> dict[str, Any]:
    """Scripted episodes for every object of ``object_set`` × ``seeds``; returns a summary."""
    catalog = load_catalog(objects)
    specs = catalog.select(object_set)
    seeds = seeds or [0]
    jobs = [(spec.name, seed) for spec in specs for seed in seeds]
    catalog_path = str(catalog.path)
    episodes: list[dict[str, object]] = []
    if workers <= 1:
        _init_worker(catalog_path, object_set, disturbance)
        for i, job in enumerate(jobs):
            episodes.append(_run_one(job))
            if progress:
                print(f"[{i + 1}/{len(jobs)}] {job[0]} seed {job[1]}", file=sys.stderr)
    else:
        from tdhl.experiments.reproduce import _kill_pool

        pool = ProcessPoolExecutor(
            max_workers=workers,
            initializer=_pool_init,
            initargs=(catalog_path, object_set, disturbance),
        )
        try:
            for i, ep in enumerate(pool.map(_run_one, jobs)):
                episodes.append(ep)
                if progress:
                    print(
                        f"[{i + 1}/{len(jobs)}] {ep['object_name']} seed {ep['seed']}",
                        file=sys.stderr,
                    )
        except KeyboardInterrupt as exc:
            _kill_pool(pool)
            raise Interrupted(
                f"stopped after {len(episodes)} of {len(jobs)} episodes; nothing was written",
                interrupt_signum(exc),
            ) from None
        pool.shutdown()
    summary = summarise(episodes, object_set)
    summary["disturbance"] = disturbance
    return summary


def _mean(episodes: list[dict[str, object]], key: str) -> float:
    values = [float(str(ep[key])) for ep in episodes if key in ep]
    return sum(values) / len(values) if values else 0.0


def summarise(episodes: list[dict[str, object]], object_set: str) -> dict[str, Any]:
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
            {"object": ep["object_name"], "seed": ep["seed"], "reason": ep["reason"]}
            for ep in episodes
            if not ep["success"]
        ],
        "episodes": episodes,
    }


def format_summary(summary: dict[str, Any]) -> str:
    lines = [
        f"scripted grasp-and-place on '{summary['object_set']}': "
        f"{summary['success_rate'] * 100:.1f} % of {summary['trials']} "
        f"(95 % CI {summary['success_ci95'][0] * 100:.1f}–{summary['success_ci95'][1] * 100:.1f})",
        f"mean episode time {summary['mean_time_s']:.1f} s (simulated), "
        f"energy {summary['mean_energy_j']:.1f} J, grip-force std {summary['force_std_n']:.2f} N, "
        f"quality {summary['quality']:.1f}/10",
    ]
    for cls, row in summary["per_class"].items():
        lines.append(f"  {cls:10s} {row['success_rate'] * 100:5.1f} % of {row['trials']}")
    for fail in summary["failures"]:
        lines.append(f"  FAIL {fail['object']} seed {fail['seed']}: {fail['reason']}")
    return "\n".join(lines)
