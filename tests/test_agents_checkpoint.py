"""Checkpoint files: unusable ones are one clear error, loading never unpickles arbitrary objects,
flat resume keeps its provenance, temp litter and a full disk are handled, shipped defaults."""

from __future__ import annotations

import base64
import errno
import io
import json
import os
import pickle
import subprocess
import sys
import zipfile
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest
import torch

import tdhl  # noqa: F401
from cli_run import run_tdhl
from tdhl.agents.checkpoint import CheckpointError, StorageFullError
from tdhl.agents.registry import resolve_checkpoint, shipped_policy
from tdhl.agents.sb3 import FLAT_BASELINES, FlatBaselineAgent, compact_flat_policy
from tdhl.agents.tdhl import TDHLAgent
from tdhl.experiments.reproduce import policies_dir
from tdhl.experiments.train import TrainConfig, clean_temp_files, train
from tdhl.util import atomic_write_bytes, is_disk_full

SHIPPED_PT = policies_dir() / "tdhl_grasp_place.pt"
SHIPPED_ZIP = policies_dir() / "quick" / "dqn_grasp_place.zip"
TINY_DQN = {"learning_starts": 20, "batch_size": 8, "buffer_size": 500}


def _tdhl(*args: str, **kw: Any) -> subprocess.CompletedProcess[str]:
    return run_tdhl(*args, timeout_s=120, **kw)


