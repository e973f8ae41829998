"""Write one Markdown page per registered environment, from the docstrings.

As Gymnasium's documentation does: the environment class's docstring
(:class:`smc_gym.env.CartPoleEnv`, Markdown with Gymnasium's ``## Description``,
``## Action Space`` ... ``## Version History`` sections) holds what the four
tasks share; each task adds its own lines from :mod:`smc_gym.tasks` (its entry
in the module docstring and its data: reference, horizon, initial box, reward
weights, failure limits, thesis section). ``docs/conf.py`` runs :func:`write_pages`
at every build, so a page never disagrees with the code; the pages are not
committed (``.gitignore``).

Run by hand: ``python docs/_scripts/gen_env_pages.py`` (from the repository root).
"""

from __future__ import annotations

import inspect
import math
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
OUT = DOCS / "environments"

# Gymnasium's sections, in its order; a test checks that every page has them.
SECTIONS = ("Description", "Action Space", "Observation Space", "Rewards", "Starting State", "Episode End",
            "Arguments", "Version History")


def docstring_sections(doc: str) -> dict[str, str]:
    """The ``## Title`` sections of a Markdown docstring, title -> body, in order."""
    sections: dict[str, str] = {}
    title = None
    lines: list[str] = []
    for line in inspect.cleandoc(doc).splitlines():
        if line.startswith("## "):
            if title is not None:
                sections[title] = "\n".join(lines).strip()
            title, lines = line[3:].strip(), []
        elif title is not None:
            lines.append(line)
    if title is not None:
        sections[title] = "\n".join(lines).strip()
    missing = [name for name in SECTIONS if name not in sections]
    if missing:
        raise ValueError(f"the environment docstring lacks the sections {missing}; it has {list(sections)}")
    return sections


def task_entries(doc: str) -> dict[str, str]:
    """The definition list of :mod:`smc_gym.tasks`' docstring: ````name```` lines
    followed by an indented paragraph, task name -> paragraph."""
    entries: dict[str, str] = {}
    for match in re.finditer(r"^``(\w+)``\n((?:    .*\n?)+)", doc, flags=re.MULTILINE):
        entries[match.group(1)] = " ".join(line.strip() for line in match.group(2).splitlines())
    return entries


def to_myst(text: str) -> str:
    """Sphinx roles (``:func:`x```) as MyST roles, ``docs/<page>.md`` as links to the page."""
    text = re.sub(r":(\w+):`([^`]+)`", r"{\1}`\2`", text)
    return re.sub(r"``docs/(\w+)\.md``", r"[\1](../\1.md)", text)


def _interval(low: float, high: float) -> str:
    return f"{low:g}" if low == high else f"U({low:g}, {high:g})"


def _box(space) -> str:
    """A Box as Gymnasium's pages show it, its bounds written out when they are symmetric."""
    if (space.low == -space.high).all():
        high = ", ".join(f"{v:.4g}" for v in space.high)
        return f"`Box(-high, high, {space.shape}, {space.dtype})`, `high = [{high}]`"
    return f"`{space}`"


def task_lines(task, dt: float) -> dict[str, str]:
    """What the task adds to each section, from its data."""
    names = ("theta", "theta_dot", "x", "x_dot")
    box = ", ".join(f"`{n} ~ {_interval(lo, hi)}`" if lo != hi else f"`{n} = {lo:g}`"
                    for n, lo, hi in zip(names, task.initial_low, task.initial_high))
    if math.isinf(task.position_scale) and task.control_weight == 0.0:
        reward = "the cart and the action are not rewarded: `r = (1 + cos theta)/2`"
    else:
        reward = (f"`position_scale = {task.position_scale:g}` m and `control_weight = {task.control_weight:g}`: "
                  f"`r = (1 + cos theta)/2 * 1/(1 + ((x - x_d)/{task.position_scale:g})^2)"
                  f" * (1 - {task.control_weight:g} a^2)`")
    lost = ("the cart is free: never \"lost\"" if math.isinf(task.max_position_error)
            else f"\"lost\" at `|x - x_d| > {task.max_position_error:g}` m")
    steps = math.ceil(task.horizon / dt - 1e-9)
    return {
        "Starting State": f"**On this task**: {box}.",
        "Rewards": f"**On this task**, {reward}.",
        "Episode End": (f"**On this task**: \"fallen\" at `|theta| > {task.max_angle:.4g}` rad, {lost}; truncation "
                        f"at the {task.horizon:g} s horizon ({steps} steps at the default `dt = {dt:g}` s)."),
    }


def env_page(env_id: str) -> str:
    """The Markdown page of one registered environment."""
    import gymnasium as gym

    import smc_gym
    from smc_gym import tasks as tasks_module

    env = gym.make(env_id)
    try:
        base = env.unwrapped
        task = base.task
        sections = docstring_sections(type(base).__doc__ or "")
        entry = task_entries(tasks_module.__doc__ or "").get(task.name)
        if entry is None:
            raise ValueError(f"smc_gym/tasks.py's docstring has no entry ``{task.name}``")
        extra = task_lines(task, base.dt)
        gif = DOCS / "figures" / f"{task.name}.gif"
        lines = [f"# {env_id}", ""]
        if gif.is_file():
            lines += [f"![{env_id}: the same seeded episode under several controllers](../figures/{gif.name})", ""]
        else:
            lines += [f"(No animation yet: `python baselines/animate.py --task {task.name}` writes "
                      f"`docs/figures/{gif.name}`.)", ""]
        lines += ["| | |", "|---|---|",
                  f"| Action Space | `{env.action_space}` |",
                  f"| Observation Space | {_box(env.observation_space)} |",
                  f"| Reference | `{task.reference!r}` |",
                  f"| Horizon | {task.horizon:g} s |",
                  f"| Thesis section | {task.thesis_section} |",
                  f"| import | `gym.make(\"{env_id}\")` (after `import smc_gym`) |", ""]
        for title, body in sections.items():
            lines += [f"## {title}", ""]
            if title == "Description":
                lines += [to_myst(entry), ""]
            lines += [to_myst(body), ""]
            if title in extra:
                lines += [extra[title], ""]
        lines.append(f"*Generated from the docstrings of `smc_gym.env.CartPoleEnv` and `smc_gym.tasks` "
                     f"(smc-gym {smc_gym.__version__}) by `docs/_scripts/gen_env_pages.py`.*")
        return "\n".join(lines) + "\n"
    finally:
        env.close()


def write_pages(out: Path = OUT) -> list[Path]:
    """Write ``<out>/<env id>.md`` for every id in ``smc_gym.ENV_IDS``; the paths written.
    A page whose text is unchanged is not rewritten (Sphinx then keeps its build)."""
    import smc_gym

    out.mkdir(parents=True, exist_ok=True)
    written = []
    for env_id in smc_gym.ENV_IDS:
        path = out / f"{env_id}.md"
        text = env_page(env_id)
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)
        written.append(path)
    return written


if __name__ == "__main__":
    sys.path.insert(0, str(DOCS.parent))
    for page in write_pages():
        print(page)
