"""One self-contained HTML page from the files of an evaluation and a robustness study.

:func:`build_html` reads the folders that ``smc-gym evaluate --out`` (``summary.csv``,
``paired.csv``, ``summary.md``, ``figures/``) and ``smc-gym robustness --out``
(``breaking_points.csv``, ``roa_area.csv``, ``breaking_points.md``, ``figures/``) write, and
the GIF of ``smc-gym animate``, and returns one page: the results table with its 95 %
intervals, the paired differences against the reference, the breaking points, the sweep
curves, the region-of-attraction panels, the animation and where it all came from (the
command lines, the seeds, the package versions). Every figure is a base64 ``data:`` URI and the
style is inline, so the file reads offline, alone; every text taken from the files is escaped
(:func:`html.escape`). :func:`write_html` writes it atomically. ``smc-gym report``
(:mod:`smc_gym.commands.report`) is its command line.

Only the standard library and the table readers of the package: no matplotlib (the figures are
the PNGs the studies wrote), no torch.
"""

from __future__ import annotations

import base64
import csv
import datetime
import html
import importlib.metadata
import os
import platform
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .io import atomic_write_text
from .tables import TABLE_METRICS, is_seed_row, read_summary_csv

# The distributions whose versions the page names (absent ones say so).
VERSIONED = ("smc-gym", "numpy", "scipy", "numba", "gymnasium", "torch", "stable-baselines3", "sb3-contrib",
             "matplotlib")

