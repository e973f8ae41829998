"""A policy spec: one string (a command's ``--policies`` item) or object (the Python APIs)
that names a policy, parsed here once for every command and API.

The forms (:data:`FORMS`), each optionally prefixed by a label, ``<label>=<spec>``:

* a baseline name of :data:`smc_gym.controllers.BASELINES` (``asmc``, ``lqr``);
* a checkpoint label (:mod:`smc_gym.checkpoints`): a shipped algorithm (``ppo``,
  ``sac``, ``ppo-dr``), a user's ``<name>@<folder>`` (``ppo@models``), or the bare
  ``<name>`` of a user's folder; these keep their own label;
* a checkpoint folder holding ``model.zip`` of any Stable-Baselines3 or sb3-contrib
  algorithm: a path with a ``/`` (``runs/mysac``, ``./mysac``), the algorithm read
  from the folder (``model.yaml``'s ``sb3_class``, else the policy class recorded in
  ``model.zip``), or given before a colon, ``sac:runs/mysac`` (any of
  :data:`GIVEN_ALGORITHMS`, case-insensitive: the name before the colon is then always
  an algorithm, never a module). Loading it runs no code from the folder, as for every
  checkpoint (:func:`smc_gym.checkpoints.load`; ``--trust-checkpoints`` for what only
  unpickling reads);
* ``module:callable`` (``mypkg.control:make_pd``, the module importable from the
  current folder or the installed packages) or ``path/to/file.py:callable``: a factory
  that receives the env and returns an object with the ``predict(obs, state=None,
  episode_start=None, deterministic=True) -> (actions, state)`` contract; a class with
  ``from_env`` (a :class:`~smc_gym.controllers.Controller`) is built by ``from_env``.
  Naming it imports the module, which runs its code: that is what the spec asks for.

An unlabelled folder runs under its folder's name (``<algo>-seed<k>`` for a folder
``<algo>/<task>/seed<k>`` of the checkpoint layout), a callable under its name
(``make_pd``). A label is letters, digits and ``_.+-``; it must not be a baseline's,
a shipped algorithm's or another policy's label (:func:`check_labels`): a user's
policy never takes a shipped name.

:func:`parse_spec` reads the text (no import, no file read beyond whether a folder
exists); :func:`resolve` turns a spec into what the study runs, a picklable factory
``env -> policy`` (:class:`ImportedFactory`, :class:`CheckpointFolder`) whose arguments
are strings: a worker process (local or Ray) receives the spec's text and imports the
module itself. :func:`check` loads a spec at the door, so that a command stops with one
line (:class:`PolicySpecError`) before any work.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .checkpoints import ALGORITHMS, MODEL_FILE, SB3_CLASSES, SOURCE_MARK, algorithm_of
from .controllers import BASELINES

GIVEN_ALGORITHMS: dict[str, str] = {name.lower(): name for name in SB3_CLASSES}
"""The algorithms a folder spec may name before its colon (lower case) -> the SB3 / sb3-contrib class."""

FORMS = ("a baseline (" + ", ".join(BASELINES) + "), a checkpoint label (" + ", ".join(ALGORITHMS)
         + f", <name>{SOURCE_MARK}<models folder>), a checkpoint folder path holding {MODEL_FILE} "
         "([<algo>:]path/to/folder), module:callable or path/to/file.py:callable, each optionally "
         "prefixed by <label>=")
"""What a spec may be, as an error message lists it."""

KINDS = ("name", "baseline", "folder", "callable")
"""``name``: a baseline or checkpoint label the commands resolve as before; ``baseline``: a
baseline under a label of the user's; ``folder``: a checkpoint folder; ``callable``: a factory."""

_LABEL = re.compile(r"[A-Za-z0-9_.+-]+")
_DOTTED = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*")


class PolicySpecError(ValueError):
    """A spec that cannot be parsed or loaded; the message is one line: the spec, why, the forms."""

    def __init__(self, text: str, why: str) -> None:
        super().__init__(f"policy spec {text!r}: {why}; expected {FORMS}")


@dataclass(frozen=True)
class PolicySpec:
    """One parsed spec.

    Attributes:
        kind: one of :data:`KINDS`.
        target: the baseline or checkpoint label (``name``, ``baseline``), the folder as an
            absolute path (``folder``), ``module:attr`` or ``/abs/file.py:attr`` (``callable``).
        label: the label its rows, legends and files carry.
        text: the spec as given.
        algorithm: ``folder`` only: the SB3 class the spec names (``None``: read from the folder).
        labelled: whether the label was given (``<label>=``).
    """

    kind: str
    target: str
    label: str
    text: str
    algorithm: str | None = None
    labelled: bool = False

    @property
    def body(self) -> str:
        """The spec without its label, portable to another folder (paths absolute)."""
        if self.kind == "folder" and self.algorithm is not None:
            return f"{self.algorithm.lower()}:{self.target}"
        return self.target

    def source(self) -> str:
        """Where it came from, as one Markdown sentence (:func:`smc_gym.report.policy_sources`)."""
        if self.kind == "baseline":
            return f"`{self.label}`: the baseline controller `{self.target}`."
        if self.kind == "folder":
            algo = f"{self.algorithm}, as the spec says" if self.algorithm else "algorithm read from the folder"
            return f"`{self.label}`: your checkpoint folder `{self.target}` ({algo}; not shipped)."
        if self.kind == "callable":
            return f"`{self.label}`: your policy factory `{self.target}` (env -> policy)."
        return f"`{self.label}`."


