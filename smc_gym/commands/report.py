"""One self-contained HTML report: the evaluation, the paired differences, the robustness
study and an animated episode, with the command lines, seeds and versions that made them.

    python baselines/report.py                                  # everything (the full robustness study: minutes)
    python baselines/report.py --quick --episodes 5             # a quick robustness study, 5 evaluation episodes
    python baselines/report.py --from-evaluation results --from-robustness results/robustness

It runs ``smc-gym evaluate``, ``smc-gym robustness`` and ``smc-gym animate`` (the same code,
in this process, each with its own progress bar) into the folders under ``--runs``, or reads
the folders of earlier runs (``--from-evaluation``, ``--from-robustness``, ``--from-animation``),
then writes ``--out`` (default ``results/report.html``): one HTML file, every figure embedded,
no network needed (:mod:`smc_gym.html_report`).

``--policies`` goes unchanged to each of the three commands, so it takes what they take (a
baseline, a shipped algorithm, a user's checkpoint label); default: theirs (every baseline and
every trained policy found; the animation: ``asmc,lqr,ppo``). ``--add-policies`` names policies
run beside that default set. The robustness study runs on the tasks it sweeps among ``--tasks``.

Exit status 2 on a bad argument or an input folder that lacks its files (before any run); the
status of a study that fails (its own message names it); 130 on Ctrl-C. No half-written file:
the report is written whole at the end.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from smc_gym import checkpoints
from smc_gym.commands.common import entry_point, error, invocation, warn
from smc_gym.html_report import Provenance, build_html, write_html
from smc_gym.io import prepare_output_dir
from smc_gym.report import ALL_TASKS, policy_names, validate_names
from smc_gym.robustness import ALL_TASKS as SWEPT_TASKS

SCRIPT = "baselines/report.py"
EVALUATION_FILES = ("summary.csv", "summary.md")
ROBUSTNESS_FILES = ("breaking_points.csv", "breaking_points.md")
ANIMATION_POLICIES = "asmc,lqr,ppo"


def parse_args(argv: list[str] | None, prog: str = "report.py") -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    add = parser.add_argument
    add("--out", type=Path, default=Path("results") / "report.html",
        help="the HTML file (default: results/report.html)")
    add("--runs", type=Path, default=None,
        help="where the runs this command makes write: <runs>/evaluation, <runs>/robustness, <runs>/animation.gif "
             "(default: the --out file's name without .html, plus -runs: results/report-runs)")
    add("--from-evaluation", type=Path, default=None, metavar="DIR",
        help="read this folder of an earlier `smc-gym evaluate --out DIR` instead of running the evaluation")
    add("--from-robustness", type=Path, default=None, metavar="DIR",
        help="read this folder of an earlier `smc-gym robustness --out DIR` instead of running the study")
    add("--from-animation", type=Path, default=None, metavar="GIF",
        help="embed this GIF of an earlier `smc-gym animate` instead of making one")
    add("--no-animation", action="store_true", help="leave the animation out")
    add("--policies", default=None,
        help="comma-separated, passed unchanged to evaluate, robustness and animate (default: theirs)")
    add("--add-policies", default=None, help="comma-separated policies run beside the default set")
    add("--tasks", default=None, help=f"comma-separated tasks (default: all: {','.join(ALL_TASKS)})")
    add("--scenarios", default=None, help="the evaluation's scenarios (default: all)")
    add("--episodes", type=int, default=None, help="the evaluation's episodes per run (default: its own, 20)")
    add("--reference", default=None, help="the paired comparisons' reference policy (default: asmc)")
    add("--sweeps", default=None, help="the robustness sweeps (default: all)")
    add("--quick", action="store_true", help="a quick robustness study (a few levels and episodes)")
    add("--robustness-episodes", type=int, default=None, help="episodes per robustness cell (default: its own)")
    add("--animation-task", default=None, help="the animated task (default: square if in --tasks, else the first)")
    add("--animation-seed", type=int, default=1000, help="the animated episode's reset seed (default: 1000)")
    add("--models", type=Path, default=None, help="folder of your checkpoints, as for evaluate (default: models/)")
    add("--no-shipped", action="store_true", help="leave out the shipped checkpoints (evaluate, robustness)")
    add("--trust-checkpoints", action="store_true", help=checkpoints.TRUST_HELP)
    add("--jobs", type=int, default=None, help="local worker processes of each study (default: theirs)")
    args = parser.parse_args(argv)
    try:
        _check(args)
    except ValueError as problem:
        parser.exit(2, f"{prog}: error: {problem}\n")
    return args


def _names(text: str | None) -> list[str]:
    return [] if text is None else [item.strip() for item in text.split(",") if item.strip()]


def _check(args: argparse.Namespace) -> None:
    args.task_list = validate_names("--tasks", _names(args.tasks), ALL_TASKS) if args.tasks else list(ALL_TASKS)
    if args.policies is not None and args.add_policies is not None:
        raise ValueError("--policies and --add-policies exclude each other (--policies names every policy)")
    for flag, value in (("--policies", args.policies), ("--add-policies", args.add_policies)):
        if value is not None and not _names(value):
            raise ValueError(f"{flag} must name at least one policy, got {value!r}")
    for flag, folder, files in (("--from-evaluation", args.from_evaluation, EVALUATION_FILES),
                                ("--from-robustness", args.from_robustness, ROBUSTNESS_FILES)):
        if folder is not None:
            missing = [f for f in files if not (folder / f).is_file()]
            if missing:
                raise ValueError(f"{flag} {str(folder)!r} lacks {', '.join(missing)} (give the --out folder of "
                                 f"an earlier smc-gym {flag.split('-')[-1]} run)")
    if args.from_animation is not None and (args.from_animation.suffix.lower() != ".gif"
                                            or not args.from_animation.is_file()):
        raise ValueError(f"--from-animation {str(args.from_animation)!r} is not a GIF file")
    if args.from_animation is not None and args.no_animation:
        raise ValueError("--from-animation and --no-animation exclude each other")
    if args.out.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"--out must name an .html file, got {str(args.out)!r}")
    if args.animation_task is None:
        args.animation_task = "square" if "square" in args.task_list else args.task_list[0]
    elif args.animation_task not in ALL_TASKS:
        raise ValueError(f"--animation-task must be one of {', '.join(ALL_TASKS)}, got {args.animation_task!r}")
    for flag in ("episodes", "robustness_episodes", "jobs"):
        if getattr(args, flag) is not None and getattr(args, flag) < 1:
            raise ValueError(f"--{flag.replace('_', '-')} must be >= 1, got {getattr(args, flag)}")
    if args.runs is None:
        args.runs = args.out.with_name(args.out.stem + "-runs")
    prepare_output_dir(args.out.parent, "--out")


def policies_flag(args: argparse.Namespace) -> str | None:
    """The ``--policies`` value every study gets: as given, or the default set and ``--add-policies``."""
    if args.add_policies is None:
        return args.policies
    models = args.models if args.models is not None else (
        checkpoints.USER_MODELS if checkpoints.USER_MODELS.is_dir() else None)
    default = policy_names(args.task_list, models, shipped=not args.no_shipped)
    return ",".join(dict.fromkeys([*default, *_names(args.add_policies)]))


def _shared(args: argparse.Namespace, policies: str | None) -> list[str]:
    flags = [] if policies is None else ["--policies", policies]
    if args.models is not None:
        flags += ["--models", str(args.models)]
    if args.trust_checkpoints:
        flags.append("--trust-checkpoints")
    return flags


def evaluation_argv(args: argparse.Namespace, policies: str | None) -> list[str]:
    argv = ["--out", str(args.runs / "evaluation"), *_shared(args, policies)]
    for flag, value in (("--tasks", args.tasks), ("--scenarios", args.scenarios), ("--episodes", args.episodes),
                        ("--reference", args.reference), ("--jobs", args.jobs)):
        if value is not None:
            argv += [flag, str(value)]
    return argv + (["--no-shipped"] if args.no_shipped else [])


def robustness_argv(args: argparse.Namespace, policies: str | None) -> list[str] | None:
    """The study's flags, or ``None`` where no task of ``--tasks`` is swept."""
    tasks = [t for t in args.task_list if t in SWEPT_TASKS]
    if not tasks:
        return None
    argv = ["--out", str(args.runs / "robustness"), *_shared(args, policies)]
    if args.tasks is not None:
        argv += ["--tasks", ",".join(tasks)]
    for flag, value in (("--sweeps", args.sweeps), ("--episodes", args.robustness_episodes), ("--jobs", args.jobs)):
        if value is not None:
            argv += [flag, str(value)]
    return argv + (["--quick"] if args.quick else []) + (["--no-shipped"] if args.no_shipped else [])


