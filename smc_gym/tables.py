"""The tables of a comparison: one summary row per record (the labels and the
metrics' aggregates over the episodes, with 95 % intervals), the CSV file, and
the Markdown and plain-text tables drawn from the rows.

The rows and the CSV columns (:func:`summary_columns`):

* labels: ``policy``, ``task``, ``scenario``, ``episodes`` (the episodes the row
  pools: for a trained algorithm over several training seeds, all (training
  seed, episode) pairs), ``seed`` (the first reset seed) and ``training_seeds``
  (``""`` for a controller that is not trained; ``"0,1,2"`` on the row of an
  algorithm that pools its seeds, labelled with the algorithm's name, e.g.
  ``ppo``; ``"1"`` on a per-seed row, labelled ``ppo/seed1``: see
  :func:`seed_label`). A user's checkpoint's label names the folder it came
  from (``ppo@models``, ``ppo/seed1@models``: :mod:`smc_gym.checkpoints`).
* ``<metric>_{mean,std,worst10}`` for every metric: mean, population standard
  deviation and worst-10 % mean over the pooled episodes, NaN ignored
  (:func:`smc_gym.metrics.aggregate`).
* for every metric of :data:`INTERVAL_METRICS`, ``<metric>_n``: the episodes
  where the metric is defined (finite), over which the interval columns are
  computed; ``<metric>_mean_{low,high}``: the 95 % interval of the mean;
  ``<metric>_iqm`` and ``<metric>_iqm_{low,high}``: the interquartile mean and
  its 95 % interval. The intervals are stratified bootstrap percentile
  intervals (:func:`smc_gym.stats.stratified_bootstrap`, resampling episodes
  within each training seed; a controller that is not trained, or one seed, is
  one stratum; resampling seed :data:`BOOTSTRAP_SEED`, so a table is
  reproducible to the byte), except ``success_mean_{low,high}``: the Wilson
  interval of the pooled success count (:func:`smc_gym.stats.wilson_interval`).
  Stratified by training seed, an interval holds the seeds fixed: it measures
  how precisely the episodes pin down these checkpoints' performance, not the
  spread between training runs (which three seeds cannot estimate).

Example::

    from smc_gym.tables import summarise, summary_markdown, write_summary_csv
    rows = summarise(compare(policies, "square", "nominal", n_episodes=5))
    write_summary_csv(rows, "results/summary.csv")
    print(summary_markdown(rows))
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .checkpoints import SOURCE_MARK, split_label
from .io import atomic_write_text, significant, write_csv
from .metrics import DERIVED, METRICS, aggregate, episode_metrics
from .rollouts import Rollouts
from .stats import stratified_bootstraps, wilson_interval

SUMMARY_KEYS = ("policy", "task", "scenario", "episodes", "seed", "training_seeds")

# Every metric gets intervals except settling_time, whose mean is inf as soon as one episode never
# settles: its part where it is defined (finite) is settling_time_settled.
INTERVAL_METRICS: tuple[str, ...] = tuple(m for m in (*METRICS, *DERIVED) if m != "settling_time")
INTERVAL_SUFFIXES = ("n", "mean_low", "mean_high", "iqm", "iqm_low", "iqm_high")
# The bootstrap's resampling seed: the same table from the same episodes, byte for byte.
BOOTSTRAP_SEED = 0


def seed_label(policy: str, training_seed: int) -> str:
    """The label of one training seed's row, e.g. ``ppo/seed1``; a user's checkpoint keeps the
    folder it came from at the end (``ppo@models`` -> ``ppo/seed1@models``,
    :func:`smc_gym.checkpoints.user_label`)."""
    name, root = split_label(policy)
    return f"{name}/seed{int(training_seed)}" + ("" if root is None else f"{SOURCE_MARK}{root}")


def is_seed_row(row: Mapping[str, Any]) -> bool:
    """True for the row of one training seed of an algorithm that also has a pooled row."""
    return "/seed" in split_label(str(row["policy"]))[0]


def with_settled(values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-episode values plus ``settling_time_settled`` (the settling time where it is finite, else NaN)."""
    out = dict(values)
    settling = np.asarray(values["settling_time"], dtype=np.float64)
    out["settling_time_settled"] = np.where(np.isfinite(settling), settling, np.nan)
    return out


