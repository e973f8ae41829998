"""TrainedPolicy's direct forward pass gives exactly SB3's ``model.predict(obs, deterministic=True)``.

Checked on every shipped checkpoint (PPO, SAC, PPO-DR), on
fresh untrained PPO and SAC networks (other weights, other layer sizes), on
the observations of a real rollout and on wide random ones (so that the
action clip and SAC's tanh saturate), batched and single.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = sorted((ROOT / "smc_gym" / "pretrained").glob("*/*/seed*/model.zip"))


def _observations(task: str) -> np.ndarray:
    """Observations of a real episode (the LQR baseline on ``task``) and wide random ones."""
    from smc_gym.controllers import BASELINES
    from smc_gym.evaluation import compare

    r = compare({"lqr": BASELINES["lqr"]}, task, n_episodes=6, record_diagnostics=False)["lqr"]
    visited = r.observation[:, : int(r.length.min()) + 1 : 7].reshape(-1, 4).astype(np.float64)
    wide = np.random.default_rng(3).normal(scale=(1.0, 5.0, 5.0, 5.0), size=(300, 4))
    return np.concatenate([visited, wide])


def _module_calls(policy, call) -> tuple[object, int]:
    """``call()``'s result and how many ``nn.Module`` calls of the policy's network it made."""
    calls = []
    hooks = [m.register_forward_pre_hook(lambda *_: calls.append(1)) for m in policy.network.modules()]
    try:
        return call(), len(calls)
    finally:
        for hook in hooks:
            hook.remove()


def _assert_same_as_sb3(policy, obs: np.ndarray, functional: bool = True) -> None:
    """``functional``: the direct pass must run the layers as functions (no module call)."""
    assert policy._forward is not None, f"{policy!r}: no direct forward pass"
    normalised = policy.normalize(obs)
    if policy.frame_stack > 1:
        _assert_stacked_same_as_sb3(policy, normalised, obs, functional)
        return
    expected, _ = policy.model.predict(normalised, deterministic=True)
    direct, module_calls = _module_calls(policy, lambda: policy._forward(normalised))
    assert (module_calls == 0) == functional, f"{policy!r}: {module_calls} module calls"
    assert direct.dtype == expected.dtype and direct.shape == expected.shape
    assert np.array_equal(direct, expected)
    single_expected, _ = policy.model.predict(normalised[0], deterministic=True)
    single = policy._forward(normalised[0])
    assert single.shape == single_expected.shape == (1,)
    assert np.array_equal(single, single_expected)
    # And through the public predict, with its [-1, 1] clip.
    action, state = policy.predict(obs, state="kept")
    assert state == "kept"
    assert action.dtype == np.float32
    assert np.array_equal(action, np.clip(expected.astype(np.float32), -1.0, 1.0))


def _assert_stacked_same_as_sb3(policy, normalised: np.ndarray, obs: np.ndarray, functional: bool) -> None:
    """A frame-stacked policy: its network inputs are histories (here: windows of consecutive normalised
    observations, oldest first, as VecFrameStack holds them), and its predict builds them from a fresh state."""
    k, d = policy.frame_stack, normalised.shape[-1]
    windows = np.lib.stride_tricks.sliding_window_view(normalised, k, axis=0)  # (n - k + 1, d, k)
    histories = np.ascontiguousarray(windows.transpose(0, 2, 1).reshape(-1, k * d), dtype=np.float32)
    expected, _ = policy.model.predict(histories, deterministic=True)
    direct, module_calls = _module_calls(policy, lambda: policy._forward(histories))
    assert (module_calls == 0) == functional and np.array_equal(direct, expected)
    action, state = policy.predict(obs, episode_start=np.ones(len(obs), dtype=bool))
    fresh = np.zeros((len(obs), k * d), dtype=np.float32)
    fresh[:, -d:] = normalised
    assert np.array_equal(state, fresh)
    expected, _ = policy.model.predict(fresh, deterministic=True)
    assert action.dtype == np.float32 and np.array_equal(action, np.clip(expected.astype(np.float32), -1.0, 1.0))


@pytest.mark.slow
@pytest.mark.parametrize("zip_path", SHIPPED, ids=[str(p.parent.relative_to(ROOT / "smc_gym" / "pretrained"))
                                                    for p in SHIPPED])
def test_direct_forward_equals_sb3_predict_on_every_shipped_checkpoint(zip_path):
    from smc_gym.checkpoints import load

    policy = load(zip_path.parent)
    task = zip_path.parent.parent.name
    _assert_same_as_sb3(policy, _observations(task))


def test_every_shipped_algorithm_is_checked():
    from smc_gym.checkpoints import SHIPPED_ALGORITHMS

    algos = {p.parent.parent.parent.name for p in SHIPPED}
    assert algos == set(SHIPPED_ALGORITHMS), algos


@pytest.mark.parametrize("algo", ["PPO", "SAC"])
def test_direct_forward_equals_sb3_predict_on_fresh_networks(algo):
    import stable_baselines3

    from smc_gym.controllers.trained import TrainedPolicy
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    env = SmcSB3VecEnv("SmcCartPole-track-v0", 2, seed=0)
    model = getattr(stable_baselines3, algo)("MlpPolicy", env, policy_kwargs={"net_arch": [16, 8]}, seed=1,
                                             device="cpu")
    obs = _observations("track")
    _assert_same_as_sb3(TrainedPolicy(model, name=algo), obs)
    rng = np.random.default_rng(0)
    normalised = TrainedPolicy(model, rng.normal(size=4), rng.uniform(0.5, 4.0, size=4), clip_obs=5.0, name=algo)
    _assert_same_as_sb3(normalised, obs)


@pytest.mark.parametrize("algo", ["PPO", "SAC"])
def test_an_actor_with_another_activation_runs_its_modules_with_the_same_numbers(algo):
    import stable_baselines3
    from torch import nn

    from smc_gym.controllers.trained import TrainedPolicy
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    env = SmcSB3VecEnv("SmcCartPole-track-v0", 2, seed=0)
    model = getattr(stable_baselines3, algo)("MlpPolicy", env, seed=2, device="cpu",
                                             policy_kwargs={"net_arch": [16], "activation_fn": nn.ELU})
    _assert_same_as_sb3(TrainedPolicy(model, name=algo), _observations("track"), functional=False)


def test_a_policy_without_a_direct_path_falls_back_to_sb3_predict():
    from stable_baselines3 import PPO

    from smc_gym.controllers.trained import TrainedPolicy
    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    model = PPO("MlpPolicy", SmcSB3VecEnv("SmcCartPole-track-v0", 2, seed=0), use_sde=True,
                policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    policy = TrainedPolicy(model, name="PPO-gSDE")
    assert policy._forward is None
    obs = _observations("track")[:20]
    expected, _ = model.predict(obs, deterministic=True)
    assert np.array_equal(policy.predict(obs)[0], np.clip(expected.astype(np.float32), -1.0, 1.0))


@pytest.mark.parametrize("algo", ["ppo", "ppo-dr", "sac", "ppo-pos", "ppo-rarl"])
def test_a_loaded_network_is_the_one_sb3_loads(algo):
    """The safe loader rebuilds the policy from model.zip's plain fields, without PPO's orthogonal
    initialisation (the loaded weights overwrite it): its class, saved constructor parameters and
    weights are those of SB3's own (unpickling) load."""
    import stable_baselines3
    import torch

    from smc_gym.checkpoints import SHIPPED_ALGORITHMS, load

    folder = ROOT / "smc_gym" / "pretrained" / algo / "track" / "seed1"
    ours = load(folder).network
    theirs = getattr(stable_baselines3, SHIPPED_ALGORITHMS[algo]).load(folder / "model.zip", device="cpu").policy
    assert type(ours) is type(theirs) and not ours.training
    saved = [{k: v for k, v in m._get_constructor_parameters().items() if k != "lr_schedule"}
             for m in (ours, theirs)]  # lr_schedule: a bound method of each policy
    assert saved[0] == saved[1]
    mine, sb3 = ours.state_dict(), theirs.state_dict()
    assert mine.keys() == sb3.keys()
    assert all(torch.equal(mine[k], sb3[k]) for k in mine)
