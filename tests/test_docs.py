"""The docs site: a page for every registered env id (and none for an id that is not), pages
written from the code that match it, a strict build, and a README that stays a user's page."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import pytest
import yaml

import logmppi_gym
from logmppi_gym.envs import ENV_IDS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
ENV_PAGES = DOCS / "environments"


def reference_pages():
    path = DOCS / "_scripts" / "reference_pages.py"
    spec = importlib.util.spec_from_file_location("reference_pages", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def nav_files(entries) -> list[str]:
    """Every page file named in mkdocs.yml's ``nav``."""
    out = []
    for entry in entries:
        value = next(iter(entry.values())) if isinstance(entry, dict) else entry
        out += nav_files(value) if isinstance(value, list) else [value]
    return out


def test_every_registered_id_has_a_page_and_every_page_is_a_registered_id():
    pages = {p.stem for p in ENV_PAGES.glob("*.md")} - {"index"}
    ids = {env_id.split("/", 1)[1] for env_id in ENV_IDS}
    assert pages == ids
    for page in ENV_PAGES.glob("*.md"):
        for named in re.findall(r"logmppi_gym/[A-Za-z]+-v\d+", page.read_text()):
            assert named in gym.registry, f"{page.name} names {named}, which is not registered"
        if page.stem != "index":
            assert (ENV_PAGES / f"{page.stem}.png").is_file(), f"{page.stem} has no frame"


def test_every_env_page_is_in_the_sites_navigation():
    config = yaml.load((ROOT / "mkdocs.yml").read_text(), Loader=yaml.BaseLoader)
    listed = set(nav_files(config["nav"]))
    for page in ENV_PAGES.glob("*.md"):
        assert f"environments/{page.name}" in listed, page.name
    for name in listed:
        assert (DOCS / name).is_file(), f"mkdocs.yml lists {name}, which does not exist"


def test_the_pages_written_from_the_code_match_it():
    """A changed docstring, default or preset without its page rewritten fails here:
    ``python docs/_scripts/reference_pages.py`` rewrites them."""
    assert reference_pages().main(["--check"]) == 0


@pytest.mark.slow
def test_the_site_builds_strict(tmp_path):
    """No broken link, no missing page, the API reference found (mkdocs.yml sets strict)."""
    result = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    assert "MPPIConfig" in api and "num_samples" in api


def test_the_readme_is_short_and_speaks_of_the_project_only():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 220
    assert not re.search(r"\buncommitted\b", text, re.IGNORECASE)
    assert not re.search(r"\b[0-9a-f]{7,40}\b", text), "a commit hash in the README"
    quick = text.split("## Quick start", 1)[1].split("```")[1]
    assert 'pip install "torch==2.13.0" -e . && logmppi-gym demo' in quick
    ci = (ROOT / ".ci" / "run").read_text()
    test_line = next(line for line in quick.splitlines() if "pytest" in line)
    assert test_line.strip() in ci


def test_nothing_calls_lambda_an_inverse_temperature():
    # The weights are exp(-(S - min S) / lambda): lambda is the temperature.
    files = [*DOCS.rglob("*.md"), *(ROOT / "logmppi_gym").rglob("*.py"), ROOT / "README.md"]
    wrong = [str(f) for f in files if "inverse temperature" in f.read_text().lower()]
    assert not wrong


def test_make_rl_env_is_at_the_top_level_beside_make_agent():
    from logmppi_gym.envs.rl import make_rl_env

    assert logmppi_gym.make_rl_env is make_rl_env
    assert "make_rl_env" in logmppi_gym.__all__


def test_nothing_cites_a_file_that_is_not_in_the_repository():
    # The paper is cited by section, equation or table, the authors' code by its repository.
    files = [*DOCS.rglob("*.md"), *(ROOT / "logmppi_gym").rglob("*.py"), ROOT / "README.md"]
    assert [str(f) for f in files if "PAPER.md" in f.read_text()] == []
