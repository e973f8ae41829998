"""Figures: each draws the recorded data (checked against the arrays), carries
its thesis figure number, draws the sliding lines with the controller's slopes,
and saves a PNG that loads as an image, without pyplot (headless)."""

import math
import subprocess
import sys

import numpy as np
import pytest

from smc_gym.controllers import BASELINES
from smc_gym.evaluation import DEFAULT_SEED, compare, make_env
from smc_gym.tables import summarise

plotting = pytest.importorskip("smc_gym.plotting")

X0 = [-0.5, 0.0, 0.5, 0.0]


@pytest.fixture(scope="module")
def stabilise():
    return run_one(BASELINES["asmc"], "stabilise", "nominal", 2, initial_state=X0,
                   env_kwargs={"horizon": 3.0}, label="asmc")


@pytest.fixture(scope="module")
def square():
    return compare({k: BASELINES[k] for k in ("smc", "asmc", "lqr")}, "square", "nominal", 1,
                   env_kwargs={"horizon": 25.0})


def run_one(factory, task, scenario, n_episodes, seed=DEFAULT_SEED, label=None, **kwargs):
    """One controller's episodes, labelled with its name unless ``label`` says otherwise."""
    policy = factory(make_env(task))
    label = policy.name if label is None else label
    return compare({label: policy}, task, scenario, n_episodes, seed, **kwargs)[label]


def suptitle(fig):
    return fig.get_suptitle()


@pytest.mark.slow
def test_states_figure_draws_the_states_and_references(stabilise):
    fig = plotting.plot_states(stabilise, 1)
    assert suptitle(fig).startswith("Thesis Fig. III.2, III.3")
    axes = fig.axes
    for j, a in enumerate(axes):
        actual, desired = a.lines[0], a.lines[1]
        np.testing.assert_array_equal(actual.get_ydata(), stabilise.state[1, :, j])
        expected = np.zeros(stabilise.time.size) if j < 2 else stabilise.reference[1, :, j - 2]
        np.testing.assert_array_equal(desired.get_ydata(), expected)
    assert "seed 1001" in suptitle(fig)


@pytest.mark.slow
def test_thesis_figure_numbers_per_task(stabilise):
    figs = plotting.thesis_figures(stabilise, 0)
    numbers = {key: suptitle(f).split(":")[0] for key, f in figs.items()}
    assert numbers == {"states": "Thesis Fig. III.2, III.3", "surfaces": "Thesis Fig. III.4",
                       "control": "Thesis Fig. III.5", "phase": "Thesis Fig. III.6", "theta_z": "Thesis Fig. III.7",
                       "gain": "Thesis Fig. III.8"}
    track = run_one(BASELINES["asmc"], "track", "nominal", 1, env_kwargs={"horizon": 1.0})
    titles = [suptitle(f) for f in plotting.thesis_figures(track, 0).values()]
    for number in ("III.9-III.12", "III.13-III.15", "III.16", "III.17", "III.18", "III.19", "III.20"):
        assert any(t.startswith(f"Thesis Fig. {number}:") for t in titles), number


@pytest.mark.slow
def test_surfaces_z_gain_and_control_draw_the_diagnostics(stabilise):
    r = stabilise
    fig = plotting.plot_surfaces(r)
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), r.diagnostics["S1"][0])
    np.testing.assert_array_equal(fig.axes[1].lines[0].get_ydata(), r.diagnostics["S2"][0])
    fig = plotting.plot_theta_z(r)
    np.testing.assert_array_equal(fig.axes[0].lines[1].get_ydata(), r.diagnostics["z"][0])
    assert np.nanmax(np.abs(r.diagnostics["z"][0])) <= 0.9425  # |z| <= z_U
    fig = plotting.plot_gain(r)
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), r.diagnostics["K"][0])
    fig = plotting.plot_control(r)
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), r.force[0])
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_xdata(), r.time[:-1])


