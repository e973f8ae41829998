"""Write ``docs/api.md``, the API reference: one ``automodule`` per public module of the package.

The modules are found in the package itself (``pkgutil``), so a new module appears in the reference
and a removed one leaves it without an edit here; :data:`LAYERS` only orders them by the layers of
the architecture page. A module that no layer names goes under "Other modules". ``docs/conf.py``
runs :func:`write_page` at every build; the page is not committed (``.gitignore``).
"""

from __future__ import annotations

import pkgutil
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
OUT = DOCS / "api.md"

# Bottom up, as on the architecture page. Names are relative to ``smc_gym``.
LAYERS: dict[str, tuple[str, ...]] = {
    "Core: physics, tasks, environments": (
        "dynamics", "disturbances", "references", "tasks", "actuator", "config", "env", "vector_env",
        "batch_settings", "batch_physics", "batch_plants", "episode_draws", "batch_step", "kernel",
        "sb3_vec_env", "rendering", "validation", "extras"),
    "Policies: controllers and trained agents": (
        "controllers", "controllers.base", "controllers.smc", "controllers.lqr", "controllers.compiled",
        "controllers.observers", "controllers.output_feedback", "controllers.compiled_observers",
        "controllers.trained", "checkpoints", "safe_checkpoint", "policy_spec"),
    "Study: evaluation, statistics, robustness": (
        "evaluation", "rollouts", "scenarios", "metrics", "summaries", "summary_kernel", "stats", "tables", "paired",
        "plotting", "robustness", "report", "html_report", "chapter2", "runner", "jobstore", "worker_preload", "io"),
    "Training": ("training", "training.train", "training.config", "training.envs", "training.callbacks",
                 "training.ship", "training.check_horizon", "training.learning_curve", "training.rlzoo",
                 "training.convert_safe"),
    "Commands": ("cli", "commands", "commands.evaluate", "commands.robustness", "commands.animate",
                 "commands.benchmark", "commands.report"),
}
# Packages whose docstring is their whole entry (their members are documented in their modules).
PACKAGES_WITHOUT_MEMBERS = ("controllers", "training", "commands")


def public_modules() -> list[str]:
    """Every public module of ``smc_gym`` (no ``_name`` part), relative names, e.g. ``controllers.smc``."""
    import smc_gym

    names = []
    for info in pkgutil.walk_packages(smc_gym.__path__, prefix="smc_gym."):
        name = info.name.removeprefix("smc_gym.")
        if not any(part.startswith("_") for part in name.split(".")):
            names.append(name)
    return sorted(names)


def _entry(name: str) -> str:
    options = "   :no-members:\n" if name in PACKAGES_WITHOUT_MEMBERS else ""
    return f"### `smc_gym.{name}`\n\n```{{eval-rst}}\n.. automodule:: smc_gym.{name}\n{options}```\n"


def page() -> str:
    modules = set(public_modules())
    lines = ["# API reference", "",
             "Generated from the docstrings (`sphinx.ext.autodoc` with `napoleon`): each module's docstring",
             "and the public members it defines, in source order, the modules in the layers of the",
             "[architecture](architecture.md), bottom up. The environments' full reference is on their own",
             "pages ([Environments](environments/index.md)).", "",
             "## The package: `smc_gym`", "",
             "```{eval-rst}", ".. automodule:: smc_gym", "   :no-members:", "```", ""]
    listed: set[str] = set()
    for title, names in LAYERS.items():
        present = [name for name in names if name in modules]
        listed.update(present)
        if present:
            lines += [f"## {title}", ""] + [_entry(name) for name in present]
    others = sorted(modules - listed)
    if others:
        lines += ["## Other modules", ""] + [_entry(name) for name in others]
    return "\n".join(lines).rstrip() + "\n"


def write_page(out: Path = OUT) -> Path:
    """Write the page (not rewritten when unchanged, so Sphinx keeps its build)."""
    text = page()
    if not out.is_file() or out.read_text() != text:
        out.write_text(text)
    return out
