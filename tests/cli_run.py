"""Run the ``tdhl`` command in a subprocess (one thread per process), for the CLI tests."""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Any


def run_tdhl(*args: str, timeout_s: float = 600, **kw: Any) -> subprocess.CompletedProcess[str]:
    """``python -m tdhl.cli ARGS``: its exit status, stdout and stderr as text."""
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "tdhl.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
        env=env,
        **kw,
    )