def test_phase_plane_sliding_lines_have_the_controllers_slopes(stabilise):
    fig = plotting.plot_phase(stabilise, 0, c1=5.0, c2=0.5)
    left, right = fig.axes
    for a, slope, (jx, jy) in ((left, -5.0, (0, 1)), (right, -0.5, (2, 3))):
        traj = a.lines[0]
        np.testing.assert_array_equal(traj.get_xdata(), stabilise.observation[0, :, jx])
        np.testing.assert_array_equal(traj.get_ydata(), stabilise.observation[0, :, jy])
        line = a.lines[2]
        x, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
        assert (y[1] - y[0]) / (x[1] - x[0]) == pytest.approx(slope)
        assert y[0] == pytest.approx(slope * x[0])  # through the origin (z = 0)


@pytest.mark.slow
def test_fixed_against_adaptive_gain(square):
    fig = plotting.plot_fixed_vs_adaptive(square["smc"], square["asmc"])
    titles = [a.get_title() for a in fig.axes]
    assert [t.split(":")[0] for t in titles] == ["Thesis Fig. III.21", "Thesis Fig. III.22", "Thesis Fig. III.23"]
    gains = fig.axes[2].lines
    assert np.all(np.asarray(gains[0].get_ydata()) == 10.0)  # the fixed gain
    k_hat = np.asarray(gains[1].get_ydata())
    assert k_hat.min() < k_hat.max()  # the adaptive one moves
    with pytest.raises(ValueError, match="no diagnostic 'K'"):
        plotting.plot_fixed_vs_adaptive(square["lqr"], square["asmc"])


@pytest.mark.slow
def test_overlay_has_every_policy_on_the_same_seed(square):
    fig = plotting.plot_overlay(square)
    labels = [line.get_label() for line in fig.axes[0].lines]
    assert labels == ["smc", "asmc", "lqr"]
    for line, r in zip(fig.axes[1].lines[1:], square.values()):
        np.testing.assert_array_equal(line.get_ydata(), r.state[0, :, 2])
    other = run_one(BASELINES["smc"], "square", "nominal", 1, seed=5, env_kwargs={"horizon": 1.0})
    with pytest.raises(ValueError, match="same task, scenario and seeds"):
        plotting.plot_overlay({"a": square["smc"], "b": other})


@pytest.mark.slow
def test_metric_bars_are_the_means_with_std_error_bars(square):
    rows = summarise(square)
    fig = plotting.plot_metric_bars(rows, ["rmse_x", "settled", "control_energy"])
    a = fig.axes[0]
    heights = [p.get_height() for p in a.patches]
    assert heights == pytest.approx([row["rmse_x_mean"] for row in rows])
    assert a.get_title() == "RMSE x-x_d [m]"
    assert fig.axes[2].get_yscale() == "log"
    with pytest.raises(ValueError, match="metrics must be names of"):
        plotting.plot_metric_bars(rows, ["speed"])
    rows[0]["rmse_x_mean"] = math.inf  # an infinite mean is drawn hatched and labelled, not dropped
    fig = plotting.plot_metric_bars(rows, ["rmse_x"])
    assert any(t.get_text() == "inf" for t in fig.axes[0].texts)


@pytest.mark.slow
def test_saved_png_loads_as_an_image(stabilise, tmp_path):
    from matplotlib.image import imread

    path = plotting.save_figure(plotting.plot_states(stabilise), tmp_path / "f.png", dpi=50)
    image = imread(path)
    width, height = plotting.plot_states(stabilise).get_size_inches() * 50
    assert image.shape[:2] == (round(height), round(width)) and image.shape[2] in (3, 4)
    assert image.std() > 0.01  # not a blank canvas
    assert [p.name for p in tmp_path.iterdir()] == ["f.png"]


@pytest.mark.slow
def test_figures_need_no_pyplot_and_no_display():
    code = ("import sys, smc_gym.plotting as p; from smc_gym.evaluation import compare; "
            "from smc_gym.controllers import BASELINES; "
            "r = compare({'asmc': BASELINES['asmc']}, 'stabilise', 'none', 1, env_kwargs={'horizon': 0.5})['asmc']; "
            "import io; p.plot_phase(r).savefig(io.BytesIO(), format='png'); "
            "sys.exit(1 if 'matplotlib.pyplot' in sys.modules else 0)")
    env = {"PATH": "/usr/bin:/bin", "MPLBACKEND": "", "HOME": "/tmp"}
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr


