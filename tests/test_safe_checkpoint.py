"""Loading a checkpoint runs no code from it (smc_gym.safe_checkpoint, smc_gym.checkpoints.load).

The converted shipped folders give, bit for bit, the actions Stable-Baselines3's own (unpickling)
load gave before the conversion (tests/data/shipped_actions.npz, written by
``python train/convert_safe.py --reference`` on the folders that still had their .pkl). Payloads
planted in a vecnormalize.pkl and in model.zip's ``:serialized:`` fields never run without the
opt-in, and do run with SB3's own load, so their absence means something. Damaged files get one
line naming them.
"""

from __future__ import annotations

import base64
import json
import pickle
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from smc_gym.checkpoints import SHIPPED_ROOT, check, load
from smc_gym.safe_checkpoint import CheckpointError, UntrustedCheckpointError, pickled_global

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "tests" / "data" / "shipped_actions.npz"
SOURCE = SHIPPED_ROOT / "ppo" / "stabilise" / "seed0"
OBS = np.random.default_rng(11).normal(scale=(0.5, 2.0, 2.0, 2.0), size=(32, 4)).astype(np.float32)


class Payload:
    """Unpickled, it writes ``marker``: the code a hostile pickle runs."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return exec, (f"open({str(self.marker)!r}, 'w').write('ran')",)


def _encoded(obj) -> str:
    return base64.b64encode(pickle.dumps(obj)).decode()


def _rewrite_data(zip_path: Path, change) -> None:
    """Rewrite ``zip_path`` with its ``data`` JSON changed by ``change(data)``, every other entry as it was."""
    with zipfile.ZipFile(zip_path) as z:
        entries = {name: z.read(name) for name in z.namelist()}
    data = json.loads(entries["data"])
    change(data)
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(zip_path, "w") as z:
        for name, raw in entries.items():
            z.writestr(name, raw)


def _user_folder(tmp_path: Path, name: str) -> Path:
    """A copy of a shipped PPO model as a user's folder: model.zip and a model.yaml without checksums."""
    folder = tmp_path / name
    folder.mkdir()
    shutil.copyfile(SOURCE / "model.zip", folder / "model.zip")
    (folder / "model.yaml").write_text(yaml.safe_dump({"algo": "ppo", "sb3_class": "PPO",
                                                       "env_id": "SmcCartPole-stabilise-v0"}))
    return folder


def _assert_refusal(error: pytest.ExceptionInfo, path: Path) -> None:
    message = str(error.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    assert "trust=True" in message and "--trust-checkpoints" in message


# ------------------------------------------------------------------ the shipped checkpoints


# The algorithms whose folders were trained with a pickled vecnormalize.pkl and converted (ppo-pos was saved as
# data from the start).
CONVERTED = ("ppo", "sac", "ppo-dr")


@pytest.mark.slow  # 27 loads
def test_every_converted_shipped_checkpoint_gives_the_actions_of_sb3s_own_load():
    with np.load(REFERENCE, allow_pickle=False) as reference:
        expected = {k: reference[k] for k in reference.files}
    obs = expected.pop("observations")
    shipped = sorted(p.parent.relative_to(SHIPPED_ROOT).as_posix() for algo in CONVERTED
                     for p in (SHIPPED_ROOT / algo).glob("*/seed*/model.zip"))
    assert sorted(expected) == shipped and len(shipped) == 27
    saturated = 0
    for name in shipped:
        folder = SHIPPED_ROOT / name
        assert not (folder / "vecnormalize.pkl").exists() and (folder / "vecnormalize.npz").is_file()
        actions, _ = load(folder).predict(obs)
        assert actions.dtype == np.float32 and np.array_equal(actions, expected[name]), name
        assert np.unique(actions).size > 20, name  # the observations exercise the network, not one corner
        saturated += int(np.any(np.abs(actions) == 1.0))
    assert saturated > 0  # and some reach the clip (PPO) or tanh's saturation (SAC)


def test_each_shipped_checkpoint_records_the_checksums_of_what_loading_reads():
    for zip_path in sorted(SHIPPED_ROOT.glob("*/*/seed*/model.zip")):
        info = yaml.safe_load((zip_path.parent / "model.yaml").read_text())
        assert sorted(info["sha256"]) == ["model.zip", "vecnormalize.npz"], zip_path.parent
        check(zip_path.parent)  # every checksum holds, every file reads as data


# ------------------------------------------------------------------ planted payloads


def test_a_payload_in_vecnormalize_pkl_never_runs_without_the_opt_in(tmp_path):
    folder = _user_folder(tmp_path, "pkl")
    marker = tmp_path / "ran-pkl"
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(Payload(marker)))
    for attempt in (load, check):
        with pytest.raises(UntrustedCheckpointError) as error:
            attempt(folder)
        _assert_refusal(error, folder / "vecnormalize.pkl")
        assert "a pickled VecNormalize" in str(error.value)
        assert not marker.exists()
    # The opt-in unpickles it: the payload runs (so its absence above is the loader's doing), and
    # what it returned is no VecNormalize.
    with pytest.raises(AttributeError):
        load(folder, trust=True)
    assert marker.read_text() == "ran"


