"""Rendering, pressure panels and video writing behind ``tdhl record``."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np
import pytest

from tdhl.experiments import record
from tdhl.experiments.record import write_video
from tdhl.sim.compose import compose_frame, pressure_image
from tdhl.sim.render import CameraConfig, render_rgb
from tdhl.sim.scenes import build_table
from tdhl.sim.world import World


def _pressure(peak_n: float = 0.4) -> np.ndarray:
    p = np.zeros((2, 32, 32))
    p[0, 5, 7] = peak_n  # one loaded taxel on the left pad
    p[1, 20:24, 10:14] = 10.0  # beyond max_n: must clip, not wrap
    return p


def _frames(n: int, h: int = 48, w: int = 64) -> list[np.ndarray]:
    # Distinct frames: GIF writers may merge identical consecutive ones.
    frames = []
    for i in range(n):
        f = np.zeros((h, w, 3), dtype=np.uint8)
        f[:, : (i + 1) * w // (n + 1)] = (200, 60, 20)
        frames.append(f)
    return frames


def test_pressure_image_shape_dtype_and_colours() -> None:
    img = pressure_image(_pressure(), 96)
    assert img.dtype == np.uint8
    assert img.ndim == 3 and img.shape[0] == 96 and img.shape[2] == 3
    pad_w = 96  # square 32 × 32 maps at 96 px tall: 3 px per taxel
    assert img.shape[1] >= 2 * pad_w + 1
    assert img.shape[1] % 2 == 0
    zero = img[0, 0]
    loaded = img[5 * 3 + 1, 7 * 3 + 1]  # taxel (5, 7) of the left pad
    assert not np.array_equal(zero, loaded)
    # Nearest-neighbour: the loaded taxel's 3 × 3 block is uniform.
    assert (img[15:18, 21:24] == loaded).all()
    # Right pad: clipped at max_n, so 10 N and max_n give the same (top) colour.
    right0 = img.shape[1] - pad_w
    clipped = img[21 * 3, right0 + 11 * 3]
    at_max = pressure_image(np.full((2, 32, 32), 0.5), 96)[0, 0]
    assert np.array_equal(clipped, at_max)
    assert np.array_equal(img[0, right0], zero)


def test_pressure_image_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="shape"):
        pressure_image(np.zeros((32, 32)), 64)
    with pytest.raises(ValueError, match="max_n"):
        pressure_image(np.zeros((2, 32, 32)), 64, max_n=0.0)
    with pytest.raises(ValueError, match="non-finite"):
        pressure_image(np.full((2, 32, 32), np.nan), 64)


def test_compose_frame_height_and_label() -> None:
    scene = np.full((240, 320, 3), 128, dtype=np.uint8)
    frame = compose_frame(scene, _pressure())
    assert frame.dtype == np.uint8
    assert frame.shape[0] == 240 and frame.shape[1] > 320
    assert (frame[:, :320] == scene).all()
    labelled = compose_frame(scene, _pressure(), label="t = 1.00 s")
    assert labelled.shape == frame.shape
    assert not np.array_equal(labelled[:20, :100], frame[:20, :100])


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_write_video_round_trip(tmp_path: Path, suffix: str) -> None:
    frames = _frames(5)
    out = write_video(frames, tmp_path / f"episode{suffix}", fps=10)
    assert out == tmp_path / f"episode{suffix}"
    back = iio.imread(out, index=None, plugin="pillow" if suffix == ".gif" else "FFMPEG")
    assert back.shape[0] == len(frames)
    assert back.shape[1:3] == frames[0].shape[:2]
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


def test_write_video_errors_leave_no_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.avi"):
        write_video(_frames(2), tmp_path / "x.avi")
    with pytest.raises(ValueError, match="no frames"):
        write_video([], tmp_path / "x.gif")
    with pytest.raises(ValueError, match="frame 1"):
        write_video([*_frames(1), *_frames(1, h=50)], tmp_path / "x.mp4")
    assert list(tmp_path.iterdir()) == []


def test_write_video_failure_mid_write_removes_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "old.mp4").write_bytes(b"previous video")

    def broken_encoder(stack: np.ndarray, path: Path, fps: int) -> None:
        path.write_bytes(b"half a video")
        raise RuntimeError("encoder died")

    monkeypatch.setattr(record, "_write_mp4", broken_encoder)
    with pytest.raises(RuntimeError, match="encoder died"):
        write_video(_frames(2), tmp_path / "old.mp4")
    # The old file is untouched and no temporary file is left.
    assert [p.name for p in tmp_path.iterdir()] == ["old.mp4"]
    assert (tmp_path / "old.mp4").read_bytes() == b"previous video"


def test_render_rgb_table() -> None:
    with World() as world:
        build_table(world)
        img = render_rgb(world)
        assert img.shape == (240, 320, 3) and img.dtype == np.uint8
        assert img.min() != img.max()
        small = render_rgb(world, CameraConfig(width_px=64, height_px=48))
        assert small.shape == (48, 64, 3)


def test_camera_config_validation_names_field() -> None:
    with pytest.raises(ValueError, match="width_px"):
        CameraConfig(width_px=0)
    with pytest.raises(ValueError, match="pitch_deg"):
        CameraConfig(pitch_deg=-90.0)
    with pytest.raises(ValueError, match="fov_deg"):
        CameraConfig(fov_deg=180.0)
    with pytest.raises(ValueError, match="distance_m"):
        CameraConfig(distance_m=-1.0)
    with pytest.raises(ValueError, match="target_xyz"):
        CameraConfig(target_xyz=(0.0, float("nan"), 0.0))