def animation_argv(args: argparse.Namespace, policies: str | None) -> list[str]:
    chosen = policies or (ANIMATION_POLICIES if not args.no_shipped else "asmc,lqr")
    # A frame every 20 steps and narrow panels: the GIF stays a few hundred kB inside the page.
    return ["--task", args.animation_task, "--seed", str(args.animation_seed), "--every", "20", "--fps", "5",
            "--panel-width", "220", "--out", str(args.runs / "animation.gif"), *_shared(args, chosen)]


def run_command(name: str, main: Callable[..., int], argv: Sequence[str], prog: str) -> int:
    """Run a study's ``main`` in this process under its own name (``smc-gym evaluate`` when the
    report is ``smc-gym report``): its messages and its "Regenerate:" line are those of the
    command that reruns that part alone. The exit status (a bad flag's ``SystemExit`` too)."""
    sub = f"smc-gym {name}" if prog.startswith("smc-gym") else f"{name}.py"
    print(f"{prog}: running {invocation(sub, f'baselines/{name}.py', list(argv))}", file=sys.stderr, flush=True)
    try:
        return main(list(argv), prog=sub)
    except SystemExit as stop:
        return stop.code if isinstance(stop.code, int) else 2


def run_studies(args: argparse.Namespace, prog: str) -> tuple[dict[str, Path | None], list[str]] | int:
    """Run what is not read from earlier runs: name -> folder (or GIF) and the names run; or a failing status."""
    from smc_gym.commands import animate, evaluate, robustness

    policies = policies_flag(args)
    inputs: dict[str, Path | None] = {"evaluation": args.from_evaluation, "robustness": args.from_robustness,
                                      "animation": None if args.no_animation else args.from_animation}
    ran = []
    if inputs["evaluation"] is None:
        status = run_command("evaluate", evaluate.main, evaluation_argv(args, policies), prog)
        if status:
            return status
        inputs["evaluation"], ran = args.runs / "evaluation", [*ran, "evaluation"]
    if inputs["robustness"] is None:
        argv = robustness_argv(args, policies)
        if argv is None:
            warn(prog, f"no robustness study: none of --tasks {args.tasks} is swept ({', '.join(SWEPT_TASKS)})")
        else:
            status = run_command("robustness", robustness.main, argv, prog)
            if status:
                return status
            inputs["robustness"], ran = args.runs / "robustness", [*ran, "robustness"]
    if inputs["animation"] is None and not args.no_animation:
        status = run_command("animate", animate.main, animation_argv(args, policies), prog)
        if status:  # the tables and figures still make a report; the line above says why there is no GIF
            warn(prog, f"no animation: smc-gym animate exited with status {status}")
        else:
            inputs["animation"], ran = args.runs / "animation.gif", [*ran, "animation"]
    return inputs, ran


@entry_point("report.py")
def main(argv: list[str] | None, prog: str) -> int:
    given = sys.argv[1:] if argv is None else list(argv)
    args = parse_args(argv, prog)
    studied = run_studies(args, prog)
    if isinstance(studied, int):
        error(prog, f"a study failed (exit status {studied}); no report written")
        return studied
    inputs, ran = studied
    source = Provenance(command=invocation(prog, SCRIPT, given), evaluation=inputs["evaluation"],
                        robustness=inputs["robustness"], animation=inputs["animation"], ran=ran)
    caption = (f"task {args.animation_task}, reset seed {args.animation_seed}: every policy on the same episode"
               if "animation" in ran else "the animation given with --from-animation" if inputs["animation"]
               else "no animation (--no-animation, or smc-gym animate failed: see its message)")
    try:
        page = build_html(inputs["evaluation"], inputs["robustness"], inputs["animation"], source, caption)
    except (OSError, KeyError, ValueError) as problem:  # a damaged or foreign file in an input folder
        error(prog, f"cannot read the runs' files: {problem}")
        return 1
    path = write_html(args.out, page)
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} kB): open it in a browser; it needs no network")
    return 0


if __name__ == "__main__":
    sys.exit(main())
