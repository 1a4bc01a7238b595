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


def _imported_modules(path, text=None):
    """``(line, module)`` of every import of a micron_cov module in a file, top or function level.

    ``path`` places the file in the package (relative imports resolve from it); ``text``, when
    given, is read instead of the file.
    """
    package = list(path.relative_to(PACKAGE.parent).parts[:-1])
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8") if text is None else text)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names if alias.name.split(".")[0] == "micron_cov"]
        elif isinstance(node, ast.ImportFrom) and _ours(node):
            base = package[:len(package) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            found += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]  # a name may be a module
    return found


def validation_imports(path, text=None):
    """``(line, module)`` of every import of micron_cov.validation in a file."""
    return [(line, m) for line, m in _imported_modules(path, text)
            if m == "micron_cov.validation" or m.startswith("micron_cov.validation.")]


def test_no_product_module_imports_the_validation_package():
    """validation/ checks the product; nothing outside it imports it (the top-level API's lazy
    ``propagate_direct`` names its module in a table, it does not import it)."""
    offences = [f"{path.relative_to(PACKAGE.parent)}:{line}: imports {module}"
                for path in sorted(PACKAGE.rglob("*.py")) if "validation" not in path.relative_to(PACKAGE).parts[:1]
                for line, module in validation_imports(path)]
    assert not offences, "product modules importing micron_cov.validation:\n" + "\n".join(offences)


def test_the_check_finds_a_validation_import():
    text = ("from ..validation.simulation import a\nfrom .. import validation\nimport micron_cov.validation.direct\n"
            "def f():\n    from micron_cov.validation import strapdown\n    from ..earth import x\n")
    found = [m for _, m in validation_imports(PACKAGE / "mcsp" / "probe.py", text)]
    assert found == ["micron_cov.validation.simulation.a", "micron_cov.validation", "micron_cov.validation.direct",
                     "micron_cov.validation.strapdown"], found
