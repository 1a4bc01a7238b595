"""The package's structure: what one module uses of another is public.

A name starting with an underscore is private to the module that defines
it. This test reads every module of the package (as text, nothing is run)
and fails on any ``from micron_cov.x import _name`` (relative or absolute)
and on any ``module._name`` where ``module`` is a micron_cov module imported
by name, so that what is shared stays public and documented.
"""

from __future__ import annotations

import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "micron_cov"


def _private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _ours(node):
    """Whether an ``ImportFrom`` imports from the package itself."""
    return bool(node.level) or (node.module or "").split(".")[0] == "micron_cov"


def private_uses(path):
    """``(line, text)`` of every private name of another module that a file uses."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    modules, found = set(), []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and _ours(node):
            for alias in node.names:
                if _private(alias.name):
                    found.append((node.lineno, f"from {'.' * node.level}{node.module or ''} import {alias.name}"))
                modules.add(alias.asname or alias.name)  # may be a module (from . import sources as src)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "micron_cov":
                    modules.add(alias.asname or alias.name)
    for node in ast.walk(tree):
        if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                and node.value.id in modules and _private(node.attr)):
            found.append((node.lineno, f"{node.value.id}.{node.attr}"))
    return found


def test_no_private_name_is_used_across_modules():
    offences = [f"{path.relative_to(PACKAGE.parent)}:{line}: {text}"
                for path in sorted(PACKAGE.rglob("*.py")) for line, text in private_uses(path)]
    assert not offences, "private names used across modules:\n" + "\n".join(offences)


def test_the_check_finds_a_private_import(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from ..engine import plan as p\nfrom .plots import _pyplot\nx = p._Run\n")
    assert [text for _, text in private_uses(probe)] == ["from .plots import _pyplot", "p._Run"]
