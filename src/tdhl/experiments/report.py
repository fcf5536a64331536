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


def seed_mean_ci(values: Sequence[float]) -> tuple[float, float, float] | None:
    """(mean, low, high) of per-seed values with a Student-t 95 % CI (None for no value; the CI
    collapses to the mean for one)."""
    from scipy import stats

    x = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if x.size == 0:
        return None
    mean = float(x.mean())
    if x.size < 2:
        return mean, mean, mean
    half = float(stats.t.ppf(0.975, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
    return mean, mean - half, mean + half


def per_seed_success(summaries: Sequence[dict[str, Any]]) -> list[float]:
    """Success % of each cell (one per training seed) of a row."""
    out = []
    for m in summaries:
        succ = m["per_trial"]["success"]
        if succ:
            out.append(100.0 * sum(succ) / len(succ))
    return out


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
        "algorithm", "seeds", "trials", "success %", "95 % CI", "p vs TDHL-RL (success)",
        "seed mean %", "95 % CI (seeds)", "p vs TDHL-RL (seeds)", "time s",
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
        seeds = per_seed_success(cells)
        across = seed_mean_ci(seeds)
        p_succ = p_time = p_seeds = None
        if ref_pool is not None and name != "TDHL-RL":
            p_succ = welch_p(p["succ_list"], ref_pool["succ_list"])
            p_time = welch_p(p["time_list"], ref_pool["time_list"])
            p_seeds = welch_p(seeds, per_seed_success(ref or []))
        out.append(
            [
                name,
                len(cells),
                p["n"],
                round(p["success"], 1),
                f"{p['ci'][0]:.1f}–{p['ci'][1]:.1f}",
                None if p_succ is None else f"{p_succ:.3g}",
                None if across is None else round(across[0], 1),
                None if across is None or len(seeds) < 2 else f"{across[1]:.1f}–{across[2]:.1f}",
                None if p_seeds is None else f"{p_seeds:.3g}",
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


_COLOURS = (
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
)  # fmt: skip
_LINESTYLES = ("-", "--", "-.", ":")


def row_style(row: str) -> dict[str, Any]:
    """One colour and line style per row, fixed by the row's place in the table of rows (the
    same in every figure; 10 colours × 4 styles, so 14 rows never share both)."""
    from tdhl.agents.shipped import ROWS

    names = [r.name for r in ROWS]
    i = names.index(row) if row in names else len(names) + sum(map(ord, row))
    return {"color": _COLOURS[i % len(_COLOURS)], "linestyle": _LINESTYLES[(i // 10) % 4]}


def _curve_figure(
    curves: dict[tuple[str, str], list[list[dict[str, Any]]]],
    task: str,
    field: str,
    title: str,
    ylabel: str,
    window: int = 100,
    normalise: bool = False,
) -> Any:
    """Moving average of ``field`` against training ticks, one line per row (mean over seeds,
    a 95 % band where there are several), legend outside the axes. With ``normalise`` every
    row's mean is put on the task's common scale [0, 1]: 0 the lowest and 1 the highest moving
    average any row reached (rows' raw returns differ by orders of magnitude)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4))
    lines = []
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
        lines.append((row, grid, arr, arr.mean(axis=0)))
    lo = min((float(m.min()) for *_, m in lines), default=0.0)
    hi = max((float(m.max()) for *_, m in lines), default=1.0)
    scale = (hi - lo) if normalise and hi > lo else 1.0
    shift = lo if normalise and hi > lo else 0.0
    for row, grid, arr, raw_mean in lines:
        mean = (raw_mean - shift) / scale
        style = row_style(row)
        ax.plot(grid, mean, label=row, **style)
        if arr.shape[0] > 1:
            half = 1.96 * arr.std(axis=0, ddof=1) / math.sqrt(arr.shape[0]) / scale
            ax.fill_between(grid, mean - half, mean + half, alpha=0.15, color=style["color"])
    ax.set_xlabel("training steps (100 Hz control ticks)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    if lines:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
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


def success_delta(a: dict[str, Any], b: dict[str, Any]) -> tuple[float, float, float] | None:
    """Success of pool ``a`` minus pool ``b`` in points, with Newcombe's 95 % CI for a difference
    of two proportions (from the Wilson intervals of each; method 10 of Newcombe 1998)."""
    if not a["n"] or not b["n"]:
        return None
    pa, pb = a["success"] / 100.0, b["success"] / 100.0
    (la, ua), (lb, ub) = (
        (a["ci"][0] / 100.0, a["ci"][1] / 100.0),
        (b["ci"][0] / 100.0, b["ci"][1] / 100.0),
    )
    d = pa - pb
    low = d - math.sqrt((pa - la) ** 2 + (ub - pb) ** 2)
    high = d + math.sqrt((ua - pa) ** 2 + (pb - lb) ** 2)
    return 100.0 * d, 100.0 * low, 100.0 * high


def write_report(body: dict[str, Any], root: Path) -> None:
    grouped = _group_evals(body["eval"])
    tasks = body["preset"]["tasks"]
    from tdhl.agents.shipped import ROWS

    main_rows = [r.name for r in ROWS if r.group in ("main", "calibration")]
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
                int(np.median(found)) if found else None,
                f"{len(found)}/{len(runs)}",
                int(np.mean(episodes)) if episodes else None,
                round(float(np.mean(wall)), 1) if wall else None,
            ]
        )
    conv_header = [
        "task", "algorithm", "convergence step (median over seeds)", "seeds converged",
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
    for prefix, task in (
        ("fig1", "grasp_place"),
        ("fig2", next((t for t in COMPLEX if t in tasks), None)),
    ):
        if task is None or task not in tasks:
            continue
        kind = "basic" if task == "grasp_place" else "complex"
        figures[f"{prefix}_success_{kind}.png"] = _curve_figure(
            curves, task, "success", f"{'Fig. 1' if prefix == 'fig1' else 'Fig. 2'} analogue: "
            f"{task} training", "training success (100-episode moving average)",
        )  # fmt: skip
        figures[f"{prefix}_reward_{kind}.png"] = _curve_figure(
            curves, task, "reward", f"{task} training: normalised return",
            "episode return, normalised to the task's range (0 lowest, 1 highest row)",
            normalise=True,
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
            header = ["algorithm", "trials", "success %", "95 % CI",
                      "Δ vs TDHL-RL (points)", "Δ 95 % CI", "paper success %"]  # fmt: skip
            full = dict(pools).get("TDHL-RL")
            rows = []
            for n, p in pools:
                delta = None if full is None or n == "TDHL-RL" else success_delta(p, full)
                rows.append(
                    [n, p["n"], round(p["success"], 1), f"{p['ci'][0]:.1f}–{p['ci'][1]:.1f}",
                     None if delta is None else round(delta[0], 1),
                     None if delta is None else f"{delta[1]:.1f}–{delta[2]:.1f}",
                     PAPER[paper_key].get(n, {}).get("success")]
                )  # fmt: skip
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
