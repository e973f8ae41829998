"""Paired comparisons against a reference policy: ``paired.csv`` and its Markdown table.

Every policy of a task runs the same episodes (the same reset seeds: initial
states, plant draws, disturbance realisations), so two policies are compared
episode by episode: what the episode contributes to both (a hard initial
state, a gust) cancels in the difference, which two rows' intervals cannot
see. For a reference policy (``asmc`` by default) and every other policy of a
table (one task x scenario), each metric of the summary table
(:data:`PAIRED_METRICS`) gets one row:

* ``n_pairs``: the pairs of runs on the same episode (reset seed) where the
  metric is defined for both (a settling time where both settled; the
  adaptive gain where both adapt): every run of the policy against every run
  of the reference (a trained policy has one run per training seed, a
  controller one), so 20 episodes give 20 pairs between two controllers and
  60 between a 3-seed policy and a controller; ``n_episodes``: the episodes
  they are on. A metric with no pair gets no row.
* ``mean_diff`` (policy minus reference) and ``ci_low``, ``ci_high``: the mean
  of the pairs' differences (where every pair is defined, the difference of
  the two rows' means in ``summary.csv``) and its 95 % paired bootstrap
  interval, resampling the episodes, each with all its pairs
  (:func:`smc_gym.stats.paired_bootstrap`, resampling seed
  :data:`~smc_gym.tables.BOOTSTRAP_SEED`, 10,000 resamples).
* ``test`` and ``p_value``: for a binary metric (:data:`BINARY_METRICS`:
  success, settled), McNemar's exact test on the discordant episodes
  (:func:`smc_gym.stats.mcnemar_exact`; ``policy_only``, ``reference_only``:
  the episodes where the policy's runs scored more, or fewer, 1s on average
  than the reference's; for two controllers, where only one of them scored
  1); for the others, the paired bootstrap's p-value.
* ``p_holm``: the p-value after Holm's correction over all the rows of the
  same task and scenario (every policy and metric: the family a reader scans
  in one table, :func:`smc_gym.stats.holm`); ``separated``: ``p_holm <=``
  :data:`ALPHA`. ``better``: the policy whose mean is better on the metric
  (:data:`smc_gym.metrics.METRICS`' direction), ``""`` if the means are equal.

Example::

    from smc_gym.paired import paired_rows, paired_markdown
    rows = paired_rows(result.episodes, reference="asmc")   # result: smc_gym.report.run_grid's
    print(paired_markdown(rows))
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .io import write_csv
from .metrics import DERIVED, METRICS
from .stats import PairedEstimate, holm, mcnemar_exact, paired_bootstraps
from .tables import BOOTSTRAP_SEED, TABLE_METRICS

# The metrics of the summary table (smc_gym.tables.TABLE_METRICS), compared pair by pair.
PAIRED_METRICS: tuple[str, ...] = tuple(m for m, _ in TABLE_METRICS)
# 0/1 per episode: McNemar's exact test decides them.
BINARY_METRICS: tuple[str, ...] = ("success", "settled")
# The family-wise error rate of a table's comparisons, matching the intervals' 95 %.
ALPHA = 0.05
DEFAULT_REFERENCE = "asmc"

PAIRED_COLUMNS: tuple[str, ...] = (
    "task", "scenario", "policy", "reference", "metric", "test", "n_episodes", "n_pairs", "mean_diff", "ci_low",
    "ci_high",
    "policy_only", "reference_only", "p_value", "p_holm", "separated", "better",
)

# One policy on one task and scenario: per run (a training seed; one for a controller), the per-episode
# metrics (name -> values, the episodes in reset-seed order, the same for every policy).
Runs = Sequence[Mapping[str, np.ndarray]]


def default_reference(labels: Sequence[str]) -> str:
    """:data:`DEFAULT_REFERENCE` if it is among ``labels``, else the first of them.

    Raises:
        ValueError: no label.
    """
    if not labels:
        raise ValueError("labels must name at least one policy to compare against")
    return DEFAULT_REFERENCE if DEFAULT_REFERENCE in labels else labels[0]


def check_reference(reference: str, labels: Sequence[str]) -> str:
    """``reference`` if it is one of the run's policies ``labels``, else ``ValueError`` naming them."""
    if reference not in labels:
        raise ValueError(f"--reference must be one of the run's policies ({', '.join(labels)}), got {reference!r}")
    return reference


