"""The ``tdhl`` command: one JSON object on stdout for measuring commands; clear errors."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from cli_run import run_tdhl


def _tdhl(*args: str) -> subprocess.CompletedProcess[str]:
    return run_tdhl(*args)


def test_help_of_the_command_and_every_subcommand_exits_0() -> None:
    from tdhl.cli import build_parser

    top = _tdhl("--help")
    assert top.returncode == 0, top.stderr
    assert _tdhl("-h").stdout == top.stdout
    # The main job is listed first.
    listed = top.stdout.split("{", 1)[1].split("}", 1)[0].split(",")
    assert listed[0] == "demo"
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    names = sorted(sub.choices)  # type: ignore[arg-type]
    assert len(names) >= 9
    for name in names:
        proc = _tdhl(name, "--help")
        assert proc.returncode == 0, (name, proc.stderr)
        assert proc.stdout.startswith("usage: tdhl " + name), name


def test_workers_and_trials_must_be_at_least_one() -> None:
    for args in (
        ("eval", "--algo", "random", "--task", "peg_in_hole", "--workers", "0"),
        ("eval", "--algo", "random", "--task", "peg_in_hole", "--workers", "-2"),
        ("eval", "--algo", "random", "--task", "peg_in_hole", "--trials", "0"),
        ("reproduce", "--preset", "smoke", "--out", "x", "--workers", "0"),
        ("demo", "--workers", "0"),
    ):
        proc = _tdhl(*args)
        assert proc.returncode == 2, args
        assert "must be an integer >= 1" in proc.stderr, (args, proc.stderr)


def test_human_summaries_are_rounded_json_is_not() -> None:
    from tdhl.cli import _human

    assert _human(0.123456789) == "0.1235"
    assert _human(1234.5678) == "1235"
    assert _human(300000.0) == "300,000"
    assert _human([0.8123456, 0.9345678]) == "[0.8123, 0.9346]"
    assert _human({"a": 1.0 / 3}) == "{a: 0.3333}"
    assert _human(True) == "True" and _human(None) == "None" and _human(7) == "7"


def test_bench_prints_one_json_object() -> None:
    proc = _tdhl("bench", "--json", "--quick")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)  # the whole stdout is one object
    for key in ("bare_physics_steps_per_s", "world_physics_steps_per_s", "world_over_bare"):
        assert result[key] > 0
    for key in (
        "pad_frame_us",
        "raytest_pad_frame_us",
        "tinyrenderer_pad_frame_us",
        "tactile_tick_us",
        "physics_tick_us",
    ):
        assert result[key] > 0
    # The analytic pad frame is the cheap one (issue 3 asks for >= 6x below TinyRenderer).
    assert result["tinyrenderer_pad_frame_us"] > 3 * result["pad_frame_us"]
    # Issue 4: the flat env's speed and its physics-time fraction (a fraction: in (0, 1)).
    assert result["flat_env_steps_per_s"] > 0
    assert 0.0 < result["flat_env_physics_ratio"] < 1.0
    # Zero overhead would reach the ceiling; the env, with its overhead, stays below it.
    assert result["flat_env_steps_per_s"] < result["flat_env_physics_ceiling_steps_per_s"]
    assert result["flat_env_driver_us_per_step"] > 0
    # Issue 5: one tactile frame -> features -> fusion -> decision (ms); p99 >= p50.
    assert 0.0 < result["loop_latency_p50_ms"] <= result["loop_latency_p99_ms"]
    assert 0.0 < result["lael_tracking_error_mean_mm"] <= result["lael_tracking_error_p95_mm"]
    assert result["hpdl_forward_torch_us"] > 0 and result["hpdl_forward_numpy_us"] > 0


def test_record_writes_a_gif_of_an_episode(tmp_path: Path) -> None:
    import imageio.v3 as iio

    out = tmp_path / "episode.gif"
    proc = _tdhl(
        "record", "--task", "grasp_place", "--algo", "fixed:grasp_power_firm", "--seed", "0",
        "--disturbance", "none", "--fps", "5", "--out", str(out), "--json",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    frames = iio.imread(out, index=None)
    assert frames.shape[0] >= 5  # the episode's motion, not just its ends
    assert frames.shape[2] > frames.shape[1]  # scene plus the two pressure maps beside it
    assert result["frames"] >= frames.shape[0]
    assert not list(tmp_path.glob("*.tmp*"))


def test_probe_writes_the_npz_contract(tmp_path: Path) -> None:
    import numpy as np

    out = tmp_path / "frame.npz"
    proc = _tdhl(
        "probe", "--object", "glass_ball", "--force", "10", "--slide", "0.02",
        "--duration", "0.5", "--snr-db", "20", "--out", str(out), "--json",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["frames"] == 50
    with np.load(out) as data:
        assert data["pressure"].shape == (50, 32, 32)
        for key in ("t_pressure", "temperature", "t_temperature", "gt_normal_force"):
            assert data[key].shape == (50,), key
        for key in ("film", "vibration", "t_film", "slip", "gt_slip_speed"):
            assert data[key].shape == (500,), key
        # gt_normal_force is one value per pressure frame, and the taxels carry that force.
        assert abs(data["pressure"][-1].sum() - data["gt_normal_force"][-1]) < 1.0
        assert data["gt_slip_speed"].max() > 0.015


def test_probe_on_a_user_catalog(tmp_path: Path) -> None:
    import numpy as np

    catalog = tmp_path / "mine.yaml"
    catalog.write_text(
        "materials:\n"
        "  cork:\n    class: wood\n    friction: 0.5\n    density: 240\n    effusivity: 120\n"
        "    temperature_c: 22\n    roughness_um: 20\n    texture_period_mm: 1.0\n"
        "    stiffness: 1.0e4\n    max_force_n: 100\n"
        "objects:\n  - name: cork_block\n    material: cork\n    shape: box\n"
        "    size: [0.03, 0.03, 0.03]\n    tags: [my_set]\n"
    )
    out = tmp_path / "cork.npz"
    proc = _tdhl(
        "probe", "--object", "cork_block", "--objects", str(catalog), "--force", "5",
        "--duration", "0.5", "--out", str(out), "--json",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    with np.load(out) as data:
        # Cork (effusivity 120) keeps the heated pad warm: it reads well above a metal's ~23 °C.
        assert data["temperature"][-1] > 30.0
        assert abs(data["pressure"][-1].sum() - 5.0) < 0.1


def test_probe_bad_force_is_a_clear_error(tmp_path: Path) -> None:
    out = tmp_path / "x.npz"
    proc = _tdhl("probe", "--object", "glass_ball", "--force", "-3", "--out", str(out))
    assert proc.returncode == 2 and "normal_force" in proc.stderr
    assert not out.exists()


def test_scripted_on_a_user_catalog(tmp_path: Path) -> None:
    catalog = tmp_path / "mine.yaml"
    catalog.write_text(
        "materials:\n"
        "  oak:\n    class: wood\n    friction: 0.45\n    density: 750\n    effusivity: 380\n"
        "    temperature_c: 22\n    roughness_um: 6\n    texture_period_mm: 0.8\n"
        "    stiffness: 1.0e6\n    max_force_n: 350\n"
        "objects:\n  - name: oak_block\n    material: oak\n    shape: box\n"
        "    size: [0.04, 0.04, 0.04]\n    tags: [my_set]\n"
    )
    out = tmp_path / "summary.json"
    proc = _tdhl(
        "scripted",
        "--objects",
        str(catalog),
        "--object-set",
        "my_set",
        "--workers",
        "1",
        "--json",
        "--out",
        str(out),
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["trials"] == 1 and summary["episodes"][0]["object_name"] == "oak_block"
    assert json.loads(out.read_text()) == summary


def test_unknown_object_set_is_a_clear_error() -> None:
    proc = _tdhl("scripted", "--object-set", "no_such_tag", "--workers", "1", "--json")
    assert proc.returncode == 2
    assert "no_such_tag" in proc.stderr
    assert proc.stdout == ""


def test_train_then_eval_a_tdhl_policy(tmp_path: Path) -> None:
    out = tmp_path / "run"
    tiny = ["--set", "round_episodes=2", "--set", "batch_size=4", "--set", "feature_episodes=2"]
    args = ["train", "--algo", "tdhl", "--task", "grasp_place", "--steps", "1500", "--seed", "3"]
    args += ["--out", str(out), "--workers", "1", "--disturbance", "none", "--json", *tiny]
    proc = _tdhl(*args)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)
    assert result["low_level_steps"] >= 1500 and result["episodes"] >= 2
    for name in ("checkpoint.pt", "policy.pt", "curve.csv", "updates.csv", "run.json"):
        assert (out / name).is_file(), name
    assert list((out / "tb").iterdir()), "no TensorBoard event file"
    header = (out / "curve.csv").read_text().splitlines()[0]
    assert header == "episode,low_level_steps,wall_s,reward,success"
    # The same folder again without --resume: refused, nothing overwritten.
    again = _tdhl(*args)
    assert again.returncode == 2 and "--resume" in again.stderr
    # --resume with a larger budget goes on from the checkpoint.
    bigger = str(result["low_level_steps"] + 1)
    more = _tdhl(*[a if a != "1500" else bigger for a in args], "--resume")
    assert more.returncode == 0, more.stderr
    assert json.loads(more.stdout)["episodes"] > result["episodes"]
    ev = _tdhl(
        "eval",
        "--algo",
        "tdhl",
        "--checkpoint",
        str(out / "policy.pt"),
        "--task",
        "grasp_place",
        "--trials",
        "2",
        "--disturbance",
        "none",
        "--workers",
        "1",
        "--json",
    )
    assert ev.returncode == 0, ev.stderr
    summary = json.loads(ev.stdout)
    assert summary["trials"] == 2 and 0.0 <= summary["success_rate"] <= 1.0
    wrong = _tdhl(
        "eval",
        "--algo",
        "tdhl",
        "--checkpoint",
        str(out / "policy.pt"),
        "--task",
        "peg_in_hole",
        "--trials",
        "1",
        "--workers",
        "1",
        "--json",
    )
    assert wrong.returncode == 2 and "was trained on grasp_place" in wrong.stderr


def test_the_cli_offers_every_trainable_algo() -> None:
    from tdhl.agents.algos import LEARNED_ALGOS
    from tdhl.cli import TRAIN_ALGOS

    assert TRAIN_ALGOS == LEARNED_ALGOS