MIME = {".png": "image/png", ".gif": "image/gif"}

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1200px; margin: 1em auto; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; white-space: nowrap; }
th { background: #f0f0f0; } td.l, th.l { text-align: left; }
td.sep { font-weight: bold; background: #eef6ee; }
img { max-width: 100%; display: block; margin: 0.5em 0; }
code, pre { background: #f6f6f6; } pre { padding: 0.5em; overflow-x: auto; white-space: pre-wrap; }
.wide { overflow-x: auto; }
.note { color: #555; font-size: 0.9em; }
"""


def esc(value: Any) -> str:
    """``value`` as text, escaped for HTML (quotes too)."""
    return html.escape(str(value), quote=True)


def data_uri(path: str | os.PathLike[str]) -> str:
    """The file as a ``data:`` URI (PNG or GIF, base64)."""
    path = Path(path)
    mime = MIME.get(path.suffix.lower())
    if mime is None:
        raise ValueError(f"figure {str(path)!r}: not a PNG or GIF (allowed suffixes: {', '.join(MIME)})")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def figure(path: str | os.PathLike[str], caption: str) -> str:
    """An embedded image with its caption."""
    return (f'<figure><img src="{data_uri(path)}" alt="{esc(caption)}">'
            f"<figcaption class=\"note\">{esc(caption)}</figcaption></figure>\n")


def table(columns: Sequence[str], rows: Iterable[Sequence[Any]], left: int = 1,
          marked: Iterable[tuple[int, int]] = ()) -> str:
    """An HTML table: the first ``left`` columns left-aligned, the cells ``(row, column)`` of
    ``marked`` highlighted (a separated difference)."""
    marks = set(marked)
    head = "".join(f'<th class="{"l" if k < left else ""}">{esc(c)}</th>' for k, c in enumerate(columns))
    body = []
    for r, row in enumerate(rows):
        cells = []
        for k, value in enumerate(row):
            cls = " ".join(c for c in ("l" if k < left else "", "sep" if (r, k) in marks else "") if c)
            cells.append(f'<td class="{cls}">{esc(value)}</td>' if cls else f"<td>{esc(value)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<div class=\"wide\"><table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table></div>\n"


def read_csv(path: str | os.PathLike[str]) -> list[dict[str, str]]:
    with open(path, encoding="utf-8", newline="") as f:
        return list(csv.DictReader(f))


def number(text: str | float, fmt: str = ".3g") -> str:
    """A CSV cell as a number in ``fmt`` (empty, ``inf`` and ``nan`` kept as they are)."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        return str(text)
    return format(value, fmt) if value == value and abs(value) != float("inf") else str(text)


# ------------------------------------------------------------------ evaluation


def results_rows(rows: Sequence[Mapping[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """The results table: a row per task, scenario and policy (a trained policy's seeds pooled),
    each metric of :data:`smc_gym.tables.TABLE_METRICS` as ``mean [low, high]``."""
    columns = ["task", "scenario", "policy", "episodes", *(m for m, _ in TABLE_METRICS)]
    out = []
    for row in rows:
        cells = [row["task"], row["scenario"], row["policy"], str(row["episodes"])]
        for metric, fmt in TABLE_METRICS:
            mean = number(row[f"{metric}_mean"], fmt)
            low, high = row.get(f"{metric}_mean_low"), row.get(f"{metric}_mean_high")
            cells.append(mean if low is None else f"{mean} [{number(low, fmt)}, {number(high, fmt)}]")
        out.append(cells)
    return columns, out


def results_section(folder: Path) -> str:
    rows = read_summary_csv(folder / "summary.csv")
    pooled = [r for r in rows if not is_seed_row(r)]
    seeds = [r for r in rows if is_seed_row(r)]
    columns, cells = results_rows(pooled)
    text = ["<h2 id=\"results\">Results</h2>",
            "<p class=\"note\">Mean over the episodes (and the training seeds, for a trained policy) with its 95 % "
            "interval in brackets; every policy of a task ran the same seeded episodes. Every column, the "
            "interquartile means and the worst 10 %: <code>summary.csv</code>.</p>", table(columns, cells, left=3)]
    if seeds:
        columns, cells = results_rows(seeds)
        text += ["<details><summary>Per training seed</summary>", table(columns, cells, left=3), "</details>"]
    return "\n".join(text)


def paired_cell(row: Mapping[str, str]) -> str:
    text = f"{number(row['mean_diff'], '+.3g')} [{number(row['ci_low'], '.3g')}, {number(row['ci_high'], '.3g')}]"
    if row.get("p_holm"):
        text += f" p={number(row['p_holm'], '.2g')}"
    return text


def paired_section(folder: Path) -> str:
    """Per task and scenario: a policy per row, a metric per column, each cell the mean
    per-episode difference (policy minus reference) with its paired 95 % interval (and for a 0/1
    metric, McNemar's p-value after Holm's correction); separated cells in bold."""
    path = folder / "paired.csv"
    if not path.is_file():
        return "<h2 id=\"paired\">Paired differences</h2><p>No <code>paired.csv</code> in the evaluation folder.</p>"
    rows = read_csv(path)
    references = list(dict.fromkeys(r["reference"] for r in rows))
    text = ["<h2 id=\"paired\">Paired differences against " + esc(", ".join(references) or "the reference") + "</h2>",
            "<p class=\"note\">Each cell: the mean over the shared episodes of (policy minus reference), with a "
            "paired bootstrap 95 % interval (the episodes resampled, each with the pairs of every training seed "
            "on it); for success and settled, McNemar's exact p-value on the discordant episodes; p= is the "
            "p-value after Holm's correction across the table. "
            "<b>Bold</b>: separated (Holm-corrected, family-wise 5 %); the rest are not separated.</p>"]
    for task, scenario in dict.fromkeys((r["task"], r["scenario"]) for r in rows):
        group = [r for r in rows if r["task"] == task and r["scenario"] == scenario]
        metrics = list(dict.fromkeys(r["metric"] for r in group))
        policies = list(dict.fromkeys(r["policy"] for r in group))
        by = {(r["policy"], r["metric"]): r for r in group}
        cells, marks = [], []
        for i, policy in enumerate(policies):
            line = [policy]
            for j, metric in enumerate(metrics):
                row = by.get((policy, metric))
                line.append("" if row is None else paired_cell(row))
                if row is not None and row["separated"].lower() == "true":
                    marks.append((i, j + 1))
            cells.append(line)
        text += [f"<h3>{esc(task)}, {esc(scenario)}</h3>", table(["policy", *metrics], cells, marked=marks)]
    return "\n".join(text)


def evaluation_figures(folder: Path) -> str:
    """The two figures the evaluation names first (:func:`smc_gym.report.first_figures`), where it drew them."""
    from .report import first_figures

    chosen = first_figures(sorted((folder / "figures").glob("*.png")))
    return "".join(figure(p, f"evaluation: {p.name}") for p in chosen)


# ------------------------------------------------------------------ robustness


def breaking_text(row: Mapping[str, str]) -> str:
    """One side of a breaking point as ``breaking_points.md`` shows it."""
    if not row["breaking_point"]:
        return f"fails at {number(row['first_failure'])}"
    text = number(row["breaking_point"])
    if row["in_range"].lower() != "true":
        text = ("<= " if row["direction"] == "down" else ">= ") + text
    if float(row["success"]) < 1.0:
        text += f" ({float(row['success']):.2f})"
    return text


def breaking_section(folder: Path) -> str:
    rows = read_csv(folder / "breaking_points.csv")
    text = ["<h2 id=\"breaking\">Breaking points</h2>",
            "<p class=\"note\">Walking from the easy end of each sweep (both ways from the nominal level for a "
            "two-sided sweep, shown <code>down .. up</code>), the last level survived before the first failed one; "
            "<code>&gt;= v</code>/<code>&lt;= v</code>: survived to the end of the range; a success rate below 1 "
            "in parentheses. Wilson intervals: <code>breaking_points.csv</code>.</p>"]
    for task in dict.fromkeys(r["task"] for r in rows):
        group = [r for r in rows if r["task"] == task]
        policies = list(dict.fromkeys(r["policy"] for r in group))
        cells = []
        for sweep in dict.fromkeys(r["sweep"] for r in group):
            line = [sweep]
            for policy in policies:
                sides = [breaking_text(r) for r in group if r["sweep"] == sweep and r["policy"] == policy]
                line.append(" .. ".join(dict.fromkeys(sides)))
            cells.append(line)
        text += [f"<h3>{esc(task)}</h3>", table(["sweep", *policies], cells)]
    return "\n".join(text)


def sweeps_section(folder: Path) -> str:
    paths = sorted((folder / "figures").glob("sweep_*.png"))
    body = "".join(figure(p, f"{p.stem[len('sweep_'):]}: success rate against level, Wilson 95 % bands")
                   for p in paths)
    return "<h2 id=\"sweeps\">Sweep curves</h2>\n" + (body or "<p>No sweep figure in the robustness folder.</p>")


def roa_section(folder: Path) -> str:
    text = ["<h2 id=\"roa\">Region of attraction</h2>"]
    path = folder / "roa_area.csv"
    rows = read_csv(path) if path.is_file() else []
    if rows:
        cells = [[r["grid"], r["task"], r["policy"], number(r["area"]), r["area_unit"],
                  f"{100 * float(r['fraction']):.0f} %", r["points"]] for r in rows]
        text.append(table(["grid", "task", "policy", "area", "unit", "fraction", "points per axis"], cells, left=3))
    grids = list(dict.fromkeys(r["grid"] for r in rows))
    for grid in grids:
        png = folder / "figures" / f"{grid}.png"
        if png.is_file():
            text.append(figure(png, f"{grid}: the initial states from which each policy succeeds (green)"))
    if len(text) == 1:
        text.append("<p>No region-of-attraction grid in the robustness folder.</p>")
    return "\n".join(text)


# ------------------------------------------------------------------ provenance


def package_versions(names: Sequence[str] = VERSIONED) -> dict[str, str]:
    """Distribution -> installed version (``not installed`` where absent), Python's version too."""
    out = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def regenerate_line(path: Path) -> str | None:
    """The ``Regenerate: `...``` command of a Markdown file the studies write, if it has one."""
    if not path.is_file():
        return None
    match = re.search(r"Regenerate:\s*`([^`]*)`", path.read_text(encoding="utf-8"))
    return match.group(1) if match else None


def seeds_line(path: Path) -> str | None:
    """The robustness study's ``Every cell: N episodes on reset seeds a..b`` sentence."""
    if not path.is_file():
        return None
    match = re.search(r"Every cell: [^.]*\.\.\d+", path.read_text(encoding="utf-8"))
    return match.group(0) if match else None


def evaluation_seeds(folder: Path) -> str | None:
    rows = read_summary_csv(folder / "summary.csv")
    if not rows:
        return None
    pairs = sorted({(int(r["seed"]), int(r["episodes"])) for r in rows if not is_seed_row(r)})
    return "; ".join(f"{n} episodes on reset seeds {s}..{s + n - 1}" for s, n in pairs)


@dataclass
class Provenance:
    """Where a page came from: the report's command line, the folders it read, and whether it ran them."""

    command: str
    evaluation: Path | None = None
    robustness: Path | None = None
    animation: Path | None = None
    ran: Sequence[str] = ()  # which of evaluation/robustness/animation this command ran itself
    extra: Mapping[str, str] = field(default_factory=dict)


def provenance_section(source: Provenance) -> str:
    rows = [["report", source.command]]
    if source.evaluation is not None:
        rows.append(["evaluation", regenerate_line(source.evaluation / "summary.md") or "(no summary.md)"])
        rows.append(["evaluation seeds", evaluation_seeds(source.evaluation) or ""])
    if source.robustness is not None:
        rows.append(["robustness", regenerate_line(source.robustness / "breaking_points.md")
                     or "(no breaking_points.md)"])
        rows.append(["robustness seeds", seeds_line(source.robustness / "breaking_points.md") or ""])
    rows += [[key, value] for key, value in source.extra.items()]
    for name, where in (("evaluation", source.evaluation), ("robustness", source.robustness),
                        ("animation", source.animation)):
        if where is not None:
            how = "run by this command" if name in source.ran else "read from an earlier run"
            rows.append([f"{name} folder" if name != "animation" else "animation file", f"{where} ({how})"])
    versions = package_versions()
    made = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return "\n".join([
        "<h2 id=\"provenance\">Configuration, seeds and versions</h2>",
        table(["", "command line or setting"], rows, left=2),
        f"<p class=\"note\">Package versions of the environment that wrote this page ({esc(made)}, "
        f"{esc(platform.platform())}); a folder read from an earlier run was written by its own command above.</p>",
        table(["package", "version"], [[k, v] for k, v in versions.items()], left=2)])


# ------------------------------------------------------------------ page


def animation_section(gif: Path | None, caption: str) -> str:
    head = "<h2 id=\"animation\">One episode, side by side</h2>\n"
    if gif is None or not gif.is_file():
        return head + f"<p>{esc(caption)}</p>"
    return head + figure(gif, caption)


def build_html(evaluation: Path | None, robustness: Path | None, animation: Path | None, source: Provenance,
               animation_caption: str = "every policy on the same seeded episode", title: str = "smc-gym report"
               ) -> str:
    """The page (see the module docstring); a part whose folder is ``None`` is left out with a line saying so."""
    parts = [f"<h1>{esc(title)}</h1>"]
    nav = [("results", "Results"), ("paired", "Paired differences"), ("breaking", "Breaking points"),
           ("sweeps", "Sweep curves"), ("roa", "Region of attraction"), ("animation", "Animation"),
           ("provenance", "Configuration")]
    parts.append("<p>" + " · ".join(f'<a href="#{a}">{esc(t)}</a>' for a, t in nav) + "</p>")
    if evaluation is not None:
        parts += [results_section(evaluation), evaluation_figures(evaluation), paired_section(evaluation)]
    else:
        parts.append("<h2 id=\"results\">Results</h2><p>No evaluation in this report.</p>")
    if robustness is not None:
        parts += [breaking_section(robustness), sweeps_section(robustness), roa_section(robustness)]
    else:
        parts.append("<h2 id=\"breaking\">Breaking points</h2><p>No robustness study in this report.</p>")
    parts += [animation_section(animation, animation_caption), provenance_section(source)]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{esc(title)}</title><style>{STYLE}</style></head><body>\n"
            + "\n".join(parts) + "\n</body></html>\n")


def write_html(path: str | os.PathLike[str], page: str) -> Path:
    """Write the page atomically (its folder created if missing)."""
    return atomic_write_text(path, page)


__all__ = ["Provenance", "build_html", "data_uri", "package_versions", "write_html"]
