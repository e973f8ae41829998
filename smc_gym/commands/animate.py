"""An animated GIF of several policies on the same seeded episode, side by side.

    python baselines/animate.py --task square --policies asmc,lqr,ppo --seed 1000 --out docs/figures/square.gif

Each panel is one policy on the episode of ``--seed`` (the same initial state,
plant and disturbance for all), drawn from the recorded true states with
``smc_gym.rendering.draw_frame`` and titled with the policy's label. Policies:
the names of ``smc_gym.controllers.BASELINES``, a shipped algorithm (``ppo``,
``sac``, ``ppo-dr``: the task's shipped seed-0 checkpoint), and the checkpoints
of the user's folder (``--models DIR``, default ``models/`` of the current
folder if it exists) under their own labels, ``<name>@DIR`` (or the bare
``<name>`` where no shipped algorithm has it): its seed-0 checkpoint
(``smc_gym.checkpoints.find``), as in ``baselines/evaluate.py``; and any other
policy spec (``smc_gym.policy_spec``: a checkpoint folder ``[<algo>:]path``,
``module:callable``, ``path/to/file.py:callable``, each as ``<label>=<spec>``
to name its panel). Exit status 2 on a bad argument, a spec that cannot be
loaded, an output that cannot be written or a missing checkpoint, before any
rollout; 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

from smc_gym import checkpoints
from smc_gym.commands.common import entry_point
from smc_gym.controllers import BASELINES
from smc_gym.evaluation import compare
from smc_gym.extras import require
from smc_gym.policy_spec import FORMS, split_requested, taken_labels
from smc_gym.policy_spec import check as check_spec
from smc_gym.policy_spec import resolve as resolve_spec
from smc_gym.rendering import animation_frames, write_gif
from smc_gym.tasks import TASKS

PPO = "ppo"
# The training seed of the checkpoint that ``ppo`` names.
PPO_SEED = 0


def _list(text: str) -> list[str]:
    return [item.strip() for item in text.split(",") if item.strip()]


def find_checkpoint(task: str, models: Path | None, label: str = PPO) -> Path:
    """The folder of the task's seed-0 checkpoint of ``label``: a shipped algorithm's (``ppo``) or
    one of the user's ``models`` (``ppo@models``)."""
    found = checkpoints.find(task, models).get(label, {})
    if PPO_SEED not in found:
        name, root = checkpoints.split_label(label)
        where = "the package" if root is None else str(checkpoints.seed_folder(root, name, task, PPO_SEED))
        raise FileNotFoundError(f"no {label.upper() if root is None else label} checkpoint for task {task!r} with "
                                f"seed {PPO_SEED} in {where} (layout {checkpoints.LAYOUT})")
    return found[PPO_SEED].folder


def trained_labels(models: Path | None) -> list[str]:
    """The trained labels ``--policies`` may name: the shipped algorithms, then the user's (any task)."""
    labels = {label: None for task in TASKS for label in checkpoints.find(task, models)}
    return [*checkpoints.ALGORITHMS, *(label for label in labels if label not in checkpoints.ALGORITHMS)]


def check_writable(out: Path) -> None:
    """Raise ``ValueError`` unless ``out`` names a GIF file that can be created (its folder made if missing)."""
    if out.suffix.lower() != ".gif":
        raise ValueError(f"--out must name a .gif file, got {str(out)!r}")
    if out.is_dir():
        raise ValueError(f"--out {str(out)!r} is a directory; give a file name ending in .gif")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out.parent):
            pass
    except OSError as error:
        raise ValueError(f"--out {str(out)!r} cannot be written: {error.strerror or error}") from None


