"""Video frames for ``tdhl record``: the rendered scene beside the two tactile pressure maps.

* :func:`pressure_image` paints the ``(2, 32, 32)`` pressure array (N per taxel) as two square
  heat maps, left pad then right pad, in the perceptually uniform ``viridis`` colormap.
* :func:`pressure_panel` adds what a reader needs: the pad of each map ("left pad", "right
  pad") and a colour scale with its values in N per taxel.
* :func:`compose_frame` puts a scene image (e.g. :func:`tdhl.sim.render.render_rgb`) and that
  panel side by side, with an optional one-line text label.
* :func:`write_video` writes the frames to ``.gif`` or ``.mp4`` atomically.

Everything here is pure numpy / Pillow / imageio: no matplotlib figures or pyplot, so it runs
headless and fast inside a recording loop.
"""

from __future__ import annotations

import contextlib
import functools
import os
import secrets
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

RGBImage = NDArray[np.uint8]

SEPARATOR_RGB = (255, 255, 255)
"""Colour of the strip between the two pad maps (white: no viridis colour is that light)."""
VIDEO_SUFFIXES = (".gif", ".mp4")
"""File suffixes :func:`write_video` accepts."""


@functools.cache
def _viridis_lut() -> RGBImage:
    """``(256, 3)`` uint8 lookup table of viridis, built once (the colormap call is slow-ish)."""
    # matplotlib.colormaps is the registry alone; it does not import pyplot or need a backend.
    from matplotlib import colormaps

    rgba = np.asarray(colormaps["viridis"](np.linspace(0.0, 1.0, 256)), dtype=np.float64)
    lut: RGBImage = np.round(rgba[:, :3] * 255.0).astype(np.uint8)
    lut.setflags(write=False)
    return lut


def _nearest_indices(n_out: int, n_in: int) -> NDArray[np.intp]:
    """Source index of each of ``n_out`` output pixels when stretching ``n_in`` cells
    (nearest neighbour, every cell gets ⌊n_out/n_in⌋ or ⌈n_out/n_in⌉ pixels)."""
    return (np.arange(n_out) * n_in) // n_out