def test_a_payload_in_a_serialized_field_of_model_zip_is_never_unpickled(tmp_path):
    """``learning_rate`` is a field the safe path does not need: the folder loads with and without the
    opt-in, the payload never runs; SB3's own load runs it."""
    from stable_baselines3 import PPO

    folder = _user_folder(tmp_path, "zip")
    marker = tmp_path / "ran-zip"

    def plant(data):
        data["learning_rate"][":serialized:"] = _encoded(Payload(marker))

    _rewrite_data(folder / "model.zip", plant)
    expected = load(SOURCE).network
    for trust in (False, True):
        policy = load(folder, trust=trust)
        assert not marker.exists()
        raw = np.random.default_rng(0).normal(size=(8, 4)).astype(np.float32)
        np.testing.assert_array_equal(policy.model.predict(raw, deterministic=True)[0],
                                      expected.predict(raw, deterministic=True)[0])
    with pytest.raises(AssertionError, match="learning rate schedule"):  # SB3 unpickles every :serialized: field,
        PPO.load(folder / "model.zip", device="cpu")  # then finds no schedule in what the payload returned
    assert marker.read_text() == "ran"


def test_a_payload_in_the_policy_class_is_refused_without_the_opt_in(tmp_path):
    folder = _user_folder(tmp_path, "policy-class")
    marker = tmp_path / "ran-class"

    def plant(data):
        data["policy_class"][":serialized:"] = _encoded(Payload(marker))

    _rewrite_data(folder / "model.zip", plant)
    for attempt in (load, check):
        with pytest.raises(UntrustedCheckpointError) as error:
            attempt(folder)
        _assert_refusal(error, folder / "model.zip")
        assert "not a plain class reference" in str(error.value)
    assert not marker.exists()
    with pytest.raises(Exception):  # noqa: B017  (SB3's load fails on what the payload returned)
        load(folder, trust=True)
    assert marker.read_text() == "ran"


def test_the_pickle_reader_names_a_class_reference_and_nothing_else():
    from stable_baselines3.common.policies import ActorCriticPolicy

    for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1):
        assert pickled_global(base64.b64encode(pickle.dumps(ActorCriticPolicy, protocol=protocol)).decode()) \
            == "stable_baselines3.common.policies.ActorCriticPolicy", protocol
    assert pickled_global(_encoded(Payload(Path("x")))) is None
    assert pickled_global(_encoded((ActorCriticPolicy, ActorCriticPolicy))) is None
    assert pickled_global(_encoded({"a": 1})) is None
    assert pickled_global("not base64 !") is None
    assert pickled_global(base64.b64encode(b"\x80\x05garbage").decode()) is None


# ------------------------------------------------------------------ damaged files


