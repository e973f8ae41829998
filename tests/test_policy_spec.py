"""Policy specs (smc_gym.policy_spec): every form parses to its kind and label, a bad spec or a
colliding label is refused with one line naming the spec, a factory travels to another process as
its text and is imported there, and a user's controller module and a checkpoint folder run
through the evaluation, the robustness study and the animation under their labels (the folder's
numbers those of the shipped checkpoint it copies)."""

import csv
import os
import pickle
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from smc_gym import policy_spec
from smc_gym.checkpoints import SHIPPED_ROOT
from smc_gym.policy_spec import ImportedFactory, PolicySpecError, parse_spec, split_requested

REPO = Path(__file__).resolve().parent.parent

PD_MODULE = textwrap.dedent('''
    import numpy as np


    class PD:
        """A proportional-derivative law on the pole's angle and the cart's position."""

        def __init__(self, gains, max_force):
            self.gains = np.asarray(gains, dtype=np.float64) / max_force

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            obs = np.atleast_2d(np.asarray(obs, dtype=np.float64))
            return np.clip(-obs @ self.gains, -1.0, 1.0).astype(np.float32)[:, None], state


    def make_pd(env):
        return PD([150.0, 40.0, -30.0, -30.0], env.unwrapped.max_force)


    def not_a_policy(env):
        return 42
''')


@pytest.fixture
def pd_file(tmp_path: Path) -> Path:
    path = tmp_path / "mypd.py"
    path.write_text(PD_MODULE)
    return path


@pytest.fixture
def agent(tmp_path: Path) -> Path:
    """A copy of the shipped SAC checkpoint of stabilise, seed 0: a user's folder of their own name."""
    folder = tmp_path / "agent"
    shutil.copytree(SHIPPED_ROOT / "sac" / "stabilise" / "seed0", folder)
    return folder


