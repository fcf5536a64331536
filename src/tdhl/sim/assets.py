"""Paths of the assets shipped inside the package (URDFs, catalog, meshes)."""

from __future__ import annotations

from pathlib import Path

ASSETS_DIR: Path = Path(__file__).resolve().parent.parent / "assets"
ROBOT_URDF_NAME = "ur5e_2f85.urdf"


def robot_urdf() -> Path:
    """Path of the shipped UR5e + gripper URDF; loads with plain ``pybullet.loadURDF``."""
    path = ASSETS_DIR / ROBOT_URDF_NAME
    if not path.is_file():
        raise FileNotFoundError(
            f"robot URDF not found at {path}; regenerate it with `python -m tdhl.sim.ur5e`"
        )
    return path