def pressure_image(pressure: NDArray[np.floating], height_px: int, max_n: float = 0.5) -> RGBImage:
    """Paint the two pads' pressure maps side by side as a ``(height_px, W, 3)`` uint8 image.

    ``pressure`` is ``(2, R, C)`` (``(2, 32, 32)`` on the gripper), N per taxel; pad 0 (left) is
    drawn on the left. Row ``i`` of a map is image row ``i`` from the top and column ``j`` image
    column ``j`` from the left (pad frame +y down, +x right). Each map is upscaled with nearest
    neighbour so taxels stay crisp squares: it is ``height_px`` tall and
    ``round(C · height_px / R)`` wide; a thin white separator sits between the two.

    Values are clipped to ``[0, max_n]`` N (``max_n`` maps to the top colour, yellow; 0 N to
    dark purple). Non-finite values raise ``ValueError`` rather than being painted as something
    they are not.
    """
    p = np.asarray(pressure, dtype=np.float64)
    if p.ndim != 3 or p.shape[0] != 2 or p.shape[1] < 1 or p.shape[2] < 1:
        raise ValueError(f"pressure must have shape (2, rows, cols), got {p.shape}")
    if not np.isfinite(p).all():
        raise ValueError("pressure contains non-finite values")
    if isinstance(height_px, bool) or not isinstance(height_px, int) or height_px <= 0:
        raise ValueError(f"height_px must be a positive int, got {height_px!r}")
    if not np.isfinite(max_n) or max_n <= 0:
        raise ValueError(f"max_n must be a positive number of newtons, got {max_n!r}")

    _, rows, cols = p.shape
    pad_w = max(1, round(cols * height_px / rows))
    sep_w = max(2, height_px // 80)
    # An even-wide panel keeps an even-wide scene even once composed, which H.264 (yuv420p)
    # needs; otherwise write_video would have to pad the mp4 frames.
    if (2 * pad_w + sep_w) % 2:
        sep_w += 1

    levels = np.round(np.clip(p / max_n, 0.0, 1.0) * 255.0).astype(np.intp)
    lut = _viridis_lut()
    r_idx = _nearest_indices(height_px, rows)
    c_idx = _nearest_indices(pad_w, cols)

    panel = np.empty((height_px, 2 * pad_w + sep_w, 3), dtype=np.uint8)
    panel[:, pad_w : pad_w + sep_w] = SEPARATOR_RGB
    for k, x0 in enumerate((0, pad_w + sep_w)):
        panel[:, x0 : x0 + pad_w] = lut[levels[k][np.ix_(r_idx, c_idx)]]
    return panel


PAD_LABELS = ("left pad", "right pad")
"""Captions of the two maps of :func:`pressure_panel` (pad 0, pad 1)."""
PRESSURE_UNIT = "N per taxel"
"""Unit of the pressure maps and of their colour scale."""
SCALE_WIDTH_PX = 64
"""Width of the colour-scale strip :func:`pressure_panel` adds (even: frames stay even-wide)."""
_TEXT_RGB = (255, 255, 255)
_BOX_RGB = (0, 0, 0)


@functools.lru_cache(maxsize=64)
def _text_mask(text: str) -> NDArray[np.bool_]:
    """Pixels of ``text`` in Pillow's default font, as a boolean mask (built once per text)."""
    from PIL import Image, ImageDraw

    probe = ImageDraw.Draw(Image.new("L", (1, 1)))
    left, top, right, bottom = (round(v) for v in probe.textbbox((0, 0), text))
    image = Image.new("L", (max(1, right - left), max(1, bottom - top)), 0)
    ImageDraw.Draw(image).text((-left, -top), text, fill=255)
    mask: NDArray[np.bool_] = np.asarray(image) > 127
    mask.setflags(write=False)
    return mask


def _blit_text(image: RGBImage, text: str, x: int, y: int, box: bool = True) -> None:
    """Draw ``text`` into ``image`` in place with its top-left corner at (``x``, ``y``), white on
    a black box (``box``) so it reads on any colour; clipped to the image."""
    mask = _text_mask(text)
    h, w = mask.shape
    y0, x0 = max(y, 0), max(x, 0)
    y1, x1 = min(y + h, image.shape[0]), min(x + w, image.shape[1])
    if y1 <= y0 or x1 <= x0:
        return
    sub = mask[y0 - y : y1 - y, x0 - x : x1 - x]
    if box:
        by0, bx0 = max(y0 - 2, 0), max(x0 - 2, 0)
        image[by0 : min(y1 + 2, image.shape[0]), bx0 : min(x1 + 2, image.shape[1])] = _BOX_RGB
    image[y0:y1, x0:x1][sub] = _TEXT_RGB


@functools.lru_cache(maxsize=16)
def _scale_strip(height_px: int, max_n: float) -> RGBImage:
    """The colour scale beside the maps: the viridis bar from 0 (bottom) to ``max_n`` (top),
    tick values and the unit, on black; built once per size."""
    strip = np.zeros((height_px, SCALE_WIDTH_PX, 3), dtype=np.uint8)
    unit_lines = PRESSURE_UNIT.replace(" per ", " per\n").splitlines()  # "N per" / "taxel"
    line_h = _text_mask("Ng").shape[0] + 1
    header = len(unit_lines) * line_h + 4
    if height_px < header + 3 * line_h:  # too small for words: the bar alone
        header, ticks = 1, False
    else:
        ticks = True
        for i, line in enumerate(unit_lines):
            _blit_text(strip, line, 4, 2 + i * line_h, box=False)
    top = header + line_h // 2 if ticks else header
    bottom = max(height_px - 1 - line_h // 2, top + 1)
    rows = np.arange(top, bottom + 1)
    levels = np.round((bottom - rows) / (bottom - top) * 255.0).astype(np.intp)
    strip[top : bottom + 1, 4:14] = _viridis_lut()[levels][:, None, :]
    if ticks:
        for value, row in ((max_n, top), (max_n / 2, (top + bottom) // 2), (0.0, bottom)):
            strip[row, 14:18] = _TEXT_RGB
            _blit_text(strip, f"{value:.3g}", 20, row - line_h // 2, box=False)
    strip.setflags(write=False)
    return strip


def pressure_panel(pressure: NDArray[np.floating], height_px: int, max_n: float = 0.5) -> RGBImage:
    """:func:`pressure_image` with what a reader needs to read it: each map captioned with its
    pad (:data:`PAD_LABELS`, bottom left) and a colour scale on the right (0 … ``max_n`` in
    :data:`PRESSURE_UNIT`), :data:`SCALE_WIDTH_PX` wide. Pure numpy per frame (the text masks
    and the scale are drawn once and cached)."""
    panel = pressure_image(pressure, height_px, max_n)
    _, rows, cols = np.shape(pressure)
    pad_w = max(1, round(cols * height_px / rows))
    sep_w = panel.shape[1] - 2 * pad_w
    for label, x0 in zip(PAD_LABELS, (0, pad_w + sep_w), strict=True):
        mask = _text_mask(label)
        if mask.shape[0] + 6 <= height_px and mask.shape[1] + 6 <= pad_w:
            _blit_text(panel, label, x0 + 4, height_px - mask.shape[0] - 4)
    return np.concatenate([panel, _scale_strip(height_px, float(max_n))], axis=1)


def _check_rgb(image: NDArray[np.generic], what: str) -> RGBImage:
    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] != 3 or arr.shape[0] < 1 or arr.shape[1] < 1:
        raise ValueError(f"{what} must be an (H, W, 3) RGB image, got shape {arr.shape}")
    if arr.dtype != np.uint8:
        raise ValueError(f"{what} must be uint8, got {arr.dtype}")
    return arr


def compose_frame(
    scene_rgb: NDArray[np.uint8],
    pressure: NDArray[np.floating],
    label: str = "",
    max_n: float = 0.5,
) -> RGBImage:
    """One video frame: ``scene_rgb`` (H × W × 3 uint8) on the left, the pressure panel of
    :func:`pressure_panel` (same height H: the two maps captioned "left pad" / "right pad" and
    their colour scale ``[0, max_n]`` N per taxel) on the right.

    A non-empty ``label`` (one line, e.g. ``"t = 1.25 s  reward 0.3"``) is drawn in Pillow's
    default font at the top-left corner over a dark box so it stays legible on any background.
    """
    scene = _check_rgb(scene_rgb, "scene_rgb")
    panel = pressure_panel(pressure, scene.shape[0], max_n)
    frame = np.concatenate([scene, panel], axis=1)
    if label:
        frame = _draw_label(frame, label)
    return frame


def _draw_label(frame: RGBImage, label: str) -> RGBImage:
    from PIL import Image, ImageDraw

    # A label is one line by contract; a stray newline would draw outside the box.
    text = " ".join(label.splitlines())
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    left, top, right, bottom = draw.textbbox((4, 3), text)
    draw.rectangle((left - 3, top - 2, right + 3, bottom + 2), fill=(0, 0, 0))
    draw.text((4, 3), text, fill=(255, 255, 255))
    return np.asarray(image, dtype=np.uint8).copy()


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
    first = _check_rgb(frames[0], "frame 0")
    for i, frame in enumerate(frames):
        arr = _check_rgb(frame, f"frame {i}")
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
    from tdhl.envs.registration import TASK_ENV_NAMES

    if task not in TASK_ENV_NAMES:
        raise ValueError(f"unknown task {task!r}; known: {', '.join(TASK_ENV_NAMES)}")
    if not 1 <= fps <= 100:
        raise ValueError(f"fps must be within 1..100, got {fps}")
    flat, extra = env_for(algo, task)
    env = gym.make(
        f"tdhl/{TASK_ENV_NAMES[task]}{'Flat' if flat else ''}-v0",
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
