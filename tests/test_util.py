"""Pool workers die with their parent (a killed `tdhl reproduce` leaves no cells running)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

SCRIPT = textwrap.dedent(
    """
    import multiprocessing as mp, os, signal, sys, time
    from concurrent.futures import ProcessPoolExecutor
    from tdhl.util import die_with_parent

    def work(path):
        with open(path, "w") as fh:
            fh.write(str(os.getpid()))
        time.sleep(60)

    if __name__ == "__main__":
        path = sys.argv[1]
        pool = ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"),
                                   initializer=die_with_parent)
        pool.submit(work, path)
        while not os.path.exists(path) or not open(path).read():
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGKILL)  # no cleanup at all
    """
)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie (dead, not yet reaped by init) counts as gone.
    stat = Path(f"/proc/{pid}/stat")
    return not (stat.exists() and stat.read_text().split(") ")[-1].startswith("Z"))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_pool_worker_dies_when_its_parent_is_killed(tmp_path: Path) -> None:
    script = tmp_path / "parent.py"
    script.write_text(SCRIPT)
    pid_file = tmp_path / "worker.pid"
    # No pipes: an orphaned worker would hold them open and stall this call.
    proc = subprocess.run(
        [sys.executable, str(script), str(pid_file)],
        timeout=60,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    assert proc.returncode == -9
    worker = int(pid_file.read_text())
    deadline = time.time() + 10.0
    while _alive(worker) and time.time() < deadline:
        time.sleep(0.1)
    alive = _alive(worker)
    if alive:  # do not leave it behind either way
        os.kill(worker, 9)
    assert not alive, "the pool worker outlived its killed parent"


def test_json_output_is_strict_json_with_null_for_metrics_without_samples(tmp_path: Path) -> None:
    import json
    import math

    from tdhl.util import atomic_write_json, dumps_json

    result = {"adjust_time_ms": float("nan"), "rows": [{"peak": float("inf"), "n": 3}], "ok": 1.5}
    text = dumps_json(result)
    assert "NaN" not in text and "Infinity" not in text
    back = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict constant {c}"))
    assert back == {"adjust_time_ms": None, "rows": [{"peak": None, "n": 3}], "ok": 1.5}
    strict = atomic_write_json(tmp_path / "r.json", result)
    assert json.loads(strict.read_text())["adjust_time_ms"] is None
    cache = atomic_write_json(tmp_path / "c.json", result, strict=False)  # internal: NaN kept
    assert math.isnan(json.loads(cache.read_text())["adjust_time_ms"])
