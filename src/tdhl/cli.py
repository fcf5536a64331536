"""The ``tdhl`` command. Logic lives in the library; this module only parses and prints.

Commands that measure take ``--json`` and print exactly one JSON object on stdout; logs and
progress go to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence


def _cmd_bench(args: argparse.Namespace) -> int:
    from tdhl.experiments.bench import run_bench

    result = run_bench(quick=args.quick)
    if args.json:
        print(json.dumps(result, sort_keys=True))
    else:
        for key, value in result.items():
            print(f"{key:32s} {value}")
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from tdhl.experiments.scripted_grid import format_summary, run_scripted_grid

    summary = run_scripted_grid(
        objects=args.objects,
        object_set=args.object_set,
        seeds=list(range(args.seed, args.seed + args.seeds)),
        workers=args.workers,
        progress=not args.json,
    )
    if args.out:
        from tdhl.util import atomic_write_json

        atomic_write_json(args.out, summary)
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    else:
        print(format_summary(summary))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tdhl",
        description="Tactile-driven hierarchical RL for dexterous manipulation (PyBullet).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    bench = sub.add_parser("bench", help="measure simulator/controller performance")
    bench.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    bench.add_argument("--quick", action="store_true", help="fewer repetitions (for tests)")
    bench.set_defaults(func=_cmd_bench)

    demo = sub.add_parser(
        "demo", help="scripted grasp-and-place over an object set (the current main job)"
    )
    demo.add_argument("--objects", default=None, help="object catalog YAML (default: shipped)")
    demo.add_argument("--object-set", default="train", help="catalog tag to select objects")
    demo.add_argument("--seeds", type=int, default=1, help="episodes per object")
    demo.add_argument("--seed", type=int, default=0, help="first seed")
    demo.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="parallel worker processes"
    )
    demo.add_argument("--out", default=None, help="also write the summary JSON here")
    demo.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    demo.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, KeyError, FileNotFoundError) as exc:
        print(f"tdhl {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
