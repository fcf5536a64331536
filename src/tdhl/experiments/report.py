"""The reproduction report: Tables 2–5 analogues with 95 % CIs and Welch t-tests against
TDHL-RL, the paper's value beside each measured one, Figures 1–4, convergence steps.

Input: the ``results.json`` body of :func:`tdhl.experiments.reproduce.reproduce`. Output in the
run folder: ``report.md``, ``tables/*.csv``, ``figures/*.png`` — all written atomically.
"""

from __future__ import annotations

import csv
import io
import math
import warnings
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tdhl.experiments.paper_values import PAPER
from tdhl.util import atomic_write_bytes, atomic_write_text

TASK_TABLE = {"grasp_place": "basic", "slippery_vibration": "slippery", "peg_in_hole": "assembly"}
TASK_TITLE = {
    "grasp_place": "GraspPlace (basic, Table 2)",
    "slippery_vibration": "SlipperyVibration (complex, Table 3 left)",
    "peg_in_hole": "PegInHole (complex, Table 3 right)",
}
COMPLEX = ("slippery_vibration", "peg_in_hole")


def welch_p(a: Sequence[float], b: Sequence[float]) -> float | None:
    """Two-sided Welch t-test p-value (None when undefined: < 2 values or no variance)."""
    from scipy import stats

    x = np.asarray([v for v in a if math.isfinite(v)], dtype=float)
    y = np.asarray([v for v in b if math.isfinite(v)], dtype=float)
    if x.size < 2 or y.size < 2 or (x.var() == 0 and y.var() == 0):
        return None
    with warnings.catch_warnings():  # near-constant samples: scipy warns, the p-value stands
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(stats.ttest_ind(x, y, equal_var=False).pvalue)


def convergence_step(curve: Sequence[dict[str, Any]], window: int = 100) -> int | None:
    """docs/design.md §5.7: the first training step after which the ``window``-episode moving
    average of episode reward stays within ±5 % for 10 consecutive points (None if it never
    does)."""
    rewards = [float(r["reward"]) for r in curve]
    if len(rewards) < 10:
        return None
    ma, acc = [], 0.0
    for i, v in enumerate(rewards):
        acc += v
        if i >= window:
            acc -= rewards[i - window]
        ma.append(acc / min(i + 1, window))
    for i in range(len(ma) - 9):
        ref = ma[i]
        if all(abs(ma[j] - ref) <= 0.05 * abs(ref) for j in range(i, i + 10)):
            return int(curve[i]["low_level_steps"])
    return None


def _fmt(value: Any, digits: int = 1) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def _csv_text(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if v is None else v for v in row])
    return buf.getvalue()


def _group_evals(
    evals: Sequence[dict[str, Any]],
) -> dict[tuple[str, str, str], list[dict[str, Any]]]:
    out: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for e in evals:
        c = e["cell"]
        out[(c["task"], c["scenario"], c["row"])].append(e["summary"])
    return out


def _pool(summaries: list[dict[str, Any]]) -> dict[str, Any]:
    """Pool the trials of one row's cells (one per training seed)."""
    from tdhl.experiments.evaluate import wilson_ci95

    succ = [s for m in summaries for s in m["per_trial"]["success"]]
    time_s = [t for m in summaries for t in m["per_trial"]["time_s"]]
    energy = [e for m in summaries for e in m["per_trial"]["energy_j"]]
    n, wins = len(succ), sum(succ)
    lo, hi = wilson_ci95(wins, n)
    return {
        "n": n,
        "success": 100.0 * wins / n if n else float("nan"),
        "ci": (100.0 * lo, 100.0 * hi),
        "time_s": float(np.nanmean(time_s)) if time_s else float("nan"),
        "energy_j": float(np.nanmean(energy)) if energy else float("nan"),
        "succ_list": succ,
        "time_list": time_s,
    }