def test_bad_arguments(stabilise):
    with pytest.raises(ValueError, match=r"episode index i must be in \[0, 2\), got 5"):
        plotting.plot_states(stabilise, 5)
    lqr = run_one(BASELINES["lqr"], "stabilise", "none", 1, env_kwargs={"horizon": 0.2})
    with pytest.raises(ValueError, match="no diagnostic 'S1'"):
        plotting.plot_surfaces(lqr)
    with pytest.raises(ValueError, match="single-rollout figures for tasks"):
        plotting.thesis_figures(run_one(BASELINES["asmc"], "square", "none", 1, env_kwargs={"horizon": 0.2}))


def _drawn_texts(a, renderer):
    """A panel's drawn tick labels, axis labels, offset texts and title, as boxes (pixels)."""
    boxes = [a.xaxis.get_tightbbox(renderer), a.yaxis.get_tightbbox(renderer)]
    if a.title.get_text():
        boxes.append(a.title.get_window_extent(renderer))
    return [b for b in boxes if b is not None]


def _overlap(a, b, tolerance=1.0):
    return (min(a.x1, b.x1) - max(a.x0, b.x0) > tolerance) and (min(a.y1, b.y1) - max(a.y0, b.y0) > tolerance)


def _assert_laid_out(fig):
    """Nothing clipped by the figure's edge, no text over another panel or its texts, the suptitle and
    the figure legends over no panel: what a layout must give, checked on matplotlib's own measures
    of what it draws."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    edge = fig.bbox
    panels = [a for a in fig.axes if a.get_visible()]
    texts = {k: _drawn_texts(a, renderer) for k, a in enumerate(panels)}
    extra = [text.get_window_extent(renderer) for text in fig.texts]  # the suptitle is a figure text
    extra += [legend.get_window_extent(renderer) for legend in fig.legends]
    for box in [b for boxes in texts.values() for b in boxes] + extra:
        assert edge.x0 - 1 <= box.x0 and box.x1 <= edge.x1 + 1 and edge.y0 - 1 <= box.y0 and box.y1 <= edge.y1 + 1, \
            f"{box} leaves the figure {edge}"
    for k, a in enumerate(panels):
        for j, b in enumerate(panels):
            if j != k:
                area = b.get_window_extent(renderer)
                assert not any(_overlap(box, area) for box in texts[k]), f"panel {k}'s texts over panel {j}"
                assert not any(_overlap(p, q) for p in texts[k] for q in texts[j]), f"panels {k} and {j}'s texts"
        area = a.get_window_extent(renderer)
        assert not any(_overlap(box, area) or any(_overlap(box, t) for t in texts[k]) for box in extra), \
            f"the suptitle or a figure legend over panel {k}"


@pytest.mark.slow
def test_every_figure_fits_its_texts_without_clipping_or_overlap(stabilise, square):
    rows = summarise(square)
    figures = {**plotting.thesis_figures(stabilise, 0), "errors": plotting.plot_errors(stabilise),
               "fixed_vs_adaptive": plotting.plot_fixed_vs_adaptive(square["smc"], square["asmc"]),
               "overlay": plotting.plot_overlay(square),
               "bars": plotting.plot_metric_bars(rows, ["success", "rmse_x", "rmse_theta", "max_abs_theta", "settled",
                                                        "settling_time_settled", "control_energy", "chattering"]),
               "bars_hidden_panel": plotting.plot_metric_bars(rows, ["rmse_x", "settled", "control_energy",
                                                                     "chattering", "success"])}
    figures.update({f"chapter2_{key}": fig for key, fig in plotting.chapter2_figures(stabilise, "sat").items()})
    assert len(figures) == 17
    for name, fig in figures.items():
        assert fig.get_layout_engine() is None, name  # fitted once, not at every draw
        try:
            _assert_laid_out(fig)
        except AssertionError as error:
            raise AssertionError(f"{name}: {error}") from error