def parse_spec(text: str | PolicySpec) -> PolicySpec:
    """The :class:`PolicySpec` of ``text`` (a spec given as one already is returned as it is).

    Raises:
        PolicySpecError: none of the forms, a bad label, a folder path that is not a folder.
        TypeError: ``text`` is not a string.
    """
    if isinstance(text, PolicySpec):
        return text
    if not isinstance(text, str):
        raise TypeError(f"a policy spec must be a string, got {text!r}")
    given = text.strip()
    label, eq, body = given.partition("=")
    if not eq or not _LABEL.fullmatch(label):
        label, body = "", given
    if not body:
        raise PolicySpecError(text, "it is empty")
    spec = _parse_body(text, body, label)
    check_label(spec)
    return spec


def _parse_body(text: str, body: str, label: str) -> PolicySpec:
    head, colon, tail = body.partition(":")
    if colon and head.lower() in GIVEN_ALGORITHMS:
        return _folder(text, tail, label, GIVEN_ALGORITHMS[head.lower()])
    if colon and head.endswith(".py"):
        path = Path(head).expanduser()
        if not path.is_file():
            raise PolicySpecError(text, f"{head} is not a file")
        if not _DOTTED.fullmatch(tail):
            raise PolicySpecError(text, f"after the colon must come the callable's name, got {tail!r}")
        return PolicySpec("callable", f"{path.resolve()}:{tail}", label or tail.rsplit(".", 1)[-1], text,
                          labelled=bool(label))
    if colon:
        if not (_DOTTED.fullmatch(head) and _DOTTED.fullmatch(tail)):
            raise PolicySpecError(text, "module:callable must be two dotted Python names")
        return PolicySpec("callable", body, label or tail.rsplit(".", 1)[-1], text, labelled=bool(label))
    name, mark, _ = body.partition(SOURCE_MARK)
    if "/" in body and not (mark and "/" not in name) or os.sep in name or body.endswith(".zip") \
            or body in (".", "..") or body.startswith("~"):
        return _folder(text, body, label, None)
    if label and body in BASELINES:
        return PolicySpec("baseline", body, label, text, labelled=True)
    if label:
        raise PolicySpecError(text, f"a checkpoint label ({body}) keeps its own label; a label may name a "
                                    "baseline, a checkpoint folder or a callable")
    if not _LABEL.fullmatch(name):
        raise PolicySpecError(text, "it is no name, no path (a folder's has a /) and no module:callable")
    return PolicySpec("name", body, body, text)


def _folder(text: str, path_text: str, label: str, algorithm: str | None) -> PolicySpec:
    path = Path(path_text).expanduser()
    if not path.exists():
        raise PolicySpecError(text, f"{path_text} does not exist")
    if path.is_dir() and not (path / MODEL_FILE).is_file():
        raise PolicySpecError(text, f"the folder {path_text} holds no {MODEL_FILE}")
    path = path.resolve()
    default = path.stem if path.is_file() else path.name
    if default.startswith("seed") and default[4:].isdigit() and len(path.parents) > 2:
        default = f"{path.parents[1].name}-{default}"  # <algo>/<task>/seed<k>: <algo>-seed<k>, as the study names it
    return PolicySpec("folder", str(path), label or default, text, algorithm, bool(label))


def check_label(spec: PolicySpec) -> None:
    """Raise :class:`PolicySpecError` for a user's spec whose label is a baseline's or a shipped algorithm's."""
    if spec.kind == "name":
        return
    if not _LABEL.fullmatch(spec.label):
        raise PolicySpecError(spec.text, f"its label {spec.label!r} must be letters, digits and _.+- "
                                         "(give one: <label>=...)")
    if spec.label in BASELINES or algorithm_of(spec.label) in ALGORITHMS:  # ppo, ppo-seed1
        kind = "a baseline's" if spec.label in BASELINES else "a shipped checkpoint's"
        raise PolicySpecError(spec.text, f"its label {spec.label!r} is {kind} name; give it another with "
                                         f"<label>=...")


