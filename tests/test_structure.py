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
import functools
import pathlib
import sys

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "micron_cov"


@functools.cache
def parsed(path):
    """The syntax tree of a file, parsed once for every check that reads it."""
    return ast.parse(pathlib.Path(path).read_text(encoding="utf-8"))


def _private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _ours(node):
    """Whether an ``ImportFrom`` imports from the package itself."""
    return bool(node.level) or (node.module or "").split(".")[0] == "micron_cov"


def private_uses(path):
    """``(line, text)`` of every private name of another module that a file uses."""
    tree = parsed(path)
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
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in modules
            and _private(node.attr)
        ):
            found.append((node.lineno, f"{node.value.id}.{node.attr}"))
    return found


def test_no_private_name_is_used_across_modules():
    offences = [
        f"{path.relative_to(PACKAGE.parent)}:{line}: {text}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for line, text in private_uses(path)
    ]
    assert not offences, "private names used across modules:\n" + "\n".join(offences)


def test_the_check_finds_a_private_import(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text("from ..engine import plan as p\nfrom .plots import _pyplot\nx = p._Run\n")
    assert [text for _, text in private_uses(probe)] == ["from .plots import _pyplot", "p._Run"]


# --- the floors of the house: imports go downwards only ------------------------------------------

#: The package's floors, bottom first: a module may import from its own floor and those below,
#: never from a floor above (docs/architecture.md draws them). The most specific prefix wins.
FLOORS = (
    (
        "numerics",
        (
            "micron_cov.errors",
            "micron_cov.units",
            "micron_cov.durations",
            "micron_cov.earth",
            "micron_cov.frames",
            "micron_cov.rotations",
            "micron_cov.states",
            "micron_cov.discretisation",
            "micron_cov.resources",
            "micron_cov.numerics",
            "micron_cov.dataframes",
            "micron_cov.compile_cache",
        ),
    ),
    (
        "scenario",
        (
            "micron_cov.sources",
            "micron_cov.trajectory",
            "micron_cov.vibration",
            "micron_cov.scenario.spec",
            "micron_cov.scenario.schema",
            "micron_cov.scenario.yaml_safe",
            "micron_cov.scenario.inputs",
            "micron_cov.scenario.fields",
        ),
    ),
    ("models", ("micron_cov.models",)),
    ("loader", ("micron_cov.scenario",)),
    ("engine", ("micron_cov.engine",)),
    ("analysis", ("micron_cov.analysis", "micron_cov.mcsp")),
    ("validation", ("micron_cov.validation",)),
    ("output", ("micron_cov.output",)),
    ("cli", ("micron_cov.cli", "micron_cov.__main__")),
)
#: Third-party modules a function may import lazily (the standard library's may be too) (start-up of ``micron-cov --help`` and ``check``).
HEAVY = (
    "matplotlib",
    "pandas",
    "xarray",
    "dask",
    "distributed",
    "pint",
    "scipy.stats",
    "filterpy",
    "threadpoolctl",
    "numba",
    "scipy.linalg",
    "scipy.signal",
    "scipy.optimize",
    "scipy.integrate",
    "scipy.special",
    "scipy.interpolate",
)


def imports_of(path):
    """``(line, module imported, at function level)`` of every import of the package in a file.

    ``from . import x`` names module ``x`` where ``x`` is one; relative imports are resolved.
    """
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    tree = parsed(path)
    found = []

    def visit(node, nested):
        for child in ast.iter_child_nodes(node):
            inner = nested or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    parts = package.split(".")
                    parts = parts[: len(parts) - child.level + 1]
                    base = ".".join(parts + ([child.module] if child.module else []))
                for alias in child.names:
                    target = f"{base}.{alias.name}"
                    found.append((child.lineno, target if _is_module(target) else base, nested, base))
            elif isinstance(child, ast.Import):
                found.extend((child.lineno, a.name, nested, a.name) for a in child.names)
            visit(child, inner)

    visit(tree, False)
    return found


def floor_of(module):
    """Index of a package module's floor in :data:`FLOORS` (the longest matching prefix)."""
    best = None
    for i, (_, prefixes) in enumerate(FLOORS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and (best is None or len(prefix) > best[1]):
                best = (i, len(prefix))
    return None if best is None else best[0]


@functools.lru_cache(maxsize=1)
def package_graph():
    """``{module: {imported package module: first line}}`` over the whole package (read once)."""
    graph = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        edges = graph.setdefault(module_name(path), {})
        for line, target, _, _ in imports_of(path):
            if target.split(".")[0] == "micron_cov" and target != "micron_cov":
                edges.setdefault(target, line)
    return graph


def test_every_module_has_a_floor():
    assert [m for m in package_graph() if m != "micron_cov" and floor_of(m) is None] == []


def test_no_import_climbs_a_floor():
    climbs = [
        f"{m}:{line} imports {t} ({FLOORS[floor_of(m)][0]} -> {FLOORS[floor_of(t)][0]})"
        for m, edges in package_graph().items()
        if m != "micron_cov"
        for t, line in edges.items()
        if floor_of(t) is not None and floor_of(t) > floor_of(m)
    ]
    assert not climbs, "imports that climb:\n" + "\n".join(climbs)


def test_the_import_graph_has_no_cycle():
    graph = {m: set(e) & set(package_graph()) for m, e in package_graph().items()}
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = "open"
        for t in sorted(graph.get(m, ())):
            if state.get(t) == "open":
                cycles.append(" -> ".join(stack[stack.index(t) :] + [t]))
            elif t not in state:
                visit(t, stack + [t])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_function_level_imports_are_for_heavy_modules_or_the_cli():
    lazy = []
    for path in sorted(PACKAGE.rglob("*.py")):
        name = module_name(path)
        if name.startswith("micron_cov.cli"):
            continue
        for line, target, nested, base in imports_of(path):
            top = base.split(".")[0]
            ours = top == "micron_cov" or not base  # a relative import resolved to the package
            if nested and (ours or (top not in sys.stdlib_module_names and not base.startswith(HEAVY))):
                lazy.append(f"{name}:{line}: {base}")
    assert not lazy, "function-level imports (allowed: heavy third-party modules, and in cli/):\n" + "\n".join(lazy)


def _imported_modules(path, text=None):
    """``(line, module)`` of every import of a micron_cov module in a file, top or function level.

    ``path`` places the file in the package (relative imports resolve from it); ``text``, when
    given, is read instead of the file.
    """
    package = list(path.relative_to(PACKAGE.parent).parts[:-1])
    found = []
    for node in ast.walk(parsed(path) if text is None else ast.parse(text)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names if alias.name.split(".")[0] == "micron_cov"]
        elif isinstance(node, ast.ImportFrom) and _ours(node):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            found += [(node.lineno, f"{module}.{alias.name}") for alias in node.names]  # a name may be a module
    return found


def validation_imports(path, text=None):
    """``(line, module)`` of every import of micron_cov.validation in a file."""
    return [
        (line, m)
        for line, m in _imported_modules(path, text)
        if m == "micron_cov.validation" or m.startswith("micron_cov.validation.")
    ]


def test_no_product_module_imports_the_validation_package():
    """validation/ checks the product; nothing outside it imports it (the top-level API's lazy
    ``propagate_direct`` names its module in a table, it does not import it)."""
    offences = [
        f"{path.relative_to(PACKAGE.parent)}:{line}: imports {module}"
        for path in sorted(PACKAGE.rglob("*.py"))
        if "validation" not in path.relative_to(PACKAGE).parts[:1]
        for line, module in validation_imports(path)
    ]
    assert not offences, "product modules importing micron_cov.validation:\n" + "\n".join(offences)


def test_the_check_finds_a_validation_import():
    text = (
        "from ..validation.simulation import a\nfrom .. import validation\nimport micron_cov.validation.direct\n"
        "def f():\n    from micron_cov.validation import strapdown\n    from ..earth import x\n"
    )
    found = [m for _, m in validation_imports(PACKAGE / "mcsp" / "probe.py", text)]
    assert found == [
        "micron_cov.validation.simulation.a",
        "micron_cov.validation",
        "micron_cov.validation.direct",
        "micron_cov.validation.strapdown",
    ], found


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
    package); ``import micron_cov.scenario.loader`` gives ``micron_cov.scenario.loader``.
    """
    name = module_name(path, package)
    here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(parsed(path)):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == package.name)
        elif isinstance(node, ast.ImportFrom) and _ours(node):
            base = here[: len(here) - node.level + 1] if node.level else []
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                found.add(sub if _is_module(sub, package) else target)
    found.discard(name)
    return found


@functools.lru_cache(maxsize=4)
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
    offences = [
        f"{m} imports {t}"
        for m, targets in import_graph().items()
        if _in("engine")(m)
        for t in sorted(targets)
        if above(t)
    ]
    assert not offences, "upward imports from the engine:\n" + "\n".join(offences)


def function_level_imports(path):
    """``(line, module)`` of every import of a ``micron_cov`` module inside a function or method of a file."""
    found = []
    for fn in ast.walk(parsed(path)):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and _ours(node):
                    found.append((node.lineno, "." * node.level + (node.module or "")))
                elif isinstance(node, ast.Import):
                    found.extend((node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "micron_cov")
    return sorted(set(found))


def test_the_engine_imports_its_own_modules_at_the_top():
    engine = PACKAGE / "engine"
    offences = [
        f"{path.relative_to(PACKAGE.parent)}:{line}: {name}"
        for path in sorted(engine.rglob("*.py"))
        for line, name in function_level_imports(path)
    ]
    assert not offences, "function-level imports in the engine:\n" + "\n".join(offences)


def private_library_imports(path):
    """``(line, module)`` of every import of a dependency's private module (a dotted part starting with ``_``)."""
    found = []
    for node in ast.walk(parsed(path)):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and not _ours(node) and node.module != "__future__":
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names if a.name[:1] == "_"]
        else:
            continue
        found.extend(
            (node.lineno, n)
            for n in names
            if n.split(".")[0] != "micron_cov" and any(_private(part) for part in n.split("."))
        )
    return found


