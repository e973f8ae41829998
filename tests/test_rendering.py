"""Rendering: the pygame window of render_mode="human" (headless, SDL's dummy
driver), the error without pygame, Gymnasium's RecordVideo mp4, the
side-by-side GIF frames and writer, and baselines/animate.py end to end."""

import builtins
import importlib
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import DependencyNotInstalled

import smc_gym  # noqa: F401  (registers the envs)
from smc_gym import rendering
from smc_gym.controllers import BASELINES
from smc_gym.evaluation import compare
from smc_gym.rendering import CART, HEIGHT, WIDTH, draw_frame

REPO = Path(__file__).resolve().parent.parent
ANIMATE = REPO / "baselines" / "animate.py"


# --------------------------------------------------------------- the window

def test_human_mode_shows_the_frames_in_a_pygame_window_of_their_size(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    pygame = pytest.importorskip("pygame")
    human = gym.make("SmcCartPole-square-v0", render_mode="human")
    reference = gym.make("SmcCartPole-square-v0", render_mode="rgb_array")
    try:
        human.reset(seed=3)
        reference.reset(seed=3)
        for k in range(4):
            surface = pygame.display.get_surface()
            assert surface is not None and surface.get_size() == (WIDTH, HEIGHT)
            shown = pygame.surfarray.array3d(surface).transpose(1, 0, 2)
            np.testing.assert_array_equal(shown, reference.render(), err_msg=f"after {k} steps")
            action = np.array([0.3], np.float32)
            human.step(action)
            reference.step(action)
        assert pygame.display.get_init()
    finally:
        human.close()
        reference.close()
    assert not pygame.display.get_init()   # close() quit the display


def test_viewer_close_before_any_frame_is_harmless(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    pytest.importorskip("pygame")
    viewer = rendering.Viewer()
    assert not viewer.is_open
    viewer.close()
    assert not viewer.is_open


def test_human_mode_without_pygame_names_the_render_extra(monkeypatch):
    real_import = builtins.__import__

    def import_without_pygame(name, *args, **kwargs):
        if name == "pygame" or name.startswith("pygame."):
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", import_without_pygame)
    env = gym.make("SmcCartPole-stabilise-v0", render_mode="human")
    with pytest.raises(DependencyNotInstalled, match=r"smc-gym\[render\]"):
        env.reset(seed=0)   # the first human render
    env.close()


@pytest.mark.slow
def test_import_and_rgb_array_rendering_do_not_load_pygame_or_moviepy():
    code = ("import sys, gymnasium as gym, smc_gym\n"
            "env = gym.make('SmcCartPole-stabilise-v0', render_mode='rgb_array'); env.reset(seed=0)\n"
            "assert env.render().shape == (400, 600, 3)\n"
            "print(sorted(m for m in ('pygame', 'moviepy') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


# ---------------------------------------------------------------- the video

@pytest.mark.slow
def test_record_video_writes_an_mp4_with_one_frame_per_step(tmp_path):
    pytest.importorskip("moviepy")
    iio = pytest.importorskip("imageio.v3")
    env = gym.wrappers.RecordVideo(gym.make("SmcCartPole-track-v0", render_mode="rgb_array", horizon=0.5),
                                   str(tmp_path / "videos"), episode_trigger=lambda _: True, disable_logger=True)
    policy = BASELINES["asmc"](env.unwrapped)
    obs, _ = env.reset(seed=0)
    first = env.unwrapped.render()
    state, steps, done = None, 0, False
    while not done:
        action, state = policy.predict(obs, state, np.array([steps == 0]))
        obs, _, terminated, truncated, _ = env.step(action)
        steps += 1
        done = terminated or truncated
    env.close()
    assert steps == 50 and not terminated
    videos = sorted((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 0
    frames = list(iio.imiter(videos[0]))
    # RecordVideo keeps the reset frame and one per step; moviepy may round the last frame away.
    assert abs(len(frames) - (steps + 1)) <= 1
    assert frames[0].shape == (HEIGHT, WIDTH, 3)
    # Lossy, but the decoded first frame is the rendered one.
    assert np.abs(frames[0].astype(int) - first.astype(int)).mean() < 8


# ------------------------------------------------------- frames and the GIF

def test_draw_frame_camera_puts_that_position_at_the_centre():
    frame = draw_frame((0.0, 0.0, 1.0, 0.0), 0.0, 0.0, 0.5, camera=1.0)
    cart_cols = np.nonzero(np.all(frame == CART, axis=-1))[1]
    assert abs(cart_cols.mean() - WIDTH / 2) < 1.5
    followed = draw_frame((0.0, 0.0, 1.0, 0.0), 0.0, 0.0, 0.5)   # camera on x_d = 0: the cart 1 m right
    cart_cols = np.nonzero(np.all(followed == CART, axis=-1))[1]
    assert abs(cart_cols.mean() - (WIDTH / 2 + rendering.SCALE)) < 1.5


def test_fixed_camera_centres_a_span_that_fits_and_declines_one_that_does_not():
    assert rendering.fixed_camera([np.array([-2.0, 1.0]), np.array([2.0, np.nan])]) == 0.0
    assert rendering.fixed_camera([np.array([0.0, 5.5])]) is None   # > 6 m view - 2 x 0.5 m margin
    assert rendering.fixed_camera([np.array([np.nan])]) is None


def test_side_by_side_lays_panels_in_a_row_under_distinct_titles():
    frames = [draw_frame((0.2 * i, 0.0, 0.0, 0.0), 0.0, 1.0, 0.5) for i in range(3)]
    image = rendering.side_by_side(frames, ["asmc", "lqr", "ppo"], title_height=28, gap=4)
    assert image.shape == (28 + HEIGHT, 3 * WIDTH + 2 * 4, 3)
    for i, frame in enumerate(frames):
        left = i * (WIDTH + 4)
        np.testing.assert_array_equal(image[28:, left:left + WIDTH], frame)
        assert (image[:28, left:left + WIDTH] < 100).all(axis=-1).any()   # dark text in the title bar
    assert not np.array_equal(image[:28, :WIDTH], image[:28, WIDTH + 4:2 * WIDTH + 4])
    small = rendering.side_by_side(frames, ["a", "b", "c"], panel_width=150)
    assert small.shape == (28 + 100, 3 * 150 + 2 * 4, 3)


@pytest.mark.parametrize("kwargs, match", [
    ({"titles": ["one"]}, "titles"), ({"panel_width": 8}, "panel_width"), ({"frames": []}, "frames")])
def test_side_by_side_rejects_bad_arguments(kwargs, match):
    args = {"frames": [np.zeros((40, 60, 3), np.uint8)] * 2, "titles": ["a", "b"], **kwargs}
    with pytest.raises(ValueError, match=match):
        rendering.side_by_side(**args)


def test_write_gif_round_trips_drawn_frames_exactly(tmp_path):
    from PIL import Image

    frames = [draw_frame((0.1 * k, 0.0, 0.2 * k, 0.0), 0.5 * k, 0.1 * k, 0.5) for k in range(5)]
    path = rendering.write_gif(tmp_path / "clip.gif", frames, fps=10)
    with Image.open(path) as gif:
        assert gif.n_frames == 5 and gif.info["duration"] == 100 and gif.info["loop"] == 0
        for k, frame in enumerate(frames):
            gif.seek(k)
            # the drawings' flat colours all fit the palette: nothing is lost
            np.testing.assert_array_equal(np.asarray(gif.convert("RGB")), frame)


def test_write_gif_failing_midway_leaves_no_file(tmp_path):
    frames = [draw_frame((0.0,) * 4, 0.0, 0.0, 0.5), np.zeros((10, 10, 3), np.uint8)]
    with pytest.raises(ValueError, match="size"):
        rendering.write_gif(tmp_path / "clip.gif", frames, fps=10)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="fps"):
        rendering.write_gif(tmp_path / "clip.gif", frames[:1], fps=0)


def push_right(observation, state=None, episode_start=None, deterministic=True):
    return np.ones((len(np.atleast_2d(observation)), 1), np.float32), state


class PushRight:
    predict = staticmethod(push_right)


def test_after_a_failure_the_last_state_stays_on_screen_and_the_title_says_so():
    r = compare({"push": PushRight()}, "stabilise", n_episodes=1, seed=0)["push"]
    length = int(r.length[0])
    assert r.terminated[0] and length < 300
    late = [length, length + 20]
    frames = list(rendering.rollout_frames(r, late, camera=0.0))
    np.testing.assert_array_equal(frames[0][60:], frames[1][60:])   # below the time readout: frozen
    assert not np.array_equal(frames[0][:60], frames[1][:60])       # the clock runs on
    assert rendering._title("push", r, 0, length * r.dt) == f"push ({r.failure[0]} at {length * r.dt:.1f} s)"
    assert rendering._title("push", r, 0, (length - 1) * r.dt) == "push"


@pytest.mark.slow
def test_animation_frames_have_one_panel_per_policy():
    rollouts = compare({"asmc": BASELINES["asmc"], "lqr": BASELINES["lqr"]}, "stabilise", n_episodes=1, seed=5)
    frames = list(rendering.animation_frames(rollouts, [0, 50, 100], panel_width=120))
    assert len(frames) == 3
    assert all(f.shape == (28 + 80, 2 * 120 + 4, 3) for f in frames)


# ---------------------------------------------------------------- the script

def load_animate():
    return importlib.import_module("smc_gym.commands.animate")


@pytest.mark.parametrize("args, message", [
    (["--task", "swing-up"], "--task"),
    (["--policies", "asmc,pid"], "unknown --policies value 'pid'"),
    (["--policies", ","], "--policies"),
    (["--fps", "0"], "--fps"),
    (["--every", "0"], "--every"),
    (["--seconds", "-1"], "--seconds"),
    (["--start", "20"], "--start"),
    (["--panel-width", "4"], "--panel-width"),
    (["--out", "/proc/nope/clip.gif"], "--out"),
    (["--out", "clip.png"], "--out"),
    (["--models", "/nonexistent/models"], "--models"),
])
def test_bad_flags_exit_2_naming_the_flag_before_any_rollout(args, message, capsys, monkeypatch, tmp_path):
    animate = load_animate()

    def no_rollouts(*_, **__):
        raise AssertionError("the rollouts started before the arguments were checked")

    monkeypatch.setattr(animate, "compare", no_rollouts)
    base = ["--task", "stabilise", "--policies", "asmc", "--out", str(tmp_path / "a.gif")]
    with pytest.raises(SystemExit) as exit_info:
        animate.main([*base, *args])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "a.gif").exists()


def test_the_default_policies_are_asmc_lqr_and_ppo_where_the_package_ships_a_ppo_for_the_task(tmp_path):
    # balance has no shipped PPO: the default leaves ppo out there rather than refusing the task
    # (found by tests/test_fuzz_cli.py: --task=balance alone exited 2, "no PPO checkpoint").
    animate = load_animate()
    for task, expected in (("square", ["asmc", "lqr", "ppo"]), ("balance", ["asmc", "lqr"])):
        args = animate.parse_args(["--task", task, "--out", str(tmp_path / f"{task}.gif")])
        assert args.policies == expected and list(args.checkpoints) == expected[2:], task
    with pytest.raises(SystemExit):  # asked for by name, it is still refused
        animate.parse_args(["--task", "balance", "--policies", "ppo", "--out", str(tmp_path / "b.gif")])


@pytest.mark.slow
def test_missing_ppo_checkpoint_exits_2_in_a_subprocess(tmp_path):
    models = tmp_path / "models"
    (models / "ppo" / "track" / "seed0").mkdir(parents=True)  # the user's ppo, on another task only
    (models / "ppo" / "track" / "seed0" / "model.zip").write_bytes(b"not loaded: the check comes first")
    out = subprocess.run([sys.executable, str(ANIMATE), "--task", "square", "--policies", f"asmc,ppo@{models}",
                          "--models", str(models), "--out", str(tmp_path / "a.gif")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert f"no ppo@{models} checkpoint for task 'square' with seed 0" in out.stderr, out.stderr
    assert "Traceback" not in out.stderr and not (tmp_path / "a.gif").exists()


@pytest.mark.slow
def test_a_two_second_clip_has_the_right_frame_count_and_panel_width(tmp_path):
    from PIL import Image

    out = tmp_path / "figures" / "clip.gif"
    result = subprocess.run([sys.executable, str(ANIMATE), "--task", "square", "--policies", "asmc,lqr,ppo",
                             "--seed", "7", "--seconds", "2", "--every", "10", "--fps", "20",
                             "--panel-width", "120", "--out", str(out)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    with Image.open(out) as gif:
        assert gif.n_frames == 21                    # t = 0, 0.1, ..., 2.0 s
        assert gif.size == (3 * 120 + 2 * 4, 28 + 80)
        assert gif.info["duration"] == 50
    assert sorted(p.name for p in out.parent.iterdir()) == ["clip.gif"]   # no temporary file left