def episode_differences(policy: Runs, reference: Runs, metric: str) -> list[np.ndarray]:
    """Per episode where some pair is defined, the differences (policy minus reference) of every run of
    ``policy`` against every run of ``reference`` on it where the metric is finite for both.

    Raises:
        ValueError: runs of different numbers of episodes.
    """
    mine = np.array([np.asarray(run[metric], dtype=np.float64) for run in policy])     # (runs, episodes)
    theirs = np.array([np.asarray(run[metric], dtype=np.float64) for run in reference])
    if mine.ndim != 2 or theirs.ndim != 2 or mine.shape[1] != theirs.shape[1]:
        raise ValueError(f"paired runs must have the same episodes, got shapes {mine.shape} and {theirs.shape} "
                         f"of {metric!r}")
    differences = mine[:, None, :] - theirs[None, :, :]  # (policy run, reference run, episode)
    defined = np.isfinite(mine)[:, None, :] & np.isfinite(theirs)[None, :, :]
    return [differences[..., e][defined[..., e]] for e in range(mine.shape[1]) if defined[..., e].any()]


def _better(metric: str, diff: float, policy: str, reference: str) -> str:
    info = METRICS[metric] if metric in METRICS else DERIVED[metric]
    if diff == 0.0 or math.isnan(diff):
        return ""
    return policy if (diff < 0.0) == info.higher_is_worse else reference


def table_rows(task: str, scenario: str, runs: Mapping[str, Runs], reference: str,
               metrics: Sequence[str] = PAIRED_METRICS) -> list[dict[str, Any]]:
    """The rows of one table (``task``, ``scenario``): every policy of ``runs`` but ``reference``
    against it, on each of ``metrics``, Holm-corrected together (module docstring). ``[]`` if
    ``reference`` did not run here.

    Raises:
        ValueError: a metric that is not in the table, or paired runs of different episodes.
    """
    for m in metrics:
        if m not in METRICS and m not in DERIVED:
            raise ValueError(f"metrics must be names of {(*METRICS, *DERIVED)}, got {m!r}")
    if reference not in runs:
        return []
    rows, sets = [], []
    for label, policy in runs.items():
        if label == reference:
            continue
        for m in metrics:
            episodes = episode_differences(policy, runs[reference], m)
            if not episodes:
                continue
            row = {"task": task, "scenario": scenario, "policy": label, "reference": reference, "metric": m,
                   "test": "mcnemar" if m in BINARY_METRICS else "bootstrap", "policy_only": "", "reference_only": ""}
            if m in BINARY_METRICS:  # an episode's mean difference, >0: the policy scored more 1s on it
                sums = np.array([e.sum() for e in episodes])
                row["policy_only"], row["reference_only"] = int((sums > 0).sum()), int((sums < 0).sum())
            rows.append(row)
            sets.append(episodes)
    for row, estimate in zip(rows, paired_bootstraps(sets, seed=BOOTSTRAP_SEED)):
        _fill(row, estimate)
    for row, adjusted in zip(rows, holm([row["p_value"] for row in rows]).tolist()):
        row["p_holm"] = adjusted
        row["separated"] = bool(adjusted <= ALPHA)
    return rows


def _fill(row: dict[str, Any], estimate: PairedEstimate) -> None:
    row.update(n_episodes=estimate.n_episodes, n_pairs=estimate.n_pairs, mean_diff=estimate.value,
               ci_low=estimate.low, ci_high=estimate.high,
               better=_better(row["metric"], estimate.value, row["policy"], row["reference"]))
    row["p_value"] = mcnemar_exact(row["policy_only"], row["reference_only"]) if row["test"] == "mcnemar" \
        else estimate.p_value


def paired_rows(episodes: Mapping[tuple[str, str], Mapping[str, Runs]], reference: str,
                metrics: Sequence[str] = PAIRED_METRICS) -> list[dict[str, Any]]:
    """:func:`table_rows` of every table of ``episodes`` ((task, scenario) -> label -> runs, as
    :attr:`smc_gym.report.GridResult.episodes` holds them), in their order."""
    return [row for (task, scenario), runs in episodes.items()
            for row in table_rows(task, scenario, runs, reference, metrics)]