def test_no_private_module_of_a_dependency_is_imported():
    offences = [
        f"{path.relative_to(PACKAGE.parent)}:{line}: {name}"
        for path in sorted(PACKAGE.rglob("*.py"))
        for line, name in private_library_imports(path)
    ]
    assert not offences, "private modules of dependencies imported:\n" + "\n".join(offences)


def test_the_check_finds_a_private_library_import(tmp_path):
    probe = tmp_path / "probe.py"
    probe.write_text(
        "from __future__ import annotations\nimport numpy.linalg\nfrom scipy.linalg import expm\n"
        "def f():\n    from scipy.linalg._matfuncs_expm import pick_pade_structure\n"
        "    import numpy._core as c\n    from scipy import _lib\n"
    )
    assert private_library_imports(probe) == [(5, "scipy.linalg._matfuncs_expm"), (6, "numpy._core"), (7, "scipy._lib")]


def test_the_graph_sees_function_level_and_relative_imports(tmp_path):
    pkg = tmp_path / "micron_cov"
    for rel in (
        "__init__.py",
        "sources.py",
        "engine/__init__.py",
        "engine/runner.py",
        "analysis/__init__.py",
        "analysis/alignment.py",
        "scenario/__init__.py",
        "scenario/loader.py",
    ):
        (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
        (pkg / rel).write_text("")
    (pkg / "engine/runner.py").write_text(
        "from .. import sources as src\nimport micron_cov.scenario.loader\n"
        "def f():\n    from ..analysis.alignment import align\n"
    )
    (pkg / "analysis/alignment.py").write_text("from ..engine.runner import Run\n")
    graph = import_graph(pkg)
    assert graph["micron_cov.engine.runner"] == {
        "micron_cov.sources",
        "micron_cov.scenario.loader",
        "micron_cov.analysis.alignment",
    }
    assert import_cycles(graph, _in("engine")) == [["micron_cov.analysis.alignment", "micron_cov.engine.runner"]]
    assert function_level_imports(pkg / "engine/runner.py") == [(4, "..analysis.alignment")]


def test_the_slow_list_names_tests_that_exist():
    """tests/slow_tests.txt may not go stale: every line names a test function of a test file."""
    from conftest import SLOW_LIST

    root = PACKAGE.parent
    missing = []
    for node in sorted(SLOW_LIST):
        file, _, test = node.partition("::")
        name = test.split("[")[0]
        path = root / file
        if not path.exists() or not any(
            isinstance(n, ast.FunctionDef) and n.name == name for n in ast.walk(parsed(path))
        ):
            missing.append(node)
    assert SLOW_LIST and not missing, missing
