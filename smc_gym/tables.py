"""The tables of a comparison: one summary row per record (the labels and the
metrics' aggregates over the episodes), the CSV file, and the Markdown and
plain-text tables drawn from the rows.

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

from .io import atomic_write, atomic_write_text
from .metrics import DERIVED, METRICS, aggregate, episode_metrics
from .rollouts import Rollouts

SUMMARY_KEYS = ("policy", "task", "scenario", "episodes", "seed")


def summary_row(rollouts: Rollouts, seed: int | None = None) -> dict[str, Any]:
    """One table row: the labels and :func:`smc_gym.metrics.aggregate` of the episodes' metrics."""
    r = rollouts
    row: dict[str, Any] = {"policy": r.policy, "task": r.task, "scenario": r.scenario,
                           "episodes": r.n_episodes, "seed": int(r.seeds[0]) if seed is None else seed}
    row.update(aggregate(episode_metrics(r)))
    return row


def summarise(rollouts: Mapping[str, Rollouts] | Iterable[Rollouts]) -> list[dict[str, Any]]:
    """:func:`summary_row` of each record."""
    values = rollouts.values() if isinstance(rollouts, Mapping) else rollouts
    return [summary_row(r) for r in values]


def summary_columns() -> list[str]:
    """The CSV columns: labels, then ``<metric>_{mean,std,worst10}`` for every metric."""
    return [*SUMMARY_KEYS, *(f"{m}_{a}" for m in (*METRICS, *DERIVED) for a in ("mean", "std", "worst10"))]


def write_summary_csv(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write the rows to a CSV file atomically (columns :func:`summary_columns`;
    floats with 6 significant digits, ``inf``/``nan`` spelled so)."""
    columns = summary_columns()

    def write(f: Any) -> None:
        w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        for row in rows:
            w.writerow({c: (f"{row[c]:.6g}" if isinstance(row[c], float) else row[c]) for c in columns})

    return atomic_write(path, write)


def read_summary_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a file of :func:`write_summary_csv` back (numbers as floats/ints)."""
    with open(path, encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        for key, value in row.items():
            if key in ("episodes", "seed"):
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


def table_header(metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                 keys: Sequence[str] = LABEL_KEYS) -> list[str]:
    """Column titles: the label columns ``keys``, then each metric's label and unit."""
    titles = []
    for m, _ in metrics:
        info = METRICS[m] if m in METRICS else DERIVED[m]
        titles.append(f"{info.label} [{info.unit}]" if info.unit else info.label)
    return [*keys, *titles]


def table_cells(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                worst: bool = False, keys: Sequence[str] = LABEL_KEYS) -> list[list[str]]:
    """Text cells of the table: the label columns ``keys``, then the mean of
    each metric (``worst=True``: also the worst-10 % mean in parentheses);
    ``-`` where it does not apply."""
    out = []
    for row in rows:
        cells = [str(row[k]) for k in keys]
        for m, fmt in metrics:
            text = _cell(row[f"{m}_mean"], fmt)
            if worst and text != "-":
                text += f" ({_cell(row[f'{m}_worst10'], fmt)})"
            cells.append(text)
        out.append(cells)
    return out


def summary_markdown(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS,
                     worst: bool = True, keys: Sequence[str] = LABEL_KEYS) -> str:
    """A Markdown table of the rows (one line per row, label columns ``keys``):
    mean over the episodes, the worst-10 % mean in parentheses (``worst``)."""
    header = [h.replace("|", "\\|") for h in table_header(metrics, keys)]
    buf = io.StringIO()
    buf.write("| " + " | ".join(header) + " |\n")
    buf.write("|" + "|".join("---" if i < len(keys) else "---:" for i in range(len(header))) + "|\n")
    for cells in table_cells(rows, metrics, worst, keys):
        buf.write("| " + " | ".join(cells) + " |\n")
    return buf.getvalue()


def summary_text(rows: Sequence[Mapping[str, Any]], metrics: Sequence[tuple[str, str]] = TABLE_METRICS) -> str:
    """The table as plain aligned text (means only)."""
    table = [table_header(metrics), *table_cells(rows, metrics)]
    widths = [max(len(r[j]) for r in table) for j in range(len(table[0]))]
    lines = ["  ".join(c.ljust(w) if j < 3 else c.rjust(w) for j, (c, w) in enumerate(zip(r, widths)))
             for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines) + "\n"


def write_summary_markdown(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str],
                           preamble: str = "") -> Path:
    """Write ``preamble`` then :func:`summary_markdown` to ``path`` atomically."""
    return atomic_write_text(path, preamble + summary_markdown(rows))


# The compact table (README): the main metrics only.
COMPACT_METRICS: tuple[tuple[str, str], ...] = (
    ("success", ".2f"), ("rmse_x", ".3f"), ("rmse_theta", ".4f"), ("settled", ".2f"),
    ("settling_time_settled", ".1f"), ("control_energy", ".0f"), ("chattering", ".0f"),
)


def compact_markdown(rows: Sequence[Mapping[str, Any]], scenario: str = "nominal") -> str:
    """The main metrics (means) of one scenario, one line per task x policy."""
    return summary_markdown([r for r in rows if r["scenario"] == scenario], COMPACT_METRICS, worst=False,
                            keys=("task", "policy"))


def scenario_markdown(rows: Sequence[Mapping[str, Any]], metric: str = "rmse_x", fmt: str = ".3f") -> str:
    """One metric's mean per task x policy (lines) and scenario (columns); a
    cell whose success rate is below 1 also shows it, e.g. ``5.02 (25 %)``."""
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
            text = format(row[f"{metric}_mean"], fmt)
            if row["success_mean"] < 1.0:
                text += f" ({100 * row['success_mean']:.0f} %)"
            cells.append(text)
        out.append(f"| {task} | {policy} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"


def overview_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The two compact tables of ``summary.md``'s overview (and the README)."""
    parts = []
    if any(r["scenario"] == "nominal" for r in rows):
        parts.append("Scenario `nominal` (d = 0.4 sin t), mean over the episodes:\n\n" + compact_markdown(rows))
    parts.append("RMSE of x - x_d [m] in every scenario (success rate in parentheses where below 100 %):\n\n"
                 + scenario_markdown(rows))
    return "\n".join(parts)


__all__ = [
    "COMPACT_METRICS", "LABEL_KEYS", "SUMMARY_KEYS", "TABLE_METRICS", "compact_markdown", "overview_markdown",
    "read_summary_csv", "scenario_markdown", "summarise", "summary_columns", "summary_markdown", "summary_row",
    "summary_text", "table_cells", "table_header", "write_summary_csv", "write_summary_markdown",
]