def check_labels(specs: list[PolicySpec], taken: list[str] | tuple[str, ...] = ()) -> None:
    """Raise :class:`PolicySpecError` where two user's specs share a label, or one takes a label
    in ``taken`` (the run's other policies: the checkpoints of a user's folder)."""
    seen: dict[str, PolicySpec] = {}
    for spec in specs:
        if spec.kind == "name":
            continue
        if spec.label in seen:
            raise PolicySpecError(spec.text, f"its label {spec.label!r} is also that of {seen[spec.label].text!r}; "
                                             "give one another with <label>=...")
        if spec.label in taken:
            raise PolicySpecError(spec.text, f"its label {spec.label!r} is another policy's; give it another "
                                             "with <label>=...")
        seen[spec.label] = spec


def split_requested(requested: list[str] | tuple[str, ...], taken: list[str] | tuple[str, ...] = ()
                    ) -> tuple[list[str], dict[str, PolicySpec]]:
    """A command's ``--policies`` items as ``(the names, label -> the user's specs)``: the names
    (baselines, checkpoint labels) for the command to resolve as before, in order, and the other
    specs (folders, callables, labelled baselines) under their labels, checked (:func:`check_labels`
    against each other and ``taken``: the labels and bare names of the run's other policies).

    Raises:
        PolicySpecError: an item that does not parse, or labels that collide.
    """
    specs = [parse_spec(text) for text in requested]
    check_labels(specs, tuple(taken))
    return ([s.target for s in specs if s.kind == "name"], {s.label: s for s in specs if s.kind != "name"})


def taken_labels(labels: list[str] | tuple[str, ...]) -> list[str]:
    """``labels`` and the bare names of the user's among them (``myppo`` of ``myppo@models``): what a
    user's spec may not be labelled, since ``--policies myppo`` names that checkpoint."""
    return [*labels, *(label.partition(SOURCE_MARK)[0] for label in labels if SOURCE_MARK in label)]


# ----------------------------------------------------------------- loading


def import_callable(target: str) -> Any:
    """The object ``module:attr`` or ``/path/file.py:attr`` names, imported (running the module's code).

    Raises:
        PolicySpecError: the module cannot be imported (the message says what it raised) or has no ``attr``.
    """
    where, _, attr = target.rpartition(":")
    module = _load_module(target, where)
    found: Any = module
    for part in attr.split("."):
        if not hasattr(found, part):
            names = sorted(n for n in vars(module) if not n.startswith("_") and callable(vars(module)[n]))
            raise PolicySpecError(target, f"{where} has no {attr!r} (its callables: {', '.join(names) or 'none'})")
        found = getattr(found, part)
    return found


def _load_module(target: str, where: str) -> Any:
    """The module of a ``callable`` spec's ``where`` (a file or a module name), imported once per process."""
    try:
        return _import_file(Path(where)) if where.endswith(".py") else _import_module(where)
    except Exception as problem:  # the user's code may raise anything; the user gets one line
        first = str(problem).strip().splitlines()[0] if str(problem).strip() else ""
        raise PolicySpecError(target, f"importing {where} raised {type(problem).__name__}: {first}") from None


def _import_module(name: str) -> Any:
    # The current folder, as for `python -m`: a user's package beside their run, from the console script too.
    if os.getcwd() not in sys.path and "" not in sys.path:
        sys.path.append(os.getcwd())
    return importlib.import_module(name)


def _import_file(path: Path) -> Any:
    """The module of a file, imported once per process under a name of its path."""
    name = f"smc_gym_user_{path.stem}_{hashlib.sha256(str(path).encode()).hexdigest()[:8]}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{path} is not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


def spec_inputs(spec: str | PolicySpec) -> tuple[str, ...]:
    """The files a spec's policy is read from, whose bytes decide its results (a kept job's result,
    :mod:`smc_gym.jobstore`, is reused only while they are unchanged): a folder; a callable's file or
    module file (imported to find it); nothing for a name."""
    spec = parse_spec(spec)
    if spec.kind == "folder":
        return (spec.target,)
    if spec.kind != "callable":
        return ()
    where = spec.target.rpartition(":")[0]
    if where.endswith(".py"):
        return (where,)
    path = getattr(_load_module(spec.target, where), "__file__", None)
    return (path,) if path else ()


@dataclass(frozen=True)
class ImportedFactory:
    """A ``callable`` spec as a factory ``env -> policy``: it pickles as its target's text and
    imports the module where it is called (in the worker)."""

    target: str

    @property
    def inputs(self) -> tuple[str, ...]:
        """The file of its module (:func:`spec_inputs`)."""
        return spec_inputs(self.target)

    def __call__(self, env: Any) -> Any:
        found = import_callable(self.target)
        if isinstance(found, type) and hasattr(found, "from_env"):
            found = found.from_env
        if hasattr(found, "predict") and not isinstance(found, type):
            return found
        if not callable(found):
            raise PolicySpecError(self.target, f"it names a {type(found).__name__}, not a callable")
        try:
            built = found(env)
        except Exception as problem:
            raise PolicySpecError(self.target, f"calling it with the env raised {type(problem).__name__}: "
                                               f"{problem}") from None
        if not callable(getattr(built, "predict", None)):
            raise PolicySpecError(self.target, f"the factory returned {type(built).__name__}, which has no "
                                               "predict(obs, state, episode_start, deterministic)")
        return built