def parse_args(argv: list[str] | None, prog: str = "animate.py") -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="square", help=f"one of {', '.join(TASKS)} (default: square)")
    parser.add_argument("--policies", type=_list, default=None,
                        help=f"comma-separated policy specs: {FORMS}; a checkpoint label takes the task's "
                             "seed-0 checkpoint (default: asmc,lqr,ppo; asmc,lqr on a task without a shipped PPO "
                             "checkpoint, such as balance)")
    parser.add_argument("--seed", type=int, default=1000, help="the episode's reset seed (default: 1000)")
    parser.add_argument("--out", type=Path, default=None, help="the GIF (default: docs/figures/<task>.gif)")
    parser.add_argument("--fps", type=float, default=10.0, help="GIF frames per second (default: 10)")
    parser.add_argument("--every", type=int, default=10,
                        help="one frame every this many control steps (default: 10; with dt = 0.01 s and "
                             "--fps 10 the clip plays in real time)")
    parser.add_argument("--start", type=float, default=0.0, help="clip start, s into the episode (default: 0)")
    parser.add_argument("--seconds", type=float, default=None,
                        help="clip length, s of episode time (default: to the end of the episode)")
    parser.add_argument("--panel-width", type=int, default=300, help="pixels per panel (default: 300)")
    parser.add_argument("--models", type=Path, default=None,
                        help=f"folder of your checkpoints {checkpoints.LAYOUT}: <name>@<folder> is its "
                             "<name>/<task>/seed0/ (default: models/ in the current folder, if present)")
    parser.add_argument("--trust-checkpoints", action="store_true", help=checkpoints.TRUST_HELP)
    args = parser.parse_args(argv)
    try:
        _check(args)
    except (ValueError, FileNotFoundError) as error:
        parser.exit(2, f"{prog}: error: {error}\n")
    return args


def _check(args: argparse.Namespace) -> None:
    if args.task not in TASKS:
        raise ValueError(f"--task must be one of {', '.join(TASKS)}, got {args.task!r}")
    if args.models is not None and not args.models.is_dir():
        raise ValueError(f"--models {str(args.models)!r} is not a folder")
    if args.models is None and checkpoints.USER_MODELS.is_dir():
        args.models = checkpoints.USER_MODELS
    known = [*BASELINES, *trained_labels(args.models)]
    if args.policies is None:
        args.policies = ["asmc", "lqr", *([PPO] if PPO_SEED in checkpoints.find(args.task).get(PPO, {}) else [])]
    if not args.policies:
        raise ValueError(f"--policies must name at least one of {','.join(known)}")
    names, args.specs = split_requested(args.policies, taken_labels(known))
    args.policies = [*dict.fromkeys(checkpoints.resolve_label(name, known) for name in names), *args.specs]
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    if not (math.isfinite(args.fps) and args.fps > 0):
        raise ValueError(f"--fps must be a positive number, got {args.fps}")
    if args.every < 1:
        raise ValueError(f"--every must be an integer >= 1, got {args.every}")
    horizon = TASKS[args.task].horizon
    if not (math.isfinite(args.start) and 0 <= args.start < horizon):
        raise ValueError(f"--start must be in [0, {horizon:g}) s (the {args.task} task's horizon), got {args.start}")
    if args.seconds is not None and not (math.isfinite(args.seconds) and args.seconds > 0):
        raise ValueError(f"--seconds must be a positive number, got {args.seconds}")
    if args.panel_width < 16:
        raise ValueError(f"--panel-width must be >= 16, got {args.panel_width}")
    if args.out is None:
        args.out = Path("docs") / "figures" / f"{args.task}.gif"
    args.checkpoints = {name: find_checkpoint(args.task, args.models, name)
                        for name in args.policies if name not in BASELINES and name not in args.specs}
    for spec in args.specs.values():
        check_spec(spec, args.task, args.trust_checkpoints)
    for folder in args.checkpoints.values():
        checkpoints.check(folder, trust=args.trust_checkpoints)  # damaged or refused: exit 2, one line
    check_writable(args.out)  # last: it creates the output folder


@entry_point("animate.py")
def main(argv: list[str] | None, prog: str) -> int:
    args = parse_args(argv, prog)
    with require("study", "smc-gym animate's progress bar"):
        from tqdm import tqdm

    policies = {name: (resolve_spec(args.specs[name], args.trust_checkpoints) if name in args.specs
                       else BASELINES[name] if name in BASELINES
                       else checkpoints.load(args.checkpoints[name], trust=args.trust_checkpoints))
                for name in args.policies}
    rollouts = compare(policies, args.task, n_episodes=1, seed=args.seed)
    record = next(iter(rollouts.values()))
    last = len(record.time) - 1
    first = min(last, round(args.start / record.dt))
    end = last if args.seconds is None else min(last, first + round(args.seconds / record.dt))
    steps = list(range(first, end + 1, args.every))
    frames = tqdm(animation_frames(rollouts, steps, args.panel_width), total=len(steps), desc="frames",
                  unit="frame", file=sys.stderr)
    path = write_gif(args.out, frames, args.fps)
    size_kb = path.stat().st_size / 1024
    print(f"wrote {path}: {len(steps)} frames of {', '.join(args.policies)} on {args.task} seed {args.seed}, "
          f"{size_kb:.0f} KB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