def test_each_form_parses_to_its_kind_target_and_label(pd_file, agent, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert parse_spec("asmc") == policy_spec.PolicySpec("name", "asmc", "asmc", "asmc")
    assert parse_spec("ppo@models").kind == "name"
    assert parse_spec("ppo@/data/agents").kind == "name"  # a user's label, though its folder has a /
    fast = parse_spec("fast=asmc")
    assert (fast.kind, fast.target, fast.label) == ("baseline", "asmc", "fast")
    module = parse_spec("mypkg.control:make_pd")
    assert (module.kind, module.target, module.label) == ("callable", "mypkg.control:make_pd", "make_pd")
    file = parse_spec("mypd=mypd.py:make_pd")
    assert (file.kind, file.target, file.label) == ("callable", f"{pd_file.resolve()}:make_pd", "mypd")
    folder = parse_spec("./agent")
    assert (folder.kind, folder.target, folder.label, folder.algorithm) == (
        "folder", str(agent.resolve()), "agent", None)
    given = parse_spec("mysac=SAC:agent")
    assert (given.kind, given.label, given.algorithm, given.body) == ("folder", "mysac", "SAC",
                                                                      f"sac:{agent.resolve()}")
    assert parse_spec("tqc:agent").algorithm == "TQC"  # an sb3-contrib algorithm
    layout = tmp_path / "runs" / "mysac" / "stabilise" / "seed3"
    shutil.copytree(agent, layout)
    assert parse_spec("runs/mysac/stabilise/seed3").label == "mysac-seed3"  # the study's name for it


@pytest.mark.parametrize("text, why", [
    ("", "it is empty"),
    ("lqr=mypd.py:make_pd", "its label 'lqr' is a baseline's name"),
    ("ppo=./agent", "its label 'ppo' is a shipped checkpoint's name"),
    ("sac-seed0=./agent", "its label 'sac-seed0' is a shipped checkpoint's name"),
    ("./agent/../nothing", "does not exist"),
    (".", "holds no model.zip"),
    ("mine=ppo", "a checkpoint label (ppo) keeps its own label"),
    ("mypd.py:make-pd", "after the colon must come the callable's name"),
    ("my pd", "it is no name, no path"),
    ("nowhere.py:make_pd", "nowhere.py is not a file"),
])
def test_a_bad_spec_is_one_line_naming_it_why_and_the_forms(text, why, pd_file, agent, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(PolicySpecError) as raised:
        parse_spec(text)
    message = str(raised.value)
    assert message.startswith(f"policy spec {text!r}: ") and why in message
    assert "module:callable" in message and "\n" not in message


def test_labels_that_collide_are_refused(pd_file, agent, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(PolicySpecError, match="its label 'a' is also that of 'a=lqr'"):
        split_requested(["a=lqr", "a=mypd.py:make_pd"])
    with pytest.raises(PolicySpecError, match="its label 'myppo' is another policy's"):
        split_requested(["myppo=mypd.py:make_pd"], policy_spec.taken_labels(["lqr", "myppo@models"]))
    names, specs = split_requested(["lqr", "pd=mypd.py:make_pd", "ppo", "./agent"])
    assert names == ["lqr", "ppo"] and list(specs) == ["pd", "agent"]


def test_a_factory_that_cannot_load_says_why(pd_file):
    with pytest.raises(PolicySpecError, match="importing nosuch_module_x raised ModuleNotFoundError"):
        policy_spec.check("nosuch_module_x:f", "stabilise")
    with pytest.raises(PolicySpecError, match=r"has no 'make_dp' \(its callables: PD, make_pd, not_a_policy\)"):
        policy_spec.check(f"{pd_file}:make_dp", "stabilise")
    with pytest.raises(PolicySpecError, match="the factory returned int, which has no predict"):
        policy_spec.check(f"{pd_file}:not_a_policy", "stabilise")
    broken = pd_file.with_name("broken.py")
    broken.write_text("raise RuntimeError('no licence')\n")
    with pytest.raises(PolicySpecError, match="importing .*broken.py raised RuntimeError: no licence"):
        policy_spec.check(f"{broken}:f", "stabilise")


def test_a_factory_travels_as_its_text_and_is_imported_where_it_runs(pd_file):
    factory = policy_spec.resolve(f"{pd_file}:make_pd")
    assert factory == ImportedFactory(f"{pd_file.resolve()}:make_pd")
    blob = pickle.dumps(factory)
    assert b"make_pd" in blob and b"150.0" not in blob  # the name, not the module's code
    obs = [[0.1, -0.2, 0.3, 0.05]]
    code = ("import pickle, sys; from smc_gym.env import CartPoleEnv; "
            "f = pickle.loads(sys.stdin.buffer.read()); "
            f"print(repr(f(CartPoleEnv(task='stabilise')).predict({obs})[0].ravel().tolist()))")
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    out = subprocess.run([sys.executable, "-c", code], input=blob, capture_output=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr.decode()
    env = __import__("smc_gym").CartPoleEnv(task="stabilise")
    here = factory(env).predict(obs)[0].ravel().tolist()
    assert eval(out.stdout.decode()) == here  # noqa: S307 (our own repr of a list of floats)
    # -(150 * 0.1 + 40 * -0.2 - 30 * 0.3 - 30 * 0.05) N = 3.5 N, in units of the max force
    assert here == [pytest.approx(3.5 / env.max_force, rel=1e-6)]


def test_compare_takes_specs_and_runs_them_as_the_objects_they_name(pd_file, agent):
    from smc_gym.checkpoints import load
    from smc_gym.controllers import LQR
    from smc_gym.evaluation import compare

    spec = compare({"lqr": "lqr", "pd": f"{pd_file}:make_pd", "mysac": str(agent)}, "stabilise", n_episodes=2)
    module = policy_spec.import_callable(f"{pd_file}:make_pd")
    objects = compare({"lqr": LQR.from_env, "pd": module, "mysac": load(SHIPPED_ROOT / "sac" / "stabilise" / "seed0")},
                      "stabilise", n_episodes=2)
    for label in ("lqr", "pd", "mysac"):
        np.testing.assert_array_equal(spec[label].state, objects[label].state)
    assert not spec["pd"].terminated.any()  # the PD balances: its episodes are real


def test_a_given_algorithm_must_agree_with_the_folders_model_yaml(agent):
    policy_spec.check(f"sac:{agent}", "stabilise")
    with pytest.raises(PolicySpecError, match="holds a SAC model, not PPO as given"):
        policy_spec.check(f"ppo:{agent}", "stabilise")


def test_policy_sources_name_a_folder_and_a_factory(pd_file, agent):
    from smc_gym.report import policy_sources

    specs = {s.label: s for s in (parse_spec(f"mypd={pd_file}:make_pd"), parse_spec(f"mysac=sac:{agent}"))}
    text = policy_sources(["lqr", "mypd", "mysac"], specs)
    assert "`lqr`: baseline controllers" in text
    assert f"`mypd`: your policy factory `{pd_file.resolve()}:make_pd` (env -> policy)." in text
    assert f"`mysac`: your checkpoint folder `{agent.resolve()}` (SAC, as the spec says; not shipped)." in text


def test_a_robustness_job_carries_a_factory_as_its_text(pd_file, tmp_path):
    from smc_gym.commands import robustness

    args = robustness.parse_args(["--tasks", "stabilise", "--sweeps", "sine-amplitude", "--quick",
                                  "--policies", f"lqr,mypd={pd_file}:make_pd", "--out", str(tmp_path / "r")])
    policies = robustness.with_specs({"stabilise": {"lqr": None}}, args.specs, False)
    (lqr, mypd) = robustness.plan_jobs(args, policies, print)
    assert lqr.kwargs == {} and mypd.args[1] == "mypd" and mypd.args[4] is None
    assert mypd.kwargs == {"spec": f"{pd_file.resolve()}:make_pd"}


def run_cli(*args, cwd):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "smc_gym.cli", *args], capture_output=True, text=True, cwd=cwd,
                          env=env, timeout=600)


@pytest.mark.parametrize("command", ["evaluate", "robustness", "animate"])
def test_a_bad_spec_exits_2_with_one_line(command, tmp_path):
    result = run_cli(command, "--policies", "lqr,mypkg_nowhere.control:make_pd", cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"smc-gym {command}: error: policy spec "
                                                   "'mypkg_nowhere.control:make_pd': importing")


@pytest.mark.slow
def test_a_users_module_and_folder_go_through_evaluate_robustness_and_animate(pd_file, agent, tmp_path):
    """The module by name (importable from the current folder, imported again in the workers) and the
    folder by path: rows under their labels, the folder's equal to the shipped checkpoint it copies."""
    result = run_cli("evaluate", "--tasks", "stabilise", "--scenarios", "nominal", "--episodes", "2",
                     "--policies", "sac,mypd=mypd:make_pd,mysac=sac:agent", "--no-figures", "--jobs", "2",
                     "--out", "res", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    with open(tmp_path / "res" / "summary.csv", newline="") as f:
        rows = {r["policy"]: r for r in csv.DictReader(f)}
    assert list(rows) == ["sac", "sac/seed0", "sac/seed1", "sac/seed2", "mypd", "mysac"]
    same = [k for k in rows["mysac"] if k not in ("policy", "training_seeds")]
    assert {k: rows["mysac"][k] for k in same} == {k: rows["sac/seed0"][k] for k in same}
    assert rows["mypd"]["episodes"] == "2" and float(rows["mypd"]["success_mean"]) == 1.0
    md = (tmp_path / "res" / "summary.md").read_text()
    assert "`mypd`: your policy factory `mypd:make_pd` (env -> policy)." in md
    assert "Policies: sac:" in result.stdout and "mysac: your checkpoint folder" in result.stdout

    result = run_cli("robustness", "--quick", "--tasks", "stabilise", "--sweeps", "sine-amplitude,roa",
                     "--episodes", "2", "--policies", "sac-seed0,mypd=mypd:make_pd,./agent", "--no-figures",
                     "--jobs", "2", "--out", "rob", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    with open(tmp_path / "rob" / "robustness.csv", newline="") as f:
        cells = list(csv.DictReader(f))
    by = {p: [{k: v for k, v in r.items() if k != "policy"} for r in cells if r["policy"] == p]
          for p in ("sac-seed0", "mypd", "agent")}
    assert len(by["mypd"]) == 3 and by["agent"] == by["sac-seed0"]
    with open(tmp_path / "rob" / "roa_area.csv", newline="") as f:
        areas = {(r["grid"], r["policy"]) for r in csv.DictReader(f)}
    assert {p for _, p in areas} == {"sac-seed0", "mypd", "agent"}
    assert "`agent`: your checkpoint folder" in (tmp_path / "rob" / "breaking_points.md").read_text()

    result = run_cli("animate", "--task", "stabilise", "--policies", "lqr,mypd=mypd:make_pd,./agent",
                     "--seconds", "0.5", "--out", "a.gif", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "of lqr, mypd, agent on stabilise" in result.stdout and (tmp_path / "a.gif").stat().st_size > 0


def test_the_robustness_functions_take_specs(pd_file):
    from smc_gym.robustness import build_policy, roa_job, run_cells

    module = policy_spec.import_callable(f"{pd_file}:make_pd")
    by_spec = run_cells(f"{pd_file}:make_pd", "stabilise", [{"disturbance": "none"}], range(5000, 5003))
    by_object = run_cells(module(__import__("smc_gym").CartPoleEnv(task="stabilise")), "stabilise",
                          [{"disturbance": "none"}], range(5000, 5003))
    for name, values in by_object[0].metrics.items():
        np.testing.assert_array_equal(by_spec[0].metrics[name], values)
    assert type(build_policy("mypd", "stabilise", spec=f"{pd_file}:make_pd")).__name__ == "PD"
    grid = roa_job("roa-theta-x", "mypd", 5, 0, 5, 5000, spec=f"{pd_file}:make_pd")
    assert grid.shape == (5, 5) and grid[2, 2]  # the centre, the upright pole at rest, is inside


@pytest.mark.slow
def test_a_freshly_trained_a2c_runs_by_its_folder_as_sb3_predicts_it(tmp_path):
    """An algorithm no checkpoint ships (A2C), saved by SB3's own ``save`` (no model.yaml): the folder
    spec, with the algorithm read from model.zip or given, acts as SB3's model does."""
    from stable_baselines3 import A2C

    from smc_gym import CartPoleEnv
    from smc_gym.evaluation import compare

    model = A2C("MlpPolicy", CartPoleEnv(task="stabilise"), n_steps=8, seed=3, device="cpu")
    model.learn(32)
    (tmp_path / "mya2c").mkdir()
    model.save(tmp_path / "mya2c" / "model.zip")
    obs = np.random.default_rng(0).normal(size=(16, 4)).astype(np.float32) * 0.3
    expected = model.predict(obs, deterministic=True)[0]
    for text in (str(tmp_path / "mya2c"), f"a2c:{tmp_path / 'mya2c'}"):
        policy = policy_spec.build(text, "stabilise")
        np.testing.assert_allclose(policy.predict(obs)[0], expected, rtol=1e-6, atol=1e-6)
    runs = compare({"mya2c": f"a2c:{tmp_path / 'mya2c'}", "lqr": "lqr"}, "stabilise", n_episodes=2)
    assert runs["mya2c"].policy == "mya2c" and runs["mya2c"].n_episodes == 2
