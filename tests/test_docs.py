"""The documentation: the site builds with warnings as errors, each environment
page has Gymnasium's sections, and every ``python`` code block of the README and
of the pages runs.

Code blocks run page by page: a page's blocks in order, in one namespace (a
later block may use an earlier one's names, as a reader would), in a fresh
temporary working folder per page. A command that must not run here (a
training run, a full study) is a ``bash`` block, not a ``python`` one. The
Sphinx build and the pages whose examples load torch are marked ``slow``.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"



def _script(name: str):
    spec = importlib.util.spec_from_file_location(name, DOCS / "_scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


gen_env_pages = _script("gen_env_pages")
gen_api_page = _script("gen_api_page")

# The hand-written pages (the generated environment pages are checked below, not run).
PAGES = sorted([ROOT / "README.md", *DOCS.glob("*.md"), DOCS / "environments" / "index.md"])
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.DOTALL | re.MULTILINE)


def code_blocks(text: str) -> list[tuple[str, str]]:
    """The fenced blocks of a Markdown text at the start of a line: (info string, code)."""
    return [(match.group(1).strip(), match.group(2)) for match in FENCE.finditer(text)]


def python_blocks(path: Path) -> list[str]:
    return [code for info, code in code_blocks(path.read_text()) if info == "python"]


def test_code_blocks_are_found():
    """The block finder sees what a Markdown renderer sees, so no example escapes the run."""
    text = "intro\n```python\nx = 1\n```\n\n```bash\nls\n```\n  ```python\nindented\n  ```\n```python\ny = x\n```\n"
    assert code_blocks(text) == [("python", "x = 1\n"), ("bash", "ls\n"), ("python", "y = x\n")]
    # Every python example is marked the one way the runner looks for.
    for page in PAGES:
        infos = {info for info, _ in code_blocks(page.read_text())}
        assert not {"py", "Python", "python3", "{code-block} python"} & infos, page


# Pages whose examples import torch and Stable-Baselines3 (4-10 s on the 2-core machine before the
# first line of the example runs) are in the full suite only.
SLOW_PAGES = {"usage.md", "training.md"}
PAGES_WITH_CODE = [p for p in PAGES if python_blocks(p)]


@pytest.mark.parametrize("page", [pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW_PAGES else p
                                  for p in PAGES_WITH_CODE], ids=[str(p.relative_to(ROOT)) for p in PAGES_WITH_CODE])
def test_python_blocks_run(page, tmp_path, monkeypatch):
    blocks = python_blocks(page)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    namespace: dict = {"__name__": "__doc_example__"}
    for k, code in enumerate(blocks):
        try:
            # dont_inherit: the block runs as a user's script would, without this file's future import
            exec(compile(code, f"{page.relative_to(ROOT)} block {k + 1}", "exec", dont_inherit=True), namespace)
        except Exception as exc:
            raise AssertionError(f"{page.relative_to(ROOT)}: python block {k + 1} raised "
                                 f"{type(exc).__name__}: {exc}\n{code}") from exc


def test_every_page_with_examples_is_run():
    """The pages with python examples are the ones the site and the README have."""
    with_examples = {p.name for p in PAGES_WITH_CODE}
    assert {"README.md", "usage.md", "controllers.md", "training.md", "index.md"} <= with_examples


def test_env_pages_have_gymnasium_sections_and_task_facts(tmp_path):
    """Without Sphinx: the generator writes one page per id, each with Gymnasium's
    sections in order, its task's entry, its own horizon and its GIF."""
    import smc_gym
    from smc_gym.tasks import TASKS

    pages = gen_env_pages.write_pages(tmp_path)
    assert sorted(p.stem for p in pages) == sorted(smc_gym.ENV_IDS)
    for name, task in TASKS.items():
        text = (tmp_path / f"{smc_gym.env_id(name)}.md").read_text()
        headings = re.findall(r"^## (.+)$", text, flags=re.MULTILINE)
        assert [h for h in headings if h in gen_env_pages.SECTIONS] == list(gen_env_pages.SECTIONS)
        assert f"Thesis section {task.thesis_section}" in text
        assert f"truncation at the {task.horizon:g} s horizon ({round(task.horizon / 0.01)} steps" in text
        assert f"](../figures/{name}.gif)" in text and (DOCS / "figures" / f"{name}.gif").is_file()
    balance = (tmp_path / "SmcCartPole-balance-v0.md").read_text()
    assert "the cart is free: never \"lost\"" in balance and "`r = (1 + cos theta)/2`." in balance
    track = (tmp_path / "SmcCartPole-track-v0.md").read_text()
    assert "\"lost\" at `|x - x_d| > 10` m" in track and "the cart is free: never" not in track


