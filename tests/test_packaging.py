"""The distribution ships every subpackage (a regular install, not only an editable one, has the CLI)."""

from __future__ import annotations

from pathlib import Path

import tomllib
from setuptools import find_packages

ROOT = Path(__file__).resolve().parents[1]


def test_package_discovery_finds_every_subpackage():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    include = config["tool"]["setuptools"]["packages"]["find"]["include"]
    found = set(find_packages(where=str(ROOT), include=include))
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "micron_cov").rglob("__init__.py")}
    assert on_disk <= found and "micron_cov.cli" in found


def test_console_script_points_at_the_click_group():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert config["project"]["scripts"]["micron-cov"] == "micron_cov.cli:main"
    from micron_cov.cli import main

    assert main.name == "micron-cov"