@dataclass(frozen=True)
class CheckpointFolder:
    """A ``folder`` spec as a factory ``env -> policy``: the checkpoint loaded (cached,
    :func:`smc_gym.checkpoints.load`, running no code from it unless ``trust``)."""

    folder: str
    algorithm: str | None = None
    trust: bool = False
    uses_torch = True  # the study runs it with one torch thread, as a trained agent

    @property
    def inputs(self) -> tuple[str, ...]:
        """The folder (:func:`spec_inputs`)."""
        return (self.folder,)

    def __call__(self, env: Any) -> Any:
        from .checkpoints import load

        return load(self.folder, trust=self.trust, algorithm=self.algorithm)


def resolve(spec: str | PolicySpec, trust: bool = False) -> Any:
    """What the study runs for a user's spec: a picklable factory ``env -> policy``.

    ``name`` specs resolve through :func:`smc_gym.checkpoints.find` in the commands; here a
    baseline name gives its factory, a shipped or user's checkpoint label needs the task
    (:func:`build`). ``trust``: :func:`smc_gym.checkpoints.load`'s, for a folder.

    Raises:
        PolicySpecError: the spec does not parse; a checkpoint label (it needs a task).
    """
    spec = parse_spec(spec)
    if spec.kind in ("name", "baseline") and spec.target in BASELINES:
        return BASELINES[spec.target]
    if spec.kind == "folder":
        return CheckpointFolder(spec.target, spec.algorithm, trust)
    if spec.kind == "callable":
        return ImportedFactory(spec.target)
    raise PolicySpecError(spec.text, "a checkpoint label needs the task to choose its folder (use build)")


def build(spec: str | PolicySpec, task: str, env: Any = None, trust: bool = False) -> Any:
    """The policy of ``spec`` on ``task``, built: a checkpoint label takes its training seed 0
    (the shipped, or the user's of ``<name>@<folder>``); ``env``: what a factory receives
    (default: the task's nominal env).

    Raises:
        PolicySpecError: the spec cannot be parsed or loaded (one line).
        FileNotFoundError: a checkpoint label without a seed-0 checkpoint for ``task``.
    """
    from . import checkpoints
    from .env import CartPoleEnv

    spec = parse_spec(spec)
    if spec.kind == "name" and spec.target not in BASELINES:
        name, root = checkpoints.split_label(spec.target)
        found = checkpoints.find(task, root, shipped=root is None).get(spec.target, {})
        if 0 not in found:
            raise FileNotFoundError(f"policy spec {spec.text!r}: no checkpoint {spec.target} with training seed 0 "
                                    f"for task {task!r}; expected {FORMS}")
        return checkpoints.load(found[0].folder, trust=trust)
    return resolve(spec, trust)(CartPoleEnv(task=task) if env is None else env)


def check(spec: str | PolicySpec, task: str, trust: bool = False) -> None:
    """Load a user's spec once, at the door (a folder's files checked, a callable imported and
    built on the task's env): raise what running it would, as one line.

    Raises:
        PolicySpecError: a callable that cannot be imported or built, a folder that cannot be loaded.
    """
    from . import checkpoints

    spec = parse_spec(spec)
    if spec.kind == "callable":
        build(spec, task)
    elif spec.kind == "folder":
        try:
            checkpoints.check(spec.target, trust=trust, algorithm=spec.algorithm)
        except (ValueError, FileNotFoundError) as problem:
            raise PolicySpecError(spec.text, str(problem)) from None


def as_policy(policy: Any, task: str) -> Any:
    """A value of the Python APIs' ``policies`` mappings: a spec (string or :class:`PolicySpec`)
    built on ``task`` (:func:`build`), anything else (a policy, a factory) as it is."""
    if isinstance(policy, (str, PolicySpec)):
        spec = parse_spec(policy)
        return resolve(spec) if spec.kind != "name" or spec.target in BASELINES else build(spec, task)
    return policy


__all__ = [
    "FORMS", "GIVEN_ALGORITHMS", "KINDS", "CheckpointFolder", "ImportedFactory", "PolicySpec", "PolicySpecError",
    "as_policy", "build", "check", "check_label", "check_labels", "import_callable", "parse_spec", "resolve",
    "spec_inputs", "split_requested", "taken_labels",
]
