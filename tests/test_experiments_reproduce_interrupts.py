"""One Ctrl-C or SIGTERM stops the long commands within seconds, keeps finished work and says so;
cached cells know what they cached; the main job shows progress at once."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tdhl.experiments import reproduce as rp


def _start(args: list[str], **kw: object) -> subprocess.Popen[str]:
    """``tdhl ARGS`` in its own process group (as a shell's foreground job is)."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(  # type: ignore[call-overload, no-any-return]
        [sys.executable, "-m", "tdhl.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        env=env,
        **kw,
    )


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _stop_group(proc: subprocess.Popen[str], sig: int, to_group: bool = True) -> tuple[int, float]:
    """Send ``sig``; return the exit status and the seconds until every process of the group
    was gone."""
    t0 = time.monotonic()
    if to_group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    try:
        rc = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:  # say where it is stuck: every thread's stack
        os.kill(proc.pid, signal.SIGUSR1)
        time.sleep(2.0)
        os.killpg(proc.pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=30)
        raise AssertionError(
            f"still running 30 s after the signal; stderr:\n{err[-8000:]}"
        ) from None
    while _group_alive(proc.pid) and time.monotonic() - t0 < 30:
        time.sleep(0.05)
    return rc, time.monotonic() - t0


def _wait_for(pred: object, timeout_s: float, proc: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():  # type: ignore[operator]
            return
        assert proc.poll() is None, proc.communicate()[1][-3000:]
        time.sleep(0.2)
    raise AssertionError("timed out waiting")


@pytest.mark.parametrize(
    ("sig", "to_group"),
    [(signal.SIGINT, True), (signal.SIGTERM, False), (signal.SIGTERM, True)],
    ids=["ctrl-c", "kill-pid", "kill-group"],
)
def test_an_interrupted_reproduce_stops_at_once_and_keeps_its_finished_cells(
    tmp_path: Path, sig: int, to_group: bool
) -> None:
    out = tmp_path / "smoke"
    proc = _start(["reproduce", "--preset", "smoke", "--workers", "2", "--out", str(out)])
    try:
        _wait_for(lambda: len(list(out.glob("cells/*/result.json"))) >= 1, 600, proc)
        # Ctrl-C: SIGINT to the whole group; `kill PID`: SIGTERM to the parent alone; a
        # container or batch system stopping the job: SIGTERM to the whole group.
        rc, gone_s = _stop_group(proc, sig, to_group=to_group)
    finally:
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    stderr = proc.stderr.read() if proc.stderr else ""
    assert rc == 128 + sig, stderr[-2000:]
    assert gone_s < 10.0, f"processes still running {gone_s:.1f} s after the signal"
    assert "Traceback" not in stderr, stderr[-3000:]
    last = stderr.strip().splitlines()[-1]
    assert "kept" in last and "run the same command again" in last, last
    kept = list(out.glob("cells/*/result.json"))
    assert kept
    for path in kept:
        json.loads(path.read_text())  # whole


def test_the_main_job_shows_progress_with_an_eta_at_once(tmp_path: Path) -> None:
    proc = _start(["demo", "--out", str(tmp_path / "demo"), "--workers", "2"], bufsize=1)
    lines: list[tuple[float, str]] = []
    t0 = time.monotonic()
    try:
        assert proc.stderr is not None
        # Until a line gives an ETA in time units (after the first finished trial).
        while time.monotonic() - t0 < 180:
            line = proc.stderr.readline()
            if not line:
                break
            lines.append((time.monotonic() - t0, line.strip()))
            if re.search(r"ETA \d", line):
                break
        rc, gone_s = _stop_group(proc, signal.SIGINT)
    finally:
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    assert lines, "no progress line"
    # By content, not position: a worker's warning may come between the progress lines.
    plan = next((t for t, text in lines if "cells to run" in text), None)
    assert plan is not None and plan < 15.0, lines
    assert any("ETA" in text and "trials" in text for _, text in lines), lines
    assert re.search(r"ETA \d+(s|m\d\ds|h\d\dm)", lines[-1][1]), lines
    assert rc == 130 and gone_s < 10.0, (rc, gone_s, lines)


def test_a_cell_key_covers_the_code_version_and_the_policy_it_reads(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    demo = rp.plan(rp.PRESETS["demo"])
    cell = next(c for c in demo.evals if c.checkpoint is not None)
    train = rp.plan(rp.PRESETS["smoke"]).train[0]
    before = (cell.key, train.key)
    # A changed policy file: a new key for the cell that reads it (only).
    original = rp.policies_dir
    shipped = tmp_path / "policies"
    shutil.copytree(original(), shipped)
    monkeypatch.setattr(rp, "policies_dir", lambda: shipped)
    assert (cell.key, train.key) == before  # the same bytes: the same key
    (shipped / cell.checkpoint).write_bytes(os.urandom(256))  # type: ignore[operator]
    assert cell.key != before[0] and train.key == before[1]
    monkeypatch.setattr(rp, "policies_dir", original)
    assert cell.key == before[0]
    # A changed code version: every key changes.
    monkeypatch.setattr(rp, "code_version", lambda: "0123456789abcdef")
    assert cell.key != before[0] and train.key != before[1]


def test_a_replaced_policy_is_never_served_from_an_old_cell(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dataclasses import replace

    shipped = tmp_path / "policies"
    (shipped / "quick").mkdir(parents=True)
    src = rp.policies_dir() / "quick" / "tdhl-rl_peg_in_hole.pt"
    shutil.copyfile(src, shipped / "quick" / src.name)
    monkeypatch.setattr(rp, "policies_dir", lambda: shipped)
    demo = replace(
        rp.PRESETS["demo"], tasks=("peg_in_hole",), rows=("TDHL-RL",), trials=1, stress_trials=0
    )
    out = tmp_path / "demo"
    first = rp.run_preset(demo, str(out), workers=1, progress=False)
    assert first["reused_cells"] == 0 and len(first["eval"]) == 1
    again = rp.run_preset(demo, str(out), workers=1, progress=False)
    assert again["reused_cells"] == 1
    (shipped / "quick" / src.name).write_bytes(os.urandom(4096))  # a broken policy
    with pytest.raises(ValueError, match=src.name):
        rp.run_preset(demo, str(out), workers=1, progress=False)
    report = (out / "report.md").read_text()
    assert "reused" in report


def test_an_interrupted_eval_stops_its_workers_at_once(tmp_path: Path) -> None:
    out = tmp_path / "eval.json"
    args = ["eval", "--algo", "scripted", "--task", "grasp_place", "--trials", "40"]
    proc = _start([*args, "--workers", "2", "--out", str(out)], bufsize=1)
    try:
        assert proc.stderr is not None
        first = proc.stderr.readline()  # the progress bar's first line: the workers are up
        assert "trials" in first, first
        time.sleep(3.0)  # mid-trial
        rc, gone_s = _stop_group(proc, signal.SIGINT)
    finally:
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
    stderr = proc.stderr.read() if proc.stderr else ""
    assert rc == 130 and gone_s < 10.0, stderr[-2000:]
    assert "Traceback" not in stderr and "nothing was written" in stderr, stderr[-2000:]
    assert not out.exists()


def test_a_stopped_workers_broken_fd_handover_prints_nothing(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from tdhl import util

    monkeypatch.setattr(sys, "excepthook", sys.__excepthook__)
    util._quiet_peer_loss()
    source = "def serve():\n    raise EOFError\n"
    code = compile(source, "multiprocessing/resource_sharer.py", "exec")
    scope: dict[str, object] = {}
    exec(code, scope)
    for exc_kind, fn in ((EOFError, scope["serve"]), (ValueError, None)):
        try:
            if fn is None:
                raise ValueError("a real error")
            fn()  # type: ignore[operator]
        except exc_kind:
            sys.excepthook(*sys.exc_info())  # type: ignore[arg-type]
    err = capsys.readouterr().err
    assert "EOFError" not in err  # the sharer thread's lost peer: silent
    assert "ValueError: a real error" in err  # anything else still prints