def _table(
    grouped: dict[tuple[str, str, str], list[dict[str, Any]]],
    task: str,
    scenario: str,
    paper_key: str,
    rows: Sequence[str],
) -> tuple[list[str], list[list[Any]]]:
    header = [
        "algorithm", "trials", "success %", "95 % CI", "p vs TDHL-RL (success)", "time s",
        "p vs TDHL-RL (time)", "energy J", "paper success %", "paper time s", "paper energy J",
    ]  # fmt: skip
    ref = grouped.get((task, scenario, "TDHL-RL"))
    ref_pool = _pool(ref) if ref else None
    out = []
    for name in rows:
        cells = grouped.get((task, scenario, name))
        if not cells:
            continue
        p = _pool(cells)
        paper = PAPER.get(paper_key, {}).get(name, {})
        p_succ = p_time = None
        if ref_pool is not None and name != "TDHL-RL":
            p_succ = welch_p(p["succ_list"], ref_pool["succ_list"])
            p_time = welch_p(p["time_list"], ref_pool["time_list"])
        out.append(
            [
                name,
                p["n"],
                round(p["success"], 1),
                f"{p['ci'][0]:.1f}–{p['ci'][1]:.1f}",
                None if p_succ is None else f"{p_succ:.3g}",
                round(p["time_s"], 2),
                None if p_time is None else f"{p_time:.3g}",
                round(p["energy_j"], 1),
                paper.get("success"),
                paper.get("time_s"),
                paper.get("energy_j"),
            ]
        )
    return header, out


def _markdown(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(v, 2) for v in r) + " |")
    return "\n".join(lines)


def _png(fig: Any) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    return buf.getvalue()


def _curves(body: dict[str, Any], root: Path) -> dict[tuple[str, str], list[list[dict[str, Any]]]]:
    """(task, row) → one training curve per seed: the train cells' ``curve.csv``, or (demo)
    the curves shipped beside the policies."""
    from tdhl.experiments.train import read_curve

    out: dict[tuple[str, str], list[list[dict[str, Any]]]] = defaultdict(list)
    for t in body["train"]:
        path = root / "cells" / t["key"] / "run" / "curve.csv"
        if path.exists():
            out[(t["cell"]["task"], t["cell"]["row"])].append(read_curve(path))
    for shipped in body.get("curves", []):
        out[(shipped["task"], shipped["row"])].append(read_curve(Path(shipped["path"])))
    return out


def _curve_figure(
    curves: dict[tuple[str, str], list[list[dict[str, Any]]]],
    task: str,
    field: str,
    title: str,
    ylabel: str,
    window: int = 100,
) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    grid = None
    for (t, row), runs in sorted(curves.items()):
        if t != task or not runs or not any(runs):
            continue
        top = max(r[-1]["low_level_steps"] for r in runs if r)
        grid = np.linspace(0, top, 60)
        series = []
        for run in runs:
            if not run:
                continue
            steps = np.array([r["low_level_steps"] for r in run])
            vals = np.array([r[field] for r in run], dtype=float)
            kernel = np.ones(min(window, len(vals))) / min(window, len(vals))
            ma = np.convolve(vals, kernel, mode="full")[: len(vals)]
            ma /= np.minimum(np.arange(1, len(vals) + 1), len(kernel)) / len(kernel)
            series.append(np.interp(grid, steps, ma))
        arr = np.array(series)
        mean = arr.mean(axis=0)
        ax.plot(grid, mean, label=row)
        if arr.shape[0] > 1:
            half = 1.96 * arr.std(axis=0, ddof=1) / math.sqrt(arr.shape[0])
            ax.fill_between(grid, mean - half, mean + half, alpha=0.2)
    ax.set_xlabel("training steps (100 Hz control ticks)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if grid is not None:
        ax.legend(fontsize=7)
    return fig


def _ablation_figure(pools: list[tuple[str, dict[str, Any]]], title: str) -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.5))
    names = [n for n, _ in pools]
    vals = [p["success"] for _, p in pools]
    err = np.array([[p["success"] - p["ci"][0], p["ci"][1] - p["success"]] for _, p in pools]).T
    err = np.maximum(err, 0.0)  # at 100 % the Wilson bound sits a rounding error below the rate
    ax.bar(range(len(vals)), vals, yerr=err if len(vals) else None, capsize=4)
    ax.set_xticks(range(len(vals)), names, rotation=15, fontsize=8)
    ax.set_ylabel("success % (95 % Wilson CI)")
    ax.set_ylim(0, 105)
    ax.set_title(title)
    return fig


