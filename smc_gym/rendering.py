"""Frames of the cart and pole, the ``"human"`` window, and side-by-side animations.

* :func:`draw_frame` draws one frame with numpy alone (no pygame, no fonts): ground
  ticks every metre show the motion, a green marker shows ``x_d`` and a small
  bitmap font prints the time. The camera follows the reference unless told
  where to look. The pole is drawn true to the thesis's sign convention:
  ``theta > 0`` leans the top towards -x.
* :class:`Viewer` shows those frames in a pygame window (``render_mode="human"``);
  pygame is the optional ``render`` extra and loads only there.
* :func:`rollout_frames`, :func:`side_by_side`, :func:`animation_frames` and
  :func:`write_gif` turn recorded episodes (:class:`~smc_gym.evaluation.Rollouts`)
  into an animated GIF of several policies on the same episode (Pillow, loaded
  only there).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .extras import require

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


def draw_frame(state: Sequence[float], x_d: float, t: float, half_length: float, *,
               camera: float | None = None) -> np.ndarray:
    """An ``HEIGHT x WIDTH x 3`` uint8 frame of ``state`` with reference ``x_d`` at time ``t``.

    Args:
        state: ``[theta, theta_dot, x, x_dot]`` (rad, rad/s, m, m/s); a non-finite
            state draws the track without the cart.
        x_d: the reference position, m.
        t: the time printed in the corner, s.
        half_length: the pole's half length ``L``, m (the pole is drawn ``2 L`` long).
        camera: the track position (m) at the frame's centre; ``None`` follows ``x_d``.
    """
    theta, _, x, _ = state
    img = np.empty((HEIGHT, WIDTH, 3), dtype=np.uint8)
    img[:] = BACKGROUND
    if camera is not None:
        centre = float(camera)
    else:
        centre = x_d if math.isfinite(x_d) else 0.0

    def px(position: float) -> float:
        return WIDTH / 2 + (position - centre) * SCALE

    _fill_rect(img, 0, GROUND_Y, WIDTH, GROUND_Y + 2, TRACK)
    first = math.floor(centre - VIEW_WIDTH_M / 2)
    for metre in range(first, first + int(VIEW_WIDTH_M) + 2):
        _fill_rect(img, px(metre) - 1, GROUND_Y + 2, px(metre) + 1, GROUND_Y + 10, TRACK)
    if math.isfinite(x_d):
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




# ------------------------------------------------------------------ window

PYGAME_MISSING = 'pygame is not installed, run `pip install "smc-gym[render]"` (render_mode="human" needs it)'


def _import_pygame() -> Any:
    from gymnasium.error import DependencyNotInstalled

    try:
        import pygame
    except ImportError as error:
        raise DependencyNotInstalled(PYGAME_MISSING) from error
    return pygame


class Viewer:
    """A pygame window for ``render_mode="human"``, as Gymnasium's classic-control envs open.

    pygame loads when the viewer is built (the env's first ``"human"`` render),
    so ``import smc_gym`` never needs it; without it the constructor raises
    :class:`gymnasium.error.DependencyNotInstalled` naming the ``render`` extra.
    The window opens at the first :meth:`show`, with the frame's size.
    """

    def __init__(self, caption: str = "smc-gym") -> None:
        self._pygame = _import_pygame()
        self._caption = caption
        self._screen: Any = None
        self._clock: Any = None

    def show(self, frame: np.ndarray, period: float) -> None:
        """Blit ``frame`` (``H x W x 3`` uint8) and hold it for ``period`` seconds (at most ``1 / period`` fps)."""
        pygame = self._pygame
        height, width, _ = frame.shape
        if self._screen is None or self._screen.get_size() != (width, height):
            pygame.display.init()
            pygame.display.set_caption(self._caption)
            self._screen = pygame.display.set_mode((width, height))
            self._clock = pygame.time.Clock()
        # surfarray indexes (column, row): the transpose of an image array.
        pygame.surfarray.blit_array(self._screen, np.ascontiguousarray(frame.transpose(1, 0, 2)))
        # Pumping the event queue keeps the window responsive (the OS marks it hung otherwise).
        pygame.event.pump()
        self._clock.tick(1.0 / period if period > 0 else 0)
        pygame.display.flip()

    @property
    def is_open(self) -> bool:
        return self._screen is not None

    def close(self) -> None:
        """Close the window and quit pygame (a viewer never shown has nothing to close)."""
        if self._screen is not None:
            self._pygame.display.quit()
            self._pygame.quit()
            self._screen = None
            self._clock = None


# -------------------------------------------------------------- animations

def fixed_camera(positions: Iterable[np.ndarray], margin: float = 0.5) -> float | None:
    """A camera centre (m) from which every finite position stays in view, or ``None``
    if they span more than the view (then the camera should follow the reference).

    The reference-following camera loses the cart when ``x_d`` jumps (the square
    wave jumps by 4 m in a 6 m view); a fixed camera keeps such a clip readable.
    """
    values = np.concatenate([np.asarray(p, dtype=np.float64).ravel() for p in positions])
    values = values[np.isfinite(values)]
    if values.size == 0:
        return None
    low, high = float(values.min()), float(values.max())
    if high - low > VIEW_WIDTH_M - 2 * margin:
        return None
    return 0.5 * (low + high)


def rollout_frames(rollouts: Any, steps: Iterable[int], episode: int = 0,
                   camera: float | None = None) -> Iterator[np.ndarray]:
    """Frames of one recorded episode at the given step indices, drawn with :func:`draw_frame`
    from the recorded true states.

    Args:
        rollouts: a :class:`~smc_gym.evaluation.Rollouts` (its ``state``, ``reference``,
            ``time``, ``params`` and ``length``).
        steps: state-row indices ``k`` (time ``t_k``). After the episode ended (a failure)
            the last state stays on screen while the clock runs on.
        episode: which episode of the record.
        camera: a fixed camera centre (m), or ``None`` to follow the reference.
    """
    length = int(rollouts.length[episode])
    half_length = float(rollouts.params[episode, 2])
    for k in steps:
        row = min(int(k), length)
        yield draw_frame(rollouts.state[episode, row], float(rollouts.reference[episode, row, 0]),
                         float(rollouts.time[k]), half_length, camera=camera)


def _title_font(size: int) -> Any:
    with require("render", "the animations' titles (Pillow)"):
        from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: one fixed-size bitmap font
        return ImageFont.load_default()


def side_by_side(frames: Sequence[np.ndarray], titles: Sequence[str], panel_width: int | None = None,
                 title_height: int = 28, gap: int = 4) -> np.ndarray:
    """One image of ``frames`` in a row, each resized to ``panel_width`` pixels (keeping
    its aspect; ``None``: as is) under its title, separated by ``gap`` grey columns.

    Raises:
        ValueError: no frames, a title count that differs from the frame count, frames
            of different sizes, or a ``panel_width`` below 16.
    """
    with require("render", "side_by_side (Pillow)"):
        from PIL import Image, ImageDraw

    if len(frames) == 0:
        raise ValueError("frames must hold at least one frame")
    if len(titles) != len(frames):
        raise ValueError(f"titles must have one entry per frame ({len(frames)}), got {len(titles)}")
    shapes = {np.shape(f) for f in frames}
    if len(shapes) != 1:
        raise ValueError(f"frames must all have the same shape, got {sorted(shapes)}")
    height, width, _ = np.shape(frames[0])
    if panel_width is not None and (isinstance(panel_width, bool) or not isinstance(panel_width, int)
                                    or panel_width < 16):
        raise ValueError(f"panel_width must be an integer >= 16 or None, got {panel_width!r}")
    panel_w = width if panel_width is None else panel_width
    panel_h = round(height * panel_w / width)
    canvas = Image.new("RGB", (len(frames) * panel_w + (len(frames) - 1) * gap, title_height + panel_h),
                       (200, 200, 200))
    draw = ImageDraw.Draw(canvas)
    font = _title_font(max(10, title_height - 10))
    for i, (frame, title) in enumerate(zip(frames, titles)):
        left = i * (panel_w + gap)
        draw.rectangle((left, 0, left + panel_w - 1, title_height - 1), fill=BACKGROUND)
        panel = Image.fromarray(np.asarray(frame, dtype=np.uint8))
        if panel_w != width:
            panel = panel.resize((panel_w, panel_h), Image.Resampling.LANCZOS)
        canvas.paste(panel, (left, title_height))
        draw.text((left + panel_w / 2, title_height / 2), title, fill=TEXT, font=font, anchor="mm")
    return np.asarray(canvas)


def _title(label: str, rollouts: Any, episode: int, t: float) -> str:
    # A failure shows in the title from the moment it happens: the frozen last state alone could pass for a pause.
    end = int(rollouts.length[episode]) * rollouts.dt
    if not rollouts.terminated[episode] or t < end:
        return label
    failure = rollouts.failure[episode]
    what = failure if isinstance(failure, str) and failure else "failed"
    return f"{label} ({what} at {end:.1f} s)"


def animation_frames(rollouts: Mapping[str, Any], steps: Sequence[int], panel_width: int | None = None,
                     episode: int = 0) -> Iterator[np.ndarray]:
    """Side-by-side frames of several policies' records of the same episode: one panel per
    label (titled with it) at each step index of ``steps``.

    The camera is fixed where every policy's cart and the reference stay in view over
    the clip (:func:`fixed_camera`), so the panels share one picture of the track;
    otherwise each follows its reference.
    """
    if not rollouts:
        raise ValueError("rollouts must hold at least one policy's record")
    rows = np.minimum(np.asarray(steps, dtype=int)[:, None], [int(r.length[episode]) for r in rollouts.values()])
    positions = [np.stack([r.state[episode, rows[:, j], 2], r.reference[episode, rows[:, j], 0]])
                 for j, r in enumerate(rollouts.values())]
    camera = fixed_camera(positions)
    streams = [rollout_frames(r, steps, episode, camera) for r in rollouts.values()]
    for k, panels in zip(steps, zip(*streams)):
        t = float(next(iter(rollouts.values())).time[k])
        titles = [_title(label, r, episode, t) for label, r in rollouts.items()]
        yield side_by_side(panels, titles, panel_width)


def write_gif(path: str | Path, frames: Iterable[np.ndarray], fps: float, colours: int = 64) -> Path:
    """Write ``frames`` (``H x W x 3`` uint8, all one size) as a looping animated GIF, atomically.

    The palette is the first frame's ``colours`` most useful colours (the drawings use a
    handful of flat colours, so one palette serves the whole clip and keeps the file
    small). GIF stores frame durations in hundredths of a second, so ``fps`` is rounded
    to the nearest such duration.

    Raises:
        ValueError: ``fps`` not positive, no frames, or frames of different sizes.
    """
    with require("render", "write_gif (Pillow)"):
        from PIL import Image

    from .io import atomic_write

    if isinstance(fps, bool) or not isinstance(fps, (int, float)) or not fps > 0:
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    iterator = iter(frames)
    try:
        first = Image.fromarray(np.asarray(next(iterator), dtype=np.uint8))
    except StopIteration:
        raise ValueError("frames must hold at least one frame") from None
    palette = first.quantize(colors=colours, method=Image.Quantize.MEDIANCUT)

    def indexed(frame: np.ndarray) -> Any:
        image = Image.fromarray(np.asarray(frame, dtype=np.uint8))
        if image.size != first.size:
            raise ValueError(f"frames must all have the first frame's size {first.size}, got {image.size}")
        return image.quantize(palette=palette, dither=Image.Dither.NONE)

    rest = [indexed(f) for f in iterator]
    duration = max(1, round(100 / fps)) * 10  # ms, a whole number of GIF ticks
    return atomic_write(path, lambda f: indexed(np.asarray(first)).save(
        f, format="GIF", save_all=True, append_images=rest, duration=duration, loop=0, optimize=False),
        binary=True)
