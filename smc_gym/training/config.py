"""Hyperparameter files: one per algorithm and task, ``smc_gym/training/configs/<algo>/<task>.yaml``.

A file is RL Zoo-like data, every value commented where it is set. Its keys:

===================  ==========================================================
``n_timesteps``      total training steps (``--timesteps`` overrides)
``n_envs``           training envs, env ``i`` seeded ``seed + i``
``policy``           SB3 policy name (``MlpPolicy``)
``policy_kwargs``    SB3 ``policy_kwargs`` (``net_arch``, ``log_std_init``, ...)
``ppo`` / ``sac``    keyword arguments of ``stable_baselines3.PPO`` / ``SAC``
                     (the section named after the algorithm's SB3 class);
                     ``learning_rate`` and ``clip_range`` may be ``lin_<value>``
``normalize``        ``VecNormalize`` keyword arguments, or ``null``
``env_kwargs``       training envs: ``gym.make(env_id, **env_kwargs)``
``eval_env_kwargs``  evaluation envs (the nominal task: ``{}``)
``eval``             ``n_episodes`` per evaluation, ``freq`` in total steps
``checkpoint_freq``  total steps between periodic checkpoints
``keep``             ``last`` (final model) or ``best`` (best mean evaluation return)
``frame_stack``      observations the policy sees at once (SB3's ``VecFrameStack``
                     over the normalised observations; ``1``: the current one)
``adversary``        ``ppo-rarl`` only (required there): the disturbance adversary's
                     ``bound`` (``null``: the task's), ``protagonist_steps`` and
                     ``adversary_steps`` of each round, and its own ``ppo`` and
                     ``policy_kwargs`` (default: the protagonist's); see
                     :mod:`smc_gym.training.adversarial`
===================  ==========================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from smc_gym.extras import require

with require("rl", "smc_gym.training"):
    import yaml

CONFIG_DIR = Path(__file__).resolve().parent / "configs"


@dataclass(frozen=True)
class Algorithm:
    """A training algorithm of the command line.

    Attributes:
        name: the ``--algo`` value and the config / pretrained folder name.
        sb3_class: the Stable-Baselines3 class (``"PPO"``, ``"SAC"``); also, in
            lower case, the config section holding its keyword arguments.
        description: one line for ``--help`` and the folders' ``model.yaml``.
        adversarial: trained against a disturbance adversary (the config's ``adversary`` section).
    """

    name: str
    sb3_class: str
    description: str
    adversarial: bool = False

    @property
    def section(self) -> str:
        return self.sb3_class.lower()


ALGORITHMS: dict[str, Algorithm] = {a.name: a for a in (
    Algorithm("ppo", "PPO", "PPO on the task's plant and disturbance"),
    Algorithm("sac", "SAC", "SAC on the task's plant and disturbance"),
    Algorithm("ppo-dr", "PPO", "PPO with domain randomisation (perturbed plants, random bounded disturbances)"),
    Algorithm("ppo-pos", "PPO", "PPO on the measured positions only (observe='positions'), with a history of "
                                "frames"),
    Algorithm("ppo-rarl", "PPO", "PPO trained against a disturbance adversary of the task's bound (RARL)",
              adversarial=True),
)}

REQUIRED_KEYS = ("n_timesteps", "n_envs", "policy")
OPTIONAL_DEFAULTS: dict[str, Any] = {
    "policy_kwargs": {},
    "normalize": None,
    "env_kwargs": {},
    "eval_env_kwargs": {},
    "eval": {"n_episodes": 10, "freq": 20000},
    "checkpoint_freq": 100000,
    "keep": "last",
    "frame_stack": 1,
    "adversary": None,
}
ADVERSARY_KEYS = ("bound", "protagonist_steps", "adversary_steps", "ppo", "policy_kwargs")
KEEP_CHOICES = ("last", "best")
# Keyword arguments that may be RL Zoo's "lin_<value>" (a linear decay to 0 over the run).
SCHEDULE_KEYS = ("learning_rate", "clip_range")


class UsageError(Exception):
    """A bad argument or a missing file: reported in one line, exit status 2."""


def config_path(algo: str, task: str) -> Path:
    """The default hyperparameter file of ``algo`` on ``task``."""
    return CONFIG_DIR / algo / f"{task}.yaml"


def load_config(path: Path, algo: Algorithm) -> dict[str, Any]:
    """Read a hyperparameter file and fill the optional keys.

    Args:
        path: a YAML file with the keys of this module's table.
        algo: the algorithm it is for (its section, ``ppo`` or ``sac``, is required).

    Raises:
        UsageError: the file is missing, not a mapping, lacks a required key, has an
            unknown key, or a bad ``keep``.
    """
    if not path.is_file():
        raise UsageError(f"config file not found: {path}")
    try:
        cfg = yaml.safe_load(path.read_text())
    except yaml.YAMLError as e:
        raise UsageError(f"config file {path} is not valid YAML: {e}".replace("\n", " ")) from None
    if not isinstance(cfg, dict):
        raise UsageError(f"config file {path} must hold a mapping, got {type(cfg).__name__}")
    required = (*REQUIRED_KEYS, algo.section)
    missing = [k for k in required if k not in cfg]
    if missing:
        raise UsageError(f"config file {path} lacks the keys {missing} (needed for --algo {algo.name})")
    unknown = set(cfg) - set(required) - set(OPTIONAL_DEFAULTS)
    if unknown:
        raise UsageError(f"config file {path} has unknown keys {sorted(unknown)}")
    for key, default in OPTIONAL_DEFAULTS.items():
        cfg.setdefault(key, default)
    cfg["eval"] = {**OPTIONAL_DEFAULTS["eval"], **(cfg["eval"] or {})}
    if cfg["keep"] not in KEEP_CHOICES:
        raise UsageError(f"config file {path}: keep must be one of {KEEP_CHOICES}, got {cfg['keep']!r}")
    stack = cfg["frame_stack"]
    if isinstance(stack, bool) or not isinstance(stack, int) or stack < 1:
        raise UsageError(f"config file {path}: frame_stack must be an integer >= 1, got {stack!r}")
    check_adversary(path, cfg, algo)
    return cfg


def check_adversary(path: Path, cfg: dict[str, Any], algo: Algorithm) -> None:
    """The ``adversary`` section: required by an adversarial algorithm, refused by the others;
    fills ``bound`` (``None``), ``ppo`` and ``policy_kwargs`` (the protagonist's)."""
    section = cfg["adversary"]
    if not algo.adversarial:
        if section is not None:
            raise UsageError(f"config file {path}: an adversary section is for --algo ppo-rarl, not {algo.name}")
        return
    if not isinstance(section, dict):
        raise UsageError(f"config file {path}: --algo {algo.name} needs an adversary section (a mapping with "
                         f"{list(ADVERSARY_KEYS)}), got {section!r}")
    unknown = sorted(set(section) - set(ADVERSARY_KEYS))
    if unknown:
        raise UsageError(f"config file {path}: adversary has unknown keys {unknown}; allowed: {list(ADVERSARY_KEYS)}")
    for key in ("protagonist_steps", "adversary_steps"):
        value = section.get(key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise UsageError(f"config file {path}: adversary.{key} must be an integer >= 1, got {value!r}")
    bound = section.setdefault("bound", None)
    if bound is not None and (isinstance(bound, bool) or not isinstance(bound, (int, float)) or not bound >= 0
                              or bound == float("inf")):
        raise UsageError(f"config file {path}: adversary.bound must be a finite number >= 0 or null (the "
                         f"task's bound), got {bound!r}")
    section.setdefault("ppo", dict(cfg[algo.section] or {}))
    section.setdefault("policy_kwargs", dict(cfg["policy_kwargs"] or {}))


def parse_schedule(key: str, value: Any) -> Any:
    """A number, or RL Zoo's ``"lin_<value>"`` as SB3's ``LinearSchedule`` from ``value`` to 0.

    The schedule is of the progress over the run's total step count, so a
    resumed run continues the same schedule.

    Raises:
        UsageError: a string that is not ``lin_<number>``.
    """
    if not isinstance(value, str):
        return value
    from stable_baselines3.common.utils import LinearSchedule

    try:
        if not value.startswith("lin_"):
            raise ValueError
        start = float(value[4:])
    except ValueError:
        raise UsageError(f"{key} must be a number or 'lin_<number>', got {value!r}") from None
    return LinearSchedule(start, 0.0, 1.0)


def algorithm_kwargs(cfg: dict[str, Any], algo: Algorithm) -> dict[str, Any]:
    """The config's ``ppo`` / ``sac`` section as keyword arguments of the SB3 class."""
    out = dict(cfg[algo.section] or {})
    for key in SCHEDULE_KEYS:
        if key in out:
            out[key] = parse_schedule(f"{algo.section}.{key}", out[key])
    return out