def _bad_file(tmp_path: Path, kind: str, suffix: str) -> Path:
    src = (SHIPPED_PT if suffix == ".pt" else SHIPPED_ZIP).read_bytes()
    data = {
        "random": os.urandom(4096),
        "empty": b"",
        "truncated": src[: len(src) // 2],
    }[kind]
    path = tmp_path / f"{kind}{suffix}"
    path.write_bytes(data)
    return path


def _assert_one_clear_line(proc: subprocess.CompletedProcess[str], *needles: str) -> str:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert "Traceback" not in proc.stderr and "weights_only" not in proc.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("kind", ["random", "empty", "truncated"])
@pytest.mark.parametrize(("algo", "suffix"), [("tdhl", ".pt"), ("dqn", ".zip")])
def test_a_bad_checkpoint_is_one_line_and_status_2(
    kind: str, algo: str, suffix: str, tmp_path: Path
) -> None:
    bad = _bad_file(tmp_path, kind, suffix)
    proc = _tdhl(
        "eval", "--algo", algo, "--task", "grasp_place", "--checkpoint", str(bad),
        "--trials", "1", "--workers", "1", "--disturbance", "none",
    )  # fmt: skip
    why = {"random": "unrecognised content", "empty": "empty", "truncated": "truncated"}[kind]
    _assert_one_clear_line(proc, str(bad), why)


@pytest.mark.parametrize(("algo", "name"), [("tdhl", "checkpoint.pt"), ("dqn", "checkpoint.zip")])
def test_resuming_from_a_bad_checkpoint_is_one_line_and_status_2(
    algo: str, name: str, tmp_path: Path
) -> None:
    (tmp_path / name).write_bytes(os.urandom(2048))
    proc = _tdhl(
        "train", "--algo", algo, "--task", "grasp_place", "--out", str(tmp_path), "--resume",
        "--steps", "100", "--workers", "1", "--disturbance", "none", "--quiet",
    )  # fmt: skip
    _assert_one_clear_line(proc, str(tmp_path / name), "not a")


def _expect_clear(fn: object, path: Path, *args: object) -> CheckpointError:
    with pytest.raises(CheckpointError) as info:
        fn(path, *args)  # type: ignore[operator]
    exc = info.value
    msg = str(exc)
    assert str(path) in msg and "\n" not in msg and "weights_only" not in msg, msg
    chained = exc.__cause__ is not None or (exc.__context__ and not exc.__suppress_context__)
    assert not chained, "a chained traceback: raise ... from None"
    return exc


class _Boom:
    """Unpickling this runs a command: what a loader must never do."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str]]:
        return (os.system, (f"touch {self.marker}",))


def test_every_tdhl_loader_refuses_foreign_files_clearly(tmp_path: Path) -> None:
    foreign = {}
    for name, obj in {
        "tensor.pt": torch.zeros(3),
        "dict.pt": {"weights": torch.ones(2)},
        "other_algo.pt": {"algo": "ppo", "format": 1},
        "old_format.pt": {"algo": "tdhl", "format": 99},
        "no_net.pt": {"algo": "tdhl", "format": 1, "config": {}, "seed": 0},
    }.items():
        torch.save(obj, tmp_path / name)
        foreign[name] = tmp_path / name
    marker = tmp_path / "pwned"
    torch.save({"algo": "tdhl", "boom": _Boom(marker)}, tmp_path / "objects.pt")
    foreign["objects.pt"] = tmp_path / "objects.pt"
    foreign["a_dir"] = tmp_path
    broken = torch.load(SHIPPED_PT, weights_only=True)
    broken["meta"] = "{not json"
    torch.save(broken, tmp_path / "bad_meta.pt")
    foreign["bad_meta.pt"] = tmp_path / "bad_meta.pt"
    other_net = torch.load(SHIPPED_PT, weights_only=True)
    other_net["net"] = {"fc.weight": torch.zeros(2, 2)}
    torch.save(other_net, tmp_path / "other_net.pt")
    foreign["other_net.pt"] = tmp_path / "other_net.pt"
    for name, path in foreign.items():
        if name not in ("bad_meta.pt", "other_net.pt"):  # those have a valid config
            _expect_clear(TDHLAgent.peek_config, path)
        _expect_clear(TDHLAgent.load, path)
        if name not in ("bad_meta.pt", "other_net.pt"):  # compact copies meta and weights as-is
            _expect_clear(TDHLAgent.compact, path, tmp_path / "out.pt")
    objects = _expect_clear(TDHLAgent.load, foreign["objects.pt"])
    assert "objects other than tensors" in str(objects)
    assert not marker.exists()
    with pytest.raises(FileNotFoundError, match="no TDHL-RL checkpoint at"):
        TDHLAgent.load(tmp_path / "missing.pt")


@pytest.fixture(scope="module")
def flat_checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, object]]:
    """A full (resumable) DQN checkpoint of an untrained agent, and its env."""
    cfg = replace(FLAT_BASELINES["dqn"], **TINY_DQN)
    env = gym.make("tdhl/GraspPlaceFlat-v0", disturbance="none", timeout_s=1.0)
    path = tmp_path_factory.mktemp("flat") / "checkpoint.zip"
    agent = FlatBaselineAgent("dqn", env, cfg, seed=0).learn(40)
    agent.save(path)
    yield path, env
    env.close()


def _rezip(src: Path, dest: Path, **replace_entries: bytes) -> Path:
    with zipfile.ZipFile(src) as zf:
        entries = {n: zf.read(n) for n in zf.namelist()}
    entries.update(replace_entries)
    with zipfile.ZipFile(dest, "w") as zf:
        for name, blob in entries.items():
            if blob != b"<drop>":
                zf.writestr(name, blob)
    return dest


def test_every_flat_loader_refuses_foreign_files_clearly(
    flat_checkpoint: tuple[Path, object], tmp_path: Path
) -> None:
    path, env = flat_checkpoint
    marker = tmp_path / "pwned"
    bomb = _Boom(marker)
    with zipfile.ZipFile(path) as zf:
        model_zip = zf.read("model.zip")
    foreign = {
        "a_dir": tmp_path,
        "not_ours.zip": _rezip(path, tmp_path / "n.zip", **{"tdhl.pkl": b"<drop>"}),
        "bare_sb3.zip": tmp_path / "bare.zip",
        "pickle_bomb.zip": _rezip(path, tmp_path / "p.zip", **{"tdhl.pkl": pickle.dumps(bomb)}),
        "junk_meta.zip": _rezip(path, tmp_path / "j.zip", **{"tdhl.pkl": b"\x80\x04junk" * 9}),
        "bad_model.zip": _rezip(path, tmp_path / "m.zip", **{"model.zip": model_zip[:1000]}),
        "torch_file.zip": tmp_path / "t.zip",
    }  # fmt: skip
    (tmp_path / "bare.zip").write_bytes(model_zip)  # SB3's own model file, not a tdhl checkpoint
    torch.save({"a": torch.zeros(1)}, tmp_path / "t.zip")
    for name, bad in foreign.items():
        if name != "bad_model.zip":  # its metadata is fine: only loading reads the model
            _expect_clear(FlatBaselineAgent.read_meta, bad)
        _expect_clear(FlatBaselineAgent.load, bad, env)
        _expect_clear(compact_flat_policy, bad, tmp_path / "out.zip")
    bare = _expect_clear(FlatBaselineAgent.read_meta, foreign["bare_sb3.zip"])
    assert "bare stable-baselines3 model" in str(bare)
    assert not marker.exists()


def test_the_flat_loader_never_unpickles_what_sb3_would(
    flat_checkpoint: tuple[Path, object], tmp_path: Path
) -> None:
    """SB3's own loader cloudpickles entries of the model's ``data``; ours reads only counters
    and ``weights_only`` tensors, and still restores exactly what SB3's loader restores."""
    from stable_baselines3 import DQN

    path, env = flat_checkpoint
    marker = tmp_path / "pwned"
    with zipfile.ZipFile(path) as zf:
        model_zip = zf.read("model.zip")
    with zipfile.ZipFile(io.BytesIO(model_zip)) as zf:
        inner = {n: zf.read(n) for n in zf.namelist()}
    reference = DQN.load(io.BytesIO(model_zip), device="cpu")  # our own file: trusted here
    data = json.loads(inner["data"])
    bomb = base64.b64encode(pickle.dumps(_Boom(marker))).decode()
    data["policy_class"] = {":type:": "<class 'type'>", ":serialized:": bomb}
    inner["data"] = json.dumps(data).encode()
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, blob in inner.items():
            zf.writestr(name, blob)
    evil = _rezip(path, tmp_path / "evil.zip", **{"model.zip": buf.getvalue()})
    loaded = FlatBaselineAgent.load(evil, env)  # type: ignore[arg-type]
    assert not marker.exists()
    for key in ("num_timesteps", "_n_updates", "_n_calls", "_episode_num"):
        assert getattr(loaded.model, key) == getattr(reference, key), key
    assert loaded.ticks >= 40  # control ticks (SB3 counts decisions of 5 ticks)
    ours, theirs = loaded.model.policy.state_dict(), reference.policy.state_dict()
    assert ours.keys() == theirs.keys() and all(torch.equal(ours[k], theirs[k]) for k in ours)


def _flat_run(out: Path, steps: int = 60, **kw: object) -> TrainConfig:
    fields = {"algo": "dqn", "task": "grasp_place", "out": str(out), "steps": steps}
    fields.update(disturbance="none", agent=dict(TINY_DQN), show_progress=False, timeout_s=1.0)
    fields.update(kw)
    return TrainConfig(**fields)  # type: ignore[arg-type]


def test_flat_resume_refuses_another_seed_set_task_or_algo_and_cleans_litter(
    tmp_path: Path,
) -> None:
    out = tmp_path / "run"
    train(_flat_run(out))
    ckpt = out / "checkpoint.zip"
    before = ckpt.read_bytes()
    refused = {
        "seed 0; this command asks for seed 3": _flat_run(out, 80, seed=3, resume=True),
        "lr 0.001; this command asks for lr 0.0003": _flat_run(
            out, 80, resume=True, agent={**TINY_DQN, "lr": 3e-4}
        ),
        "task 'grasp_place'; this command asks for task 'peg_in_hole'": _flat_run(
            out, 80, task="peg_in_hole", resume=True
        ),
        "algo 'dqn'; this command asks for algo 'single_modal'": _flat_run(
            out, 80, algo="single_modal", resume=True
        ),
    }
    for needle, config in refused.items():
        with pytest.raises(ValueError, match="--resume: ") as info:
            train(config)
        assert needle in str(info.value) and str(ckpt) in str(info.value)
    assert ckpt.read_bytes() == before, "a refused resume must not touch the checkpoint"
    litter = [out / ".checkpoint.zip.k2j3h4g5.tmp", out / ".curve.csv.a_b1c2d3.tmp"]
    keep = [out / ".notes.tmp", out / "checkpoint.zip.tmp", out / ".x.abc.tmp"]
    keep.append(out / "tb" / ".f.abcdefgh.tmp")  # only the run folder itself is cleaned
    for p in [*litter, *keep]:
        p.write_bytes(b"partial")
    summary = train(_flat_run(out, 80, resume=True))
    assert summary["progress"]["low_level_steps"] >= 80
    assert not any(p.exists() for p in litter) and all(p.exists() for p in keep)
    assert clean_temp_files(out) == [] and clean_temp_files(tmp_path / "nowhere") == []


def _fsync_fails_after(n: int) -> str:
    return (
        "import errno, os, sys\n"
        "calls = [0]\n"
        "real = os.fsync\n"
        "def fsync(fd):\n"
        "    calls[0] += 1\n"
        f"    if calls[0] > {n}:\n"
        "        raise OSError(errno.ENOSPC, 'No space left on device')\n"
        "    return real(fd)\n"
        "os.fsync = fsync\n"
        "from tdhl.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )


def test_a_full_disk_is_one_clear_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "checkpoint.pt"
    target.write_bytes(b"previous")
    real = os.fsync

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    with monkeypatch.context() as m:
        m.setattr(os, "fsync", full)
        with pytest.raises(OSError) as info:
            atomic_write_bytes(target, b"new")
        assert is_disk_full(info.value) and info.value.filename == str(target)
        assert "disk is full" in str(info.value) and "intact" in str(info.value)
        assert info.value.__cause__ is None and info.value.__suppress_context__
        assert target.read_bytes() == b"previous" and os.listdir(tmp_path) == [target.name]
        # train: the initial save (3 files) works, a later one finds the disk full
        calls = [0]

        def fsync_then_full(fd: int) -> None:
            calls[0] += 1
            if calls[0] > 3:
                raise OSError(errno.ENOSPC, "No space left on device")
            real(fd)

        m.setattr(os, "fsync", fsync_then_full)
        with pytest.raises(StorageFullError) as full_info:
            train(_flat_run(tmp_path / "run"))
    msg = str(full_info.value)
    assert is_disk_full(full_info.value) and "disk is full" in msg
    assert "previous checkpoint" in msg and "intact" in msg and "--resume" in msg
    assert FlatBaselineAgent.read_meta(tmp_path / "run" / "checkpoint.zip")["algo"] == "dqn"
    assert not list((tmp_path / "run").glob(".*.tmp"))
    # the command: status 2 and one line
    args = ["train", "--algo", "dqn", "--task", "grasp_place", "--steps", "60", "--quiet"]
    args += ["--out", str(tmp_path / "cli"), "--disturbance", "none"]
    args += [f"--set={k}={v}" for k, v in TINY_DQN.items()]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", _fsync_fails_after(3), *args],
        capture_output=True, text=True, timeout=120, check=False, env=env,
    )  # fmt: skip
    _assert_one_clear_line(proc, "disk is full", str(tmp_path / "cli"))


def test_learned_algos_default_to_the_shipped_policy(tmp_path: Path) -> None:
    from tdhl.experiments.evaluate import EvalConfig, evaluate

    assert resolve_checkpoint("dqn", "grasp_place", None) == str(SHIPPED_ZIP)
    assert resolve_checkpoint("tdhl", "grasp_place", None) == str(SHIPPED_PT)
    hlrl = Path(str(resolve_checkpoint("hlrl", "peg_in_hole", None)))
    assert hlrl.name == "traditional-hl-rl_peg_in_hole.pt"
    assert resolve_checkpoint("oracle", "grasp_place", None) is None
    config = EvalConfig("dqn", "grasp_place", trials=1, disturbance="none", timeout_s=0.5)
    assert evaluate(config, workers=1)["checkpoint"] == str(SHIPPED_ZIP)
    with pytest.raises(FileNotFoundError) as info:
        shipped_policy("dqn", "no_such_task")
    msg = str(info.value)
    assert "--checkpoint DIR/policy.zip" in msg and "policy.pt" not in msg
    assert "tdhl train --algo dqn --task no_such_task --out DIR" in msg
    with pytest.raises(FileNotFoundError, match=r"DIR/policy\.pt"):
        shipped_policy("hlrl", "no_such_task")
