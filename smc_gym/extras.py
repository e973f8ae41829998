"""Optional dependencies: import them, or say which extra installs them.

``pip install smc-gym`` installs what the environments and the classical
controllers need (gymnasium, numpy, numba, scipy). Every other feature needs
an *extra*, the name in ``pip install "smc-gym[<extra>]"``:

==========  ==========================================================================
extra       what it adds
==========  ==========================================================================
``rl``      torch, Stable-Baselines3, PyYAML (and tqdm, rich: SB3's progress bar): trained
            agents (``smc_gym.pretrained``, the checkpoints), ``SmcSB3VecEnv``, training
``study``   matplotlib, tqdm, pycma, proxsuite and ``rl``: ``baselines/evaluate.py`` (its
            linear MPC), ``baselines/robustness.py`` (its worst-case search), the figures and progress bars
``ray``     Ray: the ``backend="ray"`` of :mod:`smc_gym.runner`
``render``  pygame, moviepy, Pillow: ``render_mode="human"``, ``RecordVideo``,
            the side-by-side GIFs
``mpc``     proxsuite, CasADi: the model predictive controllers (``lmpc``, ``nmpc``)
``docs``    Sphinx, myst-parser, furo: the documentation site
``test``    the test suite's tools and every other extra
``all``     ``rl``, ``study``, ``ray``, ``render``, ``mpc`` and ``docs``
==========  ==========================================================================

A feature imports its optional dependencies inside :func:`require`; when one
is missing, the feature raises :class:`MissingExtraError` (an ``ImportError``)
naming the extra and the command that installs it::

    from smc_gym.extras import require

    with require("rl", "smc_gym.pretrained"):
        import torch

raises, without torch::

    MissingExtraError: smc_gym.pretrained needs torch (No module named 'torch'), which the "rl"
    extra installs: pip install "smc-gym[rl]" (in a checkout: pip install -e ".[rl]")
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

# The extras of pyproject.toml's [project.optional-dependencies] (tests/test_extras.py checks they agree).
EXTRAS: tuple[str, ...] = ("rl", "study", "ray", "render", "mpc", "docs", "test", "all")


class MissingExtraError(ImportError):
    """A feature's optional dependency is not installed.

    Attributes:
        extra: the extra that installs it (one of :data:`EXTRAS`).
        feature: what needed it, as the user knows it (``"smc_gym.pretrained"``).
        name: the module that failed to import (``"torch"``), as ``ImportError.name``.
    """

    def __init__(self, extra: str, feature: str, error: ImportError) -> None:
        module = error.name or "an optional dependency"
        super().__init__(f'{feature} needs {module} ({error}), which the "{extra}" extra installs: '
                         f'pip install "smc-gym[{extra}]" (in a checkout: pip install -e ".[{extra}]")',
                         name=error.name)
        self.extra, self.feature = extra, feature


@contextmanager
def require(extra: str, feature: str) -> Iterator[None]:
    """A context in which ``feature``'s imports of the ``extra`` extra's modules run: an
    ``ImportError`` inside it (the module itself missing, or one it needs) leaves as a
    :class:`MissingExtraError` naming ``extra`` and ``pip install "smc-gym[<extra>]"``,
    chained to the original error.

    Args:
        extra: one of :data:`EXTRAS`.
        feature: what needs the modules, for the message (a function, a class, a command).

    Raises:
        ValueError: ``extra`` is not one of :data:`EXTRAS` (at once, before the imports).
        TypeError: ``feature`` is not a string.
    """
    if extra not in EXTRAS:
        raise ValueError(f"extra must be one of {EXTRAS}, got {extra!r}")
    if not isinstance(feature, str):
        raise TypeError(f"feature must be a string, got {type(feature).__name__} {feature!r}")
    try:
        yield
    except MissingExtraError:
        raise
    except ImportError as error:
        raise MissingExtraError(extra, feature, error) from error
