"""Videos for ``tdhl record``: the rendered scene beside the two tactile pressure maps.

* :func:`write_video` writes frames to ``.gif`` or ``.mp4`` atomically.
* :func:`record_episode` runs one episode and writes its video.

The frames themselves (:func:`compose_frame`, :func:`pressure_panel`, :func:`pressure_image`)
are drawn by :mod:`tdhl.sim.compose`, below the envs whose ``render()`` uses them; they are
importable from here too.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tdhl.sim.compose import PAD_LABELS as PAD_LABELS
from tdhl.sim.compose import PRESSURE_UNIT as PRESSURE_UNIT
from tdhl.sim.compose import SCALE_WIDTH_PX as SCALE_WIDTH_PX
from tdhl.sim.compose import SEPARATOR_RGB as SEPARATOR_RGB
from tdhl.sim.compose import RGBImage, check_rgb
from tdhl.sim.compose import compose_frame as compose_frame
from tdhl.sim.compose import pressure_image as pressure_image
from tdhl.sim.compose import pressure_panel as pressure_panel

VIDEO_SUFFIXES = (".gif", ".mp4")
"""File suffixes :func:`write_video` accepts."""


def write_video(
    frames: Sequence[NDArray[np.uint8]], path: str | os.PathLike[str], fps: int = 20
) -> Path:
    """Write ``frames`` (each H × W × 3 uint8, all one shape) to ``path`` at ``fps`` frames/s.

    The format follows the suffix: ``.gif`` (Pillow, loops forever; GIF stores delays in 10 ms
    units, so the rate is approximate, and identical consecutive frames may be merged into one
    longer frame) or ``.mp4`` (H.264 via the ffmpeg binary that imageio-ffmpeg ships; lossy).
    Odd-sized frames are padded by one black row/column for mp4, as H.264's yuv420p needs even
    sizes. The file appears atomically: it is written to a temporary file in the same folder and
    renamed over ``path``, so a reader never sees a half-written video and a failure leaves
    neither a partial file nor a temporary one behind. Returns the path written.
    """
    out = Path(path)
    suffix = out.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise ValueError(
            f"unsupported video suffix {out.suffix!r} for {out}; use one of {VIDEO_SUFFIXES}"
        )
    if isinstance(fps, bool) or not isinstance(fps, int) or fps <= 0:
        raise ValueError(f"fps must be a positive int, got {fps!r}")
    if len(frames) == 0:
        raise ValueError("no frames to write")
    first = check_rgb(frames[0], "frame 0")
    for i, frame in enumerate(frames):
        arr = check_rgb(frame, f"frame {i}")
        if arr.shape != first.shape:
            raise ValueError(
                f"frame {i} has shape {arr.shape}, but frame 0 has {first.shape}; "
                "all frames must have one shape"
            )
    stack = np.stack([np.asarray(f) for f in frames])
    if not out.parent.is_dir():
        raise FileNotFoundError(f"folder {out.parent} does not exist")

    # The temporary name keeps the real suffix so imageio picks the format from it. It is not
    # made with mkstemp: that creates the file mode 0600, which os.replace would carry over to
    # the video; letting the writer create it applies the usual umask.
    tmp = out.with_name(f"{out.stem}.tmp{secrets.token_hex(6)}{suffix}")
    try:
        if suffix == ".gif":
            _write_gif(stack, tmp, fps)
        else:
            _write_mp4(stack, tmp, fps)
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return out


def _write_gif(stack: RGBImage, path: Path, fps: int) -> None:
    import imageio.v3 as iio

    # Pillow's GIF writer takes the per-frame duration in milliseconds; loop=0 loops forever.
    iio.imwrite(path, stack, plugin="pillow", extension=".gif", duration=1000.0 / fps, loop=0)


def _write_mp4(stack: RGBImage, path: Path, fps: int) -> None:
    import imageio.v2 as iio2

    _, h, w, _ = stack.shape
    if h % 2 or w % 2:
        stack = np.pad(stack, ((0, 0), (0, h % 2), (0, w % 2), (0, 0)))
    # macro_block_size=1: frames are already even-sized, so imageio need not rescale them to
    # multiples of 16 (which would blur the taxels and change the size).
    writer = iio2.get_writer(
        path,
        format="FFMPEG",
        mode="I",
        fps=fps,
        codec="libx264",
        pixelformat="yuv420p",
        macro_block_size=1,
        quality=8,
        ffmpeg_log_level="error",
    )
    try:
        for frame in stack:
            writer.append_data(frame)
    finally:
        writer.close()


def record_episode(
    task: str,
    algo: str,
    out: str | os.PathLike[str],
    seed: int = 0,
    disturbance: str = "default",
    object_set: str | None = None,
    objects: str | None = None,
    fps: int = 20,
    max_frames: int = 900,
) -> dict[str, object]:
    """Run one episode of a calibration agent and write its video (scene + pressure maps).

    A frame is rendered every ``100 / fps`` control ticks from inside the option (the render is
    a per-tick listener of the task cell), so options show their motion, not just their ends.
    """
    import gymnasium as gym

    import tdhl  # noqa: F401  (registers the env ids)
    from tdhl.agents.registry import env_for, make_agent
    from tdhl.tasks.registry import task_entry

    entry = task_entry(task)  # a ValueError naming the known tasks
    if not 1 <= fps <= 100:
        raise ValueError(f"fps must be within 1..100, got {fps}")
    flat, extra = env_for(algo, task)
    env = gym.make(
        entry.env_id(flat),
        **extra,
        disturbance=disturbance,
        object_set=object_set,
        objects=objects,
        render_mode="rgb_array",
    )
    frames: list[RGBImage] = []
    every = max(1, round(100 / fps))
    base = env.unwrapped
    cell = base.task.cell  # type: ignore[attr-defined]
    count = [0]

    def grab() -> None:
        count[0] += 1
        if count[0] % every == 0 and len(frames) < max_frames:
            frames.append(base.render())  # type: ignore[arg-type]

    try:
        agent = make_agent(algo, env, seed=seed)
        obs, _ = env.reset(seed=seed)
        cell.listeners.append(grab)
        frames.append(base.render())  # type: ignore[arg-type]
        info: dict[str, object] = {}
        done = False
        options = []
        state = None
        while not done:
            action, state = agent.predict(obs, state=state)
            obs, _, terminated, truncated, info = env.step(action)
            if "option" in info:
                options.append(str(info["option"]))
            done = bool(terminated or truncated)
        frames.append(base.render())  # type: ignore[arg-type]
    finally:
        if grab in cell.listeners:
            cell.listeners.remove(grab)
        env.close()
    path = write_video(frames, out, fps=fps)
    return {
        "out": str(path),
        "frames": len(frames),
        "task": task,
        "algo": algo,
        "seed": seed,
        "options": options,
        "success": info.get("success"),
        "reason": info.get("reason"),
    }