def test_a_truncated_user_model_zip_is_one_line_naming_it(tmp_path):
    folder = _user_folder(tmp_path, "truncated")
    raw = (folder / "model.zip").read_bytes()
    (folder / "model.zip").write_bytes(raw[: len(raw) // 2])
    for attempt in (load, check):
        with pytest.raises(CheckpointError) as error:
            attempt(folder)
        message = str(error.value)
        assert message.startswith(f"{folder / 'model.zip'} is damaged: ")
        assert "\n" not in message
    # A complete zip without the data entry (what SB3 reports as a KeyError).
    with zipfile.ZipFile(folder / "model.zip", "w") as z:
        z.writestr("policy.pth", b"")
    with pytest.raises(CheckpointError, match=r"is damaged: it has no 'data' entry"):
        load(folder)


def test_a_corrupted_shipped_file_fails_its_checksum(tmp_path):
    folder = tmp_path / "seed0"
    shutil.copytree(SOURCE, folder)
    zip_path = folder / "model.zip"
    raw = bytearray(zip_path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    zip_path.write_bytes(bytes(raw))
    with pytest.raises(CheckpointError) as error:
        load(folder)
    assert str(error.value).startswith(f"{zip_path} is damaged: its sha256 is ")
    assert "model.yaml records" in str(error.value)
    shutil.copyfile(SOURCE / "model.zip", zip_path)
    stats = folder / "vecnormalize.npz"
    stats.write_bytes(stats.read_bytes()[:100])
    with pytest.raises(CheckpointError, match=f"^{stats} is damaged: its sha256 is "):
        load(folder)


def test_damaged_files_without_checksums_name_themselves(tmp_path):
    folder = _user_folder(tmp_path, "nosum")
    shutil.copyfile(SOURCE / "vecnormalize.npz", folder / "vecnormalize.npz")
    load(folder)
    stats = folder / "vecnormalize.npz"
    stats.write_bytes(stats.read_bytes()[:100])
    with pytest.raises(CheckpointError, match=f"^{stats} is damaged: not a readable .npz"):
        load(folder)
    stats.unlink()

    def garbage_weights(path: Path) -> None:
        with zipfile.ZipFile(path) as z:
            entries = {name: z.read(name) for name in z.namelist()}
        entries["policy.pth"] = b"not torch"
        with zipfile.ZipFile(path, "w") as z:
            for name, raw in entries.items():
                z.writestr(name, raw)

    garbage_weights(folder / "model.zip")
    with pytest.raises(CheckpointError, match=r"model.zip is damaged: its policy.pth does not load as the weights"):
        load(folder)


# ------------------------------------------------------------------ other algorithms, built safely


def _fresh(algo: str):
    """An untrained model of ``algo`` with small nets, and observations for it."""
    import stable_baselines3
    from torch import nn

    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    env = SmcSB3VecEnv("SmcCartPole-track-v0", 2, seed=0)
    if algo == "DQN":
        import gymnasium as gym
        from stable_baselines3.common.vec_env import DummyVecEnv

        env = DummyVecEnv([lambda: gym.make("CartPole-v1")])
        return stable_baselines3.DQN("MlpPolicy", env, policy_kwargs={"net_arch": [16]}, seed=0, device="cpu")
    if algo == "RecurrentPPO":
        sb3_contrib = pytest.importorskip("sb3_contrib")
        return sb3_contrib.RecurrentPPO("MlpLstmPolicy", env, seed=0, device="cpu", n_steps=16, batch_size=16,
                                        policy_kwargs={"net_arch": [8], "lstm_hidden_size": 8})
    kwargs = {"PPO-relu": {"net_arch": {"pi": [16, 8], "vf": [8]}, "activation_fn": nn.ReLU},
              "SAC-elu": {"net_arch": [16], "activation_fn": nn.ELU}}.get(algo, {"net_arch": [16]})
    cls = getattr(stable_baselines3, algo.split("-")[0])
    return cls("MlpPolicy", env, policy_kwargs=kwargs, seed=0, device="cpu")


@pytest.mark.parametrize("algo", ["A2C", "PPO-relu", "SAC-elu", "TD3", "DDPG", "DQN"])
def test_a_standard_policy_of_each_algorithm_loads_safely_with_its_own_actions(tmp_path, algo):
    model = _fresh(algo)
    folder = tmp_path / algo
    folder.mkdir()
    model.save(folder / "model.zip")
    check(folder)
    policy = load(folder)
    assert type(policy.network) is type(model.policy)
    obs = np.random.default_rng(1).normal(size=(16, 4)).astype(np.float32)
    expected, _ = model.predict(obs, deterministic=True)
    actions, _ = policy.predict(obs)
    if algo == "DQN":
        np.testing.assert_array_equal(actions, expected)
    else:
        np.testing.assert_array_equal(actions, np.clip(expected.astype(np.float32), -1.0, 1.0))


def test_a_recurrent_ppo_loads_safely_and_carries_its_lstm_state(tmp_path):
    model = _fresh("RecurrentPPO")
    model.save(tmp_path / "model.zip")
    policy = load(tmp_path / "model.zip")
    assert policy.recurrent and policy.name == "RecurrentPPO"
    obs = np.random.default_rng(2).normal(size=(5, 3, 4)).astype(np.float32)
    ours = theirs = None
    starts = np.ones(3, dtype=bool)
    for step in obs:
        a, ours = policy.predict(step, state=ours, episode_start=starts)
        b, theirs = model.predict(step, state=theirs, episode_start=starts, deterministic=True)
        np.testing.assert_array_equal(a, np.clip(b.astype(np.float32), -1.0, 1.0))
        assert all(np.array_equal(x, y) for x, y in zip(ours, theirs))
        starts = np.zeros(3, dtype=bool)


def test_a_custom_policy_class_needs_the_opt_in(tmp_path):
    from custom_policy import CustomPolicy
    from stable_baselines3 import PPO

    from smc_gym.sb3_vec_env import SmcSB3VecEnv

    model = PPO(CustomPolicy, SmcSB3VecEnv("SmcCartPole-track-v0", 2, seed=0),
                policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    model.save(tmp_path / "model.zip")
    with pytest.raises(UntrustedCheckpointError) as error:
        load(tmp_path)
    _assert_refusal(error, tmp_path / "model.zip")
    assert "its policy class custom_policy.CustomPolicy" in str(error.value)
    with pytest.raises(ValueError, match="cannot tell the algorithm .* write sb3_class into model.yaml"):
        load(tmp_path, trust=True)  # SB3's own load needs the algorithm: a custom class does not say
    (tmp_path / "model.yaml").write_text("sb3_class: PPO\n")
    policy = load(tmp_path, trust=True)  # SB3's own load, which imports the class
    obs = OBS[:4]
    np.testing.assert_array_equal(policy.predict(obs)[0], np.clip(model.predict(obs, deterministic=True)[0], -1, 1))


def test_a_policy_kwarg_object_outside_the_known_classes_needs_the_opt_in(tmp_path):
    folder = _user_folder(tmp_path, "kwargs")

    def plant(data):
        data["policy_kwargs"] = {":type:": "<class 'dict'>", ":serialized:": _encoded({}), "net_arch": [64, 64],
                                 "activation_fn": "<class 'mypackage.layers.Cube'>"}

    _rewrite_data(folder / "model.zip", plant)
    with pytest.raises(UntrustedCheckpointError, match=r"policy_kwargs\['activation_fn'\] is an object") as error:
        load(folder)
    _assert_refusal(error, folder / "model.zip")


# ------------------------------------------------------------------ the commands


def _models_with_pickle(tmp_path: Path, marker: Path) -> Path:
    folder = tmp_path / "models" / "ppo" / "stabilise" / "seed0"
    folder.parent.mkdir(parents=True)
    _user_folder(folder.parent, "seed0")
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(Payload(marker)))
    return folder


def _one_error_line(capsys, prog: str) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"{prog}: error: "), err
    return err[0]


@pytest.mark.parametrize("command", ["evaluate", "robustness", "animate", "check-horizon"])
def test_each_command_refuses_a_pickle_in_one_line_before_any_work(tmp_path, capsys, command):
    from smc_gym.commands import animate, evaluate, robustness
    from smc_gym.training import check_horizon

    marker = tmp_path / "ran"
    folder = _models_with_pickle(tmp_path, marker)
    (folder / "config.yaml").write_text(yaml.safe_dump({"env_id": "SmcCartPole-stabilise-v0"}))
    models = str(tmp_path / "models")
    out = tmp_path / "out"
    argv = {"evaluate": ["--models", models, "--no-shipped", "--tasks", "stabilise", "--policies", f"ppo@{models}",
                         "--scenarios", "none", "--episodes", "1", "--no-figures", "--out", str(out)],
            "robustness": ["--models", models, "--tasks", "stabilise", "--policies", f"ppo-seed0@{models}", "--quick",
                           "--no-figures", "--out", str(out)],
            "animate": ["--models", models, "--task", "stabilise", "--policies", f"asmc,ppo@{models}",
                        "--out", str(out / "a.gif")],
            "check-horizon": [str(folder), "--episodes", "1"]}[command]
    main = {"evaluate": evaluate.main, "robustness": robustness.main, "animate": animate.main,
            "check-horizon": check_horizon.main}[command]
    try:
        status = main(argv)
    except SystemExit as exit_:  # animate's argument check exits through argparse
        status = exit_.code
    assert status == 2
    line = _one_error_line(capsys, {"check-horizon": "check_horizon.py"}.get(command, f"{command}.py"))
    assert str(folder / "vecnormalize.pkl") in line and "--trust-checkpoints" in line
    assert not marker.exists() and not (out / "summary.csv").exists()


def test_check_horizon_names_a_truncated_model_in_one_line(tmp_path, capsys):
    from smc_gym.training import check_horizon

    folder = _user_folder(tmp_path, "seed0")
    (folder / "config.yaml").write_text(yaml.safe_dump({"env_id": "SmcCartPole-stabilise-v0"}))
    raw = (folder / "model.zip").read_bytes()
    (folder / "model.zip").write_bytes(raw[:1000])
    assert check_horizon.main([str(folder), "--episodes", "1"]) == 2
    line = _one_error_line(capsys, "check_horizon.py")
    assert f"{folder / 'model.zip'} is damaged" in line


def test_the_conversion_turns_a_pickled_folder_into_one_that_loads_without_the_opt_in(tmp_path, capsys):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from smc_gym.sb3_vec_env import SmcSB3VecEnv
    from smc_gym.training import convert_safe

    env = VecNormalize(SmcSB3VecEnv("SmcCartPole-track-v0", 2, seed=0), norm_reward=False)
    env.reset()
    for _ in range(50):
        env.step(np.random.default_rng(0).uniform(-1, 1, size=(2, 1)).astype(np.float32))
    model = PPO("MlpPolicy", env, policy_kwargs={"net_arch": [8]}, seed=0, device="cpu")
    folder = tmp_path / "mine"
    folder.mkdir()
    model.save(folder / "model.zip")
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(env))  # what SB3 and RL Zoo save
    (folder / "model.yaml").write_text("# mine\nalgo: ppo\nsb3_class: PPO\n")
    with pytest.raises(UntrustedCheckpointError):
        load(folder)
    trusted = load(folder, trust=True).predict(OBS)[0]
    assert convert_safe.main([str(folder)]) == 0
    assert "the same actions as SB3's own load" in capsys.readouterr().out
    assert not (folder / "vecnormalize.pkl").exists()
    info = (folder / "model.yaml").read_text()
    assert info.startswith("# mine\nalgo: ppo\n") and sorted(yaml.safe_load(info)["sha256"]) == [
        "model.zip", "vecnormalize.npz"]
    np.testing.assert_array_equal(load(folder).predict(OBS)[0], trusted)
    np.testing.assert_array_equal(trusted, np.clip(model.predict(env.normalize_obs(OBS), deterministic=True)[0],
                                                   -1, 1))


def test_loading_builds_no_optimiser_and_imports_no_torch_dynamo():
    # Building one of torch's optimisers imports torch._dynamo (about a second in every worker);
    # a loaded policy only predicts, and keeps the optimiser's class as the checkpoint states it.
    import subprocess
    import sys

    code = (
        "import sys, numpy as np, torch\n"
        "from smc_gym.checkpoints import SHIPPED_ROOT, load\n"
        "for algo in ('ppo', 'sac'):\n"
        "    policy = load(SHIPPED_ROOT / algo / 'square' / 'seed0')\n"
        "    policy.predict(np.zeros((3, 4)))\n"
        "    net = policy.network\n"
        "    parts = [net] if algo == 'ppo' else [net.actor, net.critic]  # where SB3 builds its optimisers\n"
        "    assert all(p.optimizer is None and p.optimizer_class is torch.optim.Adam for p in parts), algo\n"
        "print('torch._dynamo' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "False"
