"""``tdhl train`` stopped by SIGINT (Ctrl-C reaches the whole process group) or SIGTERM: every
process ends within seconds, the exit status says which signal, a loadable checkpoint is kept
and one line says what was kept and how to resume."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import torch

import tdhl.experiments.train as train_mod
from tdhl.agents.sb3 import FlatBaselineAgent
from tdhl.agents.tdhl import TDHLAgent
from tdhl.experiments.train import TrainConfig, train
from tdhl.util import Interrupted, Terminated

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc")

TINY_TDHL = ["--set", "round_episodes=2", "--set", "batch_size=4", "--set", "feature_episodes=2"]
TINY_DQN = ["--set", "learning_starts=20", "--set", "batch_size=8", "--set", "buffer_size=500"]
KEPT = re.compile(r"kept (\S+) \(([\d,]+) of ([\d,]+) ticks, ([\d,]+) episodes?\); resume: (.*)$")


def _group(pgid: int) -> list[int]:
    """Live (not zombie) processes of process group ``pgid``."""
    out = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if int(fields[2]) == pgid and fields[0] != "Z":
            out.append(int(entry))
    return out


def _interrupt(
    args: list[str], ckpt: Path, signals: list[int], settle_s: float
) -> tuple[subprocess.CompletedProcess[str], float]:
    """Start ``tdhl train ARGS`` in its own process group, wait for its checkpoint (then
    ``settle_s`` more, so that workers run), send ``signals`` to the whole group and return the
    finished process and the seconds until every process of the group had ended."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "tdhl.cli", "train", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=env,
    )
    pgid = proc.pid
    try:
        deadline = time.monotonic() + 60
        while not ckpt.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.1)
        assert ckpt.exists(), f"no checkpoint in time; stderr: {proc.stderr and proc.stderr.read()}"
        time.sleep(settle_s)
        assert proc.poll() is None, "the run ended before it was interrupted"
        t0 = time.monotonic()
        for sig in signals:
            os.killpg(pgid, sig)
            time.sleep(0.2)
        stdout, stderr = proc.communicate(timeout=10)
        while _group(pgid) and time.monotonic() - t0 < 10:
            time.sleep(0.05)
        took = time.monotonic() - t0
        assert not _group(pgid), f"processes left in the group: {_group(pgid)}"
        return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr), took
    finally:
        if _group(pgid):
            os.killpg(pgid, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def _kept_line(proc: subprocess.CompletedProcess[str], status: int) -> re.Match[str]:
    assert proc.returncode == status, proc.stderr
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    name = "SIGINT" if status == 130 else "SIGTERM"
    assert f"stopped by {name}" in lines[0], lines[0]
    match = KEPT.search(lines[0])
    assert match, lines[0]
    return match


@pytest.mark.parametrize(
    ("sig", "status"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"]
)
def test_tdhl_train_with_two_workers_stops_at_once(sig: int, status: int, tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["--algo", "tdhl", "--task", "grasp_place", "--steps", "300000", "--workers", "2"]
    args += ["--out", str(out), "--disturbance", "none", "--quiet", *TINY_TDHL]
    proc, took = _interrupt(args, out / "checkpoint.pt", [sig], settle_s=3.0)
    assert took < 10, f"the stop took {took:.1f} s"
    kept = _kept_line(proc, status)
    assert kept[1] == str(out / "checkpoint.pt") and kept[3] == "300,000"
    assert kept[5].startswith("tdhl train --algo tdhl") and kept[5].endswith("--resume")
    assert "round_episodes=2" in kept[5]
    agent = TDHLAgent.load(out / "checkpoint.pt")
    assert agent.progress.low_level_steps == int(kept[2].replace(",", ""))
    assert agent.progress.episodes == int(kept[4].replace(",", ""))
    assert agent.config.round_episodes == 2 and (out / "policy.pt").is_file()
    assert not list(out.glob(".*.tmp"))


def test_flat_train_saves_on_the_way_out(tmp_path: Path) -> None:
    """Ctrl-C: the learner stops at the next control tick and saves everything."""
    out = tmp_path / "run"
    args = ["--algo", "dqn", "--task", "grasp_place", "--steps", "300000"]
    args += ["--out", str(out), "--disturbance", "none", "--quiet", *TINY_DQN]
    proc, took = _interrupt(args, out / "checkpoint.zip", [signal.SIGINT], settle_s=2.0)
    assert took < 10, f"the stop took {took:.1f} s"
    kept = _kept_line(proc, 130)
    assert kept[1] == str(out / "checkpoint.zip") and kept[5].endswith("--resume")
    for name in ("checkpoint.zip", "policy.zip", "curve.csv", "run.json"):
        assert (out / name).is_file(), name
    meta = FlatBaselineAgent.read_meta(out / "checkpoint.zip")
    assert meta["algo"] == "dqn" and meta["task"] == "grasp_place"
    assert '"interrupted": "SIGINT"' in (out / "run.json").read_text()
    ticks = int(kept[2].replace(",", ""))
    assert ticks > 0, "the ticks trained so far are saved, not only the first checkpoint"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    more = subprocess.run(
        [sys.executable, "-m", "tdhl.cli", "train", *args, "--resume", "--steps", str(ticks + 50)],
        capture_output=True, text=True, timeout=120, check=False, env=env,
    )  # fmt: skip
    assert more.returncode == 0, more.stderr
    assert FlatBaselineAgent.read_meta(out / "checkpoint.zip")["algo"] == "dqn"
    assert '"interrupted"' not in (out / "run.json").read_text()


@pytest.fixture
def cli_handlers() -> Iterator[None]:
    """The CLI's signal handlers in this (main) test thread, restored afterwards."""
    from tdhl.util import install_interrupt_handlers

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    install_interrupt_handlers()
    try:
        yield
    finally:
        for sig, handler in saved.items():
            signal.signal(sig, handler)


def _signal_soon(sig: int, after_s: float) -> threading.Timer:
    timer = threading.Timer(after_s, os.kill, (os.getpid(), sig))
    timer.started_at = time.monotonic()  # type: ignore[attr-defined]
    timer.start()
    return timer


def test_a_flat_stop_that_cannot_wait_keeps_the_last_checkpoint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, cli_handlers: None
) -> None:
    """A learner that does not reach its next tick (a long update) is stopped after the grace
    time anyway; the checkpoint of the start is kept and named."""

    timers = []

    def stuck(self: FlatBaselineAgent, total_steps: int, callback: object = None) -> object:
        timers.append(_signal_soon(signal.SIGTERM, 0.1))  # arrives while "learning"
        timers[-1].join()
        time.sleep(30)
        return self

    monkeypatch.setattr(FlatBaselineAgent, "learn", stuck)
    monkeypatch.setattr(train_mod, "FLAT_STOP_GRACE_S", 0.5)
    out = tmp_path / "run"
    config = TrainConfig(
        "dqn", "grasp_place", str(out), steps=1000, disturbance="none", show_progress=False,
        agent={"learning_starts": 20, "batch_size": 8, "buffer_size": 500}, timeout_s=1.0,
    )  # fmt: skip
    with pytest.raises(Interrupted) as info:
        train(config)
    assert timers and time.monotonic() - timers[0].started_at < 3  # type: ignore[attr-defined]
    assert info.value.signum == signal.SIGTERM
    assert KEPT.search(info.value.kept)[2] == "0"  # type: ignore[index]
    assert FlatBaselineAgent.read_meta(out / "checkpoint.zip")["algo"] == "dqn"
    assert '"interrupted": "SIGTERM"' in (out / "run.json").read_text()


def test_a_stop_request_defers_one_signal_and_yields_to_a_second(cli_handlers: None) -> None:
    from tdhl.experiments.train import _StopRequest

    with _StopRequest(grace_s=60) as stop:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        assert stop.signum == signal.SIGINT  # recorded, not raised
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    with pytest.raises(Terminated), _StopRequest(grace_s=0.2):  # no second signal: the timer
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # an ignored signal stays ignored
    with _StopRequest(grace_s=0.1) as stop:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.3)
    assert stop.signum is None


def test_flat_checkpoints_do_not_change_what_is_learned(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def run(folder: str) -> dict[str, torch.Tensor]:
        config = TrainConfig(
            "dqn", "grasp_place", str(tmp_path / folder), steps=300, disturbance="none",
            agent={"learning_starts": 20, "batch_size": 8, "buffer_size": 500},
            show_progress=False, timeout_s=1.0,
        )  # fmt: skip
        train(config)
        import gymnasium as gym

        env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none", timeout_s=1.0)
        try:
            agent = FlatBaselineAgent.load(tmp_path / folder / "checkpoint.zip", env)
            return {k: v.clone() for k, v in agent.model.policy.state_dict().items()}
        finally:
            env.close()

    saves = [0, 0]
    real_save = FlatBaselineAgent.save

    def counting_save(self: FlatBaselineAgent, path: str | os.PathLike[str]) -> Path:
        saves[-1 if len(done) else 0] += 1
        return real_save(self, path)

    done: list[str] = []
    monkeypatch.setattr(FlatBaselineAgent, "save", counting_save)
    monkeypatch.setattr(train_mod, "FLAT_SAVE_EVERY", 25)  # a save every 25 ticks
    often = run("often")
    done.append("often")
    monkeypatch.setattr(train_mod, "FLAT_SAVE_EVERY", 10**9)
    monkeypatch.setattr(train_mod, "FLAT_SAVE_EVERY_S", 1e9)
    once = run("once")
    assert saves[0] >= 2 * (300 // 25), "the frequent run did not save often"
    assert saves[1] == 2 * 2, "the other run saved more than at its start and end"
    assert often.keys() == once.keys() and all(torch.equal(often[k], once[k]) for k in often)
