"""smc_gym.checkpoints: where checkpoints are found (the layout, which folder wins, the labels the
commands form from it), the cached load, and the errors for a folder that is not a checkpoint."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from smc_gym import checkpoints
from smc_gym.checkpoints import SHIPPED_ROOT, algorithm_of, find, load, search_order, seed_folder

OBS = np.random.default_rng(3).normal(size=(5, 4)).astype(np.float32)
SHIPPED_SEEDS = (0, 1, 2)  # every shipped algorithm has these seeds on the chapter III tasks (smc_gym/pretrained/)


def _fake(folder: Path) -> Path:
    """A folder that find() takes for a checkpoint (find never opens the zip)."""
    folder.mkdir(parents=True)
    (folder / "model.zip").write_bytes(b"not a zip: find does not read it")
    return folder


def _seeds(found) -> dict[str, dict[int, tuple[str, bool]]]:
    return {algo: {k: (str(c.folder), c.shipped) for k, c in seeds.items()} for algo, seeds in found.items()}


@pytest.fixture
def models(tmp_path) -> Path:
    """A user's models/ with checkpoints, and folders that are not checkpoints."""
    root = tmp_path / "models"
    for algo, seed in (("ppo", 10), ("ppo", 0), ("ppo", 2), ("sac", 1), ("td3", 4)):
        _fake(root / algo / "square" / f"seed{seed}")
    (root / "ppo" / "square" / "seed3").mkdir()  # no model.zip
    (root / "ppo" / "square" / "model.zip").write_bytes(b"")  # not in a seed<k>/ folder
    _fake(root / "square")  # <models>/<task>/model.zip: not a layout
    _fake(root / "ppo" / "square" / "seedling")  # not seed<digits>
    _fake(root / "sac" / "track" / "seed0")  # another task
    return root


def test_find_reads_the_seed_folders_of_a_users_models(models):
    found = find("square", models, shipped=False)
    assert _seeds(found) == {"ppo": {k: (str(models / "ppo" / "square" / f"seed{k}"), False) for k in (0, 2, 10)},
                             "sac": {1: (str(models / "sac" / "square" / "seed1"), False)}}
    assert list(found["ppo"]) == [0, 2, 10]  # seeds as numbers, increasing
    # Every folder name, the evaluation's algorithms first in their order, then the others by name.
    assert list(find("square", models, shipped=False, algorithms=None)) == ["ppo", "sac", "td3"]
    assert list(find("track", models, shipped=False)) == ["sac"]
    assert find("stabilise", models, shipped=False) == {}
    assert find("square", models / "nowhere", shipped=False) == {}
    assert seed_folder(models, "ppo", "square", 2) == models / "ppo" / "square" / "seed2"


def test_a_users_algorithm_replaces_all_the_shipped_seeds_of_it(tmp_path):
    _fake(tmp_path / "sac" / "square" / "seed7")
    found = find("square", tmp_path)  # replace="algorithm", the evaluation's rule
    assert _seeds(found)["sac"] == {7: (str(tmp_path / "sac" / "square" / "seed7"), False)}
    for algo in ("ppo", "ppo-dr"):
        assert _seeds(found)[algo] == {k: (str(SHIPPED_ROOT / algo / "square" / f"seed{k}"), True)
                                       for k in SHIPPED_SEEDS}
    assert list(found) == ["ppo", "sac", "ppo-dr"]  # the evaluation's table order


def test_a_users_seed_replaces_only_the_shipped_one_of_that_seed(tmp_path):
    _fake(tmp_path / "ppo" / "square" / "seed1")
    _fake(tmp_path / "sac" / "square" / "seed5")
    _fake(tmp_path / "td3" / "square" / "seed0")
    found = find("square", tmp_path, replace="seed", algorithms=None)
    assert {k: c.shipped for k, c in found["ppo"].items()} == {0: True, 1: False, 2: True}
    assert found["ppo"][1].folder == tmp_path / "ppo" / "square" / "seed1"
    assert {k: c.shipped for k, c in found["sac"].items()} == {0: True, 1: True, 2: True, 5: False}
    # The robustness study's names and order: the user's first, then the shipped, each by algorithm, then seed.
    assert [c.name for c in search_order(found)] == [
        "ppo-seed1", "sac-seed5", "td3-seed0",
        "ppo-seed0", "ppo-seed2", "ppo-dr-seed0", "ppo-dr-seed1", "ppo-dr-seed2", "sac-seed0", "sac-seed1",
        "sac-seed2"]
    assert [algorithm_of(n) for n in ("ppo-dr-seed2", "sac-seed10", "lqr")] == ["ppo-dr", "sac", "lqr"]


def test_find_rejects_a_bad_task_or_rule(models):
    with pytest.raises(ValueError, match="task must be one of .* got 'sqaure'"):
        find("sqaure", models)
    with pytest.raises(ValueError, match=r"replace must be one of \('algorithm', 'seed'\), got 'first'"):
        find("square", models, replace="first")