def interval_estimates(strata: Sequence[Mapping[str, np.ndarray]]) -> dict[str, float | int]:
    """The interval columns (``<metric>_n``, ``_mean_low``, ``_mean_high``, ``_iqm``, ``_iqm_low``,
    ``_iqm_high``) of :data:`INTERVAL_METRICS`, from per-episode values, one mapping per stratum
    (training seed). Each metric is summarised over its finite values; a stratum without any
    drops out; no finite value at all gives ``n = 0`` and NaN.

    The bootstraps of all the metrics run in one :func:`smc_gym.stats.stratified_bootstraps` call: the
    numbers of one :func:`smc_gym.stats.stratified_bootstrap` per metric and statistic, for a fraction
    of the work (metrics defined on the same episodes share their resamples)."""
    defined_by_metric: dict[str, list[np.ndarray]] = {}
    for m in INTERVAL_METRICS:
        per_seed = [np.asarray(v[m], dtype=np.float64) for v in strata]
        defined = [v[np.isfinite(v)] for v in per_seed]
        defined_by_metric[m] = [v for v in defined if v.size]
    summarised = [m for m, defined in defined_by_metric.items() if defined]
    estimates = dict(zip(summarised, stratified_bootstraps([defined_by_metric[m] for m in summarised],
                                                           ("mean", "iqm"), seed=BOOTSTRAP_SEED)))
    out: dict[str, float | int] = {}
    for m, defined in defined_by_metric.items():
        n = int(sum(v.size for v in defined))
        out[f"{m}_n"] = n
        if n == 0:
            out.update({f"{m}_{s}": math.nan for s in INTERVAL_SUFFIXES[1:]})
            continue
        mean, iqm = estimates[m]["mean"], estimates[m]["iqm"]
        low, high = mean.low, mean.high
        if m == "success":
            low, high = wilson_interval(int(round(sum(float(v.sum()) for v in defined))), n)
        out.update({f"{m}_mean_low": low, f"{m}_mean_high": high, f"{m}_iqm": iqm.value,
                    f"{m}_iqm_low": iqm.low, f"{m}_iqm_high": iqm.high})
    return out


def summary_row(rollouts: Rollouts, seed: int | None = None, training_seeds: str = "") -> dict[str, Any]:
    """One table row: the labels, :func:`smc_gym.metrics.aggregate` of the
    episodes' metrics and their intervals (one stratum)."""
    r = rollouts
    return metrics_row(episode_metrics(r), policy=r.policy, task=r.task, scenario=r.scenario,
                       seed=int(r.seeds[0]) if seed is None else seed, training_seeds=training_seeds)


def metrics_row(values: Mapping[str, np.ndarray], *, policy: str, task: str, scenario: str, seed: int,
                training_seeds: str = "") -> dict[str, Any]:
    """:func:`summary_row`'s row from the episodes' metrics (name -> per-episode values,
    :func:`smc_gym.metrics.episode_metrics`'s) and the labels, where no full record is kept."""
    row: dict[str, Any] = {"policy": policy, "task": task, "scenario": scenario,
                           "episodes": int(len(values["success"])), "seed": seed, "training_seeds": training_seeds}
    row.update(aggregate(values))
    row.update(interval_estimates([with_settled(values)]))
    return row


