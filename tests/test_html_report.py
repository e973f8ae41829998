"""``smc-gym report``: one self-contained HTML file, checked as text and in a real browser.

The fast tests build the page from small output folders written with the studies' own writers
(``write_summary_csv``, ``write_paired_csv``, the robustness command's ``write_csv``) and tiny
real PNG/GIF files; the slow one runs the studies themselves (one task, two controllers, a
quick robustness study of two sweeps). The browser is Debian's headless Chromium (``.ci/run``
installs it where it is missing); without it the browser tests skip, saying so. Each browser test
keeps its screenshot under its pytest tmp dir and copies it to ``test-artifacts/`` of the
repository (ignored by git).
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from smc_gym import cli
from smc_gym.commands.robustness import BREAK_COLUMNS, ROA_COLUMNS, write_csv
from smc_gym.html_report import package_versions
from smc_gym.io import atomic_write_text
from smc_gym.paired import PAIRED_COLUMNS, write_paired_csv
from smc_gym.tables import SUMMARY_KEYS, summary_columns, write_summary_csv

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"
MINE = "my<pd>&co"  # a label that must reach the page escaped
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_browser = pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (.ci/run installs Debian's)")


def image(path: Path, size: tuple[int, int], colour: str, fmt: str) -> Path:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.new("RGB", size, colour).save(path, format=fmt)
    return path


def summary_row(policy: str, k: int) -> dict:
    row = {c: 0.1 * (k + 1) for c in summary_columns() if c not in SUMMARY_KEYS}
    row.update(policy=policy, task="stabilise", scenario="nominal", episodes=3, seed=1000, training_seeds="")
    for column in row:
        if column.endswith("_n"):
            row[column] = 3
    return row


def paired_row(metric: str, separated: bool) -> dict:
    row = dict.fromkeys(PAIRED_COLUMNS, "")
    row.update(task="stabilise", scenario="nominal", policy=MINE, reference="asmc", metric=metric,
               test="bootstrap", n_episodes=3, n_pairs=3, mean_diff=-0.25, ci_low=-0.5, ci_high=-0.125,
               p_value=0.01, p_holm=0.02 if separated else 0.5, separated=separated, better=MINE)
    return row


@pytest.fixture
def folders(tmp_path):
    """An evaluation folder, a robustness folder and a GIF, as the commands write them."""
    evaluation, robustness = tmp_path / "evaluation", tmp_path / "robustness"
    write_summary_csv([summary_row("asmc", 0), summary_row(MINE, 1)], evaluation / "summary.csv")
    atomic_write_text(evaluation / "summary.md", "# Results\n\nRegenerate: `smc-gym evaluate --tasks stabilise`\n")
    write_paired_csv([paired_row("rmse_x", True), paired_row("chattering", False)], evaluation / "paired.csv")
    image(evaluation / "figures" / "overlay_stabilise_nominal.png", (40, 30), "red", "PNG")
    image(evaluation / "figures" / "metrics_stabilise.png", (40, 30), "blue", "PNG")
    breaks = [{"sweep": "delay", "task": "stabilise", "policy": p, "direction": "up", "breaking_point": level,
               "success": 1.0, "success_lo": 0.5, "success_hi": 1.0, "first_failure": 7.0, "in_range": True}
              for p, level in (("asmc", 6.0), (MINE, 2.0))]
    write_csv(robustness / "breaking_points.csv", BREAK_COLUMNS, breaks)
    write_csv(robustness / "roa_area.csv", ROA_COLUMNS,
              [{"grid": "roa-theta-x", "task": "stabilise", "policy": p, "points": 5, "fraction": 0.5, "area": 3.0,
                "area_unit": "rad x m", "extent": "x"} for p in ("asmc", MINE)])
    atomic_write_text(robustness / "breaking_points.md",
                      "# Robustness\n\nRegenerate: `smc-gym robustness --quick`\n\nEvery cell: 3 episodes on "
                      "reset seeds 5000..5002, the same for every policy.\n")
    image(robustness / "figures" / "sweep_delay.png", (50, 20), "green", "PNG")
    image(robustness / "figures" / "roa-theta-x.png", (20, 50), "black", "PNG")
    gif = image(tmp_path / "animation.gif", (30, 30), "white", "GIF")
    return evaluation, robustness, gif


def report_from(folders, out: Path) -> str:
    evaluation, robustness, gif = folders
    status = cli.main(["report", "--from-evaluation", str(evaluation), "--from-robustness", str(robustness),
                       "--from-animation", str(gif), "--out", str(out)])
    assert status == 0
    return out.read_text(encoding="utf-8")


def test_page_holds_every_part_embedded_and_escaped(folders, tmp_path):
    page = report_from(folders, tmp_path / "report.html")
    sources = re.findall(r'<img src="([^"]*)"', page)
    # 2 evaluation figures, the sweep, the region of attraction, the animation: all inline.
    assert len(sources) == 5
    assert all(s.startswith(("data:image/png;base64,", "data:image/gif;base64,")) for s in sources)
    assert sum(s.startswith("data:image/gif") for s in sources) == 1
    assert not re.search(r'(src|href)="(?!data:|#)', page)  # nothing fetched: no file, no network
    assert "<link" not in page and "<script" not in page
    assert MINE not in page and html.escape(MINE) in page
    # The separated difference is marked, the other is not.
    assert re.search(r'<td class="sep">-0\.25 \[-0\.5, -0\.125\] p=0\.02</td>', page)
    assert '<td>-0.25 [-0.5, -0.125] p=0.5</td>' in page
    assert "smc-gym evaluate --tasks stabilise" in page and "smc-gym robustness --quick" in page
    assert "reset seeds 5000..5002" in page and "3 episodes on reset seeds 1000..1002" in page
    assert f'<td class="l">numpy</td><td class="l">{np.__version__}</td>' in page
    assert package_versions()["numpy"] == np.__version__


def test_input_folder_without_its_files_is_refused(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["report", "--from-evaluation", str(tmp_path), "--out", str(tmp_path / "r.html")])
    assert stop.value.code == 2
    message = capsys.readouterr().err.strip().splitlines()[-1]
    assert message.startswith("smc-gym report: error: --from-evaluation") and "summary.csv" in message
    assert not (tmp_path / "r.html").exists()


CHECK = """<script>
window.addEventListener('load', () => {
  const images = [...document.images];
  const out = {images: images.length, broken: images.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.alt),
               tables: [...document.querySelectorAll('table')].map(t => t.rows.length),
               sections: [...document.querySelectorAll('h2')].map(h => h.id)};
  const pre = document.createElement('pre'); pre.id = 'check'; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def browser_check(page: Path, tmp_path: Path, name: str) -> dict:
    """Open the page in headless Chromium: what a script saw after the load event (every image's
    naturalWidth, the tables' rows), and a screenshot kept under tmp_path and test-artifacts/."""
    probe = tmp_path / "probe.html"  # the page plus a checking script; the report itself has none
    probe.write_text(page.read_text(encoding="utf-8").replace("</body>", CHECK + "</body>"), encoding="utf-8")
    flags = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    dom = subprocess.run([*flags, "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
                         capture_output=True, text=True, timeout=120, check=True).stdout
    found = re.search(r'<pre id="check">(.*?)</pre>', dom, re.DOTALL)
    assert found, f"the checking script did not run; chromium printed {dom[:300]!r}"
    shot = tmp_path / f"{name}.png"
    subprocess.run([*flags, "--window-size=1280,2000", f"--screenshot={shot}", page.as_uri()],
                   capture_output=True, timeout=120, check=True)
    from PIL import Image

    with Image.open(shot) as taken:
        assert taken.size == (1280, 2000)
        assert len(set(taken.convert("L").getdata())) > 10  # drawn text and figures, not a blank page
    ARTIFACTS.mkdir(exist_ok=True)
    shutil.copy(shot, ARTIFACTS / shot.name)
    return json.loads(html.unescape(found.group(1)))


@needs_browser
def test_chromium_loads_every_figure_and_table(folders, tmp_path):
    out = tmp_path / "report.html"
    report_from(folders, out)
    seen = browser_check(out, tmp_path, "report-synthetic")
    assert seen["images"] == 5 and seen["broken"] == []
    # results, paired (one table), breaking points, region of attraction, provenance, versions
    assert len(seen["tables"]) == 6 and all(rows >= 2 for rows in seen["tables"])
    assert seen["sections"][:3] == ["results", "paired", "breaking"] and "provenance" in seen["sections"]


@pytest.mark.slow
@needs_browser
def test_report_runs_the_studies_and_renders(tmp_path):
    """The whole command on tiny real runs: every table and figure has both controllers."""
    out = tmp_path / "report.html"
    status = cli.main(["report", "--tasks", "stabilise", "--policies", "lqr,asmc", "--scenarios", "nominal",
                       "--episodes", "2", "--quick", "--robustness-episodes", "2", "--sweeps", "delay,roa",
                       "--jobs", "1", "--out", str(out)])
    assert status == 0
    runs = tmp_path / "report-runs"
    assert {p.name for p in runs.iterdir()} == {"evaluation", "robustness", "animation.gif"}
    page = out.read_text(encoding="utf-8")
    for section in ("results", "paired", "breaking", "roa"):
        part = page.split(f'id="{section}"')[1].split("<h2")[0]
        assert "lqr" in part and ("asmc" in part), section
    seen = browser_check(out, tmp_path, "report-run")
    # overlay + metrics, the delay sweep, two region-of-attraction grids, the animation
    assert seen["images"] == 6 and seen["broken"] == []
    assert "smc-gym evaluate --out" in page and "smc-gym robustness --out" in page
