"""smc_gym.checkpoints: where checkpoints are found (the layout, the labels: a user's checkpoint under
its own, never a shipped one), what under a user's folder is no checkpoint, the cached load, and the
errors for a folder that is not a checkpoint."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from smc_gym import checkpoints
from smc_gym.checkpoints import (
    SHIPPED_ROOT,
    algorithm_of,
    find,
    load,
    search_order,
    seed_folder,
    split_label,
    user_label,
)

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


def test_find_reads_the_seed_folders_of_a_users_models_under_their_own_labels(models):
    found = find("square", models, shipped=False)
    mine = user_label("ppo", models)
    assert mine == f"ppo@{models}"
    assert _seeds(found) == {
        mine: {k: (str(models / "ppo" / "square" / f"seed{k}"), False) for k in (0, 2, 10)},
        f"sac@{models}": {1: (str(models / "sac" / "square" / "seed1"), False)},
        f"td3@{models}": {4: (str(models / "td3" / "square" / "seed4"), False)}}
    assert list(found[mine]) == [0, 2, 10]  # seeds as numbers, increasing
    assert list(find("square", models, shipped=False, algorithms=("td3",))) == [f"td3@{models}"]
    assert list(find("track", models, shipped=False)) == [f"sac@{models}"]
    assert find("stabilise", models, shipped=False) == {}
    assert find("square", models / "nowhere", shipped=False) == {}
    assert seed_folder(models, "ppo", "square", 2) == models / "ppo" / "square" / "seed2"


def test_a_users_ppo_never_replaces_or_takes_the_shipped_label(tmp_path, monkeypatch):
    # Today's default output of `smc-gym train` in the current folder: models/ppo/track/seed0.
    monkeypatch.chdir(tmp_path)
    _fake(Path("models") / "ppo" / "track" / "seed0")
    _fake(Path("models") / "myppo" / "track" / "seed3")
    found = find("track", checkpoints.USER_MODELS)
    assert list(found) == ["ppo", "sac", "ppo-dr", "ppo-pos", "ppo-rarl", "myppo@models", "ppo@models"]
    for algo in ("ppo", "sac", "ppo-dr", "ppo-pos", "ppo-rarl"):  # every shipped seed kept, from the package
        assert _seeds(found)[algo] == {k: (str(SHIPPED_ROOT / algo / "track" / f"seed{k}"), True)
                                       for k in SHIPPED_SEEDS}
    assert _seeds(found)["ppo@models"] == {0: (str(Path("models") / "ppo" / "track" / "seed0"), False)}
    # The robustness study's names and order: the shipped first, then the user's, each by name, then seed.
    assert [c.name for c in search_order(found)] == [
        "ppo-seed0", "ppo-seed1", "ppo-seed2", "ppo-dr-seed0", "ppo-dr-seed1", "ppo-dr-seed2",
        "ppo-pos-seed0", "ppo-pos-seed1", "ppo-pos-seed2", "ppo-rarl-seed0", "ppo-rarl-seed1", "ppo-rarl-seed2",
        "sac-seed0", "sac-seed1", "sac-seed2",
        "myppo-seed3@models", "ppo-seed0@models"]
    assert [algorithm_of(n) for n in ("ppo-dr-seed2", "sac-seed10", "lqr", "ppo-seed0@models", "x-seed1@/a-seed2")] \
        == ["ppo-dr", "sac", "lqr", "ppo@models", "x@/a-seed2"]
    assert checkpoints.folder_text("./models/") == "models" and split_label("ppo@/a/b") == ("ppo", "/a/b")


def test_a_bare_name_is_the_users_only_where_nothing_else_has_it():
    known = ["smc", "ppo", "myppo@models", "ppo@models"]
    assert checkpoints.resolve_label("myppo", known) == "myppo@models"
    assert checkpoints.resolve_label("ppo", known) == "ppo"  # the shipped one, never the user's
    assert checkpoints.resolve_label("ppo@models", known) == "ppo@models"
    with pytest.raises(ValueError, match=r"unknown --policies value 'mypo' \(did you mean 'myppo'\?\)"):
        checkpoints.resolve_label("mypo", known)


def test_what_is_not_a_checkpoint_under_a_users_folder_is_listed_with_its_reason(models):
    (models / "p@q" / "square" / "seed0").mkdir(parents=True)
    (models / "ppo" / "sqare").mkdir()
    (models / ".cache").mkdir()  # hidden: left alone
    reasons = {str(u.path.relative_to(models)): u.reason for u in checkpoints.unused(models)}
    assert set(reasons) == {"p@q", "ppo/sqare", "ppo/square/model.zip", "ppo/square/seed3",
                            "ppo/square/seedling", "square/model.zip"}
    assert reasons["ppo/square/seed3"].startswith("holds no model.zip")
    assert "did you mean 'square'?" in reasons["ppo/sqare"]
    assert "must not contain '@'" in reasons["p@q"]
    assert checkpoints.unused(models / "nowhere") == []


def test_find_rejects_a_bad_task(models):
    with pytest.raises(ValueError, match=r"task must be one of .* got 'sqaure' \(did you mean 'square'\?\)"):
        find("sqaure", models)


def test_the_robustness_command_keeps_the_shipped_checkpoints_beside_the_users(tmp_path, monkeypatch):
    from smc_gym.commands.robustness import resolve_policies

    monkeypatch.chdir(tmp_path)
    _fake(Path("models") / "ppo" / "track" / "seed0")
    said: list[str] = []
    default = resolve_policies(None, ["track"], checkpoints.USER_MODELS, said.append)["track"]
    assert default["ppo-seed0"] == str(SHIPPED_ROOT / "ppo" / "track" / "seed0")
    assert default["ppo-seed0@models"] == str(Path("models") / "ppo" / "track" / "seed0")
    assert [n for n in default if "-seed" in n][:3] == ["ppo-seed0", "ppo-seed1", "ppo-seed2"]
    _fake(tmp_path / "mine" / "sac" / "track" / "seed3")
    given = resolve_policies(None, ["track"], tmp_path / "mine", said.append)["track"]
    assert f"sac-seed3@{tmp_path / 'mine'}" in given and "sac-seed0" in given  # --models drops no shipped one
    alone = resolve_policies(None, ["track"], tmp_path / "mine", said.append, shipped=False)["track"]
    assert [n for n in alone if "-seed" in n] == [f"sac-seed3@{tmp_path / 'mine'}"] and said == []
    # An algorithm's label is all its seeds; a bare name only the user's folder has is the user's.
    _fake(Path("models") / "myppo" / "track" / "seed1")
    chosen = resolve_policies(["lqr", "sac", "myppo"], ["track"], checkpoints.USER_MODELS, said.append)["track"]
    assert list(chosen) == ["lqr", "sac-seed0", "sac-seed1", "sac-seed2", "myppo-seed1@models"]


def test_the_animation_takes_the_seed0_of_a_label(tmp_path):
    from smc_gym.commands.animate import find_checkpoint

    assert find_checkpoint("square", None) == SHIPPED_ROOT / "ppo" / "square" / "seed0"
    _fake(tmp_path / "ppo" / "square" / "seed0")
    assert find_checkpoint("square", tmp_path) == SHIPPED_ROOT / "ppo" / "square" / "seed0"  # ppo: the shipped
    assert find_checkpoint("square", tmp_path, f"ppo@{tmp_path}") == tmp_path / "ppo" / "square" / "seed0"
    with pytest.raises(FileNotFoundError, match=f"no ppo@{tmp_path} checkpoint for task 'track' with seed 0 in "
                                                f"{tmp_path / 'ppo' / 'track' / 'seed0'}"):
        find_checkpoint("track", tmp_path, f"ppo@{tmp_path}")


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