def pooled_row(strata: Sequence[Rollouts], training_seeds: Sequence[int], policy: str) -> dict[str, Any]:
    """The row of an algorithm over its training seeds: ``strata[k]`` holds the episodes of
    training seed ``training_seeds[k]``; every aggregate is over all (seed, episode) pairs,
    the intervals resample episodes within each seed.

    Raises:
        ValueError: no strata, a seed count that does not match, or strata of different tasks or scenarios.
    """
    if not strata or len(strata) != len(training_seeds):
        raise ValueError(f"strata must be one record per training seed, got {len(strata)} records for "
                         f"training_seeds {list(training_seeds)}")
    cells = {(r.task, r.scenario) for r in strata}
    if len(cells) != 1:
        raise ValueError(f"strata must share one task and scenario, got {sorted(cells)}")
    first = strata[0]
    return pooled_metrics_row([episode_metrics(r) for r in strata], training_seeds, policy=policy, task=first.task,
                              scenario=first.scenario, seed=int(first.seeds[0]))


def pooled_metrics_row(per_seed: Sequence[Mapping[str, np.ndarray]], training_seeds: Sequence[int], *, policy: str,
                       task: str, scenario: str, seed: int) -> dict[str, Any]:
    """:func:`pooled_row`'s row from each training seed's episode metrics and the labels.

    Raises:
        ValueError: no seed's metrics, or a seed count that does not match.
    """
    if not per_seed or len(per_seed) != len(training_seeds):
        raise ValueError(f"per_seed must be the metrics of each training seed, got {len(per_seed)} for "
                         f"training_seeds {list(training_seeds)}")
    pooled = {m: np.concatenate([values[m] for values in per_seed]) for m in METRICS}
    row: dict[str, Any] = {"policy": policy, "task": task, "scenario": scenario,
                           "episodes": int(sum(len(values["success"]) for values in per_seed)), "seed": seed,
                           "training_seeds": ",".join(str(int(k)) for k in training_seeds)}
    row.update(aggregate(pooled))
    row.update(interval_estimates([with_settled(values) for values in per_seed]))
    return row


def summarise(rollouts: Mapping[str, Rollouts] | Iterable[Rollouts]) -> list[dict[str, Any]]:
    """:func:`summary_row` of each record."""
    values = rollouts.values() if isinstance(rollouts, Mapping) else rollouts
    return [summary_row(r) for r in values]


def summary_columns() -> list[str]:
    """The CSV columns: labels, ``<metric>_{mean,std,worst10}`` for every metric, then the
    interval columns ``<metric>_{n,mean_low,mean_high,iqm,iqm_low,iqm_high}`` (module docstring)."""
    return [*SUMMARY_KEYS, *(f"{m}_{a}" for m in (*METRICS, *DERIVED) for a in ("mean", "std", "worst10")),
            *(f"{m}_{a}" for m in INTERVAL_METRICS for a in INTERVAL_SUFFIXES)]