def write_paired_csv(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write the rows to a CSV file atomically (columns :data:`PAIRED_COLUMNS`; floats with 6
    significant digits; ``separated`` as ``true``/``false``)."""

    def cell(value: Any) -> Any:
        if isinstance(value, bool):
            return "true" if value else "false"
        return f"{value:.6g}" if isinstance(value, float) else value

    return write_csv(path, PAIRED_COLUMNS, rows, cell)


def read_paired_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a file of :func:`write_paired_csv` back (numbers as floats/ints, ``separated`` as a bool)."""
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        row["n_episodes"], row["n_pairs"] = int(row["n_episodes"]), int(row["n_pairs"])
        row["separated"] = row["separated"] == "true"
        for key in ("mean_diff", "ci_low", "ci_high", "p_value", "p_holm"):
            row[key] = float(row[key])
        for key in ("policy_only", "reference_only"):
            row[key] = int(row[key]) if row[key] else ""
    return rows


def _diff_cell(row: Mapping[str, Any] | None) -> str:
    """``+0.331 [0.275, 0.380]``: three significant digits of the largest of the three numbers, so that a
    small difference of a large metric still shows (the summary's formats would print ``+0 [0, 0]``)."""
    if row is None:
        return "-"
    numbers = (row["mean_diff"], row["ci_low"], row["ci_high"])
    largest = max(abs(x) for x in numbers)
    decimals = 0 if largest == 0.0 else min(6, max(0, 2 - math.floor(math.log10(largest))))
    value, low, high = (format(x + 0.0, f".{decimals}f") for x in numbers)  # + 0.0: no "-0"
    text = f"{'' if value.startswith('-') else '+'}{value} [{low}, {high}]"
    return f"**{text}**" if row["separated"] else text


def paired_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """A Markdown table of the rows: one line per task x scenario x policy, one column per metric of
    :data:`PAIRED_METRICS`: the mean difference (policy minus reference) with its 95 % interval, in bold
    where separated; ``-``: no pair where the metric is defined for both. ``""`` without rows."""
    if not rows:
        return ""
    metrics = [m for m in PAIRED_METRICS if any(row["metric"] == m for row in rows)]
    by_line: dict[tuple[str, str, str], dict[str, Mapping[str, Any]]] = {}
    for row in rows:
        by_line.setdefault((row["task"], row["scenario"], row["policy"]), {})[row["metric"]] = row
    titles = []
    for m in metrics:
        info = METRICS[m] if m in METRICS else DERIVED[m]
        titles.append((f"{info.label} [{info.unit}]" if info.unit else info.label).replace("|", "\\|"))
    lines = ["| task | scenario | policy | " + " | ".join(titles) + " |", "|---|---|---|" + "---:|" * len(metrics)]
    for (task, scenario, policy), cells in by_line.items():
        lines.append(f"| {task} | {scenario} | {policy} | "
                     + " | ".join(_diff_cell(cells.get(m)) for m in metrics) + " |")
    return "\n".join(lines) + "\n"


def paired_section(rows: Sequence[Mapping[str, Any]], reference: str) -> str:
    """The section of ``summary.md`` on the paired differences against ``reference``."""
    head = (f"## Paired differences against `{reference}`\n\n"
            f"Every other policy minus `{reference}`, episode by episode on the same reset seeds (for a trained "
            "policy, each training seed's run of an episode against the reference's): the mean difference with its "
            "95 % paired bootstrap interval (the episodes resampled, each with the pairs of every training seed on "
            "it; 10,000 resamples, seed 0). "
            "**Bold**: separated, Holm's adjusted p-value <= 0.05 over all the comparisons of the same task and "
            "scenario (every policy and metric); the p-value is McNemar's exact test on the discordant episodes "
            "for success and settled, the bootstrap's for the others. An interval that excludes 0 is not "
            "separated where the correction for the table's many comparisons says it could be chance. "
            "p-values and the discordant counts: `paired.csv`.\n\n")
    if not rows:
        return head + f"No comparison: `{reference}` is the only policy of every table it runs in.\n"
    separated = sum(row["separated"] for row in rows)
    return head + f"{separated} of {len(rows)} comparisons separated.\n\n" + paired_markdown(rows)


__all__ = [
    "ALPHA", "BINARY_METRICS", "DEFAULT_REFERENCE", "PAIRED_COLUMNS", "PAIRED_METRICS", "Runs", "check_reference",
    "default_reference", "episode_differences", "paired_markdown", "paired_rows", "paired_section", "read_paired_csv",
    "table_rows", "write_paired_csv",
]
