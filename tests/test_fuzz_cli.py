"""The commands' flags, fuzzed (hypothesis): each command's argument check, in-process and
without running the job (``parse_args`` of ``evaluate``, ``robustness``, ``animate``; the early
exits of ``benchmark`` and ``check-horizon``, whose checks live in their ``main``).

Each flag is drawn valid or invalid against what its ``--help`` says. An accepted command line
gives the values asked for; a refused one exits with status 2 and one line that starts with the
command as typed and names a refused flag.
"""

from __future__ import annotations

import os
import re
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smc_gym.report import ALL_SCENARIOS, ALL_TASKS

# capsys is read out at each example's start (run_parse), so one per test serves every example.
FUZZ = settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", "60")), deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
OUT = Path(tempfile.mkdtemp(prefix="smc-gym-fuzz-cli-"))  # a writable --out for every example

WORD = st.text("abcdefghijklmnopqrstuvwxyz-", min_size=1, max_size=8)


def names_list(allowed: tuple[str, ...]) -> st.SearchStrategy[tuple[str, bool]]:
    """A comma-separated list: of allowed names (valid) or with one that is not (invalid)."""
    good = st.lists(st.sampled_from(allowed), min_size=1, max_size=len(allowed)).map(lambda v: (",".join(v), True))
    bad = st.tuples(st.lists(st.sampled_from(allowed), max_size=2), WORD.filter(lambda w: w not in allowed)).map(
        lambda v: (",".join([*v[0], v[1]]), False))
    return st.one_of(good, bad, st.just((",", False)))


def integer(low: int) -> st.SearchStrategy[tuple[str, bool]]:
    """An integer flag ``>= low``: its text and whether it is valid (a number below, or no integer, is not)."""
    return st.one_of(st.integers(low, 10**6).map(lambda v: (str(v), True)),
                     st.integers(-10**6, low - 1).map(lambda v: (str(v), False)),
                     st.sampled_from(["1.5", "x", "", "nan"]).map(lambda v: (v, False)))


def number(ok: Any, low: float = -1e9, high: float = 1e9) -> st.SearchStrategy[tuple[str, bool]]:
    """A float flag: its text and whether ``ok(value)`` holds (``nan``/``inf`` included)."""
    values = st.one_of(st.floats(low, high, allow_nan=False), st.sampled_from([float("nan"), float("inf"), -1.0, 0.0]))
    return st.one_of(values.map(lambda v: (repr(v), bool(ok(v)))), st.just(("abc", False)))


def run_parse(parse, argv: list[str], prog: str, capsys) -> tuple[Any, int | None, str]:
    """``(args or None, exit status or None, stderr)`` of ``parse(argv, prog)``."""
    capsys.readouterr()
    try:
        return parse(argv, prog), None, capsys.readouterr().err
    except SystemExit as stop:
        return None, stop.code, capsys.readouterr().err


def assert_refused(status: int | None, err: str, prog: str, bad: list[str]) -> None:
    assert status == 2, (status, err)
    line = err.strip().splitlines()[-1]
    assert line.startswith(f"{prog}: error:"), line
    assert any(re.search(rf"{re.escape(flag)}(?![\w-])", line) for flag in bad), (bad, line)


@st.composite
def command_line(draw: Any, flags: dict[str, st.SearchStrategy[tuple[str, bool]]]) -> tuple[list[str], dict, list]:
    """``(argv, {flag: text of the valid ones}, [the invalid flags])``, each flag present or not."""
    argv, given_, bad = [], {}, []
    for flag, strategy in flags.items():
        if draw(st.booleans()):
            text, ok = draw(strategy)
            argv.append(f"{flag}={text}")
            (given_.__setitem__(flag, text) if ok else bad.append(flag))
    return argv, given_, bad


def backend_flags(draw: Any) -> tuple[list[str], list[str], str]:
    """``--backend``, ``--address``: (argv, the invalid flags, the backend)."""
    backend = draw(st.sampled_from(["local", "ray"]))
    argv, bad = ([f"--backend={backend}"] if draw(st.booleans()) else []), []
    backend = backend if argv else "local"  # the default
    address = draw(st.one_of(st.none(), st.just("auto"), st.just("host:6379"), st.just(" ")))
    if address is not None:
        argv.append(f"--address={address}")
        if backend != "ray" or not address.strip():
            bad.append("--address")
    return argv, bad, backend


EVALUATE_FLAGS = {"--tasks": names_list(ALL_TASKS), "--scenarios": names_list(ALL_SCENARIOS),
                  "--episodes": integer(1), "--seed": integer(0), "--jobs": integer(1)}


@FUZZ
@given(line=command_line(EVALUATE_FLAGS), data=st.data())
def test_evaluate_flags(line, data, capsys) -> None:
    from smc_gym.commands.evaluate import parse_args

    argv, given_, bad = line
    extra, bad_backend, _ = backend_flags(data.draw)
    args, status, err = run_parse(parse_args, [*argv, *extra, f"--out={OUT}", "--no-figures"], "smc-gym evaluate",
                                  capsys)
    if bad or bad_backend:
        assert_refused(status, err, "smc-gym evaluate", bad + bad_backend)
        return
    assert status is None, err
    for flag, attr in (("--tasks", "tasks"), ("--scenarios", "scenarios")):
        if flag in given_:
            assert getattr(args, attr) == list(dict.fromkeys(given_[flag].split(",")))
    for flag in ("--episodes", "--seed", "--jobs"):
        if flag in given_:
            assert getattr(args, flag[2:]) == int(given_[flag])