def write_summary_csv(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write the rows to a CSV file atomically (columns :func:`summary_columns`;
    floats with 6 significant digits, ``inf``/``nan`` spelled so)."""
    return write_csv(path, summary_columns(), rows, significant(6))


def read_summary_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a file of :func:`write_summary_csv` back (numbers as floats/ints)."""
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for key, value in row.items():
            if key in ("episodes", "seed") or key.endswith("_n"):
                row[key] = int(value)
            elif key not in SUMMARY_KEYS:
                row[key] = float(value)
    return rows


# The table's columns: metric, number format. The full set is in the CSV.
TABLE_METRICS: tuple[tuple[str, str], ...] = (
    ("success", ".2f"), ("rmse_x", ".3f"), ("rmse_theta", ".4f"), ("max_abs_theta", ".3f"),
    ("settled", ".2f"), ("settling_time_settled", ".1f"), ("control_energy", ".0f"), ("chattering", ".0f"),
    ("return", ".0f"), ("final_K_hat", ".1f"),
)


def _cell(value: float, fmt: str) -> str:
    if isinstance(value, float) and math.isnan(value):
        return "-"
    if isinstance(value, float) and math.isinf(value):
        return "inf"
    return format(value, fmt)


LABEL_KEYS = ("task", "scenario", "policy")
# Label columns of the tables that also show per-seed rows.
SEED_LABEL_KEYS = ("task", "scenario", "policy", "training_seeds")
# The columns of the compact and printed tables that show their 95 % interval.
KEY_INTERVALS: tuple[str, ...] = ("success", "rmse_x", "rmse_theta", "control_energy")


def table_header(metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                 keys: Sequence[str] = LABEL_KEYS) -> list[str]:
    """Column titles: the label columns ``keys``, then each metric's label and unit."""
    titles = []
    for m, _ in metrics:
        info = METRICS[m] if m in METRICS else DERIVED[m]
        titles.append(f"{info.label} [{info.unit}]" if info.unit else info.label)
    return [*(k.replace("_", " ") for k in keys), *titles]


def _value_cell(row: Mapping[str, Any], metric: str, fmt: str, worst: bool, interval: bool) -> str:
    text = _cell(row[f"{metric}_mean"], fmt)
    if text == "-":
        return text
    if interval and f"{metric}_mean_low" in row and not math.isnan(row[f"{metric}_mean_low"]):
        text += f" [{_cell(row[f'{metric}_mean_low'], fmt)}, {_cell(row[f'{metric}_mean_high'], fmt)}]"
    if worst:
        text += f" ({_cell(row[f'{metric}_worst10'], fmt)})"
    return text


def table_cells(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                worst: bool = False, keys: Sequence[str] = LABEL_KEYS,
                intervals: Sequence[str] = ()) -> list[list[str]]:
    """Text cells of the table: the label columns ``keys`` (``-`` for an empty
    label), then the mean of each metric, for the metrics in ``intervals`` with
    its 95 % interval in brackets (``worst=True``: also the worst-10 % mean in
    parentheses); ``-`` where it does not apply."""
    out = []
    for row in rows:
        cells = [str(row[k]) if str(row[k]) else "-" for k in keys]
        cells += [_value_cell(row, m, fmt, worst, m in intervals) for m, fmt in metrics]
        out.append(cells)
    return out


def summary_markdown(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                     worst: bool = True, keys: Sequence[str] = LABEL_KEYS, intervals: Sequence[str] = ()) -> str:
    """A Markdown table of the rows (one line per row, label columns ``keys``):
    mean over the episodes, the 95 % interval in brackets for the metrics in
    ``intervals``, the worst-10 % mean in parentheses (``worst``)."""
    header = [h.replace("|", "\\|") for h in table_header(metrics, keys)]
    buf = io.StringIO()
    buf.write("| " + " | ".join(header) + " |\n")
    buf.write("|" + "|".join("---" if i < len(keys) else "---:" for i in range(len(header))) + "|\n")
    for cells in table_cells(rows, metrics, worst, keys, intervals):
        buf.write("| " + " | ".join(cells) + " |\n")
    return buf.getvalue()


def summary_text(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                 intervals: Sequence[str] = KEY_INTERVALS) -> str:
    """The table as plain aligned text: means, with the 95 % interval for the metrics in ``intervals``."""
    table = [table_header(metrics), *table_cells(rows, metrics, intervals=intervals)]
    widths = [max(len(r[j]) for r in table) for j in range(len(table[0]))]
    lines = ["  ".join(c.ljust(w) if j < 3 else c.rjust(w) for j, (c, w) in enumerate(zip(r, widths)))
             for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines) + "\n"


def write_summary_markdown(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str],
                           preamble: str = "") -> Path:
    """Write ``preamble`` then :func:`summary_markdown` to ``path`` atomically."""
    return atomic_write_text(path, preamble + summary_markdown(rows))


# The compact table (docs/evaluation.md): the main metrics only.
COMPACT_METRICS: tuple[tuple[str, str], ...] = (
    ("success", ".2f"), ("rmse_x", ".3f"), ("rmse_theta", ".4f"), ("settled", ".2f"),
    ("settling_time_settled", ".1f"), ("control_energy", ".0f"), ("chattering", ".0f"),
)


def compact_markdown(rows: Sequence[Mapping[str, Any]], scenario: str = "nominal") -> str:
    """The main metrics of one scenario, one line per task x policy (per-seed rows left out):
    means, with the 95 % interval for :data:`KEY_INTERVALS`."""
    chosen = [r for r in rows if r["scenario"] == scenario and not is_seed_row(r)]
    return summary_markdown(chosen, COMPACT_METRICS, worst=False, keys=("task", "policy", "training_seeds"),
                            intervals=KEY_INTERVALS)


