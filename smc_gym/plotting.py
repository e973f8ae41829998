"""Thesis-style figures from recorded rollouts (:class:`smc_gym.rollouts.Rollouts`).

Headless-safe: figures are :class:`matplotlib.figure.Figure` objects made
without pyplot (no global state, no GUI backend; PNGs are rendered by Agg),
and matplotlib is imported only by this module, which ``import smc_gym`` does
not load. Each figure's margins are fitted to its texts once, when it is made,
without a layout engine (which measured them again at every draw); a caller
that adds texts to a figure can give it ``set_layout_engine("constrained")``.

One rollout (episode ``i`` of a record), figures of chapter III of the thesis
(stabilisation: III.2-III.8; trajectory tracking: III.9-III.20):

==========================  ===================  ================
function                    stabilisation        tracking (ramp)
==========================  ===================  ================
:func:`plot_states`         III.2, III.3         III.9-III.12
:func:`plot_errors`         --                   III.13-III.15
:func:`plot_surfaces`       III.4                III.16
:func:`plot_control`        III.5                III.18
:func:`plot_phase`          III.6                III.19
:func:`plot_theta_z`        III.7                III.17
:func:`plot_gain`           III.8                III.20
==========================  ===================  ================

:func:`plot_fixed_vs_adaptive` is III.21-III.23 (square wave, fixed against
adaptive gain).

Chapter II (section II.9, the pendulum alone on the ``balance`` task,
:mod:`smc_gym.chapter2`), :data:`THESIS_II_FIGURES`:

==============================  ============  ============
function                        sign (II.48)  sat (II.49)
==============================  ============  ============
:func:`plot_pendulum_states`    II.12         II.18
:func:`plot_control`            II.13         II.19
:func:`plot_pendulum_errors`    II.14         II.20, II.21
:func:`plot_pendulum_phase`     II.15         II.22
:func:`plot_pendulum_surface`   II.16         II.23
:func:`plot_gain`               II.17         II.24
==============================  ============  ============

Comparisons: :func:`plot_metric_bars` (a metric per policy,
mean and standard deviation over seeds) and :func:`plot_overlay` (every
policy's trajectory on one seed).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .extras import require
from .io import atomic_write
from .metrics import DERIVED, METRICS

if TYPE_CHECKING:
    from matplotlib.figure import Figure
    from matplotlib.text import Text

    from .rollouts import Rollouts

# Thesis figure numbers of the single-rollout figures, per task.
THESIS_FIGURES: dict[str, dict[str, str]] = {
    "stabilise": {"states": "III.2, III.3", "surfaces": "III.4", "control": "III.5", "phase": "III.6",
                  "theta_z": "III.7", "gain": "III.8"},
    "track": {"states": "III.9-III.12", "errors": "III.13-III.15", "surfaces": "III.16", "theta_z": "III.17",
              "control": "III.18", "phase": "III.19", "gain": "III.20"},
}

# Chapter II's figure numbers: switching law -> figure key -> numbers (one per
# panel where the thesis draws a panel per figure, as II.20 and II.21).
THESIS_II_FIGURES: dict[str, dict[str, tuple[str, ...]]] = {
    "sign": {"states": ("II.12",), "control": ("II.13",), "errors": ("II.14",), "phase": ("II.15",),
             "surface": ("II.16",), "gain": ("II.17",)},
    "sat": {"states": ("II.18",), "control": ("II.19",), "errors": ("II.20", "II.21"), "phase": ("II.22",),
            "surface": ("II.23",), "gain": ("II.24",)},
}

_REF_STYLE = {"color": "k", "linestyle": "--", "linewidth": 1.0}


def _figure(rows: int, cols: int = 1, height: float = 2.2, width: float = 8.0) -> tuple[Figure, np.ndarray]:
    """A figure of ``rows`` x ``cols`` panels, on an Agg canvas (so that :func:`_fit_layout` can
    measure its texts), without a layout engine: each ``plot_*`` function fits its margins once."""
    with require("study", "the figures (smc_gym.plotting)"):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 0.6 + height * rows), layout="none")
    FigureCanvasAgg(fig)
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False).ravel())
    return fig, axes


# Inches between a text and the figure's edge, or between the texts of two neighbouring panels.
_PAD = 0.06


def _fit_layout(fig: Figure, title: Text | None = None) -> Figure:
    """Fix ``fig``'s margins and the gaps between its panels to the texts around them, measured
    once, and return it: ``title`` (the figure's suptitle, as ``fig.suptitle`` returned it) at the
    top, the figure legends (placed at its bottom) below the panels, and each panel's tick labels,
    axis labels and title.

    matplotlib's constrained layout measures them anew at every draw, and a saved PNG draws twice
    (once to lay out, once to render); this measures them once per figure. Measured twice, as
    constrained layout does: the second pass sees the ticks of the panels' final sizes. A caller
    that adds texts afterwards can call ``fig.set_layout_engine("constrained")``.
    """
    renderer = fig.canvas.get_renderer()
    width, height = fig.get_size_inches()
    dpi = fig.dpi
    panels = [a for a in fig.axes if a.get_visible()]
    n_rows, n_cols = panels[0].get_subplotspec().get_gridspec().get_geometry()
    top = _PAD
    if title is not None:
        title.set_y(1.0 - _PAD / height)  # its top _PAD below the figure's (va="top")
        top = height - title.get_window_extent(renderer).y0 / dpi
    bottom = max((legend.get_window_extent(renderer).y1 / dpi for legend in fig.legends), default=0.0)
    for _ in range(2):
        left, right, below, above = _overhangs(panels, renderer, n_rows, n_cols)
        margin_left, margin_right = left[0] + _PAD, right[-1] + _PAD
        margin_top, margin_bottom = top + above[0] + _PAD, bottom + below[-1] + _PAD
        gap_x = max((right[c] + left[c + 1] + _PAD for c in range(n_cols - 1)), default=0.0)
        gap_y = max((below[r] + above[r + 1] + _PAD for r in range(n_rows - 1)), default=0.0)
        panel_width = (width - margin_left - margin_right - (n_cols - 1) * gap_x) / n_cols
        panel_height = (height - margin_top - margin_bottom - (n_rows - 1) * gap_y) / n_rows
        if panel_width <= 0 or panel_height <= 0:
            raise ValueError(f"a {width:g} x {height:g} in figure has no room for its panels beside their texts")
        fig.subplots_adjust(left=margin_left / width, right=1.0 - margin_right / width,
                            bottom=margin_bottom / height, top=1.0 - margin_top / height,
                            wspace=gap_x / panel_width, hspace=gap_y / panel_height)
    return fig


def _overhangs(panels: Sequence[Any], renderer: Any, n_rows: int, n_cols: int
               ) -> tuple[list[float], list[float], list[float], list[float]]:
    """How far (inches) the texts of the panels reach past their edges, the most in each column
    (left, right) and row (below, above)."""
    from matplotlib.transforms import Bbox

    left, right, below, above = [0.0] * n_cols, [0.0] * n_cols, [0.0] * n_rows, [0.0] * n_rows
    for a in panels:
        boxes = [a.xaxis.get_tightbbox(renderer), a.yaxis.get_tightbbox(renderer)]
        if a.title.get_text():
            boxes.append(a.title.get_window_extent(renderer))
        boxes = [b for b in boxes if b is not None and np.isfinite(b.extents).all()]
        if not boxes:  # no tick labels, axis labels or title
            continue
        texts = Bbox.union(boxes)
        edge = a.get_window_extent(renderer)
        dpi = a.figure.dpi
        spec = a.get_subplotspec()
        row, col = spec.rowspan.start, spec.colspan.start
        left[col] = max(left[col], (edge.x0 - texts.x0) / dpi)
        right[col] = max(right[col], (texts.x1 - edge.x1) / dpi)
        below[row] = max(below[row], (edge.y0 - texts.y0) / dpi)
        above[row] = max(above[row], (texts.y1 - edge.y1) / dpi)
    return left, right, below, above


def _title(figure: str | None, text: str) -> str:
    return f"Thesis Fig. {figure}: {text}" if figure else text


def _caption(r: Rollouts, i: int) -> str:
    failure = f", {r.failure[i]} at t = {r.length[i] * r.dt:.2f} s" if r.terminated[i] else ""
    x0 = ", ".join(f"{v:.3g}" for v in r.state[i, 0])
    return f"{r.policy}, task {r.task}, scenario {r.scenario}, seed {int(r.seeds[i])}, x(0) = [{x0}]{failure}"


def _figure_number(r: Rollouts, key: str, figure: str | None) -> str | None:
    if figure is not None:
        return figure or None
    return THESIS_FIGURES.get(r.task, {}).get(key)


def _steps(r: Rollouts) -> np.ndarray:
    return r.time[:-1]


def _diag(r: Rollouts, key: str, i: int) -> np.ndarray:
    if key not in r.diagnostics:
        raise ValueError(f"rollouts of {r.policy!r} have no diagnostic {key!r} (available: {sorted(r.diagnostics)}); "
                         f"this figure needs a sliding-mode controller")
    return r.diagnostics[key][i]


def _check_index(r: Rollouts, i: int) -> None:
    if not 0 <= i < r.n_episodes:
        raise ValueError(f"episode index i must be in [0, {r.n_episodes}), got {i}")


def plot_states(r: Rollouts, i: int = 0, figure: str | None = None) -> Figure:
    """theta, theta_dot, x, x_dot against their references (theta_d = theta_dot_d = 0, x_d, x_dot_d).

    Args:
        r: recorded rollouts. i: episode index.
        figure: thesis figure number for the title (default: by task, :data:`THESIS_FIGURES`; ``""``: none).
    """
    _check_index(r, i)
    fig, ax = _figure(4, height=1.7)
    t = r.time
    names = [(r"$\theta$ [rad]", 0, None), (r"$\dot\theta$ [rad/s]", 1, None), ("x [m]", 2, 0),
             (r"$\dot x$ [m/s]", 3, 1)]
    for a, (label, j, ref) in zip(ax, names):
        a.plot(t, r.state[i, :, j], label="actual")
        a.plot(t, np.zeros_like(t) if ref is None else r.reference[i, :, ref], label="desired", **_REF_STYLE)
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[0].legend(loc="upper right")
    ax[-1].set_xlabel("t [s]")
    title = fig.suptitle(_title(_figure_number(r, "states", figure), "states and their references") + "\n"
                         + _caption(r, i))
    return _fit_layout(fig, title)


def plot_errors(r: Rollouts, i: int = 0, figure: str | None = None) -> Figure:
    """Tracking errors e1 = theta, e2 = theta_dot, e3 = x - x_d, e4 = x_dot - x_dot_d (the observation)."""
    _check_index(r, i)
    fig, ax = _figure(4, height=1.7)
    labels = [r"$e_1=\theta$ [rad]", r"$e_2=\dot\theta$ [rad/s]", r"$e_3=x-x_d$ [m]", r"$e_4=\dot x-\dot x_d$ [m/s]"]
    for j, (a, label) in enumerate(zip(ax, labels)):
        a.plot(r.time, r.observation[i, :, j])
        a.axhline(0.0, **_REF_STYLE)
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("t [s]")
    title = fig.suptitle(_title(_figure_number(r, "errors", figure), "tracking errors") + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def plot_control(r: Rollouts, i: int = 0, figure: str | None = None) -> Figure:
    """The applied force u(t) (N, after saturation); for a sliding-mode
    controller also its equivalent-control part u_eq (clipped to the plot)."""
    _check_index(r, i)
    fig, ax = _figure(1, height=3.2)
    a = ax[0]
    t = _steps(r)
    a.plot(t, r.force[i], label="u (applied)", linewidth=1.0)
    if "u_eq" in r.diagnostics:
        a.plot(t, np.clip(r.diagnostics["u_eq"][i], -60, 60), label=r"$u_{eq}$", linewidth=0.8, alpha=0.7)
        a.legend(loc="upper right")
    a.set_xlabel("t [s]")
    a.set_ylabel("u [N]")
    a.grid(alpha=0.3)
    title = fig.suptitle(_title(_figure_number(r, "control", figure), "control") + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def plot_surfaces(r: Rollouts, i: int = 0, figure: str | None = None) -> Figure:
    """The sliding surfaces S1 = c1 (e1 - z) + e2 and S2 = c2 e3 + e4 (decoupled SMC diagnostics)."""
    _check_index(r, i)
    fig, ax = _figure(2, height=1.9)
    t = _steps(r)
    for a, key in zip(ax, ("S1", "S2")):
        a.plot(t, _diag(r, key, i))
        a.axhline(0.0, **_REF_STYLE)
        a.set_ylabel(f"$S_{key[1]}$")
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("t [s]")
    title = fig.suptitle(_title(_figure_number(r, "surfaces", figure), "sliding surfaces S1 and S2") + "\n"
                         + _caption(r, i))
    return _fit_layout(fig, title)


def plot_theta_z(r: Rollouts, i: int = 0, figure: str | None = None) -> Figure:
    """The pole angle theta and the intermediate variable z = z_U sat(S2 / phi_z) it is steered to."""
    _check_index(r, i)
    fig, ax = _figure(1, height=3.2)
    a = ax[0]
    a.plot(r.time, r.state[i, :, 0], label=r"$\theta$")
    a.plot(_steps(r), _diag(r, "z", i), label="z", linestyle="--")
    a.set_xlabel("t [s]")
    a.set_ylabel("rad")
    a.legend(loc="upper right")
    a.grid(alpha=0.3)
    title = fig.suptitle(_title(_figure_number(r, "theta_z", figure), "pole angle and z") + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def plot_gain(r: Rollouts, i: int = 0, figure: str | None = None) -> Figure:
    """The switching gain used at each step (K_hat for an adaptive controller, K for a fixed one)."""
    _check_index(r, i)
    fig, ax = _figure(1, height=3.0)
    a = ax[0]
    a.plot(_steps(r), _diag(r, "K", i))
    a.set_xlabel("t [s]")
    a.set_ylabel(r"$\hat K$ [N]")
    a.grid(alpha=0.3)
    title = fig.suptitle(_title(_figure_number(r, "gain", figure), "adaptive gain") + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def plot_phase(r: Rollouts, i: int = 0, c1: float = 5.0, c2: float = 0.5, figure: str | None = None) -> Figure:
    """Phase planes with the sliding lines: theta against theta_dot with
    S1 = 0, i.e. theta_dot = -c1 (theta - z), drawn for z = 0; and
    e3 = x - x_d against e4 = x_dot - x_dot_d with S2 = 0, i.e. e4 = -c2 e3.

    Args:
        c1: slope of S1 in 1/s. c2: slope of S2 in 1/s (the controller's; thesis 5 and 0.5).
    """
    _check_index(r, i)
    fig, ax = _figure(1, 2, height=3.6, width=9.0)
    for a, (jx, jy), c, names in ((ax[0], (0, 1), c1, (r"$\theta$ [rad]", r"$\dot\theta$ [rad/s]", "1")),
                                  (ax[1], (2, 3), c2, (r"$e_3=x-x_d$ [m]", r"$e_4=\dot x-\dot x_d$ [m/s]", "2"))):
        px, py = r.observation[i, :, jx], r.observation[i, :, jy]
        a.plot(px, py, linewidth=0.9, label="trajectory")
        a.plot(px[0], py[0], "o", color="C2", label="start")
        lo, hi = np.nanmin(px), np.nanmax(px)
        pad = 0.1 * (hi - lo) + 1e-3
        line_x = np.array([lo - pad, hi + pad])
        a.plot(line_x, -c * line_x, **_REF_STYLE, label=f"$S_{names[2]}=0$" + (" (z = 0)" if jx == 0 else ""))
        ylo, yhi = np.nanmin(py), np.nanmax(py)
        ypad = 0.1 * (yhi - ylo) + 1e-3
        a.set_ylim(ylo - ypad, yhi + ypad)
        a.set_xlabel(names[0])
        a.set_ylabel(names[1])
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize="small")
    title = fig.suptitle(_title(_figure_number(r, "phase", figure), "phase planes and sliding lines of S1 and S2")
                         + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def plot_fixed_vs_adaptive(fixed: Rollouts, adaptive: Rollouts, i: int = 0) -> Figure:
    """Fixed against adaptive gain on the same episode (thesis III.21-III.23):
    the cart position of both with x_d (III.21), both controls (III.22), both gains (III.23)."""
    _check_index(fixed, i)
    _check_index(adaptive, i)
    if int(fixed.seeds[i]) != int(adaptive.seeds[i]) or fixed.task != adaptive.task:
        raise ValueError("fixed and adaptive must be rollouts of the same task and seeds")
    fig, ax = _figure(3, height=2.3)
    t, ts = fixed.time, _steps(fixed)
    ax[0].plot(t, fixed.reference[i, :, 0], label="$x_d$", **_REF_STYLE)
    ax[0].plot(t, fixed.state[i, :, 2], label=f"x, {fixed.policy} (fixed gain)")
    ax[0].plot(t, adaptive.state[i, :, 2], label=f"x, {adaptive.policy} (adaptive gain)")
    ax[0].set_ylabel("x [m]")
    ax[0].set_title("Thesis Fig. III.21: cart position", fontsize="medium")
    ax[1].plot(ts, fixed.force[i], label=fixed.policy, linewidth=0.9)
    ax[1].plot(ts, adaptive.force[i], label=adaptive.policy, linewidth=0.9)
    ax[1].set_ylabel("u [N]")
    ax[1].set_title("Thesis Fig. III.22: control signals", fontsize="medium")
    ax[2].plot(ts, _diag(fixed, "K", i), label=f"{fixed.policy}: K")
    ax[2].plot(ts, _diag(adaptive, "K", i), label=rf"{adaptive.policy}: $\hat K$")
    ax[2].set_ylabel("gain [N]")
    ax[2].set_title("Thesis Fig. III.23: adaptive and fixed gain", fontsize="medium")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper right", fontsize="small")
    ax[-1].set_xlabel("t [s]")
    title = fig.suptitle(f"Thesis Fig. III.21-III.23: fixed against adaptive gain\ntask {fixed.task}, scenario "
                 f"{fixed.scenario}, seed {int(fixed.seeds[i])}")
    return _fit_layout(fig, title)


def plot_overlay(runs: Mapping[str, Rollouts], i: int = 0, title: str | None = None) -> Figure:
    """Every policy's trajectory on episode ``i`` (the same seed): theta, x with
    x_d (or the error x - x_d if the reference moves, as the ramp does), and the force.

    Args:
        runs: label -> rollouts of the same task, scenario and seeds.
    """
    records = list(runs.items())
    if not records:
        raise ValueError("runs must hold at least one policy's rollouts")
    first = records[0][1]
    for _, r in records:
        _check_index(r, i)
        if int(r.seeds[i]) != int(first.seeds[i]) or r.task != first.task or r.scenario != first.scenario:
            raise ValueError("runs must be rollouts of the same task, scenario and seeds")
    fig, ax = _figure(3, height=2.3)
    # A moving reference (the ramp) is better read as the error x - x_d.
    moving = bool(np.nanmax(np.abs(first.reference[i, :, 1])) > 0)
    if not moving:
        ax[1].plot(first.time, first.reference[i, :, 0], label="$x_d$", **_REF_STYLE)
    else:
        ax[1].axhline(0.0, **_REF_STYLE)
    # A chattering force would hide the others: the forces are drawn from the
    # most to the least varying, each policy keeping its colour.
    variation = [np.nansum(np.abs(np.diff(r.force[i]))) for _, r in records]
    for k, (label, r) in enumerate(records):
        end = " (" + r.failure[i] + ")" if r.terminated[i] else ""
        ax[0].plot(r.time, r.state[i, :, 0], label=label + end, linewidth=1.0, color=f"C{k % 10}")
        ax[1].plot(r.time, r.error[i] if moving else r.state[i, :, 2], linewidth=1.0, color=f"C{k % 10}")
    for rank, k in enumerate(np.argsort(variation)[::-1]):
        label, r = records[k]
        ax[2].plot(_steps(r), r.force[i], linewidth=0.8, color=f"C{k % 10}", zorder=2 + rank,
                   alpha=0.5 if rank == 0 and len(records) > 1 else 0.9)
    ax[0].set_ylabel(r"$\theta$ [rad]")
    ax[1].set_ylabel("$x - x_d$ [m]" if moving else "x [m]")
    ax[2].set_ylabel("u [N]")
    fig.legend(*ax[0].get_legend_handles_labels(), loc="lower center", ncol=min(len(records), 7),
               fontsize="small")
    for a in ax:
        a.grid(alpha=0.3)
    ax[-1].set_xlabel("t [s]")
    title = fig.suptitle(title or f"All policies on one episode: task {first.task}, scenario {first.scenario}, "
                          f"seed {int(first.seeds[i])}")
    return _fit_layout(fig, title)


def plot_metric_bars(rows: Sequence[Mapping[str, Any]], metrics: Sequence[str], task: str | None = None,
                     log: Sequence[str] = ("control_energy", "chattering"), title: str | None = None) -> Figure:
    """A bar per policy (grouped by scenario) of each metric's mean over the
    seeds, with the standard deviation as error bar (none for the fractions
    ``success`` and ``settled``; on a log axis the bar stays above 10 % of the
    mean); one panel per metric. An infinite mean (some episode never settles)
    is a hatched bar to the panel's top marked "inf".

    Args:
        rows: summary rows (:func:`smc_gym.tables.summary_row`).
        metrics: metric names of :data:`smc_gym.metrics.METRICS` or :data:`~smc_gym.metrics.DERIVED`.
        task: keep only this task's rows (default: all rows, which should then be one task).
        log: metrics drawn on a log axis (they span decades across policies).
        title: figure title.
    """
    known = {**METRICS, **DERIVED}
    for m in metrics:
        if m not in known:
            raise ValueError(f"metrics must be names of {tuple(known)}, got {m!r}")
    rows = [r for r in rows if task is None or r["task"] == task]
    if not rows:
        raise ValueError(f"no rows for task {task!r}")
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    table = {(r["policy"], r["scenario"]): r for r in rows}
    cols = min(4, len(metrics))
    n_rows = math.ceil(len(metrics) / cols)
    fig, ax = _figure(n_rows, cols, height=2.6, width=3.3 * cols)
    handles = [_metric_panel(a, m, known[m], policies, scenarios, table, m in log) for a, m in zip(ax, metrics)]
    for a in ax[len(metrics):]:
        a.set_visible(False)
    fig.legend(handles[0], policies, loc="lower center", ncol=min(len(policies), 7), fontsize="small")
    episodes = rows[0].get("episodes", "?")
    title = fig.suptitle(title or f"Metrics per policy, task {rows[0]['task'] if task is None else task}: "
                          f"mean and std over {episodes} seeds")
    return _fit_layout(fig, title)


def _metric_panel(a: Any, m: str, info: Any, policies: Sequence[str], scenarios: Sequence[str],
                  table: Mapping[tuple[str, str], Mapping[str, Any]], log: bool) -> list[Any]:
    """One panel of :func:`plot_metric_bars`: metric ``m``'s bars per policy, grouped by scenario.
    Returns a legend handle per policy (its first bar).

    All the panel's bars are one ``bar`` call and their error bars one ``errorbar`` call (each
    call costs more than the drawing of its few bars); the bars keep policy-major order."""
    width = 0.8 / len(policies)
    x = np.arange(len(scenarios))
    fraction = m in ("success", "settled")
    means = np.array([[table.get((p, s), {}).get(f"{m}_mean", math.nan) for s in scenarios] for p in policies],
                     dtype=float)
    stds = np.array([[table.get((p, s), {}).get(f"{m}_std", math.nan) for s in scenarios] for p in policies],
                    dtype=float)
    finite = np.isfinite(means)
    shown = np.where(finite, means, np.nan)
    err = np.where(np.isfinite(stds) & finite & (not fraction), stds, 0.0)
    lower = np.minimum(err, 0.9 * np.abs(np.nan_to_num(shown))) if log else err
    pos = x[None, :] - 0.4 + width * (np.arange(len(policies))[:, None] + 0.5)
    colors = [f"C{k % 10}" for k in range(len(policies)) for _ in scenarios]
    bars = a.bar(pos.ravel(), shown.ravel(), width, color=colors)
    if not fraction:
        a.errorbar(pos.ravel(), shown.ravel(), yerr=np.vstack([lower.ravel(), err.ravel()]), fmt="none",
                   ecolor="k", capsize=2, elinewidth=0.8, label="_nolegend_")
    handles = [bars.patches[k * len(scenarios)] for k in range(len(policies))]
    top = float(np.nanmax(np.where(finite, shown + err, np.nan))) if finite.any() else 0.0
    top = max(top, 0.0)
    if log and top > 0:
        a.set_yscale("log")
    infinite = [(xi, k) for k in range(len(policies)) for xi in pos[k][np.isposinf(means[k])]]
    if infinite:
        height = top * 1.05 if top > 0 else 1.0
        for xi, k in infinite:
            a.bar(xi, height, width, color=f"C{k % 10}", alpha=0.35, hatch="//", edgecolor=f"C{k % 10}")
            a.annotate("inf", (xi, height), ha="center", va="bottom", fontsize="x-small")
    a.set_xticks(x, scenarios, fontsize="small")
    a.set_title(f"{info.label}" + (f" [{info.unit}]" if info.unit else ""), fontsize="medium")
    a.grid(alpha=0.3, axis="y")
    return handles


def thesis_figures(r: Rollouts, i: int = 0, c1: float = 5.0, c2: float = 0.5) -> dict[str, Figure]:
    """The single-rollout thesis figures for ``r``'s task (:data:`THESIS_FIGURES`):
    key -> figure. Needs the decoupled SMC's diagnostics (S1, S2, z, K)."""
    numbers = THESIS_FIGURES.get(r.task)
    if numbers is None:
        raise ValueError(f"the thesis has single-rollout figures for tasks {tuple(THESIS_FIGURES)}, not {r.task!r}")
    makers = {"states": plot_states, "errors": plot_errors, "surfaces": plot_surfaces, "control": plot_control,
              "theta_z": plot_theta_z, "gain": plot_gain}
    out = {key: makers[key](r, i) for key in numbers if key in makers}
    out["phase"] = plot_phase(r, i, c1=c1, c2=c2)
    return out


def plot_pendulum_states(r: Rollouts, i: int = 0, figure: str | None = None) -> Figure:
    """Chapter II: the pendulum's theta and theta_dot, real and set-point (0) (thesis II.12, II.18)."""
    _check_index(r, i)
    fig, ax = _figure(2, height=2.0)
    for a, j, label in ((ax[0], 0, r"$\theta$ [rad]"), (ax[1], 1, r"$\dot\theta$ [rad/s]")):
        a.plot(r.time, r.state[i, :, j], label="real")
        a.plot(r.time, np.zeros_like(r.time), label="set-point", **_REF_STYLE)
        a.set_ylabel(label)
        a.grid(alpha=0.3)
    ax[0].legend(loc="upper right")
    ax[-1].set_xlabel("t [s]")
    title = fig.suptitle(_title(figure, "pendulum position and speed, real and set-point") + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def plot_pendulum_errors(r: Rollouts, i: int = 0, figures: Sequence[str] = ()) -> Figure:
    """Chapter II: the errors e1 = theta - theta_d and e2 = theta_dot - theta_dot_d
    (thesis II.14 for both; II.20 and II.21, one each).

    Args:
        figures: one number for the whole figure, or one per panel (e1, e2).
    """
    _check_index(r, i)
    if len(figures) > 2:
        raise ValueError(f"figures must hold at most 2 numbers (one per panel), got {figures!r}")
    fig, ax = _figure(2, height=2.0)
    for k, (a, label) in enumerate(zip(ax, (r"$e_1=\theta$ [rad]", r"$e_2=\dot\theta$ [rad/s]"))):
        a.plot(r.time, r.observation[i, :, k])
        a.axhline(0.0, **_REF_STYLE)
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        if len(figures) == 2:
            a.set_title(_title(figures[k], f"error of the pendulum {('position', 'speed')[k]} $e_{k + 1}$"),
                        fontsize="medium")
    ax[-1].set_xlabel("t [s]")
    number = ", ".join(figures) or None
    title = fig.suptitle(_title(number, "pendulum position and speed errors") + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def plot_pendulum_phase(r: Rollouts, i: int = 0, c: float = 5.0, figure: str | None = None,
                        zoom_from: float = 2.0) -> Figure:
    """Chapter II: the phase plane (theta, theta_dot) with the sliding line
    S = c theta + theta_dot = 0 (thesis II.15, II.22); the right panel is the
    trajectory from ``zoom_from`` s on, where chattering along the line shows.

    Args:
        c: the surface's slope in 1/s (the controller's ``c``).
    """
    _check_index(r, i)
    fig, ax = _figure(1, 2, height=3.6, width=9.0)
    start = min(int(round(zoom_from / r.dt)), r.state.shape[1] - 1)
    for a, first, name in ((ax[0], 0, "whole episode"), (ax[1], start, f"from t = {zoom_from:g} s")):
        px, py = r.observation[i, first:, 0], r.observation[i, first:, 1]
        a.plot(px, py, linewidth=0.8, label="trajectory")
        a.plot(px[0], py[0], "o", color="C2", label="start" if first == 0 else f"t = {r.time[first]:g} s")
        lo, hi = np.nanmin(px), np.nanmax(px)
        pad = 0.1 * (hi - lo) + 1e-4
        line_x = np.array([lo - pad, hi + pad])
        a.plot(line_x, -c * line_x, **_REF_STYLE, label=f"sliding line $S = {c:g}\\theta + \\dot\\theta = 0$")
        ylo, yhi = np.nanmin(py), np.nanmax(py)
        ypad = 0.1 * (yhi - ylo) + 1e-4
        a.set_ylim(ylo - ypad, yhi + ypad)
        a.set_xlabel(r"$\theta$ [rad]")
        a.set_ylabel(r"$\dot\theta$ [rad/s]")
        a.set_title(name, fontsize="medium")
        a.grid(alpha=0.3)
        a.legend(loc="best", fontsize="small")
    title = fig.suptitle(_title(figure, "phase plane and sliding line") + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def plot_pendulum_surface(r: Rollouts, i: int = 0, figure: str | None = None) -> Figure:
    """Chapter II: the sliding surface S = c e1 + e2 over time (thesis II.16, II.23)."""
    _check_index(r, i)
    fig, ax = _figure(1, height=3.2)
    ax[0].plot(_steps(r), _diag(r, "S1", i), linewidth=0.9)
    ax[0].axhline(0.0, **_REF_STYLE)
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("S [rad/s]")
    ax[0].grid(alpha=0.3)
    title = fig.suptitle(_title(figure, "sliding surface S") + "\n" + _caption(r, i))
    return _fit_layout(fig, title)


def chapter2_figures(r: Rollouts, switching: str, i: int = 0, c: float = 5.0) -> dict[str, Figure]:
    """Chapter II's figures of one run of the pendulum-alone SMC with ``switching``
    (``"sign"``: II.12-II.17, ``"sat"``: II.18-II.24): key -> figure, keys as
    :data:`THESIS_II_FIGURES`. Needs the sliding-mode diagnostics (S1, K)."""
    return {key: make() for key, make in chapter2_figure_makers(r, switching, i, c).items()}


def chapter2_figure_makers(r: Rollouts, switching: str, i: int = 0, c: float = 5.0) -> dict[str, Any]:
    """As :func:`chapter2_figures`, the figures not yet drawn: key -> function of no argument."""
    numbers = THESIS_II_FIGURES.get(switching)
    if numbers is None:
        raise ValueError(f"switching must be one of {tuple(THESIS_II_FIGURES)}, got {switching!r}")
    one = {key: ", ".join(n) for key, n in numbers.items()}
    # Partials of module functions, not closures: they pickle, so worker processes can draw them.
    return {
        "states": partial(plot_pendulum_states, r, i, figure=one["states"]),
        "control": partial(plot_control, r, i, figure=one["control"]),
        "errors": partial(plot_pendulum_errors, r, i, figures=numbers["errors"]),
        "phase": partial(plot_pendulum_phase, r, i, c=c, figure=one["phase"]),
        "surface": partial(plot_pendulum_surface, r, i, figure=one["surface"]),
        "gain": partial(plot_gain, r, i, figure=one["gain"]),
    }


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 100) -> Path:
    """Save ``fig`` as PNG atomically (temp file, then rename)."""
    return atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=dpi), binary=True)


__all__ = [
    "THESIS_FIGURES", "THESIS_II_FIGURES", "chapter2_figure_makers", "chapter2_figures", "plot_control",
    "plot_errors", "plot_fixed_vs_adaptive", "plot_gain", "plot_metric_bars", "plot_overlay",
    "plot_pendulum_errors", "plot_pendulum_phase", "plot_pendulum_states", "plot_pendulum_surface", "plot_phase",
    "plot_states", "plot_surfaces", "plot_theta_z", "save_figure", "thesis_figures",
]