ROBUSTNESS_FLAGS = {"--episodes": integer(1), "--seed": integer(0), "--jobs": integer(1)}


@FUZZ
@given(line=command_line(ROBUSTNESS_FLAGS), data=st.data())
def test_robustness_flags(line, data, capsys) -> None:
    from smc_gym.commands.robustness import SWEEP_NAMES, UNSWEPT_TASKS, parse_args

    argv, given_, bad = line
    sweeps, sweeps_ok = data.draw(names_list(SWEEP_NAMES), label="--sweeps")
    tasks, tasks_ok = data.draw(names_list(ALL_TASKS), label="--tasks")  # balance is refused, with the reason
    tasks_ok = tasks_ok and not set(tasks.split(",")) & set(UNSWEPT_TASKS)
    extra, bad_backend, _ = backend_flags(data.draw)
    argv = [*argv, f"--sweeps={sweeps}", f"--tasks={tasks}", *extra, f"--out={OUT}", "--no-figures"]
    bad = bad + bad_backend + ([] if sweeps_ok else ["--sweeps"]) + ([] if tasks_ok else ["--tasks"])
    args, status, err = run_parse(parse_args, argv, "smc-gym robustness", capsys)
    if bad:
        assert_refused(status, err, "smc-gym robustness", bad)
        if "balance" in tasks.split(",") and bad == ["--tasks"]:
            assert "not swept" in err  # the refusal gives its reason
        return
    assert status is None, err
    assert args.sweeps == list(dict.fromkeys(sweeps.split(","))) and args.tasks == list(dict.fromkeys(tasks.split(",")))
    for flag in ("--episodes", "--seed", "--jobs"):
        if flag in given_:
            assert getattr(args, flag[2:]) == int(given_[flag])


ANIMATE_FLAGS = {"--task": st.one_of(st.sampled_from(ALL_TASKS).map(lambda t: (t, True)),
                                     WORD.filter(lambda w: w not in ALL_TASKS).map(lambda w: (w, False))),
                 "--policies": st.one_of(st.sampled_from(["lqr", "smc,lqr", "asmc"]).map(lambda p: (p, True)),
                                         st.just(("lqr,nosuchpolicy", False)), st.just((",", False))),
                 "--seed": integer(0), "--every": integer(1), "--panel-width": integer(16),
                 "--fps": number(lambda v: v == v and abs(v) != float("inf") and v > 0),
                 "--seconds": number(lambda v: v == v and abs(v) != float("inf") and v > 0)}


@FUZZ
@given(line=command_line(ANIMATE_FLAGS), start=number(lambda v: True, 0.0, 100.0))
def test_animate_flags(line, start, capsys) -> None:
    from smc_gym.commands.animate import parse_args
    from smc_gym.tasks import TASKS

    argv, given_, bad = line
    task = given_.get("--task", "square")
    text, parsed = start
    value = float(text) if parsed and text != "abc" else None
    start_ok = value is not None and value == value and 0 <= value < (TASKS[task].horizon if task in TASKS else 1e9)
    argv = [*argv, f"--start={text}", f"--out={OUT / 'clip.gif'}"]
    args, status, err = run_parse(parse_args, argv, "smc-gym animate", capsys)
    if bad or not start_ok:
        assert_refused(status, err, "smc-gym animate", bad + ([] if start_ok else ["--start"]))
        return
    assert status is None, err
    assert args.task == task and args.start == value
    for flag in ("--seed", "--every", "--panel-width"):
        if flag in given_:
            assert getattr(args, flag[2:].replace("-", "_")) == int(given_[flag])


@FUZZ
@given(rounds=integer(1))
def test_benchmark_refuses_bad_rounds_before_any_work(rounds, capsys) -> None:
    from smc_gym.commands.benchmark import main

    text, ok = rounds
    if ok:
        return  # an accepted --rounds runs the benchmarks: not per example
    capsys.readouterr()
    try:
        status = main([f"--rounds={text}"], prog="smc-gym benchmark")
    except SystemExit as stop:
        status = stop.code
    assert_refused(status, capsys.readouterr().err, "smc-gym benchmark", ["--rounds"])


@FUZZ
@given(episodes=integer(1), base_seed=integer(0))
def test_check_horizon_refuses_bad_counts_before_any_work(episodes, base_seed, capsys) -> None:
    from smc_gym.checkpoints import SHIPPED_ROOT
    from smc_gym.training.check_horizon import main

    (episodes_text, episodes_ok), (seed_text, seed_ok) = episodes, base_seed
    if episodes_ok and seed_ok:
        return  # accepted counts play the episodes: not per example
    folder = SHIPPED_ROOT / "ppo" / "stabilise" / "seed0"
    capsys.readouterr()
    try:
        status = main([str(folder), f"--episodes={episodes_text}", f"--base-seed={seed_text}"],
                      prog="smc-gym check-horizon")
    except SystemExit as stop:
        status = stop.code
    bad = ([] if episodes_ok else ["--episodes"]) + ([] if seed_ok else ["--base-seed"])
    assert_refused(status, capsys.readouterr().err, "smc-gym check-horizon", bad)


def test_the_parsers_are_asked_in_process() -> None:
    """The refused command line of a real flag never reaches the job: no output folder appears."""
    from smc_gym.commands.evaluate import parse_args

    out = OUT / "never"
    with pytest.raises(SystemExit):
        parse_args(["--episodes=0", f"--out={out}"], "smc-gym evaluate")
    assert not out.exists()