def _mean_with_success(row: Mapping[str, Any], metric: str, fmt: str) -> str:
    """A metric's mean, and the success rate where it is below 1: ``5.02 (25 %)``."""
    text = format(row[f"{metric}_mean"], fmt)
    if row["success_mean"] < 1.0:
        text += f" ({100 * row['success_mean']:.0f} %)"
    return text


def overview_text(rows: Sequence[Mapping[str, Any]], scenario: str, metric: str = "rmse_x",
                  fmt: str = ".3f") -> str:
    """One metric's mean in one scenario as plain aligned text, one line per policy and one column
    per task (``-``: not run there); a cell whose success rate is below 1 also shows it. Per-seed
    rows are left out. ``""`` if no row is of ``scenario``."""
    chosen = [r for r in rows if r["scenario"] == scenario and not is_seed_row(r)]
    tasks = list(dict.fromkeys(r["task"] for r in chosen))
    policies = list(dict.fromkeys(r["policy"] for r in chosen))
    table = {(r["task"], r["policy"]): r for r in chosen}
    lines = [["policy", *tasks]]
    lines += [[policy, *(_mean_with_success(table[(t, policy)], metric, fmt) if (t, policy) in table else "-"
                         for t in tasks)] for policy in policies]
    if not policies:
        return ""
    widths = [max(len(line[j]) for line in lines) for j in range(len(lines[0]))]
    return "\n".join("  ".join(c.ljust(w) if j == 0 else c.rjust(w) for j, (c, w) in enumerate(zip(line, widths)))
                     for line in lines) + "\n"


def scenario_markdown(rows: Sequence[Mapping[str, Any]], metric: str = "rmse_x", fmt: str = ".3f") -> str:
    """One metric's mean per task x policy (lines) and scenario (columns); a
    cell whose success rate is below 1 also shows it, e.g. ``5.02 (25 %)``. Per-seed rows are left out."""
    rows = [r for r in rows if not is_seed_row(r)]
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    lines = list(dict.fromkeys((r["task"], r["policy"]) for r in rows))
    table = {(r["task"], r["policy"], r["scenario"]): r for r in rows}
    out = ["| task | policy | " + " | ".join(scenarios) + " |", "|---|---|" + "---:|" * len(scenarios)]
    for task, policy in lines:
        cells = []
        for s in scenarios:
            row = table.get((task, policy, s))
            if row is None:
                cells.append("")
                continue
            cells.append(_mean_with_success(row, metric, fmt))
        out.append(f"| {task} | {policy} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def overview_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The two compact tables of ``summary.md``'s overview (and docs/evaluation.md)."""
    parts = []
    if any(r["scenario"] == "nominal" for r in rows):
        parts.append("Scenario `nominal` (d = 0.4 sin t), mean over the episodes (of all training seeds, for a "
                     "trained policy) with its 95 % interval in brackets:\n\n" + compact_markdown(rows))
    parts.append("RMSE of x - x_d [m] in every scenario (success rate in parentheses where below 100 %):\n\n"
                 + scenario_markdown(rows))
    return "\n".join(parts)


__all__ = [
    "BOOTSTRAP_SEED", "COMPACT_METRICS", "INTERVAL_METRICS", "INTERVAL_SUFFIXES", "KEY_INTERVALS", "LABEL_KEYS",
    "SEED_LABEL_KEYS", "SUMMARY_KEYS", "TABLE_METRICS", "compact_markdown", "interval_estimates", "is_seed_row",
    "metrics_row", "overview_markdown", "overview_text", "pooled_metrics_row", "pooled_row", "read_summary_csv",
    "scenario_markdown",
    "seed_label", "summarise", "summary_columns", "summary_markdown", "summary_row", "summary_text", "table_cells",
    "table_header", "with_settled", "write_summary_csv", "write_summary_markdown",
]
