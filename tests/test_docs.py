"""The documentation site covers the product: every public module has its reference page,
every page is in the navigation, the notebook is the one the tests execute."""

from __future__ import annotations

import importlib
import pkgutil
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PACKAGES = ("kinematics", "planning", "optim", "studies")


def _public_modules(package: str) -> list[str]:
    """Every module and subpackage under ``package`` with no ``_``-prefixed part."""
    root = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(root.__path__, package + "."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return names


def _documented() -> set[str]:
    text = "\n".join(p.read_text(encoding="utf-8") for p in (DOCS / "api").glob("*.md"))
    return set(re.findall(r"^::: ([\w.]+)\s*$", text, re.M))


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_module_has_a_reference_entry(package):
    modules = [m for m in _public_modules(package) if m != package]
    assert len(modules) >= 5
    missing = sorted(set(modules) - _documented())
    assert not missing, f"no '::: module' entry under docs/api/ for {missing}"


def test_every_reference_entry_is_a_real_module():
    for name in _documented():
        importlib.import_module(name)  # a renamed module fails here, not in mkdocs


def test_every_page_is_in_the_navigation_and_exists():
    config = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    nav = config.split("\nnav:\n", 1)[1].split("\nmarkdown_extensions:", 1)[0]
    listed = set(re.findall(r":\s+([\w./-]+\.(?:md|ipynb))\s*$", nav, re.M))
    pages = {str(p.relative_to(DOCS)) for p in DOCS.rglob("*") if p.suffix in (".md", ".ipynb")}
    assert listed == pages
    for section in ("getting-started.md", "how-to/urdf.md", "how-to/cartesian.md",
                    "how-to/export.md", "how-to/scale.md", "how-to/waypoints.md",
                    "explanation/formulation.md", "explanation/guarantees.md",
                    "benchmarks.md", "tour.ipynb"):  # fmt: skip
        assert section in listed, section


def test_the_site_shows_the_notebook_the_tests_execute():
    page = DOCS / "tour.ipynb"
    assert page.is_symlink() and page.resolve() == (ROOT / "examples" / "tour.ipynb").resolve()
    config = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    assert "- mkdocs-jupyter:" in config
    assert '"mkdocs-jupyter' in (ROOT / "pyproject.toml").read_text(encoding="utf-8")


def test_benchmarks_page_gives_machine_load_and_command_for_its_tables():
    text = (DOCS / "benchmarks.md").read_text(encoding="utf-8")
    assert "2-core machine" in text and "load average" in text
    for script in ("bench_optim.py", "bench_study.py", "bench_long_path.py", "bench_bound.py"):
        assert script in text, script
