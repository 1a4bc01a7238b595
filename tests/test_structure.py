"""The package's structure: what one module uses of another is public.

A name starting with an underscore is private to the module that defines
it. This test reads every module of the package (as text, nothing is run)
and fails on any ``from micron_cov.x import _name`` (relative or absolute)
and on any ``module._name`` where ``module`` is a micron_cov module imported
by name, so that what is shared stays public and documented.

It also reads the package's import graph (:func:`imported_modules`: module → the
micron_cov modules it imports, at top level and inside functions) and holds the
floors of docs/architecture.md to it: the engine imports nothing above it, and
only at the top of its modules; no cycle runs through the engine or the analyses;
no private module of a dependency is imported.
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


# --- the import graph -------------------------------------------------------------------------
def module_name(path, package=PACKAGE):
    """Dotted name of a module file of the package (``micron_cov/engine/runner.py`` → ``micron_cov.engine.runner``)."""
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_module(name, package=PACKAGE):
    """Whether a dotted ``micron_cov`` name is a module or package of the package (not a name in one)."""
    base = package.parent.joinpath(*name.split("."))
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def imported_modules(path, package=PACKAGE):
    """The ``micron_cov`` modules a file imports, at top level and inside functions alike.

    ``from ..engine.runner import Run`` gives ``micron_cov.engine.runner``; ``from .. import sources``
    gives ``micron_cov.sources`` (a name that is a module is that module, any other name its
    package); ``import micron_cov.io.scenario`` gives ``micron_cov.io.scenario``.
    """
    name = module_name(path, package)
    here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == package.name)
        elif isinstance(node, ast.ImportFrom) and _ours(node):
            base = here[:len(here) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if _is_module(sub, package) else target)
    found.discard(name)
    return found


def import_graph(package=PACKAGE):
    """``{module: set of micron_cov modules it imports}`` for every module of the package."""
    return {module_name(p, package): imported_modules(p, package) for p in sorted(package.rglob("*.py"))}


def import_cycles(graph, within):
    """The strongly connected sets of more than one module of ``graph`` that hold a module ``within(name)``."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):  # Tarjan, recursive: the package's graph is shallow
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            part = set()
            while True:
                w = stack.pop()
                on.discard(w)
                part.add(w)
                if w == v:
                    break
            if len(part) > 1 and any(within(m) for m in part):
                out.append(sorted(part))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def _in(*layers):
    return lambda name: any(name == f"micron_cov.{la}" or name.startswith(f"micron_cov.{la}.") for la in layers)


def test_no_import_cycle_through_the_engine_or_the_analyses():
    cycles = import_cycles(import_graph(), _in("engine", "analysis"))
    assert not cycles, "import cycles:\n" + "\n".join(" ↔ ".join(c) for c in cycles)


#: What the engine stands above: it is handed its scenario, model and start, and imports none of these.
ABOVE_THE_ENGINE = ("analysis", "io", "cli", "mcsp", "validation")


def test_the_engine_imports_nothing_above_it():
    above = _in(*ABOVE_THE_ENGINE)
    offences = [f"{m} imports {t}" for m, targets in import_graph().items() if _in("engine")(m)
                for t in sorted(targets) if above(t)]
    assert not offences, "upward imports from the engine:\n" + "\n".join(offences)


def function_level_imports(path):
    """``(line, module)`` of every import of a ``micron_cov`` module inside a function or method of a file."""
    found = []
    for fn in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and _ours(node):
                    found.append((node.lineno, "." * node.level + (node.module or "")))
                elif isinstance(node, ast.Import):
                    found.extend((node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "micron_cov")
    return sorted(set(found))


def test_the_engine_imports_its_own_modules_at_the_top():
    engine = PACKAGE / "engine"
    offences = [f"{path.relative_to(PACKAGE.parent)}:{line}: {name}"
                for path in sorted(engine.rglob("*.py")) for line, name in function_level_imports(path)]
    assert not offences, "function-level imports in the engine:\n" + "\n".join(offences)


def private_library_imports(path):
    """``(line, module)`` of every import of a dependency's private module (a dotted part starting with ``_``)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not _ours(node) and node.module != "__future__":
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names if a.name[:1] == "_"]
        else:
            continue
        found.extend((node.lineno, n) for n in names
                     if n.split(".")[0] != "micron_cov" and any(_private(part) for part in n.split(".")))
    return found


def test_no_private_module_of_a_dependency_is_imported():
    offences = [f"{path.relative_to(PACKAGE.parent)}:{line}: {name}"
                for path in sorted(PACKAGE.rglob("*.py")) for line, name in private_library_imports(path)]
    assert not offences, "private modules of dependencies imported:\n" + "\n".join(offences)


def test_the_check_finds_a_private_library_import(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from __future__ import annotations\nimport numpy.linalg\nfrom scipy.linalg import expm\n"
                     "def f():\n    from scipy.linalg._matfuncs_expm import pick_pade_structure\n"
                     "    import numpy._core as c\n    from scipy import _lib\n")
    assert private_library_imports(probe) == [(5, "scipy.linalg._matfuncs_expm"), (6, "numpy._core"),
                                              (7, "scipy._lib")]


def test_the_graph_sees_function_level_and_relative_imports(tmp_path):
    pkg = tmp_path / "micron_cov"
    for rel in ("__init__.py", "sources.py", "engine/__init__.py", "engine/runner.py", "analysis/__init__.py",
                "analysis/alignment.py", "io/__init__.py", "io/scenario.py"):
        (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
        (pkg / rel).write_text("")
    (pkg / "engine/runner.py").write_text(
        "from .. import sources as src\nimport micron_cov.io.scenario\n"
        "def f():\n    from ..analysis.alignment import align\n")
    (pkg / "analysis/alignment.py").write_text("from ..engine.runner import Run\n")
    graph = import_graph(pkg)
    assert graph["micron_cov.engine.runner"] == {"micron_cov.sources", "micron_cov.io.scenario",
                                                 "micron_cov.analysis.alignment"}
    assert import_cycles(graph, _in("engine")) == [["micron_cov.analysis.alignment", "micron_cov.engine.runner"]]
    assert function_level_imports(pkg / "engine/runner.py") == [(4, "..analysis.alignment")]
