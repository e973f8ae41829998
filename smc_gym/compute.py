"""The compute each control step costs: the wall time of a policy's ``predict`` per env-step.

The rollout loop (:func:`smc_gym.evaluation.run_batch`) times every call of each policy's
``predict`` (``time.perf_counter_ns`` around the call, the checks and the law included, the env's
step not) and divides it by the number of envs the call acted for: a sample in microseconds per
env-step. A policy called once per step for all its envs is timed as it runs in the study, batched;
a controller that needs milliseconds per step is a different engineering proposition from one that
needs microseconds, whatever its success rate.

A time is a measurement, not a function of the seeds: it depends on the machine, its load and the
batch size. It is therefore kept apart from everything reproducible. The evaluation writes it to
``compute.csv`` (:func:`write_compute_csv`) and ``compute.md`` (:func:`write_compute_markdown`;
``smc-gym evaluate`` also prints the table), beside ``summary.csv``, whose bytes do not depend on
the machine, the backend or a resumed run; the compute files are outside that contract (a resumed run
keeps the kept jobs' times, measured when they ran, and times the rest anew).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .io import atomic_write, significant, write_csv

COMPUTE_COLUMNS: tuple[str, ...] = ("task", "policy", "calls", "compute_us_median", "compute_us_p99")
"""The columns of ``compute.csv``: a policy's ``predict`` calls on a task, and the median and 99th
percentile over those calls of the microseconds per env-step."""


def compute_row(samples: Sequence[np.ndarray], *, task: str, policy: str) -> dict[str, Any]:
    """One row of :data:`COMPUTE_COLUMNS` from the per-call samples (us per env-step) of one
    policy on one task, pooled over ``samples`` (the task's jobs, a trained algorithm's seeds)."""
    values = np.concatenate([np.asarray(s, dtype=np.float64).ravel() for s in samples]) if samples else np.zeros(0)
    if values.size == 0:
        median = p99 = float("nan")
    else:
        median, p99 = (float(v) for v in np.percentile(values, [50.0, 99.0]))
    return {"task": task, "policy": policy, "calls": int(values.size), "compute_us_median": median,
            "compute_us_p99": p99}


def compute_rows(samples: Mapping[tuple[str, str], Sequence[np.ndarray]]) -> list[dict[str, Any]]:
    """:func:`compute_row` of each ``(task, policy) -> samples``, in the mapping's order."""
    return [compute_row(s, task=task, policy=policy) for (task, policy), s in samples.items()]


def compute_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """A Markdown table of the rows: task, policy, median and 99th percentile in us per env-step."""
    lines = ["| task | policy | calls | median (us/env-step) | p99 (us/env-step) |", "|---|---|---:|---:|---:|"]
    lines += [f"| {r['task']} | {r['policy']} | {r['calls']} | {r['compute_us_median']:.3g} | "
              f"{r['compute_us_p99']:.3g} |" for r in rows]
    return "\n".join(lines) + "\n"


def compute_text(rows: Sequence[Mapping[str, Any]]) -> str:
    """The rows as plain aligned text, one line per policy and one column per task, each cell
    ``median / p99`` in us per env-step (``-``: not run there); per-seed rows left out (their
    algorithm's row pools them). ``""`` without rows."""
    from .tables import is_seed_row

    chosen = [r for r in rows if not is_seed_row(r)]
    if not chosen:
        return ""
    tasks = list(dict.fromkeys(r["task"] for r in chosen))
    policies = list(dict.fromkeys(r["policy"] for r in chosen))
    table = {(r["task"], r["policy"]): r for r in chosen}
    lines = [["policy", *tasks]]
    lines += [[policy, *(f"{table[(t, policy)]['compute_us_median']:.3g} / {table[(t, policy)]['compute_us_p99']:.3g}"
                         if (t, policy) in table else "-" for t in tasks)] for policy in policies]
    widths = [max(len(line[j]) for line in lines) for j in range(len(lines[0]))]
    return "\n".join("  ".join(c.ljust(w) if j == 0 else c.rjust(w) for j, (c, w) in enumerate(zip(line, widths)))
                     for line in lines) + "\n"


def write_compute_markdown(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write ``compute.md``: a heading, how the numbers are measured, and :func:`compute_markdown`."""
    text = ("# Compute per control step\n\n"
            "Microseconds of each policy's `predict` per env-step: the wall time of each call over the "
            "number of envs it acted for, batched as the evaluation runs it (every episode of a task's "
            "scenarios in one call), median and 99th percentile over the calls (`smc_gym/compute.py`). "
            "A measurement of this machine under its load at the time, not a function of the seeds.\n\n"
            + compute_markdown(rows))
    return atomic_write(path, lambda f: f.write(text))


def write_compute_csv(rows: Sequence[Mapping[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write the rows to a CSV file atomically (columns :data:`COMPUTE_COLUMNS`, floats with 4
    significant digits: a timing is not more precise than that)."""
    return write_csv(path, COMPUTE_COLUMNS, rows, significant(4))


def read_compute_csv(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Read a file of :func:`write_compute_csv` back (``calls`` as int, the times as floats)."""
    with open(path, encoding="utf-8", newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != COMPUTE_COLUMNS:
            raise ValueError(f"{path} is not a compute.csv: its columns are {reader.fieldnames}, expected "
                             f"{list(COMPUTE_COLUMNS)}")
        rows: list[dict[str, Any]] = list(reader)
    for row in rows:
        row["calls"] = int(row["calls"])
        for key in ("compute_us_median", "compute_us_p99"):
            row[key] = float(row[key])
    return rows


__all__ = ["COMPUTE_COLUMNS", "compute_markdown", "compute_row", "compute_rows", "compute_text", "read_compute_csv",
           "write_compute_csv", "write_compute_markdown"]