SOTA_ROWS = ("TDHL-RL", "TactGNN-inspired", "Bi-Touch-inspired", "Tactile-RL-inspired")


def write_report(body: dict[str, Any], root: Path) -> None:
    grouped = _group_evals(body["eval"])
    tasks = body["preset"]["tasks"]
    main_rows = [
        "TDHL-RL", "DQN", "PPO", "Single-Modal RL", "Traditional HL-RL", "scripted",
        "oracle (privileged)",
    ]  # fmt: skip
    ablation_rows = ["TDHL-RL", "TDHL-RL w/o MF", "TDHL-RL w/o AA", "TDHL-RL w/o MF&AA"]
    md = [
        "# Reproduction report",
        "",
        f"Command: `{body['command']}` — date {body['date']}. Preset `{body['preset']['name']}`: "
        f"{body['preset']['description']}",
        "",
        f"Code version `{body.get('code_version', '?')}`; {body.get('cells', '?')} cells, of "
        f"which {body.get('reused_cells', 0)} were reused from an earlier run of the same code "
        "and files (a cell's key covers the code version and the policy files it reads).",
        "",
        "Every measured number below comes from this run. The `paper` columns are the paper's "
        "reported values, shown as targets only. Success CIs: Wilson 95 %; p-values: two-sided "
        "Welch t-tests against TDHL-RL on per-trial values. The SOTA-inspired rows of Table 5 "
        "re-implement each method's central idea on our envs (tdhl.agents.sota), not the "
        "published systems.",
        "",
    ]
    tables: dict[str, str] = {}
    for task in tasks:
        header, rows = _table(grouped, task, "default", TASK_TABLE[task], main_rows)
        tables[f"{TASK_TABLE[task]}.csv"] = _csv_text(header, rows)
        md += [f"## {TASK_TITLE[task]}", "", _markdown(header, rows), ""]
    stress_header, stress_rows = [], []
    for task in tasks:
        header, rows = _table(grouped, task, "stress", "stress", main_rows)
        stress_header = ["task", *header]
        stress_rows += [[task, *r] for r in rows]
    if stress_rows:
        tables["stress.csv"] = _csv_text(stress_header, stress_rows)
        md += ["## Stress test (Table 4: 10 dB SNR, wind 7–10 m/s, stress objects)", ""]
        md += [_markdown(stress_header, stress_rows), ""]
    if "grasp_place" in tasks:
        header, rows = _table(grouped, "grasp_place", "unseen", "", main_rows)
        if rows:
            tables["unseen.csv"] = _csv_text(header, rows)
            md += ["## Generalisation: unseen objects (GraspPlace)", "", _markdown(header, rows)]
            md += [""]
        for scenario, title in (
            ("unseen_materials", "unseen materials (metals, plastics, rubbers, woods)"),
            ("wind", "wind 5–7 m/s, beyond training's 0–5"),
            ("slope", "every object that rests stably on a 5–15° slope is put on one"),
        ):
            header, rows = _table(grouped, "grasp_place", scenario, "", main_rows)
            if rows:
                tables[f"{scenario}.csv"] = _csv_text(header, rows)
                md += [f"## Generalisation: {title} (GraspPlace)", "", _markdown(header, rows), ""]
    curves = _curves(body, root)
    conv_rows = []
    for (task, row), runs in sorted(curves.items()):
        steps = [convergence_step(r) for r in runs]
        found = [s for s in steps if s is not None]
        episodes = [len(r) for r in runs]
        wall = [r[-1]["wall_s"] for r in runs if r]
        conv_rows.append(
            [
                task,
                row,
                int(np.mean(found)) if found else None,
                f"{len(found)}/{len(runs)}",
                int(np.mean(episodes)) if episodes else None,
                round(float(np.mean(wall)), 1) if wall else None,
            ]
        )
    conv_header = [
        "task", "algorithm", "convergence step (mean over seeds)", "seeds converged",
        "episodes", "train wall s",
    ]  # fmt: skip
    tables["convergence.csv"] = _csv_text(conv_header, conv_rows)
    md += [
        "## Convergence (docs/design.md §5.7 rule, in control ticks)",
        "",
        _markdown(conv_header, conv_rows),
    ]
    md += [""]
    sota_task = "peg_in_hole" if "peg_in_hole" in tasks else next(iter(tasks), None)
    if sota_task is not None:
        header, rows = _table(grouped, sota_task, "default", "sota", SOTA_ROWS)
        if len(rows) > 1:
            conv = {r[1]: r[2] for r in conv_rows if r[0] == sota_task}
            measured = header.index("paper success %")
            header = [*header[:measured], "convergence step", "paper success %",
                      "paper convergence steps", "paper time s"]  # fmt: skip
            out_rows = []
            for r in rows:
                paper = PAPER["sota"].get(r[0], {})
                out_rows.append(
                    [*r[:measured], conv.get(r[0]), paper.get("success"),
                     paper.get("convergence_steps"), paper.get("time_s")]
                )  # fmt: skip
            tables["sota.csv"] = _csv_text(header, out_rows)
            md += [f"## Table 5 analogue: SOTA-inspired agents ({sota_task})", ""]
            md += [_markdown(header, out_rows), ""]
    figures: dict[str, Any] = {}
    if "grasp_place" in tasks:
        figures["fig1_reward_basic.png"] = _curve_figure(
            curves, "grasp_place", "reward", "Fig. 1 analogue: GraspPlace training",
            "episode reward (100-episode moving average)",
        )  # fmt: skip
    complex_task = next((t for t in COMPLEX if t in tasks), None)
    if complex_task is not None:
        figures["fig2_success_complex.png"] = _curve_figure(
            curves, complex_task, "success", f"Fig. 2 analogue: {complex_task} training",
            "training success (100-episode moving average)",
        )  # fmt: skip
    for fig_name, task_list, paper_key, title in (
        ("fig3_ablation_basic.png", ["grasp_place"], "ablation_basic", "Fig. 3 analogue"),
        ("fig4_ablation_complex.png", list(COMPLEX), "ablation_complex", "Fig. 4 analogue"),
    ):
        pools = []
        for name in ablation_rows:
            cells = [c for t in task_list for c in grouped.get((t, "default", name), [])]
            if cells:
                pools.append((name, _pool(cells)))
        if pools:
            figures[fig_name] = _ablation_figure(pools, f"{title}: ablations")
            header = ["algorithm", "trials", "success %", "95 % CI", "paper success %"]
            rows = [
                [n, p["n"], round(p["success"], 1), f"{p['ci'][0]:.1f}–{p['ci'][1]:.1f}",
                 PAPER[paper_key].get(n, {}).get("success")]
                for n, p in pools
            ]  # fmt: skip
            tables[fig_name.replace(".png", ".csv")] = _csv_text(header, rows)
            md += [f"## {title}: ablations ({', '.join(task_list)})", "", _markdown(header, rows)]
            md += [""]
    import matplotlib.pyplot as plt

    for name, fig in figures.items():
        atomic_write_bytes(root / "figures" / name, _png(fig))
        plt.close(fig)
        md += [f"![{name}](figures/{name})", ""]
    for name, text in tables.items():
        atomic_write_text(root / "tables" / name, text)
    atomic_write_text(root / "report.md", "\n".join(md) + "\n")
