"""The ``tdhl`` command. Logic lives in the library; this module only parses and prints.

Commands that measure take ``--json`` and print exactly one JSON object on stdout; logs and
progress go to stderr.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import signal
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

# Both tables import nothing heavy (the agents and task classes load on first use), so
# `tdhl --help` stays fast; tests/test_tables.py checks it.
from tdhl.agents.algos import ALGOS, HIERARCHICAL, LEARNED_ALGOS, algo_spec
from tdhl.tasks.registry import ALL_TASKS
from tdhl.util import dumps_json


def _human(value: Any) -> str:
    """A value rounded for people (4 significant digits; JSON keeps full precision)."""
    if isinstance(value, bool) or value is None:
        return str(value)
    if isinstance(value, float):
        if value != value or value in (float("inf"), float("-inf")):
            return str(value)
        if value != 0 and abs(value) < 1e-3:
            return f"{value:.3g}"
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:,.0f}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_human(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_human(v)}" for k, v in value.items()) + "}"
    return str(value)


def _print_result(result: dict[str, Any], as_json: bool, width: int) -> None:
    """One JSON object on stdout (full precision), or one aligned ``key value`` line per entry,
    rounded for people."""
    if as_json:
        print(dumps_json(result))
    else:
        for key, value in result.items():
            print(f"{key:{width}s} {_human(value)}")


def _workers_arg(parser: argparse.ArgumentParser, what: str) -> None:
    """``--workers N`` (>= 1, default: all cores)."""
    parser.add_argument(
        "--workers",
        type=_positive_int,
        default=os.cpu_count() or 1,
        help=f"{what} (default: all cores)",
    )


def _positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (worker counts, trials)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {value}")
    return value


def _cmd_bench(args: argparse.Namespace) -> int:
    from tdhl.experiments.bench import run_bench

    if args.tactile:
        from tdhl.experiments.bench.tactile import tactile_report

        report = tactile_report()
        print(dumps_json(report, indent=None if args.json else 2))
        return 0
    _print_result(run_bench(quick=args.quick), args.json, width=32)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    """The main job: the ``demo`` preset of ``tdhl reproduce`` (every row's shipped policy on
    every task, then the report)."""
    args.preset = "demo"
    args.backend = "local"
    args.address = None
    args.ship_policies = None
    return _cmd_reproduce(args)


def _cmd_scripted(args: argparse.Namespace) -> int:
    from tdhl.experiments.scripted_grid import format_summary, run_scripted_grid

    summary = run_scripted_grid(
        objects=args.objects,
        object_set=args.object_set,
        seeds=list(range(args.seed, args.seed + args.seeds)),
        workers=args.workers,
        progress=not args.json,
        disturbance=args.disturbance,
    )
    if args.out:
        from tdhl.util import atomic_write_json

        atomic_write_json(args.out, summary)
    if args.json:
        print(dumps_json(summary))
    else:
        print(format_summary(summary))
    return 0


def _cmd_probe(args: argparse.Namespace) -> int:
    from tdhl.sensors.probe import probe

    rec = probe(
        args.object,
        args.force,
        slide_speed=args.slide,
        duration=args.duration,
        noise_snr_db=args.snr_db,
        seed=args.seed,
        objects=args.objects,
    )
    rec.save_npz(args.out)
    summary = {
        "out": str(args.out),
        "object": args.object,
        "frames": int(rec.pressure.shape[0]),
        "film_samples": int(rec.film.shape[0]),
        "mean_gt_normal_force_n": float(rec.gt_normal_force.mean()),
        "mean_pressure_sum_n": float(rec.pressure.sum(axis=(1, 2)).mean()),
        "final_temperature_c": float(rec.temperature[-1]),
        "max_slip_n": float(rec.slip.max()),
        "max_gt_slip_speed_m_s": float(rec.gt_slip_speed.max()),
    }
    _print_result(summary, args.json, width=28)
    return 0


def _env_values(args: argparse.Namespace) -> dict[str, Any]:
    """The env settings :func:`_env_args` parsed, as the keyword arguments of the run configs
    (``EvalConfig``, ``CalibrationConfig``, ``TrainConfig``, ``record_episode``): what the
    subcommand took of them."""
    out: dict[str, Any] = {
        "objects": args.objects,
        "object_set": args.object_set,
        "disturbance": args.disturbance,
    }
    for name in ("lighting", "surface", "material_randomization"):
        if hasattr(args, name):
            out[name] = getattr(args, name)
    if hasattr(args, "wind_m_s"):
        out["wind_m_s"] = None if args.wind_m_s is None else tuple(args.wind_m_s)
    return out


def _cmd_eval(args: argparse.Namespace) -> int:
    from tdhl.experiments.evaluate import EvalConfig, evaluate
    from tdhl.features.modalities import normalize_modalities

    config = EvalConfig(
        algo=args.algo,
        task=args.task,
        trials=args.trials,
        seed=args.seed,
        **_env_values(args),
        checkpoint=args.checkpoint,
        adaptive=not args.no_adaptive,
        modalities=None if args.modalities is None else normalize_modalities(args.modalities),
    )
    result = evaluate(config, workers=args.workers, progress=not args.json)
    if args.out:
        from tdhl.util import atomic_write_json

        atomic_write_json(args.out, result)
    _print_result(result, args.json, width=24)
    return 0


def _cmd_calibrate(args: argparse.Namespace) -> int:
    from tdhl.experiments.calibrate import CalibrationConfig, calibrate, format_table

    config = CalibrationConfig(
        task=args.task,
        trials=args.trials,
        seed=args.seed,
        **_env_values(args),
        timeout_s=args.timeout_s,
        search_trials=args.search_trials,
        max_length=args.max_length,
        beam=args.beam,
    )
    result = calibrate(config, workers=args.workers, progress=not args.json, out=args.out)
    if args.json:
        print(dumps_json(result))
    else:
        print(format_table(result))
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from tdhl.experiments.train import TrainConfig, train

    overrides: dict[str, Any] = {}
    for item in args.set or []:
        key, sep, raw = item.partition("=")
        if not sep:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        overrides[key.strip()] = json.loads(raw) if raw.strip() else raw
    if args.no_fusion or args.no_adaptive:
        if algo_spec(args.algo).kind != HIERARCHICAL:
            raise ValueError("--no-fusion / --no-adaptive are TDHL-RL ablations (--algo tdhl)")
        if args.no_fusion:
            overrides["fusion"] = False
        if args.no_adaptive:
            overrides["adaptive"] = False
    config = TrainConfig(
        algo=args.algo,
        task=args.task,
        out=args.out,
        steps=args.steps,
        seed=args.seed,
        workers=args.workers,
        resume=args.resume,
        **_env_values(args),
        agent=overrides,
        show_progress=not args.quiet,
    )
    summary = train(config)
    result = {
        "out": summary["out"],
        "episodes": summary["progress"]["episodes"],
        "low_level_steps": summary["progress"]["low_level_steps"],
        "updates": summary["progress"]["updates"],
        "wall_s": round(summary["progress"]["wall_s"], 1),
        "recent_success_rate": summary["recent_success_rate"],
        "policy": summary["policy"],
    }
    _print_result(result, args.json, width=20)
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from tdhl.experiments.reproduce import reproduce

    body = reproduce(
        args.preset,
        args.out,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=not args.json,
    )
    shipped: list[str] = []
    if args.ship_policies is not None:
        from tdhl.experiments.reproduce import PRESETS, ship_policies

        shipped = [
            str(p) for p in ship_policies(PRESETS[args.preset], args.out, args.ship_policies)
        ]
    result = {
        "out": args.out,
        "preset": args.preset,
        "train_cells": len(body["train"]),
        "eval_cells": len(body["eval"]),
        "reused_cells": body["reused_cells"],
        "report": os.path.join(args.out, "report.md"),
    }
    if args.ship_policies is not None:
        result["shipped_policies"] = len(shipped)
    _print_result(result, args.json, width=12)
    return 0


def _cmd_tune(args: argparse.Namespace) -> int:
    from tdhl.experiments.tune import record_choice, tune_grid

    body = tune_grid(
        args.algo,
        args.task,
        args.grid,
        args.out,
        backend=args.backend,
        workers=args.workers,
        address=args.address,
        progress=not args.json,
    )
    result = {
        "algo": args.algo,
        "task": args.task,
        "trials": len(body["trials"]),
        "best_params": body["best"]["params"],
        "best_mean_success_rate": body["best"]["mean_success_rate"],
        "best_mean_return": body["best"]["mean_return"],
        "out": args.out,
    }
    if args.record:
        record_choice(body, args.record)
        result["recorded_in"] = args.record
    _print_result(result, args.json, width=24)
    return 0


def _cmd_record(args: argparse.Namespace) -> int:
    from tdhl.experiments.record import record_episode

    result = record_episode(
        args.task,
        args.algo,
        args.out,
        seed=args.seed,
        **_env_values(args),
        fps=args.fps,
    )
    _print_result(result, args.json, width=12)
    return 0


TRAIN_ALGOS = LEARNED_ALGOS
"""``tdhl train`` / ``tdhl tune --algo``: the learned algos of :data:`~tdhl.agents.algos.ALGOS`."""

# Spelled out because their tables live in modules that load the simulator (which --help must
# not); tests/test_tables.py pins each to its table.
DISTURBANCE_LEVELS = ("none", "default", "stress")
"""``tdhl.tasks.scenarios.LEVELS``."""
LIGHTINGS = ("auto", "normal", "dim", "dark")
"""The keys of ``tdhl.tasks.base.LIGHTING_FACTORS``."""
SURFACES = ("auto", "flat", "slope")
"""``tdhl.tasks.base.SURFACES``."""
PRESET_NAMES = ("smoke", "demo", "quick", "ablation", "standard", "paper")
"""The keys of ``tdhl.experiments.reproduce.PRESETS``."""


def _task_arg(parser: argparse.ArgumentParser) -> None:
    """``--task`` (required), one of the task registry's: the paper's three, or ``lift`` (the
    reduced task of the flat learnability check)."""
    parser.add_argument("--task", required=True, choices=tuple(ALL_TASKS))


def _env_args(
    parser: argparse.ArgumentParser, generalisation: bool = False, materials: bool = False
) -> None:
    """The env every command that runs an agent builds, alike in each: ``--task``,
    ``--objects``, ``--object-set``, ``--disturbance`` (the fields of
    :class:`~tdhl.tasks.base.TaskSettings` of the same names); with ``materials`` (the commands
    that pass it on: eval, train) ``--material-randomization``; with ``generalisation`` (what
    ``tdhl eval`` varies beyond training) also ``--lighting``, ``--surface``,
    ``--wind-m-s``."""
    _task_arg(parser)
    parser.add_argument("--objects", default=None, help="object catalog YAML (default: shipped)")
    parser.add_argument("--object-set", default=None, help="catalog tag (default: the task's)")
    parser.add_argument(
        "--disturbance",
        default="default",
        choices=DISTURBANCE_LEVELS,
        help="disturbance level: sensor noise, wind, obstacle, object set (default: default)",
    )
    if materials:
        parser.add_argument(
            "--material-randomization",
            action="store_true",
            help="draw each episode's materials (friction, effusivity, stiffness, damage force, "
            "roughness, texture period) around the catalog's values",
        )
    if not generalisation:
        return
    parser.add_argument(
        "--lighting",
        default="auto",
        choices=LIGHTINGS,
        help="the pose estimate's lighting (default auto: the level's, dim in stress)",
    )
    parser.add_argument(
        "--surface",
        default="auto",
        choices=SURFACES,
        help="GraspPlace: the level's mix of table and 5-15 degree slopes (auto), always the "
        "table (flat) or always a slope",
    )
    parser.add_argument(
        "--wind-m-s",
        type=float,
        nargs=2,
        metavar=("LO", "HI"),
        default=None,
        help="mean wind speed range (m/s) instead of the level's, e.g. 5 7",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tdhl",
        description="Tactile-driven hierarchical RL for dexterous manipulation (PyBullet).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser(
        "demo",
        help="the main job: evaluate every algorithm's shipped policy on every task and write "
        "the report (tdhl reproduce --preset demo; what `make demo` runs)",
    )
    demo.add_argument("--out", default="runs/demo", help="run folder (default: runs/demo)")
    _workers_arg(demo, "cells run at once")
    demo.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    demo.set_defaults(func=_cmd_demo)

    bench = sub.add_parser("bench", help="measure simulator/controller performance")
    bench.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    bench.add_argument("--quick", action="store_true", help="fewer repetitions (for tests)")
    bench.add_argument(
        "--tactile",
        action="store_true",
        help="instead: measure every tactile-suite claim of BENCHMARKS.md (about a minute)",
    )
    bench.set_defaults(func=_cmd_bench)

    pr = sub.add_parser(
        "probe", help="press (and slide) an object on one tactile pad; record every channel"
    )
    pr.add_argument("--object", required=True, help="catalog object name")
    pr.add_argument("--objects", default=None, help="object catalog YAML (default: shipped)")
    pr.add_argument("--force", type=float, required=True, help="normal force (N)")
    pr.add_argument("--slide", type=float, default=0.0, help="slide speed (m/s), 0: none")
    pr.add_argument("--duration", type=float, default=1.0, help="recording length (s)")
    pr.add_argument("--snr-db", type=float, default=None, help="sensor noise SNR (dB); off")
    pr.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    pr.add_argument("--out", required=True, help="output .npz (every channel's arrays)")
    pr.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    pr.set_defaults(func=_cmd_probe)

    sc = sub.add_parser(
        "scripted",
        help="the scripted grasp-and-place policy on the flat GraspPlace env (calibration), "
        "every object of a catalog set × seeds, judged by the task",
    )
    sc.add_argument("--objects", default=None, help="object catalog YAML (default: shipped)")
    sc.add_argument("--object-set", default="train", help="catalog tag to select objects")
    sc.add_argument("--seeds", type=_positive_int, default=1, help="episodes per object")
    sc.add_argument("--seed", type=int, default=0, help="first seed")
    _workers_arg(sc, "parallel worker processes")
    sc.add_argument(
        "--disturbance",
        default="none",
        choices=("none", "default", "stress"),
        help="wind and moving-obstacle level (default: none)",
    )
    sc.add_argument("--out", default=None, help="also write the summary JSON here")
    sc.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    sc.set_defaults(func=_cmd_scripted)

    ev = sub.add_parser("eval", help="evaluate an agent on a task (metrics with 95 %% CIs)")
    ev.add_argument("--algo", required=True, help=" | ".join(ALGOS))
    ev.add_argument(
        "--checkpoint", default=None, help="policy of a learned agent (default: shipped)"
    )
    _env_args(ev, generalisation=True, materials=True)
    ev.add_argument("--trials", type=_positive_int, default=100, help="episodes (default 100)")
    ev.add_argument("--seed", type=int, default=0, help="base seed of the trials")
    _workers_arg(ev, "parallel worker processes")
    ev.add_argument(
        "--no-adaptive",
        action="store_true",
        help="options without the slip loop, TDHL-RL without slip re-planning",
    )
    ev.add_argument(
        "--modalities",
        default=None,
        help="tactile modalities the agent observes, comma-separated (pressure, texture, "
        "temperature; default: the algo's own), e.g. --modalities pressure",
    )
    ev.add_argument("--out", default=None, help="also write the result JSON here")
    ev.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ev.set_defaults(func=_cmd_eval)

    ca = sub.add_parser(
        "calibrate",
        help="a task's calibration table: oracle, scripted (per modality subset, without the "
        "slip loop), random, every fixed option and the best fixed option sequence found",
    )
    _env_args(ca)
    ca.add_argument("--trials", type=_positive_int, default=100, help="episodes per row")
    ca.add_argument("--seed", type=int, default=0, help="base seed of every row's trials")
    _workers_arg(ca, "parallel worker processes")
    ca.add_argument(
        "--search-trials",
        type=_positive_int,
        default=5,
        help="episodes per candidate of the sequence search, on their own seeds (default 5)",
    )
    ca.add_argument(
        "--max-length",
        type=_positive_int,
        default=3,
        help="longest option sequence the search tries (default 3)",
    )
    ca.add_argument(
        "--beam",
        type=_positive_int,
        default=2,
        help="sequences the search extends at each length (default 2; 1: greedy); it costs at "
        "most SEARCH_TRIALS x (start options + (MAX_LENGTH - 1) x BEAM x options) episodes",
    )
    ca.add_argument(
        "--timeout-s",
        type=float,
        default=None,
        help="episode time limit, simulated s (default: the task's own; shorter only for "
        "plumbing checks)",
    )
    ca.add_argument("--out", default=None, help="also write the table JSON here")
    ca.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    ca.set_defaults(func=_cmd_calibrate)

    tr = sub.add_parser("train", help="train an agent on a task (checkpoints, curves, resume)")
    tr.add_argument(
        "--algo",
        required=True,
        choices=TRAIN_ALGOS,
        help=", ".join(f"{name} ({ALGOS[name].label})" for name in TRAIN_ALGOS),
    )
    _env_args(tr, materials=True)
    tr.add_argument(
        "--steps",
        type=_positive_int,
        default=300_000,
        help="low-level control ticks in total (100 Hz)",
    )
    tr.add_argument("--seed", type=int, default=0)
    tr.add_argument("--out", required=True, help="run folder (checkpoint, policy, curves, tb/)")
    tr.add_argument(
        "--resume",
        action="store_true",
        help="go on from DIR/checkpoint.pt (TDHL-RL, HL-RL) or DIR/checkpoint.zip (flat rows)",
    )
    _workers_arg(tr, "parallel rollout processes")
    tr.add_argument("--no-fusion", action="store_true", help="ablation w/o MF (pressure only)")
    tr.add_argument("--no-adaptive", action="store_true", help="ablation w/o AA")
    tr.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a TDHLConfig field (VALUE as JSON), e.g. --set batch_size=64",
    )
    tr.add_argument("--quiet", action="store_true", help="no progress bar")
    tr.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    tr.set_defaults(func=_cmd_train)

    rp = sub.add_parser(
        "reproduce", help="train and evaluate the paper's grid, write tables, figures, report"
    )
    rp.add_argument("--preset", required=True, choices=PRESET_NAMES)
    rp.add_argument("--backend", default="local", choices=("local", "ray"))
    rp.add_argument("--address", default=None, help="Ray cluster address (ray backend)")
    _workers_arg(rp, "cells run at once")
    rp.add_argument("--out", required=True, help="run folder (cells/, report.md, results.json)")
    rp.add_argument(
        "--ship-policies",
        metavar="DIR",
        default=None,
        help="then copy the trained policies, small, to DIR (the demo preset reads "
        "src/tdhl/assets/policies/quick/)",
    )
    rp.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    rp.set_defaults(func=_cmd_reproduce)

    tu = sub.add_parser("tune", help="grid search over an algorithm's hyper-parameters")
    tu.add_argument("--algo", required=True, choices=TRAIN_ALGOS)
    _task_arg(tu)
    tu.add_argument("--grid", required=True, help="grid YAML (fields → values; see tdhl tune)")
    tu.add_argument("--backend", default="local", choices=("local", "ray"))
    tu.add_argument("--address", default=None, help="Ray cluster address (ray backend)")
    _workers_arg(tu, "trials at once")
    tu.add_argument("--out", required=True, help="tuning folder (cells/, tune.json, best.yaml)")
    tu.add_argument(
        "--record",
        default=None,
        metavar="FILE",
        help="merge the choice into this tuned-values YAML (the package's is "
        "src/tdhl/assets/tuned.yaml, which tdhl reproduce --preset quick|paper trains with)",
    )
    tu.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    tu.set_defaults(func=_cmd_tune)

    rec = sub.add_parser("record", help="video of one episode with the tactile maps beside it")
    _env_args(rec)
    rec.add_argument("--algo", default="oracle", help="calibration agent (default: oracle)")
    rec.add_argument("--seed", type=int, default=0)
    rec.add_argument("--fps", type=int, default=20, help="frames per simulated second")
    rec.add_argument("--out", required=True, help="output .mp4 or .gif")
    rec.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    rec.set_defaults(func=_cmd_record)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command. Exit status: 0 done, 2 bad input or a file that cannot be used (one
    line on stderr, no traceback), 130 / 143 stopped by SIGINT / SIGTERM (one line saying what
    was kept)."""
    from tdhl.util import (
        Interrupted,
        install_interrupt_handlers,
        interrupt_signum,
        is_disk_full,
        quiet_import_pybullet,
    )

    parser = build_parser()
    args = parser.parse_args(argv)
    install_interrupt_handlers()
    quiet_import_pybullet()
    try:
        return int(args.func(args))
    except KeyboardInterrupt as exc:
        # Handled: a second signal from here on (during the exit) ends the process at once,
        # with no traceback.
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        kept = exc.kept if isinstance(exc, Interrupted) else "nothing more was written"
        signum = interrupt_signum(exc)
        name = "SIGTERM" if signum == signal.SIGTERM else "SIGINT"
        print(f"\ntdhl {args.command}: stopped by {name}; {kept}", file=sys.stderr)
        return 128 + signum
    except (ValueError, KeyError, FileNotFoundError, FileExistsError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"tdhl {args.command}: error: {msg}", file=sys.stderr)
        return 2
    except OSError as exc:
        from tdhl.agents.checkpoint import StorageFullError

        if isinstance(exc, StorageFullError) and exc.strerror:
            print(f"tdhl {args.command}: error: {exc.strerror}", file=sys.stderr)
        elif is_disk_full(exc):
            where = f" writing {exc.filename}" if exc.filename else ""
            print(
                f"tdhl {args.command}: error: the disk is full{where}; files written before "
                "are intact (every write is atomic): free space and run the command again",
                file=sys.stderr,
            )
        else:
            print(f"tdhl {args.command}: error: {exc}", file=sys.stderr)
        return 2


