"""Every public function and method documents each of its parameters (numpydoc)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import pytest

import micron_cov

MODULES = sorted(m.name for m in pkgutil.walk_packages(micron_cov.__path__, "micron_cov.") if ".cli" not in m.name)


def public_callables(module):
    """Functions, classes and their methods a user may call: the module's ``__all__`` if it has one."""
    exported = getattr(module, "__all__", None)
    for name, obj in vars(module).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
            continue
        if exported is not None and name not in exported:
            continue
        if inspect.isfunction(obj):
            yield name, obj
        elif inspect.isclass(obj):
            yield name, obj
            for mname, meth in vars(obj).items():
                if inspect.isfunction(meth) and not mname.startswith("_"):
                    yield f"{name}.{mname}", meth


def documented(doc):
    """Names listed in a numpydoc Parameters section (``a : type`` or ``a, b : type``)."""
    if "Parameters" not in doc:
        return set()
    section = doc.split("Parameters", 1)[1].split("Returns", 1)[0].split("Raises", 1)[0]
    names = set()
    for line in section.splitlines():
        m = re.match(r"^\s{0,8}([A-Za-z_][\w, ]*?)\s*:\s", line)
        if m:
            names.update(n.strip() for n in m.group(1).split(","))
    return names


def missing(obj):
    target = obj.__init__ if inspect.isclass(obj) else obj
    try:
        params = [
            p
            for p in inspect.signature(target).parameters.values()
            if p.name not in ("self", "cls") and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
        ]
    except (TypeError, ValueError):
        return []
    if inspect.isclass(obj) and target is object.__init__:
        return []
    doc = inspect.getdoc(obj) or ""
    if not params:
        return [] if doc else ["(no docstring)"]
    return [p.name for p in params if p.name not in documented(doc)]


@pytest.mark.parametrize("module_name", MODULES)
def test_every_public_parameter_is_documented(module_name):
    module = importlib.import_module(module_name)
    gaps = {name: m for name, obj in public_callables(module) if (m := missing(obj))}
    assert not gaps, f"undocumented parameters in {module_name}: {gaps}"