def test_generator_refuses_a_docstring_without_a_section():
    doc = "\n".join(f"## {s}\n\ntext\n" for s in gen_env_pages.SECTIONS if s != "Rewards")
    with pytest.raises(ValueError, match="Rewards"):
        gen_env_pages.docstring_sections(doc)


def test_api_page_covers_every_public_module():
    """The reference is made from the package's own module list, so none is left out or stale."""
    text = gen_api_page.page()
    modules = gen_api_page.public_modules()
    assert {"dynamics", "env", "controllers.smc", "training.train", "commands.evaluate"} <= set(modules)
    documented = re.findall(r"^\.\. automodule:: smc_gym\.(\S+)$", text, flags=re.MULTILINE)
    assert sorted(documented) == modules
    # In the architecture's order: the core before the policies before the study.
    assert text.index("smc_gym.dynamics`") < text.index("smc_gym.controllers.smc`") < text.index("smc_gym.stats`")


def test_readme_is_a_front_page():
    lines = (ROOT / "README.md").read_text().splitlines()
    assert len(lines) <= 250, f"README.md has {len(lines)} lines; the manual belongs in docs/"
    # The CI script runs exactly the README's test command.
    ci = (ROOT / ".ci" / "run").read_text()
    readme = "\n".join(lines)
    test_command = next(line for line in readme.splitlines() if 'pip install -e ".[test]"' in line)
    for step in test_command.split(" && ")[2:]:
        assert step in ci, step


def test_readme_links_and_images_exist():
    """The README is read on GitHub and PyPI, outside the Sphinx build that checks the pages' links."""
    targets = re.findall(r"\]\(([^)#\s]+)[^)]*\)", (ROOT / "README.md").read_text())
    local = [t for t in targets if "://" not in t]
    assert local, "the README links into the documentation"
    for target in local:
        assert (ROOT / target).exists(), target


class _Headings(HTMLParser):
    def __init__(self):
        super().__init__()
        self.headings: list[str] = []
        self._level: str | None = None

    def handle_starttag(self, tag, attrs):
        if tag in ("h1", "h2"):
            self._level, self.headings = tag, [*self.headings, ""]

    def handle_endtag(self, tag):
        if tag == self._level:
            self._level = None

    def handle_data(self, data):
        if self._level is not None:
            self.headings[-1] += data


@pytest.mark.slow
def test_sphinx_build_with_warnings_as_errors(tmp_path):
    """``sphinx-build -W`` passes, and each environment's page has Gymnasium's sections."""
    import smc_gym

    out = tmp_path / "html"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    result = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
                             "-d", str(tmp_path / "doctrees"), str(DOCS), str(out)],
                            capture_output=True, text=True, env=env, cwd=ROOT, timeout=600)
    assert result.returncode == 0, result.stderr[-4000:]
    for env_id in smc_gym.ENV_IDS:
        page = out / "environments" / f"{env_id}.html"
        assert page.is_file(), page
        parser = _Headings()
        parser.feed(page.read_text())
        headings = [h.replace("\u00b6", "").strip() for h in parser.headings]
        assert headings[0] == env_id
        for section in gen_env_pages.SECTIONS:
            assert section in headings, (env_id, section, headings)
    assert (out / "api.html").is_file() and "smc_gym.dynamics" in (out / "api.html").read_text()