EXIT_HOOKS_TIMEOUT_S = 5.0
"""How long a run stopped by a signal gives the interpreter's exit hooks before it leaves."""


def run() -> NoReturn:
    """The ``tdhl`` command: :func:`main`, then exit with its status. A run stopped by
    SIGINT/SIGTERM has already stopped its workers, kept its finished work and said so; it then
    runs the exit hooks (multiprocessing's clean-up of queues and semaphores) for at most
    :data:`EXIT_HOOKS_TIMEOUT_S` and leaves (``os._exit``): the hooks join pool threads and
    processes without a time limit, and one waiting on a worker the signal stopped mid-message
    would keep a stopped run alive. ``kill -USR1 PID`` prints every thread's stack on stderr (a
    run that seems stuck can say where)."""
    import faulthandler

    with contextlib.suppress(AttributeError, ValueError, io.UnsupportedOperation):
        faulthandler.register(signal.SIGUSR1, all_threads=True)
    code = main()
    if code in (128 + signal.SIGINT, 128 + signal.SIGTERM):
        _leave(code)
    sys.exit(code)


def _leave(code: int) -> NoReturn:
    """Run the atexit hooks in a helper thread for at most :data:`EXIT_HOOKS_TIMEOUT_S`, flush
    stdout/stderr and end the process with ``code``."""
    import atexit
    import threading

    hooks = getattr(atexit, "_run_exitfuncs", None)
    if hooks is not None:
        helper = threading.Thread(target=hooks, name="tdhl-exit-hooks", daemon=True)
        helper.start()
        helper.join(timeout=EXIT_HOOKS_TIMEOUT_S)
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    run()
