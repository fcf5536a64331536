"""Video frames: the rendered scene beside the two tactile pressure maps.

* :func:`pressure_image` paints the gripper's pressure sample (``(2, rows, cols)``, N per taxel;
  :data:`tdhl.sensors.grid.PRESSURE_SHAPE`) as two heat maps, left pad then right pad, in the
  perceptually uniform ``viridis`` colormap.
* :func:`pressure_panel` adds what a reader needs: the pad of each map ("left pad", "right
  pad") and a colour scale with its values in N per taxel.
* :func:`compose_frame` puts a scene image (e.g. :func:`tdhl.sim.render.render_rgb`) and that
  panel side by side, with an optional one-line text label.

An env's ``render()`` (:mod:`tdhl.envs.core`) draws its frames with these, and ``tdhl record``
(:mod:`tdhl.experiments.record`, which writes the video) gets them through that. They live
here, at the bottom of the package, because they draw pixels and know nothing of tasks, envs or
agents.

Everything here is pure numpy / Pillow: no matplotlib figures or pyplot, so it runs headless and
fast inside a recording loop.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

RGBImage = NDArray[np.uint8]

SEPARATOR_RGB = (255, 255, 255)
"""Colour of the strip between the two pad maps (white: no viridis colour is that light)."""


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

    ``pressure`` is ``(2, R, C)``, N per taxel (:data:`tdhl.sensors.grid.PRESSURE_SHAPE` on the
    gripper; this layer sits below the sensors, so it takes ``R`` and ``C`` from its input); pad 0
    (left) is drawn on the left. Row ``i`` of a map is image row ``i`` from the top and column
    ``j`` image column ``j`` from the left (pad frame +y down, +x right). Each map is upscaled
    with nearest neighbour so taxels stay crisp squares: it is ``height_px`` tall and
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


def check_rgb(image: NDArray[np.generic], what: str) -> RGBImage:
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
    scene = check_rgb(scene_rgb, "scene_rgb")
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