def test_the_robustness_command_puts_models_first_and_takes_only_models_when_given(tmp_path, monkeypatch):
    from smc_gym.commands.robustness import resolve_policies

    monkeypatch.chdir(tmp_path)
    _fake(Path("models") / "ppo" / "track" / "seed0")
    said: list[str] = []
    default = resolve_policies(None, ["track"], None, said.append)["track"]
    assert default["ppo-seed0"] == str(Path("models") / "ppo" / "track" / "seed0")
    assert default["ppo-seed1"] == str(SHIPPED_ROOT / "ppo" / "track" / "seed1")
    assert [n for n in default if "-seed" in n][:3] == ["ppo-seed0", "ppo-seed1", "ppo-seed2"]
    _fake(tmp_path / "mine" / "sac" / "track" / "seed3")
    alone = resolve_policies(None, ["track"], tmp_path / "mine", said.append)["track"]
    assert [n for n in alone if "-seed" in n] == ["sac-seed3"] and said == []


def test_the_animation_takes_the_seed0_ppo_of_models_or_the_shipped_one(tmp_path):
    from smc_gym.commands.animate import find_checkpoint

    assert find_checkpoint("square", None) == SHIPPED_ROOT / "ppo" / "square" / "seed0"
    _fake(tmp_path / "ppo" / "square" / "seed0")
    assert find_checkpoint("square", tmp_path) == tmp_path / "ppo" / "square" / "seed0"
    with pytest.raises(FileNotFoundError, match=f"no PPO checkpoint for task 'track' with seed 0 in {tmp_path}"):
        find_checkpoint("track", tmp_path)


@pytest.fixture
def copied(tmp_path) -> Path:
    """A shipped checkpoint (PPO with its normalisation) copied into a user's layout."""
    folder = seed_folder(tmp_path / "models", "ppo", "stabilise", 0)
    shutil.copytree(SHIPPED_ROOT / "ppo" / "stabilise" / "seed0", folder)
    return folder


@pytest.mark.slow  # loads torch and SB3
def test_a_second_load_is_the_same_object_and_reads_no_file(copied):
    first = load(copied)
    assert load(copied) is first and load(copied / "model.zip") is first and load(copied.parent / "seed0") is first
    zip_path = copied / "model.zip"
    st = zip_path.stat()
    # Garbage of the same size and modification time: a load that read the file again would fail.
    zip_path.write_bytes(b"\0" * st.st_size)
    os.utime(zip_path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert load(copied) is first
    # A new modification time: the file is read again (and here it is no zip any more).
    os.utime(zip_path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    with pytest.raises(Exception, match="zip"):
        load(copied)
    shutil.copyfile(SHIPPED_ROOT / "ppo" / "stabilise" / "seed0" / "model.zip", zip_path)
    again = load(copied)
    assert again is not first
    np.testing.assert_array_equal(again.predict(OBS)[0], first.predict(OBS)[0])


@pytest.mark.slow  # loads torch and SB3
def test_changed_statistics_are_read_again(copied):
    first = load(copied)
    stats = copied / "vecnormalize.npz"
    st = stats.stat()
    os.utime(stats, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    again = load(copied)
    assert again is not first and np.array_equal(again.obs_mean, first.obs_mean)
    stats.unlink()  # model.yaml records its checksum: a folder that lost it is damaged, not raw
    with pytest.raises(checkpoints.CheckpointError, match=f"^{stats} is damaged: it is missing"):
        load(copied)
    info = copied / "model.yaml"
    info.write_text(info.read_text().split("sha256:")[0])  # no checksums: raw observations go to the network
    raw = load(copied)
    assert first.obs_mean is not None and raw.obs_mean is None


@pytest.mark.slow  # loads torch and SB3
def test_the_pretrained_one_liner_is_the_found_folder_loaded():
    found = find("track", algorithms=("sac",))["sac"][1]
    assert checkpoints.pretrained("track", algo="sac", seed=1) is load(found.folder)
    with pytest.raises(FileNotFoundError, match=r"no shipped sac checkpoint for task 'track' with seed 4 "
                                                 r"\(shipped: \['seed0', 'seed1', 'seed2'\]\)"):
        checkpoints.pretrained("track", algo="sac", seed=4)


@pytest.mark.parametrize("where", ["nothing", "models", "models/ppo/stabilise"])
def test_a_folder_that_is_no_checkpoint_names_its_path_and_the_layout(tmp_path, copied, where):
    path = tmp_path / where
    with pytest.raises(FileNotFoundError) as error:
        load(path)
    message = str(error.value)
    problem = "no such file or folder" if where == "nothing" else "it holds no model.zip"
    assert message.startswith(f"no model at {path}: {problem}; a checkpoint is a folder holding model.zip")
    assert "<models>/<algo>/<task>/seed<k>/model.zip" in message
