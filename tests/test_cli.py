"""The ``tdhl`` command: one JSON object on stdout for measuring commands; clear errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path


def _tdhl(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "tdhl.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )


def test_bench_prints_one_json_object() -> None:
    proc = _tdhl("bench", "--json", "--quick")
    assert proc.returncode == 0, proc.stderr
    result = json.loads(proc.stdout)  # the whole stdout is one object
    for key in ("bare_physics_steps_per_s", "world_physics_steps_per_s", "world_over_bare"):
        assert result[key] > 0


def test_demo_on_a_user_catalog(tmp_path: Path) -> None:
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
        "demo",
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
    proc = _tdhl("demo", "--object-set", "no_such_tag", "--workers", "1", "--json")
    assert proc.returncode == 2
    assert "no_such_tag" in proc.stderr
    assert proc.stdout == ""
