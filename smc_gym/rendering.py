"""Frames of the cart and pole, drawn with numpy alone (no pygame, no fonts).

The camera follows the reference so that the tracking tasks stay in view;
ground ticks every metre show the motion, a green marker shows ``x_d`` and a
small bitmap font prints the time. The pole is drawn true to the thesis's
sign convention: ``theta > 0`` leans the top towards -x.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

WIDTH, HEIGHT = 600, 400
VIEW_WIDTH_M = 6.0  # metres of track across the frame
SCALE = WIDTH / VIEW_WIDTH_M  # pixels per metre
GROUND_Y = 300  # pixel row of the track

BACKGROUND = (255, 255, 255)
TRACK = (60, 60, 60)
CART = (40, 90, 160)
POLE = (200, 120, 60)
AXLE = (80, 80, 80)
REFERENCE = (30, 160, 60)
TEXT = (0, 0, 0)

# 3x5 bitmap glyphs, rows top to bottom, for the time readout.
_GLYPHS = {
    "0": ("111", "101", "101", "101", "111"), "1": ("010", "110", "010", "010", "111"),
    "2": ("111", "001", "111", "100", "111"), "3": ("111", "001", "111", "001", "111"),
    "4": ("101", "101", "111", "001", "001"), "5": ("111", "100", "111", "001", "111"),
    "6": ("111", "100", "111", "101", "111"), "7": ("111", "001", "010", "010", "010"),
    "8": ("111", "101", "111", "101", "111"), "9": ("111", "101", "111", "001", "111"),
    ".": ("000", "000", "000", "000", "010"), "-": ("000", "000", "111", "000", "000"),
    "t": ("010", "111", "010", "010", "011"), "=": ("000", "111", "000", "111", "000"),
    "s": ("011", "100", "010", "001", "110"), "x": ("000", "101", "010", "101", "000"),
    "d": ("001", "001", "111", "101", "111"), " ": ("000", "000", "000", "000", "000"),
}


def _fill_rect(img: np.ndarray, x0: float, y0: float, x1: float, y1: float, colour: tuple[int, int, int]) -> None:
    h, w, _ = img.shape
    c0, c1 = max(0, int(round(min(x0, x1)))), min(w, int(round(max(x0, x1))))
    r0, r1 = max(0, int(round(min(y0, y1)))), min(h, int(round(max(y0, y1))))
    if c0 < c1 and r0 < r1:
        img[r0:r1, c0:c1] = colour


def _draw_segment(img: np.ndarray, p: tuple[float, float], q: tuple[float, float], half_width: float,
                  colour: tuple[int, int, int]) -> None:
    """A thick segment: every pixel within ``half_width`` of the segment pq."""
    h, w, _ = img.shape
    pad = half_width + 1
    c0, c1 = max(0, int(min(p[0], q[0]) - pad)), min(w, int(max(p[0], q[0]) + pad) + 1)
    r0, r1 = max(0, int(min(p[1], q[1]) - pad)), min(h, int(max(p[1], q[1]) + pad) + 1)
    if c0 >= c1 or r0 >= r1:
        return
    cols, rows = np.meshgrid(np.arange(c0, c1) + 0.5, np.arange(r0, r1) + 0.5)
    dx, dy = q[0] - p[0], q[1] - p[1]
    length2 = dx * dx + dy * dy
    s = np.zeros_like(cols) if length2 == 0 else np.clip(((cols - p[0]) * dx + (rows - p[1]) * dy) / length2, 0, 1)
    dist2 = (cols - p[0] - s * dx) ** 2 + (rows - p[1] - s * dy) ** 2
    img[r0:r1, c0:c1][dist2 <= half_width * half_width] = colour


def _draw_text(img: np.ndarray, text: str, x: int, y: int, scale: int, colour: tuple[int, int, int]) -> None:
    for i, ch in enumerate(text):
        glyph = _GLYPHS.get(ch, _GLYPHS[" "])
        for r, row in enumerate(glyph):
            for c, bit in enumerate(row):
                if bit == "1":
                    x0 = x + (i * 4 + c) * scale
                    y0 = y + r * scale
                    _fill_rect(img, x0, y0, x0 + scale, y0 + scale, colour)


def draw_frame(state: tuple[float, float, float, float], x_d: float, t: float, half_length: float) -> np.ndarray:
    """An ``HEIGHT x WIDTH x 3`` uint8 frame of ``state`` with reference ``x_d`` at time ``t``."""
    theta, _, x, _ = state
    img = np.empty((HEIGHT, WIDTH, 3), dtype=np.uint8)
    img[:] = BACKGROUND
    centre = x_d if math.isfinite(x_d) else 0.0

    def px(position: float) -> float:
        return WIDTH / 2 + (position - centre) * SCALE

    _fill_rect(img, 0, GROUND_Y, WIDTH, GROUND_Y + 2, TRACK)
    first = math.floor(centre - VIEW_WIDTH_M / 2)
    for metre in range(first, first + int(VIEW_WIDTH_M) + 2):
        _fill_rect(img, px(metre) - 1, GROUND_Y + 2, px(metre) + 1, GROUND_Y + 10, TRACK)
    _fill_rect(img, px(x_d) - 2, GROUND_Y - 120, px(x_d) + 2, GROUND_Y + 14, REFERENCE)

    if all(map(math.isfinite, state)):
        cart_w, cart_h = 0.5 * SCALE, 0.3 * SCALE
        cx = px(x)
        _fill_rect(img, cx - cart_w / 2, GROUND_Y - cart_h, cx + cart_w / 2, GROUND_Y, CART)
        pivot = (cx, GROUND_Y - cart_h)
        pole = 2.0 * half_length * SCALE
        # theta > 0 leans the top towards -x (left on screen); image rows grow downwards.
        top = (pivot[0] - pole * math.sin(theta), pivot[1] - pole * math.cos(theta))
        _draw_segment(img, pivot, top, 4.0, POLE)
        _draw_segment(img, pivot, pivot, 5.0, AXLE)
    _draw_text(img, f"t={t:.2f}s", 10, 10, 3, TEXT)
    _draw_text(img, f"xd={x_d:.2f}", 10, 34, 3, REFERENCE)
    return img


class Viewer:
    """A matplotlib window for ``render_mode="human"``.

    matplotlib loads only here. Without a display (a non-interactive backend)
    it shows nothing, and says so on the ``smc_gym`` logger at INFO level: headless
    machines (CI, the env checkers) are a normal place for a ``"human"`` env,
    and ``"rgb_array"`` is the mode that works there.
    """

    def __init__(self) -> None:
        import matplotlib
        import matplotlib.pyplot as plt

        self._plt = plt
        self._interactive = matplotlib.get_backend().lower() not in {"agg", "pdf", "ps", "svg", "cairo",
                                                                      "template", "module://matplotlib_inline.backend_inline"}
        self._image: Any = None
        self._figure: Any = None
        if not self._interactive:
            import logging

            logging.getLogger("smc_gym").info(f"render_mode='human' needs a display; matplotlib's backend is "
                            f"{matplotlib.get_backend()!r}, so no window is shown (use 'rgb_array')")

    def show(self, frame: np.ndarray, pause: float) -> None:
        if not self._interactive:
            return
        if self._figure is None:
            self._plt.ion()
            self._figure, ax = self._plt.subplots(figsize=(WIDTH / 100, HEIGHT / 100))
            ax.set_axis_off()
            self._image = ax.imshow(frame)
        else:
            self._image.set_data(frame)
        self._plt.pause(pause)

    def close(self) -> None:
        if self._figure is not None:
            self._plt.close(self._figure)
            self._figure = None
