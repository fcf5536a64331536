"""What the package ships policies for: the paper's rows, and the file names and folder of the
shipped policies (the algorithms themselves are :data:`tdhl.agents.algos.ALGOS`).

:mod:`tdhl.agents.registry` finds a shipped policy with these; the reproduction grid
(:mod:`tdhl.experiments.reproduce`, which re-exports them) runs the rows and ships their
policies (``tdhl reproduce --ship-policies``) under the same names.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from tdhl.agents.algos import algo_spec


@dataclass(frozen=True)
class Row:
    """One algorithm row of the tables."""

    name: str
    algo: str
    """A name of :data:`~tdhl.agents.algos.ALGOS`."""
    overrides: tuple[tuple[str, Any], ...] = ()
    """agent config overrides (the ablation switches)."""
    group: str = "main"
    """``main`` (Tables 2-4), ``sota`` (Table 5), ``ablation`` (Figures 3-4) or
    ``calibration``."""

    @property
    def trained(self) -> bool:
        """Whether the row trains a policy (a learned algo) rather than running a calibration
        agent."""
        return algo_spec(self.algo).learned


ROWS: tuple[Row, ...] = (
    Row("TDHL-RL", "tdhl"),
    Row("DQN", "dqn"),
    Row("PPO", "ppo"),
    Row("Single-Modal RL", "single_modal"),
    Row("SAC", "sac"),
    Row("Traditional HL-RL", "hlrl"),
    Row("DQN (options)", "dqn_options"),
    Row("PPO (options)", "ppo_options"),
    Row("TDHL-RL w/o MF", "tdhl", (("fusion", False),), "ablation"),
    Row("TDHL-RL w/o AA", "tdhl", (("adaptive", False),), "ablation"),
    Row("TDHL-RL w/o MF&AA", "tdhl", (("adaptive", False), ("fusion", False)), "ablation"),
    Row("TactGNN-inspired", "tactgnn", (), "sota"),
    Row("Bi-Touch-inspired", "bitouch", (), "sota"),
    Row("Tactile-RL-inspired", "tactile_rl", (), "sota"),
    Row("scripted", "scripted", (), "calibration"),
    Row("oracle (privileged)", "oracle", (), "calibration"),
)
"""Every row the paper compares. The SOTA-inspired rows (Table 5) are re-implementations of each
method's central idea (:mod:`tdhl.agents.sota`), not the published systems."""


def row_slug(name: str) -> str:
    """A file-name form of a row name: ``TDHL-RL w/o MF&AA`` → ``tdhl-rl-wo-mf-aa``."""
    return re.sub(r"[^a-z0-9]+", "-", name.lower().replace("w/o", "wo")).strip("-")


def shipped_name(row: Row, task: str) -> str:
    """File name of (trained) ``row``'s shipped policy for ``task``."""
    return algo_spec(row.algo).policy.file(f"{row_slug(row.name)}_{task}")


def policies_dir() -> Path:
    """Where the package's shipped policies lie."""
    return Path(str(resources.files("tdhl") / "assets" / "policies"))
